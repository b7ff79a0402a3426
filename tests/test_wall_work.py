"""Is the Monaghan–Kajtar wall force a potential force?  (physics.boundary_force_depth)

A fixed wall can only store and return energy if its force field has no curl: the work around any
closed path must vanish.  The tests carry a single fluid particle (no fluid neighbours, so the solver's
acceleration is the wall force plus gravity, and gravity does no work around a loop) around a
rectangle next to a vertical wall and integrate F·dl with Simpson's rule.

* ``wall`` (K from the boundary particle's depth, SWL − z_k): a sum of central forces of fixed
  strength, so a potential force; the analytic wall's form (forces._wall_push_at_depth) adds the tangential
  term −∂U/∂z of U = (K(z_f)/β) Π(d).  The loop's work is zero to round-off.
* ``uniform`` (one K for every wall): a potential force, zero work.
* ``local`` (K from the fluid particle's depth, SWL − z_a, the default): F = (K(z_a)/β) G(d) n has
  a curl.  Around the rectangle x ∈ [x1, x2], z ∈ [z1, z2] (counter-clockwise) its work is
  W = s (z2 − z1) (Π(x1) − Π(x2)), s = k_MK g/β, Π(d) = ∫_d^{2h} G: the energy a particle gains
  per cycle of a circulation along a side wall (docs/validation.md §3e').
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from surfsph.sph import forces
from surfsph.sph.solver import Simulation, SolverSettings, Walls

pytestmark = pytest.mark.usefixtures("single_thread")

DX = 0.02
N_SIMPSON = 40  # intervals per side (even); the particle wall's ripple has period dx/3 = 10 intervals


def _loop(physics_defaults, depth_mode, model):
    physics = copy.deepcopy(physics_defaults)
    physics.update(boundary_force_depth=depth_mode, boundary_model=model)
    physics["sps"] = dict(physics["sps"], enabled=False)
    s = SolverSettings.from_config(physics, 2, DX, depth_m=0.5, fall_height_m=0.5, still_water_level_m=0.5)
    spacing = DX / s.boundary_spacing_ratio
    z_wall = np.arange(-0.3, 1.0, spacing)
    wall = np.column_stack([np.zeros_like(z_wall), z_wall])
    # below the depth floor (0.4 x 0.5 m under the SWL) K follows the depth on the whole loop
    x1, x2, z1, z2 = 0.4 * DX, 1.2 * DX, 0.1, 0.1 + 2 * DX
    sim = Simulation(s, np.array([[x1, z1]]), np.zeros((1, 2)), np.array([1000.0]), np.array([DX * DX]), wall,
                     [-0.1, -0.4], [0.3, 1.1], walls=Walls(planes=np.array([[0.0, 0.0, 1.0, 0.0]])))

    def acceleration(x, z):
        sim.pos[0] = (x, z)
        sim.rebuild()
        sim.evaluate(sim.pos, sim.vel, sim.rho)
        return sim.acc[0].copy()

    t = np.linspace(0.0, 1.0, N_SIMPSON + 1)
    weight = np.ones(N_SIMPSON + 1)
    weight[1:-1:2], weight[2:-1:2] = 4.0, 2.0
    weight /= 3.0 * N_SIMPSON
    work = abs_work = 0.0
    corners = [(x1, z1), (x2, z1), (x2, z2), (x1, z2), (x1, z1)]
    for (xa, za), (xb, zb) in zip(corners[:-1], corners[1:]):
        dl = np.array([xb - xa, zb - za])
        f_dl = np.array([acceleration(xa + u * dl[0], za + u * dl[1]) @ dl for u in t])
        work += float(np.sum(weight * f_dl))
        abs_work += float(np.sum(weight * np.abs(f_dl)))
    return sim, (x1, x2, z1, z2), work, abs_work


@pytest.mark.parametrize("model", ["particles", "analytic"])
@pytest.mark.parametrize("depth_mode", ["wall", "uniform"])
def test_wall_force_is_a_potential_force(physics_defaults, depth_mode, model):
    """Zero work around the loop: below 1e-6 of the work done along it (measured at these 40
    intervals per side: 6e-8 for the particle wall, 3e-9 for the analytic wall, 1e-16 for
    ``uniform``; the bound leaves room for Simpson's error on the particle wall's ripple, whose
    contributions cancel between the loop's opposite sides only as far as the quadrature resolves
    them: 1e-10 with 200 intervals)."""
    _, _, work, abs_work = _loop(physics_defaults, depth_mode, model)
    assert abs(work) < 1e-6 * abs_work, (work, abs_work)


@pytest.mark.parametrize("model", ["particles", "analytic"])
def test_local_wall_force_does_work_around_a_loop(physics_defaults, model):
    """``local`` gains W = s (z2 − z1)(Π(x1) − Π(x2)) per loop (module docstring), with Π from the
    pre-integrated profile; the particle wall's lateral average is that profile, so both models
    match it to within 1 % (the particle ripple averages out over a whole number of spacings)."""
    sim, (x1, x2, z1, z2), work, abs_work = _loop(physics_defaults, "local", model)
    s = sim.settings
    table, step = forces.wall_force_profile(2, s.smoothing_length_m, s.particle_spacing_m / s.boundary_spacing_ratio,
                                            s.wall_stiffening_ratio * s.particle_spacing_m,
                                            s.wall_min_distance_ratio * s.particle_spacing_m)
    potential = forces.wall_potential_profile(table, step)
    d = np.arange(table.size) * step
    expected = s.boundary_scale * (z2 - z1) * (np.interp(x1, d, potential) - np.interp(x2, d, potential))
    assert expected > 0.01 * abs_work  # a real effect, not round-off
    assert work == pytest.approx(expected, rel=0.01)


def test_wall_potential_profile_integrates_the_force_profile():
    """Π(d) = ∫_d^{2h} G: on a profile with a closed-form integral, G = 1 − d/(2h), the trapezoidal
    table is exact (G linear between samples), and Π(2h) = 0."""
    support, n = 0.052, 1000
    step = support / n
    d = np.arange(n + 1) * step
    g = 1.0 - d / support
    potential = forces.wall_potential_profile(g, step)
    np.testing.assert_allclose(potential, (support - d) ** 2 / (2.0 * support), atol=1e-15)
