"""Validation of the WCSPH engine against the public references of methods.md §13, with the defaults
of config/config.yaml (physics:).  Each test states its reference and where its tolerance comes from;
measured numbers are attached with ``record_property`` and printed (run with ``-s`` to see them)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from surfsph.errors import SimulationUnstable
from surfsph.sph import geometry, runner
from surfsph.stability import run_flume

pytestmark = pytest.mark.usefixtures("single_thread")

G = 9.81


def _report(record_property, **values):
    for k, v in values.items():
        record_property(k, v)
    print("\n" + ", ".join(f"{k} = {v:.5g}" if isinstance(v, float) else f"{k} = {v}" for k, v in values.items()))


# --------------------------------------------------------------------------- (a) hydrostatic tank
#: the floor-gap criterion's column width [dx].  With dx-wide columns an intact bottom layer read as a
#: gap: in the 2D mirror-wall tank (exact lattice start) its particles at x = 0.6198 and 0.6400 m,
#: both 0.52 dx above the floor, left the column [0.62, 0.64) m to a second-layer particle at 1.45 dx
#: (t = 1.34 s); two dx wide, a column misses the bottom layer only where the layer has a hole.
FLOOR_COLUMN_WIDTH_DX = 2


def run_hydrostatic(physics, make_tank, t_end=1.5, average_s=0.2, dx=0.02, settling_s=0.5, dim=2,
                    width_m=1.0, depth_m=0.5):
    """Run the tank (2D: width_m × depth_m; 3D: a width_m × width_m box) and collect the diagnostics
    used by the tests (also used by docs).

    Like every production scene (config run.settling_duration_s, default 0.5 s), the tank first
    settles with damped velocities for ``settling_s`` (t < 0); all measures are taken for t > 0.
    Interior: 0.2 W < x (and y) < 0.8 W, depth bins of 0.1 D from 0.2 D to 0.8 D.
    """
    sim = make_tank(physics, dx=dx, settling_duration_s=settling_s, dim=dim, width_m=width_m, depth_m=depth_m)
    D = depth_m
    W = width_m
    n_samples = int(round(t_end / 0.02))
    ke, times = [], []
    m0 = math.fsum(sim.mass)  # exactly rounded: independent of the particle order
    v0 = float(np.sum(sim.mass / sim.rho))
    z_min_ever = math.inf
    late = []
    for i in range(1, n_samples + 1):
        t = i * t_end / n_samples
        runner.run(sim, t, progress_interval_wall_s=1e9)
        d = sim.diagnostics()
        ke.append(d["kinetic_energy_j"])
        times.append(t)
        z_min_ever = min(z_min_ever, float(sim.pos[:, -1].min()))
        if t >= t_end - average_s - 1e-9:
            p = sim.settings.tait_stiffness_pa * ((sim.rho / sim.settings.reference_density_kg_m3)
                                                  ** sim.settings.tait_exponent - 1.0)
            late.append((sim.pos.copy(), p))
    ke = np.asarray(ke)
    # pressure per depth bin (interior: 0.2 W <= x (, y) <= 0.8 W, 0.2 D <= z <= 0.8 D), averaged over the last 0.2 s
    edges = np.arange(0.2 * D, 0.8 * D + 1e-9, 0.1 * D)
    p_sum = np.zeros(edges.size - 1)
    z_sum = np.zeros(edges.size - 1)
    count = np.zeros(edges.size - 1)
    rel_all = []
    surface, floor_gap = [], []
    for pos, p in late:
        x, z = pos[:, 0], pos[:, -1]
        inner = (x > 0.2 * W) & (x < 0.8 * W)
        if dim == 3:
            inner &= (pos[:, 1] > 0.2 * W) & (pos[:, 1] < 0.8 * W)
        b = np.digitize(z, edges) - 1
        ok = inner & (b >= 0) & (b < edges.size - 1)
        np.add.at(p_sum, b[ok], p[ok])
        np.add.at(z_sum, b[ok], z[ok])
        np.add.at(count, b[ok], 1)
        ph = 1000.0 * G * (D - z[ok])
        rel_all.append((p[ok] - ph) / ph)
        # columns FLOOR_COLUMN_WIDTH_DX dx wide: a dx-wide column holds no bottom-layer particle
        # wherever that layer's spacing exceeds dx, and then reports the second layer (1.45 dx)
        width = FLOOR_COLUMN_WIDTH_DX * dx
        cols = np.floor(x[inner] / width).astype(int)
        if dim == 3:  # one column per (x, y) cell
            cols = cols * (int(W / width) + 2) + np.floor(pos[inner, 1] / width).astype(int)
        top = np.full(cols.max() + 1, -np.inf)
        np.maximum.at(top, cols, z[inner])
        bottom = np.full(cols.max() + 1, np.inf)
        np.minimum.at(bottom, cols, z[inner])
        surface.append(np.mean(top[np.isfinite(top)]) + 0.5 * dx)
        floor_gap.append(np.max(bottom[np.isfinite(bottom)]))
    p_bin = p_sum / count
    z_bin = z_sum / count
    rel_bin = (p_bin - 1000.0 * G * (D - z_bin)) / (1000.0 * G * (D - z_bin))
    rel_all = np.concatenate(rel_all)
    q = len(ke) // 4
    return {
        "sim": sim, "bin_rel_error_max": float(np.max(np.abs(rel_bin))), "bin_rel_error": rel_bin,
        "particle_rel_error_mean": float(np.mean(rel_all)), "particle_rel_error_rms": float(np.sqrt(np.mean(rel_all**2))),
        "ke_first_quarter": float(ke[:q].mean()), "ke_last_quarter": float(ke[-q:].mean()), "ke_max": float(ke.max()),
        "z_min_ever": z_min_ever, "lowest_particle_max_over_columns": float(np.max(floor_gap)),
        "surface_drop": float(D - np.mean(surface)),
        "mass_change": float(math.fsum(sim.mass) - m0), "volume_drift_rel": float(np.sum(sim.mass / sim.rho) / v0 - 1.0),
    }


def _check_hydrostatic(r, dx, ke_scale_j):
    """The criteria of :func:`test_hydrostatic_tank` on a :func:`run_hydrostatic` result."""
    assert r["mass_change"] == 0.0
    assert r["z_min_ever"] > 0.0, "penetration of the bed"
    assert r["lowest_particle_max_over_columns"] < dx, "gap larger than dx/2 at the floor"
    assert abs(r["surface_drop"]) < 0.5 * dx
    assert r["bin_rel_error_max"] < 0.02, f"interior pressure off by {r['bin_rel_error']}"
    assert r["ke_max"] < 0.01 * ke_scale_j


# the 2D tank's potential-energy scale per metre of width, ρ g D² W / 2 [J]
TANK_2D_ENERGY_J = 0.5 * 1000.0 * G * 0.5**2 * 1.0


@pytest.mark.xfail(reason='Open (issue 3): binned interior pressure is up to 7.5 % off ρ0 g (SWL − z) with the defaults (k_MK = 1.0 lifts the column by dx/2); 2.7-3.1 % at the balance k_MK = 0.64 with either wall model (criterion 2 %; docs/validation.md §8). Bug report, not a tolerance to widen.', strict=False, raises=AssertionError)
def test_hydrostatic_tank(physics, make_tank, record_property):
    """2D tank 1 m × 0.5 m, dx = 0.02, defaults, 0.5 s settling then 1.5 s (methods.md §13 / §4).

    Criteria (methods.md §4 and §13, not widened): interior pressure, averaged over the last 0.2 s and
    over the particles of each 0.05 m depth bin (0.2 < x < 0.8, 0.1 < z < 0.4), within 2 % of
    ρ0 g (SWL − z̄); no particle ever below the bed; no gap larger than dx/2 at the floor (lowest
    particle of every interior column, 2 dx wide, within dx of the floor); |surface drop| < 0.5 dx; mass exactly
    conserved.  Σm/ρ drift reported.  Kinetic-energy decay is tested separately below: the seed's
    scheme (no artificial viscosity, no density diffusion) has no dissipation of acoustic noise.
    """
    dx = 0.02
    r = run_hydrostatic(physics, make_tank, dx=dx)
    _report(record_property, **{k: v for k, v in r.items() if isinstance(v, float)})
    # the acoustic noise left after settling stays small: below 1 % of the column's potential
    # energy scale per unit width, ρ g D² W / 2 (= 1226 J here); measured ≈ 0.03 %
    _check_hydrostatic(r, dx, TANK_2D_ENERGY_J)


@pytest.mark.xfail(reason="Open (issue 3): the binned pressure is 1.1-3.5 % off (criterion 2 %) across seven runs whose "
                          "wall particles differ by 1e-9 to 6e-8 m (float64 walls jittered, or the float32 walls); "
                          "it passed with the float64 walls' one draw (1.11 %).  The kinetic energy grows to "
                          "2.5-2.9 J in the last quarter and its acoustic noise aliases into the 10 snapshots "
                          "(docs/validation.md §8.19).  Bug report, not a tolerance to widen.",
                   strict=False, raises=AssertionError)
def test_hydrostatic_tank_with_gradient_correction(physics, make_tank, record_property):
    """The same tank and criteria as :func:`test_hydrostatic_tank` with the kernel gradient correction
    (physics.gradient_correction.mode = kgc) and the wall's force-balance value k_MK = 0.64 (§1 of
    docs/validation.md): the 2.7-3.2 % floor of the standard gradient is its lattice first moment
    0.974 at h = 1.3 dx (§9), which the correction removes.  Measured: binned pressure 1.21 % with
    the option's blend-in [0.5, 0.8] (1.70 % with the earlier [0.75, 0.95]; standard gradient at
    k_MK = 0.64: 3.17 %).  Not the default: k_MK = 0.64 lets the paddle overrun
    the fluid (README assumptions), and at the default 1.0 the wall's lift of the column (7.4 %)
    remains (9.4 % with the correction)."""
    physics["gradient_correction"] = {"mode": "kgc"}
    physics["boundary_force_coefficient_2d"] = 0.64
    dx = 0.02
    r = run_hydrostatic(physics, make_tank, dx=dx)
    _report(record_property, **{k: v for k, v in r.items() if isinstance(v, float)})
    _check_hydrostatic(r, dx, TANK_2D_ENERGY_J)


@pytest.mark.xfail(reason='Open (issue 3): with δ-SPH + α = 0.01 the kinetic energy decays (first to last quarter 0.30 → 0.12 J) but the binned pressure is 9.4 % off with the default k_MK = 1.0 (criterion 2 %; docs/validation.md §8.5, §9).', strict=False, raises=AssertionError)
def test_hydrostatic_tank_kinetic_energy_decays_with_dissipation(physics, make_tank, record_property):
    """With the speed–accuracy study's dissipative options (δ-SPH δ = 0.1, Fourtakas et al. 2019;
    artificial viscosity α = 0.01, the value methods.md recommends for waves) the tank's kinetic
    energy decays (methods.md §13): last-quarter mean < first-quarter mean.  With the seed's
    defaults it does not (docs/validation.md) — the reason these options are in the study."""
    physics["delta_sph_coefficient"] = 0.1
    physics["artificial_viscosity_alpha"] = 0.01
    r = run_hydrostatic(physics, make_tank)
    _report(record_property, **{k: v for k, v in r.items() if isinstance(v, float)})
    assert r["ke_last_quarter"] < r["ke_first_quarter"], "kinetic energy does not decay"
    assert r["bin_rel_error_max"] < 0.02


MIRROR_WALLS = {"boundary_model": "analytic", "wall_images": "mirror", "boundary_force_coefficient_2d": 0.1}


def test_hydrostatic_tank_with_mirror_walls(physics, make_tank, record_property):
    """The tank and criteria of :func:`test_hydrostatic_tank` with the wall option that supplies the
    missing pressure itself: analytic walls with the fluid's mirror images (physics.wall_images =
    mirror, free slip, hydrostatic image pressure; surfsph.sph.mirror), the Monaghan–Kajtar force
    kept at k_MK = 0.1 as the guard against penetration, and C = 0.2 (at methods.md's 0.3 the
    predictor–corrector's acoustic growth, tests/test_stability.py, puts ±1 % of noise on the
    binned pressure: 2.8 % with single images).  Measured with the corner images: bins +1.2 to
    +1.7 % (max 1.74 %: the kernel's lattice moment, §9 of docs/validation.md), surface within
    0.1 mm of the SWL, lowest particle 0.6 dx above the floor, kinetic energy at most 0.37 J.
    The same k_MK without images lets the column sink by 0.9 dx (bins −21 %)."""
    physics.update(MIRROR_WALLS, cfl_factor=0.2)
    dx = 0.02
    r = run_hydrostatic(physics, make_tank, dx=dx)
    _report(record_property, **{k: v for k, v in r.items() if isinstance(v, float)})
    _check_hydrostatic(r, dx, TANK_2D_ENERGY_J)


TANK_3D = {"dim": 3, "width_m": 0.4, "depth_m": 0.48, "dx": 0.04}
# the 3D box's potential-energy scale ρ g D² W² / 2 [J]
TANK_3D_ENERGY_J = 0.5 * 1000.0 * G * 0.48**2 * 0.4**2


@pytest.mark.xfail(reason="Open (issue 3): with the defaults (particle walls, k_MK 0.4 in 3D) a particle in a bottom "
                          "corner of the box goes through the floor during the settling (t = -0.39 s at dx 0.04, "
                          "-0.46 s at dx 0.02; docs/validation.md 3e'').", strict=False,
                   raises=(AssertionError, SimulationUnstable))
def test_hydrostatic_tank_3d(physics, make_tank, record_property):
    """methods.md §13's hydrostatic tank in 3D: a 0.4 m × 0.4 m box, 0.48 m deep, dx = 0.04 (12
    layers, 1 200 particles), defaults, 0.5 s settling then 1.5 s.  The criteria of the 2D test:
    binned interior pressure within 2 % (0.2 W < x, y < 0.8 W, bins of 0.1 D), nothing through the
    floor, lowest particle of every interior column within dx of it, surface within 0.5 dx, mass
    exact, kinetic energy below 1 % of ρ g D² W²/2."""
    r = run_hydrostatic(physics, make_tank, **TANK_3D)
    _report(record_property, **{k: v for k, v in r.items() if isinstance(v, float)})
    _check_hydrostatic(r, TANK_3D["dx"], TANK_3D_ENERGY_J)


# Mirror walls for 3D scenes: the images hold still water alone (any Monaghan–Kajtar force on top
# lifts the 3D column), and the wall force is kept only as a guard within 0.25 dx of the wall (below
# the rest distance dx/2), at k_MK = 1.0, so that an impact still meets it (docs/validation.md 3e'').
MIRROR_WALLS_3D = {"boundary_model": "analytic", "wall_images": "mirror", "boundary_force_coefficient_3d": 1.0,
                   "wall_guard_ratio": 0.25}


def test_hydrostatic_tank_3d_with_mirror_walls(physics, make_tank, record_property):
    """The 3D box of :func:`test_hydrostatic_tank_3d` with mirror walls (analytic walls +
    ``wall_images: mirror``, corners imaged by their double and triple reflections) and the
    Monaghan–Kajtar force only as a guard within 0.25 dx of a wall (:data:`MIRROR_WALLS_3D`), at
    C = 0.2; same criteria.  No particle comes that close here, so in still water the images alone
    hold the fluid (the result is bitwise that of k_MK = 0).  Measured: bins −0.1 to −0.7 %, surface
    0.3 mm below the SWL, lowest particle 0.58 dx above the floor, kinetic energy at most 0.07 J.
    With a full-range force at k_MK 0.01 / 0.03 / 0.1 the wall adds to the images and lifts the
    column (bins up to 3.0 / 5.2 / 21 %); without the corner images the box loses a corner particle
    through the floor (docs/validation.md 3e'')."""
    physics.update(MIRROR_WALLS_3D, cfl_factor=0.2)
    r = run_hydrostatic(physics, make_tank, **TANK_3D)
    _report(record_property, **{k: v for k, v in r.items() if isinstance(v, float)})
    _check_hydrostatic(r, TANK_3D["dx"], TANK_3D_ENERGY_J)


# The guarded mirror walls of MIRROR_WALLS_3D in 2D as well, with the kernel widened to h = 1.5 dx
# (fourteenth session, docs/validation.md 3e''): the one wall-and-kernel set measured to pass the
# 2D tank, the 2D dam break at a/dx 20 and 40, the still tank and the 3D tank and dam break alike.
WIDE_GUARDED_MIRROR = dict(MIRROR_WALLS_3D, boundary_force_coefficient_2d=1.0, smoothing_length_ratio=1.5)

# The same walls with h = 2.0 dx (sixteenth session, docs/validation.md 3c''''): more neighbours cut the
# standing wave's decay to 1.2 % per period at dx 0.02 (3.3 % at 1.5 dx).  2D only: in the 3D box at
# dx 0.04 the wider free-surface layer (2h = 0.16 m) reaches the top pressure bin (2.99 %, criterion 2 %).
WIDE_GUARDED_MIRROR_H2 = dict(WIDE_GUARDED_MIRROR, smoothing_length_ratio=2.0)


def test_hydrostatic_tank_with_wide_guarded_mirror_walls(physics, make_tank, record_property):
    """The 2D tank and criteria of :func:`test_hydrostatic_tank` (C = 0.2, as the other mirror-wall
    tanks) with :data:`WIDE_GUARDED_MIRROR`.  Measured: max bin error 0.30 %, lowest particle
    0.51 dx above the floor, surface 0.3 mm above the SWL, kinetic energy at most 0.04 J.  At h =
    1.3 dx the same walls pass too (bins 1.56 %, lowest particle 0.55 dx in 2 dx columns; the 1.4 dx
    "gap" once recorded here was a dx-wide column between two bottom-layer particles,
    :data:`FLOOR_COLUMN_WIDTH_DX`; docs/validation.md 3e'')."""
    physics.update(WIDE_GUARDED_MIRROR, cfl_factor=0.2)
    dx = 0.02
    r = run_hydrostatic(physics, make_tank, dx=dx)
    _report(record_property, **{k: v for k, v in r.items() if isinstance(v, float)})
    _check_hydrostatic(r, dx, TANK_2D_ENERGY_J)


def test_hydrostatic_tank_with_wide_guarded_mirror_walls_h2(physics, make_tank, record_property):
    """The 2D tank and criteria of :func:`test_hydrostatic_tank` (C = 0.2) with
    :data:`WIDE_GUARDED_MIRROR_H2` (h = 2.0 dx).  Measured: max bin error 1.28 %, lowest particle
    0.49 dx above the floor, surface drop −0.5 mm, kinetic energy at most 1e-4 J."""
    physics.update(WIDE_GUARDED_MIRROR_H2, cfl_factor=0.2)
    dx = 0.02
    r = run_hydrostatic(physics, make_tank, dx=dx)
    _report(record_property, **{k: v for k, v in r.items() if isinstance(v, float)})
    _check_hydrostatic(r, dx, TANK_2D_ENERGY_J)


@pytest.mark.parametrize("dx", [
    pytest.param(0.04, marks=pytest.mark.xfail(
        reason="Open (issue 3): at dx 0.04 with h = 2.0 dx the free-surface layer 2h = 0.16 m reaches the top "
               "pressure bin (0.10-0.14 m below the SWL), which settles 2.99 % off hydrostatic (criterion 2 %; "
               "the same in a box twice as wide; docs/validation.md 3c'''').", strict=False, raises=AssertionError)),
    0.02])
@pytest.mark.slow  # 1 min at dx 0.04 (a known failure), 15 min at dx 0.02
def test_hydrostatic_tank_3d_with_wide_guarded_mirror_walls_h2(physics, make_tank, record_property, dx):
    """The 3D box of :func:`test_hydrostatic_tank_3d_with_mirror_walls` (0.4 m × 0.4 m × 0.48 m)
    with :data:`WIDE_GUARDED_MIRROR_H2` (h = 2.0 dx), C = 0.2, same criteria.  Measured: dx 0.04
    max bin error 2.99 % (its top bin); dx 0.02 (9 600 particles, 7 796 steps, 918 s on one thread
    beside another job) 0.47 % — the surface layer 2h = 0.08 m then stays above the bins — lowest
    particle 0.49 dx above the floor, surface 0.5 mm above the SWL, kinetic energy ≤ 1.7e-5 J."""
    physics.update(WIDE_GUARDED_MIRROR_H2, cfl_factor=0.2)
    r = run_hydrostatic(physics, make_tank, **dict(TANK_3D, dx=dx))
    _report(record_property, **{k: v for k, v in r.items() if isinstance(v, float)})
    _check_hydrostatic(r, dx, TANK_3D_ENERGY_J)


def test_hydrostatic_tank_3d_with_wide_guarded_mirror_walls(physics, make_tank, record_property):
    """The 3D box of :func:`test_hydrostatic_tank_3d_with_mirror_walls` with the kernel at h = 1.5 dx
    (:data:`WIDE_GUARDED_MIRROR`), C = 0.2, same criteria.  Measured: max bin error 1.49 % (h = 1.3
    dx: 0.70 %), lowest particle 0.48 dx above the floor, surface 0.5 mm above the SWL."""
    physics.update(WIDE_GUARDED_MIRROR, cfl_factor=0.2)
    r = run_hydrostatic(physics, make_tank, **TANK_3D)
    _report(record_property, **{k: v for k, v in r.items() if isinstance(v, float)})
    _check_hydrostatic(r, TANK_3D["dx"], TANK_3D_ENERGY_J)


# --------------------------------------------------------------------------- (b) dam break
def _martin_moyce(reference_dir):
    with open(reference_dir / "dambreak_martin_moyce.csv") as fh:
        rows = [line.split(",") for line in fh if line.strip() and not line.startswith(("#", "T,"))]
    data = np.array(rows, dtype=float)
    return data[:, 0], data[:, 1]


TIME_SHIFT = 0.175  # experimental gate-opening delay used by public suites (CSV header)


def run_dambreak_front(physics, make_dambreak, reference_dir, a_over_dx, t_max=2.5, overhang=False, **build):
    a = 0.05715
    sim = make_dambreak(physics, a_over_dx=a_over_dx, overhang=overhang, **build)
    t_ref, z_ref = _martin_moyce(reference_dir)
    scale = math.sqrt(2 * G / a)
    times = np.arange(0.25, t_max + 1e-9, 0.25)
    z_sim = []
    for t in times:
        runner.run(sim, t / scale, progress_interval_wall_s=1e9)
        z_sim.append(sim.pos[:, 0].max() / a)  # surge front: the furthest fluid particle
    z_sim = np.asarray(z_sim)
    # Ritter (1892): the ideal (frictionless, shallow-water) dam break on a dry bed, whose tip runs at
    # 2 sqrt(g H) from t = 0 with H the column height 2a: Z_R = 1 + 2 sqrt(g 2a) t / a = 1 + 2 T.  No
    # real or numerical front may outrun it (issue 3: "front below Ritter's"); a spray jet would.
    z_ritter = 1.0 + 2.0 * math.sqrt(G * 2.0 * a) * (times / scale) / a
    assert np.all(z_sim < z_ritter), ("surge front ahead of Ritter's solution",
                                      dict(zip(times.round(2), (z_sim - z_ritter).round(3))))
    err_shift = z_sim - np.interp(times + TIME_SHIFT, t_ref, z_ref)
    err_raw = z_sim - np.interp(times, t_ref, z_ref)
    return times, z_sim, err_shift, err_raw


def test_dambreak_ritter_bound_catches_a_front_too_fast(physics, make_dambreak, reference_dir):
    """The Ritter check in :func:`run_dambreak_front` can fail: the column thrown shoreward at
    3 m/s (Ritter's tip speed 2 sqrt(g 2a) = 2.12 m/s) is ahead of Z_R = 1 + 2T at the first sample
    (T = 0.25: moved ≈ 0.7 a against Ritter's 0.5 a)."""
    physics.update(MIRROR_WALLS)
    with pytest.raises(AssertionError, match="ahead of Ritter"):
        run_dambreak_front(physics, make_dambreak, reference_dir, 10, t_max=0.25, velocity=(3.0, 0.0))


@pytest.mark.xfail(reason='Open (issue 3): with the particle wall a particle crosses the back wall at t = 0.106 s (a/dx = 20); the analytic wall holds but the front leads Martin & Moyce by up to 0.26 (0.17 at k_MK = 0.64; 0.196 at a/dx = 40 with either wall), criterion 0.15 (docs/validation.md §8).', strict=False, raises=(AssertionError, SimulationUnstable))
def test_dambreak_front_martin_moyce(physics, make_dambreak, reference_dir, record_property):
    """Martin & Moyce (1952), n² = 2, a/dx = 20 (methods.md §13 target a/dx = 40 is the slow test).

    Surge front Z = x_front/a (furthest fluid particle) vs T = t √(2g/a), T ≤ 2.5, compared with the
    CSV at T + 0.175 (the gate-opening delay public suites apply; the unshifted error is reported too).
    Tolerance 0.15 in Z: methods.md §13 ("a good WCSPH code stays within ≈ 0.15 for T ≤ 2.5 at a/dx = 40"),
    applied unchanged at a/dx = 20.
    """
    times, z_sim, err, err_raw = run_dambreak_front(physics, make_dambreak, reference_dir, 20)
    _report(record_property, max_abs_error_shifted=float(np.max(np.abs(err))),
            max_abs_error_unshifted=float(np.max(np.abs(err_raw))), Z_at_T2_5=float(z_sim[-1]))
    assert np.max(np.abs(err)) <= 0.15, dict(zip(times.round(2), err.round(3)))


@pytest.mark.slow
def test_dambreak_front_martin_moyce_fine(physics, make_dambreak, reference_dir, record_property):
    """As above at a/dx = 40 (methods.md §13's resolution for the ≈ 0.15 statement)."""
    times, z_sim, err, err_raw = run_dambreak_front(physics, make_dambreak, reference_dir, 40)
    _report(record_property, max_abs_error_shifted=float(np.max(np.abs(err))),
            max_abs_error_unshifted=float(np.max(np.abs(err_raw))), Z_at_T2_5=float(z_sim[-1]))
    assert np.max(np.abs(err)) <= 0.15, dict(zip(times.round(2), err.round(3)))


def test_dambreak_front_with_mirror_walls(physics, make_dambreak, reference_dir, record_property):
    """The dam break of :func:`test_dambreak_front_martin_moyce` (a/dx = 20, same front, time shift
    and tolerance 0.15) with mirror walls and k_MK = 0.1 (:data:`MIRROR_WALLS`).  Measured: max
    |ΔZ| 0.089 (defaults 0.260).  The front's early lead came from the wall force's strength:
    k_MK = 0.1 without images gives 0.098 here, but then the hydrostatic column sinks by 0.9 dx
    (:func:`test_hydrostatic_tank_with_mirror_walls`); images with k_MK = 1.0 give 0.185, and with
    k_MK = 0 a particle goes through the floor at the toe (t = 0.055 s)."""
    physics.update(MIRROR_WALLS)
    times, z_sim, err, err_raw = run_dambreak_front(physics, make_dambreak, reference_dir, 20)
    _report(record_property, max_abs_error_shifted=float(np.max(np.abs(err))),
            max_abs_error_unshifted=float(np.max(np.abs(err_raw))), Z_at_T2_5=float(z_sim[-1]))
    assert np.max(np.abs(err)) <= 0.15, dict(zip(times.round(2), err.round(3)))


def test_dambreak_front_with_mirror_walls_fine(physics, make_dambreak, reference_dir, record_property):
    """As above at a/dx = 40 (methods.md §13's resolution; ≈ 20 s on one thread, so in the normal
    suite).  Measured: max |ΔZ| 0.093 (defaults 0.196)."""
    physics.update(MIRROR_WALLS)
    times, z_sim, err, err_raw = run_dambreak_front(physics, make_dambreak, reference_dir, 40)
    _report(record_property, max_abs_error_shifted=float(np.max(np.abs(err))),
            max_abs_error_unshifted=float(np.max(np.abs(err_raw))), Z_at_T2_5=float(z_sim[-1]))
    assert np.max(np.abs(err)) <= 0.15, dict(zip(times.round(2), err.round(3)))


def _dambreak_3d(width_a):
    from surfsph.stability import build_dambreak

    return lambda physics, **kw: build_dambreak(physics, dim=3, width_a=width_a, **kw)


def test_dambreak_3d_needs_the_wall_guard(physics, reference_dir):
    """The dam break as a 3D slice (a/dx = 10, a wide, between free-slip side walls) with mirror walls
    and no Monaghan–Kajtar force at all: the toe's fastest particles go through the floor
    (measured t = 0.074 s, 10 particles), as in 2D.  The guard of :data:`MIRROR_WALLS_3D` is what
    stops them (next test)."""
    physics.update(MIRROR_WALLS_3D, boundary_force_coefficient_3d=0.0, wall_guard_ratio=0.0)
    with pytest.raises(SimulationUnstable, match="crossed a wall"):
        run_dambreak_front(physics, _dambreak_3d(1.0), reference_dir, 10)


@pytest.mark.parametrize("a_over_dx", [20, 40])
def test_dambreak_front_with_wide_guarded_mirror_walls(physics, make_dambreak, reference_dir, record_property,
                                                        a_over_dx):
    """The 2D dam break of :func:`test_dambreak_front_martin_moyce` (same front, time shift and
    tolerance 0.15) with :data:`WIDE_GUARDED_MIRROR`.  Measured max |ΔZ|: 0.113 at a/dx 20, 0.141
    at a/dx 40 (the free-slip front leads Martin & Moyce after T ≈ 1 by a little more at the finer
    resolution; at h = 1.3 dx the same walls gave 0.140 / 0.157)."""
    physics.update(WIDE_GUARDED_MIRROR)
    times, z_sim, err, err_raw = run_dambreak_front(physics, make_dambreak, reference_dir, a_over_dx)
    _report(record_property, max_abs_error_shifted=float(np.max(np.abs(err))),
            max_abs_error_unshifted=float(np.max(np.abs(err_raw))), Z_at_T2_5=float(z_sim[-1]))
    assert np.max(np.abs(err)) <= 0.15, dict(zip(times.round(2), err.round(3)))


@pytest.mark.parametrize("a_over_dx", [20, pytest.param(40, marks=pytest.mark.slow)])
def test_dambreak_front_with_wide_guarded_mirror_walls_h2(physics, make_dambreak, reference_dir, record_property,
                                                           a_over_dx):
    """The 2D dam break of :func:`test_dambreak_front_martin_moyce` (same front, time shift and
    tolerance 0.15) with :data:`WIDE_GUARDED_MIRROR_H2` (h = 2.0 dx).  Measured max |ΔZ|: 0.102 at
    a/dx 20, 0.125 at a/dx 40 (39 s on one thread: slow); as at h = 1.5 dx (0.113 / 0.141) the
    error grows a little with resolution."""
    physics.update(WIDE_GUARDED_MIRROR_H2)
    times, z_sim, err, err_raw = run_dambreak_front(physics, make_dambreak, reference_dir, a_over_dx)
    _report(record_property, max_abs_error_shifted=float(np.max(np.abs(err))),
            max_abs_error_unshifted=float(np.max(np.abs(err_raw))), Z_at_T2_5=float(z_sim[-1]))
    assert np.max(np.abs(err)) <= 0.15, dict(zip(times.round(2), err.round(3)))


@pytest.mark.slow
def test_dambreak_front_converges_with_wide_guarded_mirror_walls_h2(physics, make_dambreak, reference_dir,
                                                                     record_property):
    """The front of :func:`test_dambreak_front_with_wide_guarded_mirror_walls_h2` at a/dx = 20, 40
    and 80 (144 s on one thread): the change of Z(T) between successive resolutions (max over
    T ≤ 2.5) must shrink when a/dx doubles — the front converges, so its numerical error falls with
    resolution even though its distance from Martin & Moyce grows towards the free-slip model's
    own bias (measured: changes 0.046 then 0.021; max |ΔZ| against the data 0.102 / 0.125 / 0.138;
    Richardson's limit at T = 2.0 about 0.15 ahead of the data; docs/validation.md §3c'''').  The
    criterion is the definition of convergence (ratio < 1), no tolerance."""
    physics.update(WIDE_GUARDED_MIRROR_H2)
    fronts, errors = [], []
    for a_over_dx in (20, 40, 80):
        times, z_sim, err, _ = run_dambreak_front(physics, make_dambreak, reference_dir, a_over_dx)
        fronts.append(z_sim)
        errors.append(float(np.max(np.abs(err))))
    changes = [float(np.max(np.abs(fronts[i + 1] - fronts[i]))) for i in range(2)]
    _report(record_property, change_20_40=changes[0], change_40_80=changes[1], ratio=changes[1] / changes[0],
            max_abs_error_20=errors[0], max_abs_error_40=errors[1], max_abs_error_80=errors[2])
    assert changes[1] < changes[0], (changes, errors)


def test_dambreak_front_3d_with_wide_guarded_mirror_walls(physics, reference_dir, record_property):
    """The 3D slice of :func:`test_dambreak_front_3d_with_mirror_walls` (a/dx = 10, a wide) with the
    kernel at h = 1.5 dx (:data:`WIDE_GUARDED_MIRROR`); same tolerance.  Measured max |ΔZ| 0.132
    (h = 1.3 dx: 0.132; at a/dx 20, h = 1.5 dx, twelfth session: 0.116)."""
    physics.update(WIDE_GUARDED_MIRROR)
    times, z_sim, err, err_raw = run_dambreak_front(physics, _dambreak_3d(1.0), reference_dir, 10)
    _report(record_property, max_abs_error_shifted=float(np.max(np.abs(err))),
            max_abs_error_unshifted=float(np.max(np.abs(err_raw))), Z_at_T2_5=float(z_sim[-1]))
    assert np.max(np.abs(err)) <= 0.15, dict(zip(times.round(2), err.round(3)))


def test_dambreak_front_3d_with_mirror_walls(physics, reference_dir, record_property):
    """Martin & Moyce in 3D: the column as a slice a wide between two free-slip side walls (the
    mirror images make them symmetry planes, so the 2D front and its 0.15 tolerance apply), a/dx = 10
    (2 000 particles, ≈ 12 s), with :data:`MIRROR_WALLS_3D`.  Nothing crosses a wall; measured max
    |ΔZ| 0.132 (the front lags by 0.13 at T = 0.25, then leads by up to 0.09), a/dx = 20: 0.132."""
    physics.update(MIRROR_WALLS_3D)
    times, z_sim, err, err_raw = run_dambreak_front(physics, _dambreak_3d(1.0), reference_dir, 10)
    _report(record_property, max_abs_error_shifted=float(np.max(np.abs(err))),
            max_abs_error_unshifted=float(np.max(np.abs(err_raw))), Z_at_T2_5=float(z_sim[-1]))
    assert np.max(np.abs(err)) <= 0.15, dict(zip(times.round(2), err.round(3)))


@pytest.mark.slow
def test_dambreak_front_3d_with_mirror_walls_fine(physics, reference_dir, record_property):
    """As above at a/dx = 20 with the slice a/2 wide (8 000 particles, ≈ 90 s).  Measured max |ΔZ| 0.132."""
    physics.update(MIRROR_WALLS_3D)
    times, z_sim, err, err_raw = run_dambreak_front(physics, _dambreak_3d(0.5), reference_dir, 20)
    _report(record_property, max_abs_error_shifted=float(np.max(np.abs(err))),
            max_abs_error_unshifted=float(np.max(np.abs(err_raw))), Z_at_T2_5=float(z_sim[-1]))
    assert np.max(np.abs(err)) <= 0.15, dict(zip(times.round(2), err.round(3)))


# --------------------------------------------------------------------------- (c) piston flume
def _flume_check(r, target_h, height_tol, celerity_tol, record_property):
    mean_h = float(np.mean(r["heights"]))
    c_err = r["celerity"] / r["celerity_linear"] - 1.0
    # reported, not asserted: the first-harmonic height 2 a₁ (what Biesel's transfer function
    # predicts; docs/validation.md §3e'') beside the criterion's max − min height
    mean_h1 = float(np.nanmean(r["first_harmonic_heights"]))
    _report(record_property, first_harmonic_height_m=mean_h1, first_harmonic_height_rel_error=mean_h1 / target_h - 1.0)
    # reported too: methods.md §10's mass-threshold gauge (α = 0.5 on a line of nodes) beside the
    # highest-particle gauge the criterion reads
    mean_hk = float(np.nanmean(r["kernel_heights"]))
    mean_hk1 = float(np.nanmean(r["kernel_first_harmonic_heights"]))
    _report(record_property, kernel_gauge_height_rel_error=mean_hk / target_h - 1.0,
            kernel_gauge_first_harmonic_rel_error=mean_hk1 / target_h - 1.0,
            kernel_gauge_celerity_rel_error=float(r["kernel_celerity"] / r["celerity_linear"] - 1.0))
    _report(record_property, mean_wave_height_m=mean_h, height_rel_error=mean_h / target_h - 1.0,
            celerity_m_s=float(r["celerity"]), celerity_rel_error=float(c_err), n_fluid=r["sim"].n_fluid,
            steps=r["sim"].step)
    assert abs(mean_h / target_h - 1.0) <= height_tol
    assert abs(c_err) <= celerity_tol


@pytest.mark.xfail(reason='Open (issue 3): at dx = 0.05 the max − min height comes out +32 % with the defaults on 2026-12-18 (criterion 5 %; the first-harmonic height −29 %, celerity −0.9 %, criterion 2 %); the second session measured +11 %, the twenty-third +4.3 % and celerity −1.9 % (an xpass by chance after a round-off-level change of the pair sums; first-harmonic height −35 %; the twenty-sixth +21.1 % and −1.6 % after the round-off-level change of the boundary force), and H from +1.5 to +22 % and celerity from −8 to +0.7 % across the wall / SPS / k_MK options: at 2 particles per wave height the furthest-particle gauge is noise (docs/validation.md §8).', strict=False, raises=AssertionError)
def test_piston_flume_coarse(physics, record_property):
    """Coarse piston flume, h = 0.5 m, H = 0.1 m, T = 1.5 s (Biesel stroke, 1-period ramp), dx = 0.05
    (10 particles per depth, 2 per wave height), 12 m flat flume with a vertical end wall.

    Gauges every 0.25 m from 3h = 1.5 m to 3.0 m (≈ 1.06 L, not 5 L: the coarse flume is short); window
    4.5-7.5 s (two periods after the ramped front has passed; the end-wall reflection, whose leading edge
    travels at up to √(gh) = 2.2 m/s, is back at x = 3 m only after ≈ 9.5 s; a 9 m flume gave +16 % in H
    and +8 % in celerity from the reflection, a one-period window +8 % in celerity from the transient).  Tolerances are methods.md
    §13's (H within 5 % of target, celerity within 2 % of ω/k), unchanged (docs/validation.md).
    """
    r = run_flume(physics, 0.05, np.arange(1.5, 3.01, 0.25), (4.5, 7.5))
    _flume_check(r, 0.1, 0.05, 0.02, record_property)


@pytest.mark.slow
@pytest.mark.xfail(reason="Open (issue 3): with methods.md's defaults the waves decay along the flume (standard "
                          "pressure gradient, docs/validation.md 3c'): max - min H -31.2 % with this gauge, mean H "
                          "per period -47.5 % with methods.md's mass-threshold gauge, 2a1 -49 %, celerity +1.0 % "
                          "(criterion 5 %).", strict=False, raises=AssertionError)
def test_piston_flume_biesel(physics, record_property):
    """methods.md §13: mean H within 5 % of the target at 3h to 5L (here 1.5 m to 14 m = 5 L), celerity
    within 2 % of ω/k, at dx = 0.02 (25 particles per depth, 5 per wave height), 24 m flume so that
    the end-wall reflection misses the window 11.5-14.5 s.  30 000 particles, 68 265 steps: 49 min
    on 2 threads (2026-12-19, benchmarks/flume_waves.py, docs/flume_waves_defaults_2026-12-19.jsonl)."""
    r = run_flume(physics, 0.02, np.arange(1.5, 14.01, 0.5), (11.5, 14.5), flat_length_m=24.0)
    _flume_check(r, 0.1, 0.05, 0.02, record_property)


@pytest.mark.slow
def test_piston_flume_biesel_with_gradient_correction(physics, record_property):
    """The slow Biesel flume above, same set-up and criteria, with the kernel gradient correction
    (physics.gradient_correction.mode = kgc) blended in between 0.5 and 0.8 of M's smallest eigenvalue
    (docs/validation.md §3c'').  Measured 2026-12-17: mean H +3.1 %, celerity −1.8 % (one thread,
    7 119 s, 66 701 steps; benchmarks/flume_waves.py, docs/flume_waves_kgc_2026-12-17.jsonl)."""
    physics["gradient_correction"] = dict(physics["gradient_correction"], mode="kgc", support=[0.5, 0.8])
    r = run_flume(physics, 0.02, np.arange(1.5, 14.01, 0.5), (11.5, 14.5), flat_length_m=24.0)
    _flume_check(r, 0.1, 0.05, 0.02, record_property)


@pytest.mark.slow
@pytest.mark.xfail(reason="Open (issue 3): with the wide guarded mirror walls the slow Biesel flume's celerity passes "
                          "(+0.47 %) but its max - min height is +15.1 % (criterion 5 %); the first harmonic 2a1 is "
                          "0.100-0.106 m at 1.5-3 m and decays to 0.079-0.088 m at 11-14 m (mean -7.7 %), the "
                          "standard pressure gradient's damping (docs/validation.md 3e'').", strict=False,
                   raises=AssertionError)
def test_piston_flume_biesel_with_wide_guarded_mirror_walls(physics, record_property):
    """The slow Biesel flume above, same set-up and criteria, with :data:`WIDE_GUARDED_MIRROR`.
    Measured 2026-12-18 (one thread, beside other jobs, 5 904 s, 59 451 steps;
    benchmarks/flume_waves.py): max - min H +15.1 %, 2a1 -7.7 %, celerity +0.47 %."""
    physics.update(WIDE_GUARDED_MIRROR)
    r = run_flume(physics, 0.02, np.arange(1.5, 14.01, 0.5), (11.5, 14.5), flat_length_m=24.0)
    _flume_check(r, 0.1, 0.05, 0.02, record_property)


def _flume_check_as_methods_reads_it(r, gauges_x, window, record_property, target_h=0.1):
    """methods.md's reading of the Biesel criterion: the water level from §10's mass-threshold gauge,
    §13's mean wave height H as the crest-to-trough height of each whole period of the window,
    averaged over the periods and the gauges (:func:`surfsph.stability.wave_statistics`); H within
    5 % of the target and the celerity (first-harmonic phase, same gauge) within 2 % of ω/k."""
    from surfsph.stability import wave_statistics

    omega = r["motion"].omega
    mean_h, _ = wave_statistics(r["times_s"], r["kernel_eta_m"], gauges_x, omega, window)
    particle_h, _ = wave_statistics(r["times_s"], r["eta_m"], gauges_x, omega, window)
    c_err = float(r["kernel_celerity"] / r["celerity_linear"] - 1.0)
    _report(record_property, kernel_gauge_mean_height_rel_error=mean_h / target_h - 1.0,
            particle_gauge_mean_height_rel_error=particle_h / target_h - 1.0,
            kernel_gauge_first_harmonic_rel_error=float(np.nanmean(r["kernel_first_harmonic_heights"])) / target_h - 1.0,
            kernel_gauge_celerity_rel_error=c_err, n_fluid=r["sim"].n_fluid, steps=r["sim"].step)
    assert abs(mean_h / target_h - 1.0) <= 0.05
    assert abs(c_err) <= 0.02


def test_piston_flume_coarse_with_wide_guarded_mirror_walls_h2(physics, record_property):
    """The coarse flume of :func:`test_piston_flume_coarse` (dx 0.05, 12 m, gauges 1.5-3 m, window
    4.5-7.5 s) with :data:`WIDE_GUARDED_MIRROR_H2` and Madsen's paddle term, read as methods.md asks
    (:func:`_flume_check_as_methods_reads_it`).
    Measured 2026-12-18 (benchmarks/flume_waves.py, 58 s): mean H +4.5 %, celerity +0.97 % (the
    highest-particle gauge: +17 % per period, +34 % max − min, celerity +3.3 %); the first-order
    paddle gives the same (+4.5 %, +0.95 %), h = 1.5 dx −0.6 % / +1.75 %, and methods.md's
    defaults −27 % / −5.3 % (the damping of docs/validation.md §3c').  Its height passes by 0.5 %, so
    its sensitivity was measured (2026-12-19, docs/flume_waves_coarse_h2_sensitivity_2026-12-19.jsonl):
    1 and 2 threads, and C = 0.3 (1 + 1e-9) or (1 + 1e-6), give the same mean H and celerity to every
    printed digit (+4.49 %, +0.97 %); C = 0.29 gives +4.52 % / +0.99 % — round-off moves it by far
    less than the margin, so it runs in the normal suite (≈ 1 min)."""
    physics.update(WIDE_GUARDED_MIRROR_H2)
    gauges_x = np.arange(1.5, 3.01, 0.25)
    window = (4.5, 7.5)
    r = run_flume(physics, 0.05, gauges_x, window, second_order=True)
    _flume_check_as_methods_reads_it(r, gauges_x, window, record_property)


@pytest.mark.slow
def test_piston_flume_biesel_with_wide_guarded_mirror_walls_h2(physics, record_property):
    """The slow Biesel flume above (dx 0.02, 24 m, gauges 1.5-14 m = 3h-5L, window 11.5-14.5 s) with
    :data:`WIDE_GUARDED_MIRROR_H2` (h = 2.0 dx) and Madsen's second-order paddle term (methods.md §9's
    option, which keeps the paddle from radiating a free second harmonic), read as methods.md asks:
    the water level by §10's mass-threshold gauge (α = 0.5 on a line of nodes) and §13's mean wave
    height H as the crest-to-trough height of each whole period of the window, averaged over the
    periods and the gauges (:func:`surfsph.stability.wave_statistics`); criteria unchanged, H within
    5 % of 0.1 m and the celerity within 2 % of ω/k.  Measured 2026-12-18 (benchmarks/flume_waves.py
    --second-order --threads 2, the same run_flume call; 2 010 s, 44 257 steps): mean H **+0.7 %**,
    celerity +0.62 %; reported beside them: the window's max − min with this gauge +5.6 %, 2a₁ −2.2 %
    (0.106 m at 1.5 m, 0.091-0.099 m at 12-14 m), and the highest-particle gauge of the tests above
    +17.8 % (per period) / +30.4 % (max − min).  First-order paddle, same walls (no records kept):
    mass-threshold max − min +5.7 %, 2a₁ −1.6 %, celerity +0.40 %."""
    physics.update(WIDE_GUARDED_MIRROR_H2)
    gauges_x = np.arange(1.5, 14.01, 0.5)
    window = (11.5, 14.5)
    r = run_flume(physics, 0.02, gauges_x, window, flat_length_m=24.0, second_order=True)
    _flume_check_as_methods_reads_it(r, gauges_x, window, record_property)


# --------------------------------------------------------------------------- (c') standing wave
@pytest.fixture(scope="module")
def standing_wave_run(physics_defaults):
    """One run of surfsph.standing_wave at dx = 0.04 m (852 particles, 3 periods, ~15 s on one
    thread) shared by the two tests below."""
    import copy

    import numba

    from surfsph.standing_wave import run_standing_wave

    old = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        return run_standing_wave(copy.deepcopy(physics_defaults), 0.04, periods=3.0, amplitude_m=0.05)
    finally:
        numba.set_num_threads(old)


def test_standing_wave_period_matches_linear_dispersion(standing_wave_run, record_property):
    """Standing mode a = 0.05 m, k = 2.22298 rad/m in h = 0.5 m (linear T = 1.500 s) in a tank one
    wavelength long (surfsph.standing_wave).  The period from the zero crossings of the mode's velocity
    amplitude B(t) (least-squares slope of crossing time against crossing number = T/2) must be within
    2 % of 2π/√(g k tanh kh): methods.md §13's celerity criterion, since with k fixed by the tank
    c = ω/k and the period carry the same relative error."""
    r = standing_wave_run
    t, b = r["times_s"], r["b"]
    i = np.where(np.sign(b[:-1]) * np.sign(b[1:]) < 0)[0]
    crossings = t[i] - b[i] * (t[i + 1] - t[i]) / (b[i + 1] - b[i])
    assert crossings.size >= 4, crossings
    period = 2.0 * np.polyfit(np.arange(crossings.size), crossings, 1)[0]
    err = period / r["period_s"] - 1.0
    _report(record_property, period_s=float(period), period_linear_s=float(r["period_s"]), period_rel_error=float(err))
    assert abs(err) <= 0.02


@pytest.mark.xfail(reason="Open (issue 3): with the defaults the mode keeps 0.75 of its velocity amplitude after "
                          "one period and 0.55 after two (criterion 0.973): 28 % loss per period at dx 0.04 m, 16 % "
                          "at 0.02 m; a larger h/dx (7-10 % at h = 1.5-2.0 dx, dx 0.02) and the kernel gradient "
                          "correction option (4.5 %; 1.7 % with delta-SPH, dx 0.02) reduce it, and the wide "
                          "guarded mirror walls at h = 2.0 dx keep 0.975 at dx 0.02 (1.2 % per period; slow "
                          "test below) but 0.958 at this test's dx 0.04 "
                          "(docs/validation.md §3c', §3c'', §3c'''').", strict=False, raises=AssertionError)
def test_standing_wave_keeps_its_amplitude(standing_wave_run, record_property):
    """Numerical damping of the same standing wave.  Inviscid linear theory keeps max |B| at 1 in every
    period (viscous decay exp(−2νk²t) is 1.5e-5 per period for water here (2νk²T), Lamb 1932, ch. XI).
    Tolerance from the piston-flume criterion (methods.md §13: mean H within 5 % from 3h to 5L): in
    that flume (h = 0.5 m, T = 1.5 s, c_g = 1.40 m/s) the waves reach the gauges at 1.5-14.1 m after
    3.7 periods on average, so keeping the mean height within 5 % needs r ≥ 0.95^(1/3.7) = 0.986 per
    period; over the two periods before the third, max |B| over [2T, 3T) ≥ 0.986² = 0.973."""
    kept = standing_wave_run["b_max_per_period"]
    _report(record_property, b_max_period_1=kept[1], b_max_period_2=kept[2])
    assert kept[2] >= 0.973, kept


@pytest.mark.slow
def test_standing_wave_keeps_its_amplitude_with_wide_guarded_walls_h2(physics, record_property):
    """The criterion of :func:`test_standing_wave_keeps_its_amplitude` (max |B| over [2T, 3T)
    ≥ 0.973) at dx = 0.02 m with :data:`WIDE_GUARDED_MIRROR_H2` (h = 2.0 dx), C = 0.3.  Measured
    (benchmarks/wave_damping.py, 4 periods): max |B| 0.980 / 0.975 / 0.957 over [T, 2T) / [2T, 3T) /
    [3T, 4T), 1.2 % per period; this test 0.9747 (dx 0.04: 0.958 over [2T, 3T), so the coarse test
    would fail; h = 1.5 dx at dx 0.02: 0.923).  About 3 minutes on one thread."""
    import numba

    from surfsph.standing_wave import run_standing_wave

    physics.update(WIDE_GUARDED_MIRROR_H2)
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        r = run_standing_wave(physics, 0.02, periods=3.0, amplitude_m=0.05)
    finally:
        numba.set_num_threads(old)
    kept = r["b_max_per_period"]
    _report(record_property, b_max_period_1=kept[1], b_max_period_2=kept[2])
    assert kept[2] >= 0.973, kept


# --------------------------------------------------------------------------- (f) set-up on a plane beach (docs/validation.md §3f)
BEACH = dict(depth_m=0.25, wave_height_m=0.06, period_s=1.2, beach_slope=1.0 / 12.0, flat_length_m=2.5)
BEACH_DX = 0.015
BEACH_WINDOW = (9.6, 21.6)  # ten periods, after the waves and their set-up have reached the beach


def run_beach_setup(physics):
    """The plane beach of benchmarks/beach_setup.py (its defaults: h 0.25 m, H 0.06 m, T 1.2 s, 1:12
    beach from x = 2.5 m, dx 0.015, gauges every 0.05 m from 3h to 2.5 dx of still water)."""
    from surfsph.beach import analyse_setup, run_beach

    shallowest = 2.5 * BEACH_DX
    x_last = BEACH["flat_length_m"] + (BEACH["depth_m"] - shallowest) / BEACH["beach_slope"]
    gauges_x = np.arange(3.0 * BEACH["depth_m"], x_last + 1e-9, 0.05)
    r = run_beach(physics, BEACH_DX, gauges_x, BEACH_WINDOW[1], **BEACH)
    return analyse_setup(r["times_s"], r["eta_m"], gauges_x, r["still_water_depth_m"], BEACH_WINDOW,
                         BEACH["period_s"], G, inner_surf_min_depth_m=shallowest, min_wet_fraction=0.95)


def _report_beach(a, record_property):
    out = a["outside"]
    resid = a["setup_m"][out] - a["theory_set_down_m"][out]
    resid_mean, resid_std = (float(np.mean(resid)), float(np.std(resid))) if resid.size else (math.nan, math.nan)
    _report(record_property, breaks=a["breaks"], break_x_m=a["break_x_m"], break_depth_m=a["break_depth_m"],
            break_height_m=a["break_height_m"], n_inner=int(a["inside"].sum()), K_fit=a.get("K_fit"),
            gamma_mean=a.get("gamma_mean"), K_gamma_min=a.get("K_gamma_min"), K_gamma_max=a.get("K_gamma_max"),
            shape_factor_mean=a.get("shape_factor_mean"), K_shape_min=a.get("K_shape_min"),
            K_shape_max=a.get("K_shape_max"), offshore_setup_minus_theory_mean_m=resid_mean,
            offshore_setup_minus_theory_std_m=resid_std, shallowest_gauge_setup_m=float(a["setup_m"][-1]))
    assert a["breaks"], f"no break point over the gauges (largest H {a['break_height_m']:.4f} m offshore)"
    assert a["inside"].sum() >= 3, f"only {int(a['inside'].sum())} wet gauges in the inner surf zone"


def _check_beach_momentum_balance(a, record_property):
    """The surf zone's momentum balance: the waves break over the beach and, in the inner surf zone
    (wet gauges shoreward of the break point), the set-up's slope K = −dη̄/dh equals
    1/(1 + D²/(3⟨η'²⟩)), the radiation stress of the run's own waves (shallow water, E = ρ g ⟨η'²⟩,
    surfsph.beach.setup_slope_factor_from_variance).  Tolerance: the run's own spread of that K
    across the inner gauges (the theory takes it constant): K_fit must lie between its smallest and
    largest value.  The set-down outside the breakers (−H²k/(8 sinh 2kh): 0.5-4 mm here,
    0.03-0.3 dx) is reported, not asserted: at this dx it is below what the mass-threshold gauge
    resolves (docs/validation.md §3f)."""
    _report_beach(a, record_property)
    assert a["K_shape_min"] <= a["K_fit"] <= a["K_shape_max"], (a["K_fit"], a["K_shape_min"], a["K_shape_max"])


def _check_beach_bowen(a, record_property):
    """methods.md §13 as written: K = 1/(1 + 8/(3γ²)) with γ = H/(h + η̄) computed by the run
    (Bowen et al. 1968); tolerance the run's spread of γ: K_fit between K(γ_min) and K(γ_max)."""
    _report_beach(a, record_property)
    lo, hi = sorted((a["K_gamma_min"], a["K_gamma_max"]))
    assert lo <= a["K_fit"] <= hi, (a["K_fit"], lo, hi, a["gamma_mean"])


@pytest.fixture(scope="module")
def beach_h2(physics_defaults):
    """One run of the plane beach with :data:`WIDE_GUARDED_MIRROR_H2` (≈ 13 min on one thread),
    shared by the two tests that read it."""
    import copy

    physics = copy.deepcopy(physics_defaults)
    physics.update(WIDE_GUARDED_MIRROR_H2)
    return run_beach_setup(physics)


@pytest.mark.slow
@pytest.mark.xfail(reason="Open (issue 3): with methods.md's defaults the waves decay "
                   "before they can break: H 0.059 m at x = 0.75 m, 0.041 m at the toe, 0.017-0.030 m in the "
                   "shallowest gauges (H/(h + η̄) at most 0.64), so the largest H stands at the deepest gauge and "
                   "there is no surf zone; the mean level falls shoreward (+2.5 to +3.5 mm over the flat, -4.7 mm "
                   "at h = 0.046 m).  Measured 2026-12-20 with 0.1 m gauges (benchmarks/beach_setup.py "
                   "--gauge-step 0.1), the damping of docs/validation.md §3c'.  Bug report, not a tolerance to widen.", strict=False, raises=AssertionError)
def test_plane_beach_setup(physics, record_property):
    """Set-up on a plane beach (methods.md §13) with methods.md's defaults (≈ 8 min on one thread)."""
    _check_beach_momentum_balance(run_beach_setup(physics), record_property)


@pytest.mark.slow
def test_plane_beach_setup_with_wide_guarded_mirror_walls_h2(beach_h2, record_property):
    """The beach with :data:`WIDE_GUARDED_MIRROR_H2`: the set-up balances the radiation stress of
    the run's own waves.  Measured (benchmarks/beach_setup.py, 2026-12-20): break point at
    x = 4.55 m (h 0.079 m, H 0.086 m), six inner-surf gauges at 4.60-4.85 m, K_fit = 0.186 within
    0.181-0.199 (mean 0.190); shape factor ⟨η'²⟩/H² 0.088 there (0.112 offshore; a sinusoid's 1/8)."""
    _check_beach_momentum_balance(beach_h2, record_property)


@pytest.mark.slow
@pytest.mark.xfail(reason="Open (issue 3): read with methods.md's K = 1/(1 + 8/(3γ²)) and the "
                   "run's γ = H/(h + η̄) = 0.87-1.05 (mean 0.95), K(γ) = 0.221-0.292 while the set-up's slope is "
                   "0.186: that K takes a sinusoid's energy ρ g H²/8, and these surf-zone waves are bores with "
                   "⟨η'²⟩/H² = 0.088 — with their own variance the balance holds (0.181-0.199; the test above).  "
                   "Measured 2026-12-20 (benchmarks/beach_setup.py, docs/validation.md §3f).", strict=False, raises=AssertionError)
def test_plane_beach_setup_bowen_gamma_with_wide_guarded_mirror_walls_h2(beach_h2, record_property):
    """The same run read with methods.md's K(γ), which takes sinusoidal waves."""
    _check_beach_bowen(beach_h2, record_property)


# --------------------------------------------------------------------------- (d) Poiseuille balance
def _lattice_viscous_factor(h_over_dx: float) -> float:
    """Σ_b V_b F(r) r² z_b² / (r² + η²) · (−1) on a unit 2D lattice (dx = 1): the factor by which the
    Morris laminar operator reproduces ν ∂²u/∂z² for a quadratic u(z) at an interior particle
    (continuum value 1; the lattice moment of Wendland C2 and the η² = 0.01 h² regularisation set it)."""
    h = h_over_dx
    n = int(2 * h) + 2
    i, j = np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1), indexing="ij")
    x, z = i.ravel().astype(float), j.ravel().astype(float)
    r2 = x * x + z * z
    keep = (r2 > 0) & (r2 < 4 * h * h)
    r = np.sqrt(r2[keep])
    alpha = 7.0 / (4.0 * math.pi * h * h)
    f = -5.0 * alpha / (h * h) * (1.0 - 0.5 * r / h) ** 3
    return float(-np.sum(f * r2[keep] * z[keep] ** 2 / (r2[keep] + 0.01 * h * h)))


