"""The README's solver-benchmark table is benchmarks/bench_table.py's rendering of the committed
benchmark files, so every figure in it is one that bench_solver.py printed; and the benchmark
scripts report a variant that goes unstable instead of stopping there."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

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


def test_bench_table_refuses_no_arguments():
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_table.py")], capture_output=True,
                         text=True)
    assert out.returncode == 2 and "bench_table.py" in out.stderr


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
