"""Kernel gradient correction (surfsph.sph.correction; issue 3 option): first-order consistency on
a disordered arrangement, the wall complement, conservation of the pair increments, bad settings.

References: Bonet & Lok (1999) for the correction matrix M_a = −Σ V_b r_ab ⊗ ∇_a W_ab, whose inverse
makes the gradient of any linear field exact; the half-space integrals of the Wendland kernel for the
wall complement (exact values at d = 0 by symmetry).
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from surfsph import stability
from surfsph.sph import runner
from surfsph.config import read_yaml, validate_config
from surfsph.errors import ConfigError
from surfsph.sph import correction, geometry, kernels
from surfsph.sph.solver import Simulation, SolverSettings, Walls, hydrostatic_density

ROOT = Path(__file__).resolve().parents[1]


def _kgc_tank(physics_defaults, *, dx=0.04, jitter=0.0, wall_treatment="complement", pair_symmetry=True, seed=1):
    physics = copy.deepcopy(physics_defaults)
    physics["gradient_correction"] = {"mode": "kgc", "wall_treatment": wall_treatment}
    physics["pair_symmetry"] = pair_symmetry
    sim = stability.build_tank(physics, dx=dx, width_m=1.0, depth_m=0.48)
    if jitter:
        rng = np.random.default_rng(seed)
        sim.pos += rng.uniform(-jitter * dx, jitter * dx, sim.pos.shape)
        sim.rebuild()
    return sim


def _matrices(sim, walls=True, support=(0.75, 0.95), measure="eigenvalue"):
    s = sim.settings
    h = s.smoothing_length_m
    out = np.zeros((sim.n_fluid, 6))
    w = sim.walls
    wall_args = (sim._current_planes(), w.bed_heights, w.bed_origin_x, w.bed_origin_y, w.bed_spacing,
                 sim._complement_table, sim._complement_step) if walls else None
    gamma = correction.correction_matrices(sim.pos, sim.rho, sim.mass, sim.ff_start, sim.ff_index, sim.ff_blocks,
                                           s.pair_symmetry, h, kernels.wendland_normalisation(h, 2), *support,
                                           wall_args, out, measure)
    return out, gamma


def _moment_of(sim, a, tensor=None):
    """−Σ_b V_b r_ab ⊗ (T ∇_a W_ab) for particle a by brute force over all fluid particles (2D)."""
    h = sim.settings.smoothing_length_m
    norm = kernels.wendland_normalisation(h, 2)
    r = sim.pos[a] - sim.pos
    dist = np.hypot(r[:, 0], r[:, 1])
    near = (dist < 2 * h) & (dist > 0)
    f = np.array([kernels.wendland_gradient_factor(float(d), h, norm) for d in dist[near]])
    grad = f[:, None] * r[near]
    if tensor is not None:
        grad = grad @ tensor.T
    vol = (sim.mass / sim.rho)[near]
    return -np.einsum("b,bi,bj->ij", vol, r[near], grad)


@pytest.mark.parametrize("dim", [2, 3])
def test_wall_complement_is_half_the_support_at_the_wall(dim):
    """A particle on the wall plane has half its support beyond it: Γ = ∫W = 1/2 and, by the mirror
    symmetry, T = N = 1/2 (the full-space moment is I).  Nothing is hidden at d ≥ 2h, and Γ falls
    monotonically in between."""
    table, step = correction.wall_complement_profile(dim, 0.052)
    np.testing.assert_allclose(table[0], [0.5, 0.5, 0.5], atol=1e-10)
    np.testing.assert_allclose(table[-1], 0.0, atol=1e-15)
    assert np.all(np.diff(table[:, 0]) <= 1e-15)
    assert step == pytest.approx(2 * 0.052 / (table.shape[0] - 1))


def test_correction_makes_the_gradient_first_order_on_disordered_particles(physics_defaults):
    """With L̃_a = M_a^{-1} (full support, s_a = 1), −Σ V_b r_ab ⊗ L̃_a ∇_a W_ab = I exactly (Bonet & Lok
    1999): the gradient of a linear field is exact on any arrangement.  On a lattice jittered by
    ±0.25 dx the uncorrected moment is off by more than 1 % (so the test can fail), the corrected one
    is I to round-off."""
    sim = _kgc_tank(physics_defaults, jitter=0.25)
    corr, gamma = _matrices(sim, support=(0.0, 0.5))  # s_a = 1 wherever the smallest eigenvalue is ≥ 0.5
    x, z = sim.pos[:, 0], sim.pos[:, 1]
    h = sim.settings.smoothing_length_m
    interior = np.flatnonzero((x > 3 * h) & (x < 1 - 3 * h) & (z > 3 * h) & (z < 0.48 - 3 * h) & (gamma > 0.95))
    assert interior.size > 50
    worst_plain = worst_corrected = 0.0
    for a in interior[:: max(1, interior.size // 40)]:
        lt = np.eye(2) + corr[a][[[0, 2], [2, 5]]]  # (x, z) block of L̃_a
        worst_plain = max(worst_plain, np.abs(_moment_of(sim, a) - np.eye(2)).max())
        worst_corrected = max(worst_corrected, np.abs(_moment_of(sim, a, lt) - np.eye(2)).max())
    assert worst_plain > 0.01
    assert worst_corrected < 1e-10


@pytest.mark.parametrize("dim", [2, 3])
def test_smallest_eigenvalue_matches_numpy(dim):
    """The closed forms (2D quadratic, 3D trigonometric) against numpy.linalg.eigvalsh."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        a = rng.normal(size=(3, 3))
        m = a @ a.T
        if dim == 2:
            m[0, 1] = m[1, 0] = m[1, 2] = m[2, 1] = 0.0
            m[1, 1] = 10.0  # the y row is not part of the 2D (x, z) block
        row = np.array([[m[0, 0], m[0, 1], m[0, 2], m[1, 1], m[1, 2], m[2, 2]]])
        expected = np.linalg.eigvalsh(m[np.ix_([0, 2], [0, 2])] if dim == 2 else m)[0]
        assert correction._smallest_eigenvalue(row, 0, dim) == pytest.approx(expected, rel=1e-9, abs=1e-12)


