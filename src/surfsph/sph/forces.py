"""Particle interactions: SPS strain, momentum and continuity, boundary forces, Shepard filter.

methods.md §3-6 (Monaghan 1994; Dalrymple & Rogers 2006; Monaghan & Kajtar 2009; Fourtakas et
al. 2019).  Every neighbour kernel runs over blocks of particles (neighbours.symmetric_blocks),
the blocks of one colour in parallel, the particles of a block in order.  With a full Verlet list
each particle gathers its sums; with a half list (pair symmetry, b > a) each pair is evaluated
once and added to both particles, and the block colouring keeps concurrent writes apart.  Either
way every sum runs in a fixed order that depends on the list only: results are independent of the
thread count and bitwise reproducible.  Vector components are explicit scalars (x, y, z) with y ≡ 0 in 2D,
where positions are (x, z); the last column of every array is vertical.

The SPS stress is computed in a pass before the forces (GPUSPH form, methods.md §5), from the
same state the forces see.
"""

from __future__ import annotations

import math

import numpy as np
from numba import get_num_threads, njit, prange

from .integrate import _bed_facet  # (correction.py and shifting.py import it from here too)
from .integrate import _max_keeping_nan, max_row_norm_squared
from .kernels import wendland, wendland_gradient_factor, wendland_shape
from .mirror import F_HEIGHT, F_PLANES, F_SX, F_SY, MAX_PAIR_WALLS, pair_images, pair_walls, wall_candidates
from .neighbours import BOUNDARY_RUN_COST, PAIR_COLOURS, block_costs, deal_blocks, deal_pair_blocks, run_first, run_length

# indices into the 6-component symmetric tensor storage (n, 6)
XX, XY, XZ, YY, YZ, ZZ = 0, 1, 2, 3, 4, 5

#: entries of an eddy-viscosity array that holds only maxima (:func:`_finish_sps_rows`): the SPS
#: pre-pass's ν_t is read only by the time step's viscous limit, as its maximum
EDDY_VISCOSITY_SLICES = 64

#: fast-math flags of the pair loops (no "nnan" / "ninf": a NaN still reaches the failure checks)
_FAST_MATH = {"contract", "arcp", "nsz", "reassoc"}


@njit(cache=True, inline="always")
def _components(arr, i, dim):
    """(x, y, z) of row i of an (n, d) array; y = 0 in 2D."""
    if dim == 3:
        return arr[i, 0], arr[i, 1], arr[i, 2]
    return arr[i, 0], 0.0, arr[i, 1]


@njit(cache=True, inline="always")
def _separation(xa, ya, za, positions, b, dim):
    """r_ab = x_a − x_b (components and |r_ab|²) for row b of an (n, d) position array."""
    xb, yb, zb = _components(positions, b, dim)
    rx = xa - xb
    ry = ya - yb
    rz = za - zb
    return rx, ry, rz, rx * rx + ry * ry + rz * rz


@njit(cache=True, parallel=True)
def equation_of_state(density, reference_density, stiffness_b, gamma, pressure):
    """Tait pressure P = B[(ρ/ρ0)^γ − 1] for every particle (methods.md §2)."""
    for i in prange(density.size):
        pressure[i] = stiffness_b * ((density[i] / reference_density) ** gamma - 1.0)


@njit(cache=True, inline="always")
def _finish_sps_stress(stress_over_rho2, col, a, density, dim, cs_delta2, ci_delta2):
    """Turn the strain rate S_ij summed into row a of ``stress_over_rho2`` into τ/ρ² and return ν_t
    (methods.md §5): |S| = (2 S_ij S_ij)^½, ν_t = (Cs Δ)² |S|,
    τ_ij/ρ = 2 ν_t S_ij − (2/3) ν_t S_kk δ_ij − (2/3) C_I Δ² |S|² δ_ij; in 2D the y row is 0."""
    sxx = stress_over_rho2[a, col + XX]
    sxy = stress_over_rho2[a, col + XY]
    sxz = stress_over_rho2[a, col + XZ]
    syy = stress_over_rho2[a, col + YY]
    syz = stress_over_rho2[a, col + YZ]
    szz = stress_over_rho2[a, col + ZZ]
    s2 = sxx * sxx + syy * syy + szz * szz + 2.0 * (sxy * sxy + sxz * sxz + syz * syz)
    smag = math.sqrt(2.0 * s2)
    nu_t = cs_delta2 * smag
    trace = sxx + syy + szz
    iso = (2.0 / 3.0) * nu_t * trace + (2.0 / 3.0) * ci_delta2 * smag * smag
    inv_rho = 1.0 / density
    stress_over_rho2[a, col + XX] = (2.0 * nu_t * sxx - iso) * inv_rho
    stress_over_rho2[a, col + YY] = (2.0 * nu_t * syy - iso) * inv_rho if dim == 3 else 0.0
    stress_over_rho2[a, col + ZZ] = (2.0 * nu_t * szz - iso) * inv_rho
    stress_over_rho2[a, col + XY] = 2.0 * nu_t * sxy * inv_rho
    stress_over_rho2[a, col + XZ] = 2.0 * nu_t * sxz * inv_rho
    stress_over_rho2[a, col + YZ] = 2.0 * nu_t * syz * inv_rho
    return nu_t


@njit(cache=True, inline="always")
def _add_strain(strain, col, i, weight, vx, vy, vz, gx, gy, gz):
    """strain[i] += weight · sym(−v_ab ⊗ ∇_a W_ab): one pair's share of S_ij = ½(∂_j u_i + ∂_i u_j),
    with (∂u_i/∂x_j)_a = −Σ_b V_b (v_a − v_b)_i (∇_a W_ab)_j (weight = V_b for a, V_a for b)."""
    strain[i, col + XX] -= weight * vx * gx
    strain[i, col + YY] -= weight * vy * gy
    strain[i, col + ZZ] -= weight * vz * gz
    strain[i, col + XY] -= 0.5 * weight * (vx * gy + vy * gx)
    strain[i, col + XZ] -= 0.5 * weight * (vx * gz + vz * gx)
    strain[i, col + YZ] -= 0.5 * weight * (vy * gz + vz * gy)


@njit(cache=True, inline="always")
def _add_strain_sum(strain, col, i, sxx, sxy, sxz, syy, syz, szz):
    """strain[i] += (sxx, sxy, sxz, syy, syz, szz): a particle's own gathered sums."""
    strain[i, col + XX] += sxx
    strain[i, col + XY] += sxy
    strain[i, col + XZ] += sxz
    strain[i, col + YY] += syy
    strain[i, col + YZ] += syz
    strain[i, col + ZZ] += szz


@njit(cache=True, inline="always")
def add_moment_pair(moment, support, i, volume, f, w, rx, ry, rz):
    """Add one neighbour's share to particle i's kernel moment M_i −= V F r ⊗ r (∇W = F r) and
    Shepard sum γ_i += V W (the kernel gradient correction's sums, surfsph.sph.correction).
    The same for both particles of a pair: r ⊗ r is even in r."""
    moment[i, XX] -= volume * f * rx * rx
    moment[i, XY] -= volume * f * rx * ry
    moment[i, XZ] -= volume * f * rx * rz
    moment[i, YY] -= volume * f * ry * ry
    moment[i, YZ] -= volume * f * ry * rz
    moment[i, ZZ] -= volume * f * rz * rz
    support[i] += volume * w


@njit(cache=True, parallel=True)
def _begin_pass(acceleration, density_rate, strain, zero_strain):
    """Zero the outputs the pair loops add to (the strain rows only when ``zero_strain``)."""
    n, dim = acceleration.shape
    for a in prange(n):
        for c in range(dim):
            acceleration[a, c] = 0.0
        density_rate[a] = 0.0
        if zero_strain:
            for c in range(6):
                strain[a, c] = 0.0


@njit(cache=True, parallel=True)
def _zero_columns(arr, first, count):
    """arr[:, first:first + count] = 0."""
    for a in prange(arr.shape[0]):
        for c in range(first, first + count):
            arr[a, c] = 0.0


