"""Time series of scalar observables, one HDF5 file (kind "timeseries") per run.

Each column is a 1-D dataset with a `units` attribute; rows are kept in memory and the whole
file is rewritten atomically on every flush (series are small, ~1e4 rows), so the file on disk
is always complete. Column names should carry their unit (`time_s`, `kinetic_energy_j`).
"""

from typing import NamedTuple

import numpy as np

from agglodem.errors import InputError
from agglodem.io.atomic import check_writable_parent
from agglodem.io.hdf5_state import read_state, read_header, write_state

KIND = "timeseries"


class TimeSeries(NamedTuple):
    """A time series read back: columns {name: 1-D array}, units {name: unit}, attrs."""

    columns: dict
    units: dict
    attrs: dict


class TimeSeriesWriter:
    """Accumulate rows of scalars and write them to `path` on `flush()` / `close()`.

    columns:     name -> unit ("s", "J", "1", ...), in the order they are stored.
    attrs:       run metadata stored with the series (see `write_state` for allowed types).
    flush_every: if given, flush automatically every that many appended rows.

    Use as a context manager: the rows collected so far are written on exit, also when the
    run raised (the series up to a failure is kept).
    """

    def __init__(self, path, columns: dict, attrs: dict | None = None,
                 flush_every: int | None = None):
        if not columns:
            raise InputError("a time series needs at least one column: columns={'time_s': 's'}")
        for name, unit in columns.items():
            if not isinstance(name, str) or not name or "/" in name:
                raise InputError(f"column names must be non-empty str without '/', got {name!r}")
            if not isinstance(unit, str):
                raise InputError(f"unit of column '{name}' must be a str such as 's', got {unit!r}")
        if flush_every is not None and flush_every < 1:
            raise InputError(f"flush_every must be a positive number of rows, got {flush_every}")
        self.path = check_writable_parent(path)
        self.units = dict(columns)
        self.attrs = dict(attrs or {})
        self.flush_every = flush_every
        self._rows = {name: [] for name in self.units}
        self._unflushed = 0
        self._closed = False

    def __len__(self) -> int:
        return len(next(iter(self._rows.values())))

    def append(self, **values) -> None:
        """Add one row; every column must be given exactly once, as a real scalar."""
        if self._closed:
            raise InputError(f"time series {self.path} is closed; open a new writer to append")
        missing = [c for c in self.units if c not in values]
        unknown = [c for c in values if c not in self.units]
        if missing or unknown:
            raise InputError(
                f"row for {self.path.name}: missing columns {missing}, unknown columns {unknown}"
            )
        for name, value in values.items():
            if np.ndim(value) != 0 or np.asarray(value).dtype.kind not in "biuf":
                raise InputError(f"column '{name}' takes a real scalar, got {value!r}")
        for name in self.units:
            self._rows[name].append(values[name])
        self._unflushed += 1
        if self.flush_every is not None and self._unflushed >= self.flush_every:
            self.flush()

    def flush(self) -> None:
        """Write all rows so far to `path` (atomically, replacing the previous file)."""
        arrays = {name: np.asarray(rows, dtype=None if rows else np.float64)
                  for name, rows in self._rows.items()}
        write_state(self.path, KIND, arrays, attrs=self.attrs, units=self.units)
        self._unflushed = 0

    def close(self) -> None:
        """Flush and refuse further rows. Calling it again does nothing."""
        if not self._closed:
            self.flush()
            self._closed = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def read_timeseries(path) -> TimeSeries:
    """Read a file written by TimeSeriesWriter: (columns, units, attrs)."""
    arrays, attrs, _ = read_state(path, KIND)
    units = read_header(path)["units"]
    return TimeSeries(arrays, {name: units[name] for name in arrays}, attrs)
