"""Verlet neighbour lists in compressed-row form (methods.md §8).

Fluid–fluid lists hold every pair closer than ``radius = 2h + skin`` at the time of the rebuild
(fluid–boundary lists: 2h + skin/2, below); force loops
skip pairs beyond 2h.  The solver rebuilds every N steps, and earlier if any particle has moved
more than skin/2 since the last rebuild (two approaching particles then close at most one skin),
so no pair inside 2h is ever missed.

Lists are compressed rows ``start`` (n + 1,) and ``index`` (start[n],); neighbours of a are
``index[start[a]:start[a + 1]]``, in increasing order (cell order).  A *half* list (pair
symmetry) holds each fluid pair once, under its lower index: b > a only.

Fluid–boundary lists are *run-encoded* (``runs=True``): a fluid particle's boundary neighbours,
boundary particles being sorted by cell and laid on lattices, come in runs of consecutive indices
(6.3–6.4 long on average in the 50k and 200k 3D dam breaks and the 0.04 m test-3 scene), and each
run is one int32, ``first · 128 + (length − 1)`` (:func:`run_first`, :func:`run_length`; runs
longer than 128 are split; at most 2^24 boundary particles).  A boundary particle is fixed, or moves with the piston whose displacement the guard
counts with the fluid's, so its list needs only ``2h + skin/2``: one side moves, by at most skin/2
in all, before the next rebuild.  A scene without boundary particles of a kind has the
:func:`empty_list`, whose ``start`` has one entry, not one per fluid particle.
"""

from __future__ import annotations

import math

import numpy as np
from numba import get_num_threads, njit, prange

from .cells import counting_sort, linear_cell_index
from .integrate import max_row_distance_squared


@njit(cache=True)
def _scan_cells(i, points, others, other_cell_start, origin, cell_size, shape, radius2, self_mode,
                out, row, capacity):
    """Write the neighbours of ``points[i]`` among ``others`` into ``out[row, :capacity]``; return the count.

    ``out`` has a spare column at ``capacity`` (``out.shape[1] == capacity + 1``) that takes the stores
    past the capacity.

    ``self_mode``: 0 = every point of ``others`` (a different set), 1 = all but i (same set, full
    list), 2 = only j > i (same set, half list).
    The count is exact even when it exceeds ``capacity`` (the caller then retries with a larger one).
    Cells (ix, iy, z_lo..z_hi) are contiguous in linear order, so the 3^d-cell scan is 3^(d-1) runs.
    """
    dim = others.shape[1]
    px = points[i, 0]
    pz = points[i, dim - 1]
    py = points[i, 1] if dim == 3 else 0.0
    cx = min(max(int(math.floor((px - origin[0]) / cell_size)), 0), shape[0] - 1)
    cy = min(max(int(math.floor((py - origin[1]) / cell_size)), 0), shape[1] - 1) if dim == 3 else 0
    cz = min(max(int(math.floor((pz - origin[dim - 1]) / cell_size)), 0), shape[2] - 1)
    count = 0
    y_lo = max(cy - 1, 0)
    y_hi = min(cy + 1, shape[1] - 1)
    z_lo = max(cz - 1, 0)
    z_hi = min(cz + 1, shape[2] - 1)
    for ix in range(max(cx - 1, 0), min(cx + 1, shape[0] - 1) + 1):
        for iy in range(y_lo, y_hi + 1):
            base = linear_cell_index(ix, iy, 0, shape)
            j_begin = other_cell_start[base + z_lo]
            j_end = other_cell_start[base + z_hi + 1]
            if self_mode == 2:
                j_begin = max(j_begin, i + 1)
            for j in range(j_begin, j_end):
                dx = px - others[j, 0]
                dz = pz - others[j, dim - 1]
                d2 = dx * dx + dz * dz
                if dim == 3:
                    dy = py - others[j, 1]
                    d2 += dy * dy
                # every candidate is stored and the count advanced only for a neighbour: no branch on
                # the distance test, which a sixth to a fifth of the candidates pass, unpredictably
                # (this store made the 0.04 m scene's half-list scan x1.5 faster); past the capacity
                # the stores go to the spare column
                hit = d2 < radius2
                if self_mode == 1:
                    hit = hit & (j != i)
                out[row, min(count, capacity)] = j
                count += hit
    return count


