"""Speed options of issue 7 against their references: the analytic Monaghan–Kajtar wall against the
boundary-particle lattice it replaces, and the lagged SPS stress against the pre-pass."""

from __future__ import annotations

import math

import numpy as np
import pytest

from surfsph.sph import forces, geometry, kernels, neighbours
from surfsph.sph.solver import Simulation, SolverSettings, Walls, hydrostatic_density
from surfsph.sph import runner

DX = 0.02


def _lattice_sum(dim, distance, offset, h, db):
    """Normal component of Σ_k (r/r²) Φ(r/h) over a plane lattice at spacing db, fluid at height d."""
    n = int(math.ceil(2 * h / db)) + 2
    ticks = (np.arange(-n, n + 1) * db)
    if dim == 3:
        gx, gy = np.meshgrid(ticks + offset[0], ticks + offset[1])
        r2 = gx**2 + gy**2 + distance**2
    else:
        r2 = (ticks + offset[0]) ** 2 + distance**2
    q = np.sqrt(r2) / h
    phi = np.where(q < 2, (1 - q / 2) ** 4 * (1 + 2 * q), 0.0)
    return float(np.sum(phi * distance / r2))


def _disturb(sim, out, rng):
    """The same disturbance for every variant of one state: 0.1 m/s random velocities and 1e-3
    random density factors, drawn on the first call (kept in ``out``), then the lists rebuilt."""
    if not out:
        out["vel0"] = rng.normal(scale=0.1, size=sim.vel.shape)
        out["factor"] = 1.0 + rng.normal(scale=1e-3, size=sim.rho.shape)
    sim.vel[:] = out["vel0"]
    sim.rho *= out["factor"]
    sim.rebuild()


@pytest.mark.parametrize("dim", [2, 3])
def test_wall_profile_is_the_lateral_average_of_the_particle_wall(dim):
    """G(d) (forces.wall_force_profile, no stiffening) = the boundary-lattice sum averaged over the
    lateral position of the fluid particle (exact identity: a lattice sum averaged over one cell is the
    integral over the plane divided by the cell area).  Tolerance 2e-3 relative: a 12^(d-1)-point
    midpoint average of the lattice sum, whose own error at d ≥ 0.2 dx is below 1e-3 (measured)."""
    h = 1.3 * DX
    db = DX / 3
    table, step = forces.wall_force_profile(dim, h, db, 0.0, 0.05 * DX)
    m = 12
    offsets = (np.arange(m) + 0.5) / m * db
    for d_over_dx in (0.2, 0.33, 0.5, 0.8, 1.2, 1.8, 2.4):
        d = d_over_dx * DX
        if dim == 3:
            avg = np.mean([_lattice_sum(3, d, (a, b), h, db) for a in offsets for b in offsets])
        else:
            avg = np.mean([_lattice_sum(2, d, (a,), h, db) for a in offsets])
        g = float(np.interp(d, np.arange(table.size) * step, table))
        assert g == pytest.approx(avg, rel=2e-3, abs=1e-6 / DX), d_over_dx


def test_stiffened_profile_only_changes_the_near_wall_part():
    h, db = 1.3 * DX, DX / 3
    plain, step = forces.wall_force_profile(3, h, db, 0.0, 0.05 * DX)
    stiff, _ = forces.wall_force_profile(3, h, db, DX / 3, 0.05 * DX)
    d = np.arange(plain.size) * step
    far = d >= DX / 3
    assert np.array_equal(plain[far], stiff[far])
    assert np.all(stiff[~far] >= plain[~far])
    assert np.all(np.diff(stiff[d <= DX / 3]) <= 1e-9 * stiff.max())  # grows monotonically towards the wall
    # the plain 3D profile vanishes at the wall: the weakness the stiffening removes
    assert plain[0] == 0.0 and stiff[0] > 5 * plain[np.argmin(np.abs(d - 0.5 * DX))]


