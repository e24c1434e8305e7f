"""ParaView snapshots: VTU unstructured grids of particles, bonds and wall planes, and PVD collections.

The VTU files are written by hand (XML, inline base64 binary, UInt64 headers, little endian,
no compression): readable by ParaView/VTK and by meshio, and valid with zero bonds. Bool data is
stored as UInt8 (0/1). Array names should carry their unit (`velocity_m_s`, `normal_force_n`).

Typical ParaView use: open `particles.pvd`, apply the "Point Gaussian" representation with
"Scale by array" = radius_m (or a Glyph filter, sphere, scale by radius_m, factor 2); docs/outputs.md.
"""

import base64
import math
import os
from xml.sax.saxutils import quoteattr

import numpy as np

from agglodem.errors import InputError
from agglodem.io.atomic import atomic_write_text

VTK_VERTEX, VTK_LINE, VTK_QUAD = 1, 3, 9

_VTK_TYPES = {
    "f4": "Float32", "f8": "Float64",
    "i1": "Int8", "i2": "Int16", "i4": "Int32", "i8": "Int64",
    "u1": "UInt8", "u2": "UInt16", "u4": "UInt32", "u8": "UInt64",
}


def write_particles_vtu(path, positions, radii, point_data: dict | None = None) -> None:
    """Write particles as vertex cells.

    positions:  (N, 3) particle centres [m].
    radii:      (N,) radii [m], stored as point data `radius_m`.
    point_data: name -> (N,) or (N, 3) array, e.g. velocity_m_s, contact_force_n.
    """
    points = _points(positions)
    n = len(points)
    data = {"radius_m": _check_data("radii", radii, n, "particles")}
    for name, arr in (point_data or {}).items():
        if name in data:
            raise InputError(f"point data name '{name}' is taken by the radii; rename it")
        data[name] = _check_data(name, arr, n, "particles")
    connectivity = np.arange(n, dtype=np.int64)
    _write_vtu(path, points, connectivity, np.arange(1, n + 1, dtype=np.int64), VTK_VERTEX,
               data, {})


def write_bonds_vtu(path, positions, bond_i, bond_j, cell_data: dict | None = None) -> None:
    """Write bonds (or contacts) as line cells between particle centres.

    positions: (N, 3) particle centres [m]; bond_i, bond_j: (n_bonds,) particle indices.
    cell_data: name -> (n_bonds,) or (n_bonds, 3) array, e.g. normal_force_n, tensile (bool).
    """
    points = _points(positions)
    bond_i, bond_j = np.asarray(bond_i), np.asarray(bond_j)
    integer = all(b.dtype.kind in "iu" or b.size == 0 for b in (bond_i, bond_j))
    if bond_i.ndim != 1 or bond_i.shape != bond_j.shape or not integer:
        raise InputError(
            f"bond_i and bond_j must be 1-D integer arrays of equal length, got "
            f"{bond_i.dtype} {bond_i.shape} and {bond_j.dtype} {bond_j.shape}"
        )
    n_bonds = len(bond_i)
    if n_bonds and (min(bond_i.min(), bond_j.min()) < 0
                    or max(bond_i.max(), bond_j.max()) >= len(points)):
        raise InputError(f"bond indices must lie in [0, {len(points)}) (the particles)")
    data = {name: _check_data(name, arr, n_bonds, "bonds")
            for name, arr in (cell_data or {}).items()}
    connectivity = np.column_stack([bond_i, bond_j]).astype(np.int64).ravel()
    offsets = np.arange(2, 2 * n_bonds + 1, 2, dtype=np.int64)
    _write_vtu(path, points, connectivity, offsets, VTK_LINE, {}, data)


