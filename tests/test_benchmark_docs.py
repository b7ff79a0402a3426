"""The README's solver-benchmark table is benchmarks/bench_table.py's rendering of the committed
benchmark files, so every figure in it is one that bench_solver.py printed; and the benchmark
scripts report a variant that goes unstable instead of stopping there."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FILES = ["docs/bench_solver_2026-12-13_round_robin.jsonl", "docs/bench_solver_2026-12-13_dx0.02.jsonl",
         "docs/bench_solver_2026-12-13_3M.jsonl", "docs/bench_solver_2026-12-18_test3_mirror.jsonl"]


def test_readme_benchmark_table_is_the_rendered_jsonl():
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_table.py"), *FILES], cwd=ROOT,
                         capture_output=True, text=True, check=True)
    rows = [line for line in out.stdout.splitlines() if line.startswith("| dambreak") or line.startswith("| test3")]
    n_results = sum(1 for f in FILES for line in (ROOT / f).read_text().splitlines() if '"case"' in line)
    assert len(rows) == n_results > 0
    assert out.stdout in (ROOT / "README.md").read_text(), \
        "README table out of date: python benchmarks/bench_table.py " + " ".join(FILES)


@pytest.mark.parametrize("path", ["docs/bench_solver_2026-12-21_same_state_rounds.jsonl",
                                  "docs/bench_solver_2026-12-21_branchless_scan.jsonl",
                                  "docs/bench_solver_2026-12-23_branchless_pairs.jsonl",
                                  "docs/bench_solver_2026-12-24_dealt_list_fill.jsonl",
                                  "docs/bench_solver_2026-12-24_boundary_runs_scratch_row.jsonl",
                                  "docs/bench_solver_2026-12-24_three_colours.jsonl",
                                  "docs/bench_solver_2026-12-24_memory.jsonl",
                                  "docs/bench_solver_2026-12-24_float32_walls.jsonl"])
def test_readme_same_state_table_is_the_rendered_jsonl(path):
    """The twenty-fourth to thirty-second sessions' tables (both thread counts on the same steps) are
    the renderings of their files, and their 2-thread lines carry the rounds the median comes from."""
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_table.py"), path], cwd=ROOT,
                         capture_output=True, text=True, check=True)
    assert out.stdout in (ROOT / "README.md").read_text(), "README table out of date: bench_table.py " + path
    lines = [json.loads(line) for line in (ROOT / path).read_text().splitlines() if '"threads": 2' in line]
    assert lines and all(len(d["speedup_2_over_1_threads_rounds"]) == d["rounds"] == 3 for d in lines)


def test_bench_table_refuses_no_arguments():
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_table.py")], capture_output=True,
                         text=True)
    assert out.returncode == 2 and "bench_table.py" in out.stderr


def test_bench_solver_refuses_an_unknown_case_or_overlay_in_one_line(tmp_path):
    """--scene-cases names a case of config/config.yaml or of a --case-config overlay; an unknown
    name or a missing overlay is a usage error (exit 2) naming it, before any job runs."""
    bench = [sys.executable, str(ROOT / "benchmarks" / "bench_solver.py"), "--sizes", "--scenes"]
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    unknown = subprocess.run([*bench, "--scene-cases", "test3_mirror_sps5"], capture_output=True, text=True,
                             env=env, cwd=tmp_path)
    assert unknown.returncode == 2 and "unknown case 'test3_mirror_sps5'" in unknown.stderr
    assert not unknown.stdout
    missing = subprocess.run([*bench, "--scene-cases", "test3_mirror_sps5", "--case-config", "nosuch.yaml"],
                             capture_output=True, text=True, env=env, cwd=tmp_path)
    assert missing.returncode == 2 and "nosuch.yaml does not exist" in missing.stderr and not missing.stdout
    no_rounds = subprocess.run([*bench, "--rounds", "0"], capture_output=True, text=True, env=env, cwd=tmp_path)
    assert no_rounds.returncode == 2 and "--rounds 0" in no_rounds.stderr and not no_rounds.stdout


def test_wave_damping_records_an_unstable_variant_and_runs_the_rest():
    """A variant that goes unstable (C = 4: the first steps overshoot) is a line with the solver's
    message under "unstable"; the next variant still runs; the exit status says one failed."""

    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "wave_damping.py"), "--dx", "0.1", "--periods",
                          "2", "--variant", "boom", "cfl_factor=4.0", "--variant", "ok"], cwd=ROOT,
                         capture_output=True, text=True, env={**os.environ, "NUMBA_NUM_THREADS": "1"})
    lines = [json.loads(line) for line in out.stdout.splitlines()]
    assert out.returncode == 1, out.stderr[-2000:]
    assert [d["variant"] for d in lines] == ["boom", "ok"]
    assert "unstable at step" in lines[0]["unstable"] and "loss_per_period" not in lines[0]
    assert "unstable" not in lines[1] and 0.0 < lines[1]["b_max_per_period"][1] <= 1.05


def _readme_row(text: str, after: str, label: str) -> list[float]:
    """The numbers of the first README table row starting with ``label`` after the line ``after``."""
    tail = text[text.index(after):]
    row = next(line for line in tail.splitlines() if line.startswith(f"| {label} |"))
    return [float(c.replace("−", "-").replace("+", "")) for c in row.strip("|").split("|")[1:]]


def test_the_3d_reference_windows_file_is_the_readme_tables():
    """docs/test3_mirror_dx0.04_windows_readme.json (benchmarks/compare_windows.py's reference for
    the lost test3_mirror run) holds exactly the README's 3D table rows."""
    text = (ROOT / "README.md").read_text()
    ref = {w["name"]: w for w in json.loads((ROOT / "docs" / "test3_mirror_dx0.04_windows_readme.json").read_text())["windows"]}
    tables = {"w2p5_4": ("## The 0.04 m test 3* run in 3D",
                         "3D with mirror walls (`test3_mirror`, tenth session), y = 1.5 m", "3D with mirror walls, y = 3.5 m"),
              "w7_10": ("Twelfth session, two periods later", "3D mirror walls, y = 1.5 m", "3D mirror walls, y = 3.5 m"),
              "w11p5_14p5": ("Thirteenth session, four periods later", "3D mirror walls, y = 1.5 m",
                             "3D mirror walls, y = 3.5 m")}
    for name, (after, label_1, label_3) in tables.items():
        lines = {ln["y_m"]: ln for ln in ref[name]["lines"]}
        assert _readme_row(text, after, label_1) == lines[1.5]["mean_zero_upcrossing_height_m"], name
        assert _readme_row(text, after, label_3) == lines[3.5]["mean_zero_upcrossing_height_m"], name
    after = "Thirteenth session, four periods later"
    for y, label in ((1.5, "mean level [mm], 3D y = 1.5 m"), (3.5, "mean level [mm], 3D y = 3.5 m")):
        setup_mm = [round(1e3 * v, 1) for v in {ln["y_m"]: ln for ln in ref["w11p5_14p5"]["lines"]}[y]["setup_m"]]
        assert _readme_row(text, after, label) == setup_mm