@pytest.mark.parametrize("dim", [2, 3])
def test_guarded_profile_acts_only_inside_its_range(dim):
    """physics.wall_guard_ratio (forces.wall_force_profile's guard_distance_m): G_g(d) = G(d) − G(d_g)
    for d < d_g and 0 beyond, G being the stiffened profile.  So still water at the rest distance dx/2
    feels nothing, the force is continuous at d_g and still grows towards the wall."""
    h, db = 1.3 * DX, DX / 3
    stiff, step = forces.wall_force_profile(dim, h, db, DX / 3, 0.05 * DX)
    d_guard = 0.25 * DX
    guarded, _ = forces.wall_force_profile(dim, h, db, DX / 3, 0.05 * DX, guard_distance_m=d_guard)
    d = np.arange(stiff.size) * step
    inside = d < d_guard
    g_at_guard = float(np.interp(d_guard, d, stiff))
    assert np.all(guarded[~inside] == 0.0)
    np.testing.assert_allclose(guarded[inside], stiff[inside] - g_at_guard, rtol=0, atol=1e-12 * stiff.max())
    assert np.all(guarded[inside] >= 0.0)
    assert np.all(np.diff(guarded[d <= d_guard]) <= 1e-9 * stiff.max())  # monotone towards the wall
    last_inside = np.flatnonzero(inside)[-1]  # continuous at d_g: the last sample is within one step's slope
    assert guarded[last_inside] <= (stiff[last_inside - 1] - stiff[last_inside]) + 1e-12
    assert guarded[0] > 0.5 * stiff[0]  # at the wall most of the stiffened force remains


def test_wall_guard_needs_analytic_walls_and_a_range_below_dx(physics_defaults):
    from surfsph.sph.solver import Simulation

    for model, ratio, message in (("particles", 0.25, "wall_guard_ratio > 0 needs physics.boundary_model: analytic"),
                                  ("analytic", 1.5, r"wall_guard_ratio is 1.5; allowed: 0 \(off\)"),
                                  ("analytic", -0.1, r"wall_guard_ratio is -0.1; allowed")):
        physics = dict(physics_defaults, boundary_model=model, wall_guard_ratio=ratio)
        s = SolverSettings.from_config(physics, 2, DX, depth_m=0.2, fall_height_m=0.2, still_water_level_m=0.2)
        with pytest.raises(ValueError, match=message):
            Simulation(s, np.array([[0.1, 0.1]]), np.zeros((1, 2)), np.array([1000.0]), np.array([DX * DX]),
                       np.zeros((0, 2)), [-1.0, -1.0], [1.0, 1.0])


def _tank(physics, dim, walls_model, width=0.3, depth=0.2, offset_x_m=0.0, walls_at_float32_points=False):
    """A still tank of fluid on a dx lattice; ``offset_x_m`` moves the whole scene along x;
    ``walls_at_float32_points``: the boundary particles (float64) at their float32-rounded points."""
    physics = dict(physics, boundary_model=walls_model)
    s = SolverSettings.from_config(physics, dim, DX, depth_m=depth, fall_height_m=depth, still_water_level_m=depth)
    db = DX / s.boundary_spacing_ratio
    if dim == 2:
        fluid = geometry.fill_fluid(DX, (0.0, width), depth)
        bnd = geometry.box_walls_2d(db, width, depth + 0.1, overhang_m=s.support_radius_m)
        planes = [[0, 0, 0, 1.0], [0, 0, 1.0, 0], [width, 0, -1.0, 0]]
        lo, hi = [-0.1, -0.1], [width + 0.1, depth + 0.2]
    else:
        fluid = geometry.fill_fluid(DX, (0.0, width), depth, y_range=(0.0, width))
        bnd = geometry.box_walls_3d(db, width, width, depth + 0.1)
        planes = [[0, 0, 0, 0, 0, 1.0], [0, 0, 0, 1.0, 0, 0], [width, 0, 0, -1.0, 0, 0],
                  [0, 0, 0, 0, 1.0, 0], [0, width, 0, 0, -1.0, 0]]
        lo, hi = [-0.1] * 3, [width + 0.1, width + 0.1, depth + 0.2]
    rho = hydrostatic_density(fluid[:, -1], depth, s)
    planes = np.array(planes, dtype=float)
    fluid[:, 0] += offset_x_m
    bnd[:, 0] += offset_x_m
    planes[:, 0] += offset_x_m
    lo[0] += offset_x_m
    hi[0] += offset_x_m
    if walls_at_float32_points:
        bnd = bnd.astype(np.float32).astype(np.float64)
    return Simulation(s, fluid, np.zeros_like(fluid), rho, rho * DX**dim, bnd, lo, hi, walls=Walls(planes=planes))


