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

The image terms run inside the force pass of forces.interactions, right after a particle's fluid
pairs, over the same neighbours (b's row is still in cache; the fluid loop itself carries no image
code, which cost it registers everywhere, issue 7): :func:`pair_walls` decides from the wall frames
alone whether a pair has an image inside the support (on the 0.04 m scene two thirds of the pairs
near a wall have none) and :func:`pair_images` adds its terms.  For a pair (a, b) inside the
support the image geometry follows from the pair's separation r = x_a − x_b, the vector from b's
image to a being r + 2 Σ_T d_b,p n_p; on the bed the pair's plane is the mean of the two tangent
planes at the midpoint, so d_a + d_b = (H_a + H_b + ½ (s_a − s_b)·r_h)/√(1 + |s̄|²) and
d_a − d_b = n·r, with H the height above the particle's own bed facet, s its slopes and s̄ their
mean.  An image is never nearer to a than b is (d_a, d_b > 0), so pairs outside the support have
none.  b's velocity, density, mass, P/ρ² and sound speed come from the packed record, as for the
fluid terms (float32-rounded with ``record_precision: float32``; the separate image pass of
earlier sessions read the float64 state).

The pair sums of a particle near planar walls are then the sums of the same fluid continued
through them (tests/test_mirror.py: equal to explicit ghost particles to round-off when the image
pressure is p_b); with p_b' = p_b the fluid and its images form a mirror-symmetric SPH system, so
the images exchange energy between kinetic and internal energy only, as fluid pairs do.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .integrate import _bed_facet

#: physics.wall_images
WALL_IMAGE_MODES = ("none", "mirror")
#: physics.wall_image_slip
WALL_IMAGE_SLIPS = ("free", "no_slip")

#: planes closer than this to orthogonal (|n_p·n_q|) take the double (and triple) images of a corner
ORTHOGONAL_TOLERANCE = 1e-6
#: at most this many walls within the support of one pair (a box corner has three, plus the bed)
MAX_PAIR_WALLS = 6
# wall_candidates, pair_walls and pair_images are inlined into forces._interaction_blocks, whose
# Numba cache is keyed on forces.py alone: after editing them, touch forces.py (or clear __pycache__).

#: columns of the per-particle wall frame (:func:`image_frames`): height above the own bed facet
#: H = z − z_b [m], the facet's slopes ∂_x z_b, ∂_y z_b, then the signed distance to every plane [m]
F_HEIGHT, F_SX, F_SY, F_PLANES = 0, 1, 2, 3


@njit(cache=True, inline="always")
def _image_pair(rx, ry, rz, ua, va, wa, ui, vi, wi, uv, vv, wv, h, support2, eta2, grad_scale, visc4,
                use_av, alpha, ca, cb, rho_a, rho_b, pa_term, pb_image_term):
    """Pair terms of fluid a with an image at x_a − r moving at (ui, vi, wi) in the pressure,
    continuity and AV terms and at (uv, vv, wv) in the laminar term (the same for free slip).

    Returns (inside the support?, F_a per unit m_b, v_ai·∇_a W_ai, μ_ai, ∇_a W_ai, the viscous
    factor, the AV term, v_ai)."""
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


@njit(cache=True, inline="always")
def wall_candidates(a, frame, n_planes, has_bed, support, cand):
    """Is any wall within the support of fluid particle a (an image pair needs d_a + d_b < 2h)?
    Also lists in ``cand`` the planes that can take an image of one of a's pairs (0 < d_a < 2h),
    so that the pair loop visits only those.  Returns (near, number of listed planes)."""
    near = False
    n_cand = 0
    for p in range(n_planes):
        d_a = frame[a, F_PLANES + p]
        if d_a < support:
            near = True
            if d_a > 0.0:
                cand[n_cand] = p
                n_cand += 1
    if has_bed and not near:
        sx = frame[a, F_SX]
        sy = frame[a, F_SY]
        near = frame[a, F_HEIGHT] / math.sqrt(1.0 + sx * sx + sy * sy) < support
    return near, n_cand


