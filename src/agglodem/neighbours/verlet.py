"""Cell-list Verlet neighbour list with contact history kept across rebuilds.

The list holds pairs i < j sorted by (i, j). A rebuild takes every pair of
active particles closer than R_i + R_j + skin, plus every pair that is bonded
now, whatever its distance (a stretched bond lives to alpha = -alpha_F, which
can exceed any skin), and carries each surviving pair's history row over.
Positions in m.
"""

import numpy as np
from numba import njit, prange

from .._jit import INLINE, JIT, PJIT
from ..state.contacts import BONDED, BREAKS, N_FLOAT, N_INT

#: Use a dense cell table while the grid has at most this many cells per particle.
DENSE_GRID_CELLS_PER_PARTICLE = 16


@njit(**JIT)
def _cell_keys(positions, active, cell_size):
    """Integer cell coordinates and a linear key per particle (inactive: key -1)."""
    n = positions.shape[0]
    lo = np.full(3, np.inf)
    for i in range(n):
        if active[i]:
            for d in range(3):
                lo[d] = min(lo[d], positions[i, d])
    cells = np.zeros((n, 3), dtype=np.int64)
    dims = np.ones(3, dtype=np.int64)
    for i in range(n):
        if active[i]:
            for d in range(3):
                c = np.int64(np.floor((positions[i, d] - lo[d]) / cell_size))
                cells[i, d] = c
                dims[d] = max(dims[d], c + 3)
    keys = np.full(n, -1, dtype=np.int64)
    for i in range(n):
        if active[i]:
            keys[i] = ((cells[i, 0] + 1) * dims[1] + cells[i, 1] + 1) * dims[2] + cells[i, 2] + 1
    return cells, keys, dims


@njit(**INLINE)
def _stable_counting_order(buckets, n_buckets):
    """Indices sorting `buckets` (ints in [0, n_buckets)) stably, and each bucket's start, (n_buckets + 1,)."""
    start = np.zeros(n_buckets + 1, dtype=np.int64)
    for i in range(buckets.shape[0]):
        start[buckets[i] + 1] += 1
    for b in range(n_buckets):
        start[b + 1] += start[b]
    fill = start[:n_buckets].copy()
    order = np.empty(buckets.shape[0], dtype=np.int64)
    for i in range(buckets.shape[0]):
        order[fill[buckets[i]]] = i
        fill[buckets[i]] += 1
    return order, start


@njit(**INLINE)
def _insertion_sort(values, lo, hi):
    """Sort values[lo:hi] in place (short runs: a particle's few partners)."""
    for k in range(lo + 1, hi):
        v = values[k]
        m = k - 1
        while m >= lo and values[m] > v:
            values[m + 1] = values[m]
            m -= 1
        values[m + 1] = v


@njit(**INLINE)
def _column_runs(c, cells, dims, sorted_keys, dense_start, cell_start, order, runs):
    """The 9 runs of `order` (start, end) that hold the 27 cells around occupied cell c.

    The three cells of a z-column have consecutive keys: each column is one run,
    read from the dense table or found by two binary searches (per cell, not per particle).
    """
    first = order[cell_start[c]]
    cx, cy, cz = cells[first, 0] + 1, cells[first, 1] + 1, cells[first, 2] + 1
    q = 0
    for ox in range(-1, 2):
        for oy in range(-1, 2):
            base = ((cx + ox) * dims[1] + cy + oy) * dims[2] + cz
            if dense_start.shape[0] > 0:
                runs[q, 0], runs[q, 1] = dense_start[base - 1], dense_start[base + 2]
            else:
                runs[q, 0] = np.searchsorted(sorted_keys, base - 1)
                runs[q, 1] = np.searchsorted(sorted_keys, base + 1, side="right")
            q += 1