#: a run's length is stored as length − 1 in the low 7 bits of its int32 (first · 128 + length − 1)
RUN_LENGTH_BITS = 7
_RUN_MAX = 1 << RUN_LENGTH_BITS
#: the first index of a run takes the other 24 bits (the sign bit stays clear)
MAX_RUN_ENCODED_POINTS = 1 << 24


@njit(cache=True, inline="always")
def run_first(packed):
    """First index of a run-encoded list entry (see the module docstring)."""
    return packed >> RUN_LENGTH_BITS


@njit(cache=True, inline="always")
def run_length(packed):
    """Number of consecutive indices of a run-encoded list entry (1 … 128)."""
    return (packed & (_RUN_MAX - 1)) + 1


@njit(cache=True, inline="always")
def _encode_runs(raw, count, out, row, capacity):
    """Write ``raw[0, :count]`` (ascending indices) to ``out[row]`` as maximal runs of consecutive
    indices, at most 128 long (first · 128 + length − 1, module docstring); return the run count,
    exact even beyond ``capacity`` (the runs past it are counted, not stored)."""
    n_runs = 0
    k = 0
    while k < count:
        first = raw[0, k]
        length = 1
        while k + length < count and length < _RUN_MAX and raw[0, k + length] == first + length:
            length += 1
        if n_runs < capacity:
            out[row, n_runs] = (first << RUN_LENGTH_BITS) | (length - 1)
        n_runs += 1
        k += length
    return n_runs


@njit(cache=True)
def pairs_in_runs(runs):
    """Σ run lengths: the neighbours a run-encoded list holds."""
    total = 0
    for k in range(runs.size):
        total += run_length(runs[k])
    return total


#: rows of a chunk per block dealt round-robin to the threads by :func:`_fill_chunk`
_ROWS_PER_BLOCK = 64


@njit(cache=True, parallel=True)
def _fill_chunk(points, first, last, others, other_cell_start, origin, cell_size, shape, radius2, self_mode,
                buffer, counts, n_threads):
    """counts[row] = :func:`_scan_cells` of point ``first + row`` into ``buffer[row]``, for the chunk's rows
    (``self_mode`` 3: the list of a different set run-encoded: each row is scanned into a scratch row
    of the thread's, as wide as the longest plain list so far, and written to ``buffer`` as runs by
    :func:`_encode_runs`, so that ``buffer`` need only be as wide as the longest run list).

    The rows go in blocks of 64, dealt round-robin to ``n_threads`` parts (part p: blocks p, p + P,
    ...), not as Numba's contiguous halves of the prange: along the cell order a list's cost varies
    with the walls a cell column meets, so contiguous halves carry unequal work (the 50k dam break's
    fluid–boundary list: 2 threads ×1.4 with halves, ×1.75 dealt; the same lists, each row its own)."""
    capacity = buffer.shape[1] - 1  # the last column is _scan_cells' spare
    m = last - first
    n_blocks = (m + _ROWS_PER_BLOCK - 1) // _ROWS_PER_BLOCK
    n_parts = min(n_threads, max(n_blocks, 1))
    for part in prange(n_parts):
        raw_capacity = 512 if self_mode == 3 else 0
        raw = np.empty((1, raw_capacity + 1), dtype=np.int32)
        for blk in range(part, n_blocks, n_parts):
            for row in range(blk * _ROWS_PER_BLOCK, min((blk + 1) * _ROWS_PER_BLOCK, m)):
                if self_mode == 3:
                    count = _scan_cells(first + row, points, others, other_cell_start, origin, cell_size,
                                        shape, radius2, 0, raw, 0, raw_capacity)
                    if count > raw_capacity:  # a longer list than any so far: a wider scratch row, again
                        raw_capacity = count + 64
                        raw = np.empty((1, raw_capacity + 1), dtype=np.int32)
                        count = _scan_cells(first + row, points, others, other_cell_start, origin, cell_size,
                                            shape, radius2, 0, raw, 0, raw_capacity)
                    counts[row] = _encode_runs(raw, count, buffer, row, capacity)
                else:
                    counts[row] = _scan_cells(first + row, points, others, other_cell_start, origin, cell_size,
                                              shape, radius2, self_mode, buffer, row, capacity)


