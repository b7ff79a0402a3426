"""Verlet neighbour lists in compressed-row form (methods.md §8).

Lists hold every pair closer than ``radius = 2h + skin`` at the time of the rebuild; force loops
skip pairs beyond 2h.  The solver rebuilds every N steps, and earlier if any particle has moved
more than skin/2 since the last rebuild (two approaching particles then close at most one skin),
so no pair inside 2h is ever missed.

Lists are built in two parallel passes (count, then fill) into ``start`` (n + 1,) and
``index`` (start[n],); neighbours of a are ``index[start[a]:start[a + 1]]``, in cell order.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .cells import cell_coordinates, linear_cell_index


@njit(cache=True, inline="always")
def _distance2(pa, pb, dim):
    dx = pa[0] - pb[0]
    dz = pa[dim - 1] - pb[dim - 1]
    d2 = dx * dx + dz * dz
    if dim == 3:
        dy = pa[1] - pb[1]
        d2 += dy * dy
    return d2


@njit(cache=True)
def _scan_cells(i, point, others, other_cell_start, origin, cell_size, shape, radius2, exclude_self,
                out, write_from):
    """Count (out is None-like: write_from < 0) or write the neighbours of ``point`` among ``others``."""
    dim = others.shape[1]
    cx, cy, cz = cell_coordinates(point, origin, cell_size, shape, dim)
    count = 0
    y_lo = max(cy - 1, 0)
    y_hi = min(cy + 1, shape[1] - 1)
    for ix in range(max(cx - 1, 0), min(cx + 1, shape[0] - 1) + 1):
        for iy in range(y_lo, y_hi + 1):
            base = linear_cell_index(ix, iy, 0, shape)
            z_lo = max(cz - 1, 0)
            z_hi = min(cz + 1, shape[2] - 1)
            # cells (ix, iy, z_lo..z_hi) are contiguous in linear order
            j_begin = other_cell_start[base + z_lo]
            j_end = other_cell_start[base + z_hi + 1]
            for j in range(j_begin, j_end):
                if exclude_self and j == i:
                    continue
                if _distance2(point, others[j], dim) < radius2:
                    if write_from >= 0:
                        out[write_from + count] = j
                    count += 1
    return count


@njit(cache=True, parallel=True)
def build_list(points, others, other_cell_start, origin, cell_size, shape, radius, same_set):
    """Neighbours of each of ``points`` among ``others`` (binned by ``other_cell_start``) within ``radius``.

    ``same_set``: points and others are the same array (self excluded).  Returns (start, index).
    """
    n = points.shape[0]
    radius2 = radius * radius
    counts = np.empty(n, dtype=np.int64)
    dummy = np.empty(0, dtype=np.int32)
    for i in prange(n):
        counts[i] = _scan_cells(i, points[i], others, other_cell_start, origin, cell_size, shape,
                                radius2, same_set, dummy, -1)
    start = np.empty(n + 1, dtype=np.int64)
    start[0] = 0
    for i in range(n):
        start[i + 1] = start[i] + counts[i]
    index = np.empty(start[n], dtype=np.int32)
    for i in prange(n):
        _scan_cells(i, points[i], others, other_cell_start, origin, cell_size, shape, radius2,
                    same_set, index, start[i])
    return start, index


@njit(cache=True, parallel=True)
def max_displacement(positions, reference_positions):
    """max_a |x_a − x_a(rebuild)|, for the early-rebuild guard."""
    n, dim = positions.shape
    out = np.zeros(n)
    for i in prange(n):
        d2 = _distance2(positions[i], reference_positions[i], dim)
        out[i] = d2
    return np.sqrt(out.max()) if n > 0 else 0.0
