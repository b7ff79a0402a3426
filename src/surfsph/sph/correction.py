"""Kernel gradient correction of the pressure gradient and the continuity equation (issue 3 option).

The standard symmetric SPH pressure gradient (methods.md §3) is not first-order consistent: on
the lattice at h = 1.3 dx its first moment −Σ_b V_b r_ab ⊗ ∇_a W_ab is 0.974 I, not I, and worse
once the particles disorder.  On the standing wave of :mod:`surfsph.standing_wave` this error
costs the mode 16-28 % of its amplitude per period (docs/validation.md §3c'); the same damping
is what Colagrossi et al. (2013, Phys. Rev. E 87, 023302) and Schulze, Zago, Bilotta & Dalrymple
(2025, "Localized kernel gradient correction for SPH simulations of water wave propagation")
report for basic SPH gravity waves.

Correction (Bonet & Lok 1999), written for a radial kernel ∇_a W_ab = F(r) r_ab:

    M_a = −Σ_b V_b r_ab ⊗ ∇_a W_ab          (symmetric; = I for an exact first moment)
    L_a = M_a^{−1}

Three choices make it a usable option (ours; Schulze et al. weight theirs by the kernel support too,
but their exact weighting is not reproduced here):

* **Walls count as fluid.**  Within 2h of a wall or the bed the fluid-only M_a and Shepard sum
  γ_a = Σ_b V_b W_ab (a included; 1 for a full support) are truncated, but there the
  Monaghan–Kajtar force stands in for the missing neighbours' pressure.  The half-space beyond each
  wall plane and the bed is therefore added as a continuum of fluid (:func:`wall_complement_profile`,
  pre-integrated once; ``wall_treatment = complement``).  Without it (``none``) the correction
  amplifies the hydrostatic gradient next to the walls: measured on the standing wave, less
  damping but wall and corner jets at 1.2-1.5 m/s, five times the mode's speed.
* **Blended out at the free surface.**  L̃_a = I + s_a (L_a − I) with s_a = clip((μ_a − μ_0)/(μ_1 − μ_0),
  0, 1), μ_a = the smallest eigenvalue of M_a (``measure = eigenvalue``, the default: it also falls
  where the free surface meets a wall, where γ_a with the wall's share does not) or γ_a
  (``measure = shepard``: less damping on the standing wave, but the slow Biesel flume's contact
  line at the end wall goes unstable at t = 0.16 s).  [μ_0, μ_1] = ``support`` (default [0.5, 0.8],
  the eighth session's choice: less damping than [0.75, 0.95] on the standing wave and the Biesel flume,
  docs/validation.md §3c''; the lattice's top layer has μ = 0.49 and γ = 0.79, so it stays uncorrected,
  the second 0.91 and 1.006, the bulk 0.974 and 1.010).
* **Symmetric pair gradient.**  ∇̃_a W_ab = ½ (L̃_a + L̃_b) ∇_a W_ab = −∇̃_b W_ba, so the corrected
  pair forces stay equal and opposite (momentum conserved) and the same gradient in the continuity
  equation keeps the pair's work balanced.

The solver's pass (:func:`surfsph.sph.forces.interactions`) is not changed: this module adds

    Δ(dv_a/dt) = −Σ_b m_b (P_a/ρ_a² + P_b/ρ_b²) (L̄_ab − I) ∇_a W_ab
    Δ(dρ_a/dt) =  Σ_b m_b v_ab · (L̄_ab − I) ∇_a W_ab,        L̄_ab = ½ (L̃_a + L̃_b),

to its result, in two more neighbour passes (the matrices, then the increments; with SPS on, the
matrices ride on the SPS pre-pass).  2D (x, z) and 3D;
with half lists (pair symmetry) each pair is evaluated once, colour by colour, as in forces.py.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .forces import XX, XY, XZ, YY, YZ, ZZ, _bed_facet, _by_colour, _components, _separation, add_moment_pair
from .integrate import bed_height
from .kernels import wendland, wendland_gradient_factor
from .neighbours import deal_pair_blocks

CORRECTION_MODES = ("none", "kgc")


@njit(cache=True, parallel=True)
def _moment_blocks(colour, n_colours, n_threads, positions, densities, masses, nbr_start, nbr_index, block_start,
                   symmetric, smoothing_length, normalisation, moment, support):
    """Pair sums of M_a (6 components) and γ_a for the blocks of one colour."""
    dim = positions.shape[1]
    h = smoothing_length
    support2 = 4.0 * h * h
    order, part_start = deal_pair_blocks(block_start, nbr_start, colour, n_colours, n_threads)
    n_parts = part_start.size - 1
    for part in prange(n_parts):
        for q in range(part_start[part], part_start[part + 1]):
            blk = order[q]
            for a in range(block_start[blk], block_start[blk + 1]):
                xa, ya, za = _components(positions, a, dim)
                vol_a = masses[a] / densities[a]
                for k in range(nbr_start[a], nbr_start[a + 1]):
                    b = nbr_index[k]
                    rx, ry, rz, r2 = _separation(xa, ya, za, positions, b, dim)
                    if r2 >= support2:
                        continue
                    r = math.sqrt(r2)
                    f = wendland_gradient_factor(r, h, normalisation)
                    w = wendland(r, h, normalisation)
                    add_moment_pair(moment, support, a, masses[b] / densities[b], f, w, rx, ry, rz)
                    if symmetric:
                        add_moment_pair(moment, support, b, vol_a, f, w, rx, ry, rz)


def begin_moments(densities, masses, smoothing_length, normalisation, moment, support):
    """Zero M and start γ with the particle's own term V_a W(0)."""
    moment[:] = 0.0
    support[:] = masses / densities * wendland(0.0, smoothing_length, normalisation)