@njit(cache=True, inline="always")
def pair_walls(a, b, rx, ry, rz, bed_a, frame, cand, n_cand, has_bed, plane_frames, wall, support, support2):
    """The walls across which the pair (a, b), r = x_a − x_b inside the support (b = a, r = 0: a's
    self-image), has an image inside the support, for a with its candidate planes ``cand[:n_cand]``
    (:func:`wall_candidates`) and its bed frame ``bed_a`` = (H, ∂_x z_b, ∂_y z_b) (frame columns,
    held in registers across a's pairs).  Writes them into the scratch rows ``wall[:m]`` as
    (nx, ny, nz, U·n, d_a, d_b) and returns m (0: no image, the common case, decided from the
    frames alone before :func:`pair_images` reads anything of b's state)."""
    # the walls both a and b face within the support: an image across a set of them is inside it
    # only if d_a + d_b < 2h for each (|r'|² = |r_t|² + Σ (d_a + d_b)²)
    m = 0
    for ci in range(n_cand):
        w = cand[ci]
        d_a = frame[a, F_PLANES + w]
        d_b = frame[b, F_PLANES + w]
        if d_b <= 0.0 or d_a + d_b >= support or m == MAX_PAIR_WALLS:
            continue
        wall[m, 0] = plane_frames[w, 0]
        wall[m, 1] = plane_frames[w, 1]
        wall[m, 2] = plane_frames[w, 2]
        wall[m, 3] = plane_frames[w, 4]
        wall[m, 4] = d_a
        wall[m, 5] = d_b
        m += 1
    if has_bed and m < MAX_PAIR_WALLS:
        # the mean of the two particles' bed facets (tangent planes of the height field under a and
        # under b), at the pair's midpoint: the same plane for (a, b) and (b, a), and the bed itself
        # where the bed is planar.  d_a + d_b = N/√len2 with N = H_a + H_b + ½ (s_a − s_b)·r_h, so
        # the cheap exact rejection comes first: the image is outside the support unless 0 < N < 2h √len2
        height_a, sxa, sya = bed_a
        sxb = frame[b, F_SX]
        syb = frame[b, F_SY]
        sx = 0.5 * (sxa + sxb)
        sy = 0.5 * (sya + syb)
        len2 = 1.0 + sx * sx + sy * sy
        n_sum = height_a + frame[b, F_HEIGHT] + 0.5 * ((sxa - sxb) * rx + (sya - syb) * ry)
        if n_sum > 0.0 and n_sum * n_sum < support2 * len2:
            inv_len = 1.0 / math.sqrt(len2)
            nx, ny, nz = -sx * inv_len, -sy * inv_len, inv_len
            sum_d = n_sum * inv_len
            diff_d = nx * rx + ny * ry + nz * rz  # d_a − d_b
            d_a = 0.5 * (sum_d + diff_d)
            d_b = 0.5 * (sum_d - diff_d)
            if d_a > 0.0 and d_b > 0.0 and sum_d < support:
                wall[m, 0] = nx
                wall[m, 1] = ny
                wall[m, 2] = nz
                wall[m, 3] = 0.0
                wall[m, 4] = d_a
                wall[m, 5] = d_b
                m += 1
    return m


