"""Faults and bad input (issue 6, item 4): the pipeline loses nothing and fails with one clear line.

* kill -9 of ``surfsph simulate`` and of ``snakemake`` running the workflow at random moments, then
  a rerun: the probe netCDF files hold exactly the data of an uninterrupted run (no lost, no
  duplicated samples).  Slow: 5 + 5 trials; default suite: 1 snakemake trial (the simulate trial of
  the default suite is tests/test_scene.py::test_kill_and_resume_loses_and_duplicates_nothing).
* truncated / corrupt checkpoints and probe segments: the CLI exits 2 with one line naming the
  file, never a traceback.
* a failing writer (full disk: os.replace or open raising ENOSPC inside surfsph.atomic): OutputError
  (exit 4) naming the file, earlier results intact, no temporary file left behind.
* hypothesis fuzzing of the stability section: only ConfigError, and a valid result plans a sweep.

Every trial count is printed (run with -s) and gathered in the README "Reliability figures".
"""

from __future__ import annotations

import copy
import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import surfsph.atomic as atomic
from surfsph.cli import main as cli_main
from surfsph.config import load_schema, read_yaml, validate_config
from surfsph.errors import ConfigError, OutputError

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config" / "config.yaml"
CASE, DX = "faults2d", "0.05"
ENV = dict(os.environ, PYTHONUNBUFFERED="1", NUMBA_NUM_THREADS="1")


@pytest.fixture(autouse=True)
def _restore_surfsph_logging():
    """In-process CLI calls add a stderr handler to the "surfsph" logger bound to this test's
    captured stderr; remove it afterwards, or a later test's log lines hit a closed stream."""
    import logging

    logger = logging.getLogger("surfsph")
    handlers, level = list(logger.handlers), logger.level
    yield
    for h in list(logger.handlers):
        if h not in handlers:
            logger.removeHandler(h)
    logger.setLevel(level)

# A 2D test-3 bar line at dx = 0.05 m: ~1300 steps, ~5-12 s of wall on this machine; checkpoints
# every second of wall and a segment every 2 samples, so that a kill falls between many writes.
OVERLAY = {
    "run_cases": [CASE],
    "cases": {CASE: {
        "crest_depth_m": 0.10, "particle_spacings_m": [float(DX)], "dimensions": 2, "line_y_m": 1.5,
        "overrides": {
            "run": {"duration_s": 0.75, "checkpoint_interval_wall_s": 1.0, "segment_samples": 2,
                    "settling_duration_s": 0.1, "progress_interval_wall_s": 1e4},
            "waves": {"period_s": 0.75, "height_m": 0.05},
            "averaging": {"spinup_periods": 0, "windows": [{"name": "all", "end_s": 0.75, "periods": 1}],
                          "primary_window": "all"},
        }}},
}


def _write_overlay(directory: Path) -> Path:
    path = directory / "faults.yaml"
    path.write_text(yaml.safe_dump(OVERLAY))
    return path


def _simulate_argv(overlay: Path, run_dir: Path) -> list[str]:
    return ["simulate", "--config", str(CONFIG), "--config", str(overlay), "--case", CASE, "--dx", DX,
            "--run-dir", str(run_dir), "--threads", "1"]


def _extract_argv(overlay: Path, run_dir: Path, out: Path) -> list[str]:
    return ["extract", "--config", str(CONFIG), "--config", str(overlay), "--case", CASE, "--dx", DX,
            "--run-dir", str(run_dir), "--output-dir", str(out)]


def _surfsph(argv, **kw):
    return subprocess.run([sys.executable, "-m", "surfsph.cli", *argv], capture_output=True, text=True,
                          env=ENV, **kw)


def _probe_data(probe_dir: Path) -> dict:
    """Every data variable and the time axis of grid.nc and gauges.nc (provenance attributes differ)."""
    data = {}
    for name in ("grid.nc", "gauges.nc"):
        with xr.open_dataset(probe_dir / name, decode_times=False) as ds:
            data[name] = {k: ds[k].values.copy() for k in ds.data_vars} | {"time": ds["time"].values.copy()}
    return data


