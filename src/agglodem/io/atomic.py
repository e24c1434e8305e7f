"""Atomic file writes: write under a temporary name in the same directory, then rename.

A reader therefore sees either the previous complete file or the new complete file, never a
partial one. An interrupted write leaves at most a hidden `.{name}.tmp-{pid}-{random}` file.
"""

import contextlib
import json
import math
import os
import secrets
from pathlib import Path

import numpy as np

from agglodem.errors import InputError


def check_writable_parent(path) -> Path:
    """Return `path` as a Path; raise InputError if a file cannot be created there."""
    path = Path(path)
    parent = path.parent
    if not parent.is_dir():
        what = "is not a directory" if parent.exists() else "does not exist"
        raise InputError(
            f"cannot write {path}: directory {parent} {what}; create it or choose another path"
        )
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(
            f"cannot write {path}: directory {parent} is not writable; "
            "change its permissions or choose another path"
        )
    if path.is_dir():
        raise InputError(f"cannot write {path}: it is a directory; give a file name")
    return path


def _fsync_dir(directory: Path) -> None:
    """Make a rename durable (POSIX); silently skipped where directories cannot be opened."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path next to `path`; on success rename it onto `path`.

    The body must create the file at the yielded path (and close it). On normal exit the file
    is flushed to disk and renamed with `os.replace` (atomic on POSIX and Windows); if the body
    raises, the temporary file is deleted and `path` is left untouched.
    """
    path = check_writable_parent(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}")
    try:
        yield tmp
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    _fsync_dir(path.parent)


def atomic_write_text(path, text: str, encoding: str = "utf-8") -> None:
    """Write `text` to `path` atomically."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding=encoding, newline="") as f:
            f.write(text)


def to_jsonable(obj, nan_to_null: bool = True):
    """Convert numpy scalars/arrays, tuples and Paths into plain JSON types.

    With `nan_to_null`, non-finite floats (NaN, +-inf) become None (strict JSON has no NaN).
    """
    if isinstance(obj, dict):
        return {_json_key(k): to_jsonable(v, nan_to_null) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v, nan_to_null) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist(), nan_to_null)
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item(), nan_to_null)
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if isinstance(obj, float) and nan_to_null and not math.isfinite(obj):
        return None
    if obj is None or isinstance(obj, (str, bool, int, float)):
        return obj
    raise InputError(
        f"cannot store a {type(obj).__name__} in JSON ({obj!r}); "
        "convert it to a str, number, list or dict"
    )


def _json_key(key):
    key = key.item() if isinstance(key, np.generic) else key
    if not isinstance(key, (str, int, float, bool)) and key is not None:
        raise InputError(f"JSON object keys must be str or numbers, got {key!r}")
    return key


def atomic_write_json(path, obj) -> None:
    """Write `obj` as strict JSON (indent 2, sorted keys, NaN/inf -> null) atomically."""
    text = json.dumps(to_jsonable(obj), indent=2, sort_keys=True, allow_nan=False)
    atomic_write_text(path, text + "\n")
