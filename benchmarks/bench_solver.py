"""Solver cost benchmark (issues 3 and 7): one JSON object per line per (case, physics, walls, threads).

Cases
  dambreak3d_<N>   3D dam break, column a × a × 2a at dx = 0.01 m, h = 1.3 dx, in a tank 3a long,
                   N ≈ 50k, 200k, 1M fluid particles ("--sizes" to change);
  test3_dx<dx>     the Drønen test-3 scene of config/config.yaml at particle spacing dx ("--scenes");
  <case>_dx0.04[_h<r>]  the same scene with the physics of a named case of config/config.yaml (its
                   overrides applied, e.g. test3_mirror; "--scene-cases"), at 0.04 m, optionally with
                   its kernel width set to h = r dx ("--smoothing-length-ratios"); cases defined in
                   an overlay need it named ("--case-config config/options_3d.yaml").
Physics variants
  av   artificial viscosity α = 0.01, no SPS (comparable to DualSPHysics' defaults);
  sps  the seed's set-up (laminar + SPS, no AV), SPS as a pre-pass ("prepass") or fused into the
       previous force pass ("lagged");
each with Monaghan–Kajtar boundary particles ("particles", the reference) and with the
pre-integrated walls ("analytic").

Every configuration runs in its own subprocess (its peak RSS is its own): build, warm up (Numba
compiles on first use; cache=True afterwards), then for 1 and 2 threads (numba.set_num_threads)
time ``steps`` full steps (begin_step + advance: two force evaluations with the predictor–corrector),
each thread count from the same saved state (so both time the same steps and rebuilds), and each
phase on its own:
  neighbour_build   Simulation.rebuild (counting sort, reorder, Verlet lists), per step = 1/interval;
  forces            pack_state + interactions, split into fluid–fluid and fluid–boundary (the
                    interactions run once with the boundary lists emptied);
  sps               the SPS pre-pass (0 when lagged: it is inside the forces);
  wall_images       (mirror walls) the images' share of the force pass (with them less without;
                    they are summed in the fluid pair loop), taken out of forces_fluid_boundary;
  integration       predictor + corrector; other = the rest of the measured step (checks, dt, moving
                    boundary, Shepard filter every 20 steps);
  probes            (scenes) one sample of the configured probe layout (sim.sample_now), reported
                    per node, as a share of one step, and scaled to 10^5 nodes.
Keys: case, dim, n_fluid, n_boundary, threads, dtype (storage precision of the packed record the pair
pass gathers; the state is float64), boundary_dtype (storage of the fixed boundary particles'
positions), integrator, physics, walls, sps_coupling,
pair_symmetry, particle_steps_per_s, force_evaluations_per_s (fluid particles × force evaluations / s over whole
steps), pair_interactions_per_s (ordered fluid–fluid pairs, i.e. each particle's neighbours inside
2h + skin, + fluid–boundary pairs, inside 2h + skin/2, × evaluations / s), pair_evaluations_per_s (pairs computed: with
pair symmetry each fluid pair once for both particles),
ns_per_particle_step, reference_pair_ns (the machine's speed at the job's start:
surfsph.machine_speed, ns per listed pair of a fixed 13 824-particle block on one thread) and
ns_per_particle_step_in_reference_pairs (the step's cost in those units, comparable across days),
bytes_per_particle (peak RSS above the compiled-code baseline / n_fluid, over
building the case and its whole steps, before the phase timings add the benchmark's own copies;
the kernel's peak mark is reset at the baseline, so a compile in the warm-up does not count:
peak_rss_since says whether it was; and a throwaway process runs each job's warm-up first, so the
measured one loads every kernel from Numba's cache: after a compile the freed compiler heap would
hold the simulation's first arrays and hide them from the RSS, 305 against 842 B per particle for
the 50k AV dam break measured cold and warm),
neighbours_per_particle, phase_share (of one step), phase_ns_per_particle_step, and
speedup_2_over_1_threads (the median over the rounds of the round's 1-thread step time over its
2-thread one: same process, same steps) and its rounds on the 2-thread line; rounds,
step_s_rounds and block_end_step_and_time_s (each timed block's last step and simulated time: the
same for every block) on every line.

Run: PYTHONPATH=src python benchmarks/bench_solver.py [--quick] [--sizes 50000 200000 1000000]
     [--scenes 0.04] [--steps 4]            (full default set ≈ 15 min on 2 cores)
Do not run while anything else runs: the 2-thread figure needs both cores.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def _reset_peak_rss() -> bool:
    """Reset the kernel's peak-RSS mark (VmHWM) to the current RSS: ``5`` into /proc/self/clear_refs
    (Linux >= 4.0, proc(5)).  Then the peak read later is the simulation's alone, not the Numba
    compiler's when the warm-up had to compile (a cold cache after a kernel edit).  False where the
    file cannot be written: the peak is then the process's lifetime peak (ru_maxrss)."""
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
        return True
    except OSError:
        return False