def sum_moments(positions, densities, masses, nbr_start, nbr_index, block_start, symmetric, smoothing_length,
                normalisation, moment, support):
    """Fluid sums M_a = −Σ_b V_b r_ab ⊗ ∇_a W_ab and γ_a = V_a W(0) + Σ_b V_b W_ab into (moment, support).

    With the SPS pre-pass the same sums come from forces.sps_stress (one pair loop for both)."""
    begin_moments(densities, masses, smoothing_length, normalisation, moment, support)
    _by_colour(_moment_blocks, (positions, densities, masses, nbr_start, nbr_index, block_start, symmetric,
                                smoothing_length, normalisation, moment, support))


def wall_complement_profile(dim: int, smoothing_length_m: float, n_samples: int = 2048):
    """What a plane wall at distance d hides of the kernel support, as a continuum of fluid beyond it.

    With the fluid's own neighbours only, M_a and γ_a of a particle within 2h of a wall are
    truncated; the Monaghan–Kajtar force stands in for the missing neighbours' pressure, so the
    correction must not treat the truncation as an error.  For the half-space beyond the wall
    (unit normal n into the fluid, distance d from particle a), with r = x_a − x', ∇_a W = F(r) r:

      Γ(d) = ∫ W dV,   M_miss(d) = −∫ F(r) r ⊗ r dV = T(d) (I − n n) + N(d) n n.

    2D (polar, ρ > d, the angles beyond the wall: |θ − 3π/2| < π/2 − α, α = arcsin(d/ρ)):
      Γ = ∫ W ρ (π − 2α) dρ,  T = ∫ −F ρ³ [(π − 2α) − sin 2α]/2 dρ,  N = ∫ −F ρ³ [(π − 2α) + sin 2α]/2 dρ;
    3D (μ = cosine to −n from d/ρ to 1):
      Γ = ∫ W ρ² 2π(1 − d/ρ) dρ,  N = ∫ −F ρ⁴ 2π(1 − (d/ρ)³)/3 dρ,
      T = ∫ −F ρ⁴ π[(1 − d/ρ) − (1 − (d/ρ)³)/3] dρ   (each tangential direction).
    At d = 0 (half the support) Γ = 1/2 and T = N = 1/2 (the full-space moments are 1 and I).
    Returns (table (n_samples + 1, 3) of Γ, T, N at d = i·Δ, Δ = 2h/n_samples).
    """
    h = smoothing_length_m
    support = 2.0 * h
    step = support / n_samples
    d = np.arange(n_samples + 1) * step
    nodes, weights = np.polynomial.legendre.leggauss(96)
    norm = (7.0 / (4.0 * math.pi * h * h)) if dim == 2 else (21.0 / (16.0 * math.pi * h ** 3))
    table = np.zeros((n_samples + 1, 3))
    for i, di in enumerate(d[:-1]):
        rho = 0.5 * (support - di) * (nodes + 1.0) + di
        wq = 0.5 * (support - di) * weights
        q = rho / h
        a = 1.0 - 0.5 * q
        w = norm * a ** 4 * (1.0 + 2.0 * q)
        minus_f = 5.0 * norm / (h * h) * a ** 3
        c = di / rho
        if dim == 2:
            alpha = np.arcsin(np.clip(c, 0.0, 1.0))
            arc = math.pi - 2.0 * alpha
            s2 = np.sin(2.0 * alpha)
            table[i, 0] = np.sum(wq * w * rho * arc)
            table[i, 1] = np.sum(wq * minus_f * rho ** 3 * 0.5 * (arc - s2))
            table[i, 2] = np.sum(wq * minus_f * rho ** 3 * 0.5 * (arc + s2))
        else:
            table[i, 0] = np.sum(wq * w * rho ** 2 * 2.0 * math.pi * (1.0 - c))
            table[i, 1] = np.sum(wq * minus_f * rho ** 4 * math.pi * ((1.0 - c) - (1.0 - c ** 3) / 3.0))
            table[i, 2] = np.sum(wq * minus_f * rho ** 4 * 2.0 * math.pi * (1.0 - c ** 3) / 3.0)
    return np.ascontiguousarray(table), float(step)