def test_free_surface_layer_is_left_uncorrected(physics_defaults):
    """With the default measure (smallest eigenvalue of M, walls counted) the top layer (0.49) and the
    contact lines where it meets the walls get L̃ = I; the Shepard sum with the wall's share would
    give the contact particles 0.86 (s = 0.55), which made the slow Biesel flume unstable at its end
    wall (docs/validation.md 3c'')."""
    sim = _kgc_tank(physics_defaults)
    top = sim.pos[:, 1] > sim.pos[:, 1].max() - 0.5 * sim.settings.particle_spacing_m
    corr, gamma = _matrices(sim)
    assert np.all(corr[top] == 0.0)
    corner = top & (sim.pos[:, 0] < sim.settings.particle_spacing_m)
    assert gamma[corner].min() > 0.8  # the Shepard measure would correct it


def test_wall_complement_restores_the_support_next_to_walls(physics_defaults):
    """Next to a side wall the fluid-only Shepard sum is ≈ 0.8; with the wall counted as continuum it is
    within 0.03 of the bulk value (0.03 = the bulk lattice's own first-moment error, 0.974 at
    h = 1.3 dx), so the correction no longer treats the Monaghan–Kajtar-balanced truncation as an error."""
    sim = _kgc_tank(physics_defaults)
    x, z = sim.pos[:, 0], sim.pos[:, 1]
    side = (x < sim.settings.particle_spacing_m) & (z > 0.15) & (z < 0.35)
    bulk = (x > 0.3) & (x < 0.7) & (z > 0.15) & (z < 0.35)
    _, gamma_fluid = _matrices(sim, walls=False)
    corr, gamma_walls = _matrices(sim, walls=True)
    assert gamma_fluid[side].mean() < 0.85
    assert abs(gamma_walls[side].mean() - gamma_walls[bulk].mean()) < 0.03
    assert np.abs(corr[side][:, 0]).max() < 0.1  # L̃ − I (xx) next to the wall, 0.23 without the complement