def test_compare_windows_reads_a_means_file_and_its_differences(tmp_path):
    """compare_windows.py on a small means.nc: against its own windows file every difference is 0;
    a reference 0.01 m higher at one station gives ΔH = −0.01 m there and nowhere else; the line
    spread is |H(y1) − H(y2)|; a missing line is a one-line error."""
    import numpy as np
    import xarray as xr

    gx = np.array([0.5, 1.0, 0.5, 1.0])
    gy = np.array([1.5, 1.5, 3.5, 3.5])
    heights = np.array([[0.15, 0.12, 0.14, 0.10], [0.20, 0.18, 0.19, 0.18]])
    ds = xr.Dataset({"gauge_x": ("gauge", gx), "gauge_y": ("gauge", gy),
                     "window_name": ("window", np.array(["a", "b"])),
                     "window_start_s": ("window", [2.5, 7.0]), "window_end_s": ("window", [4.0, 10.0]),
                     "gauge_wave_height": (("window", "gauge"), heights),
                     "gauge_setup": (("window", "gauge"), 1e-3 * np.arange(8.0).reshape(2, 4))})
    means = tmp_path / "means.nc"
    ds.to_netcdf(means)
    script = [sys.executable, str(ROOT / "benchmarks" / "compare_windows.py"), str(means)]
    own = tmp_path / "own.json"
    subprocess.run([*script, "--write-json", str(own)], check=True, capture_output=True, text=True)
    out = subprocess.run([*script, "--reference", str(own)], check=True, capture_output=True, text=True).stdout
    rows = [json.loads(line) for line in out.splitlines()]
    assert [r["window"] for r in rows] == ["a", "b"]
    assert all(ln["max_abs_height_diff_m"] == 0 and ln["max_abs_setup_diff_m"] == 0 for r in rows for ln in r["lines"])
    assert rows[0]["run_line_spread_max_m"] == 0.02 and rows[0]["run_line_spread_mean_m"] == 0.015
    ref = json.loads(own.read_text())
    ref["windows"][1]["lines"][1]["mean_zero_upcrossing_height_m"][0] += 0.01
    shifted = tmp_path / "shifted.json"
    shifted.write_text(json.dumps(ref))
    out = subprocess.run([*script, "--reference", str(shifted)], check=True, capture_output=True, text=True).stdout
    b = [json.loads(line) for line in out.splitlines()][1]
    assert b["lines"][1]["height_diff_m"] == [-0.01, 0.0] and b["lines"][0]["max_abs_height_diff_m"] == 0
    bad = subprocess.run([*script, "--lines", "2.5"], capture_output=True, text=True)
    assert bad.returncode != 0 and "no gauge line at y = 2.5 m" in bad.stderr.strip().splitlines()[-1]
    (tmp_path / "text.nc").write_text("not netCDF\n")
    bad = subprocess.run([*script[:-1], str(tmp_path / "text.nc")], capture_output=True, text=True)
    assert bad.returncode == 2 and "cannot be read as netCDF" in bad.stderr.strip().splitlines()[-1], bad.stderr
    cut = subprocess.run([*script, "--reference", str(shifted), "--x-max", "0.7"], check=True, capture_output=True,
                         text=True).stdout
    b = [json.loads(line) for line in cut.splitlines()][1]
    assert b["lines"][1]["x_m"] == [0.5] and b["lines"][1]["height_diff_m"] == [-0.01]