@njit(cache=True)
def expand_runs(start, runs):
    """The plain list (start, index) of a run-encoded one: every run's indices in order."""
    n = start.size - 1
    out_start = np.zeros(n + 1, dtype=np.int64)
    for a in range(n):
        total = 0
        for k in range(start[a], start[a + 1]):
            total += run_length(runs[k])
        out_start[a + 1] = out_start[a] + total
    index = np.empty(out_start[n], dtype=np.int32)
    for a in range(n):
        c = out_start[a]
        for k in range(start[a], start[a + 1]):
            first = run_first(runs[k])
            for j in range(first, first + run_length(runs[k])):
                index[c] = j
                c += 1
    return out_start, index


@njit(cache=True, parallel=True)
def _compact(buffer, counts, offsets, out):
    """out[offsets[row] : offsets[row] + counts[row]] = buffer[row, :counts[row]] for every row."""
    for row in prange(counts.size):
        base = offsets[row]
        for c in range(counts[row]):
            out[base + c] = buffer[row, c]


#: points per chunk of the list build: the chunk's fixed-width buffer (chunk × capacity int32,
#: 3 MB for a 3D half list) is the build's only temporary besides the list itself
_CHUNK = 8192


def empty_list() -> tuple[np.ndarray, np.ndarray]:
    """(start, index) of a list with no entries: ``start`` = [0] (one entry, not one per fluid
    particle); a kernel tells it by ``index.size == 0`` and reads no start, and block_costs
    ignores a start without a row per particle."""
    return np.zeros(1, dtype=np.int32), np.zeros(0, dtype=np.int32)


#: the largest list a 32-bit ``start`` indexes (build_list's starts are int32 up to it, 4 B a point)
MAX_INT32_START = 2**31 - 1