def _assert_same(ref: dict, got: dict, label: str) -> None:
    for name in ref:
        assert ref[name].keys() == got[name].keys(), (label, name)
        for key in ref[name]:
            np.testing.assert_array_equal(ref[name][key], got[name][key], err_msg=f"{label} {name}:{key}")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted run and its probe files: (overlay, run_dir, probe data, wall seconds)."""
    base = tmp_path_factory.mktemp("faults_ref")
    overlay = _write_overlay(base)
    run_dir = base / "run"
    t0 = time.perf_counter()
    proc = _surfsph(_simulate_argv(overlay, run_dir))
    wall = time.perf_counter() - t0
    assert proc.returncode == 0, proc.stderr[-2000:]
    proc = _surfsph(_extract_argv(overlay, run_dir, base / "probes"))
    assert proc.returncode == 0, proc.stderr[-2000:]
    return overlay, run_dir, _probe_data(base / "probes"), wall


# =========================================================================== SIGTERM
def test_sigterm_checkpoints_stops_and_resumes(reference, tmp_path):
    """SIGTERM (a batch system's time limit) during a run: the run checkpoints at its next neighbour
    rebuild, exits 1 with a one-line message, writes no complete.json; the rerun finishes and the
    probe files equal the uninterrupted run's."""
    overlay, _, ref, _ = reference
    run_dir = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "surfsph.cli", *_simulate_argv(overlay, run_dir)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=ENV)
    deadline = time.time() + 120
    while not (run_dir / "checkpoint.npz").exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    if proc.poll() is not None:
        pytest.skip("the run finished before its first checkpoint (machine too fast for this trial)")
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    if proc.returncode == 0:
        pytest.skip("the run reached its end before the signal's next rebuild")
    assert proc.returncode == 1, err[-2000:]
    assert "stopped by SIGTERM" in err and "Traceback" not in err, err[-2000:]
    assert (run_dir / "checkpoint.npz").exists() and not (run_dir / "complete.json").exists()
    again = _surfsph(_simulate_argv(overlay, run_dir))
    assert again.returncode == 0, again.stderr[-2000:]
    assert _surfsph(_extract_argv(overlay, run_dir, tmp_path / "probes")).returncode == 0
    _assert_same(ref, _probe_data(tmp_path / "probes"), "SIGTERM")
    # the run's cost record: both invocations, contiguous, their totals in complete.json
    first, second = _invocations(run_dir)
    assert first["stopped_by"] == "SIGTERM" and not first["complete"] and second["complete"]
    assert first["step_start"] == 0 and first["step_end"] == second["step_start"] > 0
    assert first["time_end_s"] == second["time_start_s"]
    done = json.loads((run_dir / "complete.json").read_text())
    totals = done["all_invocations"]
    assert totals["invocations"] == 2 and totals["steps"] == done["steps"] == second["step_end"]
    assert totals["wall_s"] == pytest.approx(first["wall_s"] + second["wall_s"], rel=1e-12)


def _invocations(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in (run_dir / "invocations.jsonl").read_text().splitlines()]


def test_an_uninterrupted_run_records_one_invocation(reference):
    _, run_dir, _, wall = reference
    (rec,) = _invocations(run_dir)
    done = json.loads((run_dir / "complete.json").read_text())
    assert rec["complete"] and rec["stopped_by"] is None and rec["step_start"] == 0
    assert rec["step_end"] == done["steps"] == done["all_invocations"]["steps"]
    assert rec["time_end_s"] == done["time_s"] and rec["numba_threads"] == 1
    assert 0 < rec["wall_s"] < wall  # the process's wall time includes start-up and the scene build


