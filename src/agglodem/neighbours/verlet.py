"""Cell-list Verlet neighbour list with contact history kept across rebuilds.

The list holds pairs i < j sorted by (i, j). A rebuild takes every pair of
active particles closer than R_i + R_j + skin, plus every pair that is bonded
now, whatever its distance (a stretched bond lives to alpha = -alpha_F, which
can exceed any skin), and carries each surviving pair's history row over.
Positions in m.
"""

import numpy as np
from numba import njit, prange

from .._jit import INLINE, JIT, JIT_UNCACHED, PJIT
from ..physics.contact.history import BONDED, BREAKS, N_FLOAT, N_INT

#: Use a dense cell table while the grid has at most this many cells per particle.
DENSE_GRID_CELLS_PER_PARTICLE = 16
#: The columns of cells a cell's particles are checked against: its own (x, y) column and the
#: four after it in key order, (0, 0), (0, 1), (1, -1), (1, 0), (1, 1). With the check limited to
#: later positions in cell order, each pair of particles is checked once.
_FORWARD_COLUMNS = ((0, 0), (0, 1), (1, -1), (1, 0), (1, 1))
_N_RUNS = len(_FORWARD_COLUMNS)
#: A candidate pair is packed as (i << 32) | j: one array to write and to sort.
_PAIR_SHIFT = 32
_PAIR_MASK = (1 << _PAIR_SHIFT) - 1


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
def _sort_packed_pairs(packed, n):
    """Packed pairs (i << 32) | j, i and j in [0, n), sorted: two stable counting sorts, by j then by i."""
    by_j = packed[_stable_counting_order(packed & _PAIR_MASK, n)[0]]
    return by_j[_stable_counting_order(by_j >> _PAIR_SHIFT, n)[0]]


@njit(**INLINE)
def _column_runs(c, cells, dims, sorted_keys, dense_start, cell_start, order, runs):
    """The runs of `order` (start, end) of the 5 forward columns of occupied cell c (3 cells each).

    The three cells of a z-column have consecutive keys: each column is one run,
    read from the dense table or found by two binary searches (per cell, not per
    particle). Runs come in ascending key order; the first holds cell c itself.
    """
    first = order[cell_start[c]]
    cx, cy, cz = cells[first, 0] + 1, cells[first, 1] + 1, cells[first, 2] + 1
    for q in range(_N_RUNS):
        ox, oy = _FORWARD_COLUMNS[q]
        base = ((cx + ox) * dims[1] + cy + oy) * dims[2] + cz
        if dense_start.shape[0] > 0:
            runs[q, 0], runs[q, 1] = dense_start[base - 1], dense_start[base + 2]
        else:
            runs[q, 0] = np.searchsorted(sorted_keys, base - 1)
            runs[q, 1] = np.searchsorted(sorted_keys, base + 1, side="right")


@njit(**INLINE)
def _checks_of_cell(c, runs, cell_start):
    """How many distances `_scan_cell` computes for cell c (its room in the candidate array)."""
    n_c = cell_start[c + 1] - cell_start[c]
    later = runs[0, 1] - cell_start[c]  # positions from the cell's first particle to its column's end
    for q in range(1, _N_RUNS):
        later += runs[q, 1] - runs[q, 0]
    # the t-th particle of the cell checks the later - 1 - t positions after its own
    return n_c * (later - 1) - n_c * (n_c - 1) // 2


@njit(**INLINE)
def _scan_cell(c, xs, rs, skin, runs, cell_start, order, found, m):
    """Partners of every particle of occupied cell c that come later in cell order.

    Each pair is seen once: particle k_i (a position in cell order) pairs only with
    positions k > k_i: the rest of its own column's run and the 4 runs after it
    (`runs`, from `_column_runs`; earlier columns hold only earlier positions).
    Stores each pair packed as (min << 32) | max of the particle indices from m on
    (the array has room for every distance computed, kept or not); returns the new m.
    """
    for k_i in range(cell_start[c], cell_start[c + 1]):
        x, y, z, r = xs[k_i, 0], xs[k_i, 1], xs[k_i, 2], rs[k_i]
        i = order[k_i]
        for q in range(_N_RUNS):
            lo = k_i + 1 if q == 0 else runs[q, 0]
            for k in range(lo, runs[q, 1]):
                dx = xs[k, 0] - x
                dy = xs[k, 1] - y
                dz = xs[k, 2] - z
                cut = r + rs[k] + skin
                # written always, kept only if close: no branch to mispredict
                j = order[k]
                found[m] = (min(i, j) << _PAIR_SHIFT) | max(i, j)
                m += 1 if dx * dx + dy * dy + dz * dz < cut * cut else 0
    return m


@njit(**PJIT)
def _scan_cells(xs, rs, skin, runs, cell_start, order, room_start, found, found_end):
    """`_scan_cell` for every occupied cell, each from its own offset (prange over cells)."""
    for c in prange(cell_start.shape[0] - 1):
        found_end[c] = _scan_cell(c, xs, rs, skin, runs[c], cell_start, order, found, room_start[c])