@njit(cache=True, inline="always")
def pair_images(a, b, rx, ry, rz, state_a, state_b, m, wall, ortho, constants, write_b, acceleration, density_rate):
    """The image terms of the pair (a, b), r = x_a − x_b inside the support (b = a, r = 0: a's
    self-image), across the m walls :func:`pair_walls` wrote into ``wall``.

    ``state_a``, ``state_b``: (u, v, w, ρ, m, P/ρ², c) of a and b; ``constants``: (h, 2h, 4h², η²,
    the kernel gradient's scale, 4ν0, AV on?, α, 2 ρ0 g_i, no slip?) (tuples: a call of more than
    30 arguments is not inlined by Numba).  Returns a's increments (dv/dt, dρ/dt, the largest μ);
    with ``write_b`` (a half list, b ≠ a) adds b's terms with a's image to ``acceleration`` and
    ``density_rate`` (b's |μ| is the same as a's, in the returned maximum already).  ``ortho``:
    scratch of which of the walls are orthogonal."""
    ua, va, wa, rho_a, m_a, pa, ca = state_a
    ub, vb, wb, rho_b, m_b, pb, cb = state_b
    h, support, support2, eta2, grad_scale, visc4, use_av, alpha, hydro, no_slip = constants
    dim = acceleration.shape[1]
    zi = dim - 1
    ax = ay = az = 0.0
    drho = 0.0
    mu_max = 0.0
    if m == 0:
        return ax, ay, az, drho, mu_max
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
        # from b's image to a: x_a − (x_b − 2 Σ d_b n) = r + 2 Σ d_b n
        rix, riy, riz, ui, vi, wi = rx, ry, rz, ub, vb, wb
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
                rix += s2 * nx
                riy += s2 * ny
                riz += s2 * nz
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
            rix, riy, riz, ua, va, wa, ui, vi, wi, uvb, vvb, wvb, h, support2, eta2, grad_scale, visc4,
            use_av, alpha, ca, cb, rho_a, rho_b, pa, pb_image)
        if not inside:
            continue
        ax += m_b * fx
        ay += m_b * fy
        az += m_b * fz
        drho += m_b * vdg
        if mu > mu_max:
            mu_max = mu
        if write_b:
            # b with a's image: the reflection L of a's terms (L = the product of the set's
            # reflections I − 2 n nᵀ), with a's image pressure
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
    return ax, ay, az, drho, mu_max


@njit(cache=True, parallel=True)
def _particle_frames(pos, plane_frames, bed_heights, bed_origin_x, bed_origin_y, bed_spacing, out):
    """Per particle (columns F_*): height above the bed facet under it and the facet's slopes
    (when there is a bed height field; else 0), then the signed distance to every plane (n·x − c)."""
    dim = pos.shape[1]
    n_planes = plane_frames.shape[0]
    has_bed = bed_heights.shape[0] > 1
    for a in prange(pos.shape[0]):
        xa = pos[a, 0]
        ya = pos[a, 1] if dim == 3 else 0.0
        za = pos[a, dim - 1]
        height = sx = sy = 0.0
        if has_bed:
            zb, sx, sy = _bed_facet(xa, ya, bed_heights, bed_origin_x, bed_origin_y, bed_spacing)
            height = za - zb
        out[a, F_HEIGHT] = height
        out[a, F_SX] = sx
        out[a, F_SY] = sy
        for p in range(n_planes):
            out[a, F_PLANES + p] = (xa * plane_frames[p, 0] + ya * plane_frames[p, 1] + za * plane_frames[p, 2]
                                    - plane_frames[p, 3])


def image_frames(pos, planes, plane_normal_speed, bed_heights, bed_origin_x, bed_origin_y, bed_spacing,
                 work=None):
    """The wall data the image terms of forces.interactions read: (frame, plane_frames, has_bed).

    ``planes``: wall planes (point, unit normal into the fluid); ``plane_normal_speed[p]``: U·n of
    plane p (the piston; 0 for fixed walls); the bed height field takes images when it has more
    than one row.  plane_frames holds each plane once as (n_x, n_y, n_z, c = n·x_0, U·n), n·x = c
    on the wall (2D: n_y = 0); frame is :func:`_particle_frames`' (n, 3 + n_planes) table, written
    into ``work`` when its shape fits (the caller keeps it for the next evaluation)."""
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
    shape = (pos.shape[0], F_PLANES + planes.shape[0])
    frame = work if work is not None and work.shape == shape else np.empty(shape)
    _particle_frames(np.ascontiguousarray(pos), plane_frames, bed_heights, float(bed_origin_x),
                     float(bed_origin_y), float(bed_spacing), frame)
    return frame, plane_frames, bool(bed_heights.shape[0] > 1)
