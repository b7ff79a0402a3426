"""The Snakemake workflow: the full study plans, and the CI config really runs the bathymetry stage.

Runs in a copy of the workflow files in tmp_path, so the shared tree's results/ are never touched.
"""

from __future__ import annotations

import re

import shutil
import subprocess
import sys
from pathlib import Path

import netCDF4
import pytest

REPO = Path(__file__).resolve().parents[1]


def snakemake_exe() -> str:
    exe = Path(sys.executable).parent / "snakemake"
    return str(exe) if exe.exists() else (shutil.which("snakemake") or "snakemake")


@pytest.fixture()
def workdir(tmp_path) -> Path:
    shutil.copy2(REPO / "Snakefile", tmp_path / "Snakefile")
    for d in ("config", "workflow", "profiles"):
        shutil.copytree(REPO / d, tmp_path / d, symlinks=True)
    return tmp_path


def run(workdir, *args, check=True):
    proc = subprocess.run([snakemake_exe(), *args], cwd=workdir, capture_output=True, text=True, timeout=900)
    if check and proc.returncode != 0:
        pytest.fail(f"snakemake {' '.join(args)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc


def _nothing_to_do(proc) -> bool:
    """Snakemake planned no job ("Nothing to be done", or a job table totalling 0 with --until)."""
    out = proc.stdout + proc.stderr
    return "Nothing to be done" in out or re.search(r"^total\s+0\s*$", out, re.M) is not None


def test_full_study_dry_run(workdir):
    proc = run(workdir, "-n", "--cores", "2")
    out = proc.stdout + proc.stderr
    for case in ("test1a", "test3", "test3_bar2d", "test3_channel2d"):
        assert f"results/{case}/bathymetry.nc" in out
    assert "--config config/config.yaml --case" in out  # the default profile prints shell commands
    assert not (workdir / "results").exists()


def test_ci_config_runs_bathymetry(workdir):
    run(workdir, "--cores", "2", "--configfile", "config/ci.yaml", "--until", "bathymetry")
    nc = workdir / "results" / "ci" / "bathymetry.nc"
    assert nc.is_file() and (workdir / "results" / "ci" / "figures" / "bathymetry.png").is_file()
    assert (workdir / "logs" / "bathymetry" / "ci.log").is_file()
    assert (workdir / "benchmarks" / "results" / "bathymetry" / "ci.tsv").is_file()
    assert not (workdir / "results" / "test1a").exists()  # the overlay's run_cases replaced the study's
    with netCDF4.Dataset(nc) as ds:
        assert ds.case == "ci"  # the CLI received the overlay (the `ci` case exists only there)
        assert float(ds.still_water_level_m) == pytest.approx(0.4578, abs=1e-4)
    # nothing left to do on a second invocation
    proc = run(workdir, "-n", "--cores", "2", "--configfile", "config/ci.yaml", "--until", "bathymetry")
    assert _nothing_to_do(proc)


def test_geometry_change_reruns_bathymetry(workdir):
    run(workdir, "--cores", "2", "--configfile", "config/ci.yaml", "--until", "bathymetry")
    overlay = workdir / "config" / "taller.yaml"
    overlay.write_text("geometry: {bar_height_m: 0.14}\n")
    proc = run(workdir, "-n", "--cores", "2", "--configfile", "config/ci.yaml", str(overlay))
    out = proc.stdout + proc.stderr
    assert "rule bathymetry" in out and "params" in out.lower()
    assert "--config config/ci.yaml --config config/taller.yaml" in out
    # an overlay that leaves the geometry alone does not rerun the stage
    other = workdir / "config" / "cfl.yaml"
    other.write_text("physics: {cfl_factor: 0.2}\n")
    proc = run(workdir, "-n", "--cores", "2", "--configfile", "config/ci.yaml", str(other), "--until", "bathymetry")
    assert _nothing_to_do(proc)


def test_invalid_config_stops_snakemake(workdir):
    (workdir / "config" / "bad.yaml").write_text("physics: {cfl_factr: 0.2}\n")
    proc = run(workdir, "-n", "--cores", "2", "--configfile", "config/bad.yaml", check=False)
    assert proc.returncode != 0
    assert "cfl_factr" in proc.stdout + proc.stderr


def test_slurm_profile_dry_run(workdir):
    """profiles/slurm plans the full study as cluster jobs (dry run; needs the executor plugin,
    part of the test extras)."""
    pytest.importorskip("snakemake_executor_plugin_slurm")
    proc = run(workdir, "-n", "--profile", "profiles/slurm", "--workflow-profile", "none")
    out = proc.stdout + proc.stderr
    assert "rule simulate" in out and "--threads 8" in out and "cpus_per_task=8" in out