@pytest.mark.parametrize("h_over_dx", [1.3, 1.5])
def test_poiseuille_profile_balances_the_body_force(physics, h_over_dx, record_property):
    """Steady plane Poiseuille flow u(z) = F z (L − z)/(2ν) (methods.md §13) is a fixed point of the
    momentum equation when the laminar term gives ν ∂²u/∂z² = −F.  With ρ = ρ0 (P = 0), g = 0, no SPS,
    the interior acceleration (particles 2h from the lattice edges) must equal F × the lattice factor
    of the Morris operator computed independently above, to round-off, at every dx; and that factor
    must be within 4 % (h = 1.3 dx) / 2 % (h = 1.5 dx) of the continuum value 1 (measured 0.963 and
    0.985: Wendland C2's discrete second moment at h/dx = 1.3 plus the 1 % of the η² regularisation).
    The steady SPS profile is therefore u_exact / factor.  (Plates are not modelled: the
    Monaghan–Kajtar wall is free-slip, so the wall-bounded transient of Morris et al. 1997 does not
    apply to this boundary model.)"""
    from surfsph.sph.solver import Simulation, SolverSettings

    physics["sps"]["enabled"] = False
    physics["smoothing_length_ratio"] = h_over_dx
    factor = _lattice_viscous_factor(h_over_dx)
    assert abs(factor - 1.0) < (0.04 if h_over_dx == 1.3 else 0.02)
    for dx in (0.02, 0.01):
        L = W = 0.4
        s = SolverSettings.from_config(physics, 2, dx, depth_m=L, fall_height_m=L, still_water_level_m=L)
        s.gravity_m_s2 = 0.0
        force = 1e-4  # m/s², u_max = F L²/(8ν) = 2 m/s for ν = 1e-6
        pts = geometry.fill_fluid(dx, (0.0, W), L)
        vel = np.zeros_like(pts)
        vel[:, 0] = force / (2 * s.laminar_viscosity_m2_s) * pts[:, 1] * (L - pts[:, 1])
        rho = np.full(len(pts), s.reference_density_kg_m3)
        sim = Simulation(s, pts, vel, rho, rho * dx**2, np.zeros((0, 2)), [-0.1, -0.1], [W + 0.1, L + 0.1])
        sim.evaluate(sim.pos, sim.vel, sim.rho)
        x, z = sim.pos[:, 0], sim.pos[:, 1]
        edge = 2 * s.smoothing_length_m + 0.5 * dx
        inner = (x > edge) & (x < W - edge) & (z > edge) & (z < L - edge)
        ratio = -sim.acc[inner, 0] / force
        _report(record_property, **{f"factor_dx{dx}": float(ratio.mean())})
        np.testing.assert_allclose(ratio, factor, rtol=1e-9)
        assert np.max(np.abs(sim.acc[inner, 1])) < 1e-9 * force