@pytest.mark.parametrize("dim", [2, 3])
def test_analytic_wall_pushes_the_bottom_layer_as_the_particle_wall(physics, dim):
    """At t = 0 the bottom layer sits at dx/2, where the particle wall's sum is uniform along the wall
    to 6e-4 (3D) / 1e-6 (2D) of its value: both models must give the same vertical acceleration of the
    interior bottom layer (within 1e-3 of the wall force there) and the same interior accelerations."""
    sims = {m: _tank(physics, dim, m) for m in ("particles", "analytic")}
    acc = {}
    for m, sim in sims.items():
        sim.evaluate(sim.pos, sim.vel, sim.rho)
        order = np.lexsort(sim.pos.T[::-1])
        acc[m] = (sim.pos[order], sim.acc[order])
    pos = acc["particles"][0]
    assert np.array_equal(pos, acc["analytic"][0])
    x, z = pos[:, 0], pos[:, -1]
    inner = (x > 0.1) & (x < 0.2)
    if dim == 3:
        inner &= (pos[:, 1] > 0.1) & (pos[:, 1] < 0.2)
    bottom = inner & (np.abs(z - 0.5 * DX) < 1e-9)
    s = sims["analytic"].settings
    k_over_beta = s.boundary_scale * max(s.still_water_level_m - 0.5 * DX, s.boundary_depth_floor_m)
    wall_force = k_over_beta * float(np.interp(0.5 * DX, np.arange(sims["analytic"].wall_table.size)
                                               * sims["analytic"].wall_step, sims["analytic"].wall_table))
    diff = np.abs(acc["particles"][1][bottom, -1] - acc["analytic"][1][bottom, -1])
    assert diff.max() < 1e-3 * wall_force
    mid = inner & (z > 4 * s.smoothing_length_m)
    assert np.array_equal(acc["particles"][1][mid], acc["analytic"][1][mid])  # beyond 2h nothing changes


def test_analytic_walls_hold_a_slow_throw(physics, make_dambreak):
    """The control that the particle wall fails (test_failures.test_beta_three_holds_a_slow_throw):
    the column thrown at 0.5 m/s against the back wall stays inside for 30 ms with the analytic wall,
    whose force keeps growing towards the wall."""
    physics["boundary_model"] = "analytic"
    sim = make_dambreak(physics, a_over_dx=10, velocity=(-0.5, 0.0))
    assert runner.run(sim, 0.03, progress_interval_wall_s=1e9)
    assert sim.pos[:, 0].min() > -0.5 * sim.settings.particle_spacing_m


def test_lagged_sps_equals_prepass_on_the_same_state(physics, make_dambreak):
    """The stress summed inside the force pass is the pre-pass's formula: two lagged evaluations of
    one state give the pre-pass's τ/ρ² and ν_t to round-off, and then the same accelerations."""
    physics["sps"]["coupling"] = "lagged"
    sim = make_dambreak(physics, a_over_dx=10, velocity=(0.3, -0.2))
    for _ in range(5):
        sim.begin_step()
        sim.advance(1.0)
    sim.evaluate(sim.pos, sim.vel, sim.rho)
    sim.evaluate(sim.pos, sim.vel, sim.rho)
    tau_lagged, nu_lagged, acc_lagged = sim.tau.copy(), sim.nu_t.copy(), sim.acc.copy()
    sim.settings.sps_coupling = "prepass"
    sim.evaluate(sim.pos, sim.vel, sim.rho)
    assert np.max(np.abs(sim.nu_t)) > 0.0
    np.testing.assert_allclose(tau_lagged, sim.tau, rtol=1e-10, atol=1e-14 * np.abs(sim.tau).max())
    np.testing.assert_allclose(nu_lagged, sim.nu_t, rtol=1e-10, atol=1e-16)
    np.testing.assert_allclose(acc_lagged, sim.acc, rtol=1e-10, atol=1e-10)