def test_an_invocation_records_where_its_time_went(reference):
    """The invocation record's time by phase (RUN_PHASES + "other") covers the run's wall time,
    and its call counts are the run's own: one integration and one check per step, two force
    evaluations per predictor-corrector step (plus one per early rebuild), every rebuild, probe
    sample, diagnostics row and checkpoint of the run."""
    import csv

    from surfsph.sph.solver import RUN_PHASES

    _, run_dir, _, _ = reference
    (rec,) = _invocations(run_dir)
    done = json.loads((run_dir / "complete.json").read_text())
    seconds, calls = rec["seconds_by_phase"], rec["calls_by_phase"]
    assert set(seconds) == {*RUN_PHASES, "other"} and set(calls) == set(RUN_PHASES)
    assert all(v >= 0.0 for v in seconds.values())
    split = done["this_invocation"]["time_by_phase"]
    assert split["seconds"] == seconds and sum(seconds.values()) == pytest.approx(split["wall_s"], rel=1e-9)
    assert split["wall_s"] <= rec["wall_s"]
    steps = rec["step_end"] - rec["step_start"]
    rows = list(csv.DictReader(open(run_dir / "diagnostics.csv")))
    assert calls["integration"] == calls["checks"] == calls["time_step"] == steps
    rebuilds = int(rows[-1]["n_rebuilds"]) - int(rows[0]["n_rebuilds"]) + 1  # + the one before the final checkpoint
    assert calls["neighbour_build"] == rebuilds
    assert 2 * steps <= calls["forces"] <= 2 * steps + rebuilds
    assert calls["probes"] == done["samples"] and calls["diagnostics"] == len(rows)
    assert calls["shepard"] == steps // 20 and calls["checkpoints"] >= 1 and calls["sps_prepass"] == calls["forces"]
    assert seconds["forces"] > seconds["integration"] > 0.0
    # the machine it ran on (cost figures compare only on the same CPU)
    assert set(rec["machine"]) == {"cpu_model", "cpu_mhz", "logical_cpus", "simd"}
    assert rec["machine"]["logical_cpus"] == os.cpu_count()
    # and how fast it was at the start and at the end (surfsph.machine_speed)
    ref = rec["reference_pair_ns"]
    assert ref["start"] > 0.0 and ref["end"] > 0.0 and ref == done["this_invocation"]["reference_pair_ns"]
    shares = rec["cpu_shares"]  # the machine's CPU time over the run by kind (steal: the hypervisor's)
    assert set(shares) == {"busy", "idle", "iowait", "steal"} and sum(shares.values()) == pytest.approx(1.0)
    assert shares["busy"] > 0.0


def test_a_fresh_start_drops_an_earlier_runs_cost_record(reference, tmp_path):
    """A run directory whose checkpoint was deleted starts again from t = −settling: the old
    invocation records belong to another run and are dropped, not added to."""
    overlay, ref_run, _, _ = reference
    run_dir = tmp_path / "run"
    shutil.copytree(ref_run, run_dir)
    for name in ("checkpoint.npz", "complete.json"):
        (run_dir / name).unlink()
    proc = _surfsph(_simulate_argv(overlay, run_dir))
    assert proc.returncode == 0, proc.stderr[-2000:]
    (rec,) = _invocations(run_dir)
    assert rec["step_start"] == 0 and rec["complete"]


@pytest.mark.parametrize("content", ["not json\n", '{"wall_s": 1.0}\n', '{"wall_s": "x", "build_s": 0, '
                                     '"step_start": 0, "step_end": 1, "time_start_s": 0, "time_end_s": 1}\n'])
def test_a_bad_cost_record_is_refused_before_the_run(reference, tmp_path, capsys, content):
    overlay, ref_run, _, _ = reference
    run_dir = tmp_path / "run"
    shutil.copytree(ref_run, run_dir)
    (run_dir / "complete.json").unlink()
    bad = run_dir / "invocations.jsonl"
    bad.write_text(content)
    before = (run_dir / "checkpoint.npz").read_bytes()
    rc, err = _run_cli(_simulate_argv(overlay, run_dir), capsys)
    _check_one_line(rc, err, bad, content)
    assert bad.read_text() == content and (run_dir / "checkpoint.npz").read_bytes() == before


