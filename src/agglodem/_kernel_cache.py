"""Numba's on-disk cache, keyed to every package module a kernel's module imports.

Numba keys a cached function to its own source file only, yet a kernel carries
the machine code of what it calls or inlines from other modules (the stepper's
pair loop holds the contact laws, its rebuild the neighbour list). Edit a law
alone, or upgrade so that only its file changes, and the cached stepper runs the
old law without a word. Here the key of a kernel in the package is a hash of its
module and of every module of the package it imports, directly or through others
(found by reading the import statements, not by importing). Editing the CLI or
the plots invalidates no kernel; editing a contact law invalidates every kernel
that can reach it.

It works through numba's cache locators (`CacheImpl._locator_classes`): each
locator numba would use gets a subclass that answers only for the package's
files and stamps them this way; where a cache lives is unchanged. Setting
NUMBA_CACHE_LOCATOR_CLASSES bypasses it, as it bypasses numba's own list. Where
a numba release lacks these internals, caches fall back to numba's own keys,
with a warning.
"""

import ast
import functools
import hashlib
import warnings
from pathlib import Path

from numba.core import caching

_CacheImpl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)
_SourceBacked = getattr(caching, "_SourceFileBackedLocatorMixin", None)
_installed: set[Path] = set()


def _module_file(directory: Path, dotted: str) -> Path | None:
    """The file of module `dotted` (a.b.c) below `directory`: a/b/c.py or a/b/c/__init__.py."""
    base = directory.joinpath(*dotted.split(".")) if dotted else directory
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def package_imports(path: Path, package_dir: Path) -> set[Path]:
    """Files of the package at `package_dir` that the module at `path` imports directly.

    Relative imports (`from .x import y`, `from .. import x`) and absolute ones by
    the package's name. A package's `__init__.py` counts where names are imported
    from the package itself, not where Python merely runs it on the way to a
    submodule: a kernel's machine code depends only on the names it can reach.
    """
    package_dir = package_dir.resolve()
    found = set()

    def add(dotted_from_root: str) -> None:
        hit = _module_file(package_dir, dotted_from_root)
        if hit is not None:
            found.add(hit.resolve())

    here = path.resolve().parent.relative_to(package_dir).parts
    for node in ast.walk(ast.parse(path.read_bytes(), filename=str(path))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                if node.level - 1 > len(here):
                    continue  # above the package: not ours
                prefix = here[:len(here) - (node.level - 1)]
                target = ".".join([*prefix, *([node.module] if node.module else [])])
            elif node.module and node.module.partition(".")[0] == package_dir.name:
                target = node.module.partition(".")[2]
            else:
                continue
            add(target)
            for alias in node.names:  # `from . import x` imports the module x; a function name finds no file
                add(f"{target}.{alias.name}" if target else alias.name)
        elif isinstance(node, ast.Import):
            for alias in node.names:
                head, _, rest = alias.name.partition(".")
                if head == package_dir.name:
                    add(rest)
    found.discard(path.resolve())
    return found


@functools.lru_cache(maxsize=None)
def _closure(path: Path, package_dir: Path) -> tuple[Path, ...]:
    """The module at `path` and every package module it imports, directly or not, sorted."""
    seen = {path}
    todo = [path]
    while todo:
        for dep in package_imports(todo.pop(), package_dir):
            if dep not in seen:
                seen.add(dep)
                todo.append(dep)
    return tuple(sorted(seen))


def source_stamp(path: Path, package_dir: Path) -> bytes:
    """SHA-256 of the module at `path` and of every package module it imports (paths and contents)."""
    package_dir = package_dir.resolve()
    files = _closure(path.resolve(), package_dir)
    stats = ((f, f.stat()) for f in files)
    return _hash_files(package_dir, tuple((f, st.st_mtime_ns, st.st_size) for f, st in stats))


@functools.lru_cache(maxsize=None)
def _hash_files(package_dir: Path, files: tuple) -> bytes:
    """Hash of (path, contents) of `files`; memoised on their mtimes and sizes, as numba does."""
    digest = hashlib.sha256()
    for file, _, _ in files:
        digest.update(str(file.relative_to(package_dir)).encode() + b"\0")
        digest.update(file.read_bytes() + b"\0")
    return digest.digest()


def key_cache_to_imports(package_dir: Path) -> None:
    """Stamp numba's cache of every function defined in the package at `package_dir` by `source_stamp`.

    Must run before the package's kernels are decorated (a locator is chosen then);
    calling it again for the same package does nothing.
    """
    package_dir = Path(package_dir).resolve()
    if package_dir in _installed:
        return
    if _CacheImpl is None or _SourceBacked is None or not hasattr(_CacheImpl, "_locator_classes"):
        warnings.warn("this numba has no cache locator list: kernels are cached by their own file only; "
                      "after editing a module, delete the __pycache__/*.nbi and *.nbc files", stacklevel=2)
        return
    keyed = [_keyed_locator(base, package_dir) for base in _CacheImpl._locator_classes
             if issubclass(base, _SourceBacked)]
    _CacheImpl._locator_classes[:0] = keyed
    _installed.add(package_dir)


def _keyed_locator(base: type, package_dir: Path) -> type:
    """A subclass of numba's locator `base` for the package's files, with `source_stamp` as the stamp."""

    class Keyed(base):
        @classmethod
        def from_function(cls, py_func, py_file):
            if not Path(py_file).resolve().is_relative_to(package_dir):
                return None  # not ours: numba's own locators decide
            return super().from_function(py_func, py_file)

        def get_source_stamp(self):
            return source_stamp(Path(self._py_file), package_dir)

    Keyed.__name__ = Keyed.__qualname__ = f"ImportKeyed{base.__name__}"
    return Keyed