def test_prepass_stress_in_the_record_gives_the_separate_arrays_results(physics, make_dambreak):
    """The default SPS pre-pass writes τ/ρ² into the float64 record's τ columns and keeps only the
    slices' largest ν_t (solver.Simulation.stress_over_rho2); the same state evaluated with τ in
    an (n, 6) array of its own, copied into the record, and ν_t per particle gives bitwise the same
    accelerations, density rates, τ/ρ², largest ν_t and largest μ (the same arithmetic in the same
    order: a difference would be a bug)."""
    sim = make_dambreak(physics, a_over_dx=10, velocity=(0.3, -0.2))
    for _ in range(3):
        sim.begin_step()
        sim.advance(1.0)
    n = sim.n_fluid
    assert sim._tau_in_record and sim.tau.shape == (0, 6) and sim.nu_t.size < n
    sim.evaluate(sim.pos, sim.vel, sim.rho)
    in_record = (sim.acc.copy(), sim.drho.copy(), sim.stress_over_rho2.copy(), sim.nu_t.max(), sim.max_mu.max())
    assert np.abs(in_record[2]).max() > 0.0 and in_record[3] > 0.0
    sim._tau_in_record, sim.tau, sim.nu_t = False, np.zeros((n, 6)), np.zeros(n)
    sim.evaluate(sim.pos, sim.vel, sim.rho)
    separate = (sim.acc, sim.drho, sim.tau, sim.nu_t.max(), sim.max_mu.max())
    for name, a, b in zip(("acc", "drho", "tau", "max nu_t", "max mu"), in_record, separate):
        assert np.array_equal(a, b), name


@pytest.mark.parametrize("pair_symmetry", [True, False])
def test_lean_prepass_gives_the_pair_by_pair_strain_to_round_off(physics, make_dambreak, pair_symmetry):
    """The SPS pre-pass's lean pair loop (forces._strain_pairs: no branch on the distance, the
    kernel factor from constants, fast-math) against the pair-by-pair loop that sums the gradient
    correction's moments beside the strain (kernels.wendland_gradient_factor per pair, pairs beyond
    2h skipped), on a jittered 2D dam break with random velocities, half and full lists: τ/ρ² and
    ν_t agree to 1e-13 of their largest values.  Each τ entry is a sum of ≈ 20–40 products of
    rounded factors, so a different rounding order leaves differences of a few units of 1e-16 of
    the largest (measured 7–9e-16 on the 3D dam break); 1e-13 is a hundred times that, far below
    any mistake in a term (a wrong factor or a skin pair not at zero moves τ by ≥ 1e-3 of it)."""
    from surfsph.sph import kernels

    physics["pair_symmetry"] = pair_symmetry
    sim = make_dambreak(physics, a_over_dx=10)
    rng = np.random.default_rng(11)
    dx = sim.settings.particle_spacing_m
    sim.pos += rng.uniform(-0.15 * dx, 0.15 * dx, sim.pos.shape)
    sim.rebuild()
    sim.vel[:] = rng.normal(scale=0.1, size=sim.vel.shape)
    s = sim.settings
    h = s.smoothing_length_m
    n = sim.n_fluid
    results = []
    for with_moment in (False, True):
        tau, nu_t = np.zeros((n, 6)), np.zeros(n)
        extra = {"moment": np.zeros((n, 6)), "support": np.zeros(n)} if with_moment else {}
        forces.sps_stress(sim.pos, sim.vel, sim.rho, sim.mass, sim.ff_start, sim.ff_index, sim.ff_blocks,
                          s.pair_symmetry, h, kernels.wendland_normalisation(h, s.dim), s.smagorinsky_constant,
                          s.isotropic_constant, s.particle_spacing_m, tau, nu_t, **extra)
        results.append((tau, nu_t))
    (lean_tau, lean_nu), (ref_tau, ref_nu) = results
    assert np.abs(ref_tau).max() > 0.0 and ref_nu.max() > 0.0
    np.testing.assert_allclose(lean_tau, ref_tau, rtol=0, atol=1e-13 * np.abs(ref_tau).max())
    np.testing.assert_allclose(lean_nu, ref_nu, rtol=0, atol=1e-13 * ref_nu.max())

