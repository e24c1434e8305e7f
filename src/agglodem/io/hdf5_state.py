"""Versioned HDF5 container for particle states (agglomerates, checkpoints, time series).

Layout of a file (FORMAT_VERSION 1):

- root attributes `agglodem_kind` (e.g. "agglomerate", "checkpoint"), `agglodem_format_version`
  (int), `agglodem_version`, `created_utc` (ISO 8601), `agglodem_json_attrs` (names of the user
  attributes stored as JSON strings), then the user attributes;
- one dataset per root array, and one HDF5 group per entry of `groups` holding its arrays;
- every dataset has a `units` attribute (e.g. "m", "m/s", "rad/s", "1" for counts and flags).

Arrays are stored uncompressed with their dtype, so they read back bit-exact (NaN payloads and
-0.0 included). Scalar and array attributes are stored natively; dicts, lists, tuples and None
are stored as JSON strings and come back as dicts/lists (tuples become lists; NaN and inf are
kept). Datasets and attributes keep their insertion order.

A dataset named `history_f` or `history_i` (at the root or in a group) is the per-contact
history of `agglodem.physics.contact.history`: it must have the documented shape and dtype, gets a
`columns` attribute (and `column_units` for `history_f`), and its columns are checked on read.
"""

import contextlib
import json
from datetime import datetime, timezone
from pathlib import Path

import h5py
import numpy as np

from agglodem import __version__
from agglodem.errors import FileFormatError, InputError
from agglodem.io.atomic import atomic_path, to_jsonable
from agglodem.physics.contact.history import FLOAT_COLUMNS, INT_COLUMNS, N_FLOAT, N_INT

FORMAT_VERSION = 1
_RESERVED = "agglodem_"
_RESERVED_ATTRS = ("created_utc",)

#: Units of the `history_f` columns (FLOAT_COLUMNS order).
HISTORY_F_COLUMN_UNITS = ("N", "N", "N", "1", "1", "1", "N", "N", "N", "1")
assert len(HISTORY_F_COLUMN_UNITS) == N_FLOAT

#: Units used when `units` does not name a dataset; any other dataset needs an explicit unit.
DEFAULT_UNITS = {
    "positions": "m",
    "velocities": "m/s",
    "angular_velocities": "rad/s",
    "spins": "rad/s",
    "radii": "m",
    "masses": "kg",
    "forces": "N",
    "torques": "N m",
    "pairs": "1",
    "history_f": "mixed (see column_units)",
    "history_i": "1",
}

# name -> (columns, dtype, column_units)
_HISTORY = {
    "history_f": (FLOAT_COLUMNS, np.dtype(np.float64), HISTORY_F_COLUMN_UNITS),
    "history_i": (INT_COLUMNS, np.dtype(np.int64), None),
}
assert len(FLOAT_COLUMNS) == N_FLOAT and len(INT_COLUMNS) == N_INT


def write_state(path, kind: str, arrays: dict, attrs: dict | None = None,
                units: dict | None = None, groups: dict | None = None) -> None:
    """Write an agglodem HDF5 file atomically.

    path:   output file (the parent directory must exist).
    kind:   what the file holds, e.g. "agglomerate" or "checkpoint"; `read_state` checks it.
    arrays: name -> numpy array (numeric or bool), stored as root datasets.
    attrs:  name -> str, bool, int, float, numpy scalar/array, or dict/list (stored as JSON).
    units:  dataset -> unit string; keys are "name" for root arrays and "group/name" for
            arrays in groups. Names in DEFAULT_UNITS may be left out; others must be given
            ("1" for dimensionless).
    groups: group name -> {name -> array}, stored as HDF5 groups (e.g. "contacts").
    """
    if not isinstance(kind, str) or not kind:
        raise InputError(f"kind must be a non-empty str such as 'agglomerate', got {kind!r}")
    attrs = dict(attrs or {})
    units = dict(units or {})
    groups = dict(groups or {})
    tree = {"": _check_arrays(arrays, "arrays")}
    for gname, garrays in groups.items():
        _check_name(gname, "group")
        if gname in tree[""]:
            raise InputError(f"'{gname}' is both an array and a group; rename one of them")
        tree[gname] = _check_arrays(garrays, f"group '{gname}'")
    unknown = sorted(set(units) - {_join(g, n) for g, d in tree.items() for n in d})
    if unknown:
        raise InputError(f"units given for datasets that are not written: {unknown}")
    for gname, garrays in tree.items():
        for name in garrays:
            dpath = _join(gname, name)
            units.setdefault(dpath, DEFAULT_UNITS.get(name))
            if not isinstance(units[dpath], str):
                raise InputError(
                    f"no unit for dataset '{dpath}'; pass units={{'{dpath}': 'm'}} "
                    "(or the right unit; '1' if dimensionless)"
                )

    plain, json_attrs = _encode_attrs(attrs)
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w", track_order=True) as f:
            f.attrs["agglodem_kind"] = kind
            f.attrs["agglodem_format_version"] = np.int64(FORMAT_VERSION)
            f.attrs["agglodem_version"] = __version__
            f.attrs["created_utc"] = datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
            f.attrs["agglodem_json_attrs"] = json.dumps(sorted(json_attrs))
            for key, value in plain.items():
                f.attrs[key] = value
            for gname, garrays in tree.items():
                node = f if gname == "" else f.create_group(gname, track_order=True)
                for name, arr in garrays.items():
                    ds = node.create_dataset(name, data=arr)
                    ds.attrs["units"] = units[_join(gname, name)]
                    if name in _HISTORY:
                        columns, _, column_units = _HISTORY[name]
                        ds.attrs["columns"] = list(columns)
                        if column_units is not None:
                            ds.attrs["column_units"] = list(column_units)


