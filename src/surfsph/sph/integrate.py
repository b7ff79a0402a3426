"""Time integration kernels (methods.md §7) and the per-step failure checks (methods.md §12).

Predictor-corrector (GPUSPH):
    v* = vⁿ + (Δt/2) fⁿ,  x* = xⁿ + (Δt/2) vⁿ,  ρ* = ρⁿ + (Δt/2) ρ̇ⁿ;   forces at *;
    x^{n+1} = xⁿ + Δt (vⁿ + (Δt/2) f*),  v^{n+1} = vⁿ + Δt f*,  ρ^{n+1} = ρⁿ + Δt ρ̇*.
Verlet (Monaghan 1989, as in DualSPHysics; one force evaluation per step):
    v^{n+1} = v^{n−1} + 2Δt fⁿ,  x^{n+1} = xⁿ + Δt vⁿ + ½Δt² fⁿ,  ρ^{n+1} = ρ^{n−1} + 2Δt ρ̇ⁿ,
    with the first-order step v^{n+1} = vⁿ + Δt fⁿ, ρ^{n+1} = ρⁿ + Δt ρ̇ⁿ every N steps to keep the
    two interleaved solutions together.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange


@njit(cache=True, parallel=True)
def predictor(pos, vel, rho, acc, drho, half_dt, pos_out, vel_out, rho_out):
    """x* = x + (Δt/2) v, v* = v + (Δt/2) f, ρ* = ρ + (Δt/2) ρ̇."""
    n, dim = pos.shape
    for i in prange(n):
        for k in range(dim):
            pos_out[i, k] = pos[i, k] + half_dt * vel[i, k]
            vel_out[i, k] = vel[i, k] + half_dt * acc[i, k]
        rho_out[i] = rho[i] + half_dt * drho[i]


@njit(cache=True, parallel=True)
def corrector(pos, vel, rho, acc_star, drho_star, dt):
    """In place: x += Δt (v + (Δt/2) f*), v += Δt f*, ρ += Δt ρ̇* (GPUSPH predictor-corrector)."""
    n, dim = pos.shape
    half_dt = 0.5 * dt
    for i in prange(n):
        for k in range(dim):
            pos[i, k] += dt * (vel[i, k] + half_dt * acc_star[i, k])
            vel[i, k] += dt * acc_star[i, k]
        rho[i] += dt * drho_star[i]


@njit(cache=True, parallel=True)
def verlet_step(pos, vel, rho, vel_prev, rho_prev, acc, drho, dt, first_order):
    """In place Verlet update; (vel_prev, rho_prev) become the old (vⁿ, ρⁿ)."""
    n, dim = pos.shape
    for i in prange(n):
        for k in range(dim):
            v_old = vel[i, k]
            pos[i, k] += dt * v_old + 0.5 * dt * dt * acc[i, k]
            if first_order:
                vel[i, k] = v_old + dt * acc[i, k]
            else:
                vel[i, k] = vel_prev[i, k] + 2.0 * dt * acc[i, k]
            vel_prev[i, k] = v_old
        r_old = rho[i]
        if first_order:
            rho[i] = r_old + dt * drho[i]
        else:
            rho[i] = rho_prev[i] + 2.0 * dt * drho[i]
        rho_prev[i] = r_old


# failure codes (methods.md §12)
OK = 0
NOT_FINITE = 1
DENSITY_LOW = 2
DENSITY_HIGH = 3
OUTSIDE_DOMAIN = 4
THROUGH_WALL = 5
BELOW_BED = 6
FAILURE_NAMES = {NOT_FINITE: "non-finite position, velocity or density",
                 DENSITY_LOW: "density below its limit", DENSITY_HIGH: "density above its limit",
                 OUTSIDE_DOMAIN: "particle left the domain box", THROUGH_WALL: "particle crossed a wall",
                 BELOW_BED: "particle went through the bed"}


@njit(cache=True, inline="always")
def bed_height(x, y, bed_heights, bed_origin_x, bed_origin_y, bed_spacing):
    """Bilinear interpolation of a bed height field z_b(x, y) sampled on a regular grid (nx, ny)."""
    nx, ny = bed_heights.shape
    fx = (x - bed_origin_x) / bed_spacing
    fy = (y - bed_origin_y) / bed_spacing if ny > 1 else 0.0
    ix = min(max(int(math.floor(fx)), 0), nx - 2)
    tx = min(max(fx - ix, 0.0), 1.0)
    if ny == 1:
        return bed_heights[ix, 0] * (1.0 - tx) + bed_heights[ix + 1, 0] * tx
    iy = min(max(int(math.floor(fy)), 0), ny - 2)
    ty = min(max(fy - iy, 0.0), 1.0)
    return ((bed_heights[ix, iy] * (1.0 - tx) + bed_heights[ix + 1, iy] * tx) * (1.0 - ty)
            + (bed_heights[ix, iy + 1] * (1.0 - tx) + bed_heights[ix + 1, iy + 1] * tx) * ty)


@njit(cache=True, inline="always")
def _bed_facet(xa, ya, bed_heights, bed_origin_x, bed_origin_y, bed_spacing):
    """Bed height z_b and slopes (∂_x z_b, ∂_y z_b) under (xa, ya), bilinear on the bed's grid."""
    nbx, nby = bed_heights.shape
    gx = (xa - bed_origin_x) / bed_spacing
    ix = min(max(int(math.floor(gx)), 0), nbx - 2)
    tx = min(max(gx - ix, 0.0), 1.0)
    if nby > 1:
        gy = (ya - bed_origin_y) / bed_spacing
        iy = min(max(int(math.floor(gy)), 0), nby - 2)
        ty = min(max(gy - iy, 0.0), 1.0)
        z00 = bed_heights[ix, iy]
        z10 = bed_heights[ix + 1, iy]
        z01 = bed_heights[ix, iy + 1]
        z11 = bed_heights[ix + 1, iy + 1]
        zb = (z00 * (1.0 - tx) + z10 * tx) * (1.0 - ty) + (z01 * (1.0 - tx) + z11 * tx) * ty
        sx = ((z10 - z00) * (1.0 - ty) + (z11 - z01) * ty) / bed_spacing
        sy = ((z01 - z00) * (1.0 - tx) + (z11 - z10) * tx) / bed_spacing
    else:
        zb = bed_heights[ix, 0] * (1.0 - tx) + bed_heights[ix + 1, 0] * tx
        sx = (bed_heights[ix + 1, 0] - bed_heights[ix, 0]) / bed_spacing
        sy = 0.0
    return zb, sx, sy


