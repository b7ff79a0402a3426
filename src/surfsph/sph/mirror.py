"""Mirror images across analytic walls (``physics.wall_images: mirror``, an issue-3 option).

A Monaghan–Kajtar wall balances the kernel's missing support with a force K G(d) calibrated for
still water: it does not follow the pressure the fluid actually has.  Here every analytic wall
plane and the bed (for a pair, the mean of the tangent planes of the height field under its two
particles, taken at their midpoint) supplies the missing part of the
SPH sums itself, with the mirror images of the fluid particles near it (Takeda, Miyama & Sekiya
1994; Cummins & Rudman 1999; Colagrossi & Landrini 2003's ghost particles without a ghost array):
the image of fluid particle b across a wall with unit normal n (into the fluid) and signed
distance d_b sits at x_b' = x_b − 2 d_b n and carries

  m_b' = m_b,  ρ_b' = ρ_b,  v_b' = v_b − 2 (v_b·n) n                 (free slip),
  p_b' = p_b + 2 ρ0 g_i d_b n_z                                        (hydrostatic image pressure,

the pressure at the image's depth in still water; g_i = g, or 0 for a pure mirror).  Each fluid
particle a then adds, for every wall within its support and every neighbour b (b = a included,
the self-image at 2 d_a n), the standard pair terms of forces.interactions with b' in place of b:

  dv_a/dt += m_b [−(P_a/ρ_a² + P_b'/ρ_b² [+ Π_ab']) ∇_a W_ab' + 4ν0 (r_ab'·∇_a W_ab') v_ab' / ((ρ_a + ρ_b)(r² + η²))]
  dρ_a/dt += m_b v_ab'·∇_a W_ab'

With a half list the pair (a, b) is evaluated once: a takes b's image and b takes a's, and since
x_b − x_a' = −R(x_a − x_b') (R the reflection I − 2 n n) b's terms are R-images of a's with a's image
pressure.  Where a pair faces several mutually orthogonal walls (an edge, a box corner) it also
takes the images across every set of them (reflections in orthogonal planes commute: the image
across a set T sits at x_b − 2 Σ_T d_b,p n_p, and b's terms are the product of T's reflections
applied to a's); pairs of non-orthogonal walls take single images only.  The SPS stress and δ-SPH
of the images are left out.  A moving plane (the piston, velocity U) reflects velocities about its
own: v_b' = v_b − 2 ((v_b − U)·n) n.  Every wall keeps its Monaghan–Kajtar force as the guard
against penetration (its k_MK is the user's to lower).

``physics.wall_image_slip: no_slip`` (an option; free slip is methods.md's wall) gives the images
the no-slip velocity in the viscous term only, v_b'' = 2U − v_b (the reversed image velocity of
Morris, Fox & Zhu 1997's no-slip boundary, whose velocity is zero, or U, on the wall plane halfway
between b and its image): the laminar term then sees a wall at rest (at U) and removes momentum,
while the pressure, density-rate and artificial-viscosity terms keep the free-slip image above.
Across a set T of orthogonal walls the reversal is applied once per wall.  The SPS stress of the
images is still left out, so the wall friction is laminar only.

The pair sums of a particle near planar walls are then the sums of the same fluid continued
through them (tests/test_mirror.py: equal to explicit ghost particles to round-off when the image
pressure is p_b); with p_b' = p_b the fluid and its images form a mirror-symmetric SPH system, so
the images exchange energy between kinetic and internal energy only, as fluid pairs do.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .forces import _bed_facet, _by_colour

#: physics.wall_images
WALL_IMAGE_MODES = ("none", "mirror")
#: physics.wall_image_slip
WALL_IMAGE_SLIPS = ("free", "no_slip")


@njit(cache=True, inline="always")
def _image_pair(xa, ya, za, ua, va, wa, xi, yi, zi, ui, vi, wi, uv, vv, wv, h, support2, eta2, grad_scale, visc4,
                use_av, alpha, ca, cb, rho_a, rho_b, pa_term, pb_image_term):
    """Pair terms of fluid a with an image at (xi, yi, zi) moving at (ui, vi, wi) in the pressure,
    continuity and AV terms and at (uv, vv, wv) in the laminar term (the same for free slip).

    Returns (inside the support?, F_a per unit m_b, v_ai·∇_a W_ai, μ_ai, ∇_a W_ai, the viscous
    factor, the AV term, v_ai)."""
    rx = xa - xi
    ry = ya - yi
    rz = za - zi
    r2 = rx * rx + ry * ry + rz * rz
    if r2 >= support2:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    q = math.sqrt(r2) / h
    t = 1.0 - 0.5 * q
    f = grad_scale * t * t * t
    gx = f * rx
    gy = f * ry
    gz = f * rz
    vx = ua - ui
    vy = va - vi
    vz = wa - wi
    inv_r2e = 1.0 / (r2 + eta2)
    inv_rho_sum = 1.0 / (rho_a + rho_b)
    r_dot_grad = rx * gx + ry * gy + rz * gz
    visc = visc4 * r_dot_grad * inv_rho_sum * inv_r2e
    v_dot_r = vx * rx + vy * ry + vz * rz
    mu = abs(h * v_dot_r * inv_r2e)
    av = 0.0
    if use_av and v_dot_r < 0.0:
        av = alpha * (ca + cb) * mu * inv_rho_sum
    p_term = pa_term + pb_image_term + av
    fx = visc * (ua - uv) - p_term * gx
    fy = visc * (va - vv) - p_term * gy
    fz = visc * (wa - wv) - p_term * gz
    return True, fx, fy, fz, vx * gx + vy * gy + vz * gz, mu, gx, gy, gz, visc, av, vx, vy, vz


#: planes closer than this to orthogonal (|n_p·n_q|) take the double (and triple) images of a corner
ORTHOGONAL_TOLERANCE = 1e-6
#: at most this many walls within the support of one pair (a box corner has three, plus the bed)
MAX_PAIR_WALLS = 6


@njit(cache=True, parallel=True)
def _image_blocks(colour, n_threads, pos, vel, rho, mass, p_over_rho2, sound_speed, nbr_start, nbr_index,
                  block_start, symmetric, plane_frames, has_bed, particle_walls, smoothing_length, normalisation,
                  reference_density, image_gravity, laminar_viscosity, artificial_viscosity_alpha, no_slip,
                  acceleration, density_rate, max_mu):
    dim = pos.shape[1]
    zi = dim - 1
    h = smoothing_length
    support = 2.0 * h
    support2 = support * support
    eta2 = 0.01 * h * h
    grad_scale = -5.0 * normalisation / (h * h)
    visc4 = 4.0 * laminar_viscosity
    use_av = artificial_viscosity_alpha > 0.0
    hydro = 2.0 * reference_density * image_gravity
    n_planes = plane_frames.shape[0]
    n_blocks = block_start.size - 1
    n_jb = (n_blocks - colour + 1) // 2
    n_parts = min(n_threads, max(n_jb, 1))
    for part in prange(n_parts):
        # the walls of one pair: rows nx, ny, nz, U·n, d_a, d_b; and which pairs of them are orthogonal
        wall = np.empty((MAX_PAIR_WALLS, 6))
        ortho = np.empty((MAX_PAIR_WALLS, MAX_PAIR_WALLS), dtype=np.bool_)
        cand = np.empty(max(n_planes, 1), dtype=np.int64)
        for jb in range(part, n_jb, n_parts):
            blk = 2 * jb + colour
            for a in range(block_start[blk], block_start[blk + 1]):
                xa = pos[a, 0]
                ya = pos[a, 1] if dim == 3 else 0.0
                za = pos[a, zi]
                # is any wall within the support of a?  (an image pair needs d_a + d_b < 2h)
                # and the planes that can take an image of one of a's pairs (0 < d_a < 2h), listed
                # once here so that the pair loop visits only those
                near = False
                n_cand = 0
                for p in range(n_planes):
                    d_a = particle_walls[a, p]
                    if d_a < support:
                        near = True
                        if d_a > 0.0:
                            cand[n_cand] = p
                            n_cand += 1
                if has_bed and not near:
                    zb = particle_walls[a, n_planes]
                    sx = particle_walls[a, n_planes + 1]
                    sy = particle_walls[a, n_planes + 2]
                    if (za - zb) / math.sqrt(1.0 + sx * sx + sy * sy) < support:
                        near = True
                if not near:
                    continue
                ua = vel[a, 0]
                va = vel[a, 1] if dim == 3 else 0.0
                wa = vel[a, zi]
                rho_a = rho[a]
                m_a = mass[a]
                pa = p_over_rho2[a]
                ca = sound_speed[a]
                if has_bed:
                    # a's bed facet (slopes) and height above it, for the per-pair rejection below
                    sxa = particle_walls[a, n_planes + 1]
                    sya = particle_walls[a, n_planes + 2]
                    height_a = za - particle_walls[a, n_planes]
                else:
                    sxa = sya = height_a = 0.0
                ax = ay = az = 0.0
                drho = 0.0
                mu_max = 0.0
                # k = −1: the self-image; then the listed neighbours
                for k in range(nbr_start[a] - 1, nbr_start[a + 1]):
                    b = a if k < nbr_start[a] else nbr_index[k]
                    xb = pos[b, 0]
                    yb = pos[b, 1] if dim == 3 else 0.0
                    zb_ = pos[b, zi]
                    # the walls both a and b face within the support: an image across a set of them
                    # is inside it only if d_a + d_b < 2h for each (|r|² = |r_t|² + Σ (d_a + d_b)²)
                    m = 0
                    for ci in range(n_cand + 1):
                        un = 0.0
                        if ci < n_cand:
                            w = cand[ci]
                            d_a = particle_walls[a, w]
                            d_b = particle_walls[b, w]
                            if d_b <= 0.0 or d_a + d_b >= support or m == MAX_PAIR_WALLS:
                                continue
                            nx, ny, nz = plane_frames[w, 0], plane_frames[w, 1], plane_frames[w, 2]
                            un = plane_frames[w, 4]
                        else:
                            if not has_bed:
                                continue
                            # the mean of the two particles' bed facets (tangent planes of the height
                            # field under a and under b), at the pair's midpoint: the same plane for
                            # (a, b) and (b, a), and the bed itself where the bed is planar
                            sxb = particle_walls[b, n_planes + 1]
                            syb = particle_walls[b, n_planes + 2]
                            sx = 0.5 * (sxa + sxb)
                            sy = 0.5 * (sya + syb)
                            len2 = 1.0 + sx * sx + sy * sy
                            # cheap exact rejection first: with x_m the midpoint, d_a + d_b = N / √len2,
                            # N = (z_a − z_b,a) + (z_b − z_b,b) − ½ (s_a − s_b)·(x_b − x_a) (horizontal),
                            # so the image is outside the support unless 0 < N < 2h √len2
                            n_sum = (height_a + zb_ - particle_walls[b, n_planes]
                                     - 0.5 * ((sxa - sxb) * (xb - xa) + (sya - syb) * (yb - ya)))
                            if n_sum <= 0.0 or n_sum * n_sum >= support2 * len2:
                                continue
                            xm = 0.5 * (xa + xb)
                            ym = 0.5 * (ya + yb)
                            zbm = 0.5 * (particle_walls[a, n_planes] + sxa * (xm - xa) + sya * (ym - ya)
                                         + particle_walls[b, n_planes] + sxb * (xm - xb) + syb * (ym - yb))
                            inv_len = 1.0 / math.sqrt(len2)
                            nx, ny, nz = -sx * inv_len, -sy * inv_len, inv_len
                            c = (xm * nx + ym * ny + zbm * nz)
                            d_a = xa * nx + ya * ny + za * nz - c
                            d_b = xb * nx + yb * ny + zb_ * nz - c
                            if d_a <= 0.0 or d_b <= 0.0 or d_a + d_b >= support or m == MAX_PAIR_WALLS:
                                continue
                        wall[m, 0] = nx
                        wall[m, 1] = ny
                        wall[m, 2] = nz
                        wall[m, 3] = un
                        wall[m, 4] = d_a
                        wall[m, 5] = d_b
                        m += 1
                    if m == 0:
                        continue
                    ub = vel[b, 0]
                    vb = vel[b, 1] if dim == 3 else 0.0
                    wb = vel[b, zi]
                    rho_b = rho[b]
                    m_b = mass[b]
                    pb = p_over_rho2[b]
                    cb = sound_speed[b]
                    if m > 1:  # (one wall: its single image, no set to check)
                        for i in range(m):
                            for j in range(m):
                                dot = wall[i, 0] * wall[j, 0] + wall[i, 1] * wall[j, 1] + wall[i, 2] * wall[j, 2]
                                ortho[i, j] = abs(dot) < ORTHOGONAL_TOLERANCE
                    # every set of mutually orthogonal walls: the image reflected across each of them
                    for mask in range(1, 1 << m):
                        ok_set = True
                        for i in range(m):
                            if mask & (1 << i):
                                for j in range(i + 1, m):
                                    if mask & (1 << j) and not ortho[i, j]:
                                        ok_set = False
                        if not ok_set:
                            continue
                        xi, yi, zi_, ui, vi, wi = xb, yb, zb_, ub, vb, wb
                        # no slip: the viscous term's image velocities of b (for a) and of a (for b),
                        # v -> 2U - v across each wall of the set, U = (U·n) n
                        uvb, vvb, wvb = ub, vb, wb
                        uva, vva, wva = ua, va, wa
                        hyd_b = 0.0
                        hyd_a = 0.0
                        for i in range(m):
                            if mask & (1 << i):
                                nx, ny, nz = wall[i, 0], wall[i, 1], wall[i, 2]
                                s2 = 2.0 * wall[i, 5]
                                xi -= s2 * nx
                                yi -= s2 * ny
                                zi_ -= s2 * nz
                                vn2 = 2.0 * (ub * nx + vb * ny + wb * nz - wall[i, 3])
                                ui -= vn2 * nx
                                vi -= vn2 * ny
                                wi -= vn2 * nz
                                if no_slip:
                                    u2 = 2.0 * wall[i, 3]
                                    uvb, vvb, wvb = u2 * nx - uvb, u2 * ny - vvb, u2 * nz - wvb
                                    uva, vva, wva = u2 * nx - uva, u2 * ny - vva, u2 * nz - wva
                                hyd_b += wall[i, 5] * nz
                                hyd_a += wall[i, 4] * nz
                        if not no_slip:
                            uvb, vvb, wvb = ui, vi, wi
                        pb_image = pb + hydro * hyd_b / (rho_b * rho_b)
                        inside, fx, fy, fz, vdg, mu, gx, gy, gz, visc, av, vx, vy, vz = _image_pair(
                            xa, ya, za, ua, va, wa, xi, yi, zi_, ui, vi, wi, uvb, vvb, wvb, h, support2, eta2,
                            grad_scale, visc4, use_av, artificial_viscosity_alpha, ca, cb, rho_a, rho_b, pa,
                            pb_image)
                        if not inside:
                            continue
                        ax += m_b * fx
                        ay += m_b * fy
                        az += m_b * fz
                        drho += m_b * vdg
                        if mu > mu_max:
                            mu_max = mu
                        if symmetric and b != a:
                            # b with a's image: the reflection L of a's terms (L = the product of the
                            # set's reflections I − 2 n nᵀ), with a's image pressure
                            p_term_b = pb + pa + hydro * hyd_a / (rho_a * rho_a) + av
                            ex = -p_term_b * gx
                            ey = -p_term_b * gy
                            ez = -p_term_b * gz
                            if not no_slip:  # free slip: the viscous part is reflected with the rest
                                ex += visc * vx
                                ey += visc * vy
                                ez += visc * vz
                            for i in range(m):
                                if mask & (1 << i):
                                    en = ex * wall[i, 0] + ey * wall[i, 1] + ez * wall[i, 2]
                                    ex -= 2.0 * en * wall[i, 0]
                                    ey -= 2.0 * en * wall[i, 1]
                                    ez -= 2.0 * en * wall[i, 2]
                            if no_slip:  # b's own viscous part, v_b − v_a'' (not a reflection)
                                ex -= visc * (ub - uva)
                                ey -= visc * (vb - vva)
                                ez -= visc * (wb - wva)
                            acceleration[b, 0] -= m_a * ex
                            if dim == 3:
                                acceleration[b, 1] -= m_a * ey
                            acceleration[b, zi] -= m_a * ez
                            density_rate[b] += m_a * vdg
                            if mu > max_mu[b]:
                                max_mu[b] = mu
                acceleration[a, 0] += ax
                if dim == 3:
                    acceleration[a, 1] += ay
                acceleration[a, zi] += az
                density_rate[a] += drho
                if mu_max > max_mu[a]:
                    max_mu[a] = mu_max


@njit(cache=True, parallel=True)
def _particle_walls(pos, plane_frames, bed_heights, bed_origin_x, bed_origin_y, bed_spacing, out):
    """Per particle: the signed distance to every plane (n·x − c), then the bed facet under it
    (z_b, ∂_x z_b, ∂_y z_b) when there is a bed height field."""
    dim = pos.shape[1]
    n_planes = plane_frames.shape[0]
    has_bed = bed_heights.shape[0] > 1
    for a in prange(pos.shape[0]):
        xa = pos[a, 0]
        ya = pos[a, 1] if dim == 3 else 0.0
        za = pos[a, dim - 1]
        for p in range(n_planes):
            out[a, p] = xa * plane_frames[p, 0] + ya * plane_frames[p, 1] + za * plane_frames[p, 2] - plane_frames[p, 3]
        if has_bed:
            zb, sx, sy = _bed_facet(xa, ya, bed_heights, bed_origin_x, bed_origin_y, bed_spacing)
            out[a, n_planes] = zb
            out[a, n_planes + 1] = sx
            out[a, n_planes + 2] = sy


def _as_float64(column):
    """A float64 view of a packed-record column as it is (strided; the kernel reads it in place,
    no copy per evaluation), converted only when the record is float32."""
    return column if column.dtype == np.float64 else column.astype(np.float64)


def add_image_increments(pos, vel, rho, mass, p_over_rho2, sound_speed, nbr_start, nbr_index, block_start,
                         symmetric, planes, plane_normal_speed, bed_heights, bed_origin_x, bed_origin_y, bed_spacing,
                         smoothing_length, normalisation, reference_density, image_gravity, laminar_viscosity,
                         artificial_viscosity_alpha, acceleration, density_rate, max_mu, work=None, no_slip=False):
    """Add the wall images' pair terms (module docstring) to ``acceleration``, ``density_rate`` and
    ``max_mu`` (after forces.interactions, whose neighbour list and blocks this pass reuses).

    ``planes``: wall planes (point, unit normal into the fluid); ``plane_normal_speed[p]``: U·n of
    plane p (the piston; 0 for fixed walls); the bed height field takes images when it has more
    than one row.  ``image_gravity``: g in the image pressure p_b + 2 ρ0 g d_b n_z (0: pure mirror).
    ``no_slip``: the laminar term takes the no-slip image velocity 2U − v_b (module docstring).
    ``work``: an optional (n, n_planes + 3) float64 buffer for the per-particle
    plane distances and bed facets (allocated here when absent or of another shape).
    Returns the buffer used, for the caller to pass back as ``work`` on the next evaluation."""
    # each plane once as (n_x, n_y, n_z, c = n·x_0, U·n), n·x = c on the wall (2D: n_y = 0)
    dim = pos.shape[1]
    plane_frames = np.zeros((planes.shape[0], 5))
    if planes.shape[0]:
        normals = planes[:, dim:2 * dim]
        plane_frames[:, 0] = normals[:, 0]
        plane_frames[:, 2] = normals[:, dim - 1]
        if dim == 3:
            plane_frames[:, 1] = normals[:, 1]
        plane_frames[:, 3] = np.sum(normals * planes[:, :dim], axis=1)
        plane_frames[:, 4] = plane_normal_speed
    pos = np.ascontiguousarray(pos)
    shape = (pos.shape[0], planes.shape[0] + 3)
    # ``work``: the caller's buffer for the per-particle wall frames, reused when its shape fits
    particle_walls = work if work is not None and work.shape == shape else np.empty(shape)
    _particle_walls(pos, plane_frames, bed_heights, float(bed_origin_x), float(bed_origin_y), float(bed_spacing),
                    particle_walls)
    args = (pos, np.ascontiguousarray(vel), rho, mass,
            _as_float64(p_over_rho2), _as_float64(sound_speed),
            nbr_start, nbr_index, block_start, bool(symmetric), plane_frames, bool(bed_heights.shape[0] > 1),
            particle_walls, float(smoothing_length), float(normalisation), float(reference_density),
            float(image_gravity), float(laminar_viscosity), float(artificial_viscosity_alpha), bool(no_slip),
            acceleration, density_rate, max_mu)
    _by_colour(_image_blocks, args)
    return particle_walls