def read_state(path, kind: str):
    """Read an agglodem HDF5 file of the given kind.

    Returns (arrays, attrs, groups): arrays {name: ndarray}, the user attributes (JSON ones
    restored as dicts/lists, scalars as Python scalars), and groups {name: {name: ndarray}}.
    Units are available from `read_header`.

    Raises InputError if the file does not exist, FileFormatError if it is not an agglodem
    HDF5 file of this kind and of a format version this agglodem reads.
    """
    with _open(path, kind) as f:
        arrays, groups = {}, {}
        for name, node in f.items():
            if isinstance(node, h5py.Group):
                groups[name] = {}
                for dname, ds in node.items():
                    if not isinstance(ds, h5py.Dataset):
                        raise FileFormatError(f"{path}: unexpected nested group '{name}/{dname}'")
                    groups[name][dname] = _read_dataset(path, ds)
            else:
                arrays[name] = _read_dataset(path, node)
        return arrays, _decode_attrs(f.attrs), groups


def read_header(path) -> dict:
    """Return the bookkeeping of any agglodem HDF5 file without reading its arrays.

    Keys: kind, format_version, agglodem_version, created_utc, units {dataset path: unit}.
    """
    with _open(path, None) as f:
        units = {}

        def collect(name, node):
            if isinstance(node, h5py.Dataset):
                units[name] = _str_attr(node, "units")

        f.visititems(collect)
        return {
            "kind": _str_attr(f, "agglodem_kind"),
            "format_version": int(f.attrs["agglodem_format_version"]),
            "agglodem_version": _str_attr(f, "agglodem_version"),
            "created_utc": _str_attr(f, "created_utc"),
            "units": units,
        }


# --- helpers -----------------------------------------------------------------------------


def _join(group: str, name: str) -> str:
    return f"{group}/{name}" if group else name


def _check_name(name, what: str) -> None:
    if not isinstance(name, str) or not name or "/" in name or name in (".", ".."):
        raise InputError(f"{what} name must be a non-empty str without '/', got {name!r}")


def _check_arrays(arrays, where: str) -> dict:
    if not isinstance(arrays, dict):
        raise InputError(f"{where} must be a dict of name -> numpy array, got {type(arrays)}")
    out = {}
    for name, value in arrays.items():
        _check_name(name, f"array in {where}")
        arr = np.ascontiguousarray(value)
        if arr.dtype.kind not in "biufc":
            raise InputError(
                f"array '{name}' in {where} has dtype {arr.dtype}; only numeric or bool arrays "
                "are stored (put strings in attrs)"
            )
        if name in _HISTORY:
            columns, dtype, _ = _HISTORY[name]
            if arr.ndim != 2 or arr.shape[1] != len(columns) or arr.dtype != dtype:
                raise InputError(
                    f"'{name}' must be a {dtype} array of shape (n_contacts, {len(columns)}) "
                    f"(columns {columns}), got {arr.dtype} {arr.shape}"
                )
        out[name] = arr
    return out


