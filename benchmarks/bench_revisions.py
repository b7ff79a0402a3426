"""The force pass of the working tree against the same pass of another git revision, alternated in
one process on one scene (issue 7): a kernel change's speed-up as a ratio that the machine's drift
does not distort.

On this shared VM the same force pass takes 0.36 or 0.56 s from one minute to the next, so two
versions timed in separate processes cannot be compared.  Here the scene (a named case at
``--dx``, its physics applied, ``--case-config`` overlays as in bench_solver.py) is built once with
the working tree's code and advanced a few steps; then ``--rounds`` rounds each time ``--passes``
force passes (``Simulation.force_pass``: packing, the pair pass, the walls and their mirror
images) of every variant in turn, on the same state: the working tree's kernels and the
revision's (``surfsph/sph/forces.py`` and the sph modules it imports, read with ``git show REV:...``
into a package of their own under the temporary directory, compiled there once and cached), each
with all wall terms and, when the case has mirror images, without the images.  The revision's
``forces.pack_state`` and ``forces.interactions`` must take the working tree's arguments.

One JSON object per variant (seconds per pass in every round, best and median, the revision's
median over the working tree's for the same variant: > 1 = the working tree is faster) and one
with the largest differences between the two versions' dv/dt, dρ/dt and max μ, relative to the
largest value (round-off: the sums' order may differ).

    PYTHONPATH=src python benchmarks/bench_revisions.py --against HEAD --case test3_mirror_sps5 \\
        --case-config config/options_3d.yaml --threads 2

``--jitter F`` displaces every fluid particle by a uniform random offset of up to F dx in each
direction (seeded) and rebuilds the lists before the timing: a state a few steps from the lattice
repeats one neighbour pattern for every particle, so its branches are predictable as a breaking
wave's are not (README "Cost", twenty-fifth session's neighbour scan).

``--dambreak N`` times bench_solver.py's 3D dam break of ≈ N particles instead (``--physics``
av / sps and ``--walls`` particles / analytic as there, the SPS as a pre-pass).

``--timed prepass`` times the SPS pre-pass (``Simulation._sps_prepass``: τ/ρ² and ν_t of the
state) instead of the force pass, and compares τ/ρ² and the largest ν_t; the case must use the
pre-pass (``physics.sps.coupling: prepass``, the default).

Threads: --threads (default 2; set before anything runs).  Run nothing else beside it.
"""

from __future__ import annotations

import argparse
import importlib
import json
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SPH = "src/surfsph/sph"
_RELATIVE_IMPORT = re.compile(r"^\s*from \.(\w+) import", re.MULTILINE)


def _git(*args: str) -> str:
    try:
        return subprocess.run(["git", "-C", str(ROOT), *args], check=True, capture_output=True,
                              encoding="utf-8").stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        lines = (getattr(exc, "stderr", "") or str(exc)).splitlines()
        detail = "; ".join(line.strip() for line in lines if line.strip())
        raise SystemExit(f"bench_revisions: git {' '.join(args)} failed: {detail}") from None