# =========================================================================== kill -9
def _kill_simulate_trial(overlay, run_dir: Path, delay_s: float, kills: int = 1) -> bool:
    """Start simulate, SIGKILL it after ``delay_s`` (``kills`` times, each after a fresh start), then
    run it to completion.  Returns True when a kill hit a running process."""
    hit = False
    for _ in range(kills):
        proc = subprocess.Popen([sys.executable, "-m", "surfsph.cli", *_simulate_argv(overlay, run_dir)],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV)
        time.sleep(delay_s)
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL)
            hit = True
        proc.wait()
    done = _surfsph(_simulate_argv(overlay, run_dir))
    assert done.returncode == 0, done.stderr[-2000:]
    return hit


@pytest.mark.slow
def test_kill9_simulate_five_random_moments(reference, tmp_path):
    """5 trials: SIGKILL at a random moment in [0, 1.1 x the uninterrupted wall time] (the last trial
    kills twice), rerun, extract: the probe files equal the uninterrupted run's exactly."""
    overlay, _, ref, wall = reference
    rng = np.random.default_rng()
    hits = 0
    for trial in range(5):
        run_dir = tmp_path / f"trial{trial}"
        delay = float(rng.uniform(0.0, 1.1 * wall))
        hits += _kill_simulate_trial(overlay, run_dir, delay, kills=2 if trial == 4 else 1)
        proc = _surfsph(_extract_argv(overlay, run_dir, tmp_path / f"probes{trial}"))
        assert proc.returncode == 0, proc.stderr[-2000:]
        _assert_same(ref, _probe_data(tmp_path / f"probes{trial}"), f"trial {trial} (kill at {delay:.2f} s)")
        print(f"\nsimulate kill trial {trial}: kill at {delay:.2f} s of {wall:.1f} s, identical probe files")
    print(f"simulate: 5 trials, {hits} kills hit a running process, 5 identical")


def _snakemake_exe() -> str:
    exe = Path(sys.executable).parent / "snakemake"
    return str(exe) if exe.exists() else (shutil.which("snakemake") or "snakemake")


@pytest.fixture()
def workflow_dir(tmp_path) -> Path:
    shutil.copy2(REPO / "Snakefile", tmp_path / "Snakefile")
    for d in ("config", "workflow", "profiles"):
        shutil.copytree(REPO / d, tmp_path / d, symlinks=True)
    _write_overlay(tmp_path)
    return tmp_path


def _snakemake(workdir: Path, *args, **kw):
    return subprocess.run([_snakemake_exe(), "--configfile", "faults.yaml", *args], cwd=workdir,
                          capture_output=True, text=True, env=ENV, **kw)


PROBE_TARGETS = [f"results/{CASE}/dx{DX}/probes/grid.nc", f"results/{CASE}/dx{DX}/probes/gauges.nc"]


def _kill_snakemake_trial(workdir: Path, delay_s: float) -> bool:
    """Run the workflow to the probe files, SIGKILL its whole process group (snakemake, the job's
    shell and surfsph: a crashed node) after ``delay_s``, unlock, rerun to completion."""
    proc = subprocess.Popen([_snakemake_exe(), "--configfile", "faults.yaml", "--cores", "1", *PROBE_TARGETS],
                            cwd=workdir, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV,
                            start_new_session=True)
    time.sleep(delay_s)
    hit = proc.poll() is None
    if hit:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    unlock = _snakemake(workdir, "--unlock")
    assert unlock.returncode == 0, unlock.stderr[-2000:]
    done = _snakemake(workdir, "--cores", "1", *PROBE_TARGETS, timeout=900)
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    return hit


def test_kill9_snakemake_then_rerun(reference, workflow_dir):
    """One trial in the default suite: the workflow killed at a random moment of the simulation,
    unlocked and rerun, gives probe files identical to an uninterrupted run's."""
    _, _, ref, wall = reference
    delay = float(np.random.default_rng().uniform(0.3 * wall, 0.9 * wall)) + 3.0  # + bathymetry job
    hit = _kill_snakemake_trial(workflow_dir, delay)
    _assert_same(ref, _probe_data(workflow_dir / f"results/{CASE}/dx{DX}/probes"), f"kill at {delay:.1f} s")
    print(f"\nsnakemake kill at {delay:.1f} s (hit a running workflow: {hit}): identical probe files")