def test_sps_refresh_interval_holds_the_stress_between_refreshes(physics, make_dambreak):
    """``sps.refresh_interval_steps`` N = 3 (lagged coupling, Verlet: one force pass per step): the
    pass of a step whose number is a multiple of N writes τ/ρ² and ν_t of the state it evaluated
    (the pre-pass formula on that state, to round-off); the passes of the N − 1 steps in between
    leave them bitwise unchanged (compared by particle id: rebuilds reorder the arrays)."""
    from surfsph.sph import kernels

    physics["sps"]["coupling"] = "lagged"
    physics["sps"]["refresh_interval_steps"] = 3
    physics["integrator"] = "verlet"
    physics["boundary_model"] = "analytic"
    sim = make_dambreak(physics, a_over_dx=10)
    sim.vel[:] = np.random.default_rng(3).normal(scale=0.1, size=sim.vel.shape)  # a strain rate everywhere
    s = sim.settings
    h = s.smoothing_length_m
    refreshed = held = 0
    for _ in range(12):
        sim.begin_step()
        step = sim.step
        pos, vel, rho, ids = sim.pos.copy(), sim.vel.copy(), sim.rho.copy(), sim.ids.copy()
        tau_before = sim.tau[np.argsort(ids)].copy()
        expected_tau, expected_nu = np.empty_like(sim.tau), np.empty_like(sim.nu_t)
        forces.sps_stress(pos, vel, rho, sim.mass, sim.ff_start, sim.ff_index, sim.ff_blocks, s.pair_symmetry, h,
                          kernels.wendland_normalisation(h, s.dim), s.smagorinsky_constant, s.isotropic_constant,
                          s.particle_spacing_m, expected_tau, expected_nu)
        sim.advance(1.0)
        assert np.array_equal(np.sort(sim.ids), np.sort(ids))
        if not np.array_equal(sim.ids, ids):
            continue  # the step rebuilt its lists and evaluated the reordered state: not this check's case
        after = sim.tau[np.argsort(sim.ids)]
        if step % 3 == 0:
            refreshed += 1
            assert not np.array_equal(after, tau_before)
            np.testing.assert_allclose(sim.tau, expected_tau, rtol=1e-10, atol=1e-14 * np.abs(expected_tau).max())
            np.testing.assert_allclose(sim.nu_t, expected_nu, rtol=1e-10, atol=1e-16)
        else:
            held += 1
            assert np.array_equal(after, tau_before)
    assert refreshed >= 3 and held >= 6 and np.abs(sim.nu_t).max() > 0.0


def test_sps_refresh_interval_needs_the_lagged_stress(physics, make_dambreak):
    physics["sps"]["refresh_interval_steps"] = 4  # with the default coupling, prepass
    with pytest.raises(ValueError, match="refresh_interval_steps > 1 needs"):
        make_dambreak(physics, a_over_dx=10)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("variant", ["sps_prepass", "sps_lagged_delta", "av"])
def test_pair_symmetry_gives_the_full_list_results(physics, dim, variant):
    """Pair symmetry (half list, each pair added to both particles with F_ba = −F_ab) against the
    full list gathered per particle, on one disturbed state (random velocities 0.1 m/s, density
    noise 0.1 %): accelerations, density rates, the largest μ, SPS τ/ρ² and ν_t and the Shepard densities
    agree to round-off (rtol 1e-10: both sum the same terms in different orders)."""
    physics = dict(physics, pair_symmetry=False)
    physics["sps"] = dict(physics["sps"])
    if variant == "av":
        physics["sps"]["enabled"] = False
        physics["artificial_viscosity_alpha"] = 0.05
    elif variant == "sps_lagged_delta":
        physics["sps"]["coupling"] = "lagged"
        physics["delta_sph_coefficient"] = 0.1
    rng = np.random.default_rng(7 + dim)
    out = {}
    for symmetric in (False, True):
        physics["pair_symmetry"] = symmetric
        sim = _tank(physics, dim, "analytic", width=0.2, depth=0.12)
        sim.vel[:] = rng.normal(scale=0.1, size=sim.vel.shape) if not out else out["vel0"]
        sim.rho *= 1.0 + (rng.normal(scale=1e-3, size=sim.rho.shape) if not out else out["drho0"])
        if not out:
            out["vel0"], out["drho0"] = sim.vel.copy(), sim.rho / hydrostatic_density(
                sim.pos[:, -1], 0.12, sim.settings) - 1.0
        sim.rebuild()
        assert sim.ff_start[-1] * (2 if symmetric else 1) > (10 if dim == 2 else 30) * sim.n_fluid  # real lists
        sim.evaluate(sim.pos, sim.vel, sim.rho)
        sim.evaluate(sim.pos, sim.vel, sim.rho)  # lagged: τ of this state
        order = np.argsort(sim.ids)
        fields = {"acc": sim.acc, "drho": sim.drho, "tau": sim.stress_over_rho2}
        if sim.nu_t.shape[0] == sim.n_fluid:  # per particle with the lagged coupling
            fields["nu_t"] = sim.nu_t
        res = {k: v[order].copy() for k, v in fields.items() if v.size}
        # the time step uses the maxima over all pairs and particles
        res["max_mu"] = np.array([sim.max_mu.max()])
        if sim.settings.sps_enabled:
            res["max_nu_t"] = np.array([sim.nu_t.max()])
        sim.shepard()
        res["shepard"] = sim.rho[np.argsort(sim.ids)].copy()
        out[symmetric] = res
    full, half = out[False], out[True]
    for key, ref in full.items():
        scale = np.abs(ref).max()
        assert scale > 0.0, key
        np.testing.assert_allclose(half[key], ref, rtol=1e-10, atol=1e-12 * scale, err_msg=key)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("variant", ["sps_lagged_delta", "av"])