@njit(cache=True, inline="always")
def complement_at(d, table, step):
    """(Γ, T, N) of :func:`wall_complement_profile` at distance d (clipped at 0), linearly
    interpolated; (0, 0, 0) at and beyond 2h."""
    f = max(d, 0.0) / step
    i = int(f)
    if i >= table.shape[0] - 1:
        return 0.0, 0.0, 0.0
    t = f - i
    return (table[i, 0] * (1.0 - t) + table[i + 1, 0] * t, table[i, 1] * (1.0 - t) + table[i + 1, 1] * t,
            table[i, 2] * (1.0 - t) + table[i + 1, 2] * t)


@njit(cache=True, inline="always")
def _add_complement(moment, support, a, d, nx, ny, nz, table, step):
    """Add Γ(d) and T(d)(I − n n) + N(d) n n of one wall (d clipped at 0; nothing beyond 2h)."""
    gam, tan, nor = complement_at(d, table, step)
    if gam == 0.0 and tan == 0.0 and nor == 0.0:
        return
    dn = nor - tan
    support[a] += gam
    moment[a, XX] += tan + dn * nx * nx
    moment[a, XY] += dn * nx * ny
    moment[a, XZ] += dn * nx * nz
    moment[a, YY] += tan + dn * ny * ny
    moment[a, YZ] += dn * ny * nz
    moment[a, ZZ] += tan + dn * nz * nz


