"""The machine-speed reference (surfsph.machine_speed): a fixed workload whose pair count is the
lattice's own, timed without changing the caller's thread count.  No wall time is asserted."""

from __future__ import annotations

import math

import numba
import numpy as np

from surfsph.machine_speed import N_SIDE, reference_pair_ns, reference_simulation


def _pairs_within(points: np.ndarray, radius: float) -> int:
    """Unordered pairs of distinct points closer than ``radius``, by brute force in row chunks."""
    count = 0
    r2 = radius * radius
    for lo in range(0, points.shape[0], 1024):
        chunk = points[lo:lo + 1024]
        d2 = ((chunk[:, None, :] - points[None, :, :]) ** 2).sum(axis=2)
        rows = np.arange(lo, lo + chunk.shape[0])[:, None]
        count += int(np.count_nonzero((d2 < r2) & (np.arange(points.shape[0])[None, :] > rows)))
    return count


def test_the_reference_block_is_the_fixed_lattice_and_its_list_is_complete():
    sim = reference_simulation()
    s = sim.settings
    assert sim.n_fluid == N_SIDE**3
    # the half list holds every pair inside 2h + skin once (what the timing divides by)
    radius = s.support_radius_m + s.neighbour_skin_m
    assert int(sim.ff_start[-1]) == _pairs_within(sim.pos, radius * (1 - 1e-12))


def test_reference_timing_reports_positive_figures_and_restores_the_thread_count():
    before = numba.get_num_threads()
    out = reference_pair_ns(passes=2)
    assert numba.get_num_threads() == before
    assert out["particles"] == N_SIDE**3 and out["passes"] == 2
    assert math.isfinite(out["pair_ns"]) and out["pair_ns"] > 0.0
    assert out["pair_ns"] == 1e9 * out["pass_s"] / out["pairs"]


def test_cpu_shares_split_the_time_between_two_readings_by_kind():
    from surfsph.provenance import cpu_shares, cpu_times

    before = {"user": 100, "nice": 0, "system": 20, "idle": 500, "iowait": 5, "irq": 0, "softirq": 5, "steal": 10}
    after = {"user": 400, "nice": 0, "system": 40, "idle": 520, "iowait": 5, "irq": 0, "softirq": 15, "steal": 410}
    shares = cpu_shares(before, after)
    # Δ: busy 300 + 20 + 10 = 330, idle 20, iowait 0, steal 400; total 750
    assert shares == {"busy": 330 / 750, "idle": 20 / 750, "iowait": 0.0, "steal": 400 / 750}
    assert cpu_shares(None, after) is None and cpu_shares(before, before) is None
    now = cpu_times()
    if now is not None:  # Linux: the fields are /proc/stat's, counting up
        assert set(now) == set(before) and all(v >= 0 for v in now.values())


def test_progress_names_the_hypervisors_steal_time_when_it_is_large(monkeypatch, caplog):
    """A run slowed by its host (steal time) says so in its progress line; a quiet host adds nothing."""
    import logging
    from types import SimpleNamespace

    from surfsph.sph import solver

    readings = iter([
        {"user": 0, "nice": 0, "system": 0, "idle": 0, "iowait": 0, "irq": 0, "softirq": 0, "steal": 0},
        {"user": 60, "nice": 0, "system": 0, "idle": 0, "iowait": 0, "irq": 0, "softirq": 0, "steal": 40},
        {"user": 160, "nice": 0, "system": 0, "idle": 0, "iowait": 0, "irq": 0, "softirq": 0, "steal": 41},
    ])
    monkeypatch.setattr(solver, "cpu_times", lambda: next(readings))
    report = solver.ProgressReporter(1.0, 0.0)
    sim = SimpleNamespace(step=10, time_s=0.1, _last_dt=1e-3)
    with caplog.at_level(logging.INFO, logger="surfsph.solver"):
        report(sim, force=True)
        sim.step, sim.time_s = 20, 0.2
        report(sim, force=True)
    first, second = [r.getMessage() for r in caplog.records]
    assert first.endswith(", CPU steal 40 %")
    assert "steal" not in second  # 1 of 101 jiffies: below STEAL_REPORT_SHARE