def _peak_rss_mb(reset: bool) -> float:
    """Peak RSS [MiB] since :func:`_reset_peak_rss` (VmHWM) or, without a reset, since the start."""
    if reset:
        with open("/proc/self/status") as fh:
            for row in fh:
                if row.startswith("VmHWM:"):
                    return int(row.split()[1]) / 1024.0
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _physics(variant: str, walls: str, coupling: str) -> dict:
    import yaml

    physics = yaml.safe_load(open(ROOT / "config" / "config.yaml"))["physics"]
    physics = copy.deepcopy(physics)
    physics["boundary_model"] = walls
    physics["sps"]["coupling"] = coupling
    if variant == "av":
        physics["sps"]["enabled"] = False
        physics["artificial_viscosity_alpha"] = 0.01
    return physics


def build_dambreak(dim: int, n_target: int, physics: dict):
    """Column a × (a) × 2a at dx = 0.01 holding ≈ n_target particles, in a tank 3a long."""
    import numpy as np

    from surfsph.sph import geometry
    from surfsph.sph.solver import Simulation, SolverSettings, Walls, hydrostatic_density

    dx = 0.01
    n_a = round((n_target / 2) ** (1 / dim))
    a = n_a * dx
    column = 2 * a
    s = SolverSettings.from_config(physics, dim, dx, depth_m=column, fall_height_m=column, still_water_level_m=column)
    db = dx / s.boundary_spacing_ratio
    top = 2.5 * a
    particles = s.boundary_model == "particles"
    if dim == 2:
        fluid = geometry.fill_fluid(dx, (0.0, a), column)
        bnd = geometry.box_walls_2d(db, 3 * a, top) if particles else np.zeros((0, 2))
        lo, hi = [-0.05, -0.05], [3 * a + 0.05, top + 0.05]
        planes = np.array([[0, 0, 0, 1.0], [0, 0, 1.0, 0], [3 * a, 0, -1.0, 0]])
    else:
        fluid = geometry.fill_fluid(dx, (0.0, a), column, y_range=(0.0, a))
        bnd = geometry.box_walls_3d(db, 3 * a, a, top) if particles else np.zeros((0, 3))
        lo, hi = [-0.05] * 3, [3 * a + 0.05, a + 0.05, top + 0.05]
        planes = np.array([[0, 0, 0, 0, 0, 1.0], [0, 0, 0, 1.0, 0, 0], [3 * a, 0, 0, -1.0, 0, 0],
                           [0, 0, 0, 0, 1.0, 0], [0, a, 0, 0, -1.0, 0]])
    rho = hydrostatic_density(fluid[:, -1], column, s)
    bnd = bnd.astype(s.boundary_position_dtype, copy=False)
    # handed over as scene.build_scene hands its arrays over (no second copy in the build)
    return Simulation(s, fluid, np.zeros_like(fluid), rho, rho * dx**dim, bnd, lo, hi, walls=Walls(planes=planes),
                      copy_inputs=False)


def build_scene(dx: float, physics: dict, probe_dir: str, case_name: str = "test3"):
    """The scene of case ``case_name`` of config/config.yaml (test 3 or a variant of it) at spacing
    dx, with this physics section, and its configured probe layout attached (samples go to
    ``probe_dir``; none is flushed while timing)."""
    from surfsph.config import case_config, load_config
    from surfsph.probes import ProbeSampler, build_layout
    from surfsph.scene import build_scene as scene_builder

    cfg = load_config(_config_files())
    case = case_config(cfg, case_name)
    case["physics"] = physics
    sample_interval = case["waves"]["period_s"] / case["run"]["probe_samples_per_period"]
    scene = scene_builder(case, dx, sample_interval_s=sample_interval)
    sim = scene.simulation
    layout = build_layout(case, dx, scene.bed_fn, scene.still_water_level_m)
    sampler = ProbeSampler(layout, sim.grid, sim.settings.smoothing_length_m, probe_dir, 64,
                           case["averaging"]["wet_threshold"])
    sim.add_sampler(sampler)
    sim.sample_interval_s = None  # timed separately below, not inside the steps
    return sim, int(layout.n_nodes)