@njit(**INLINE)
def _scan_cell(c, xs, rs, skin, runs, cell_start, order, found_i, found_j, m):
    """Partners of every particle of occupied cell c that come later in cell order.

    Each pair is seen once: particle k_i (a position in cell order) pairs only with
    positions k > k_i of the 27 neighbouring cells (`runs`, from `_column_runs`).
    Stores each pair as (min, max) particle index from m on (the arrays have room
    for every candidate, written or not); returns the new m.
    """
    for q in range(9):
        lo, hi = runs[q, 0], runs[q, 1]
        for k_i in range(cell_start[c], cell_start[c + 1]):
            x, y, z, r = xs[k_i, 0], xs[k_i, 1], xs[k_i, 2], rs[k_i]
            for k in range(max(lo, k_i + 1), hi):
                dx = xs[k, 0] - x
                dy = xs[k, 1] - y
                dz = xs[k, 2] - z
                cut = r + rs[k] + skin
                # written always, kept only if close: no branch to mispredict
                i, j = order[k_i], order[k]
                found_i[m] = min(i, j)
                found_j[m] = max(i, j)
                m += 1 if dx * dx + dy * dy + dz * dz < cut * cut else 0
    return m


@njit(**PJIT)
def _scan_cells(xs, rs, skin, runs, cell_start, order, room_start, found_i, found_j, found_end):
    """`_scan_cell` for every occupied cell, each from its own offset (prange over cells)."""
    for c in prange(cell_start.shape[0] - 1):
        found_end[c] = _scan_cell(c, xs, rs, skin, runs[c], cell_start, order, found_i, found_j, room_start[c])


@njit(**JIT)
def candidate_pairs(positions, radii, active, skin):
    """Pairs (i < j) of active particles with |x_j - x_i| < R_i + R_j + skin, sorted.

    The distance scan runs over cells in parallel (each cell writes its own
    slice); the sorting around it is serial.
    """
    n = positions.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    r_max = 0.0
    for i in range(n):
        if active[i]:
            r_max = max(r_max, radii[i])
    cell_size = 2.0 * r_max + skin
    cells, keys, dims = _cell_keys(positions, active, cell_size)
    # particles in cell order (stable: ties keep index order), and the cell table:
    # unique keys and the start of their run in `order`
    n_grid = dims[0] * dims[1] * dims[2]
    dense_start = np.zeros(0, dtype=np.int64)
    if n_grid <= DENSE_GRID_CELLS_PER_PARTICLE * n + 4096:
        # a small grid (a packed agglomerate): a counting sort, whose bucket starts are the
        # dense table; every negative key (inactive: -1; a non-finite position: garbage)
        # goes to bucket 0, first, as the cell scan below skips keys < 0
        order, bucket_start = _stable_counting_order(np.maximum(keys, -1) + 1, n_grid + 1)
        dense_start = bucket_start[1:]
    else:
        order = np.argsort(keys, kind="mergesort")
    sorted_keys = keys[order]
    n_cells = 0
    for k in range(n):
        if sorted_keys[k] >= 0 and (k == 0 or sorted_keys[k] != sorted_keys[k - 1]):
            n_cells += 1
    cell_start = np.empty(n_cells + 1, dtype=np.int64)
    c = 0
    for k in range(n):
        if sorted_keys[k] >= 0 and (k == 0 or sorted_keys[k] != sorted_keys[k - 1]):
            cell_start[c] = k
            c += 1
    cell_start[n_cells] = n
    # positions and radii in cell order: the inner loop then reads memory in sequence
    xs = np.empty((n, 3))
    rs = np.empty(n)
    for k in range(n):
        for d in range(3):
            xs[k, d] = positions[order[k], d]
        rs[k] = radii[order[k]]

    # one pass: each cell writes its pairs from its own offset, which leaves room for
    # every candidate (its particles x the 27 cells' particles)
    runs = np.empty((n_cells, 9, 2), dtype=np.int64)
    room_start = np.zeros(n_cells + 1, dtype=np.int64)
    for c in range(n_cells):
        _column_runs(c, cells, dims, sorted_keys, dense_start, cell_start, order, runs[c])
        around = 0
        for q in range(9):
            around += runs[c, q, 1] - runs[c, q, 0]
        room_start[c + 1] = room_start[c] + (cell_start[c + 1] - cell_start[c]) * around
    found_i = np.empty(room_start[n_cells], dtype=np.int64)
    found_j = np.empty(room_start[n_cells], dtype=np.int64)
    found_end = np.empty(n_cells, dtype=np.int64)
    _scan_cells(xs, rs, skin, runs, cell_start, order, room_start, found_i, found_j, found_end)
    # counting sort by i, then each i's few partners by j: the list sorted by (i, j)
    offsets = np.zeros(n + 1, dtype=np.int64)
    n_pairs = 0
    for c in range(n_cells):
        for p in range(room_start[c], found_end[c]):
            offsets[found_i[p] + 1] += 1
        n_pairs += found_end[c] - room_start[c]
    for i in range(n):
        offsets[i + 1] += offsets[i]
    pi = np.empty(n_pairs, dtype=np.int64)
    pj = np.empty(n_pairs, dtype=np.int64)
    slot = offsets[:n].copy()
    for c in range(n_cells):
        for p in range(room_start[c], found_end[c]):
            i = found_i[p]
            pi[slot[i]] = i
            pj[slot[i]] = found_j[p]
            slot[i] += 1
    for i in range(n):
        _insertion_sort(pj, offsets[i], offsets[i + 1])
    return pi, pj


