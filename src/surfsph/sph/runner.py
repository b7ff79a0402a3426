"""The run loop: stepping to t_end with samples, checkpoints, diagnostics and progress.

Restartable: checkpoints are taken right after a neighbour rebuild (so a restart, which rebuilds,
continues bitwise identically with the same thread count), at least every
``checkpoint_interval_wall_s`` of wall time and at the end.  Samplers are flushed before each
checkpoint, so the checkpoint's ``next_sample_index`` is exactly what is on disk.
"""

from __future__ import annotations

import csv
import logging
import os
import signal
import threading
import time as _time
from pathlib import Path

from .checkpoint import load_checkpoint, save_checkpoint
from .solver import ProgressReporter, Simulation

log = logging.getLogger("surfsph.solver")

DIAGNOSTIC_FIELDS = ("step", "time_s", "dt_s", "n_fluid", "n_fixed_boundary", "n_moving_boundary", "mach",
                     "density_min_kg_m3", "density_max_kg_m3", "kinetic_energy_j", "potential_energy_j",
                     "total_mass_kg", "total_volume_m3", "n_rebuilds")


class DiagnosticsLog:
    """Append-only CSV of solver diagnostics; on restart rows after the checkpoint's step are dropped."""

    def __init__(self, path: str | Path | None):
        self.path = Path(path) if path else None

    def truncate_after(self, step: int) -> None:
        if not self.path or not self.path.exists():
            return
        with open(self.path, newline="") as fh:
            rows = [r for r in csv.DictReader(fh) if r.get("step", "").isdigit() and int(r["step"]) <= step]
        tmp = self.path.with_suffix(".csv.tmp")
        with open(tmp, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=DIAGNOSTIC_FIELDS)
            w.writeheader()
            w.writerows(rows)
        os.replace(tmp, self.path)

    def write(self, row: dict) -> None:
        if not self.path:
            return
        new = not self.path.exists()
        with open(self.path, "a", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=DIAGNOSTIC_FIELDS, extrasaction="ignore")
            if new:
                w.writeheader()
            w.writerow(row)


def resume_if_possible(sim: Simulation, checkpoint_path: str | Path | None, config_hash: str,
                       diagnostics: DiagnosticsLog | None = None) -> bool:
    """Restore ``sim`` from its checkpoint when one exists (refusing a corrupt or mismatched one)."""
    if not checkpoint_path or not Path(checkpoint_path).exists():
        for sampler in sim.samplers:
            sampler.resume(0)
        return False
    state = load_checkpoint(checkpoint_path, config_hash)
    try:
        sim.restore(state)
    except (KeyError, ValueError) as exc:
        from ..errors import DataError
        raise DataError(f"checkpoint {checkpoint_path} does not match this scene ({exc}); delete it to "
                        f"start the run from the beginning") from None
    for sampler in sim.samplers:
        sampler.resume(sim.next_sample_index)
    if diagnostics:
        diagnostics.truncate_after(sim.step)
    log.info("resumed from %s at t = %.4f s, step %d, sample %d", checkpoint_path, sim.time_s, sim.step,
             sim.next_sample_index)
    return True


def write_checkpoint(sim: Simulation, checkpoint_path, config_hash: str) -> None:
    """Flush the samplers, then save the state (both timed as the run's "checkpoints" phase)."""
    started = _time.perf_counter()
    for sampler in sim.samplers:
        sampler.flush()
    save_checkpoint(checkpoint_path, sim.state(), config_hash)
    sim.spent("checkpoints", started)


def _write_diagnostics(sim: Simulation, diagnostics: DiagnosticsLog) -> None:
    started = _time.perf_counter()
    diagnostics.write(sim.diagnostics())
    sim.spent("diagnostics", started)


def time_by_phase(sim: Simulation, wall_s: float) -> dict:
    """Where a run's ``wall_s`` went: ``{"wall_s", "seconds", "share", "calls"}`` over RUN_PHASES
    plus "other" (the wall time outside them), from the simulation's timers since the run began."""
    seconds = {k: float(v) for k, v in sim.wall_by_phase_s.items()}
    seconds["other"] = max(wall_s - sum(seconds.values()), 0.0)
    return {"wall_s": wall_s, "seconds": seconds,
            "share": {k: v / wall_s if wall_s > 0 else 0.0 for k, v in seconds.items()},
            "calls": dict(sim.calls_by_phase)}


