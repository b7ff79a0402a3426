"""The neighbour-list rebuild with the list fill's rows dealt to the threads in 64-row blocks
(``neighbours._fill_chunk``, the solver's) against Numba's contiguous split of the same prange (the
schedule before the twenty-seventh session), alternated in one process on one state (issue 7).

Both schedules call the same per-row scan (``neighbours._scan_cells``) and write each row to its own
buffer row, so the lists must be identical: the benchmark checks that.  The state: the case built as
bench_solver.py builds it, advanced 3 steps, then every fluid particle displaced by up to 0.15 dx per
direction (seeded; a lattice repeats one neighbour pattern, a flow does not).  Then ``--rounds``
rounds, each timing one whole ``Simulation.rebuild`` (counting sort, reorder, fluid and boundary
lists) per schedule and thread count (1 and 2), after one untimed rebuild with the same schedule.

One JSON line per case: the median rebuild [ms] per schedule and thread count, every round, the
contiguous schedule's median over the dealt one's (> 1: dealt faster), 2/1 threads per schedule,
and whether the lists are identical.

    PYTHONPATH=src python benchmarks/bench_list_fill.py [--cases dambreak50000 dambreak200000 test3] [--rounds 5]

Cases: dambreak<N> (bench_solver.py's 3D AV dam break with particle walls, ≈ N fluid particles)
and test3 (the 0.04 m Drønen scene with methods.md's defaults: SPS, particle walls).  Run nothing
else beside it: the 2-thread figure needs both cores.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "benchmarks"))

import numba  # noqa: E402
import numpy as np  # noqa: E402
from numba import njit, prange  # noqa: E402

from surfsph.sph import neighbours  # noqa: E402

JITTER_DX = 0.15


@njit(parallel=True)
def contiguous_fill(points, first, last, others, other_cell_start, origin, cell_size, shape, radius2, self_mode,
                    buffer, counts, n_threads):
    """The reference schedule: ``prange`` over the chunk's rows, split by Numba into contiguous parts
    (``n_threads`` unused; same signature and scans as ``neighbours._fill_chunk``)."""
    capacity = buffer.shape[1] - 1
    for row in prange(last - first):
        if self_mode == 3:
            # a fresh scratch row per row (the reference only), wide enough for any boundary list of the
            # benchmark's cases (≈ 400 at most); a longer one would show as lists that differ
            raw = np.empty((1, 4097), dtype=np.int32)
            count = neighbours._scan_cells(first + row, points, others, other_cell_start, origin, cell_size,
                                           shape, radius2, 0, raw, 0, 4096)
            counts[row] = neighbours._encode_runs(raw, count, buffer, row, capacity)
        else:
            counts[row] = neighbours._scan_cells(first + row, points, others, other_cell_start, origin, cell_size,
                                                 shape, radius2, self_mode, buffer, row, capacity)


def build_case(case: str):
    from bench_solver import _physics, build_dambreak, build_scene

    if case.startswith("dambreak"):
        return build_dambreak(3, int(case[len("dambreak"):]), _physics("av", "particles", "prepass"))
    sim, _ = build_scene(0.04, _physics("sps", "particles", "prepass"), tempfile.mkdtemp(prefix="bench_probes_"))
    return sim


def measure(case: str, rounds: int) -> dict:
    sim = build_case(case)
    for _ in range(3):
        sim.begin_step()
        sim.advance(1e9)
    rng = np.random.default_rng(1)
    sim.pos += rng.uniform(-JITTER_DX, JITTER_DX, sim.pos.shape) * sim.settings.particle_spacing_m
    sim.rebuild()
    dealt_fill = neighbours._fill_chunk
    schedules = (("contiguous", contiguous_fill), ("dealt", dealt_fill))
    times: dict[str, list[float]] = {}
    lists = []
    try:
        for i_round in range(rounds):
            for threads in (1, 2):
                numba.set_num_threads(threads)
                for name, fill in schedules:
                    neighbours._fill_chunk = fill
                    sim.rebuild()
                    t0 = time.perf_counter()
                    sim.rebuild()
                    times.setdefault(f"{name}_{threads}", []).append(time.perf_counter() - t0)
                    if i_round == 0:
                        lists.append((sim.ff_start.copy(), sim.ff_index.copy(), sim.fb_start.copy(),
                                      sim.fb_index.copy()))
    finally:
        neighbours._fill_chunk = dealt_fill
    identical = all(all(np.array_equal(a, b) for a, b in zip(lists[0], other)) for other in lists[1:])
    med = {key: statistics.median(v) for key, v in times.items()}
    return {"case": case, "n_fluid": sim.n_fluid, "n_boundary": int(sim.fixed_pos.shape[0]),
            "jitter_dx": JITTER_DX, "rounds": rounds,
            "rebuild_ms_median": {k: round(v * 1e3, 2) for k, v in med.items()},
            "rebuild_ms_rounds": {k: [round(x * 1e3, 2) for x in v] for k, v in times.items()},
            "contiguous_over_dealt_1_thread": round(med["contiguous_1"] / med["dealt_1"], 3),
            "contiguous_over_dealt_2_threads": round(med["contiguous_2"] / med["dealt_2"], 3),
            "threads_2_over_1": {name: round(med[f"{name}_1"] / med[f"{name}_2"], 3) for name, _ in schedules},
            "lists_identical": bool(identical)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", nargs="+", default=["dambreak50000", "dambreak200000", "test3"],
                    help="dambreak<N> (N fluid particles, 1 000 to 5 000 000) and/or test3")
    ap.add_argument("--rounds", type=int, default=5, help="alternating rounds (default 5, at least 1)")
    args = ap.parse_args()
    if args.rounds < 1:
        ap.error(f"--rounds {args.rounds}: must be at least 1")
    for case in args.cases:
        size = case[len("dambreak"):]
        if case != "test3" and not (case.startswith("dambreak") and size.isdigit()
                                    and 1_000 <= int(size) <= 5_000_000):
            ap.error(f"--cases {case!r}: allowed are test3 and dambreak<N> with N from 1000 to 5000000")
    if numba.config.NUMBA_NUM_THREADS < 2:
        ap.error(f"NUMBA_NUM_THREADS={numba.config.NUMBA_NUM_THREADS}: the 2-thread timing needs at least 2")
    failed = 0
    for case in args.cases:
        line = measure(case, args.rounds)
        failed += not line["lists_identical"]
        print(json.dumps(line), flush=True)
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
