"""Running one case at one resolution: scene + probes + solver + checkpoints (rule ``simulate``).

Run directory layout: see docs/DESIGN.md ("Solver run directory").
"""

from __future__ import annotations

import json
import logging
import time
from datetime import datetime, timezone
from pathlib import Path

import numba

from . import __version__
from .atomic import write_text_atomic
from .config import config_hash
from .errors import DataError
from .machine_speed import reference_pair_ns
from .probes import ProbeLayout, ProbeSampler, build_layout
from .provenance import cpu_shares, cpu_times, git_revision, machine_description
from .scene import build_scene
from .sph import runner

log = logging.getLogger("surfsph.run")


def checkpoint_hash(case_cfg: dict, particle_spacing_m: float) -> str:
    """Hash of everything that shapes the solver state (not the run length or reporting rates),
    so that a checkpoint can be continued to a longer duration but never into a different scene."""
    run = case_cfg["run"]
    frag = {"case": {k: case_cfg.get(k) for k in ("crest_depth_m", "dimensions", "line_y_m")},
            "dx": particle_spacing_m, "geometry": case_cfg["geometry"], "waves": case_cfg["waves"],
            "physics": case_cfg["physics"], "probes": case_cfg["probes"],
            "probe_samples_per_period": run["probe_samples_per_period"], "version": __version__}
    return config_hash(frag)


#: One JSON line per finished invocation of a run (``record_invocation``).
INVOCATIONS_FILE = "invocations.jsonl"


def read_invocations(path) -> list[dict]:
    """The invocation records of ``path`` (``record_invocation``); [] when the file does not exist.
    A line that is not a JSON record with the fields the totals use is a DataError naming it."""
    path = Path(path)
    if not path.exists():
        return []
    records = []
    for k, line in enumerate(path.read_text().splitlines(), 1):
        try:
            rec = json.loads(line)
            float(rec["wall_s"]), float(rec["build_s"]), int(rec["step_start"]), int(rec["step_end"])
            float(rec["time_start_s"]), float(rec["time_end_s"])
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
            raise DataError(f"{path}: line {k} is not an invocation record ({type(exc).__name__}: {exc}); "
                            f"delete the file to start the run's cost record afresh") from None
        records.append(rec)
    return records


def record_invocation(path, earlier: list[dict], record: dict) -> dict:
    """Write ``earlier`` + ``record`` to ``path`` (one JSON line each, atomically) and return the
    totals over them: ``{"invocations", "wall_s", "build_s", "steps", "simulated_s"}``.

    An invocation is recorded when it ends by itself (done, ``--stop-after-wall``, SIGTERM/SIGINT);
    one killed outright (SIGKILL, power loss) leaves no record, and the next resumes from the last
    checkpoint, so the work it had done past that checkpoint is done again and its wall time is not
    in the totals.
    """
    records = [*earlier, record]
    write_text_atomic(path, "".join(json.dumps(r, default=str) + "\n" for r in records))
    return {"invocations": len(records),
            "wall_s": sum(float(r["wall_s"]) for r in records),
            "build_s": sum(float(r["build_s"]) for r in records),
            "steps": sum(int(r["step_end"]) - int(r["step_start"]) for r in records),
            "simulated_s": sum(float(r["time_end_s"]) - float(r["time_start_s"]) for r in records)}