def test_single_precision_record_keeps_double_precision_results(physics, dim, variant):
    """The float32 record (cell-relative positions, every other column rounded, arithmetic in
    float64) against the float64 record on one disturbed state of a tank moved 1 000 m along x.

    Tolerance: every stored value carries a relative rounding u = 2^-24 = 6e-8; a pair term uses
    about 10 of them, the pressure pair terms reach P/(ρh) ≈ 10x the net acceleration scale, and
    N = 30 (2D) to 100 (3D) pairs add with random signs (√N ≤ 10): 10 · 10 · 10 · u = 6e-5 of
    max|field| for the momentum and density rates.  Absolute float32 positions 1 000 m from the
    origin carry 6e-5 m rounding (3e-3 dx), a 1e-2 error in r_ab/h that breaks this bound by orders
    of magnitude, so the test fails unless positions are stored relative to their cells."""
    physics = dict(physics)
    physics["sps"] = dict(physics["sps"])
    if variant == "av":
        physics["sps"]["enabled"] = False
        physics["artificial_viscosity_alpha"] = 0.05
    else:
        physics["sps"]["coupling"] = "lagged"
        physics["delta_sph_coefficient"] = 0.1
    rng = np.random.default_rng(11 + dim)
    out = {}
    for precision in ("float64", "float32"):
        physics["record_precision"] = precision
        sim = _tank(physics, dim, "analytic", width=0.2, depth=0.12, offset_x_m=1000.0)
        _disturb(sim, out, rng)
        assert sim.record.dtype == np.dtype(precision)
        sim.evaluate(sim.pos, sim.vel, sim.rho)
        sim.evaluate(sim.pos, sim.vel, sim.rho)  # lagged: τ of this state
        order = np.argsort(sim.ids)
        out[precision] = {k: v[order].copy() for k, v in
                          {"acc": sim.acc, "drho": sim.drho, "tau": sim.tau, "nu_t": sim.nu_t}.items() if v.size}
        out[precision]["max_mu"] = np.array([sim.max_mu.max()])
    ref, single = out["float64"], out["float32"]
    for key, values in ref.items():
        scale = np.abs(values).max()
        assert scale > 0.0, key
        np.testing.assert_allclose(single[key], values, rtol=0.0, atol=6e-5 * scale, err_msg=key)
    assert not np.array_equal(single["acc"], ref["acc"])  # the float32 path really ran