@pytest.mark.slow
def test_kill9_snakemake_five_random_moments(reference, tmp_path):
    _, _, ref, wall = reference
    rng = np.random.default_rng()
    hits = 0
    for trial in range(5):
        workdir = tmp_path / f"wf{trial}"
        workdir.mkdir()
        shutil.copy2(REPO / "Snakefile", workdir / "Snakefile")
        for d in ("config", "workflow", "profiles"):
            shutil.copytree(REPO / d, workdir / d, symlinks=True)
        _write_overlay(workdir)
        delay = float(rng.uniform(0.0, wall + 8.0))
        hits += _kill_snakemake_trial(workdir, delay)
        _assert_same(ref, _probe_data(workdir / f"results/{CASE}/dx{DX}/probes"), f"trial {trial}")
        print(f"\nsnakemake kill trial {trial}: kill at {delay:.1f} s, identical probe files")
    print(f"snakemake: 5 trials, {hits} kills hit a running workflow, 5 identical")


# =========================================================================== corrupt inputs
def _corruptions(data: bytes, rng, n_flips: int):
    """(label, bytes) of the bad inputs tried on one file."""
    yield "empty", b""
    for frac in (0.1, 0.5, 0.9, 0.99):
        yield f"truncated to {frac:.0%}", data[: int(len(data) * frac)]
    yield "text", b"this is not a numpy archive\n"
    yield "zeros", bytes(len(data))
    for off in rng.choice(len(data), size=min(n_flips, len(data)), replace=False):
        b = bytearray(data)
        b[int(off)] ^= 0xFF
        yield f"byte {int(off)} flipped", bytes(b)


def _run_cli(argv, capsys) -> tuple[int, str]:
    rc = cli_main(argv)
    err = capsys.readouterr().err
    return rc, err


def _check_one_line(rc: int, err: str, path: Path, label: str) -> None:
    lines = [ln for ln in err.strip().splitlines() if "error:" in ln]
    assert rc == 2, (label, rc, err[-1500:])
    assert len(lines) == 1 and str(path) in lines[0], (label, err[-1500:])
    assert "Traceback" not in err, (label, err[-1500:])


def test_corrupt_checkpoint_clear_error(reference, tmp_path, capsys):
    """Bad checkpoints (empty, truncated, text, zeros, 12 random byte flips) → exit 2, one line
    naming the file — or, for a flip in ignored zip metadata, a normal run on intact arrays."""
    overlay, ref_run, _, _ = reference
    data = (ref_run / "checkpoint.npz").read_bytes()
    rng = np.random.default_rng(6)
    tried = refused = 0
    for i, (label, bad) in enumerate(_corruptions(data, rng, 12)):
        run_dir = tmp_path / f"run{i}"
        shutil.copytree(ref_run, run_dir)
        (run_dir / "complete.json").unlink()
        (run_dir / "checkpoint.npz").write_bytes(bad)
        rc, err = _run_cli(_simulate_argv(overlay, run_dir), capsys)
        tried += 1
        if rc == 0:  # flip in a field numpy/zipfile ignore: the arrays and their SHA-256 are intact
            assert label.startswith("byte"), (label, err[-1500:])
            continue
        _check_one_line(rc, err, run_dir / "checkpoint.npz", label)
        refused += 1
    print(f"\ncheckpoint: {tried} bad inputs, {refused} refused with one line, {tried - refused} harmless")
    assert refused >= 7