@njit(**JIT)
def merge_history(n_particles, new_i, new_j, old_i, old_j, old_hf, old_hi):
    """New list = candidates U pairs bonded in the old list; history carried over.

    Returns (pair_i, pair_j, history_f, history_i, dropped_breaks): the bond-break
    events counted on old rows that leave the list (so the total is kept).
    """
    n_new = new_i.shape[0]
    n_old = old_i.shape[0]
    new_keys = new_i * n_particles + new_j
    old_keys = old_i * n_particles + old_j
    keep_old = np.zeros(n_old, dtype=np.bool_)
    for r in range(n_old):
        keep_old[r] = old_hi[r, BONDED] != 0
    # merge two sorted key lists; i and j are carried along, not divided out of the keys
    out_keys = np.empty(n_new + n_old, dtype=np.int64)
    out_i = np.empty(n_new + n_old, dtype=np.int64)
    out_j = np.empty(n_new + n_old, dtype=np.int64)
    a = 0
    b = 0
    m = 0
    while a < n_new or b < n_old:
        if b < n_old and not keep_old[b]:
            b += 1
            continue
        if b >= n_old or (a < n_new and new_keys[a] < old_keys[b]):
            key, i, j = new_keys[a], new_i[a], new_j[a]
            a += 1
        elif a >= n_new or old_keys[b] < new_keys[a]:
            key, i, j = old_keys[b], old_i[b], old_j[b]
            b += 1
        else:
            key, i, j = new_keys[a], new_i[a], new_j[a]
            a += 1
            b += 1
        out_keys[m] = key
        out_i[m] = i
        out_j[m] = j
        m += 1
    # both key lists are sorted: one pass carries each kept row over and counts the break
    # events of the old rows left out; each row is written once (no zero fill first)
    hf = np.empty((m, N_FLOAT))
    hi = np.empty((m, N_INT), dtype=np.int64)
    dropped = 0
    s = 0
    for r in range(m):
        while s < n_old and old_keys[s] < out_keys[r]:
            dropped += old_hi[s, BREAKS]
            s += 1
        if s < n_old and old_keys[s] == out_keys[r]:
            for col in range(N_FLOAT):
                hf[r, col] = old_hf[s, col]
            for col in range(N_INT):
                hi[r, col] = old_hi[s, col]
            s += 1
        else:
            for col in range(N_FLOAT):
                hf[r, col] = 0.0
            for col in range(N_INT):
                hi[r, col] = 0
    for s in range(s, n_old):
        dropped += old_hi[s, BREAKS]
    return out_i[:m], out_j[:m], hf, hi, dropped


@njit(**JIT)
def particle_pair_index(n_particles, pair_i, pair_j):
    """CSR of each particle's pairs, ascending pair index (fixed summation order).

    Returns (start (N+1,), entries): entries >= 0 are pairs where the particle is i,
    entries < 0 encode -(p + 1) for pairs where it is j.
    """
    n_pairs = pair_i.shape[0]
    start = np.zeros(n_particles + 1, dtype=np.int64)
    for p in range(n_pairs):
        start[pair_i[p] + 1] += 1
        start[pair_j[p] + 1] += 1
    for k in range(n_particles):
        start[k + 1] += start[k]
    fill = start[:-1].copy()
    entries = np.empty(2 * n_pairs, dtype=np.int64)
    for p in range(n_pairs):
        entries[fill[pair_i[p]]] = p
        fill[pair_i[p]] += 1
        entries[fill[pair_j[p]]] = -(p + 1)
        fill[pair_j[p]] += 1
    return start, entries
