"""Particle shifting (surfsph.sph.shifting; issue 3 option): the concentration sums against brute
force, the free-surface and wall treatment on a lattice tank, the shift's direction, bad settings.

References: Lind et al. (2012) for δr = −D ∇C with ∇C_a = Σ_b V_b ∇_a W_ab; the divergence of
position ∇·r = −Σ_b V_b r_ab·∇_a W_ab is the trace of the moment matrix of test_correction (d in
the full support, d/2 at a plane through the particle: exact values of the Wendland kernel).
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from surfsph import stability
from surfsph.sph import kernels, runner, shifting
from surfsph.sph.solver import Simulation

pytestmark = pytest.mark.usefixtures("single_thread")

DX = 0.04


def _tank(physics_defaults, *, mode="fickian", jitter=0.0, pair_symmetry=True, seed=3, h_ratio=1.3):
    physics = copy.deepcopy(physics_defaults)
    physics["shifting"]["mode"] = mode
    physics["pair_symmetry"] = pair_symmetry
    physics["smoothing_length_ratio"] = h_ratio
    sim = stability.build_tank(physics, dx=DX, width_m=1.0, depth_m=0.48)
    if jitter:
        rng = np.random.default_rng(seed)
        sim.pos += rng.uniform(-jitter * DX, jitter * DX, sim.pos.shape)
        sim.rebuild()
    return sim


def _brute_sums(sim):
    """∇C, ∇·r and ∇v of every particle over all fluid particles (2D, x–z)."""
    h = sim.settings.smoothing_length_m
    norm = kernels.wendland_normalisation(h, 2)
    vol = sim.mass / sim.rho
    n = sim.n_fluid
    grad_c = np.zeros((n, 2))
    div = np.zeros(n)
    grad_v = np.zeros((n, 2, 2))
    for a in range(n):
        r = sim.pos[a] - sim.pos
        dist = np.hypot(r[:, 0], r[:, 1])
        near = (dist < 2 * h) & (dist > 0)
        f = np.array([kernels.wendland_gradient_factor(float(d), h, norm) for d in dist[near]])
        grad = f[:, None] * r[near]
        grad_c[a] = np.sum(vol[near, None] * grad, axis=0)
        div[a] = -np.sum(vol[near] * np.sum(r[near] * grad, axis=1))
        dv = sim.vel[near] - sim.vel[a]
        grad_v[a] = np.einsum("b,bi,bk->ik", vol[near], dv, grad)
    return grad_c, div, grad_v


@pytest.mark.parametrize("pair_symmetry", [True, False])
def test_concentration_sums_match_brute_force(physics_defaults, pair_symmetry):
    """Half and full lists give the brute-force sums to round-off (1e-9 relative to the bulk ∇·r = 2)."""
    sim = _tank(physics_defaults, jitter=0.2, pair_symmetry=pair_symmetry)
    rng = np.random.default_rng(5)
    sim.vel[:] = rng.normal(0.0, 0.1, sim.vel.shape)
    s = sim.settings
    h = s.smoothing_length_m
    grad_c, div, grad_v, _ = shifting.concentration_sums(
        sim.pos, sim.vel, sim.rho, sim.mass, sim.ff_start, sim.ff_index, sim.ff_blocks, s.pair_symmetry, h,
        kernels.wendland_normalisation(h, 2), with_velocity=True)
    ref_c, ref_div, ref_v = _brute_sums(sim)
    assert np.allclose(grad_c[:, [0, 2]], ref_c, rtol=0, atol=1e-9 / h)
    assert np.all(grad_c[:, 1] == 0.0)
    assert np.allclose(div, ref_div, rtol=0, atol=1e-9)
    got_v = grad_v.reshape(-1, 3, 3)[:, [0, 2]][:, :, [0, 2]]
    assert np.allclose(got_v, ref_v, rtol=0, atol=1e-9 * 0.1 / h)


@pytest.mark.parametrize("h_ratio", [1.3, 1.5])
def test_divergence_tells_the_free_surface_from_walls(physics_defaults, h_ratio):
    """On the lattice tank ∇·r is 2 in the bulk (the lattice sum: 1.948 at h = 1.3 dx, 1.995 at
    1.5 dx), stays above the 1.5 threshold next to walls and bed once their half-space is added
    (a plane through a particle hides exactly half: 2 − 1 + 1), and falls below it in the top
    layer (about 1 + the layer's share of the support)."""
    sim = _tank(physics_defaults, h_ratio=h_ratio)
    sim.vel[:] = 0.05
    sim._compute_shift(1e-3)
    div = sim._shift_divergence
    x, z = sim.pos[:, 0], sim.pos[:, 1]
    h = sim.settings.smoothing_length_m
    top = z > z.max() - 0.5 * DX
    bulk = (z < z.max() - 2 * h) & (z > 2 * h) & (x > 2 * h) & (x < 1.0 - 2 * h)
    walls = ~bulk & (z < z.max() - 2 * h)
    assert np.all(np.abs(div[bulk] - 2.0) < 0.06), (div[bulk].min(), div[bulk].max())
    assert div[walls].min() > 1.9, div[walls].min()
    assert div[top].max() < 1.5, div[top].max()
    # the top layer is not shifted; no particle next to a wall moves along its normal
    assert np.all(sim._shift[top] == 0.0)
    near_side = (x < 2 * h) | (x > 1.0 - 2 * h)
    near_bed = z < 2 * h
    assert np.all(np.abs(sim._shift[near_side, 0]) < 1e-18)
    assert np.all(np.abs(sim._shift[near_bed, 1]) < 1e-18)


def test_shift_moves_a_displaced_particle_back_and_none_at_rest(physics_defaults):
    """A bulk particle moved 0.1 dx towards its right neighbour is shifted back (δr·e < 0, e the
    displacement), by D |∇C| with D = A h |v| Δt; a fluid at rest is not shifted at all."""
    sim = _tank(physics_defaults)
    x, z = sim.pos[:, 0], sim.pos[:, 1]
    a = int(np.argmin((x - 0.5) ** 2 + (z - 0.24) ** 2))
    moved_id = sim.ids[a]
    sim.pos[a, 0] += 0.1 * DX
    sim.rebuild()  # reorders the arrays
    a = int(np.flatnonzero(sim.ids == moved_id)[0])
    sim.vel[:] = 0.0
    sim._compute_shift(1e-3)
    assert np.all(sim._shift == 0.0) and sim._shift_max_m == 0.0
    sim.vel[:, 0] = 0.2
    dt = 1e-3
    sim._compute_shift(dt)
    s = sim.settings
    h = s.smoothing_length_m
    grad_c = shifting.concentration_sums(sim.pos, sim.vel, sim.rho, sim.mass, sim.ff_start, sim.ff_index,
                                         sim.ff_blocks, s.pair_symmetry, h, kernels.wendland_normalisation(h, 2))[0]
    expected = -s.shifting_coefficient * h * 0.2 * dt * grad_c[a, [0, 2]]
    assert sim._shift[a, 0] < 0.0
    assert np.allclose(sim._shift[a], expected, rtol=1e-12, atol=0)
    assert sim._shift_max_m <= s.shifting_max_shift_m


def test_shift_is_capped(physics_defaults):
    """|δr| never exceeds max_shift_ratio · dx (the bound the skin guard adds)."""
    sim = _tank(physics_defaults, jitter=0.3)
    sim.vel[:] = 50.0  # an absurd speed: every uncapped shift would exceed the cap
    sim._compute_shift(1e-3)
    mags = np.hypot(sim._shift[:, 0], sim._shift[:, 1])
    cap = sim.settings.shifting_max_shift_m
    assert mags.max() <= cap * (1 + 1e-12) and np.isclose(sim._shift_max_m, mags.max())
    assert np.sum(mags > 0.99 * cap) > 10


def test_bad_shifting_settings_refused(physics_defaults):
    physics = copy.deepcopy(physics_defaults)
    physics["shifting"]["mode"] = "lind"
    with pytest.raises(ValueError, match="shifting.mode"):
        stability.build_tank(physics, dx=DX, width_m=0.4, depth_m=0.2)
    physics["shifting"]["mode"] = "fickian"
    physics["shifting"]["max_shift_ratio"] = 0.2  # beyond a quarter of the skin (0.065 dx at h = 1.3 dx)
    with pytest.raises(ValueError, match="max_shift_ratio"):
        stability.build_tank(physics, dx=DX, width_m=0.4, depth_m=0.2)


def test_shifting_off_leaves_the_run_unchanged(physics_defaults):
    """mode none: no shift array, and a run is bitwise the run without the key (the hash-neutral default)."""
    physics = copy.deepcopy(physics_defaults)
    a = stability.build_tank(physics, dx=DX, width_m=0.4, depth_m=0.2)
    del physics["shifting"]
    b = stability.build_tank(physics, dx=DX, width_m=0.4, depth_m=0.2)
    for sim in (a, b):
        sim.vel[:, 0] = 0.1
        runner.run(sim, 0.02, progress_interval_wall_s=1e9)
    assert a._shift.shape[0] == 0
    assert np.array_equal(a.pos, b.pos) and np.array_equal(a.vel, b.vel)


@pytest.mark.parametrize("mode", ["fickian", "fickian_corrected"])
def test_restart_with_shifting_is_bitwise_identical(physics, make_dambreak, tmp_path, mode):
    """The shift is a function of the state at the start of a step (no new state): a run stopped at
    a checkpoint and resumed ends bitwise where the uninterrupted one does (the dam break, whose
    particles move fast enough to be shifted, with analytic walls)."""
    T_END, HASH = 0.04, "cfg-shift"  # as tests/test_checkpoint.py: ~500 steps, past the collapse's start

    def _final_state(sim):
        return {k: getattr(sim, k).copy() for k in ("pos", "vel", "rho", "mass")} | {"step": sim.step}

    physics["shifting"]["mode"] = mode
    physics["boundary_model"] = "analytic"
    ref = make_dambreak(physics, a_over_dx=10)
    assert runner.run(ref, T_END, checkpoint_path=tmp_path / "ref.npz", config_hash=HASH,
                      progress_interval_wall_s=1e9)
    assert np.abs(ref._shift).max() > 0.0
    expected = _final_state(ref)
    ck = tmp_path / "run.npz"
    first = make_dambreak(physics, a_over_dx=10)
    assert not runner.run(first, T_END, checkpoint_path=ck, config_hash=HASH, stop_at_step=137,
                          progress_interval_wall_s=1e9)
    second = make_dambreak(physics, a_over_dx=10)
    assert runner.resume_if_possible(second, ck, HASH)
    assert runner.run(second, T_END, checkpoint_path=ck, config_hash=HASH, progress_interval_wall_s=1e9)
    got = _final_state(second)
    assert got["step"] == expected["step"]
    for k in ("pos", "vel", "rho", "mass"):
        assert np.array_equal(got[k], expected[k]), k


@pytest.mark.parametrize("dim", [2, 3])
def test_taylor_increments_are_shift_dot_gradient(dim):
    """fickian_corrected: δv_i = Σ_k ∂v_i/∂x_k δr_k and δρ = ∇ρ·δr, with the 2D (x, z) components
    taken from rows/columns 0 and 2 of the 3 × 3 sums."""
    rng = np.random.default_rng(11)
    n = 50
    shift = rng.normal(size=(n, dim))
    grad_v = rng.normal(size=(n, 9))
    grad_rho = rng.normal(size=(n, 3))
    if dim == 2:  # what the 2D sums hold: no y row or column
        g = grad_v.reshape(n, 3, 3)
        g[:, 1, :] = 0.0
        g[:, :, 1] = 0.0
        grad_rho[:, 1] = 0.0
    dv = np.zeros((n, dim))
    drho = np.zeros(n)
    shifting._taylor_increments(shift, grad_v, grad_rho, dv, drho)
    comps = [0, 1, 2] if dim == 3 else [0, 2]
    g = grad_v.reshape(n, 3, 3)[:, comps][:, :, comps]
    assert np.allclose(dv, np.einsum("aik,ak->ai", g, shift), rtol=1e-13, atol=1e-13)
    assert np.allclose(drho, np.einsum("ak,ak->a", grad_rho[:, comps], shift), rtol=1e-13, atol=1e-13)