@pytest.mark.parametrize("dim", [2, 3])
def test_float32_wall_positions_are_walls_at_the_rounded_points(physics, dim):
    """``boundary_position_precision: float32`` against float64 walls on one disturbed state of a
    particle-wall tank moved 10 m along x (the flume's scale, where a float32 coordinate rounds by
    up to 2^-24 · 10.3 m = 6e-7 m).

    * Same results as float64 walls placed at the float32-rounded points, to round-off: the stored
      positions are only ever read in float64 arithmetic (cell sort, lists, forces).  Not to the
      bit: the float32 and float64 inputs compile to two fast-math specializations of the force
      kernel, free to order a sum differently (a fresh compile measured 1.4e-14 m/s², 2e-16 of
      max|dv/dt|).  Tolerance 1e-12 · max|dv/dt|: n_b ≤ 343 terms of up to ~10× the net value,
      each rounded by 1.1e-16, bound a reordered sum's change by ≈ 4e-13 of it; float32 arithmetic
      anywhere would round r_ab by ~1e-7 relative, 10^5 times more.
    * Against the unrounded walls, each coordinate moved by at most δ = 2^-24 max|x|, a wall particle
      by at most √d δ, so a fluid particle's Monaghan–Kajtar sum changes by at most
      n_b · max(|df/dr| + f/r) · √d δ (triangle inequality; f/r for the turn of the pair's direction),
      n_b its most boundary neighbours and f(r) = (K/β) Φ(r/h)/r the pair force's magnitude, max
      over the r the state has (the bound is computed from this state, not tuned); and it must
      change (it really ran)."""
    physics = dict(physics)
    rng = np.random.default_rng(5 + dim)
    out, sims = {}, {}
    for label, precision, pre_round in (("float64", "float64", False), ("float32", "float32", False),
                                        ("rounded", "float64", True)):
        physics["boundary_position_precision"] = precision
        sim = _tank(physics, dim, "particles", width=0.2, depth=0.12, offset_x_m=10.0,
                    walls_at_float32_points=pre_round)
        assert sim.fixed_pos.dtype == np.dtype(precision)
        _disturb(sim, out, rng)
        sim.evaluate(sim.pos, sim.vel, sim.rho)
        order = np.argsort(sim.ids)
        out[label] = {"acc": sim.acc[order].copy(), "drho": sim.drho[order].copy()}
        sims[label] = sim
    for key in ("acc", "drho"):
        scale = np.abs(out["rounded"][key]).max()
        np.testing.assert_allclose(out["float32"][key], out["rounded"][key], rtol=0.0, atol=1e-12 * scale,
                                   err_msg=key)
    # the bound: δ, n_b and the pair-force slope over the distances of this state's wall pairs
    s64 = sims["float64"]
    delta = float(2.0**-24 * np.abs(s64.fixed_pos).max())  # round to nearest: half an ulp ≤ 2^-24 |x|
    start, index = neighbours.expand_runs(s64.fb_start, s64.fb_index)
    n_b = int(np.diff(start).max())
    a_of_pair = np.repeat(np.arange(s64.n_fluid), np.diff(start))
    r = np.linalg.norm(s64.pos[a_of_pair] - s64.fixed_pos[index], axis=1)
    s = s64.settings
    h = s.smoothing_length_m
    # K/β = k_MK g/β · max(SWL − z_a, floor) (boundary_force_depth "local"), largest for the lowest particle
    assert s.boundary_force_depth == "local"
    k_over_beta = s.boundary_scale * max(s.still_water_level_m - s64.pos[:, -1].min(), s.boundary_depth_floor_m)
    grid = np.linspace(r.min(), 2.0 * h, 4001)
    f = np.array([kernels.wendland_shape(q) for q in grid / h]) / grid
    slope = float((np.abs(np.diff(f) / np.diff(grid)) + f[1:] / grid[1:]).max())
    bound = n_b * k_over_beta * slope * math.sqrt(dim) * delta
    change = np.abs(out["float32"]["acc"] - out["float64"]["acc"]).max()
    print(f"\n{dim}D float32 walls: delta {delta:.2e} m, n_b {n_b}, largest |da| {change:.3e} m/s2 of "
          f"{np.abs(out['float64']['acc']).max():.3g}, bound {bound:.3e}")
    assert 0.0 < change <= bound, (change, bound)
    np.testing.assert_array_equal(out["float32"]["drho"], out["float64"]["drho"])  # MK walls add no dρ/dt


@pytest.mark.parametrize("variant", ["sps", "av"])
def test_a_pair_in_the_neighbour_skin_adds_nothing(physics, variant):
    """Two fluid particles closing at 1 m/s, 2.05h apart: inside the Verlet list's radius (2h plus
    the 0.2h skin), outside the kernel's support.  Their pair must add nothing — dv/dt is gravity
    alone, dρ/dt and max μ are exactly 0 — in the lean copies of the pair loop (half list; the AV
    copy weights such pairs by zero instead of skipping them, forces._fluid_pairs ``masked``).  At
    1.95h, inside the support, the same pair must act (the test's own check that it can fail)."""
    physics = dict(physics, boundary_model="analytic", pair_symmetry=True)
    physics["sps"] = dict(physics["sps"])
    if variant == "av":
        physics["sps"]["enabled"] = False
        physics["artificial_viscosity_alpha"] = 0.05
    s = SolverSettings.from_config(physics, 3, DX, depth_m=0.2, fall_height_m=0.2, still_water_level_m=0.2)
    h = s.smoothing_length_m
    assert s.neighbour_skin_m > 0.1 * h
    for separation, acts in ((2.05 * h, False), (1.95 * h, True)):
        pos = np.array([[0.1, 0.1, 0.1], [0.1 + separation, 0.1, 0.1]])
        vel = np.array([[0.5, 0.0, 0.0], [-0.5, 0.0, 0.0]])
        rho = np.full(2, 1000.0)
        sim = Simulation(s, pos, vel, rho, rho * DX**3, np.zeros((0, 3)), [0.0] * 3, [0.4] * 3,
                         walls=Walls(planes=np.zeros((0, 6))))
        sim.rebuild()
        assert sim.ff_start[-1] == 1  # the pair is in the half list
        sim.evaluate(sim.pos, sim.vel, sim.rho)
        gravity_only = np.array([[0.0, 0.0, -s.gravity_m_s2]] * 2)
        if acts:
            assert np.abs(sim.acc - gravity_only).max() > 0.0 and sim.max_mu.max() > 0.0
            assert np.abs(sim.drho).max() > 0.0
        else:
            np.testing.assert_array_equal(sim.acc, gravity_only)
            np.testing.assert_array_equal(sim.drho, np.zeros(2))
            assert sim.max_mu.max() == 0.0