@njit(cache=True, parallel=True)
def _finish_sps_rows(stress_over_rho2, col, densities, dim, cs_delta2, ci_delta2, eddy_viscosity):
    """:func:`_finish_sps_stress` for every particle (τ in columns col … col + 5).

    ``eddy_viscosity`` (m entries) gets the largest ν_t of each of m equal slices of the
    particles: with m = n each particle's own ν_t, with fewer (:data:`EDDY_VISCOSITY_SLICES`) only
    the maxima the time step needs (no array per particle).  A NaN is kept (the failure checks
    name it)."""
    n = stress_over_rho2.shape[0]
    m = eddy_viscosity.size
    for sl in prange(m):
        largest = 0.0
        for a in range(sl * n // m, (sl + 1) * n // m):
            nu_t = _finish_sps_stress(stress_over_rho2, col, a, densities[a], dim, cs_delta2, ci_delta2)
            largest = _max_keeping_nan(largest, nu_t)
        eddy_viscosity[sl] = largest


def _by_colour(block_kernel, args):
    """Run ``block_kernel(colour, n_colours, n_threads, *args)`` for the blocks of colour 0, then 1, ...
    (neighbours.PAIR_COLOURS of them; :func:`neighbours.symmetric_blocks`).

    Inside a kernel each thread takes one part, the blocks of a colour dealt by their estimated cost
    (:func:`neighbours.deal_blocks`: listed pairs, particles and boundary runs; longest first, each
    to the part with the least work).  With a half list a block holds the reach of the blocks
    before it, about one slab of cells over the colours but one, so a small scene has few blocks
    a colour: the 50k dam break six (two colours), whose round-robin dealing (part p: blocks p,
    p + P, ...) left the busier thread 13–16 % above an even split.  Numba's own split of a prange is contiguous
    and ignored ``set_parallel_chunksize`` here: on the 0.04 m scene its halves held 70 % and 30 %
    of the pair work (2 threads: ×1.3 instead of ×2)."""
    n_threads = get_num_threads()  # read here: a jitted get_num_threads() defeats Numba's cache
    # the colour count goes in as an argument, not a global: Numba's cache of a kernel here would
    # keep an old value of neighbours.PAIR_COLOURS (it tracks this file's changes, not that one's)
    for colour in range(PAIR_COLOURS):
        block_kernel(colour, PAIR_COLOURS, n_threads, *args)


@njit(cache=True, inline="always")
def _strain_pairs(a, positions, velocities, densities, masses, nbr_start, nbr_index, dim, h, normalisation,
                  strain, strain_column, symmetric, with_moment, moment, support):
    """Particle a's strain-rate sums over its listed pairs (formula in :func:`sps_stress`); with
    ``symmetric`` b's share is added to row b of ``strain``.  The flags are constants in the
    callers (:func:`_strain_blocks`, :func:`_strain_moment_blocks`), so each inlined copy has only
    its own branches, and it is compiled with its caller's floating-point flags.

    Without ``with_moment`` there is no branch on the distance: a pair of the list's skin (r ≥ 2h)
    gets t = 1 − q/2 clamped to 0, so F = 0 and its terms are exact zeros, and
    F = −(5 α_d/h²) t³ comes from constants (the force pass's form, :func:`_fluid_pairs`) instead
    of a division per pair.  With ``with_moment`` the pairs beyond 2h are skipped and F and W come
    from :mod:`kernels` pair by pair, as :func:`surfsph.sph.correction.sum_moments` evaluates
    them, so that the moment and Shepard sums are that function's to the bit."""
    support2 = 4.0 * h * h
    inv_h = 1.0 / h
    grad_scale = -5.0 * normalisation / (h * h)  # kernels.wendland_gradient_factor at r = 0
    xa, ya, za = _components(positions, a, dim)
    ua, va, wa = _components(velocities, a, dim)
    vol_a = masses[a] / densities[a]
    sxx = syy = szz = sxy = sxz = syz = 0.0
    for k in range(nbr_start[a], nbr_start[a + 1]):
        b = nbr_index[k]
        rx, ry, rz, r2 = _separation(xa, ya, za, positions, b, dim)
        if with_moment:
            if r2 >= support2:
                continue
            f = wendland_gradient_factor(math.sqrt(r2), h, normalisation)
        else:
            t = max(1.0 - 0.5 * math.sqrt(r2) * inv_h, 0.0)
            f = grad_scale * t * t * t
        ub, vb, wb = _components(velocities, b, dim)
        vx = ua - ub
        vy = va - vb
        vz = wa - wb
        gx = f * rx
        gy = f * ry
        gz = f * rz
        vol_b = masses[b] / densities[b]
        sxx -= vol_b * vx * gx
        syy -= vol_b * vy * gy
        szz -= vol_b * vz * gz
        sxy -= 0.5 * vol_b * (vx * gy + vy * gx)
        sxz -= 0.5 * vol_b * (vx * gz + vz * gx)
        syz -= 0.5 * vol_b * (vy * gz + vz * gy)
        if with_moment:
            w = wendland(math.sqrt(r2), h, normalisation)
            add_moment_pair(moment, support, a, vol_b, f, w, rx, ry, rz)
            if symmetric:
                add_moment_pair(moment, support, b, vol_a, f, w, rx, ry, rz)
        if symmetric:
            _add_strain(strain, strain_column, b, vol_a, vx, vy, vz, gx, gy, gz)
    _add_strain_sum(strain, strain_column, a, sxx, sxy, sxz, syy, syz, szz)


@njit(cache=True, parallel=True, fastmath=_FAST_MATH)
def _strain_blocks(colour, n_colours, n_threads, positions, velocities, densities, masses, nbr_start, nbr_index,
                   block_start, symmetric, smoothing_length, normalisation, strain, strain_column):
    """Strain-rate sums of :func:`sps_stress` for the blocks of one colour (:func:`_strain_pairs`
    without the moments, fast-math)."""
    dim = positions.shape[1]
    h = smoothing_length
    no_moment, no_support = np.zeros((0, 6)), np.zeros(0)
    order, part_start = deal_pair_blocks(block_start, nbr_start, colour, n_colours, n_threads)
    n_parts = part_start.size - 1
    for part in prange(n_parts):  # one part per thread, blocks dealt by cost (see _by_colour)
        for q in range(part_start[part], part_start[part + 1]):
            blk = order[q]
            for a in range(block_start[blk], block_start[blk + 1]):
                if symmetric:
                    _strain_pairs(a, positions, velocities, densities, masses, nbr_start, nbr_index, dim, h,
                                  normalisation, strain, strain_column, True, False, no_moment, no_support)
                else:
                    _strain_pairs(a, positions, velocities, densities, masses, nbr_start, nbr_index, dim, h,
                                  normalisation, strain, strain_column, False, False, no_moment, no_support)


@njit(cache=True, parallel=True)
def _strain_moment_blocks(colour, n_colours, n_threads, positions, velocities, densities, masses, nbr_start,
                          nbr_index, block_start, symmetric, smoothing_length, normalisation, strain, strain_column,
                          moment, support):
    """:func:`_strain_blocks` with the gradient correction's moment and Shepard sums of the same
    pairs (:func:`_strain_pairs` with ``with_moment``, without fast-math: the sums of
    :func:`surfsph.sph.correction.sum_moments` to the bit)."""
    dim = positions.shape[1]
    h = smoothing_length
    order, part_start = deal_pair_blocks(block_start, nbr_start, colour, n_colours, n_threads)
    n_parts = part_start.size - 1
    for part in prange(n_parts):  # one part per thread, blocks dealt by cost (see _by_colour)
        for q in range(part_start[part], part_start[part + 1]):
            blk = order[q]
            for a in range(block_start[blk], block_start[blk + 1]):
                if symmetric:
                    _strain_pairs(a, positions, velocities, densities, masses, nbr_start, nbr_index, dim, h,
                                  normalisation, strain, strain_column, True, True, moment, support)
                else:
                    _strain_pairs(a, positions, velocities, densities, masses, nbr_start, nbr_index, dim, h,
                                  normalisation, strain, strain_column, False, True, moment, support)


def sps_stress(positions, velocities, densities, masses, nbr_start, nbr_index, block_start, symmetric,
               smoothing_length, normalisation, smagorinsky_constant, isotropic_constant, filter_width,
               stress_over_rho2, eddy_viscosity, moment=None, support=None, stress_column=0):
    """Sub-particle-scale stress τ/ρ² per particle (Dalrymple & Rogers 2006, as coded in GPUSPH).

    (∂u_i/∂x_j)_a = −Σ_b V_b (v_a − v_b)_i (∇_a W_ab)_j,  S_ij = ½(∂_j u_i + ∂_i u_j),
    |S| = (2 S_ij S_ij)^½,  ν_t = (Cs Δ)² |S|,
    τ_ij/ρ = 2 ν_t S_ij − (2/3) ν_t S_kk δ_ij − (2/3) C_I Δ² |S|² δ_ij      (methods.md §5).
    Writes (τ/ρ)/ρ (xx xy xz yy yz zz) into columns ``stress_column`` … + 5 of ``stress_over_rho2``
    (an (n, 6) array, or the solver's float64 record with ``stress_column`` = R_TAU: a C-contiguous
    array either way) and ``eddy_viscosity``: ν_t per particle (n entries) or the largest ν_t of
    each slice of the particles (fewer entries, :func:`_finish_sps_rows`).
    ``symmetric``: the list is a half list (b > a) and each pair is added to both particles
    (−V_a v_ab ⊗ ∇_a W_ab to b), block colour by block colour (:func:`neighbours.symmetric_blocks`);
    otherwise a full list, gathered.
    With ``moment`` (n, 6) and ``support`` (n) the same pair loop also adds the fluid sums of the
    kernel gradient correction (:func:`surfsph.sph.correction.sum_moments`; one neighbour pass fewer).

    Without ``moment`` the pair loop is the lean one of :func:`_strain_pairs` (no branch on the
    distance, the kernel factor from constants, compiled with the force pass's fast-math flags):
    the same sums to round-off (≈ 1e-15 of the largest τ) and ×1.42–1.50 faster on the 3D dam
    breaks and the 0.04 m scene (docs/validation.md §8.18); with ``moment`` the pairs are evaluated as
    :func:`surfsph.sph.correction.sum_moments` does, which gives its sums to the bit.
    """
    _zero_columns(stress_over_rho2, stress_column, 6)
    args = (positions, velocities, densities, masses, nbr_start, nbr_index, block_start, symmetric,
            smoothing_length, normalisation, stress_over_rho2, stress_column)
    if moment is None:
        _by_colour(_strain_blocks, args)
    else:
        _by_colour(_strain_moment_blocks, (*args, moment, support))
    _finish_sps_rows(stress_over_rho2, stress_column, densities, positions.shape[1],
                     (smagorinsky_constant * filter_width) ** 2, isotropic_constant * filter_width * filter_width,
                     eddy_viscosity)


# columns of the packed per-particle record (see pack_state)
R_X, R_Y, R_Z, R_U, R_V, R_W, R_M, R_RHO, R_P, R_C = 0, 1, 2, 3, 4, 5, 6, 7, 8, 9
R_TAU = 10          # τ/ρ² xx xy xz yy yz zz in columns 10..15 (only when SPS is on)
RECORD_WIDTH = 16   # with SPS: 16 doubles = two 64-byte cache lines per particle
RECORD_WIDTH_NO_SPS = 10
CELL_COLUMNS = 3    # single-precision record: the cell's integer coordinates (ix, iy, iz) follow


def record_layout(use_sps: bool, single_precision: bool) -> tuple[int, int, type]:
    """(width, cell column or −1, dtype) of the record :func:`pack_state` fills.

    Double precision: absolute positions, 80 B (no SPS) or 128 B per particle.  Single precision
    (issue 7, GPUSPH's storage): positions relative to the corner of the particle's cell, the
    cell's integer coordinates in three more columns (exact in float32 below 2^24 cells), every
    other column rounded to float32: 52 B or 76 B per particle.  Rounding of the cell-relative
    position ≤ L·2^-24 for a cell of side L (4e-9 m for L = 0.06 m), against |x|·2^-24 for an
    absolute float32 position (1.4e-6 m at 24 m from the origin).
    """
    width = RECORD_WIDTH if use_sps else RECORD_WIDTH_NO_SPS
    if single_precision:
        return width + CELL_COLUMNS, width, np.float32
    return width, -1, np.float64


@njit(cache=True, parallel=True)
def pack_state(positions, velocities, densities, masses, stress_over_rho2, reference_density,
               reference_sound_speed, stiffness_b, gamma, copy_stress, cell_column, cell_origin, cell_size,
               record):
    """Everything a neighbour reads of particle b, in one row: x y z u v w m ρ P/ρ² c [τ/ρ²(6) with SPS].

    ``copy_stress``: copy ``stress_over_rho2`` into the τ columns (off when the SPS pre-pass wrote
    them in place, or without SPS).

    P = B[(ρ/ρ0)^γ − 1] and c = c0 (ρ/ρ0)^((γ−1)/2) (methods.md §2) are evaluated once per particle
    here instead of once per pair, and the gather in :func:`interactions` touches one contiguous
    row per neighbour instead of six arrays.  2D positions (x, z) go to columns x, z (y = 0).
    With ``cell_column`` ≥ 0 (the single-precision record of :func:`record_layout`) x y z hold
    x − (origin + i L) for the cell i = ⌊(x − origin)/L⌋ of side L = ``cell_size``, and columns
    ``cell_column`` .. +2 hold i (as exact floats); the record's dtype sets the storage precision.
    """
    n, dim = positions.shape
    half_gm1 = 0.5 * (gamma - 1.0)
    ox = cell_origin[0]
    oy = cell_origin[1] if dim == 3 else 0.0
    oz = cell_origin[dim - 1]
    for a in prange(n):
        xa, ya, za = _components(positions, a, dim)
        ua, va, wa = _components(velocities, a, dim)
        rho = densities[a]
        ratio = rho / reference_density
        p = stiffness_b * (ratio ** gamma - 1.0)
        if cell_column >= 0:
            ix = math.floor((xa - ox) / cell_size)
            iy = math.floor((ya - oy) / cell_size) if dim == 3 else 0.0
            iz = math.floor((za - oz) / cell_size)
            xa -= ox + ix * cell_size
            ya -= oy + iy * cell_size if dim == 3 else 0.0
            za -= oz + iz * cell_size
            record[a, cell_column] = ix
            record[a, cell_column + 1] = iy
            record[a, cell_column + 2] = iz
        record[a, R_X] = xa
        record[a, R_Y] = ya
        record[a, R_Z] = za
        record[a, R_U] = ua
        record[a, R_V] = va
        record[a, R_W] = wa
        record[a, R_M] = masses[a]
        record[a, R_RHO] = rho
        record[a, R_P] = p / (rho * rho)
        record[a, R_C] = reference_sound_speed * ratio ** half_gm1
        if copy_stress:
            for k in range(6):
                record[a, R_TAU + k] = stress_over_rho2[a, k]


def wall_force_profile(dim: int, smoothing_length_m: float, boundary_spacing_m: float,
                       stiffening_distance_m: float, min_distance_m: float, n_samples: int = 4096,
                       guard_distance_m: float = 0.0):
    """Pre-integrated Monaghan–Kajtar wall: G(d) = Σ_k (d/r_k²) Φ(r_k/h) per unit K/β, averaged along the wall.

    A plane lattice of boundary particles at spacing d_b replaced by its mean along the wall (the
    lateral average of a lattice sum is the integral divided by the cell area; Monaghan & Kajtar
    2009 built the force so that this sum is normal to the wall):

      3D: G(d) = (2π/d_b²) d ∫_d^{2h} Φ(r/h)/r dr          (r² = d² + ρ², polar coordinates in the wall)
      2D: G(d) = (2/d_b) ∫_0^{arccos(d/2h)} Φ(d/(h cos θ)) dθ   (s = d tan θ along the wall line)

    In 3D G vanishes at the wall (G ~ d ln(1/d)) and peaks at d ≈ 0.33 dx only 1.1 × above its value
    at the rest distance dx/2, so the particle form can hold little more than the load it is balanced
    for.  Below ``stiffening_distance_m`` (d_s > 0) the profile is continued as G(d_s) d_s/max(d, d_min),
    growing like the field of the particle right under a fluid particle; d_s = 0 keeps the plain average.
    With a guard range d_g > 0 the force acts only closer to the wall than d_g and starts from zero
    there: G_g(d) = G(d) − G(d_g) for d < d_g, 0 beyond (continuous, still growing towards the wall).
    It is meant for walls whose pressure comes from elsewhere (mirror images): with d_g below the
    rest distance dx/2 still water feels no wall force, and a particle driven at the wall still
    meets the stiffened profile.  Returns (table of G at d = i·Δ for i = 0..n_samples, Δ) in 1/m.
    """
    h = smoothing_length_m
    db = boundary_spacing_m
    support = 2.0 * h
    step = support / n_samples
    d = np.arange(n_samples + 1) * step
    nodes, weights = np.polynomial.legendre.leggauss(64)

    def phi(q):
        a = np.clip(1.0 - 0.5 * q, 0.0, None)
        return a**4 * (1.0 + 2.0 * q)

    g = np.zeros_like(d)
    inner = (d > 0.0) & (d < support)
    di = d[inner]
    if dim == 3:
        # ∫_d^{2h} Φ(r/h)/r dr = ∫ Φ(e^u/h) du over u ∈ [ln d, ln 2h]
        lo, hi = np.log(di), math.log(support)
        u = 0.5 * (hi - lo)[:, None] * nodes[None, :] + 0.5 * (hi + lo)[:, None]
        integral = 0.5 * (hi - lo) * (phi(np.exp(u) / h) @ weights)
        g[inner] = 2.0 * math.pi / db**2 * di * integral
    else:
        top = np.arccos(di / support)
        theta = 0.5 * top[:, None] * (nodes[None, :] + 1.0)
        integral = 0.5 * top * (phi(di[:, None] / (h * np.cos(theta))) @ weights)
        g[inner] = 2.0 / db * integral
        g[d == 0.0] = math.pi / db  # limit d → 0: (2/d_b)(π/2)Φ(0)
    if stiffening_distance_m > 0.0:
        g_s = float(np.interp(stiffening_distance_m, d, g))
        near = d < stiffening_distance_m
        g[near] = np.maximum(g[near], g_s * stiffening_distance_m / np.maximum(d[near], min_distance_m))
    if guard_distance_m > 0.0:
        g_g = float(np.interp(guard_distance_m, d, g))
        g = np.where(d < guard_distance_m, g - g_g, 0.0)
    return np.ascontiguousarray(g), float(step)


def wall_potential_profile(force_table, step):
    """Π(d) = ∫_d^{2h} G(s) ds of :func:`wall_force_profile`'s table (trapezoidal rule on its
    samples; Π(2h) = 0), the potential per unit K/β of the pre-integrated wall: G = −dΠ/dd.
    Used by ``boundary_force_depth = wall`` (:func:`_wall_push_at_depth`)."""
    g = np.asarray(force_table, dtype=np.float64)
    segments = 0.5 * (g[1:] + g[:-1]) * step
    pot = np.zeros_like(g)
    pot[:-1] = np.cumsum(segments[::-1])[::-1]
    return np.ascontiguousarray(pot)


@njit(cache=True, inline="always")
def _wall_profile(distance, table, step):
    """Linear interpolation of :func:`wall_force_profile`'s table; d < 0 (behind the wall) uses G(0)."""
    if distance <= 0.0:
        return table[0]
    f = distance / step
    i = int(f)
    if i >= table.size - 1:
        return 0.0
    t = f - i
    return table[i] * (1.0 - t) + table[i + 1] * t


@njit(cache=True, inline="always")
def _boundary_force(xa, ya, za, bpos, k, dim, h, coefficient):
    """Monaghan & Kajtar (2009) repulsive force per unit mass on fluid a from boundary particle k.

    f_ak = (K/β) (r_ak / r_ak²) Φ(r_ak/h) · 2 m_k/(m_a + m_k), with m_k = m_a so the mass factor is 1
    (seed eq. 3; methods.md §4).  ``coefficient`` = K/β.  Without a branch on the distance (the
    list's boundary particles beyond 2h, a quarter of them, come in no predictable order):
    :func:`kernels.wendland_shape` is branch-free and 0 from q = 2 on, and r = 0 divides by 1
    instead of 0 (r_ak is then 0, so the force is 0 as before).
    """
    xk, yk, zk = _components(bpos, k, dim)
    rx = xa - xk
    ry = ya - yk
    rz = za - zk
    r2 = rx * rx + ry * ry + rz * rz
    s = coefficient * wendland_shape(math.sqrt(r2) / h) / (r2 if r2 > 0.0 else 1.0)
    return s * rx, s * ry, s * rz


@njit(cache=True, inline="always")
def _add_boundary_runs(ax, ay, az, xa, ya, za, bpos, start, runs, a, dim, h, coefficient, at_wall,
                       boundary_scale, still_water_level, depth_floor):
    """(ax, ay, az) + Σ_k f_ak over the boundary particles of a's runs (a run-encoded list,
    :mod:`neighbours`), f_ak from :func:`_boundary_force`, added one particle at a time in list
    order.  K/β = ``coefficient``, or with ``at_wall`` each particle's own
    boundary_scale · max(SWL − z_k, depth_floor) (forces.interactions' ``boundary_depth_at_wall``).
    An empty list (:func:`neighbours.empty_list`, no start per particle) adds nothing."""
    if runs.size == 0:
        return ax, ay, az
    zi = dim - 1
    for k in range(start[a], start[a + 1]):
        first = run_first(runs[k])
        for j in range(first, first + run_length(runs[k])):
            c = coefficient
            if at_wall:
                c = boundary_scale * max(still_water_level - bpos[j, zi], depth_floor)
            fx, fy, fz = _boundary_force(xa, ya, za, bpos, j, dim, h, c)
            ax += fx
            ay += fy
            az += fz
    return ax, ay, az


@njit(cache=True, inline="always")
def _plane_distance(xa, ya, za, planes, p, dim):
    """Distance of (xa, ya, za) from plane p (point, unit normal into the fluid) and the normal."""
    if dim == 3:
        nx, ny, nz = planes[p, 3], planes[p, 4], planes[p, 5]
        return (xa - planes[p, 0]) * nx + (ya - planes[p, 1]) * ny + (za - planes[p, 2]) * nz, nx, ny, nz
    nx, nz = planes[p, 2], planes[p, 3]
    return (xa - planes[p, 0]) * nx + (za - planes[p, 1]) * nz, nx, 0.0, nz


@njit(cache=True, inline="always")
def _analytic_walls(xa, ya, za, dim, planes, bed_heights, bed_origin_x, bed_origin_y, bed_spacing,
                    wall_table, wall_step, support, coefficient):
    """Σ over walls of (K/β) G(d) n: planes (point, unit normal into the fluid) and the bed height field.

    For the bed z_b(x, y) (bilinear on its grid) the normal is n = (−∂_x z_b, −∂_y z_b, 1)/L and the
    distance d = (z − z_b)/L with L = (1 + |∇z_b|²)^½ (exact for a planar facet).
    """
    fx = 0.0
    fy = 0.0
    fz = 0.0
    for p in range(planes.shape[0]):
        d, nx, ny, nz = _plane_distance(xa, ya, za, planes, p, dim)
        if d >= support:
            continue
        s = coefficient * _wall_profile(d, wall_table, wall_step)
        fx += s * nx
        fy += s * ny
        fz += s * nz
    if bed_heights.shape[0] > 1:
        zb, sx, sy = _bed_facet(xa, ya, bed_heights, bed_origin_x, bed_origin_y, bed_spacing)
        inv_len = 1.0 / math.sqrt(1.0 + sx * sx + sy * sy)
        d = (za - zb) * inv_len
        if d < support:
            s = coefficient * _wall_profile(d, wall_table, wall_step) * inv_len
            fx -= s * sx
            fy -= s * sy
            fz += s
    return fx, fy, fz


@njit(cache=True, inline="always")
def _wall_push_at_depth(d, nx, ny, nz, dim, wall_table, potential_table, wall_step, boundary_scale,
                        still_water_level, depth_floor, za):
    """Force per unit mass of one analytic wall (distance d, unit normal n into the fluid) for
    ``boundary_force_depth = wall``.

    The continuum of boundary particles whose strengths K_k/β = s · max(SWL − z_k, floor)
    (s = k_MK g/β) follow their own depth is the gradient of U = (K(z_f)/β) Π(d), Π(d) = ∫_d^{2h} G,
    with z_f = z_a − d n_z the foot of a on the wall (exact while K is linear in z over the support):
    F = −∇U = (K(z_f)/β) G(d) n + s Π(d) (e_z − n_z n) where SWL − z_f > floor (no tangential part
    where the floor holds K constant)."""
    depth = still_water_level - (za - max(d, 0.0) * nz)
    g = boundary_scale * max(depth, depth_floor) * _wall_profile(d, wall_table, wall_step)
    fx = g * nx
    fy = g * ny
    fz = g * nz
    if depth > depth_floor:
        t = boundary_scale * _wall_profile(d, potential_table, wall_step)
        fx -= t * nz * nx
        if dim == 3:
            fy -= t * nz * ny
        fz += t * (1.0 - nz * nz)
    return fx, fy, fz


@njit(cache=True, inline="always")
def _analytic_walls_at_depth(xa, ya, za, dim, planes, bed_heights, bed_origin_x, bed_origin_y, bed_spacing,
                             wall_table, potential_table, wall_step, support, boundary_scale, still_water_level,
                             depth_floor):
    """:func:`_analytic_walls` with K from the wall's own depth (:func:`_wall_push_at_depth`), a
    potential force."""
    fx = 0.0
    fy = 0.0
    fz = 0.0
    for p in range(planes.shape[0]):
        d, nx, ny, nz = _plane_distance(xa, ya, za, planes, p, dim)
        if d >= support:
            continue
        gx, gy, gz = _wall_push_at_depth(d, nx, ny, nz, dim, wall_table, potential_table, wall_step,
                                         boundary_scale, still_water_level, depth_floor, za)
        fx += gx
        fy += gy
        fz += gz
    if bed_heights.shape[0] > 1:
        zb, sx, sy = _bed_facet(xa, ya, bed_heights, bed_origin_x, bed_origin_y, bed_spacing)
        inv_len = 1.0 / math.sqrt(1.0 + sx * sx + sy * sy)
        d = (za - zb) * inv_len
        if d < support:
            gx, gy, gz = _wall_push_at_depth(d, -sx * inv_len, -sy * inv_len, inv_len, dim, wall_table,
                                             potential_table, wall_step, boundary_scale, still_water_level,
                                             depth_floor, za)
            fx += gx
            fy += gy
            fz += gz
    return fx, fy, fz


@njit(cache=True, inline="always", fastmath=_FAST_MATH)
def _fluid_pairs(a, lists, state_a, constants, outputs, dim, symmetric, use_sps, gather_grad, use_av, use_delta,
                 cell_relative, masked):
    """The fluid pair terms of particle a in :func:`_interaction_blocks` (formulas in :func:`interactions`).

    Returns a's sums (dv/dt, dρ/dt, the largest μ, and the strain-rate sums with ``gather_grad``);
    with ``symmetric`` also adds b's terms.  The switches after ``outputs`` are arguments so that
    the caller can pass constants: inlined with constants, the compiler drops the branches they rule
    out (the lean copies of the loop); the other arguments come in tuples, because Python passes a
    call of more than 30 arguments as ``*args``, which Numba does not inline.  ``masked`` (a
    constant) gives the list's pairs beyond 2h a zero weight instead of skipping them, and adds the
    artificial viscosity by a select: the same sums without a data-dependent branch."""
    record, nbr_start, nbr_index, cell_column, cell_size = lists
    (xa, ya, za, cxa, cya, cza, ua, va, wa, m_a, rho_a, pa_term, c_a, txx, txy, txz, tyy, tyz, tzz,
     vol_a) = state_a
    (h, support2, eta2, inv_h, grad_scale, visc4, artificial_viscosity_alpha, delta_factor, hydro_factor,
     reference_density, inv_gamma) = constants
    acceleration, density_rate, strain_out = outputs
    zi = dim - 1
    ax = ay = az = 0.0
    drho = 0.0
    mu_max = 0.0
    sxx = syy = szz = sxy = sxz = syz = 0.0
    for k in range(nbr_start[a], nbr_start[a + 1]):
        b = nbr_index[k]
        rx = xa - float(record[b, R_X])
        ry = ya - float(record[b, R_Y])
        rz = za - float(record[b, R_Z])
        if cell_relative:  # r_ab = (i_a − i_b) L + (s_a − s_b), both offsets exact in float64
            rx += (cxa - float(record[b, cell_column])) * cell_size
            ry += (cya - float(record[b, cell_column + 1])) * cell_size
            rz += (cza - float(record[b, cell_column + 2])) * cell_size
        r2 = rx * rx + ry * ry + rz * rz
        inside = r2 < support2
        if not masked and not inside:
            continue
        q = math.sqrt(r2) * inv_h
        # masked: a pair in the skin (r ≥ 2h) gets t = 0, so every term below is an exact zero and the
        # loop has no branch on the distance (a quarter of a Verlet list's pairs are in the skin, in
        # an order no predictor follows once the particles leave the lattice).  Used by the AV copy
        # only: the 50k AV dam break's pass x1.15 faster on a jittered state (x0.98 on the lattice);
        # the SPS copy, with more work per pair, gains nothing (x1.01 / x0.98 on the 0.04 m scene)
        t = max(1.0 - 0.5 * q, 0.0) if masked else 1.0 - 0.5 * q
        f = grad_scale * t * t * t  # (1/r) dW/dr of Wendland C2 (kernels.wendland_gradient_factor)
        gx = f * rx
        gy = f * ry
        gz = f * rz
        vx = ua - float(record[b, R_U])
        vy = va - float(record[b, R_V])
        vz = wa - float(record[b, R_W])
        m_b = float(record[b, R_M])
        rho_b = float(record[b, R_RHO])
        v_dot_grad = vx * gx + vy * gy + vz * gz
        inv_r2e = 1.0 / (r2 + eta2)
        inv_rho_sum = 1.0 / (rho_a + rho_b)
        p_term = pa_term + float(record[b, R_P])
        r_dot_grad = rx * gx + ry * gy + rz * gz
        visc = visc4 * r_dot_grad * inv_rho_sum * inv_r2e
        v_dot_r = vx * rx + vy * ry + vz * rz
        mu = abs(h * v_dot_r * inv_r2e) if inside else 0.0
        if mu > mu_max:
            mu_max = mu
        if use_av and masked:  # the same term as a select: approaching and receding pairs alternate unpredictably
            av = artificial_viscosity_alpha * (c_a + float(record[b, R_C])) * mu * inv_rho_sum
            p_term += av if v_dot_r < 0.0 else 0.0
        elif use_av and v_dot_r < 0.0:
            # Π_ab = −α c̄ μ_ab / ρ̄ = α c̄ |μ_ab| / ρ̄, c̄ = (c_a + c_b)/2, ρ̄ = (ρ_a + ρ_b)/2 (μ_ab < 0)
            p_term += artificial_viscosity_alpha * (c_a + float(record[b, R_C])) * mu * inv_rho_sum
        fx = visc * vx - p_term * gx
        fy = visc * vy - p_term * gy
        fz = visc * vz - p_term * gz
        if use_sps:
            pxx = txx + float(record[b, R_TAU + XX])
            pxy = txy + float(record[b, R_TAU + XY])
            pxz = txz + float(record[b, R_TAU + XZ])
            pyy = tyy + float(record[b, R_TAU + YY])
            pyz = tyz + float(record[b, R_TAU + YZ])
            pzz = tzz + float(record[b, R_TAU + ZZ])
            fx += pxx * gx + pxy * gy + pxz * gz
            fy += pxy * gx + pyy * gy + pyz * gz
            fz += pxz * gx + pyz * gy + pzz * gz
        ax += m_b * fx
        ay += m_b * fy
        az += m_b * fz
        drho += m_b * v_dot_grad
        if use_delta:
            rho_h = reference_density * ((1.0 + hydro_factor * rz) ** inv_gamma - 1.0)
            # r_ba·∇_a W_ab = −r_dot_grad
            drho -= delta_factor * (m_b / rho_b) * (rho_b - rho_a - rho_h) * r_dot_grad * inv_r2e
        if gather_grad:
            vol_b = m_b / rho_b
            sxx -= vol_b * vx * gx
            syy -= vol_b * vy * gy
            szz -= vol_b * vz * gz
            sxy -= 0.5 * vol_b * (vx * gy + vy * gx)
            sxz -= 0.5 * vol_b * (vx * gz + vz * gx)
            syz -= 0.5 * vol_b * (vy * gz + vz * gy)
        if symmetric:
            acceleration[b, 0] -= m_a * fx
            if dim == 3:
                acceleration[b, 1] -= m_a * fy
            acceleration[b, zi] -= m_a * fz
            db = m_a * v_dot_grad
            if use_delta:
                rho_h_ba = reference_density * ((1.0 - hydro_factor * rz) ** inv_gamma - 1.0)
                db -= delta_factor * vol_a * (rho_a - rho_b - rho_h_ba) * r_dot_grad * inv_r2e
            density_rate[b] += db
            if gather_grad:
                _add_strain(strain_out, 0, b, vol_a, vx, vy, vz, gx, gy, gz)
    return ax, ay, az, drho, mu_max, sxx, syy, szz, sxy, sxz, syz


@njit(cache=True, parallel=True, fastmath=_FAST_MATH)
def _interaction_blocks(colour, n_colours, n_threads, record, dim, nbr_start, nbr_index, block_start, symmetric,
                        fixed_boundary_positions, fixed_start, fixed_runs,
                        moving_boundary_positions, moving_start, moving_runs,
                        planes, bed_heights, bed_origin_x, bed_origin_y, bed_spacing, wall_table, wall_step,
                        smoothing_length, normalisation, reference_density, reference_sound_speed, gamma,
                        stiffness_b, laminar_viscosity, use_sps, sps_lagged, artificial_viscosity_alpha,
                        delta_sph_coefficient, gravity, boundary_scale, boundary_uniform_depth,
                        still_water_level, boundary_depth_floor, boundary_depth_at_wall, wall_potential_table,
                        cell_column, cell_origin, cell_size, images, image_frame, image_planes, image_has_bed,
                        image_hydro, image_no_slip, acceleration, density_rate, max_mu, strain_out):
    """The pair sums of :func:`interactions` for the blocks of one colour.

    Every record value is read into a float64 (``float(...)``): a single-precision record is
    storage only, the arithmetic stays double."""
    h = smoothing_length
    support2 = 4.0 * h * h
    eta2 = 0.01 * h * h
    delta_factor = 2.0 * delta_sph_coefficient * h * reference_sound_speed
    inv_gamma = 1.0 / gamma
    grad_scale = -5.0 * normalisation / (h * h)
    inv_h = 1.0 / h
    visc4 = 4.0 * laminar_viscosity
    use_av = artificial_viscosity_alpha > 0.0
    use_delta = delta_factor > 0.0
    gather_grad = use_sps and sps_lagged
    hydro_factor = reference_density * gravity / stiffness_b
    zi = dim - 1
    cell_relative = cell_column >= 0
    ox = cell_origin[0]
    oy = cell_origin[1] if dim == 3 else 0.0
    oz = cell_origin[dim - 1]
    # blocks dealt by their fluid pairs and boundary runs (neighbours.deal_blocks)
    order, part_start = deal_blocks(block_costs(block_start, nbr_start, fixed_start, moving_start, BOUNDARY_RUN_COST),
                                    colour, n_colours, n_threads)
    n_parts = part_start.size - 1
    support = 2.0 * h
    n_image_planes = image_planes.shape[0]
    image_constants = (h, support, support2, eta2, grad_scale, visc4, use_av, artificial_viscosity_alpha,
                       image_hydro, image_no_slip)
    pair_lists = (record, nbr_start, nbr_index, cell_column, cell_size)
    pair_constants = (h, support2, eta2, inv_h, grad_scale, visc4, artificial_viscosity_alpha, delta_factor,
                      hydro_factor, reference_density, inv_gamma)
    pair_outputs = (acceleration, density_rate, strain_out)
    # the study's set (half list, SPS, no AV, no δ-SPH, float64 record) in 3D and in 2D runs a copy
    # of the fluid pair loop with those switches constant, which the compiler strips from it; so does
    # the artificial-viscosity set without SPS (DualSPHysics' defaults, issue 3's benchmark) in 3D;
    # any other set runs the general copy (issue 7; benchmarks/bench_revisions.py, README "Cost")
    lean = symmetric and use_sps and not use_av and not use_delta and not cell_relative
    lean_av = symmetric and not use_sps and use_av and not use_delta and not cell_relative
    for part in prange(n_parts):  # one part per thread, blocks dealt by cost (see _by_colour)
        part_mu = 0.0  # the largest μ of the part's pairs (max_mu[part], see interactions)
        # the mirror images' scratch: a pair's walls, which of them are orthogonal, a's candidate planes
        wall = np.empty((MAX_PAIR_WALLS, 6))
        ortho = np.empty((MAX_PAIR_WALLS, MAX_PAIR_WALLS), dtype=np.bool_)
        cand = np.empty(max(n_image_planes, 1), dtype=np.int64)
        for q in range(part_start[part], part_start[part + 1]):
            blk = order[q]
            for a in range(block_start[blk], block_start[blk + 1]):
                xa = float(record[a, R_X])
                ya = float(record[a, R_Y])
                za = float(record[a, R_Z])
                cxa = cya = cza = 0.0
                if cell_relative:
                    cxa = float(record[a, cell_column])
                    cya = float(record[a, cell_column + 1])
                    cza = float(record[a, cell_column + 2])
                ua = float(record[a, R_U])
                va = float(record[a, R_V])
                wa = float(record[a, R_W])
                m_a = float(record[a, R_M])
                rho_a = float(record[a, R_RHO])
                pa_term = float(record[a, R_P])
                c_a = float(record[a, R_C])
                txx = txy = txz = tyy = tyz = tzz = 0.0
                if use_sps:  # the record has no τ columns without SPS
                    txx = float(record[a, R_TAU + XX])
                    txy = float(record[a, R_TAU + XY])
                    txz = float(record[a, R_TAU + XZ])
                    tyy = float(record[a, R_TAU + YY])
                    tyz = float(record[a, R_TAU + YZ])
                    tzz = float(record[a, R_TAU + ZZ])
                vol_a = m_a / rho_a
                ax = 0.0
                ay = 0.0
                az = 0.0
                drho = 0.0
                mu_max = 0.0
                near = False
                n_cand = 0
                if images:
                    near, n_cand = wall_candidates(a, image_frame, n_image_planes, image_has_bed, support, cand)
                    if near:  # a's self-image (r = 0; b = a)
                        state_img_a = (ua, va, wa, rho_a, m_a, pa_term, c_a)
                        bed_a = (image_frame[a, F_HEIGHT], image_frame[a, F_SX], image_frame[a, F_SY])
                        m = pair_walls(a, a, 0.0, 0.0, 0.0, bed_a, image_frame, cand, n_cand, image_has_bed,
                                       image_planes, wall, support, support2)
                        iax, iay, iaz, idr, imu = pair_images(a, a, 0.0, 0.0, 0.0, state_img_a, state_img_a, m, wall,
                                                              ortho, image_constants, False, acceleration,
                                                              density_rate)
                        ax += iax
                        ay += iay
                        az += iaz
                        drho += idr
                        mu_max = max(mu_max, imu)
                # the fluid pairs first, then (near a wall) the images of the same neighbours: the
                # fluid loop stays free of the image code, which takes registers even where it is idle
                state_a = (xa, ya, za, cxa, cya, cza, ua, va, wa, m_a, rho_a, pa_term, c_a, txx, txy, txz, tyy, tyz,
                           tzz, vol_a)
                if lean and dim == 3 and gather_grad:
                    sums = _fluid_pairs(a, pair_lists, state_a, pair_constants, pair_outputs,
                                        3, True, True, True, False, False, False, False)
                elif lean and dim == 3:
                    sums = _fluid_pairs(a, pair_lists, state_a, pair_constants, pair_outputs,
                                        3, True, True, False, False, False, False, False)
                elif lean and dim == 2:
                    sums = _fluid_pairs(a, pair_lists, state_a, pair_constants, pair_outputs,
                                        2, True, True, gather_grad, False, False, False, False)
                elif lean_av and dim == 3:
                    sums = _fluid_pairs(a, pair_lists, state_a, pair_constants, pair_outputs,
                                        3, True, False, False, True, False, False, True)
                else:
                    sums = _fluid_pairs(a, pair_lists, state_a, pair_constants, pair_outputs,
                                        dim, symmetric, use_sps, gather_grad, use_av, use_delta, cell_relative,
                                        False)
                fax, fay, faz, fdrho, fmu, sxx, syy, szz, sxy, sxz, syz = sums
                ax += fax
                ay += fay
                az += faz
                drho += fdrho
                mu_max = max(mu_max, fmu)
                if near:  # the images of a's neighbours across the walls a and b both face (mirror.pair_images)
                    for k in range(nbr_start[a], nbr_start[a + 1]):
                        b = nbr_index[k]
                        rx = xa - float(record[b, R_X])
                        ry = ya - float(record[b, R_Y])
                        rz = za - float(record[b, R_Z])
                        if cell_relative:
                            rx += (cxa - float(record[b, cell_column])) * cell_size
                            ry += (cya - float(record[b, cell_column + 1])) * cell_size
                            rz += (cza - float(record[b, cell_column + 2])) * cell_size
                        if rx * rx + ry * ry + rz * rz >= support2:
                            continue
                        m = pair_walls(a, b, rx, ry, rz, bed_a, image_frame, cand, n_cand, image_has_bed,
                                       image_planes, wall, support, support2)
                        if m == 0:  # most pairs: no image inside the support; b's state is not read
                            continue
                        state_b = (float(record[b, R_U]), float(record[b, R_V]), float(record[b, R_W]),
                                   float(record[b, R_RHO]), float(record[b, R_M]), float(record[b, R_P]),
                                   float(record[b, R_C]))
                        iax, iay, iaz, idr, imu = pair_images(a, b, rx, ry, rz, state_img_a, state_b, m, wall, ortho,
                                                              image_constants, symmetric, acceleration, density_rate)
                        ax += iax
                        ay += iay
                        az += iaz
                        drho += idr
                        mu_max = max(mu_max, imu)
                if cell_relative:  # the walls need the absolute position
                    xa += ox + cxa * cell_size
                    ya += oy + cya * cell_size
                    za += oz + cza * cell_size
                # K from each boundary particle's own depth with boundary_depth_at_wall (a potential
                # force, forces.interactions), else one K/β for all of a's
                k_over_beta = 0.0
                if not boundary_depth_at_wall:
                    if boundary_uniform_depth > 0.0:
                        k_over_beta = boundary_scale * boundary_uniform_depth
                    else:
                        k_over_beta = boundary_scale * max(still_water_level - za, boundary_depth_floor)
                ax, ay, az = _add_boundary_runs(ax, ay, az, xa, ya, za, fixed_boundary_positions, fixed_start,
                                                fixed_runs, a, dim, h, k_over_beta, boundary_depth_at_wall,
                                                boundary_scale, still_water_level, boundary_depth_floor)
                ax, ay, az = _add_boundary_runs(ax, ay, az, xa, ya, za, moving_boundary_positions, moving_start,
                                                moving_runs, a, dim, h, k_over_beta, boundary_depth_at_wall,
                                                boundary_scale, still_water_level, boundary_depth_floor)
                if wall_table.size > 1:
                    if boundary_depth_at_wall:
                        fx, fy, fz = _analytic_walls_at_depth(xa, ya, za, dim, planes, bed_heights, bed_origin_x,
                                                              bed_origin_y, bed_spacing, wall_table,
                                                              wall_potential_table, wall_step, 2.0 * h,
                                                              boundary_scale, still_water_level,
                                                              boundary_depth_floor)
                    else:
                        fx, fy, fz = _analytic_walls(xa, ya, za, dim, planes, bed_heights, bed_origin_x,
                                                     bed_origin_y, bed_spacing, wall_table, wall_step, 2.0 * h,
                                                     k_over_beta)
                    ax += fx
                    ay += fy
                    az += fz
                az -= gravity
                acceleration[a, 0] += ax
                if dim == 3:
                    acceleration[a, 1] += ay
                acceleration[a, zi] += az
                density_rate[a] += drho
                part_mu = max(part_mu, mu_max)
                if gather_grad:
                    _add_strain_sum(strain_out, 0, a, sxx, sxy, sxz, syy, syz, szz)
        # parts of one call have their own entries, and the colours' calls run one after another
        if part_mu > max_mu[part]:
            max_mu[part] = part_mu


_NO_IMAGE_FRAME = np.zeros((1, F_PLANES))
_NO_IMAGE_PLANES = np.zeros((0, 5))


def _image_args(images, reference_density):
    """The kernel's image arguments (images?, frame, plane_frames, has_bed, 2 ρ0 g_i, no_slip)."""
    if images is None:
        return False, _NO_IMAGE_FRAME, _NO_IMAGE_PLANES, False, 0.0, False
    frame, plane_frames, has_bed, image_gravity, no_slip = images
    return (True, frame, plane_frames, bool(has_bed), 2.0 * float(reference_density) * float(image_gravity),
            bool(no_slip))


def interactions(record, dim, nbr_start, nbr_index, block_start, symmetric,
                 fixed_boundary_positions, fixed_start, fixed_runs,
                 moving_boundary_positions, moving_start, moving_runs,
                 planes, bed_heights, bed_origin_x, bed_origin_y, bed_spacing, wall_table, wall_step,
                 smoothing_length, normalisation, reference_density, reference_sound_speed, gamma,
                 stiffness_b, laminar_viscosity, use_sps, sps_lagged, smagorinsky_constant,
                 isotropic_constant, filter_width, artificial_viscosity_alpha,
                 delta_sph_coefficient, gravity, boundary_scale, boundary_uniform_depth,
                 still_water_level, boundary_depth_floor,
                 acceleration, density_rate, max_mu, stress_over_rho2_out, eddy_viscosity_out,
                 cell_column=-1, cell_origin=None, cell_size=1.0, boundary_depth_at_wall=False,
                 wall_potential_table=None, images=None):
    """Momentum and continuity for every fluid particle (methods.md §3-4), one pass over the pairs.

    dρ_a/dt = Σ_b m_b v_ab·∇_a W_ab  [+ δ-SPH: 2δ h c0 Σ_b V_b (ρ_b − ρ_a − ρ^H_ab)(r_ba·∇_a W_ab)/(r² + η²)]
    dv_a/dt = Σ_b m_b F_ab + Σ_k f_ak + Σ_walls (K/β) G(d) n + g, with
    F_ab = −(P_a/ρ_a² + P_b/ρ_b² [+ Monaghan Π_ab when α > 0]) ∇_a W_ab
           + 4ν0 (r_ab·∇_a W_ab) v_ab / ((ρ_a + ρ_b)(r² + η²)) + (τ_a/ρ_a² + τ_b/ρ_b²)·∇_a W_ab,
    η² = 0.01 h².  F_ab = −F_ba and v_ab·∇_a W_ab = v_ba·∇_b W_ba, so with ``symmetric`` (a half
    list, b > a) each pair is evaluated once and added to both: dv_b/dt −= m_a F_ab,
    dρ_b/dt += m_a v_ab·∇_a W_ab (Newton's third law; the δ-SPH term of b uses ρ^H_ba).  Blocks of
    one colour (:func:`neighbours.symmetric_blocks`) run in parallel and never write the same
    particle, and every block runs its particles in a fixed order, so the sums are the same for
    any thread count.  Without ``symmetric`` the list is full and each particle gathers.
    ``record`` is :func:`pack_state`'s table.  Boundary force scale K/β = boundary_scale · D with
    boundary_scale = k_MK g/β and D the scene's depth (``boundary_uniform_depth`` > 0: the seed's
    k = gD) or, when it is 0, the fluid particle's own still-water depth max(SWL − z_a, floor)
    (``local``: the force stays normal to a wall, but it is not a potential force: K(z_a) G(d)
    has a curl, so a closed path along a side wall gains work), or with ``boundary_depth_at_wall``
    the boundary particle's, max(SWL − z_k, floor) (``wall``: a sum of central forces of fixed
    strength, so a potential force, at the price of a tangential component along vertical walls;
    analytic walls add it from ``wall_potential_table``, see :func:`_analytic_walls_at_depth`).
    Walls act either as particles (the fixed and moving lists, run-encoded: ``fixed_runs[k]`` holds
    the boundary particles run_first … run_first + run_length − 1, :mod:`neighbours`) or
    analytically (``planes`` and the bed height field with the pre-integrated profile
    ``wall_table``; empty arrays switch them off).
    ρ^H_ab = ρ0[(1 + ρ0 g z_ab / B)^(1/γ) − 1] (Fourtakas et al. 2019 hydrostatic correction).
    With ``sps_lagged`` the same pass also sums the strain rate S_ij = ½(∂_j u_i + ∂_i u_j) from
    (∂u_i/∂x_j)_a = −Σ_b V_b (v_a − v_b)_i (∇_a W_ab)_j and writes the SPS stress τ/ρ² and ν_t of
    this state (formula of :func:`sps_stress`) for the *next* evaluation (one neighbour pass fewer).
    ``cell_column``, ``cell_origin``, ``cell_size``: the single-precision record's cell-relative
    positions (:func:`pack_state`; −1 = absolute positions).
    ``images``: None, or the mirror images across the walls (mirror.py) as (frame, plane_frames,
    has_bed, image_gravity, no_slip), frame and plane_frames from :func:`mirror.image_frames`: their
    pair terms are summed in the same pair loop (b's row read once for both).
    Also returns ``max_mu``: entry p holds max |μ_ab| = h|v_ab·r_ab|/(r² + η²) over the pairs of the
    blocks thread part p ran (at least get_num_threads() entries; the rest stay 0).  Every pair and
    image pair is listed under one particle a and counted there, so the maximum over the entries
    is the maximum over all pairs, which is all the time step needs (no array per particle).
    """
    cs_delta2 = (smagorinsky_constant * filter_width) ** 2
    ci_delta2 = isotropic_constant * filter_width * filter_width
    gather_grad = use_sps and sps_lagged
    if max_mu.size < get_num_threads():
        raise ValueError(f"max_mu has {max_mu.size} entries; it needs one per thread "
                         f"({get_num_threads()}): allocate numba.config.NUMBA_NUM_THREADS of them")
    max_mu[:] = 0.0
    _begin_pass(acceleration, density_rate, stress_over_rho2_out, gather_grad)
    args = (record, dim, nbr_start, nbr_index, block_start, symmetric,
            fixed_boundary_positions, fixed_start, fixed_runs,
            moving_boundary_positions, moving_start, moving_runs,
            planes, bed_heights, bed_origin_x, bed_origin_y, bed_spacing, wall_table, wall_step,
            smoothing_length, normalisation, reference_density, reference_sound_speed, gamma,
            stiffness_b, laminar_viscosity, use_sps, sps_lagged, artificial_viscosity_alpha,
            delta_sph_coefficient, gravity, boundary_scale, boundary_uniform_depth,
            still_water_level, boundary_depth_floor, bool(boundary_depth_at_wall),
            np.zeros(1) if wall_potential_table is None else wall_potential_table, cell_column,
            np.zeros(dim) if cell_origin is None else np.asarray(cell_origin, dtype=np.float64), float(cell_size),
            *_image_args(images, reference_density), acceleration, density_rate, max_mu, stress_over_rho2_out)
    _by_colour(_interaction_blocks, args)
    if gather_grad:
        _finish_sps_rows(stress_over_rho2_out, 0, record[:, R_RHO], dim, cs_delta2, ci_delta2, eddy_viscosity_out)


@njit(cache=True, parallel=True)
def _shepard_blocks(colour, n_colours, n_threads, positions, densities, masses, nbr_start, nbr_index, block_start, symmetric,
                    smoothing_length, normalisation, numerator, denominator):
    """Pair sums of :func:`shepard_filter` for the blocks of one colour."""
    dim = positions.shape[1]
    h = smoothing_length
    support2 = 4.0 * h * h
    order, part_start = deal_pair_blocks(block_start, nbr_start, colour, n_colours, n_threads)
    n_parts = part_start.size - 1
    for part in prange(n_parts):  # one part per thread, blocks dealt by cost (see _by_colour)
        for q in range(part_start[part], part_start[part + 1]):
            blk = order[q]
            for a in range(block_start[blk], block_start[blk + 1]):
                xa, ya, za = _components(positions, a, dim)
                m_a = masses[a]
                vol_a = m_a / densities[a]
                num = 0.0
                den = 0.0
                for k in range(nbr_start[a], nbr_start[a + 1]):
                    b = nbr_index[k]
                    r2 = _separation(xa, ya, za, positions, b, dim)[3]
                    if r2 >= support2:
                        continue
                    w = wendland(math.sqrt(r2), h, normalisation)
                    num += masses[b] * w
                    den += masses[b] / densities[b] * w
                    if symmetric:
                        numerator[b] += m_a * w
                        denominator[b] += vol_a * w
                numerator[a] += num
                denominator[a] += den


def shepard_filter(positions, densities, masses, nbr_start, nbr_index, block_start, symmetric,
                   smoothing_length, normalisation, out_densities):
    """ρ_a ← Σ_b m_b W_ab / Σ_b (m_b/ρ_b) W_ab over fluid neighbours including a (methods.md §6).

    With ``symmetric`` (half list) each pair adds to both sums, colour by colour as in
    :func:`interactions`."""
    w0 = wendland(0.0, smoothing_length, normalisation)
    numerator = out_densities
    numerator[:] = masses * w0
    denominator = masses / densities * w0
    _by_colour(_shepard_blocks, (positions, densities, masses, nbr_start, nbr_index, block_start, symmetric,
                                 smoothing_length, normalisation, numerator, denominator))
    np.divide(numerator, denominator, out=out_densities)


def max_row_norm(arr) -> float:
    """max_i |arr_i| over the rows (0 for no rows; integrate.max_row_norm_squared)."""
    return math.sqrt(max_row_norm_squared(arr))


def time_step(acceleration, max_mu, densities, eddy_viscosity, smoothing_length, reference_density,
              reference_sound_speed, gamma, laminar_viscosity, cfl_factor, acceleration_max=None):
    """Δt = C · min(√(h/max|f|), h/(c_max + max μ), 0.125 h²/(ν0 + max ν_t)) (methods.md §7).

    ``acceleration_max``: max|f| when the caller has it already (:func:`max_row_norm`)."""
    h = smoothing_length
    fmax = max_row_norm(acceleration) if acceleration_max is None else float(acceleration_max)
    dt_force = math.sqrt(h / fmax) if fmax > 0.0 else math.inf
    rho_max = float(densities.max()) if densities.size else reference_density
    c_max = reference_sound_speed * (rho_max / reference_density) ** (0.5 * (gamma - 1.0))
    mu = float(max_mu.max()) if max_mu.size else 0.0
    dt_courant = h / (c_max + mu)
    nu = laminar_viscosity + (float(eddy_viscosity.max()) if eddy_viscosity.size else 0.0)
    dt_visc = 0.125 * h * h / nu if nu > 0.0 else math.inf
    return cfl_factor * min(dt_force, dt_courant, dt_visc)
