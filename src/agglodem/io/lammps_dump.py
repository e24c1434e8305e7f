"""LAMMPS text dumps ("dump atom/custom" format), one frame per file: OVITO and other LAMMPS tools read them.

A frame is, as LAMMPS writes it with `dump_modify time yes`:

    ITEM: TIME
    <simulated time>
    ITEM: TIMESTEP
    <step>
    ITEM: NUMBER OF ATOMS
    <N>
    ITEM: BOX BOUNDS ss ss ss
    <xlo> <xhi>
    <ylo> <yhi>
    <zlo> <zhi>
    ITEM: ATOMS <column names>
    <one line per atom>

The numbers are in SI units (LAMMPS `units si`): m, s, m/s, rad/s, N, N m. Integer columns
(the names in `columns` whose arrays are integer or bool) are written as integers, the others
with 9 significant digits. The box flags "ss" (shrink-wrapped, not periodic) say the box is
the bounds of the particles, not a periodic cell.
"""

import io

import numpy as np

from agglodem.errors import InputError
from agglodem.io.atomic import atomic_write_text

#: Significant digits of the real columns (positions of 1e-5 m to 1e-14 m).
DIGITS = 9


def write_lammps_dump(path, *, step: int, time_s: float, box_lo, box_hi, columns: dict,
                      boundary: str = "ss ss ss") -> None:
    """Write one frame as a LAMMPS text dump, atomically.

    step: the time step number (ITEM: TIMESTEP); time_s: simulated time [s] (ITEM: TIME);
    box_lo, box_hi: (3,) box bounds [m]; columns: name -> (N,) array, in the order of the
    ATOMS line (LAMMPS names such as id, type, x, vx, radius, omegax, fx, tqx are what OVITO
    maps to its own properties); boundary: the BOX BOUNDS flags.
    """
    lo, hi = np.asarray(box_lo, dtype=np.float64), np.asarray(box_hi, dtype=np.float64)
    if lo.shape != (3,) or hi.shape != (3,) or not np.all(np.isfinite(lo) & np.isfinite(hi)) or np.any(hi < lo):
        raise InputError(f"box bounds must be three finite lo <= hi pairs, got lo {box_lo!r}, hi {box_hi!r}")
    if not columns:
        raise InputError("a LAMMPS dump needs at least one column (e.g. id)")
    names = list(columns)
    bad = [name for name in names if not name or any(c.isspace() for c in name)]
    if bad:
        raise InputError(f"LAMMPS dump column names must be non-empty words without spaces, got {bad}")
    arrays = [np.asarray(columns[name]) for name in names]
    n = arrays[0].shape[0] if arrays[0].ndim == 1 else -1
    for name, arr in zip(names, arrays):
        if arr.shape != (n,) or arr.dtype.kind not in "biuf":
            raise InputError(f"LAMMPS dump column {name!r} must be a real array of shape ({n},), "
                             f"got {arr.dtype} {arr.shape}")
    table = np.empty((n, len(names)), dtype=object)
    formats = []
    for c, arr in enumerate(arrays):
        integer = arr.dtype.kind in "biu"
        table[:, c] = arr.astype(np.int64) if integer else arr.astype(np.float64)
        formats.append("%d" if integer else f"%.{DIGITS}g")
    text = io.StringIO()
    text.write(f"ITEM: TIME\n{float(time_s)!r}\nITEM: TIMESTEP\n{int(step)}\nITEM: NUMBER OF ATOMS\n{n}\n")
    text.write(f"ITEM: BOX BOUNDS {boundary}\n")
    for d in range(3):
        text.write(f"{float(lo[d])!r} {float(hi[d])!r}\n")
    text.write("ITEM: ATOMS " + " ".join(names) + "\n")
    if n:
        np.savetxt(text, table, fmt=formats, delimiter=" ")
    atomic_write_text(path, text.getvalue())


__all__ = ["DIGITS", "write_lammps_dump"]
