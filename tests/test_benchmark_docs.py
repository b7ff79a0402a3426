"""The README's solver-benchmark table is benchmarks/bench_table.py's rendering of the committed
benchmark files, so every figure in it is one that bench_solver.py printed."""

from __future__ import annotations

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