def build_list(points, others, other_cell_start, origin, cell_size, shape, radius, same_set, capacity=None,
               chunk=_CHUNK, half=False, runs=False, size_hint=0):
    """Neighbours of each of ``points`` among ``others`` (binned by ``other_cell_start``) within ``radius``.

    ``same_set``: points and others are the same array (self excluded); with ``half`` as well, each
    pair is listed once, under its lower index (b > a, for pair-symmetric kernels).  Returns (start, index):
    start (n + 1,) int32 (int64 for lists of 2^31 entries or more), index (start[n],) int32.  One
    scan of the cells per point: points are taken in chunks (8 192 by default, n/16 for smaller
    sets, at least 1 024), each chunk's lists written to a fixed-width buffer in parallel and then
    compacted in order (a chunk whose largest list overflows the buffer is redone wider).

    ``runs``: run-encode each list (module docstring; a different set only): (start, runs), the
    neighbours they hold counted by :func:`pairs_in_runs`.  Each row goes through a
    scratch row as wide as the longest plain list and into the chunk buffer as runs, so neither the
    plain list nor a chunk buffer that wide exists (a fluid particle in a corner of dx/3 walls has
    ≈ 400 boundary neighbours, in ≈ 40 runs; the buffer widened to 400 columns was 84 B per fluid
    particle above the steady state in the 50k dam break's rebuild).

    ``size_hint``: the entries the list is expected to hold (the solver passes the previous
    list's): the index is allotted that + 2 % at once, instead of an estimate from the first chunk
    (the boundary list of the 50k dam break, whose first chunk is the slab at a wall: 3.7 × too
    long); the unused tail is handed back at the end either way.
    """
    n = points.shape[0]
    dim = others.shape[1]
    radius2 = radius * radius
    if half and not same_set:
        raise ValueError("a half list needs points and others to be the same set")
    if runs and same_set:
        raise ValueError("run-encoded lists are for a different set (the boundary particles)")
    if runs and others.shape[0] > MAX_RUN_ENCODED_POINTS:
        raise ValueError(f"a run-encoded list holds at most {MAX_RUN_ENCODED_POINTS} points, "
                         f"got {others.shape[0]} boundary particles")
    self_mode = (2 if half else 1) if same_set else (3 if runs else 0)
    if capacity is None:
        capacity = 64 if dim == 2 else 192  # ≈ 2 × a lattice's count at radius 2.86 dx; widened if needed
        if half:
            capacity //= 2
        if runs:
            capacity = 16 if dim == 2 else 48  # runs: 7–10 per fluid particle on average in 3D
    start = np.zeros(n + 1, dtype=np.int32)  # widened to int64 if the list outgrows it
    index = np.zeros(0, dtype=np.int32)
    total = 0
    # a sixteenth of the points per chunk below 131 072 points (at least 1 024): the chunk buffer
    # (3 MB at 8 192 points in 3D) was a rebuild's largest transient in small cases (62 B per
    # particle at 50 000)
    chunk = min(chunk, max(n // 16, 1024), max(n, 1))
    n_threads = get_num_threads()  # read here: a jitted get_num_threads() defeats Numba's cache
    buffer = np.empty((chunk, capacity + 1), dtype=np.int32)  # + _scan_cells' spare column
    counts = np.empty(chunk, dtype=np.int64)
    for first in range(0, n, chunk):
        last = min(first + chunk, n)
        m = last - first
        _fill_chunk(points, first, last, others, other_cell_start, origin, cell_size, shape, radius2,
                    self_mode, buffer, counts, n_threads)
        widest = int(counts[:m].max()) if m else 0
        if widest > buffer.shape[1] - 1:
            buffer = np.empty((chunk, widest + 17), dtype=np.int32)
            _fill_chunk(points, first, last, others, other_cell_start, origin, cell_size, shape, radius2,
                        self_mode, buffer, counts, n_threads)
        ends = np.cumsum(counts[:m])
        size = int(ends[-1]) if m else 0
        if total + size > index.size:
            # room for the rest at the hint + 2 %, or at this chunk's mean list length + 5 % (one
            # allocation in practice); np.empty, so pages past the end stay untouched
            estimate = total + size + int(1.05 * size / max(m, 1) * (n - last)) + 1024
            if index.size == 0 and size_hint > 0:
                estimate = max(int(1.02 * size_hint) + 1024, size)
            grown = np.empty(estimate, dtype=np.int32)
            grown[:total] = index[:total]
            index = grown
        _compact(buffer, counts[:m], ends - counts[:m] + total, index)
        if total + size > MAX_INT32_START and start.dtype != np.int64:
            start = start.astype(np.int64)
        start[first + 1:last + 1] = ends + total
        total += size
    # give the unused tail back: the estimate can run long (the 50k dam break's boundary list was
    # allotted 103 B a fluid particle for 28 B used), and with transparent huge pages (numpy
    # advises them for large arrays) the pages past the end were resident up to 2 MB each: 68 B
    # a particle resident for that list.  A shrinking realloc of an mmapped block keeps the data
    # in place (no copy, no second list in memory)
    if index.size > total:
        index.resize(total, refcheck=False)  # index owns its memory; nothing else views it
    return start, index


#: colours of the pair-symmetric block loops (symmetric_blocks, deal_blocks, forces._by_colour)
PAIR_COLOURS = 3


@njit(cache=True)
def symmetric_blocks(start, index, min_block_size, half, n_colours=PAIR_COLOURS):
    """Particle blocks [block_start[k], block_start[k + 1]) for the coloured pair-symmetric loops.

    A kernel that adds pair (a, b) to both particles writes to [block_start[k], reach_k) from
    block k, with reach_k = 1 + the largest neighbour index listed by its particles.  Block k is
    colour k mod C (C = ``n_colours`` ≥ 2), and blocks k + 1 … k + C − 1 together end at or beyond
    reach_k, so blocks k and k + C never write the same particle: all blocks of colour 0 can run at
    once, then those of colour 1, and so on.  With a half list the reach runs one slab of cells
    (the cell order's slowest axis) past a block, so a block is grown from ``min_block_size`` to at
    least 1/(C − 1) of the distance to the reach of the block before it, and to that reach at
    block k + C − 1: slab-thick blocks with two colours, half-slab ones with three.  The blocks
    depend on the list only, not on the thread count, so the sums (and results) are the same for
    any number of threads.  For a full list (``half`` false) nothing is written to b and blocks
    are plain runs of ``min_block_size``.
    """
    n = start.size - 1
    out = [0]
    reaches = [0]  # reaches[k + 1] = reach of block k
    s = 0
    while s < n:
        e = min(n, s + min_block_size)
        if half:
            k = len(out) - 1  # this block's number
            if k >= 1:
                e = max(e, s + (reaches[k] - s) // (n_colours - 1))
            if k >= n_colours - 1:
                e = max(e, reaches[k - n_colours + 2])
            e = min(n, e)
            reach = e
            for a in range(s, e):
                if start[a + 1] > start[a]:
                    reach = max(reach, index[start[a + 1] - 1] + 1)
            reaches.append(reach)
        out.append(e)
        s = e
    return np.asarray(out, dtype=np.int64)


#: the cost of a block in the dealing below: its listed pairs, plus this many pairs per particle
#: (the particle's own loads and stores); a run of a boundary list counts BOUNDARY_RUN_COST pairs
#: (6.3–6.4 boundary particles a run, each a lighter term than a fluid pair written to both sides)
PARTICLE_COST = 4.0
BOUNDARY_RUN_COST = 3.0


@njit(cache=True)
def block_costs(block_start, start, other_start_a, other_start_b, run_cost):
    """Estimated work of each block: ``start``'s pairs in it + PARTICLE_COST per particle +
    ``run_cost`` per entry of the (run-encoded) lists ``other_start_a`` and ``other_start_b``
    (either ignored unless it has a row per particle, like ``start``)."""
    n_blocks = block_start.size - 1
    cost = np.empty(n_blocks)
    use_a = other_start_a.size == start.size
    use_b = other_start_b.size == start.size
    for k in range(n_blocks):
        lo = block_start[k]
        hi = block_start[k + 1]
        c = float(start[hi] - start[lo]) + PARTICLE_COST * (hi - lo)
        if use_a:
            c += run_cost * (other_start_a[hi] - other_start_a[lo])
        if use_b:
            c += run_cost * (other_start_b[hi] - other_start_b[lo])
        cost[k] = c
    return cost


@njit(cache=True)
def deal_blocks(cost, colour, n_colours, n_threads):
    """The blocks of one colour (k = colour, colour + C, ...) dealt to at most ``n_threads`` parts.

    Longest processing time first (Graham 1969: the busiest part within 4/3 − 1/(3P) of the best
    possible): blocks by decreasing ``cost``, each to the part with the least so far; each part then
    runs its blocks in increasing order.  Returns (order, part_start): part p runs blocks
    order[part_start[p]:part_start[p + 1]].  Which thread runs a block does not change any sum
    (a block's particles run in order, blocks of one colour never write the same particle), so the
    results stay the same for any thread count.
    """
    n_blocks = cost.size
    n_colour = max((n_blocks - colour + n_colours - 1) // n_colours, 0)
    n_parts = min(n_threads, max(n_colour, 1))
    blocks = np.empty(n_colour, dtype=np.int64)
    for j in range(n_colour):
        blocks[j] = n_colours * j + colour
    by_cost = blocks[np.argsort(-cost[blocks], kind="mergesort")]  # stable: ties keep the cell order
    load = np.zeros(n_parts)
    owner = np.empty(n_colour, dtype=np.int64)
    for blk in by_cost:
        p = int(np.argmin(load))
        load[p] += cost[blk]
        owner[(blk - colour) // n_colours] = p
    by_part, part_start = counting_sort(owner, n_parts)  # stable: increasing block order within a part
    return blocks[by_part], part_start


@njit(cache=True)
def deal_pair_blocks(block_start, start, colour, n_colours, n_threads):
    """:func:`deal_blocks` with the costs of one list's pairs (and its particles) alone."""
    return deal_blocks(block_costs(block_start, start, start[:0], start[:0], 0.0), colour, n_colours, n_threads)


def max_displacement(positions, reference_positions) -> float:
    """max_a |x_a − x_a(rebuild)|, for the early-rebuild guard (integrate.max_row_distance_squared)."""
    return math.sqrt(max_row_distance_squared(positions, reference_positions))
