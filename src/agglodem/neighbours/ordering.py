"""A spatial order of particles (Morton / Z-order), for memory locality.

Particles numbered along a Z-order curve have their neighbours at nearby indices,
so the pair loop's reads of particle j and the per-particle gather touch memory
mostly in sequence, and each core mostly reads particles its own half of the
kicks wrote. LAMMPS sorts its atoms spatially for the same reason (atom_modify
sort, on by default). Renumbering particles changes only the order in which pair
terms are summed (each pair's force is computed by the same operations, mirrored
exactly when i and j swap), i.e. results at the rounding level.
"""

import numpy as np

#: Bits per axis of the Z-order key (3 x 21 = 63 bits): 2 million cells per axis.
MORTON_BITS = 21


def _spread_bits(q):
    """Insert two zero bits between the bits of each 21-bit integer in q (uint64)."""
    q = q & np.uint64(0x1FFFFF)
    q = (q | (q << np.uint64(32))) & np.uint64(0x1F00000000FFFF)
    q = (q | (q << np.uint64(16))) & np.uint64(0x1F0000FF0000FF)
    q = (q | (q << np.uint64(8))) & np.uint64(0x100F00F00F00F00F)
    q = (q | (q << np.uint64(4))) & np.uint64(0x10C30C30C30C30C3)
    q = (q | (q << np.uint64(2))) & np.uint64(0x1249249249249249)
    return q


def spatial_order(positions):
    """Permutation that numbers the (N, 3) positions [m] along a Z-order curve of their bounding box.

    Ties (the same cell of the 2^21 grid) keep their input order. Returns int64 indices:
    positions[order] is the renumbered set.
    """
    x = np.asarray(positions, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"positions must have shape (N, 3), got {x.shape}")
    if x.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    lo, hi = x.min(axis=0), x.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    cells = np.floor((x - lo) / span * (2**MORTON_BITS - 1)).astype(np.uint64)
    key = (_spread_bits(cells[:, 0]) | (_spread_bits(cells[:, 1]) << np.uint64(1))
           | (_spread_bits(cells[:, 2]) << np.uint64(2)))
    return np.argsort(key, kind="stable").astype(np.int64)