def test_wall_clearance_leaves_the_wall_layers_standard(physics_defaults):
    """wall_clearance_ratio r: every particle within r · 2h of a side wall or the floor gets L̃ = I
    (exactly 0 in L̃ − I), every other particle keeps the matrix it had without the clearance."""
    sim = _kgc_tank(physics_defaults, jitter=0.1)
    s = sim.settings
    h = s.smoothing_length_m
    plain, _ = _matrices(sim)
    w = sim.walls
    clearance = 0.5 * 2.0 * h
    cleared = plain.copy()
    correction._clear_near_walls(sim.pos, sim._current_planes(), w.bed_heights, w.bed_origin_x, w.bed_origin_y,
                                 w.bed_spacing, clearance, cleared)
    x, z = sim.pos[:, 0], sim.pos[:, 1]
    near = (x < clearance) | (x > 1.0 - clearance) | (z < clearance)
    assert near.sum() > 20 and (~near).sum() > 100
    assert np.all(cleared[near] == 0.0)
    assert np.array_equal(cleared[~near], plain[~near])
    assert np.abs(plain[near]).max() > 0.0  # there was something to clear


@pytest.mark.parametrize("pair_symmetry", [True, False])
def test_corrected_increments_conserve_momentum(physics_defaults, pair_symmetry):
    """The pair increment −m_a m_b (P_a/ρ_a² + P_b/ρ_b²)(L̄_ab − I)∇_a W_ab is antisymmetric in (a, b)
    (L̄_ab = ½(L̃_a + L̃_b)), so Σ_a m_a Δa_a = 0 to round-off, with half and with full lists; and the
    half list gives the full list's increments (same sums, another order).  Energy: with the same
    pair gradient G_ab in the continuity increment m_b v_ab · G_ab, the increments' work on the
    particles and on the EOS's internal energy cancel pair by pair,
    Σ_a m_a v_a · Δa_a + Σ_a m_a (P_a/ρ_a²) Δρ̇_a = 0 for any antisymmetric G_ab (Bonet & Lok 1999;
    docs/validation.md §3c)."""
    results = []
    for symmetric in (pair_symmetry, not pair_symmetry):
        sim = _kgc_tank(physics_defaults, jitter=0.2, pair_symmetry=symmetric)
        rng = np.random.default_rng(7)
        vel = rng.normal(0.0, 0.1, sim.pos.shape)
        corr, _ = _matrices(sim)
        s = sim.settings
        pressure = s.tait_stiffness_pa * ((sim.rho / s.reference_density_kg_m3) ** s.tait_exponent - 1.0)
        acc = np.zeros_like(sim.pos)
        drho = np.zeros(sim.n_fluid)
        h = s.smoothing_length_m
        correction.add_corrected_increments(sim.pos, vel, sim.rho, sim.mass, pressure / sim.rho**2, sim.ff_start,
                                            sim.ff_index, sim.ff_blocks, symmetric, h,
                                            kernels.wendland_normalisation(h, 2), corr, acc, drho)
        momentum = (sim.mass[:, None] * acc).sum(axis=0)
        scale = np.abs(sim.mass[:, None] * acc).sum()
        assert scale > 0
        assert np.abs(momentum).max() < 1e-12 * scale
        kinetic_power = sim.mass * np.einsum("ij,ij->i", vel, acc)
        internal_power = sim.mass * pressure / sim.rho**2 * drho
        power_scale = np.abs(kinetic_power).sum() + np.abs(internal_power).sum()
        assert power_scale > 0
        assert abs(kinetic_power.sum() + internal_power.sum()) < 1e-12 * power_scale
        order = np.argsort(sim.ids)
        results.append((acc[order], drho[order]))
    np.testing.assert_allclose(results[0][0], results[1][0], rtol=0, atol=1e-9 * np.abs(results[0][0]).max())
    np.testing.assert_allclose(results[0][1], results[1][1], rtol=0, atol=1e-9 * np.abs(results[0][1]).max())