@njit(**JIT_UNCACHED)
def candidate_pairs(positions, radii, active, skin):
    """Pairs (i < j) of active particles with |x_j - x_i| < R_i + R_j + skin, sorted.

    The distance scan runs over cells in parallel (each cell writes its own
    slice); the sorting around it is serial. This function only joins the three
    steps: it calls a prange kernel, so it is compiled in every process rather
    than cached (`_jit.JIT_UNCACHED`), and the work lives in cached kernels.
    """
    n = positions.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    if n > _PAIR_MASK >> 1:
        raise ValueError("the neighbour list packs particle indices in 31 bits: at most 2**31 - 1 particles")
    xs, rs, runs, cell_start, order, room_start = _cell_table(positions, radii, active, skin)
    n_cells = cell_start.shape[0] - 1
    found = np.empty(room_start[n_cells], dtype=np.int64)
    found_end = np.empty(n_cells, dtype=np.int64)
    _scan_cells(xs, rs, skin, runs, cell_start, order, room_start, found, found_end)
    return _sorted_kept_pairs(found, room_start, found_end, n)


@njit(**JIT)
def _cell_table(positions, radii, active, skin):
    """What the cell scan reads: positions and radii in cell order, each occupied cell's forward runs,
    its start in cell order and its room in the candidate array (from room_start[c]).

    Returns (xs, rs, runs, cell_start, order, room_start); cell_start and room_start
    have one entry per occupied cell and one at the end.
    """
    n = positions.shape[0]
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
        # goes to bucket 0, first, as the cell scan skips keys < 0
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

    # the scan is one pass: each cell writes its pairs from its own offset, which leaves
    # room for every distance it computes
    runs = np.empty((n_cells, _N_RUNS, 2), dtype=np.int64)
    room_start = np.zeros(n_cells + 1, dtype=np.int64)
    for c in range(n_cells):
        _column_runs(c, cells, dims, sorted_keys, dense_start, cell_start, order, runs[c])
        room_start[c + 1] = room_start[c] + _checks_of_cell(c, runs[c], cell_start)
    return xs, rs, runs, cell_start, order, room_start


@njit(**JIT)
def _sorted_kept_pairs(found, room_start, found_end, n):
    """The pairs the scan kept (found[room_start[c]:found_end[c]] per cell), sorted by (i, j): (pi, pj)."""
    n_cells = found_end.shape[0]
    # the kept pairs in one array, then sorted by (i, j)
    n_pairs = 0
    for c in range(n_cells):
        n_pairs += found_end[c] - room_start[c]
    packed = np.empty(n_pairs, dtype=np.int64)
    m = 0
    for c in range(n_cells):
        for p in range(room_start[c], found_end[c]):
            packed[m] = found[p]
            m += 1
    packed = _sort_packed_pairs(packed, n)
    pi = packed >> _PAIR_SHIFT
    pj = packed & _PAIR_MASK
    return pi, pj


@njit(**JIT)
def merge_history(n_particles, new_i, new_j, old_i, old_j, old_hf, old_hi):
    """New list = candidates U pairs bonded in the old list; history carried over.

    Returns (pair_i, pair_j, history_f, history_i, dropped_breaks): the bond-break
    events counted on old rows that leave the list (so the total is kept).
    """
    n_new = new_i.shape[0]
    n_old = old_i.shape[0]
    # merge the two sorted key lists; i and j are carried along, not divided out of the keys.
    # Each output row remembers the old row it carries (source >= 0) or starts empty (-1);
    # an old row that is neither a candidate nor bonded leaves, with its break events counted.
    out_i = np.empty(n_new + n_old, dtype=np.int64)
    out_j = np.empty(n_new + n_old, dtype=np.int64)
    source = np.empty(n_new + n_old, dtype=np.int64)
    dropped = 0
    a = 0
    b = 0
    m = 0
    while a < n_new or b < n_old:
        new_key = new_i[a] * n_particles + new_j[a] if a < n_new else -1
        old_key = old_i[b] * n_particles + old_j[b] if b < n_old else -1
        if b >= n_old or (a < n_new and new_key < old_key):
            out_i[m], out_j[m], source[m] = new_i[a], new_j[a], -1
            a += 1
        elif a < n_new and new_key == old_key:
            out_i[m], out_j[m], source[m] = new_i[a], new_j[a], b
            a += 1
            b += 1
        elif old_hi[b, BONDED] != 0:
            out_i[m], out_j[m], source[m] = old_i[b], old_j[b], b
            b += 1
        else:
            dropped += old_hi[b, BREAKS]
            b += 1
            continue
        m += 1
    # each row written once (no zero fill first)
    hf = np.empty((m, N_FLOAT))
    hi = np.empty((m, N_INT), dtype=np.int64)
    for r in range(m):
        s = source[r]
        if s >= 0:
            for col in range(N_FLOAT):
                hf[r, col] = old_hf[s, col]
            for col in range(N_INT):
                hi[r, col] = old_hi[s, col]
        else:
            for col in range(N_FLOAT):
                hf[r, col] = 0.0
            for col in range(N_INT):
                hi[r, col] = 0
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
