"""A study's results kept apart from its folder: the finished points' small files, and back.

A full-scale study is hours of compute; its folder (snapshots, end states, agglomerates) is
gigabytes and may live on a scratch disk that does not last. The archive keeps what the
study's table and figures are made from, for each finished point:

  ARCHIVE/study.toml                the study (the archive holds points of this study only)
  ARCHIVE/points/<point>/           summary.json, config.json, run.toml, fragments.csv.gz

a few kB a point (up to ~0.4 MB where an agglomerate shattered into thousands of fragments).
`restore_archive` puts those points into a study folder as finished points (summary.json and
no checkpoint, `study_folder.is_finished`), the same bytes as the study wrote, so that
`agglodem study` run there skips them and runs the rest, and `agglodem plot` draws every
point. What the archive leaves out (time series, snapshots, end states) a point's run.toml
makes again, bit for bit, with the study's agglomerate:
`agglodem impact AGGLOMERATE --config run.toml --output NEW`.
"""

from __future__ import annotations

import gzip
import os
import secrets
import shutil
from pathlib import Path

from ..errors import InputError
from .study_folder import open_output, point_dir, read_point_summary, study_differences
from .study_schema import load_study

#: The files of a finished point that an archive keeps (summary.json first: it marks a point).
ARCHIVED_FILES = ("summary.json", "config.json", "run.toml", "fragments.csv")
#: Kept gzipped in the archive (a shattered point's fragments.csv is ~1 MB of text, ~0.4 MB so).
COMPRESSED = ("fragments.csv",)


def _archived_name(name: str) -> str:
    return name + ".gz" if name in COMPRESSED else name


def _point_files(run_dir: Path) -> dict[str, bytes]:
    """A point folder's ARCHIVED_FILES as the archive holds them (compressed ones gzipped, with no
    time stamp, so that the same file gives the same bytes)."""
    out = {}
    for name in ARCHIVED_FILES:
        if (run_dir / name).is_file():
            data = (run_dir / name).read_bytes()
            out[_archived_name(name)] = gzip.compress(data, mtime=0) if name in COMPRESSED else data
    return out


def _archive_files(point_archive: Path) -> dict[str, bytes]:
    """An archived point's files as the point folder held them (gunzipped)."""
    out = {}
    for name in ARCHIVED_FILES:
        path = point_archive / _archived_name(name)
        if path.is_file():
            out[name] = gzip.decompress(path.read_bytes()) if name in COMPRESSED else path.read_bytes()
    return out


def _write_folder(files: dict[str, bytes], target: Path) -> None:
    """Write `files` into the folder target, which appears whole (replacing an old one) or not at all."""
    staging = target.parent / f".{target.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}"
    staging.mkdir(parents=True)
    try:
        for name, data in files.items():
            (staging / name).write_bytes(data)
        old = None
        if target.exists():  # replaced by rename, so a reader never sees half of each
            old = target.parent / f".{target.name}.old-{os.getpid()}-{secrets.token_hex(4)}"
            target.rename(old)
        staging.rename(target)
        if old is not None:
            shutil.rmtree(old)
    finally:
        if staging.exists():
            shutil.rmtree(staging)


def _check_same_study(a, b, a_path, b_path) -> None:
    """InputError unless studies a and b (of folders a_path, b_path) differ in their axes at most."""
    diff = study_differences(a, b)
    if diff:
        raise InputError(f"{a_path} holds another study than {b_path} ({diff}); use a new folder for it")


def _archive_study(archive: Path):
    if not (archive / "study.toml").is_file():
        raise InputError(f"{archive} holds no study.toml: it is not a study archive (write one with "
                         "archive_study(STUDY_DIR, ARCHIVE))")
    return load_study(archive / "study.toml")


def archive_study(output, archive) -> list[str]:
    """Copy every finished point of the study folder OUTPUT into ARCHIVE; returns the points copied.

    ARCHIVE is created, or must hold the same study (as `agglodem study` reopening a folder:
    axes may differ; the archive keeps the study.toml whose points hold the other's); a point
    already archived is replaced when its files differ.
    """
    output, archive = Path(output), Path(archive)
    if not (output / "study.toml").is_file():
        raise InputError(f"{output} holds no study.toml: give the folder of `agglodem study --output`")
    study = load_study(output / "study.toml")
    if (archive / "study.toml").is_file():  # the same study; then keep the study.toml with every point
        kept = _archive_study(archive)
        _check_same_study(kept, study, archive, output)
        archived = {q.name for q in kept.points() if point_dir(archive, q).is_dir()}
        names = {q.name for q in study.points()}
        if not names <= {q.name for q in kept.points()}:
            if not archived <= names:
                raise InputError(f"{archive} holds points outside {output}'s axes and {output} points outside "
                                 f"the archive's: give the study axes that hold both, or another archive")
            open_output(study, archive)
    else:
        open_output(study, archive)
    copied = []
    for p in study.points():
        if read_point_summary(output, p) is None:  # unfinished (or checked to be this point's run)
            continue
        files, target = _point_files(point_dir(output, p)), point_dir(archive, p)
        if target.is_dir() and files == {f.name: f.read_bytes() for f in target.iterdir() if f.is_file()}:
            continue
        _write_folder(files, target)
        copied.append(p.name)
    return copied


def restore_archive(archive, output) -> list[str]:
    """Put the archived points of ARCHIVE into the study folder OUTPUT as finished points.

    OUTPUT is created, or must hold the same study. A point OUTPUT already has, finished or with
    a checkpoint, is left as it is. Returns the points restored.
    """
    archive, output = Path(archive), Path(output)
    archived = _archive_study(archive)
    if (output / "study.toml").is_file():  # keep the folder's axes; what decides a result must match
        _check_same_study(archived, load_study(output / "study.toml"), archive, output)
    else:
        open_output(archived, output)
    restored = []
    for p in archived.points():
        source, target = point_dir(archive, p), point_dir(output, p)
        if read_point_summary(archive, p) is None or target.exists():
            continue
        _write_folder(_archive_files(source), target)  # summary.json and no checkpoint: finished
        restored.append(p.name)
    return restored