def test_moments_summed_in_the_sps_prepass_equal_their_own_pass(physics_defaults):
    """The solver sums M_a and γ_a inside the SPS pre-pass (one neighbour pass fewer): bitwise the
    sums of correction.sum_moments, which the standalone path (no SPS pre-pass) uses."""
    sim = _kgc_tank(physics_defaults, jitter=0.2)
    sim.vel[:] = np.random.default_rng(2).normal(0.0, 0.1, sim.vel.shape)
    sim._sps_prepass(sim.pos, sim.vel, sim.rho, with_moments=True)
    s = sim.settings
    h = s.smoothing_length_m
    moment = np.zeros_like(sim._moment)
    support = np.zeros_like(sim._support)
    correction.sum_moments(sim.pos, sim.rho, sim.mass, sim.ff_start, sim.ff_index, sim.ff_blocks, s.pair_symmetry,
                           h, kernels.wendland_normalisation(h, 2), moment, support)
    assert np.array_equal(moment, sim._moment) and np.array_equal(support, sim._support)
    assert np.abs(moment).max() > 0.5


def test_bad_correction_settings_are_refused(physics_defaults):
    """One-line errors naming the key and what is allowed, from the schema and from the solver."""
    config = read_yaml(ROOT / "config" / "config.yaml")
    config["physics"]["gradient_correction"]["mode"] = "bonet"
    with pytest.raises(ConfigError, match=r"gradient_correction.mode.*kgc"):
        validate_config(config)
    config = read_yaml(ROOT / "config" / "config.yaml")
    config["physics"]["gradient_correction"]["support"] = [0.9, 0.8]
    with pytest.raises(ConfigError, match=r"gradient_correction.support = \[0.9, 0.8\] must be"):
        validate_config(config)
    physics = copy.deepcopy(physics_defaults)
    physics["gradient_correction"] = {"mode": "kgc", "support": [0.9, 0.8]}
    with pytest.raises(ValueError, match=r"gradient_correction.support .*allowed"):
        stability.build_tank(physics, dx=0.04, width_m=0.4, depth_m=0.2)