def test_more_boundary_particles_than_a_run_holds_are_refused_in_one_line(physics, monkeypatch):
    """The run-encoded boundary lists hold at most 2^24 boundary particles (24 bits of an int32);
    a scene with more is a ConfigError naming the count, the limit and the remedy, before any list
    is built.  (The limit is lowered to 2 here: 2^24 positions are 400 MB.)"""
    from surfsph.errors import ConfigError
    from surfsph.sph import neighbours

    monkeypatch.setattr(neighbours, "MAX_RUN_ENCODED_POINTS", 2)
    physics = dict(physics, boundary_model="particles")
    s = SolverSettings.from_config(physics, 3, DX, depth_m=0.2, fall_height_m=0.2, still_water_level_m=0.2)
    rho = np.full(1, 1000.0)
    bed = np.array([[0.1, 0.2, 0.1], [0.2, 0.2, 0.1], [0.3, 0.2, 0.1]])
    with pytest.raises(ConfigError, match=r"^3 boundary particles: .* at most 2; use physics.boundary_model: analytic"):
        Simulation(s, np.array([[0.2, 0.2, 0.15]]), np.zeros((1, 3)), rho, rho * DX**3, bed, [0.0] * 3, [0.4] * 3,
                   walls=Walls(planes=np.zeros((0, 6))))
    monkeypatch.setattr(neighbours, "MAX_RUN_ENCODED_POINTS", 3)
    Simulation(s, np.array([[0.2, 0.2, 0.15]]), np.zeros((1, 3)), rho, rho * DX**3, bed, [0.0] * 3, [0.4] * 3,
               walls=Walls(planes=np.zeros((0, 6))))


def test_a_boundary_particle_in_the_neighbour_skin_pushes_nothing(physics):
    """One fluid particle over one Monaghan–Kajtar boundary particle 2.05h below it (in the
    fluid–boundary list, whose radius is 2h plus half the skin, but outside the kernel's support):
    dv/dt is gravity alone, exactly.  The force is written without a branch on the distance
    (forces._boundary_force: Φ from max(1 − q/2, 0)); (1 − q/2)⁴ of q = 2.05 is 4e-7, so only an
    exact comparison sees a missing clamp.  At 1.95h the particle must push (the test's check that
    it can fail)."""
    physics = dict(physics, boundary_model="particles")
    s = SolverSettings.from_config(physics, 3, DX, depth_m=0.2, fall_height_m=0.2, still_water_level_m=0.2)
    h = s.smoothing_length_m
    for separation, acts in ((2.05 * h, False), (1.95 * h, True)):
        rho = np.full(1, 1000.0)
        # (binary-exact coordinates: the float32 wall particle lies exactly below, so dv/dt has no x, y part)
        sim = Simulation(s, np.array([[0.25, 0.25, 0.125 + separation]]), np.zeros((1, 3)), rho, rho * DX**3,
                         np.array([[0.25, 0.25, 0.125]]), [0.0] * 3, [0.4] * 3, walls=Walls(planes=np.zeros((0, 6))))
        sim.rebuild()
        assert sim.fb_start[-1] == 1  # the boundary particle is in the list
        sim.evaluate(sim.pos, sim.vel, sim.rho)
        gravity_only = np.array([[0.0, 0.0, -s.gravity_m_s2]])
        if acts:
            assert sim.acc[0, 2] > -s.gravity_m_s2 and sim.acc[0, 0] == sim.acc[0, 1] == 0.0
        else:
            np.testing.assert_array_equal(sim.acc, gravity_only)