def test_corrupt_checkpoint_from_a_subprocess(reference, tmp_path):
    """The same through a real `surfsph simulate` process: exit code 2 and one stderr line."""
    overlay, ref_run, _, _ = reference
    run_dir = tmp_path / "run"
    shutil.copytree(ref_run, run_dir)
    ck = run_dir / "checkpoint.npz"
    ck.write_bytes(ck.read_bytes()[: ck.stat().st_size // 2])
    proc = _surfsph(_simulate_argv(overlay, run_dir))
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = proc.stderr.strip().splitlines()
    assert lines[-1].startswith("surfsph simulate: error: checkpoint ") and str(ck) in lines[-1], lines[-1]
    assert "Traceback" not in proc.stderr


def test_corrupt_probe_segment_clear_error(reference, tmp_path, capsys):
    """Bad probe segments (empty, truncated, text, zeros, 12 random byte flips, a missing and a
    duplicated segment) → `surfsph extract` exits 2 with one line naming the file or directory."""
    overlay, ref_run, ref, _ = reference
    segs = sorted((ref_run / "probes").glob("seg_*.npz"))
    victim = segs[len(segs) // 2]
    data = victim.read_bytes()
    rng = np.random.default_rng(7)
    tried = refused = 0
    for i, (label, bad) in enumerate(_corruptions(data, rng, 12)):
        run_dir = tmp_path / f"run{i}"
        shutil.copytree(ref_run, run_dir)
        target = run_dir / "probes" / victim.name
        target.write_bytes(bad)
        rc, err = _run_cli(_extract_argv(overlay, run_dir, tmp_path / f"out{i}"), capsys)
        tried += 1
        if rc == 0:
            assert label.startswith("byte"), (label, err[-1500:])
            _assert_same(ref, _probe_data(tmp_path / f"out{i}"), label)  # the data must be intact
            continue
        _check_one_line(rc, err, target, label)
        refused += 1
    # a missing segment (gap) and an extra copy under another name (overlap)
    for label in ("gap", "overlap"):
        run_dir = tmp_path / label
        shutil.copytree(ref_run, run_dir)
        seg = run_dir / "probes" / victim.name
        if label == "gap":
            seg.unlink()
        else:
            shutil.copy2(seg, run_dir / "probes" / f"seg_{int(victim.stem[4:]) + 1:08d}.npz")
        rc, err = _run_cli(_extract_argv(overlay, run_dir, tmp_path / f"out_{label}"), capsys)
        tried += 1
        assert rc == 2 and "Traceback" not in err, (label, err[-1500:])
        assert str(run_dir / "probes") in err, (label, err)
        refused += 1
    print(f"\nprobe segment: {tried} bad inputs, {refused} refused with one line, {tried - refused} harmless")
    assert refused >= 9


# =========================================================================== full disk
class _OsWithFullDisk:
    """``os`` as seen by surfsph.atomic, with ``replace`` failing like a full disk."""

    def __getattr__(self, name):
        return getattr(os, name)

    @staticmethod
    def replace(src, dst):
        raise OSError(errno.ENOSPC, "No space left on device")


def _full_disk_replace(monkeypatch):
    monkeypatch.setattr(atomic, "os", _OsWithFullDisk())


def _full_disk_open(monkeypatch):
    def bad_open(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(atomic, "open", bad_open, raising=False)


@pytest.mark.parametrize("fault", [_full_disk_replace, _full_disk_open], ids=["os.replace", "open"])
def test_full_disk_keeps_the_previous_file(tmp_path, monkeypatch, fault):
    target = tmp_path / "result.txt"
    atomic.write_text_atomic(target, "earlier result\n")
    fault(monkeypatch)
    with pytest.raises(OutputError) as info:
        atomic.write_text_atomic(target, "new result\n")
    msg = str(info.value)
    assert str(target) in msg and "disk full" in msg and "earlier results left intact" in msg, msg
    assert target.read_text() == "earlier result\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.txt"], "temporary file left behind"


def test_full_disk_during_a_run_keeps_the_last_checkpoint(tmp_path, monkeypatch, single_thread, physics):
    """A run whose checkpoint write hits a full disk stops with OutputError; the previous checkpoint
    is intact (loads, passes its checksum) and a new process resumes from it to the same state as an
    uninterrupted run."""
    from surfsph.sph import runner
    from surfsph.sph.checkpoint import load_checkpoint
    from surfsph.stability import build_dambreak

    ck = tmp_path / "checkpoint.npz"
    t_end = 0.01
    sim = build_dambreak(physics, a_over_dx=10)
    assert not runner.run(sim, t_end, checkpoint_path=ck, config_hash="h", stop_at_step=40,
                          progress_interval_wall_s=1e9)
    before = ck.read_bytes()
    state = load_checkpoint(ck, "h")
    _full_disk_replace(monkeypatch)
    with pytest.raises(OutputError, match=r"checkpoint\.npz: disk full"):
        runner.run(sim, t_end, checkpoint_path=ck, config_hash="h", progress_interval_wall_s=1e9,
                   checkpoint_interval_wall_s=0.0)
    monkeypatch.undo()
    assert ck.read_bytes() == before and [p.name for p in tmp_path.iterdir()] == ["checkpoint.npz"]
    resumed = build_dambreak(physics, a_over_dx=10)
    assert runner.resume_if_possible(resumed, ck, "h") and resumed.step == int(state["step"])
    runner.run(resumed, t_end, progress_interval_wall_s=1e9)
    straight = build_dambreak(physics, a_over_dx=10)
    runner.run(straight, t_end, progress_interval_wall_s=1e9)
    np.testing.assert_array_equal(resumed.pos, straight.pos)
    np.testing.assert_array_equal(resumed.rho, straight.rho)


def test_full_disk_stability_table_keeps_earlier_results(tmp_path, monkeypatch):
    from surfsph.stability import CSV_FIELDS, read_csv, write_csv

    rows = [{k: "" for k in CSV_FIELDS} | {"run_id": "000_tank", "scene": "tank", "outcome": "stable_accurate"}]
    path = tmp_path / "stability.csv"
    write_csv(rows, path)
    _full_disk_replace(monkeypatch)
    with pytest.raises(OutputError, match="stability.csv: disk full"):
        write_csv(rows * 2, path)
    assert [r["run_id"] for r in read_csv(path)] == ["000_tank"]


def _bathymetry_written(tmp_path):
    """Run `surfsph bathymetry` once into tmp_path; (its argv, the bathymetry.nc path, its bytes)."""
    overlay = _write_overlay(tmp_path)
    out, fig = tmp_path / "bathymetry.nc", tmp_path / "bathymetry.png"
    argv = ["bathymetry", "--config", str(CONFIG), "--config", str(overlay), "--case", CASE,
            "--output", str(out), "--figure", str(fig)]
    ok = _surfsph(argv)
    assert ok.returncode == 0, ok.stderr[-2000:]
    return argv, out, out.read_bytes()


def test_full_disk_from_the_cli_exits_4(tmp_path):
    """`surfsph bathymetry` writing onto a full disk (os.replace raising ENOSPC in surfsph.atomic):
    exit code 4, one line naming the file, the earlier bathymetry.nc untouched."""
    argv, out, before = _bathymetry_written(tmp_path)
    code = ("import errno, os, sys, surfsph.atomic as a\n"
            "class O:\n"
            "    def __getattr__(self, n): return getattr(os, n)\n"
            "    @staticmethod\n"
            "    def replace(s, d): raise OSError(errno.ENOSPC, 'No space left on device')\n"
            "a.os = O()\n"
            "from surfsph.cli import main\n"
            f"sys.exit(main({argv!r}))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV)
    assert proc.returncode == 4, proc.stderr[-2000:]
    line = proc.stderr.strip().splitlines()[-1]
    assert line.startswith("surfsph bathymetry: error: cannot write ") and "disk full" in line, line
    assert "Traceback" not in proc.stderr
    assert out.read_bytes() == before


def test_a_failed_write_inside_the_netcdf_library_exits_4(tmp_path):
    """A real write failure inside netCDF4/HDF5 (no mock): `surfsph bathymetry` under a file-size
    limit (RLIMIT_FSIZE) below the size of its bathymetry.nc, so the library's own write() fails
    and it raises RuntimeError("NetCDF: HDF error"), not OSError.  Exit code 4, one line naming the
    file, no traceback, the earlier bathymetry.nc untouched and no temporary file left."""
    import resource
    import signal

    argv, out, before = _bathymetry_written(tmp_path)
    limit = len(before) // 2

    def limit_file_size():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # write() then fails with EFBIG
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    proc = _surfsph(argv, preexec_fn=limit_file_size)
    assert proc.returncode == 4, proc.stderr[-2000:]
    line = proc.stderr.strip().splitlines()[-1]
    assert line.startswith(f"surfsph bathymetry: error: cannot write {out}: the netCDF library failed"), line
    assert "Traceback" not in proc.stderr
    assert out.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bathymetry.nc", "bathymetry.png", "faults.yaml"]


# =========================================================================== config fuzzing
def _leaf_paths(obj, path=()):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _leaf_paths(v, (*path, k))
    elif isinstance(obj, list):
        yield path
        for i, v in enumerate(obj):
            yield from _leaf_paths(v, (*path, i))
    else:
        yield path


_RAW = read_yaml(CONFIG)
_STAB_PATHS = [p for p in _leaf_paths({"stability": _RAW["stability"]}) if p] + [("physics", "cfl_factor"),
                                                                                ("physics", "integrator")]
_scalar = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8),
                    st.sampled_from(["tank", "dambreak", "flume", "verlet", "cfl_factor", "integrator"]))
_value = st.recursive(_scalar, lambda kids: st.one_of(st.lists(kids, max_size=3),
                                                      st.dictionaries(st.text(max_size=6), kids, max_size=3)),
                      max_leaves=6)
FUZZ_EXAMPLES = 200
_SCHEMA = load_schema()  # parsed once (the pure-Python YAML parse of the schema is ~0.1-0.25 s)


@settings(max_examples=FUZZ_EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.sampled_from(_STAB_PATHS), _value), min_size=1, max_size=3))
def test_fuzz_stability_section_only_config_errors(mutations):
    """Random values at random keys of `stability:` (and the physics keys the envelope checks):
    validate_config raises ConfigError with one line, or returns a config whose sweep plans."""
    import warnings

    from surfsph.stability import plan_runs

    cfg = copy.deepcopy(_RAW)
    for path, value in mutations:
        node = cfg
        try:
            for k in path[:-1]:
                node = node[k]
            node[path[-1]] = value
        except (KeyError, IndexError, TypeError):
            continue
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out = validate_config(cfg, copy.deepcopy(_SCHEMA))
    except ConfigError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    specs = plan_runs(out["stability"], out["physics"])
    assert all(s["scene"] in ("tank", "dambreak", "flume") for s in specs)


