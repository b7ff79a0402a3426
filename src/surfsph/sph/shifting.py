"""Fickian particle shifting (``physics.shifting``, an issue-3 option against numerical wave damping).

The standard SPH pressure gradient is exact only on a regular particle arrangement; as the
particles disorder, its error grows and acts on the waves as a damping (docs/validation.md §3c').
Shifting moves every particle a little down the gradient of the particle concentration
C = Σ_b V_b W_ab, which keeps the arrangement regular (Lind, Xu, Stansby & Rogers 2012,
J. Comput. Phys. 231, 1499; the diffusion coefficient of Skillen, Lind, Stansby & Rogers 2013,
Comput. Methods Appl. Mech. Engrg. 265, 163, as DualSPHysics uses it):

    δr_a = −A h |v_a| Δt ∇C_a,    ∇C_a = Σ_b V_b ∇_a W_ab,   V_b = m_b/ρ_b,      A = 2.

``fickian``: only positions move (velocity and density are not re-interpolated, as in
DualSPHysics); ``fickian_corrected``: velocity and density are also carried to the shifted
position to first order, δv_a = (δr_a·∇) v_a and δρ_a = δr_a·∇ρ_a with the SPH gradients
∇v_a = Σ_b V_b (v_b − v_a) ⊗ ∇_a W_ab, ∇ρ_a = Σ_b V_b (ρ_b − ρ_a) ∇_a W_ab (the ALE-type
correction of Lind et al. 2012's incompressible scheme).  A fluid at rest (|v| = 0) is not
shifted at all.  Where the kernel support is truncated ∇C is not a measure of disorder:

* free surface: a particle whose divergence of position ∇·r_a = −Σ_b V_b r_ab·∇_a W_ab (= d in the
  bulk, about d/2 at the surface) is below the free-surface threshold is not shifted
  (DualSPHysics' threshold: 1.5 in 2D, 2.75 in 3D);
* walls and bed (analytic planes and the bed height field): the part of the truncated support
  beyond a wall within 2h is added to ∇·r as a continuum of fluid (the trace of the half-space
  moment of correction.wall_complement_profile, so that a particle next to a wall is not taken
  for a free-surface one), and the component of δr along the wall's normal is removed (the
  missing support's ∇C is normal to a plane, so what is left is the tangential disorder).

|δr| is capped at ``max_shift_m`` (a bound the neighbour lists' skin guard can rely on).

Measured on the standing wave (docs/validation.md §3c'''): neither form reduces the numerical
damping (with the wide guarded mirror walls both raise it, 3.3 → 5.2 % per period at dx 0.02),
so the option stays off.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .correction import complement_at
from .forces import _bed_facet, _by_colour, _components, _separation
from .kernels import wendland_gradient_factor
from .neighbours import deal_pair_blocks

#: physics.shifting.mode
SHIFTING_MODES = ("none", "fickian", "fickian_corrected")


@njit(cache=True, inline="always")
def _add_gradients(grad_v, grad_rho, i, weight, du, dr, rx, ry, rz):
    """∇v_i += weight (v_b − v_a) ⊗ r_ab, ∇ρ_i += weight (ρ_b − ρ_a) r_ab (weight = V f, ∇_a W_ab = f r_ab)."""
    for c in range(3):
        grad_v[i, 3 * c] += weight * du[c] * rx
        grad_v[i, 3 * c + 1] += weight * du[c] * ry
        grad_v[i, 3 * c + 2] += weight * du[c] * rz
    grad_rho[i, 0] += weight * dr * rx
    grad_rho[i, 1] += weight * dr * ry
    grad_rho[i, 2] += weight * dr * rz


@njit(cache=True, parallel=True)
def _gradient_blocks(colour, n_colours, n_threads, positions, velocities, densities, masses, nbr_start, nbr_index,
                     block_start, symmetric, smoothing_length, normalisation, with_velocity, grad_c, divergence,
                     grad_v, grad_rho):
    """∇C_a and ∇·r_a (and, with ``with_velocity``, ∇v_a and ∇ρ_a) of the module docstring over
    the fluid pairs of the blocks of one colour."""
    dim = positions.shape[1]
    h = smoothing_length
    support2 = 4.0 * h * h
    order, part_start = deal_pair_blocks(block_start, nbr_start, colour, n_colours, n_threads)
    n_parts = part_start.size - 1
    for part in prange(n_parts):  # one part per thread, blocks dealt by cost (see forces._by_colour)
        for q in range(part_start[part], part_start[part + 1]):
            blk = order[q]
            for a in range(block_start[blk], block_start[blk + 1]):
                xa, ya, za = _components(positions, a, dim)
                ua, va, wa = _components(velocities, a, dim)
                rho_a = densities[a]
                vol_a = masses[a] / densities[a]
                gx = gy = gz = 0.0
                div = 0.0
                for k in range(nbr_start[a], nbr_start[a + 1]):
                    b = nbr_index[k]
                    rx, ry, rz, r2 = _separation(xa, ya, za, positions, b, dim)
                    if r2 >= support2:
                        continue
                    f = wendland_gradient_factor(math.sqrt(r2), h, normalisation)  # ∇_a W_ab = f r_ab
                    vol_b = masses[b] / densities[b]
                    gx += vol_b * f * rx
                    gy += vol_b * f * ry
                    gz += vol_b * f * rz
                    div -= vol_b * f * r2
                    if with_velocity:
                        # (v_b − v_a) ⊗ ∇_a W_ab: the same term for b with V_a (∇_b W_ba = −∇_a W_ab)
                        ub, vb, wb = _components(velocities, b, dim)
                        du = (ub - ua, vb - va, wb - wa)
                        dr = densities[b] - rho_a
                        _add_gradients(grad_v, grad_rho, a, vol_b * f, du, dr, rx, ry, rz)
                        if symmetric:
                            _add_gradients(grad_v, grad_rho, b, vol_a * f, du, dr, rx, ry, rz)
                    if symmetric:  # ∇_b W_ba = −f r_ab, r_ba·∇_b W_ba = f r²
                        grad_c[b, 0] -= vol_a * f * rx
                        grad_c[b, 1] -= vol_a * f * ry
                        grad_c[b, 2] -= vol_a * f * rz
                        divergence[b] -= vol_a * f * r2
                grad_c[a, 0] += gx
                grad_c[a, 1] += gy
                grad_c[a, 2] += gz
                divergence[a] += div


@njit(cache=True, inline="always")
def _complement_trace(d, dim, table, step):
    """∇·r of the half-space beyond a wall at distance d: (d − 1) T(d) + N(d); 0 beyond 2h."""
    _, tan, nor = complement_at(d, table, step)
    return (dim - 1) * tan + nor


@njit(cache=True, inline="always")
def _without_normal(sx, sy, sz, nx, ny, nz):
    dot = sx * nx + sy * ny + sz * nz
    return sx - dot * nx, sy - dot * ny, sz - dot * nz


@njit(cache=True, parallel=True)
def _displacements(positions, velocities, grad_c, divergence, planes, bed_heights, bed_origin_x, bed_origin_y,
                   bed_spacing, table, step, coefficient_h_dt, free_surface_divergence, max_shift, support,
                   out_shift, out_divergence):
    """δr_a of the module docstring into ``out_shift`` and the wall-completed ∇·r_a into
    ``out_divergence``; returns the largest |δr|."""
    n, dim = positions.shape
    use_bed = bed_heights.shape[0] > 1
    largest = np.zeros(n)
    for a in prange(n):
        xa, ya, za = _components(positions, a, dim)
        speed2 = 0.0
        for k in range(dim):
            speed2 += velocities[a, k] * velocities[a, k]
        div = divergence[a]
        scale = -coefficient_h_dt * math.sqrt(speed2)
        sx = scale * grad_c[a, 0]
        sy = scale * grad_c[a, 1] if dim == 3 else 0.0
        sz = scale * grad_c[a, 2]
        for p in range(planes.shape[0]):
            d = 0.0
            for k in range(dim):
                d += (positions[a, k] - planes[p, k]) * planes[p, dim + k]
            if d < support:
                div += _complement_trace(d, dim, table, step)
                if dim == 3:
                    sx, sy, sz = _without_normal(sx, sy, sz, planes[p, 3], planes[p, 4], planes[p, 5])
                else:
                    sx, sy, sz = _without_normal(sx, sy, sz, planes[p, 2], 0.0, planes[p, 3])
        if use_bed:
            zb, bx, by = _bed_facet(xa, ya, bed_heights, bed_origin_x, bed_origin_y, bed_spacing)
            inv_len = 1.0 / math.sqrt(1.0 + bx * bx + by * by)
            d = (za - zb) * inv_len
            if d < support:
                div += _complement_trace(d, dim, table, step)
                sx, sy, sz = _without_normal(sx, sy, sz, -bx * inv_len, -by * inv_len, inv_len)
        out_divergence[a] = div
        if div < free_surface_divergence:
            sx = sy = sz = 0.0
        mag = math.sqrt(sx * sx + sy * sy + sz * sz)
        if mag > max_shift:
            c = max_shift / mag
            sx *= c
            sy *= c
            sz *= c
            mag = max_shift
        out_shift[a, 0] = sx
        if dim == 3:
            out_shift[a, 1] = sy
        out_shift[a, dim - 1] = sz
        largest[a] = mag
    return largest.max() if n else 0.0


def concentration_sums(positions, velocities, densities, masses, nbr_start, nbr_index, block_start, symmetric,
                       smoothing_length, normalisation, with_velocity=False):
    """Fluid sums (∇C (n, 3), ∇·r (n,), ∇v (n, 9) rows ∂v_i/∂x_k at 3i + k, ∇ρ (n, 3)); in 2D the
    in-plane components are x and z (columns 0 and 2).  ∇v and ∇ρ are empty unless ``with_velocity``."""
    n = positions.shape[0]
    grad_c = np.zeros((n, 3))
    divergence = np.zeros(n)
    m = n if with_velocity else 0
    grad_v = np.zeros((m, 9))
    grad_rho = np.zeros((m, 3))
    _by_colour(_gradient_blocks, (positions, velocities, densities, masses, nbr_start, nbr_index, block_start,
                                  bool(symmetric), float(smoothing_length), float(normalisation), bool(with_velocity),
                                  grad_c, divergence, grad_v, grad_rho))
    return grad_c, divergence, grad_v, grad_rho


def shift_displacements(positions, velocities, densities, masses, nbr_start, nbr_index, block_start, symmetric,
                        smoothing_length, normalisation, dt, coefficient, free_surface_divergence, max_shift_m,
                        planes, bed_heights, bed_origin_x, bed_origin_y, bed_spacing, complement_table,
                        complement_step, out_shift, out_divergence, with_velocity=False, out_dv=None, out_drho=None):
    """δr of every fluid particle for a step of Δt = ``dt`` (module docstring) into ``out_shift``
    (n, d), the wall-completed ∇·r into ``out_divergence``; returns max |δr| [m].

    ``planes``: rows (point, unit normal into the fluid); the bed height field counts when it has
    more than one row; ``complement_table``/``complement_step``: correction.wall_complement_profile."""
    grad_c, divergence, grad_v, grad_rho = concentration_sums(
        positions, velocities, densities, masses, nbr_start, nbr_index, block_start, symmetric, smoothing_length,
        normalisation, with_velocity)
    largest = float(_displacements(positions, velocities, grad_c, divergence, planes, bed_heights,
                                float(bed_origin_x), float(bed_origin_y), float(bed_spacing), complement_table,
                                float(complement_step), float(coefficient * smoothing_length * dt),
                                float(free_surface_divergence), float(max_shift_m), 2.0 * float(smoothing_length),
                                out_shift, out_divergence))
    if with_velocity:
        _taylor_increments(out_shift, grad_v, grad_rho, out_dv, out_drho)
    return largest


@njit(cache=True, parallel=True)
def _taylor_increments(shift, grad_v, grad_rho, out_dv, out_drho):
    """δv_a = (δr_a·∇) v_a, δρ_a = δr_a·∇ρ_a (the values at the shifted position, first order)."""
    n, dim = shift.shape
    for a in prange(n):
        sx = shift[a, 0]
        sy = shift[a, 1] if dim == 3 else 0.0
        sz = shift[a, dim - 1]
        for i in range(dim):
            row = i if dim == 3 else 2 * i  # 2D: velocity components x, z are rows 0 and 2
            out_dv[a, i] = grad_v[a, 3 * row] * sx + grad_v[a, 3 * row + 1] * sy + grad_v[a, 3 * row + 2] * sz
        out_drho[a] = grad_rho[a, 0] * sx + grad_rho[a, 1] * sy + grad_rho[a, 2] * sz