@njit(cache=True, parallel=True)
def _wall_complements(positions, planes, bed_heights, bed_origin_x, bed_origin_y, bed_spacing, table, step,
                      moment, support):
    """:func:`_add_complement` for every particle and every wall plane (point, unit normal into the
    fluid) and the bed height field (normal (−∂_x z_b, −∂_y z_b, 1)/L, d = (z − z_b)/L; skipped
    when the field is (1, 1)).  In 2D the in-plane components are (x, z)."""
    n, dim = positions.shape
    use_bed = bed_heights.shape[0] > 1
    eps = 1e-6 * bed_spacing
    for a in prange(n):
        xa, ya, za = _components(positions, a, dim)
        for p in range(planes.shape[0]):
            d = 0.0
            for k in range(dim):
                d += (positions[a, k] - planes[p, k]) * planes[p, dim + k]
            if dim == 3:
                _add_complement(moment, support, a, d, planes[p, 3], planes[p, 4], planes[p, 5], table, step)
            else:
                _add_complement(moment, support, a, d, planes[p, 2], 0.0, planes[p, 3], table, step)
        if use_bed:
            zb = bed_height(xa, ya, bed_heights, bed_origin_x, bed_origin_y, bed_spacing)
            sx = (bed_height(xa + eps, ya, bed_heights, bed_origin_x, bed_origin_y, bed_spacing)
                  - bed_height(xa - eps, ya, bed_heights, bed_origin_x, bed_origin_y, bed_spacing)) / (2.0 * eps)
            sy = 0.0
            if dim == 3:
                sy = (bed_height(xa, ya + eps, bed_heights, bed_origin_x, bed_origin_y, bed_spacing)
                      - bed_height(xa, ya - eps, bed_heights, bed_origin_x, bed_origin_y, bed_spacing)) / (2.0 * eps)
            inv_len = 1.0 / math.sqrt(1.0 + sx * sx + sy * sy)
            _add_complement(moment, support, a, (za - zb) * inv_len, -sx * inv_len, -sy * inv_len, inv_len,
                            table, step)


@njit(cache=True, inline="always")
def _smallest_eigenvalue(moment, a, dim):
    """Smallest eigenvalue of the symmetric M_a (2D: the (x, z) block; 3D: trigonometric closed form,
    Smith 1961)."""
    mxx = moment[a, XX]
    mxz = moment[a, XZ]
    mzz = moment[a, ZZ]
    if dim == 2:
        half = 0.5 * (mxx - mzz)
        return 0.5 * (mxx + mzz) - math.sqrt(half * half + mxz * mxz)
    mxy = moment[a, XY]
    myy = moment[a, YY]
    myz = moment[a, YZ]
    off = mxy * mxy + mxz * mxz + myz * myz
    q = (mxx + myy + mzz) / 3.0
    if off == 0.0:
        return min(mxx, min(myy, mzz))
    dxx = mxx - q
    dyy = myy - q
    dzz = mzz - q
    p = math.sqrt((dxx * dxx + dyy * dyy + dzz * dzz + 2.0 * off) / 6.0)
    # det((M − qI)/p) / 2, clipped to [−1, 1] against round-off
    bxx, byy, bzz, bxy, bxz, byz = dxx / p, dyy / p, dzz / p, mxy / p, mxz / p, myz / p
    r = 0.5 * (bxx * (byy * bzz - byz * byz) - bxy * (bxy * bzz - byz * bxz) + bxz * (bxy * byz - byy * bxz))
    r = min(max(r, -1.0), 1.0)
    phi = math.acos(r) / 3.0
    return q + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)


@njit(cache=True, parallel=True)
def _weighted_inverse(moment, support, dim, support_low, support_high, use_eigenvalue, out):
    """out[a] = L̃_a − I = s_a (M_a^{−1} − I) (module docstring); 0 where s_a = 0 or M_a is singular."""
    span = support_high - support_low
    for a in prange(moment.shape[0]):
        for c in range(6):
            out[a, c] = 0.0
        measure = _smallest_eigenvalue(moment, a, dim) if use_eigenvalue else support[a]
        s = min((measure - support_low) / span, 1.0)
        if s <= 0.0:
            continue
        if dim == 2:
            mxx = moment[a, XX]
            mxz = moment[a, XZ]
            mzz = moment[a, ZZ]
            det = mxx * mzz - mxz * mxz
            if det <= 0.0:
                continue
            out[a, XX] = s * (mzz / det - 1.0)
            out[a, XZ] = -s * mxz / det
            out[a, ZZ] = s * (mxx / det - 1.0)
        else:
            mxx = moment[a, XX]
            mxy = moment[a, XY]
            mxz = moment[a, XZ]
            myy = moment[a, YY]
            myz = moment[a, YZ]
            mzz = moment[a, ZZ]
            cxx = myy * mzz - myz * myz
            cxy = mxz * myz - mxy * mzz
            cxz = mxy * myz - mxz * myy
            det = mxx * cxx + mxy * cxy + mxz * cxz
            if det <= 0.0:
                continue
            out[a, XX] = s * (cxx / det - 1.0)
            out[a, XY] = s * cxy / det
            out[a, XZ] = s * cxz / det
            out[a, YY] = s * ((mxx * mzz - mxz * mxz) / det - 1.0)
            out[a, YZ] = s * ((mxy * mxz - mxx * myz) / det)
            out[a, ZZ] = s * ((mxx * myy - mxy * mxy) / det - 1.0)


