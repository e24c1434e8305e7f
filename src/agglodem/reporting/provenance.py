"""Where a report comes from: the versions of agglodem and of what it runs on, the git commit of
an agglodem source checkout, the machine and the time."""

from __future__ import annotations

import datetime
import os
import importlib.metadata
import platform
import subprocess
from pathlib import Path

#: Packages whose versions decide or draw the results, in the order a report lists them.
PACKAGES = ("numpy", "numba", "scipy", "pandas", "h5py", "matplotlib", "dask", "distributed")


def package_version(name: str) -> str:
    """The installed version of distribution `name`, or "not installed"."""
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def git_commit(package_dir=None) -> str | None:
    """The commit of the git checkout agglodem runs from ("<hash>", "+ uncommitted changes" where
    tracked files differ), or None where agglodem is an installed copy or git is missing."""
    from .. import __file__ as package_file

    package_dir = Path(package_dir or Path(package_file).parent).resolve()

    def git(*args):
        return subprocess.run(["git", "-C", str(package_dir), *args], capture_output=True, text=True, timeout=10,
                              check=True).stdout.strip()

    try:
        top = Path(git("rev-parse", "--show-toplevel")).resolve()
        if package_dir not in (top / "src" / "agglodem", top / "agglodem"):
            return None  # a checkout of something else that holds an installed agglodem
        commit = git("rev-parse", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.SubprocessError):
        return None
    return commit + (" + uncommitted changes" if dirty else "")


def versions() -> dict:
    """{what: version} of agglodem, Python, the packages of `PACKAGES` and the git commit."""
    from .. import __version__

    out = {"agglodem": __version__, "agglodem git commit": git_commit() or "– (not a git checkout)",
           "Python": f"{platform.python_version()} ({platform.python_implementation()})"}
    out.update({name: package_version(name) for name in PACKAGES})
    return out


def machine() -> dict:
    """{what: value} of the machine and the time a report is written on."""
    now = datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0)
    return {"written": now.isoformat().replace("+00:00", " UTC"), "host": platform.node() or "–",
            "platform": platform.platform(), "CPU cores": str(os.cpu_count() or "–")}


__all__ = ["PACKAGES", "git_commit", "machine", "package_version", "versions"]
