"""Checkpoints: HDF5 state files (kind "checkpoint") that reload bit-exact, with rotation.

`save_checkpoint(path, ...)` writes the new checkpoint under a temporary name; once it is
complete, the current `path` becomes `<name>.prev` (hard link, or copy where links are not
supported) and the new file is renamed onto `path`. At every instant `path` is a complete
checkpoint (old or new), and `<name>.prev` is the one before it.
"""

import contextlib
import os
import shutil
from pathlib import Path

from agglodem.io.atomic import atomic_path
from agglodem.io.hdf5_state import read_state, write_state

KIND = "checkpoint"


def previous_checkpoint_path(path) -> Path:
    """The path `<name>.prev` where the checkpoint before `path` is kept."""
    path = Path(path)
    return path.with_name(path.name + ".prev")


def save_checkpoint(path, arrays: dict, attrs: dict | None = None, *,
                    units: dict | None = None, groups: dict | None = None) -> None:
    """Write a checkpoint to `path`, keeping the one it replaces as `<name>.prev`.

    arrays, attrs, units, groups: as for `agglodem.io.hdf5_state.write_state` (names listed in
    DEFAULT_UNITS, e.g. positions [m] and velocities [m/s], need no entry in `units`).
    """
    path = Path(path)
    with atomic_path(path) as tmp:
        write_state(tmp, KIND, arrays, attrs=attrs, units=units, groups=groups)
        if path.exists():
            _keep_previous(path)


def load_checkpoint(path):
    """Read a checkpoint: (arrays, attrs, groups), bit-exact as saved."""
    return read_state(path, KIND)


def _keep_previous(path: Path) -> None:
    with atomic_path(previous_checkpoint_path(path)) as tmp:
        try:
            os.link(path, tmp)
        except OSError:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
            shutil.copy2(path, tmp)