def _timed(fn, reps):
    t0 = time.perf_counter()
    for _ in range(reps):
        fn()
    return (time.perf_counter() - t0) / reps


#: overlays (``--case-config``) on config/config.yaml for the --scene-cases jobs, passed to the workers
OVERLAYS_ENV = "SURFSPH_BENCH_CASE_CONFIGS"


def _config_files() -> list:
    """config/config.yaml and the --case-config overlays (in order, as ``surfsph --config`` takes them)."""
    extra = [p for p in os.environ.get(OVERLAYS_ENV, "").split(os.pathsep) if p]
    return [ROOT / "config" / "config.yaml", *extra]


def _case_physics(case_name: str) -> dict:
    """The physics section of a named case of the configuration, its overrides applied."""
    from surfsph.config import case_config, load_config

    return copy.deepcopy(case_config(load_config(_config_files()), case_name)["physics"])


#: steps of the tiny warm-up case: past a neighbour rebuild (every 10) and a Shepard filter (every 20),
#: so that every kernel a timed step calls is loaded before the RSS baseline
WARM_UP_STEPS = 21


def worker(case: str, size: float, variant: str, walls: str, coupling: str, steps: int,
           pair_symmetry: bool = True, record_precision: str = "float64",
           smoothing_length_ratio: float | None = None, rounds: int = 3,
           boundary_position_precision: str | None = None) -> list[dict]:
    """One job.  ``case``: "dambreak3d", "test3" or "scene:<case name>" (that case's physics; then
    ``variant``, ``walls`` and ``coupling`` are ignored and reported from the case)."""
    import numba

    from surfsph.sph import integrate

    scene_case = case[len("scene:"):] if case.startswith("scene:") else None
    if scene_case:
        physics = _case_physics(scene_case)
        variant = "case"
        walls = str(physics.get("boundary_model", "particles"))
        coupling = str(physics.get("sps", {}).get("coupling", "prepass"))
    else:
        physics = _physics(variant, walls, coupling)
    physics["pair_symmetry"] = pair_symmetry
    physics["record_precision"] = record_precision
    if boundary_position_precision is not None:
        physics["boundary_position_precision"] = boundary_position_precision
    if smoothing_length_ratio is not None:
        physics["smoothing_length_ratio"] = smoothing_length_ratio
    numba.set_num_threads(1)
    tiny = build_dambreak(3, 300, physics)  # load every compiled kernel first: RSS baseline excludes code
    for _ in range(WARM_UP_STEPS):
        tiny.begin_step()
        tiny.advance(10.0)
    del tiny
    from surfsph.machine_speed import reference_pair_ns

    # the machine's speed this minute (one thread; machine_speed.py), before the RSS baseline
    reference = reference_pair_ns()
    rss0 = _rss_mb()
    peak_reset = _reset_peak_rss()
    t_build = time.perf_counter()
    n_nodes = 0
    if case == "dambreak3d":
        sim = build_dambreak(3, int(size), physics)
        label = f"dambreak3d_{int(size)}"
    else:
        import tempfile
        sim, n_nodes = build_scene(float(size), physics, tempfile.mkdtemp(prefix="bench_probes_"),
                                   scene_case or "test3")
        label = f"{scene_case or 'test3'}_dx{size:g}"
        if smoothing_length_ratio is not None:
            label += f"_h{smoothing_length_ratio:g}"
    t_build = time.perf_counter() - t_build
    n = sim.n_fluid
    s = sim.settings
    t_end = 1e9
    for _ in range(2):  # warm-up (sizes the work arrays; leaves the lists fresh)
        sim.begin_step()
        sim.advance(t_end)
    if steps == 0:  # main's throwaway warm-up process: it compiled into the cache, nothing to time
        return []
    lines = []
    per_thread = {}
    # every thread count times the same steps from the same state, in ``rounds`` alternating rounds
    # (1, 2, 1, 2, ... threads; the median of each): the state right after a rebuild goes to a file
    # (not memory: the peak RSS below stays the simulation's) and every block but the first restores
    # it (Simulation.restore rebuilds identically).  A dam break speeds up and rebuilds more often as
    # it collapses, and this VM's speed drifts from one minute to the next: timed one after the
    # other, 2 threads would get later (costlier) steps and another minute's machine
    import statistics
    import tempfile

    import numpy as np

    sim.rebuild()
    snapshot_dir = tempfile.TemporaryDirectory(prefix="bench_state_")
    snapshot = {}
    for key, value in sim.state().items():  # one .npy per array: written from the array, no copy in memory
        snapshot[key] = os.path.join(snapshot_dir.name, f"{key}.npy")
        with open(snapshot[key], "wb") as fh:
            np.save(fh, value)
    last_dt = sim._last_dt
    thread_counts = sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)})
    step_times = {threads: [] for threads in thread_counts}
    block_end = {threads: [] for threads in thread_counts}  # (step, simulated time) each block ended at
    peak_steps_mb = None
    for i_round in range(rounds):
        for threads in thread_counts:
            numba.set_num_threads(threads)
            if i_round or threads != thread_counts[0]:
                sampled = sim.next_sample_index  # the probe timings' samples stay counted (the sampler's order)
                sim.restore({key: np.load(path, mmap_mode="r") for key, path in snapshot.items()})
                sim._last_dt = last_dt
                sim.next_sample_index = sampled
            sim.begin_step()
            sim.advance(t_end)
            t0 = time.perf_counter()
            for _ in range(steps):
                sim.begin_step()
                sim.advance(t_end)
            step_times[threads].append((time.perf_counter() - t0) / steps)
            block_end[threads].append([sim.step, sim.time_s])
            if peak_steps_mb is None:
                # the simulation's own peak (one thread): before any restore or the phase timings
                # below add the benchmark's copies
                peak_steps_mb = _peak_rss_mb(peak_reset)
    for threads in thread_counts:
        numba.set_num_threads(threads)
        per_step = statistics.median(step_times[threads])
        reps = max(2, steps // 2)
        lagged = s.sps_coupling == "lagged"

        def forces_pass(boundary=True, images=True):
            sim.force_pass(sim.pos, sim.vel, sim.rho, include_boundaries=boundary, include_images=images)

        pos, vel, rho = sim.pos.copy(), sim.vel.copy(), sim.rho.copy()

        def integration():
            integrate.predictor(pos, vel, rho, sim.acc, sim.drho, 0.0, sim._pos_half, sim._vel_half, sim._rho_half)
            integrate.corrector(pos, vel, rho, sim.acc, sim.drho, 0.0)

        t_rebuild = _timed(sim.rebuild, reps)
        t_sps = _timed(lambda: sim._sps_prepass(sim.pos, sim.vel, sim.rho), reps) if (s.sps_enabled and not lagged) else 0.0
        t_forces = _timed(forces_pass, reps)
        t_ff = _timed(lambda: forces_pass(False), reps)
        mirror = s.wall_images == "mirror"
        # the images ride on the fluid pair loop: their share is the force pass with them less without
        t_img = max(t_forces - _timed(lambda: forces_pass(images=False), reps), 0.0) if mirror else 0.0
        t_int = _timed(integration, reps)
        evaluations = 2 if s.integrator == "predictor_corrector" else 1
        phases = {"neighbour_build": t_rebuild / s.neighbour_rebuild_interval_steps,
                  "forces_fluid_fluid": evaluations * t_ff,
                  "forces_fluid_boundary": evaluations * max(t_forces - t_ff - t_img, 0.0),
                  "wall_images": evaluations * t_img,
                  "sps": evaluations * t_sps, "integration": t_int}
        phases["other"] = max(per_step - sum(phases.values()), 0.0)
        probe = {}
        if n_nodes:
            t_sample = _timed(sim.sample_now, reps)
            probe = {"probe_nodes": n_nodes, "probe_sample_s": t_sample,
                     "probe_sample_share_of_step": t_sample / per_step,
                     "probe_ns_per_node": t_sample / n_nodes * 1e9,
                     "probe_share_of_step_at_1e5_nodes": t_sample / n_nodes * 1e5 / per_step}
        # ordered fluid–fluid pairs (a half list holds each once, for both particles) + boundary pairs
        ff_ordered = float(sim.ff_start[-1]) * (2.0 if s.pair_symmetry else 1.0)
        # (the boundary lists are run-encoded: fb_start counts runs, the runs' lengths the particles)
        from surfsph.sph.neighbours import pairs_in_runs

        boundary_pairs = float(pairs_in_runs(sim.fb_index) + pairs_in_runs(sim.mb_index))
        pairs = ff_ordered + boundary_pairs
        line = {
            "case": label, "dim": s.dim, "n_fluid": n,
            "n_boundary": int(sim.fixed_pos.shape[0] + sim.moving_pos.shape[0]),
            "threads": threads, "dtype": s.record_precision,
            "boundary_dtype": s.boundary_position_precision, "integrator": s.integrator, "physics": variant,
            "walls": walls, "sps_coupling": coupling if s.sps_enabled else None,
            "wall_images": s.wall_images, "smoothing_length_ratio": s.smoothing_length_m / s.particle_spacing_m,
            "pair_symmetry": bool(s.pair_symmetry),
            "particle_steps_per_s": n / per_step,
            "force_evaluations_per_s": n * evaluations / per_step,
            "pair_interactions_per_s": pairs * evaluations / per_step,
            "ns_per_particle_step": per_step / n * 1e9,
            "pair_evaluations_per_s": (float(sim.ff_start[-1]) + boundary_pairs) * evaluations / per_step,
            "neighbours_per_particle": {"fluid": ff_ordered / n, "boundary": boundary_pairs / n},
            "phase_share": {k: round(v / per_step, 4) for k, v in phases.items()},
            "phase_ns_per_particle_step": {k: round(v / n * 1e9, 1) for k, v in phases.items()},
            "step_s": per_step, "build_s": round(t_build, 2), "dt_s": sim._last_dt, **probe,
            "reference_pair_ns": reference["pair_ns"],
            "ns_per_particle_step_in_reference_pairs": per_step / n * 1e9 / reference["pair_ns"],
        }
        per_thread[threads] = per_step
        lines.append(line)
    snapshot_dir.cleanup()
    for line in lines:
        line["bytes_per_particle"] = round((peak_steps_mb - rss0) * 2**20 / n, 1)
        line["peak_rss_mb"] = round(peak_steps_mb, 1)
        line["peak_rss_since"] = "baseline (VmHWM reset)" if peak_reset else "process start (ru_maxrss)"
        line["rounds"] = rounds
        line["step_s_rounds"] = [round(v, 5) for v in step_times[line["threads"]]]
        line["block_end_step_and_time_s"] = block_end[line["threads"]]
        if line["threads"] == 2 and 1 in per_thread:
            # each round's 1- and 2-thread blocks ran a minute apart on the same steps: the median of
            # the rounds' ratios (a paired comparison) is the figure
            ratios = [a / b for a, b in zip(step_times[1], step_times[2])]
            line["speedup_2_over_1_threads"] = statistics.median(ratios)
            line["speedup_2_over_1_threads_rounds"] = [round(v, 3) for v in ratios]
    return lines


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one small dam break per variant (smoke run)")
    ap.add_argument("--sizes", nargs="*", type=int, default=[50_000, 200_000, 1_000_000],
                    help="dam-break fluid particle counts (default: 50000 200000 1000000)")
    ap.add_argument("--scenes", nargs="*", type=float, default=[0.04],
                    help="test-3 scene particle spacings in m (default: 0.04; 0.02 is 2.5 M particles)")
    ap.add_argument("--steps", type=int, default=4, help="timed steps per thread count and round (default 4)")
    ap.add_argument("--rounds", type=int, default=3,
                    help="alternating rounds of 1 and 2 threads, each from the same saved state (default 3)")
    ap.add_argument("--large-variants", nargs="*", default=["av:particles", "sps:analytic"],
                    help="variants run at sizes above 500 000 and on scenes finer than 0.03 m "
                         "(physics:walls; default av:particles sps:analytic) — the others only below")
    ap.add_argument("--pair-symmetry", nargs="*", choices=["on", "off"], default=["on"],
                    help="half neighbour lists with each pair added to both particles (on, the default "
                         "config) and/or full lists gathered per particle (off); both: same jobs twice")
    ap.add_argument("--record-precision", nargs="*", choices=["float64", "float32"], default=["float64"],
                    help="storage precision of the packed particle record the pair pass gathers "
                         "(physics.record_precision; float32 = cell-relative positions); both: same jobs twice")
    ap.add_argument("--boundary-position-precision", nargs="*", choices=["float64", "float32"], default=["-"],
                    help="storage precision of the fixed boundary particles' positions "
                         "(physics.boundary_position_precision; default: the config's); both: same jobs twice")
    ap.add_argument("--scene-cases", nargs="*", default=[],
                    help="named cases of config/config.yaml whose own physics the 0.04 m test-3 scene takes "
                         "(e.g. test3_mirror; default none)")
    ap.add_argument("--case-config", nargs="*", default=[], metavar="YAML",
                    help="overlays on config/config.yaml that define or change the --scene-cases (e.g. "
                         "config/options_3d.yaml for test3_mirror_sps5), merged as surfsph --config merges them")
    ap.add_argument("--smoothing-length-ratios", nargs="*", type=float, default=[],
                    help="h/dx for the --scene-cases jobs, one job per value (default: the case's own)")
    ap.add_argument("--worker", nargs=11, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        case, size, variant, walls, coupling, steps, symmetry, precision, ratio, rounds, walls_dtype = args.worker
        for line in worker(case, float(size), variant, walls, coupling, int(steps), symmetry == "on", precision,
                           None if ratio == "-" else float(ratio), int(rounds),
                           None if walls_dtype == "-" else walls_dtype):
            print(json.dumps(line))
        return
    if args.steps < 1 or args.rounds < 1:
        ap.error(f"--steps {args.steps} / --rounds {args.rounds}: both must be at least 1")
    from surfsph.config import ConfigError, case_config, load_config, validate_config

    os.environ[OVERLAYS_ENV] = os.pathsep.join(str(Path(p).resolve()) for p in args.case_config)
    try:  # the files, names and ratios checked as the config checks them (one line, what is allowed)
        cfg = load_config(_config_files())
        for name in args.scene_cases:
            case_config(cfg, name)
        for ratio in args.smoothing_length_ratios:
            validate_config(dict(cfg, physics=dict(cfg["physics"], smoothing_length_ratio=ratio)))
    except ConfigError as exc:
        ap.error(f"--case-config / --scene-cases / --smoothing-length-ratios: {exc}")
    variants = [("av", "particles", "prepass"), ("av", "analytic", "prepass"),
                ("sps", "particles", "prepass"), ("sps", "analytic", "lagged")]
    large = {tuple(v.split(":")) for v in args.large_variants}
    jobs = [("dambreak3d", n, *v) for n in args.sizes for v in variants if n <= 500_000 or v[:2] in large]
    jobs += [("test3", dx, "sps", w, c) for dx in args.scenes
             for w, c in (("particles", "prepass"), ("analytic", "lagged")) if dx >= 0.03 or ("sps", w) in large]
    if args.quick:
        jobs = [("dambreak3d", 20_000, *v) for v in variants]
    jobs = [(*job, "-") for job in jobs]  # "-": the case's own h/dx
    jobs += [(f"scene:{name}", 0.04, "case", "case", "case", ratio) for name in args.scene_cases
             for ratio in ([f"{r:g}" for r in args.smoothing_length_ratios] or ["-"])]
    jobs = [(*job, sym, prec, wprec) for job in jobs for sym in args.pair_symmetry for prec in args.record_precision
            for wprec in args.boundary_position_precision]
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    failed = 0
    for case, size, variant, walls, coupling, ratio, symmetry, precision, walls_dtype in jobs:
        steps = args.steps if case == "dambreak3d" else max(2, args.steps // 2)
        # steps 0: the job's build and warm-up alone in a throwaway process, so that the measured process
        # finds every kernel in Numba's cache (its RSS baseline and peak then hold no compiler heap)
        warm = subprocess.run([sys.executable, __file__, "--worker", case, str(size), variant, walls, coupling,
                               "0", symmetry, precision, ratio, "1", walls_dtype], capture_output=True, text=True, env=env)
        proc = warm if warm.returncode else subprocess.run([sys.executable, __file__, "--worker", case, str(size), variant, walls, coupling,
                               str(steps), symmetry, precision, ratio, str(args.rounds), walls_dtype],
                              capture_output=True,
                              text=True, env=env)
        if proc.returncode:
            failed += 1
            print(json.dumps({"case": case, "size": size, "physics": variant, "walls": walls,
                              "error": (proc.stderr.strip().splitlines() or ["?"])[-1]}), flush=True)
            continue
        for line in proc.stdout.strip().splitlines():
            if line.startswith("{"):
                print(line, flush=True)
    from surfsph.provenance import machine_description

    print(json.dumps({"summary": True, "cpu_count": os.cpu_count(), "load_average_1_5_15": os.getloadavg(),
                      "machine": machine_description(), "failed_jobs": failed}), flush=True)
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