@njit(cache=True, parallel=True)
def check_particles(pos, vel, rho, rho_min, rho_max, box_lower, box_upper, planes, tolerance,
                    bed_heights, bed_origin_x, bed_origin_y, bed_spacing, codes):
    """Per-particle failure code (0 = fine).  ``planes`` rows are (point (d), unit normal into the fluid (d));
    a particle whose signed distance to any plane is below −tolerance has crossed it; likewise for the
    bed height field (skipped when ``bed_heights`` is empty).  Returns the number of bad particles."""
    n, dim = pos.shape
    bad = 0
    use_bed = bed_heights.shape[0] > 1
    for i in prange(n):
        code = 0
        finite = math.isfinite(rho[i])
        for k in range(dim):
            finite = finite and math.isfinite(pos[i, k]) and math.isfinite(vel[i, k])
        if not finite:
            code = NOT_FINITE
        elif rho[i] < rho_min:
            code = DENSITY_LOW
        elif rho[i] > rho_max:
            code = DENSITY_HIGH
        else:
            for k in range(dim):
                if pos[i, k] < box_lower[k] or pos[i, k] > box_upper[k]:
                    code = OUTSIDE_DOMAIN
            if code == 0:
                for p in range(planes.shape[0]):
                    s = 0.0
                    for k in range(dim):
                        s += (pos[i, k] - planes[p, k]) * planes[p, dim + k]
                    if s < -tolerance:
                        code = THROUGH_WALL
            if code == 0 and use_bed:
                y = pos[i, 1] if dim == 3 else 0.0
                zb = bed_height(pos[i, 0], y, bed_heights, bed_origin_x, bed_origin_y, bed_spacing)
                if pos[i, dim - 1] < zb - tolerance:
                    code = BELOW_BED
        codes[i] = code
        if code != 0:
            bad += 1
    return bad


#: slices of the parallel max reductions below: each slice's maximum goes to a 64-entry array, so a
#: call allocates no per-particle temporary (with the solver's fixed 128 KiB mmap threshold every
#: such temporary is fresh pages, faulted in on every call: the four of a step, max |v| twice, max |f|
#: and the displacement since the rebuild, took ≈ 11 ms on one thread on the 0.04 m scene, ≈ 4 ms now)
_REDUCTION_SLICES = 64


@njit(cache=True, inline="always")
def _max_keeping_nan(largest, value):
    """max(largest, value), a NaN sticking once seen (as numpy's max)."""
    return value if (value > largest or math.isnan(value)) else largest


@njit(cache=True, parallel=True)
def _max_row_square(rows, reference_rows, subtract):
    """max_i |rows_i|², or with ``subtract`` max_i |rows_i − reference_rows_i|², over 64 slices."""
    n, dim = rows.shape
    slice_max = np.zeros(_REDUCTION_SLICES)
    for part in prange(_REDUCTION_SLICES):
        largest = 0.0
        for i in range(part * n // _REDUCTION_SLICES, (part + 1) * n // _REDUCTION_SLICES):
            s = 0.0
            if subtract:
                dx = rows[i, 0] - reference_rows[i, 0]
                dz = rows[i, dim - 1] - reference_rows[i, dim - 1]
                s = dx * dx + dz * dz  # x, z, then y: the neighbour scan's order of the sum
                if dim == 3:
                    dy = rows[i, 1] - reference_rows[i, 1]
                    s += dy * dy
            else:
                for k in range(dim):
                    s += rows[i, k] * rows[i, k]
            largest = _max_keeping_nan(largest, s)
        slice_max[part] = largest
    largest = 0.0
    for part in range(_REDUCTION_SLICES):
        largest = _max_keeping_nan(largest, slice_max[part])
    return largest


def max_row_norm_squared(rows) -> float:
    """max_i |rows_i|² over the rows of an (n, d) array (0 for none; NaN if any row has a NaN)."""
    return _max_row_square(rows, rows, False)


def max_row_distance_squared(rows, reference_rows) -> float:
    """max_i |rows_i − reference_rows_i|² (the same reduction; reference_rows of any float dtype)."""
    return _max_row_square(rows, reference_rows, True)


def max_speed(vel) -> float:
    """max_i |v_i| [m/s] (0 for no particles)."""
    return math.sqrt(max_row_norm_squared(vel))