def test_every_single_bit_flip_of_a_segment_is_refused_or_harmless(tmp_path):
    """Exhaustive single-bit flips of a small probe segment: each is refused with DataError naming
    the file, or reads back the original arrays (a flip in zip metadata that numpy ignores)."""
    from surfsph.errors import DataError
    from surfsph.probes import read_segment, write_segment

    path = tmp_path / "probes" / "seg_00000000.npz"
    path.parent.mkdir()
    times, samples = np.array([0.0, 0.1]), np.arange(36, dtype=np.float32).reshape(2, 3, 6)
    write_segment(path, 0, times, samples)
    data = path.read_bytes()
    outcomes = {"refused": 0, "harmless": 0, "other": []}
    for off in range(len(data)):
        for bit in range(8):
            b = bytearray(data)
            b[off] ^= 1 << bit
            path.write_bytes(bytes(b))
            try:
                first, t, s = read_segment(path, 3)
            except DataError as exc:
                assert str(path) in str(exc)
                outcomes["refused"] += 1
                continue
            except Exception as exc:  # noqa: BLE001 - what the test is looking for
                outcomes["other"].append((off, bit, type(exc).__name__))
                continue
            assert first == 0 and np.array_equal(t, times) and np.array_equal(s, samples), (off, bit)
            outcomes["harmless"] += 1
    print(f"\nsegment bit flips: {8 * len(data)} tried, {outcomes['refused']} refused, "
          f"{outcomes['harmless']} harmless, {len(outcomes['other'])} other exceptions")
    assert not outcomes["other"], outcomes["other"][:5]