def _log_time_by_phase(split: dict) -> None:
    parts = [f"{k.replace('_', ' ')} {100.0 * v:.1f} %" for k, v in
             sorted(split["share"].items(), key=lambda kv: -kv[1]) if v >= 0.0005]
    log.info("where the %.0f s went: %s", split["wall_s"], ", ".join(parts))


def run(sim: Simulation, t_end_s: float, *, checkpoint_path=None, config_hash: str = "",
        checkpoint_interval_wall_s: float = 900.0, diagnostics: DiagnosticsLog | None = None,
        diagnostics_interval_steps: int = 200, progress_interval_wall_s: float = 30.0,
        stop_after_wall_s: float | None = None, stop_at_step: int | None = None) -> bool:
    """Advance ``sim`` to ``t_end_s``.  Returns True when t_end was reached.

    ``stop_after_wall_s`` / ``stop_at_step`` end the call early (after a checkpoint) — used by tests
    and by batch systems with wall-time limits.  SIGTERM and SIGINT (a batch system's time limit,
    Ctrl-C) do the same at the next neighbour rebuild (at most ~10 steps later): the run checkpoints,
    flushes its samples and returns False with ``sim.stop_reason`` set.  Without a checkpoint path,
    or at a second signal, KeyboardInterrupt is raised at once.
    """
    received = []

    def _on_signal(signum, frame):  # noqa: ARG001
        if received or not checkpoint_path:
            # a second signal, or nothing to checkpoint to: stop at once (the last checkpoint stays valid)
            raise KeyboardInterrupt
        received.append(signal.Signals(signum).name)
        log.warning("%s received: checkpointing at the next neighbour rebuild, then stopping", received[0])

    previous = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGTERM, signal.SIGINT):
            previous[sig] = signal.signal(sig, _on_signal)
    try:
        return _run(sim, t_end_s, checkpoint_path, config_hash, checkpoint_interval_wall_s, diagnostics,
                    diagnostics_interval_steps, progress_interval_wall_s, stop_after_wall_s, stop_at_step,
                    received)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _run(sim, t_end_s, checkpoint_path, config_hash, checkpoint_interval_wall_s, diagnostics,
         diagnostics_interval_steps, progress_interval_wall_s, stop_after_wall_s, stop_at_step, received):
    sim.stop_reason = None
    sim.reset_phase_timers()
    sim.run_time_by_phase = None
    run_started = _time.monotonic()
    progress = ProgressReporter(t_end_s, progress_interval_wall_s, start_step=sim.step, start_time_s=sim.time_s)
    eps = 1e-12 * max(1.0, t_end_s)
    if sim.samplers and sim.sample_interval_s and sim.time_s >= sim.next_sample_time() - eps:
        sim.sample_now()
    if diagnostics and sim.step == 0:
        diagnostics.truncate_after(-1)
        _write_diagnostics(sim, diagnostics)
    started = last_checkpoint = _time.monotonic()
    while sim.time_s < t_end_s - eps:
        rebuilt = sim.begin_step()
        if rebuilt and checkpoint_path:
            now = _time.monotonic()
            stop_now = ((stop_after_wall_s is not None and now - started >= stop_after_wall_s)
                        or (stop_at_step is not None and sim.step >= stop_at_step) or bool(received))
            if now - last_checkpoint >= checkpoint_interval_wall_s or stop_now:
                write_checkpoint(sim, checkpoint_path, config_hash)
                last_checkpoint = now
                log.info("checkpoint at t = %.4f s, step %d", sim.time_s, sim.step)
            if stop_now:
                sim.stop_reason = received[0] if received else "requested"
                _finish_timing(sim, run_started)
                return False
        sim.advance(t_end_s)
        if sim.sample_interval_s and sim.time_s >= sim.next_sample_time() - eps:
            sim.sample_now()
        if diagnostics and sim.step % diagnostics_interval_steps == 0:
            _write_diagnostics(sim, diagnostics)
        progress(sim)
    if diagnostics:
        _write_diagnostics(sim, diagnostics)
    if checkpoint_path:
        sim.rebuild()
        write_checkpoint(sim, checkpoint_path, config_hash)
    else:
        for sampler in sim.samplers:
            sampler.flush()
    progress(sim, force=True)
    _finish_timing(sim, run_started)
    return True


def _finish_timing(sim: Simulation, run_started: float) -> None:
    """Keep the run's time by phase on ``sim.run_time_by_phase`` (time_by_phase) and log it."""
    sim.run_time_by_phase = time_by_phase(sim, _time.monotonic() - run_started)
    _log_time_by_phase(sim.run_time_by_phase)