def write_quads_vtu(path, corners, cell_data: dict | None = None) -> None:
    """Write flat quadrilaterals, e.g. a plane wall cut to a rectangle.

    corners:   (n_quads, 4, 3) corner points [m], in order round each quad (counter-clockwise
               seen from the side its normal points to).
    cell_data: name -> (n_quads,) or (n_quads, 3) array, e.g. force_n.
    """
    corners = np.asarray(corners)
    if corners.ndim != 3 or corners.shape[1:] != (4, 3) or corners.dtype.kind not in "iuf":
        raise InputError(f"corners must be a real array of shape (n_quads, 4, 3), got {corners.shape}")
    n_quads = corners.shape[0]
    data = {name: _check_data(name, arr, n_quads, "quads") for name, arr in (cell_data or {}).items()}
    points = _points(corners.reshape(-1, 3))
    offsets = np.arange(4, 4 * n_quads + 1, 4, dtype=np.int64)
    _write_vtu(path, points, np.arange(4 * n_quads, dtype=np.int64), offsets, VTK_QUAD, {}, data)


def write_pvd(path, entries) -> None:
    """Write a ParaView collection: entries is a list of (time_s, file name relative to path)."""
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
             "  <Collection>"]
    for time_s, filename in entries:
        time_s = float(time_s)
        if not math.isfinite(time_s):
            raise InputError(f"PVD entry {filename!r} has non-finite time {time_s}")
        filename = os.fspath(filename)
        if os.path.isabs(filename):
            raise InputError(
                f"PVD entry {filename!r} is absolute; give it relative to the .pvd's directory"
            )
        lines.append(f'    <DataSet timestep="{time_s!r}" group="" part="0" '
                     f"file={quoteattr(filename.replace(os.sep, '/'))}/>")
    lines += ["  </Collection>", "</VTKFile>", ""]
    atomic_write_text(path, "\n".join(lines))


# --- helpers -----------------------------------------------------------------------------


def _points(positions) -> np.ndarray:
    points = np.asarray(positions)
    if points.ndim != 2 or points.shape[1] != 3 or points.dtype.kind not in "iuf":
        raise InputError(f"positions must be a real array of shape (N, 3), got {points.shape}")
    return points.astype(np.float64)


def _check_data(name, arr, n, what) -> np.ndarray:
    arr = np.asarray(arr)
    if arr.dtype.kind == "b":
        arr = arr.astype(np.uint8)
    if arr.shape not in ((n,), (n, 3)) or arr.dtype.str[1:] not in _VTK_TYPES:
        raise InputError(
            f"data '{name}' for {n} {what} must be a real array of shape ({n},) or ({n}, 3), "
            f"got {arr.dtype} {arr.shape}"
        )
    return arr


def _data_array(arr, name=None) -> str:
    arr = np.ascontiguousarray(arr, dtype=arr.dtype.newbyteorder("<"))
    raw = arr.tobytes()
    payload = base64.b64encode(np.uint64(len(raw)).astype("<u8").tobytes() + raw).decode()
    name_attr = f" Name={quoteattr(name)}" if name else ""
    ncomp_attr = f' NumberOfComponents="{arr.shape[1]}"' if arr.ndim == 2 else ""
    return (f'<DataArray type="{_VTK_TYPES[arr.dtype.str[1:]]}"{name_attr}{ncomp_attr} '
            f'format="binary">{payload}</DataArray>')


def _write_vtu(path, points, connectivity, offsets, cell_type, point_data, cell_data) -> None:
    types = np.full(len(offsets), cell_type, dtype=np.uint8)
    parts = ['<?xml version="1.0"?>',
             '<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" '
             'header_type="UInt64">',
             "<UnstructuredGrid>",
             f'<Piece NumberOfPoints="{len(points)}" NumberOfCells="{len(offsets)}">',
             "<PointData>", *(_data_array(a, k) for k, a in point_data.items()), "</PointData>",
             "<CellData>", *(_data_array(a, k) for k, a in cell_data.items()), "</CellData>",
             "<Points>", _data_array(points), "</Points>",
             "<Cells>",
             _data_array(connectivity, "connectivity"),
             _data_array(offsets, "offsets"),
             _data_array(types, "types"),
             "</Cells>",
             "</Piece>", "</UnstructuredGrid>", "</VTKFile>", ""]
    atomic_write_text(path, "\n".join(parts))
