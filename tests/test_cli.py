"""The `surfsph` command line: discovery, help/version, one-line errors and exit codes."""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from surfsph import __version__, cli
from surfsph.commands import _common
from surfsph.errors import ConfigError, OutputError

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config" / "config.yaml"


def surfsph_exe() -> str:
    exe = Path(sys.executable).parent / "surfsph"
    return str(exe) if exe.exists() else (shutil.which("surfsph") or "surfsph")


def test_help_lists_bathymetry(capsys):
    assert cli.main(["--help"]) == 0
    assert "bathymetry" in capsys.readouterr().out


def test_version(capsys):
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"surfsph {__version__}"


def test_usage_errors_exit_2(capsys):
    assert cli.main([]) == 2
    assert cli.main(["no-such-command"]) == 2
    assert cli.main(["bathymetry", "--output", "a.nc", "--figure", "a.png"]) == 2  # --case missing


def test_bathymetry_bad_config_one_line_exit_2_nothing_written(tmp_path):
    raw = yaml.safe_load(CONFIG.read_text())
    raw["geometry"]["bar_heigth_m"] = 0.2
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(raw))
    out = tmp_path / "results"
    proc = subprocess.run([surfsph_exe(), "bathymetry", "--config", str(bad), "--case", "test1a",
                           "--output", str(out / "b.nc"), "--figure", str(out / "f" / "b.png")],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("surfsph bathymetry: error: ")
    assert "bar_heigth_m" in lines[0]
    assert not out.exists()


@pytest.mark.parametrize("argv,needle", [
    (["--config", "/nonexistent/c.yaml", "--case", "test1a"], "does not exist"),
    (["--config", str(CONFIG), "--case", "nosuch"], "unknown case"),
])
def test_bathymetry_errors_in_process(tmp_path, capsys, argv, needle):
    rc = cli.main(["bathymetry", *argv, "--output", str(tmp_path / "b.nc"), "--figure", str(tmp_path / "b.png")])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("surfsph bathymetry: error: ") and needle in err
    assert list(tmp_path.iterdir()) == []


def test_bathymetry_writes_outputs(tmp_path):
    overlay = tmp_path / "coarse.yaml"
    overlay.write_text("geometry: {bathymetry_output_spacing_m: 0.1}\n")
    rc = cli.main(["bathymetry", "--config", str(CONFIG), "--config", str(overlay), "--case", "test1a",
                   "--output", str(tmp_path / "r" / "b.nc"), "--figure", str(tmp_path / "r" / "fig" / "b.png")])
    assert rc == 0
    assert (tmp_path / "r" / "b.nc").stat().st_size > 0
    assert (tmp_path / "r" / "fig" / "b.png").stat().st_size > 0


def _fake_parser(exc):
    def build():
        parser = argparse.ArgumentParser(prog="surfsph")
        sub = parser.add_subparsers(dest="command", required=True)
        p = sub.add_parser("boom")

        def run(args):
            raise exc

        p.set_defaults(func=run)
        return parser
    return build


@pytest.mark.parametrize("exc,code", [(KeyboardInterrupt(), 130), (ConfigError("bad\nthing"), 2),
                                      (OutputError("cannot write x: disk full"), 4)])
def test_exceptions_become_one_line(monkeypatch, capsys, exc, code):
    monkeypatch.setattr(cli, "build_parser", _fake_parser(exc))
    assert cli.main(["boom"]) == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("surfsph boom: ")


def test_common_resolve_defaults_and_dx(monkeypatch):
    parser = argparse.ArgumentParser()
    _common.add_config_args(parser, dx=True)
    monkeypatch.chdir(REPO)
    args = parser.parse_args(["--case", "test3", "--dx", "0.03"])
    assert _common.config_files(args) == ["config/config.yaml"]
    config, case_cfg, dx = _common.resolve(args)
    assert case_cfg["name"] == "test3" and dx == 0.03
    args = parser.parse_args(["--config", str(CONFIG), "--case", "test3", "--dx", "0.05"])
    with pytest.raises(ConfigError, match="0.05"):
        _common.resolve(args)
    parser = argparse.ArgumentParser()
    _common.add_config_args(parser)
    config, case_cfg, dx = _common.resolve(parser.parse_args(["--config", str(CONFIG), "--case", "test1a"]))
    assert dx is None


def test_console_script_runs():
    proc = subprocess.run([surfsph_exe(), "--version"], capture_output=True, text=True,
                          env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert proc.returncode == 0 and __version__ in proc.stdout
