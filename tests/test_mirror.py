"""Mirror images across analytic walls (physics.wall_images: mirror; surfsph.sph.mirror).

The images of the fluid particles near a wall are, by construction, the fluid continued through the
wall: same mass and density, reflected position and velocity (free slip).  So with the image
pressure's gravity term off (zero gravity: p_b' = p_b) the solver's accelerations and density rates
of the fluid particles must equal those of the same fluid with explicit ghost particles placed at
the images' positions and no wall at all.  The comparison is exact up to the order of the sums
(round-off): the tolerance is 1e-10 of the largest value.  It covers a tilted plane in 3D, a sloping
bed height field in 2D, a moving plane (the piston), jittered positions, random velocities and densities, laminar viscosity,
artificial viscosity, and half (pair symmetry) and full neighbour lists.  On a curved bed, where every
pair has its own image plane and no ghost set exists, the increments are compared with the
definition evaluated pair by pair in NumPy instead.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from surfsph.sph.solver import Simulation, SolverSettings, Walls

pytestmark = pytest.mark.usefixtures("single_thread")

DX = 0.02
RHO0 = 1000.0


def _settings(physics_defaults, dim, pair_symmetry, alpha):
    physics = copy.deepcopy(physics_defaults)
    physics.update(boundary_model="analytic", wall_images="mirror", pair_symmetry=pair_symmetry,
                   artificial_viscosity_alpha=alpha, laminar_viscosity_m2_s=1e-2, gravity_m_s2=0.0,
                   shepard_interval_steps=0)
    physics[f"boundary_force_coefficient_{dim}d"] = 0.0  # the images alone
    physics["sps"] = dict(physics["sps"], enabled=False)
    # c0 from a stated speed: the fall-height rule needs gravity
    return SolverSettings.from_config(physics, dim, DX, depth_m=0.2, fall_height_m=0.2, still_water_level_m=0.2,
                                      max_velocity_m_s=2.0)


def _fluid(dim, normal, offset, rng):
    """A jittered lattice block on the fluid side of the plane n·x = offset, its first layer 0.5 dx
    from it and 6 layers deep (2.3 supports: a particle within one support of the wall has its whole
    fluid neighbourhood on the wall side)."""
    n_side = (10, 10, 6) if dim == 3 else (14, 6)
    axes = [np.arange(k) * DX for k in n_side]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)
    grid += rng.uniform(-0.15, 0.15, grid.shape) * DX
    # rotate the block's last axis onto the normal and put its first layer 0.5 dx from the plane
    n = np.asarray(normal, dtype=float)
    n /= np.linalg.norm(n)
    basis = np.linalg.qr(np.column_stack([n, np.eye(dim)[:, :dim - 1]]))[0]
    basis[:, 0] *= np.sign(basis[:, 0] @ n)
    tangents = basis[:, 1:]
    pos = grid[:, :dim - 1] @ tangents.T + (grid[:, dim - 1:] + 0.5 * DX) @ n[None, :] + offset * n
    vel = rng.uniform(-0.1, 0.1, pos.shape)
    rho = RHO0 * (1.0 + 0.003 * rng.uniform(-1.0, 1.0, pos.shape[0]))
    mass = np.full(pos.shape[0], RHO0 * DX**dim)
    return pos, vel, rho, mass, n


def _mirror(pos, vel, n, offset, wall_velocity=None):
    """Images across n·x = offset; free slip about a wall moving at ``wall_velocity``."""
    d = pos @ n - offset
    rel = vel if wall_velocity is None else vel - wall_velocity
    return pos - 2.0 * d[:, None] * n[None, :], vel - 2.0 * (rel @ n)[:, None] * n[None, :]


def _evaluate(settings, pos, vel, rho, mass, walls, wall_velocity=None):
    lo = pos.min(axis=0) - 0.3
    hi = pos.max(axis=0) + 0.3
    kw = {}
    if wall_velocity is not None:
        kw["moving_boundary_displacement"] = lambda t: wall_velocity * t
    sim = Simulation(settings, pos, vel, rho, mass, np.zeros((0, settings.dim)), lo, hi, walls=walls, **kw)
    sim.rebuild()
    sim.evaluate(sim.pos, sim.vel, sim.rho)
    acc = np.empty_like(sim.acc)
    drho = np.empty_like(sim.drho)
    acc[sim.ids] = sim.acc
    drho[sim.ids] = sim.drho
    return acc, drho


def _compare(acc, drho, ref_acc, ref_drho):
    scale_a = np.abs(ref_acc).max()
    scale_r = np.abs(ref_drho).max()
    assert scale_a > 0.0 and scale_r > 0.0
    np.testing.assert_allclose(acc, ref_acc, rtol=0.0, atol=1e-10 * scale_a)
    np.testing.assert_allclose(drho, ref_drho, rtol=0.0, atol=1e-10 * scale_r)


@pytest.mark.parametrize("moving", [False, True])
@pytest.mark.parametrize("alpha", [0.0, 0.1])
@pytest.mark.parametrize("pair_symmetry", [True, False])
def test_images_across_a_tilted_plane_equal_explicit_ghosts_3d(physics_defaults, pair_symmetry, alpha, moving):
    """``moving``: the plane is a moving wall (a piston) with velocity U = (0.2, 0.1, -0.3) m/s,
    so the images reflect velocities about U (only U·n matters for free slip)."""
    rng = np.random.default_rng(7)
    normal, offset = (0.3, -0.2, 0.93), 0.05
    pos, vel, rho, mass, n = _fluid(3, normal, offset, rng)
    s = _settings(physics_defaults, 3, pair_symmetry, alpha)
    plane = np.array([[*(offset * n), *n]])
    u_wall = np.array([0.2, 0.1, -0.3]) if moving else None
    walls = Walls(planes=plane, moving_plane_rows=(0,) if moving else ())
    acc, drho = _evaluate(s, pos, vel, rho, mass, walls, u_wall)
    gpos, gvel = _mirror(pos, vel, n, offset, u_wall)
    m = pos.shape[0]
    ref_acc, ref_drho = _evaluate(s, np.vstack([pos, gpos]), np.vstack([vel, gvel]), np.concatenate([rho, rho]),
                                  np.concatenate([mass, mass]), Walls(planes=np.zeros((0, 6))))
    _compare(acc, drho, ref_acc[:m], ref_drho[:m])
    # and the images matter: without them the near-wall sums differ at first order
    s_none = copy.deepcopy(s)
    s_none.wall_images = "none"
    acc0, _ = _evaluate(s_none, pos, vel, rho, mass, walls, u_wall)
    assert np.abs(acc0 - ref_acc[:m]).max() > 0.1 * np.abs(ref_acc[:m]).max()


@pytest.mark.parametrize("pair_symmetry", [True, False])
def test_images_across_a_sloping_bed_equal_explicit_ghosts_2d(physics_defaults, pair_symmetry):
    """The bed height field z_b = z0 + slope x (one planar facet everywhere, so the image plane of
    every pair is the same plane) and a vertical side wall far away (no images reach it)."""
    rng = np.random.default_rng(11)
    slope, z0 = 0.2, -0.01
    n = np.array([-slope, 1.0]) / np.hypot(slope, 1.0)
    offset = z0 * n[1]
    pos, vel, rho, mass, n = _fluid(2, n, offset, rng)
    s = _settings(physics_defaults, 2, pair_symmetry, 0.05)
    bed_x = np.arange(-1.0, 1.5, 0.05)
    bed = Walls(planes=np.array([[-5.0, 0.0, 1.0, 0.0]]), bed_heights=(z0 + slope * bed_x)[:, None],
                bed_origin_x=-1.0, bed_spacing=0.05)
    acc, drho = _evaluate(s, pos, vel, rho, mass, bed)
    gpos, gvel = _mirror(pos, vel, n, offset)
    m = pos.shape[0]
    ref_acc, ref_drho = _evaluate(s, np.vstack([pos, gpos]), np.vstack([vel, gvel]), np.concatenate([rho, rho]),
                                  np.concatenate([mass, mass]), Walls(planes=np.zeros((0, 4))))
    _compare(acc, drho, ref_acc[:m], ref_drho[:m])


def _reference_curved_bed_images(pos, vel, rho, mass, settings, bed_x, bed_z):
    """The mirror module's definition evaluated pair by pair in NumPy, for a 2D bed z_b(x) linear
    between the nodes (bed_x, bed_z): for every fluid pair (a, b), b = a included, the image plane is
    the mean of the tangent lines of the bed under a and under b, taken at the pair's midpoint; b's
    image x_b' = x_b − 2 d_b n, v_b' = v_b − 2 (v_b·n) n (no gravity: p_b' = p_b) counts when
    d_a > 0, d_b > 0, d_a + d_b < 2h and |x_a − x_b'| < 2h, with the pair terms
      dv_a/dt += m_b [−(P_a/ρ_a² + P_b/ρ_b²) ∇_a W + 4ν0 (r·∇_a W) v_ab' / ((ρ_a + ρ_b)(r² + 0.01 h²))],
      dρ_a/dt += m_b v_ab'·∇_a W,  ∇_a W = −5 α_d (1 − q/2)³ r / h²  (Wendland C2)."""
    h = settings.smoothing_length_m
    alpha_d = 7.0 / (4.0 * np.pi * h * h)
    p = settings.tait_stiffness_pa * ((rho / settings.reference_density_kg_m3) ** settings.tait_exponent - 1.0)
    p_over_rho2 = p / rho**2
    seg = np.clip(np.searchsorted(bed_x, pos[:, 0]) - 1, 0, bed_x.size - 2)
    slope = (bed_z[seg + 1] - bed_z[seg]) / (bed_x[seg + 1] - bed_x[seg])
    z_bed = bed_z[seg] + slope * (pos[:, 0] - bed_x[seg])
    acc = np.zeros_like(pos)
    drho = np.zeros(pos.shape[0])
    n_pairs = 0
    for a in range(pos.shape[0]):
        xm = 0.5 * (pos[a] + pos)
        zbm = 0.5 * (z_bed[a] + slope[a] * (xm[:, 0] - pos[a, 0]) + z_bed + slope * (xm[:, 0] - pos[:, 0]))
        s_mean = 0.5 * (slope[a] + slope)
        normal = np.column_stack([-s_mean, np.ones_like(s_mean)]) / np.sqrt(1.0 + s_mean**2)[:, None]
        c = xm[:, 0] * normal[:, 0] + zbm * normal[:, 1]
        d_a = pos[a] @ normal.T - c
        d_b = np.sum(pos * normal, axis=1) - c
        img_x = pos - 2.0 * d_b[:, None] * normal
        img_v = vel - 2.0 * np.sum(vel * normal, axis=1)[:, None] * normal
        r = pos[a] - img_x
        r2 = np.sum(r * r, axis=1)
        take = (d_a > 0.0) & (d_b > 0.0) & (d_a + d_b < 2.0 * h) & (r2 < 4.0 * h * h)
        n_pairs += int(take.sum())
        r, r2, v = r[take], r2[take], vel[a] - img_v[take]
        grad = (-5.0 * alpha_d / h**2 * (1.0 - 0.5 * np.sqrt(r2) / h) ** 3)[:, None] * r
        visc = 4.0 * settings.laminar_viscosity_m2_s * np.sum(r * grad, axis=1) / (
            (rho[a] + rho[take]) * (r2 + 0.01 * h * h))
        m_b = mass[take]
        acc[a] = np.sum(m_b[:, None] * (-(p_over_rho2[a] + p_over_rho2[take])[:, None] * grad + visc[:, None] * v),
                        axis=0)
        drho[a] = np.sum(m_b * np.sum(v * grad, axis=1))
    return acc, drho, n_pairs


@pytest.mark.parametrize("pair_symmetry", [True, False])
def test_images_across_a_curved_bed_match_their_pairwise_definition_2d(physics_defaults, pair_symmetry):
    """A rippled bed z_b = 0.03 sin(2π x / 0.12 m) on a 0.01 m grid (facets of 0.5 dx, slopes up to
    1.57; every pair's image plane is its own, so no explicit ghosts exist): the solver's image
    increments (its sums with images minus those without) must equal the pairwise definition above to
    round-off (1e-10 of the largest value).  It checks that the kernel's per-pair rejections drop no
    image the definition keeps and keep none it drops (with the slope-difference term of the bed
    rejection left out, this case differs by up to 1.0 m/s², 2 % of the largest increment, 46 m/s²)."""
    rng = np.random.default_rng(5)
    s = _settings(physics_defaults, 2, pair_symmetry, 0.0)
    bed_x = np.arange(-0.5, 0.8, 0.01)
    bed_z = 0.03 * np.sin(2.0 * np.pi * bed_x / 0.12)
    ii, jj = np.meshgrid(np.arange(16), np.arange(6), indexing="ij")
    x = (ii.ravel() + 0.5) * DX + rng.uniform(-0.15, 0.15, ii.size) * DX
    pos = np.column_stack([x, np.interp(x, bed_x, bed_z) + (jj.ravel() + 0.5) * DX
                           + rng.uniform(-0.15, 0.15, ii.size) * DX])
    vel = rng.uniform(-0.1, 0.1, pos.shape)
    rho = RHO0 * (1.0 + 0.003 * rng.uniform(-1.0, 1.0, pos.shape[0]))
    mass = np.full(pos.shape[0], RHO0 * DX**2)
    walls = Walls(planes=np.array([[-5.0, 0.0, 1.0, 0.0]]), bed_heights=bed_z[:, None], bed_origin_x=-0.5,
                  bed_spacing=0.01)
    acc, drho = _evaluate(s, pos, vel, rho, mass, walls)
    s_none = copy.deepcopy(s)
    s_none.wall_images = "none"
    acc0, drho0 = _evaluate(s_none, pos, vel, rho, mass, walls)
    ref_acc, ref_drho, n_pairs = _reference_curved_bed_images(pos, vel, rho, mass, s, bed_x, bed_z)
    assert n_pairs > pos.shape[0]  # not vacuous: 223 images for 96 particles
    _compare(acc - acc0, drho - drho0, ref_acc, ref_drho)


def _corner_fluid(dim, rng, n_side=7):
    """A jittered lattice block in the corner of the planes x_i = 0 (i < dim), first layers dx/2 off each."""
    axes = [(np.arange(n_side) + 0.5) * DX for _ in range(dim)]
    pos = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)
    pos += rng.uniform(-0.15, 0.15, pos.shape) * DX
    vel = rng.uniform(-0.1, 0.1, pos.shape)
    rho = RHO0 * (1.0 + 0.003 * rng.uniform(-1.0, 1.0, pos.shape[0]))
    return pos, vel, rho, np.full(pos.shape[0], RHO0 * DX**dim)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("pair_symmetry", [True, False])
def test_images_in_a_corner_equal_explicit_ghosts(physics_defaults, dim, pair_symmetry):
    """A corner of orthogonal walls (2D: floor and piston; 3D: floor and two side walls, the piston
    being the x wall): the images across every set of the walls (single, double and, in 3D, the
    triple image) are the fluid continued through the corner, so the sums must again equal those of
    explicit ghosts.  The x wall moves at U = 0.25 m/s along x (a piston)."""
    rng = np.random.default_rng(3 + dim)
    pos, vel, rho, mass = _corner_fluid(dim, rng)
    s = _settings(physics_defaults, dim, pair_symmetry, 0.05)
    eye = np.eye(dim)
    planes = np.array([[*np.zeros(dim), *eye[i]] for i in range(dim)])
    u_wall = 0.25 * eye[0]
    acc, drho = _evaluate(s, pos, vel, rho, mass, Walls(planes=planes, moving_plane_rows=(0,)), u_wall)
    ghosts_x, ghosts_v = [], []
    for mask in range(1, 1 << dim):
        gx, gv = pos.copy(), vel.copy()
        for i in range(dim):
            if mask & (1 << i):
                gx, gv = _mirror(gx, gv, eye[i], 0.0, u_wall if i == 0 else None)
        ghosts_x.append(gx)
        ghosts_v.append(gv)
    n_img = len(ghosts_x)
    m = pos.shape[0]
    ref_acc, ref_drho = _evaluate(s, np.vstack([pos, *ghosts_x]), np.vstack([vel, *ghosts_v]),
                                  np.tile(rho, n_img + 1), np.tile(mass, n_img + 1),
                                  Walls(planes=np.zeros((0, 2 * dim))))
    _compare(acc, drho, ref_acc[:m], ref_drho[:m])


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("pair_symmetry", [True, False])
def test_no_slip_images_equal_explicit_ghosts_in_the_viscous_term(physics_defaults, dim, pair_symmetry):
    """``wall_image_slip: no_slip`` in the corner of :func:`test_images_in_a_corner_equal_explicit_ghosts`
    (the x wall moving at U): with α = 0 the acceleration is the pressure term (velocity-free) plus
    the laminar term, so it must equal that of explicit ghosts carrying the no-slip velocity
    v'' = 2U − v (applied once per wall of the set, Morris, Fox & Zhu 1997), while the density rate
    must stay that of the free-slip ghosts (continuity keeps the mirror image)."""
    rng = np.random.default_rng(11 + dim)
    pos, vel, rho, mass = _corner_fluid(dim, rng)
    s = _settings(physics_defaults, dim, pair_symmetry, 0.0)
    s.wall_image_slip = "no_slip"
    eye = np.eye(dim)
    planes = np.array([[*np.zeros(dim), *eye[i]] for i in range(dim)])
    u_wall = 0.25 * eye[0]
    acc, drho = _evaluate(s, pos, vel, rho, mass, Walls(planes=planes, moving_plane_rows=(0,)), u_wall)
    ghosts_x, free_v, no_slip_v = [], [], []
    for mask in range(1, 1 << dim):
        gx, gv, gn = pos.copy(), vel.copy(), vel.copy()
        for i in range(dim):
            if mask & (1 << i):
                wall_u = u_wall if i == 0 else np.zeros(dim)
                gx, gv = _mirror(gx, gv, eye[i], 0.0, u_wall if i == 0 else None)
                gn = 2.0 * wall_u[None, :] - gn
        ghosts_x.append(gx)
        free_v.append(gv)
        no_slip_v.append(gn)
    n_img = len(ghosts_x)
    m = pos.shape[0]
    s_ref = copy.deepcopy(s)
    s_ref.wall_image_slip = "free"
    args = (np.tile(rho, n_img + 1), np.tile(mass, n_img + 1), Walls(planes=np.zeros((0, 2 * dim))))
    acc_ns, _ = _evaluate(s_ref, np.vstack([pos, *ghosts_x]), np.vstack([vel, *no_slip_v]), *args)
    acc_fs, drho_fs = _evaluate(s_ref, np.vstack([pos, *ghosts_x]), np.vstack([vel, *free_v]), *args)
    _compare(acc, drho, acc_ns[:m], drho_fs[:m])
    # and the slip condition matters: the free-slip ghosts' accelerations differ
    assert np.abs(acc_fs[:m] - acc_ns[:m]).max() > 1e-3 * np.abs(acc_ns[:m]).max()


def test_no_slip_needs_mirror_images(physics_defaults):
    physics = copy.deepcopy(physics_defaults)
    physics.update(boundary_model="analytic", wall_images="none", wall_image_slip="no_slip")
    s = SolverSettings.from_config(physics, 2, DX, depth_m=0.2, fall_height_m=0.2, still_water_level_m=0.2)
    with pytest.raises(ValueError, match="wall_image_slip: no_slip needs physics.wall_images: mirror"):
        Simulation(s, np.array([[0.1, 0.1]]), np.zeros((1, 2)), np.array([RHO0]), np.array([DX * DX]),
                   np.zeros((0, 2)), [-1.0, -1.0], [1.0, 1.0])
    physics.update(wall_images="mirror", wall_image_slip="sticky")
    s = SolverSettings.from_config(physics, 2, DX, depth_m=0.2, fall_height_m=0.2, still_water_level_m=0.2)
    with pytest.raises(ValueError, match="allowed: free, no_slip"):
        Simulation(s, np.array([[0.1, 0.1]]), np.zeros((1, 2)), np.array([RHO0]), np.array([DX * DX]),
                   np.zeros((0, 2)), [-1.0, -1.0], [1.0, 1.0])


def test_images_need_analytic_walls(physics_defaults):
    physics = copy.deepcopy(physics_defaults)
    physics.update(boundary_model="particles", wall_images="mirror")
    s = SolverSettings.from_config(physics, 2, DX, depth_m=0.2, fall_height_m=0.2, still_water_level_m=0.2)
    with pytest.raises(ValueError, match="wall_images: mirror needs physics.boundary_model: analytic"):
        Simulation(s, np.array([[0.1, 0.1]]), np.zeros((1, 2)), np.array([RHO0]), np.array([DX * DX]),
                   np.zeros((0, 2)), [-1.0, -1.0], [1.0, 1.0])
    physics.update(boundary_model="analytic", wall_images="ghost")
    s = SolverSettings.from_config(physics, 2, DX, depth_m=0.2, fall_height_m=0.2, still_water_level_m=0.2)
    with pytest.raises(ValueError, match="allowed: none, mirror"):
        Simulation(s, np.array([[0.1, 0.1]]), np.zeros((1, 2)), np.array([RHO0]), np.array([DX * DX]),
                   np.zeros((0, 2)), [-1.0, -1.0], [1.0, 1.0])