def revision_kernels(revision: str):
    """Import the revision's sph/forces.py (and the sph modules it imports) as a package of its own."""
    sha = _git("rev-parse", "--verify", f"{revision}^{{commit}}").strip()
    package = f"surfsph_rev_{sha[:12]}"
    base = Path(tempfile.gettempdir()) / "surfsph_bench_revisions"
    target = base / package
    if not (target / "forces.py").exists():
        staging = base / f".{package}.partial"
        staging.mkdir(parents=True, exist_ok=True)
        (staging / "__init__.py").write_text("")
        todo, done = ["forces"], set()
        while todo:
            name = todo.pop()
            if name in done:
                continue
            text = _git("show", f"{sha}:{SPH}/{name}.py")
            if re.search(r"^\s*from \.\.", text, re.MULTILINE):
                raise SystemExit(f"bench_revisions: {SPH}/{name}.py at {revision} imports from outside "
                                 "surfsph/sph; only the sph kernels can be compared")
            (staging / f"{name}.py").write_text(text, encoding="utf-8")
            done.add(name)
            todo.extend(_RELATIVE_IMPORT.findall(text))
        staging.rename(target)
    sys.path.insert(0, str(base))
    return importlib.import_module(f"{package}.forces"), sha


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--against", default="HEAD", help="git revision to compare the working tree with")
    ap.add_argument("--case", default="test3_mirror_sps5", help="a case of the configuration (its physics applied)")
    ap.add_argument("--case-config", action="append", default=[], metavar="YAML",
                    help="configuration overlay after config/config.yaml (repeatable)")
    ap.add_argument("--dx", type=float, default=0.04, help="particle spacing [m]")
    ap.add_argument("--steps", type=int, default=3, help="steps advanced before timing")
    ap.add_argument("--jitter", type=float, default=0.0, metavar="F",
                    help="random displacement of up to F dx per direction before the timing (0 = none, at most 0.5)")
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--passes", type=int, default=3, help="force passes per variant per round")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--dambreak", type=int, default=0, metavar="N",
                    help="time bench_solver.py's 3D dam break of about N particles instead of --case")
    ap.add_argument("--physics", choices=("av", "sps"), default="av", help="with --dambreak")
    ap.add_argument("--walls", choices=("particles", "analytic"), default="analytic", help="with --dambreak")
    ap.add_argument("--timed", choices=("force", "prepass"), default="force",
                    help="the pass timed: the force pass, or the SPS pre-pass")
    args = ap.parse_args(argv)
    if args.rounds < 1 or args.passes < 1 or args.threads < 1 or args.steps < 0 or args.dx <= 0:
        ap.error("--rounds, --passes and --threads must be >= 1, --steps >= 0 and --dx > 0")
    if not 0.0 <= args.jitter <= 0.5:
        ap.error(f"--jitter {args.jitter}: allowed 0 to 0.5 (a fraction of dx)")
    if args.dambreak < 0 or 0 < args.dambreak < 100:
        ap.error(f"--dambreak {args.dambreak}: allowed 0 (off) or at least 100 particles")
    overlays = [Path(p) for p in args.case_config]
    for path in overlays:
        if not path.is_file():
            ap.error(f"--case-config {path}: no such file")
    _git("rev-parse", "--verify", f"{args.against}^{{commit}}")  # an unknown revision: one line, before any work
    import numba
    import numpy as np

    if args.threads > numba.config.NUMBA_NUM_THREADS:
        ap.error(f"--threads {args.threads}: allowed 1 to {numba.config.NUMBA_NUM_THREADS} (NUMBA_NUM_THREADS)")
    numba.set_num_threads(args.threads)
    sys.path.insert(0, str(ROOT / "src"))
    from surfsph.config import case_config, load_config
    from surfsph.errors import ConfigError
    from surfsph.scene import build_scene
    from surfsph.sph import forces as working
    from surfsph.sph import solver as solver_module

    if not args.dambreak:
        try:
            case = case_config(load_config([ROOT / "config" / "config.yaml", *overlays]), args.case)
        except ConfigError as exc:
            raise SystemExit(f"bench_revisions: {exc}") from None
    old, sha = revision_kernels(args.against)
    if args.dambreak:
        sys.path.insert(0, str(ROOT / "benchmarks"))
        from bench_solver import _physics, build_dambreak

        sim = build_dambreak(3, args.dambreak, _physics(args.physics, args.walls, "prepass"))
        label = f"dambreak3d_{args.dambreak}_{args.physics}_{args.walls}"
    else:
        sim = build_scene(case, args.dx, sample_interval_s=None).simulation
        label = args.case
    for _ in range(args.steps):
        sim.begin_step()
        sim.advance(1e9)
    if args.jitter:
        rng = np.random.default_rng(2026)
        sim.pos += rng.uniform(-args.jitter, args.jitter, sim.pos.shape) * sim.settings.particle_spacing_m
        sim.rebuild()
    pos, vel, rho = sim.pos, sim.vel, sim.rho
    prepass = args.timed == "prepass"
    if prepass and not (sim.settings.sps_enabled and sim.settings.sps_coupling != "lagged"):
        raise SystemExit(f"bench_revisions: --timed prepass: {label} has no SPS pre-pass "
                         "(allowed: physics.sps.enabled with coupling prepass)")
    kinds = {"all walls": {}}
    if sim.settings.wall_images == "mirror" and not prepass:
        kinds["no images"] = {"include_images": False}
    if prepass:
        kinds = {"sps pre-pass": {}}
    versions = {"working tree": working, f"revision {sha[:12]}": old}
    # the boundary lists' format of each version: run-encoded at 2h + skin/2 (forces.py imports
    # neighbours.run_first), or, before that, plain at 2h + skin, built here for the revision's passes
    run_encoded = sim.fb_start, sim.fb_index, sim.mb_start, sim.mb_index
    plain = run_encoded
    if not all(hasattr(module, "run_first") for module in versions.values()):
        from surfsph.sph import neighbours

        s, g = sim.settings, sim.grid
        radius = s.support_radius_m + s.neighbour_skin_m
        plain = (*neighbours.build_list(sim.pos, sim.fixed_pos, sim.fixed_cell_start, g.origin_m, g.cell_size_m,
                                        g.shape, radius, False),
                 *(neighbours.build_list(sim.pos, sim.moving_pos, solver_module.sort_points(sim.moving_pos, g)[1],
                                         g.origin_m, g.cell_size_m, g.shape, radius, False)
                   if sim.moving_pos.shape[0] else (sim.mb_start, sim.mb_index)))

    # the pair blocks of each version, from its own neighbours.symmetric_blocks: a version's kernels
    # run as many colours as its blocks were built for (two before neighbours.PAIR_COLOURS)
    from surfsph.sph import neighbours as working_neighbours

    own_blocks = {}
    for module in versions.values():
        module_neighbours = sys.modules.get(module.__name__.rsplit(".", 1)[0] + ".neighbours")
        if module_neighbours is None or not hasattr(module_neighbours, "PAIR_COLOURS"):
            own_blocks[module] = working_neighbours.symmetric_blocks(
                sim.ff_start, sim.ff_index, solver_module.PAIR_BLOCK_SIZE, sim.settings.pair_symmetry, 2)
        else:
            own_blocks[module] = module_neighbours.symmetric_blocks(
                sim.ff_start, sim.ff_index, solver_module.PAIR_BLOCK_SIZE, sim.settings.pair_symmetry)
    working_blocks = sim.ff_blocks
    if sim.settings.sps_enabled and sim.settings.sps_coupling != "lagged":
        sim._sps_prepass(pos, vel, rho)  # τ of this state (the rebuild above cleared the record's τ)

    # a version before forces.EDDY_VISCOSITY_SLICES wants arrays per particle: max μ (n), the empty
    # boundary lists' starts (n + 1), and τ in an array of its own (it copies τ into the record)
    n = sim.n_fluid
    working_arrays = (sim.max_mu, sim.tau, sim._tau_in_record)
    per_particle = (np.zeros(n), np.ascontiguousarray(sim.stress_over_rho2) if sim._tau_in_record else sim.tau, False)
    no_entries = np.zeros(n + 1, dtype=np.int64)

    def one_pass(module, options):
        solver_module.forces = module
        sim.fb_start, sim.fb_index, sim.mb_start, sim.mb_index = run_encoded if hasattr(module, "run_first") else plain
        if not hasattr(module, "EDDY_VISCOSITY_SLICES"):
            sim.max_mu, sim.tau, sim._tau_in_record = per_particle
            if sim.fb_index.size == 0:
                sim.fb_start = no_entries
            if sim.mb_index.size == 0:
                sim.mb_start = no_entries
        sim.ff_blocks = own_blocks[module]
        try:
            if prepass:
                sim._sps_prepass(pos, vel, rho)
                return np.array(sim.stress_over_rho2), np.array([sim.nu_t.max()])
            sim.force_pass(pos, vel, rho, **options)
            # the time step reads the largest μ: per particle in older versions, per thread now
            return sim.acc.copy(), sim.drho.copy(), np.array([sim.max_mu.max()])
        except TypeError as exc:
            raise SystemExit(f"bench_revisions: the revision's kernels do not take this tree's arguments "
                             f"({exc}); compare revisions with the same forces.interactions") from None
        finally:
            solver_module.forces = working
            sim.fb_start, sim.fb_index, sim.mb_start, sim.mb_index = run_encoded
            sim.max_mu, sim.tau, sim._tau_in_record = working_arrays
            sim.ff_blocks = working_blocks

    results, first_call_s = {}, {}
    for version, module in versions.items():  # compiles (or loads from cache) every variant first
        for kind, options in kinds.items():
            started = time.perf_counter()
            results[version, kind] = one_pass(module, options)
            first_call_s[version, kind] = time.perf_counter() - started
    times = {key: [] for key in results}
    for _ in range(args.rounds):
        for version, module in versions.items():
            for kind, options in kinds.items():
                started = time.perf_counter()
                for _ in range(args.passes):
                    one_pass(module, options)
                times[version, kind].append((time.perf_counter() - started) / args.passes)
    revision_name = f"revision {sha[:12]}"
    head = _git("rev-parse", "HEAD").strip()
    working_tree = head + ("+uncommitted" if _git("status", "--porcelain", "--", "src").strip() else "")
    for (version, kind), t in times.items():
        median = statistics.median(t)
        print(json.dumps({
            "case": label, "dx_m": sim.settings.particle_spacing_m, "n_fluid": sim.n_fluid, "threads": args.threads,
            "jitter_dx": args.jitter,
            "version": version, "revision": sha, "working_tree": working_tree, "walls": kind, "rounds": args.rounds,
            "passes_per_round": args.passes, "pass_s": [round(v, 4) for v in t],
            "best_pass_s": round(min(t), 4), "median_pass_s": round(median, 4),
            "first_call_s": round(first_call_s[version, kind], 2),
            "revision_over_working_median": round(statistics.median(times[revision_name, kind]) / median, 3),
            "ns_per_particle_pass": round(1e9 * median / sim.n_fluid, 1),
        }), flush=True)
    for kind in kinds:
        new, ref = results["working tree", kind], results[revision_name, kind]
        print(json.dumps({
            "case": label, "walls": kind, "revision": sha,
            "max_relative_difference": {
                name: float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))
                for name, a, b in zip(("stress_over_rho2", "max_nu_t") if prepass else
                                      ("acceleration", "density_rate", "max_mu"), new, ref)},
        }), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