@njit(cache=True, parallel=True)
def _clear_near_walls(positions, planes, bed_heights, bed_origin_x, bed_origin_y, bed_spacing, clearance, out):
    """L̃_a − I = 0 (the standard gradient) for every particle within ``clearance`` of a wall plane or
    the bed (distance along the normal; the bed's from its local tangent plane)."""
    n, dim = positions.shape
    use_bed = bed_heights.shape[0] > 1
    for a in prange(n):
        near = False
        for p in range(planes.shape[0]):
            d = 0.0
            for k in range(dim):
                d += (positions[a, k] - planes[p, k]) * planes[p, dim + k]
            if d < clearance:
                near = True
        if use_bed and not near:
            xa, ya, za = _components(positions, a, dim)
            zb, sx, sy = _bed_facet(xa, ya, bed_heights, bed_origin_x, bed_origin_y, bed_spacing)
            if (za - zb) / math.sqrt(1.0 + sx * sx + sy * sy) < clearance:
                near = True
        if near:
            for c in range(6):
                out[a, c] = 0.0


def finish_matrices(positions, moment, support, support_low, support_high, walls, out, measure="eigenvalue",
                    wall_clearance_m=0.0, clearance_walls=None):
    """L̃_a − I (n, 6: xx xy xz yy yz zz; y terms 0 in 2D) into ``out`` from the fluid sums of
    :func:`sum_moments` (``moment`` and ``support`` gain the walls' complements in place).

    With ``walls`` = (planes, bed_heights, bed_origin_x, bed_origin_y, bed_spacing, table, step),
    each wall's half-space complement (:func:`wall_complement_profile`) is added; then
    L̃_a = I + s_a (M_a^{−1} − I), s_a = clip((μ_a − low)/(high − low), 0, 1) with μ_a the smallest
    eigenvalue of M_a (``measure = "eigenvalue"``) or γ_a (``"shepard"``) (Bonet & Lok 1999;
    module docstring).  ``wall_clearance_m`` > 0: L̃_a = I within that distance of any wall or the
    bed of ``clearance_walls`` (physics.gradient_correction.wall_clearance_ratio).
    """
    if walls is not None:
        _wall_complements(positions, *walls, moment, support)
    _weighted_inverse(moment, support, positions.shape[1], support_low, support_high, measure == "eigenvalue", out)
    if wall_clearance_m > 0.0:
        # ``clearance_walls`` = (planes, bed_heights, bed_origin_x, bed_origin_y, bed_spacing)
        _clear_near_walls(positions, *clearance_walls, float(wall_clearance_m), out)


def correction_matrices(positions, densities, masses, nbr_start, nbr_index, block_start, symmetric,
                        smoothing_length, normalisation, support_low, support_high, walls, out,
                        measure="eigenvalue"):
    """:func:`sum_moments` then :func:`finish_matrices`; returns the Shepard sums γ (walls included)."""
    n = positions.shape[0]
    moment = np.zeros((n, 6))
    support = np.zeros(n)
    sum_moments(positions, densities, masses, nbr_start, nbr_index, block_start, symmetric, smoothing_length,
                normalisation, moment, support)
    finish_matrices(positions, moment, support, support_low, support_high, walls, out, measure)
    return support