def test_bench_revisions_refuses_an_unknown_revision_or_overlay_in_one_line(tmp_path):
    """benchmarks/bench_revisions.py names what is wrong in one line and exits non-zero, before it
    builds a scene: a revision git does not know, an overlay that does not exist."""
    bench = [sys.executable, str(ROOT / "benchmarks" / "bench_revisions.py")]
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    missing = subprocess.run([*bench, "--case-config", "nosuch.yaml"], capture_output=True, text=True, env=env,
                             cwd=tmp_path)
    assert missing.returncode == 2 and "--case-config nosuch.yaml: no such file" in missing.stderr
    assert not missing.stdout
    unknown = subprocess.run([*bench, "--case", "test3", "--against", "no-such-revision-here"], capture_output=True,
                             text=True, env=env, cwd=tmp_path)
    message = unknown.stderr.strip().splitlines()
    assert unknown.returncode != 0 and not unknown.stdout
    assert len(message) == 1 and message[0].startswith("bench_revisions: git rev-parse") and \
        "no-such-revision-here" in message[0]
    no_prepass = subprocess.run([*bench, "--dambreak", "300", "--physics", "av", "--timed", "prepass", "--steps", "0"],
                                capture_output=True, text=True, env=env, cwd=tmp_path)
    message = no_prepass.stderr.strip().splitlines()
    assert no_prepass.returncode != 0 and not no_prepass.stdout
    assert len(message) == 1 and "--timed prepass: dambreak3d_300_av_analytic has no SPS pre-pass" in message[0]


def test_bench_solver_times_both_thread_counts_on_the_same_steps():
    """bench_solver.py's worker times 1 and 2 threads in alternating rounds, each from the same saved
    state: every block advances the same steps from the same state, so every block of either line
    ends on the same step and the same simulated time to the bit (sums, and so dt, are independent
    of the thread count); timed one after the other they would end later and later."""
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), NUMBA_NUM_THREADS="2")
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_solver.py"), "--worker", "dambreak3d",
                          "3000", "av", "analytic", "prepass", "3", "on", "float64", "-", "2", "-"],
                         capture_output=True, text=True, env=env, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-2000:]
    lines = [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]
    assert [d["threads"] for d in lines] == [1, 2]
    assert all(d["rounds"] == 2 and len(d["step_s_rounds"]) == 2 for d in lines)
    ends = [tuple(end) for d in lines for end in d["block_end_step_and_time_s"]]
    assert len(ends) == 4 and len(set(ends)) == 1 and ends[0][0] > 0
    assert len(lines[1]["speedup_2_over_1_threads_rounds"]) == 2


@pytest.mark.parametrize("args, message", [(["--cases", "dambreak"], "--cases 'dambreak'"),
                                           (["--cases", "test4"], "--cases 'test4'"),
                                           (["--rounds", "0"], "--rounds 0")])
def test_bench_list_fill_refuses_bad_arguments_in_one_line(args, message):
    """bench_list_fill.py names the bad argument and what is allowed (exit 2) before building anything."""
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_list_fill.py"), *args],
                         capture_output=True, text=True)
    assert out.returncode == 2 and message in out.stderr and not out.stdout
