"""Markdown table of a bench_solver.py JSONL file (the README's "Solver benchmark" table).

Run: python benchmarks/bench_table.py docs/bench_solver_<date>.jsonl [more.jsonl ...]
Lines of several files are listed in order; summary and error lines are skipped (errors are
reported on stderr).  Files written since the thirty-second session carry the storage of the
fixed boundary particles' positions (``boundary_dtype``): a "wall positions" column after "walls"
then (none in the older tables, whose walls were float64).
"""

from __future__ import annotations

import json
import sys

PHASES = ("neighbour_build", "forces_fluid_fluid", "forces_fluid_boundary", "wall_images", "sps", "integration",
          "other")
HEADER = ("case", "physics", "walls", "SPS", "pair symmetry", "n fluid", "n boundary", "threads",
          "ns / particle-step", "M force-evals/s", "M pairs/s", "2/1 threads", "bytes / fluid particle",
          "neighbours (fluid + boundary)", "neighbour build", "fluid–fluid", "fluid–boundary", "wall images", "SPS pass",
          "integration", "other")


def row(d: dict, walls_dtype: bool = False) -> str:
    nb = d["neighbours_per_particle"]
    speedup = d.get("speedup_2_over_1_threads")
    walls = [d["walls"], d.get("boundary_dtype", "float64") if d["walls"] == "particles" else "—"]
    cells = [d["case"], d["physics"], *walls[:1 + walls_dtype], d.get("sps_coupling") or "—",
             "on" if d.get("pair_symmetry", False) else "off",
             f"{d['n_fluid']:,}", f"{d['n_boundary']:,}", str(d["threads"]),
             f"{d['ns_per_particle_step']:.0f}", f"{d['force_evaluations_per_s'] / 1e6:.2f}",
             f"{d['pair_interactions_per_s'] / 1e6:.0f}", f"{speedup:.2f}" if speedup else "",
             f"{d['bytes_per_particle']:.0f}", f"{nb['fluid']:.0f} + {nb['boundary']:.0f}"]
    # (files written before the mirror walls have no wall_images phase: 0)
    cells += [f"{100 * d['phase_share'].get(p, 0.0):.0f} %" for p in PHASES]
    return "| " + " | ".join(cells) + " |"


def main(paths: list[str]) -> int:
    if not paths:
        print(__doc__, file=sys.stderr)
        return 2
    results = []
    for path in paths:
        with open(path) as fh:
            for line in fh:
                if not line.startswith("{"):
                    continue
                d = json.loads(line)
                if "error" in d:
                    print(f"{path}: failed job {d}", file=sys.stderr)
                elif "case" in d:
                    results.append(d)
    walls_dtype = any("boundary_dtype" in d for d in results)
    header = HEADER[:3] + ("wall positions",) * walls_dtype + HEADER[3:]
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for d in results:
        print(row(d, walls_dtype))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