@njit(cache=True, inline="always")
def _apply(c, a, b, gx, gy, gz):
    """½ (C_a + C_b) g for the symmetric 3×3 tensors C stored as 6 components (rows a, b)."""
    cxx = 0.5 * (c[a, XX] + c[b, XX])
    cxy = 0.5 * (c[a, XY] + c[b, XY])
    cxz = 0.5 * (c[a, XZ] + c[b, XZ])
    cyy = 0.5 * (c[a, YY] + c[b, YY])
    cyz = 0.5 * (c[a, YZ] + c[b, YZ])
    czz = 0.5 * (c[a, ZZ] + c[b, ZZ])
    return (cxx * gx + cxy * gy + cxz * gz,
            cxy * gx + cyy * gy + cyz * gz,
            cxz * gx + cyz * gy + czz * gz)


@njit(cache=True, parallel=True)
def _increment_blocks(colour, n_colours, n_threads, positions, velocities, densities, masses, pressure_over_rho2,
                      nbr_start, nbr_index, block_start, symmetric, smoothing_length, normalisation,
                      correction, acceleration, density_rate):
    """Pair sums of :func:`add_corrected_increments` for the blocks of one colour."""
    dim = positions.shape[1]
    zi = dim - 1
    h = smoothing_length
    support2 = 4.0 * h * h
    order, part_start = deal_pair_blocks(block_start, nbr_start, colour, n_colours, n_threads)
    n_parts = part_start.size - 1
    for part in prange(n_parts):
        for q in range(part_start[part], part_start[part + 1]):
            blk = order[q]
            for a in range(block_start[blk], block_start[blk + 1]):
                xa, ya, za = _components(positions, a, dim)
                ua, va, wa = _components(velocities, a, dim)
                m_a = masses[a]
                pa = pressure_over_rho2[a]
                ax = ay = az = 0.0
                drho = 0.0
                for k in range(nbr_start[a], nbr_start[a + 1]):
                    b = nbr_index[k]
                    rx, ry, rz, r2 = _separation(xa, ya, za, positions, b, dim)
                    if r2 >= support2:
                        continue
                    f = wendland_gradient_factor(math.sqrt(r2), h, normalisation)
                    # (L̄_ab − I) ∇_a W_ab
                    gx, gy, gz = _apply(correction, a, b, f * rx, f * ry, f * rz)
                    ub, vb, wb = _components(velocities, b, dim)
                    p_term = pa + pressure_over_rho2[b]
                    v_dot_g = (ua - ub) * gx + (va - vb) * gy + (wa - wb) * gz
                    m_b = masses[b]
                    ax -= m_b * p_term * gx
                    ay -= m_b * p_term * gy
                    az -= m_b * p_term * gz
                    drho += m_b * v_dot_g
                    if symmetric:
                        acceleration[b, 0] += m_a * p_term * gx
                        if dim == 3:
                            acceleration[b, 1] += m_a * p_term * gy
                        acceleration[b, zi] += m_a * p_term * gz
                        density_rate[b] += m_a * v_dot_g
                acceleration[a, 0] += ax
                if dim == 3:
                    acceleration[a, 1] += ay
                acceleration[a, zi] += az
                density_rate[a] += drho


def add_corrected_increments(positions, velocities, densities, masses, pressure_over_rho2, nbr_start,
                             nbr_index, block_start, symmetric, smoothing_length, normalisation, correction,
                             acceleration, density_rate):
    """Add the corrected-minus-standard pressure and continuity terms (module docstring).

    ``correction`` is :func:`correction_matrices`' L̃ − I; ``pressure_over_rho2`` = P/ρ² per particle.
    The pair term −m_b (P_a/ρ_a² + P_b/ρ_b²)(L̄_ab − I)∇_a W_ab is antisymmetric in (a, b), so a half
    list adds it to both particles with opposite signs (Newton's third law), as forces.interactions does.
    """
    _by_colour(_increment_blocks, (positions, velocities, densities, masses, pressure_over_rho2, nbr_start,
                                   nbr_index, block_start, symmetric, smoothing_length, normalisation,
                                   correction, acceleration, density_rate))