def test_three_dimensional_correction(physics_defaults):
    """3D (0.4 m × 0.4 m × 0.24 m tank, dx = 0.04, lattice jittered by ±0.2 dx): the corrected moment
    is I to round-off at an interior particle (uncorrected > 1 % off), the wall complement brings the
    Shepard sum next to a side wall within 0.03 of the bulk's, and the increments conserve momentum."""
    physics = copy.deepcopy(physics_defaults)
    physics["gradient_correction"] = {"mode": "kgc"}
    dx, width, depth = 0.04, 0.4, 0.24
    s = SolverSettings.from_config(physics, 3, dx, depth_m=depth, fall_height_m=depth, still_water_level_m=depth)
    fluid = geometry.fill_fluid(dx, (0.0, width), depth, y_range=(0.0, width))
    bnd = geometry.box_walls_3d(dx / s.boundary_spacing_ratio, width, width, depth + 0.1)
    planes = np.array([[0, 0, 0, 0, 0, 1.0], [0, 0, 0, 1.0, 0, 0], [width, 0, 0, -1.0, 0, 0],
                       [0, 0, 0, 0, 1.0, 0], [0, width, 0, 0, -1.0, 0]])
    rho = hydrostatic_density(fluid[:, -1], depth, s)
    lattice = Simulation(s, fluid, np.zeros_like(fluid), rho, rho * dx**3, bnd, [-0.1] * 3,
                         [width + 0.1, width + 0.1, depth + 0.2], walls=Walls(planes=planes))
    rng = np.random.default_rng(5)
    jittered = Simulation(s, fluid + rng.uniform(-0.2 * dx, 0.2 * dx, fluid.shape), np.zeros_like(fluid), rho,
                          rho * dx**3, bnd, [-0.1] * 3, [width + 0.1, width + 0.1, depth + 0.2],
                          walls=Walls(planes=planes))
    h = s.smoothing_length_m
    norm = kernels.wendland_normalisation(h, 3)

    def matrices(sim, support):
        out = np.zeros((sim.n_fluid, 6))
        wall_args = (planes, sim.walls.bed_heights, 0.0, 0.0, 1.0, sim._complement_table, sim._complement_step)
        gamma = correction.correction_matrices(sim.pos, sim.rho, sim.mass, sim.ff_start, sim.ff_index,
                                               sim.ff_blocks, True, h, norm, *support, wall_args, out)
        return out, gamma

    # support restored next to a side wall (lattice)
    _, gamma = matrices(lattice, (0.75, 0.95))
    x, y, z = lattice.pos.T
    side = (x < dx) & (y > 0.1) & (y < 0.3) & (z > 0.08) & (z < 0.16)
    bulk = (x > 0.12) & (x < 0.28) & (y > 0.12) & (y < 0.28) & (z > 0.08) & (z < 0.16)
    assert abs(gamma[side].mean() - gamma[bulk].mean()) < 0.03
    # first-order consistency at the most interior particle of the jittered set
    corr, _ = matrices(jittered, (0.0, 0.5))
    centre = np.array([0.2, 0.2, 0.12])
    a = int(np.argmin(np.sum((jittered.pos - centre) ** 2, axis=1)))
    r = jittered.pos[a] - jittered.pos
    dist = np.sqrt(np.sum(r**2, axis=1))
    near = (dist < 2 * h) & (dist > 0)
    f = np.array([kernels.wendland_gradient_factor(float(d), h, norm) for d in dist[near]])
    grad = f[:, None] * r[near]
    c = corr[a]
    lt = np.eye(3) + np.array([[c[0], c[1], c[2]], [c[1], c[3], c[4]], [c[2], c[4], c[5]]])
    vol = (jittered.mass / jittered.rho)[near]
    plain = -np.einsum("b,bi,bj->ij", vol, r[near], grad)
    corrected = -np.einsum("b,bi,bj->ij", vol, r[near], grad @ lt.T)
    assert np.abs(plain - np.eye(3)).max() > 0.01
    assert np.abs(corrected - np.eye(3)).max() < 1e-10
    # momentum
    acc = np.zeros_like(jittered.pos)
    drho = np.zeros(jittered.n_fluid)
    vel = rng.normal(0.0, 0.1, jittered.pos.shape)
    p = s.tait_stiffness_pa * ((jittered.rho / s.reference_density_kg_m3) ** s.tait_exponent - 1.0)
    correction.add_corrected_increments(jittered.pos, vel, jittered.rho, jittered.mass, p / jittered.rho**2,
                                        jittered.ff_start, jittered.ff_index, jittered.ff_blocks, True, h, norm,
                                        corr, acc, drho)
    momentum = (jittered.mass[:, None] * acc).sum(axis=0)
    assert np.abs(momentum).max() < 1e-12 * np.abs(jittered.mass[:, None] * acc).sum()
    # the solver's own path (force_pass -> _add_gradient_correction) in 3D: 0.3 s of damped settling and
    # 0.3 s free stay below methods.md §12's Mach warning 0.1 c0 (measured 0.20 m/s; the standard
    # gradient 0.20 m/s too, from the corner flows of docs/validation.md §1)
    settled = Simulation(s, fluid, np.zeros_like(fluid), rho, rho * dx**3, bnd, [-0.1] * 3,
                         [width + 0.1, width + 0.1, depth + 0.2], walls=Walls(planes=planes), settling_duration_s=0.3)
    runner.run(settled, 0.3, progress_interval_wall_s=1e9)
    assert np.all(np.isfinite(settled.vel))
    assert np.sqrt(np.sum(settled.vel**2, axis=1)).max() < 0.1 * s.reference_sound_speed_m_s