def _encode_attrs(attrs: dict):
    plain, json_attrs = {}, []
    for key, value in attrs.items():
        if not isinstance(key, str) or not key:
            raise InputError(f"attribute names must be non-empty str, got {key!r}")
        if key.startswith(_RESERVED) or key in _RESERVED_ATTRS:
            raise InputError(f"attribute name '{key}' is reserved by agglodem; rename it")
        if value is None or isinstance(value, (dict, list, tuple)):
            plain[key] = json.dumps(to_jsonable(value, nan_to_null=False))
            json_attrs.append(key)
        elif isinstance(value, (str, bool, int, float, np.generic)):
            plain[key] = value
        elif isinstance(value, np.ndarray) and value.dtype.kind in "biufc":
            plain[key] = value
        else:
            raise InputError(
                f"attribute '{key}' is a {type(value).__name__}; give a str, number, "
                "numeric array, or a dict/list (stored as JSON)"
            )
    return plain, json_attrs


def _decode_attrs(h5attrs) -> dict:
    json_names = set(json.loads(h5attrs.get("agglodem_json_attrs", "[]")))
    out = {}
    for key, value in h5attrs.items():
        if key.startswith(_RESERVED) or key in _RESERVED_ATTRS:
            continue
        if key in json_names:
            out[key] = json.loads(value)
        elif isinstance(value, np.generic):
            out[key] = value.item()
        else:
            out[key] = value
    return out


def _read_dataset(path, ds) -> np.ndarray:
    name = ds.name.rsplit("/", 1)[-1]
    if name in _HISTORY:
        expected = _HISTORY[name][0]
        found = tuple(str(c) for c in ds.attrs.get("columns", ()))
        if found != tuple(expected):
            raise FileFormatError(
                f"{path}: dataset '{ds.name}' has columns {found}, but this agglodem expects "
                f"{tuple(expected)} (agglodem.physics.contact.history); it was written with another "
                "contact-history layout"
            )
    return np.asarray(ds[()])


def _str_attr(obj, key):
    value = obj.attrs.get(key)
    return value.decode() if isinstance(value, bytes) else value


@contextlib.contextmanager
def _open(path, kind):
    """Open an agglodem HDF5 file for reading, checking kind (None: any) and format version."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"no such file: {path}")
    if path.is_dir():
        raise InputError(f"{path} is a directory; give the path of an agglodem .h5 file")
    expected = f"an agglodem '{kind}' file" if kind else "an agglodem file"
    if not h5py.is_hdf5(path):
        raise FileFormatError(f"{path} is not an HDF5 file; expected {expected}")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise FileFormatError(_incomplete(path, kind, exc)) from exc
    with f:
        found_kind = _str_attr(f, "agglodem_kind")
        version = f.attrs.get("agglodem_format_version")
        if found_kind is None or version is None:
            raise FileFormatError(
                f"{path} is an HDF5 file without agglodem_kind / agglodem_format_version "
                f"attributes; expected {expected}"
            )
        if kind is not None and found_kind != kind:
            raise FileFormatError(f"{path} holds a '{found_kind}', expected {expected}")
        if not isinstance(version, np.integer) or version < 1:
            raise FileFormatError(f"{path} has an invalid agglodem format version {version!r}")
        if version > FORMAT_VERSION:
            raise FileFormatError(
                f"{path} has agglodem format version {version} (written by agglodem "
                f"{_str_attr(f, 'agglodem_version')}); this agglodem {__version__} reads "
                f"versions up to {FORMAT_VERSION}: upgrade agglodem to read it"
            )
        try:
            yield f
        except OSError as exc:  # a dataset or attribute beyond where the file was cut
            raise FileFormatError(_incomplete(path, kind, exc)) from exc


#: What to do about a damaged file, by kind.
_REMAKE = {"agglomerate": "rebuild it with `agglodem build` or copy it again",
           "checkpoint": "continue from checkpoint.h5.prev (rename it) or rerun with --overwrite"}


def _incomplete(path, kind, exc) -> str:
    """One line: `path` is not a complete file of `kind` (HDF5's reason), and what to do."""
    reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    inner = reason[reason.find("(") + 1:reason.rfind(")")] if "(" in reason and reason.endswith(")") else reason
    what = f"{kind} file" if kind else "agglodem file"
    return (f"{path} is not a complete {what} (HDF5: {inner}): it was cut short or damaged; "
            f"{_REMAKE.get(kind, 'write it again')}")