def run_case(case_cfg: dict, particle_spacing_m: float, run_dir, *, duration_s: float,
             stop_after_wall_s: float | None = None) -> dict:
    """Build, resume if possible, and run a case to ``duration_s``; returns the run summary."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    invocations_path = run_dir / INVOCATIONS_FILE
    earlier_invocations = read_invocations(invocations_path)  # a bad file stops the run before it starts
    revision = git_revision()  # of the code that runs, read before the run (the tree may change during it)
    run_cfg = case_cfg["run"]
    period = case_cfg["waves"]["period_s"]
    sample_interval = period / run_cfg["probe_samples_per_period"]
    ckpt_hash = checkpoint_hash(case_cfg, particle_spacing_m)
    t_build = time.perf_counter()
    scene = build_scene(case_cfg, particle_spacing_m, sample_interval_s=sample_interval)
    sim = scene.simulation
    layout = build_layout(case_cfg, particle_spacing_m, scene.bed_fn, scene.still_water_level_m)
    layout_path = run_dir / "layout.npz"
    checkpoint_path = run_dir / "checkpoint.npz"
    if layout_path.exists():
        try:
            same = ProbeLayout.load(layout_path).digest() == layout.digest()
        except DataError:
            same = False
        if not same:
            if checkpoint_path.exists():
                raise DataError(f"{layout_path} does not match the configured probe layout but a checkpoint "
                                f"exists; delete {run_dir} to start this run again")
            layout.save(layout_path)
    else:
        layout.save(layout_path)
    counts = dict(scene.counts, probe_nodes=int(layout.n_nodes), probes=layout.summary(),
                  numba_threads=numba.get_num_threads(), checkpoint_hash=ckpt_hash)
    write_text_atomic(run_dir / "scene.json", json.dumps(counts, indent=2, default=str))
    log.info("scene %s dx %g m: %d fluid, %d fixed boundary, %d piston particles, %d probe nodes, c0 %.2f m/s",
             case_cfg["name"], particle_spacing_m, counts["n_fluid"], counts["n_fixed_boundary"],
             counts["n_piston"], counts["probe_nodes"], counts["reference_sound_speed_m_s"])
    for w in scene.piston.warnings:
        log.warning(w)
    sampler = ProbeSampler(layout, sim.grid, sim.settings.smoothing_length_m, run_dir,
                           run_cfg["segment_samples"], case_cfg["averaging"]["wet_threshold"])
    sim.add_sampler(sampler)
    diagnostics = runner.DiagnosticsLog(run_dir / "diagnostics.csv")
    resumed = runner.resume_if_possible(sim, checkpoint_path, ckpt_hash, diagnostics)
    if not resumed:
        earlier_invocations = []  # a fresh start: records of an earlier run in this directory do not count
    build_s = time.perf_counter() - t_build
    # the machine's speed now and at the end (machine_speed.py): wall times compare across days only through it
    reference_start = reference_pair_ns()
    log.info("machine speed: %.1f ns per reference pair (one thread, surfsph.machine_speed; compare runs by it)",
             reference_start["pair_ns"])
    step0, t_sim0 = sim.step, sim.time_s
    cpu_before = cpu_times()
    t0 = time.perf_counter()
    started_utc = datetime.now(timezone.utc)
    complete = runner.run(sim, duration_s, checkpoint_path=checkpoint_path, config_hash=ckpt_hash,
                          checkpoint_interval_wall_s=run_cfg["checkpoint_interval_wall_s"],
                          diagnostics=diagnostics, diagnostics_interval_steps=run_cfg["diagnostics_interval_steps"],
                          progress_interval_wall_s=run_cfg["progress_interval_wall_s"],
                          stop_after_wall_s=stop_after_wall_s)
    wall = time.perf_counter() - t0
    cpu_split = cpu_shares(cpu_before, cpu_times())  # the machine's CPU time over the run, by kind
    ended_utc = datetime.now(timezone.utc)
    reference_end = reference_pair_ns()
    log.info("machine speed at the end: %.1f ns per reference pair", reference_end["pair_ns"])
    reference = {"start": reference_start["pair_ns"], "end": reference_end["pair_ns"],
                 "pairs": reference_start["pairs"], "unit": "ns per listed pair, reference block, 1 thread"}
    steps = sim.step - step0
    n_particles = counts["n_fluid"]
    summary = {
        "case": case_cfg["name"], "particle_spacing_m": particle_spacing_m, "dimensions": scene.dim,
        "complete": bool(complete), "stopped_by": getattr(sim, "stop_reason", None), "resumed": resumed, "time_s": sim.time_s, "steps": sim.step,
        "samples": sim.next_sample_index, "sample_interval_s": sample_interval,
        "this_invocation": {"wall_s": wall, "build_s": build_s, "steps": steps,
                            "simulated_s": sim.time_s - t_sim0,
                            "wall_s_per_simulated_s": wall / max(sim.time_s - t_sim0, 1e-12),
                            "ns_per_particle_step": 1e9 * wall / max(steps * n_particles, 1),
                            "time_by_phase": sim.run_time_by_phase,
                            "reference_pair_ns": reference, "cpu_shares": cpu_split},
        "counts": counts, "surfsph_version": __version__, "git_revision": revision,
    }
    record = {"started_utc": started_utc.isoformat(timespec="seconds"),
              "ended_utc": ended_utc.isoformat(timespec="seconds"),
              "step_start": step0, "step_end": sim.step, "time_start_s": t_sim0, "time_end_s": sim.time_s,
              "wall_s": wall, "build_s": build_s, "numba_threads": counts["numba_threads"],
              "stopped_by": summary["stopped_by"], "complete": summary["complete"],
              "git_revision": summary["git_revision"], "machine": machine_description(),
              "reference_pair_ns": reference, "cpu_shares": cpu_split,
              "seconds_by_phase": (sim.run_time_by_phase or {}).get("seconds"),
              "calls_by_phase": (sim.run_time_by_phase or {}).get("calls")}
    summary["all_invocations"] = record_invocation(invocations_path, earlier_invocations, record)
    if complete:
        write_text_atomic(run_dir / "complete.json", json.dumps(summary, indent=2, default=str))
    return summary