def test_stokes_first_problem_over_a_no_slip_mirror_bed(physics, record_property):
    """Stokes' first problem, seen from the layer: fluid moving at U over a bed at rest (z = 0, an
    analytic plane with mirror images and ``wall_image_slip: no_slip``), g = 0, no SPS, ν = 0.01 m²/s
    so that the boundary layer grows to √(ν t) = 10 dx in t = 1 s.  Far from the layer's ends the
    velocity must be u(z, t) = U [erf(z/(2√(ν_e t))) − erfc((2D − z)/(2√(ν_e t)))] (Stokes' solution,
    e.g. Batchelor 1967 ch. 4, with the image that keeps the free surface z = D stress-free; the
    next images are below 1e-7 U), with ν_e the laminar operator's lattice value
    ν × :func:`_lattice_viscous_factor` (0.963 at h = 1.3 dx, computed independently above).
    Measured max |u − u_exact| / U: 0.19 % at t = 0.25 s (δ = 5 dx), 0.08 % at 0.5 s, 0.05 % at 1 s
    (falling as δ/dx grows, as the operator's O((dx/δ)²) truncation should).  Tolerance 0.5 % of U,
    2.6 × the largest of them, chosen so that the test discriminates: a bed that reverses only 80 %
    of the velocity (20 % slip) gives 0.58 %, the continuum ν in place of ν_e 1.1 %, and a free-slip
    bed leaves u = U (97 %)."""
    from surfsph.sph.solver import Simulation, SolverSettings, Walls

    physics.update(boundary_model="analytic", wall_images="mirror", wall_image_slip="no_slip",
                   boundary_force_coefficient_2d=0.0, laminar_viscosity_m2_s=0.01)
    physics["sps"]["enabled"] = False
    dx, length, depth, u0 = 0.01, 2.0, 0.4, 0.02
    # c0 = 10 √(2 g · 5 mm) = 3.1 m/s: Mach 0.006
    s = SolverSettings.from_config(physics, 2, dx, depth_m=depth, fall_height_m=0.005, still_water_level_m=depth)
    s.gravity_m_s2 = 0.0
    pts = geometry.fill_fluid(dx, (0.0, length), depth)
    vel = np.zeros_like(pts)
    vel[:, 0] = u0
    rho = np.full(len(pts), s.reference_density_kg_m3)
    sim = Simulation(s, pts, vel, rho, rho * dx**2, np.zeros((0, 2)), [-0.5, -0.1], [length + 0.5, depth + 0.2],
                     walls=Walls(planes=np.array([[0.0, 0.0, 0.0, 1.0]])))
    nu_e = s.laminar_viscosity_m2_s * _lattice_viscous_factor(physics["smoothing_length_ratio"])
    errors = {}
    for t in (0.25, 0.5, 1.0):
        runner.run(sim, t, progress_interval_wall_s=1e9)
        x, z = sim.pos[:, 0], sim.pos[:, 1]
        mid = (x > 0.8) & (x < 1.2)  # 0.8 m from either end of the layer
        scale = 2.0 * math.sqrt(nu_e * t)
        exact = u0 * np.array([math.erf(zz / scale) - math.erfc((2.0 * depth - zz) / scale) for zz in z[mid]])
        errors[t] = float(np.max(np.abs(sim.vel[mid, 0] - exact)) / u0)
    _report(record_property, **{f"max_error_over_U_t{t:g}": e for t, e in errors.items()}, steps=sim.step)
    assert max(errors.values()) <= 0.005, errors
