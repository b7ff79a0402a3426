"""Uniform cell grid and counting sort by cell (methods.md §8).

The grid always has three cell coordinates (cx, cy, cz); in 2D (positions (x, z)) the middle
one is a single layer (ny = 1), so 2D loops visit 3 × 1 × 3 cells and pay nothing for 3D.

After :func:`counting_sort` and a reorder of the particle arrays, the particles binned in
linear cell ``c`` are the indices ``cell_start[c] .. cell_start[c + 1] - 1``.  The arrays stay
in that order until the next rebuild; because the cell side is at least 2h + skin and the
solver rebuilds before any particle has moved skin/2, every pair closer than 2h is still found
by scanning the 3^d cells around a point's binned cell (fluid neighbours and probes alike).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange


@dataclass(frozen=True)
class CellGrid:
    """A box [origin, origin + shape * cell_size] split into cubic cells.

    origin_m: (d,) lower corner; cell_size_m: side ≥ support radius (2h) + skin;
    shape: (3,) int64 cell counts (nx, ny, nz), ny = 1 in 2D; dim: 2 or 3.
    """

    origin_m: np.ndarray
    cell_size_m: float
    shape: np.ndarray
    dim: int

    @classmethod
    def covering(cls, lower_m, upper_m, min_cell_size_m: float) -> "CellGrid":
        """The grid of cells of side ``min_cell_size_m`` covering the box [lower, upper]."""
        lower = np.asarray(lower_m, dtype=np.float64)
        upper = np.asarray(upper_m, dtype=np.float64)
        dim = lower.size
        counts = [max(1, int(math.ceil((upper[k] - lower[k]) / min_cell_size_m))) for k in range(dim)]
        shape = np.array([counts[0], 1, counts[1]] if dim == 2 else counts, dtype=np.int64)
        return cls(origin_m=lower, cell_size_m=float(min_cell_size_m), shape=shape, dim=dim)

    @property
    def n_cells(self) -> int:
        return int(self.shape[0] * self.shape[1] * self.shape[2])

    @property
    def upper_m(self) -> np.ndarray:
        counts = [self.shape[0], self.shape[2]] if self.dim == 2 else list(self.shape)
        return self.origin_m + self.cell_size_m * np.asarray(counts, dtype=np.float64)


@njit(cache=True, inline="always")
def cell_coordinates(point, origin, cell_size, shape, dim):
    """Cell coordinates (cx, cy, cz) of one point, clamped into the grid."""
    cx = int(math.floor((point[0] - origin[0]) / cell_size))
    if dim == 3:
        cy = int(math.floor((point[1] - origin[1]) / cell_size))
    else:
        cy = 0
    cz = int(math.floor((point[dim - 1] - origin[dim - 1]) / cell_size))
    cx = min(max(cx, 0), shape[0] - 1)
    cy = min(max(cy, 0), shape[1] - 1)
    cz = min(max(cz, 0), shape[2] - 1)
    return cx, cy, cz


@njit(cache=True, inline="always")
def linear_cell_index(cx, cy, cz, shape):
    """Linear index (cx · ny + cy) · nz + cz."""
    return (cx * shape[1] + cy) * shape[2] + cz


@njit(cache=True, parallel=True)
def cell_indices(positions, origin, cell_size, shape):
    """Linear cell index of every point (rows of ``positions``)."""
    n, dim = positions.shape
    out = np.empty(n, dtype=np.int64)
    for i in prange(n):
        cx, cy, cz = cell_coordinates(positions[i], origin, cell_size, shape, dim)
        out[i] = linear_cell_index(cx, cy, cz, shape)
    return out


@njit(cache=True)
def counting_sort(cell_of_point, n_cells):
    """Stable counting sort by cell.  Returns (order, cell_start) with len(cell_start) = n_cells + 1.

    ``order[k]`` is the old index of the point that goes to position k.  Stability makes a re-sort
    of already sorted arrays the identity, which keeps restarts bitwise reproducible.
    """
    n = cell_of_point.size
    cell_start = np.zeros(n_cells + 1, dtype=np.int64)
    for i in range(n):
        cell_start[cell_of_point[i] + 1] += 1
    for c in range(n_cells):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = cell_of_point[i]
        order[fill[c]] = i
        fill[c] += 1
    return order, cell_start


def sort_points(positions: np.ndarray, grid: CellGrid):
    """Counting-sort points by cell: returns (order, cell_start)."""
    cells = cell_indices(positions, grid.origin_m, grid.cell_size_m, grid.shape)
    return counting_sort(cells, grid.n_cells)
