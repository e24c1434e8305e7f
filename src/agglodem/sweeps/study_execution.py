"""Running a study: its points as Dask tasks, on a LocalCluster or an existing scheduler.

Execution: one Dask task per unfinished point on a `distributed.LocalCluster` (one
single-threaded worker process per point) or on an existing scheduler. A task whose
worker dies is rescheduled by the scheduler (up to `retries` worker deaths) and resumes
the point's checkpoint; a task that raises is retried `retries` times; a point that fails
with an agglodem error (bad input, unstable run) is reported and left unfinished.

A second run on the same folder is refused while one holds OUT/.study.lock. Finished points are
skipped and unfinished ones resume from their checkpoints (`agglodem.sweeps.study_folder`); the
results table is written at the end, whatever happened (`agglodem.sweeps.study_results`).

Test hook: `_run_point` calls `agglodem.sweeps._test_hooks._kill_once_when_checkpointed`, which
does nothing unless the environment variable AGGLODEM_STUDY_KILL_ONCE is set (the killed-worker
test; see that module).
"""

from __future__ import annotations

import contextlib
import json
import os
import uuid
import warnings
from dataclasses import dataclass
from pathlib import Path

from ..errors import AgglodemError, InputError
from ..io.atomic import atomic_path
from ._test_hooks import _kill_once_when_checkpointed
from .study_folder import (agglomerate_path, check_agglomerate, check_output, open_output, point_dir,
                           read_point_summary)
from .study_results import write_results
from .study_schema import Study


# --- one run per folder -------------------------------------------------------------------------


@contextlib.contextmanager
def _lock(out: Path):
    """Hold OUT/.study.lock while running: a second run on the same folder is refused."""
    import fcntl

    path = out / ".study.lock"
    f = open(path, "a+")
    try:
        try:
            fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            raise InputError(f"another `agglodem study` is running on {out}; wait for it or stop it") from exc
        f.seek(0)
        f.truncate()
        f.write(f"{os.getpid()}\n")
        f.flush()
        yield
    finally:
        f.close()


# --- tasks (run on the workers) -----------------------------------------------------------------


def _file_digest(path):
    """sha256 of a file's bytes (None: no file): a size file edited since the packing was cached is a new one."""
    if path is None:
        return None
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def preparation_spec(study) -> dict:
    """What the preparation tasks of `study` need, and "key": what its cached packing is valid for."""
    spec = {"n_particles": study.agglomerate.n_particles, "diameter": study.agglomerate.diameter,
            "seed": study.agglomerate.seed, "material": study.material, "model": study.model,
            "settings": study.agglomerate.preparation, "threads": study.execution.threads_per_point,
            "sizes": study.agglomerate.sizes.to_dict(), "mixture": study.agglomerate.mixture}
    spec["key"] = {"n_particles": spec["n_particles"], "diameter": spec["diameter"], "seed": spec["seed"],
                   "material": study.material.to_dict(), "model": study.model.to_dict(),
                   "settings": study.agglomerate.preparation.to_dict(),
                   # equal primaries keep the key they had before sizes could differ
                   **({} if study.agglomerate.sizes.mono else {"sizes": spec["sizes"],
                                                                 "size_file_digest": _file_digest(
                                                                     spec["sizes"]["file"])}),
                   # one material keeps the key it had before mixtures
                   **({} if spec["mixture"] is None else {"mixture": spec["mixture"].to_dict()})}
    return spec


def prepare_agglomerate(study, output, surface_energy: float):
    """Prepare the study's agglomerate of one gamma in its folder now, as a study run would (the
    cached packing, then stages 3-5), and return its path; for a script that needs one before
    the study has reached it. An existing file is kept."""
    out = Path(output)
    path = agglomerate_path(study, out, surface_energy)
    if path.exists():
        return path
    (out / "agglomerates").mkdir(parents=True, exist_ok=True)
    spec = preparation_spec(study)
    _prepare_member(_prepare_packing(spec, str(out / "agglomerates" / "packing.pickle")), spec, surface_energy,
                    str(path))
    return path


def _prepare_packing(spec: dict, cache: str):
    """Preparation stages 1-2 (the family's packing, docs/preparation.md), cached in `cache` for restarts."""
    import pickle

    from ..setups.agglomerate import pack, primary_radii
    from ..setups.sizes import PrimarySizes

    cache = Path(cache)
    key = json.dumps(spec["key"], sort_keys=True)
    if cache.is_file():
        try:
            saved_key, packing = pickle.loads(cache.read_bytes())
            if saved_key == key:
                return packing, []
        except Exception:  # a cache from another version: build anew
            pass
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        smallest, radii = primary_radii(PrimarySizes.from_dict(spec["sizes"]), spec["n_particles"], spec["seed"])
        packing = pack(spec["n_particles"], 0.5 * smallest, radii=radii, seed=spec["seed"], material=spec["material"],
                       model=spec["model"], settings=spec["settings"], threads=spec["threads"],
                       mixture=spec.get("mixture"))
    with atomic_path(cache) as tmp:
        tmp.write_bytes(pickle.dumps((key, packing)))
    return packing, [f"packing: {w.message}" for w in caught]


def _prepare_member(packed, spec: dict, surface_energy: float, path: str):
    """Preparation stages 3-5 for one gamma from the packing; saves gamma_<G>.h5; returns its path."""
    from ..setups.agglomerate import finish

    packing, notes = packed
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        agglomerate = finish(packing, surface_energy, seed=spec["seed"], material=spec["material"],
                             model=spec["model"], settings=spec["settings"], threads=spec["threads"],
                             mixture=spec.get("mixture"))
    if spec["sizes"]["distribution"] != "mono":
        agglomerate.sizes = spec["sizes"]
    agglomerate.save(path)
    return path, notes + [f"gamma = {surface_energy:g}: {w.message}" for w in caught]


def _run_point(agglomerate, run_dir: str, velocity: float, settings: dict, draw_point, collision=False):
    """One point: `impact(..., resume=True)` in its folder (a collision study: `collide(A, A, ...,
    resume=True)`, the agglomerate against a copy of itself), then `draw_point(run_dir)` if given.

    Returns {"summary"} or {"error"}."""
    from ..setups.collision import collide
    from ..setups.impact import impact

    path = agglomerate[0] if isinstance(agglomerate, tuple) else agglomerate
    run_dir = Path(run_dir)
    _kill_once_when_checkpointed(run_dir)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            if collision:
                result = collide(path, path, velocity, output=run_dir, resume=True, progress=False, **settings)
            else:
                result = impact(path, velocity, output=run_dir, resume=True, progress=False, **settings)
    except AgglodemError as exc:
        return {"error": f"{type(exc).__name__}: {exc}"}
    notes = list(dict.fromkeys(f"{w.category.__name__}: {w.message}" for w in caught))
    if draw_point is not None:
        try:
            draw_point(run_dir)
        except Exception as exc:  # a figure must not cost the point
            notes.append(f"figures failed: {exc}")
    return {"summary": result.summary, "note": "; ".join(notes) or None}


# --- running a study ----------------------------------------------------------------------------


@dataclass
class StudyReport:
    """What `run_study` did: points total, already finished, run now, failed (name -> error)."""

    output: Path
    n_points: int
    n_skipped: int
    n_run: int
    failed: dict
    notes: list
    table: object = None
    master_curve: dict | None = None


def _client(workers=None, scheduler=None, retries=3):
    """(client, cluster): a LocalCluster of single-threaded worker processes, or an existing
    scheduler (a tcp:// address or a scheduler file)."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            if Path(scheduler).is_file():
                return Client(scheduler_file=str(scheduler)), None
            return Client(scheduler), None
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError(f"cannot reach the Dask scheduler {scheduler}: {exc}") from exc
    n = workers or max(1, os.cpu_count() or 1)
    with dask.config.set({"distributed.scheduler.allowed-failures": max(1, retries)}):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0")
    return Client(cluster), cluster


def run_study(study: Study, output, *, workers=None, scheduler=None, client=None, progress=True,
              echo=print, draw_point=None) -> StudyReport:
    """Run every unfinished point of `study` in folder `output`; write the results table.

    workers: LocalCluster processes (default: one per core); scheduler: address or scheduler
    file of a running Dask scheduler (its workers must see `output` at the same path);
    client: an existing `distributed.Client` (then neither is used). Progress: a tqdm bar over
    points. echo: where notes go. draw_point: a function of a point's folder that draws its
    figures, run after each point where `[execution] run_figures` is true (the CLI passes
    `agglodem.plotting.run.plot_run`; the sweeps do not import plotting). Returns a
    `StudyReport`; the table is also written as OUTPUT/results.csv and OUTPUT/results.parquet,
    the master curve as master_curve.json.
    """
    _check_execution(workers, scheduler)
    if scheduler is None and client is None:
        from ..threads import warn_if_oversubscribed

        warn_if_oversubscribed(workers or max(1, os.cpu_count() or 1), study.execution.threads_per_point,
                               "[execution] threads_per_point with --workers")
    out = Path(output).resolve()
    if out.exists() and not out.is_dir():
        raise InputError(f"output {out} is a file; give a folder for the study")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the study folder {out}: {exc.strerror}") from exc
    points = study.points()
    with _lock(out):
        notes = open_output(study, out)
        for n in notes:
            echo(n)
        todo = [p for p in points if read_point_summary(out, p) is None]
        report = StudyReport(output=out, n_points=len(points), n_skipped=len(points) - len(todo), n_run=0,
                             failed={}, notes=notes)
        have, build = _agglomerates(study, out, todo)
        try:
            if todo:
                if study.execution.run_figures and draw_point is None:
                    echo("[execution] run_figures: no drawing function given (draw_point), point figures skipped")
                _execute(study, out, todo, have, build, report, workers=workers, scheduler=scheduler,
                         client=client, progress=progress, echo=echo,
                         draw_point=draw_point if study.execution.run_figures else None)
        finally:
            report.table = write_results(study, out)
            try:
                from .master_curve import fit_study

                # the master curve is the wall impacts' damage ratio against Delta (paper Fig. 13)
                report.master_curve = fit_study(out, report.table, study) if study.kind == "impact" else None
            except AgglodemError as exc:
                echo(f"master curve: {exc}")
    return report


def _agglomerates(study, out, todo):
    """({gamma: path} of the agglomerate files found and checked, [gamma] to build) for the points `todo`."""
    from ..setups.agglomerate import load_agglomerate

    have, build = {}, []
    for g in sorted({p.surface_energy for p in todo}):
        path = agglomerate_path(study, out, g)
        if path.is_file():
            check_agglomerate(load_agglomerate(path), study, g, path)
            have[g] = str(path)
        elif study.agglomerate.directory:
            raise InputError(f"[agglomerate] directory {study.agglomerate.directory} has no {path.name} "
                             f"for gamma = {g:g} J/m^2; build it with `agglodem build` or drop the directory")
        else:
            build.append(g)
    return have, build


def _check_execution(workers, scheduler):
    if workers is not None and scheduler is not None:
        raise InputError("give --workers (a local cluster) or --scheduler (an existing one), not both")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError(f"workers must be a positive integer, got {workers!r}")


def check_study(study: Study, output, *, workers=None, scheduler=None) -> list[str]:
    """What `run_study` checks before it runs a point, checked without writing anything (`--dry-run`).

    The study itself was checked when it was made (`Study`: every value, and what each point's
    preparation and impact would refuse); here workers and scheduler, and the folder: not a
    file, not another study's, its finished points this study's, and the agglomerate files it
    would use the study's. Returns the notes a run would print.
    """
    _check_execution(workers, scheduler)
    out = Path(output).resolve()
    if out.exists() and not out.is_dir():
        raise InputError(f"output {out} is a file; give a folder for the study")
    notes = check_output(study, out)
    todo = [p for p in study.points() if read_point_summary(out, p) is None]
    _agglomerates(study, out, todo)
    return notes


def _execute(study, out, todo, have, build, report, *, workers, scheduler, client, progress, echo, draw_point):
    from distributed import as_completed

    own, made = None, client is None
    if made:
        client, own = _client(workers, scheduler, study.execution.retries)
    retries = study.execution.retries
    tag = uuid.uuid4().hex[:8]
    futures, prep_futures = {}, []
    try:
        if own is None:  # workers of another scheduler write the point folders themselves
            blind = [w for w, ok in client.run(os.path.isdir, str(out)).items() if not ok]
            if blind:
                raise InputError(f"Dask worker(s) {', '.join(blind[:3])} cannot see {out}; the study folder must "
                                 "be on a file system shared with the workers, at the same path")
        if own is not None and getattr(own, "dashboard_link", None):
            with contextlib.suppress(Exception):
                echo(f"Dask dashboard: {own.dashboard_link}")
        agglomerates = dict(have)
        if build:
            (out / "agglomerates").mkdir(exist_ok=True)
            spec = preparation_spec(study)
            echo(f"preparing {len(build)} agglomerate(s) of {study.agglomerate.n_particles} primaries "
                 f"(one packing, one gamma ramp each)")
            packing = client.submit(_prepare_packing, spec, str(out / "agglomerates" / "packing.pickle"),
                                    key=f"agglodem-packing-{tag}", retries=retries, pure=False)
            for g in build:
                fut = client.submit(_prepare_member, packing, spec, g, str(agglomerate_path(study, out, g)),
                                    key=f"agglodem-agglomerate-g{g:g}-{tag}", retries=retries, pure=False)
                agglomerates[g] = fut
                prep_futures.append(fut)
        for p in todo:
            fut = client.submit(_run_point, agglomerates[p.surface_energy], str(point_dir(out, p)), p.velocity,
                                study.collision_settings(p) if p.collision else study.impact_settings(p),
                                draw_point if not p.collision else None, p.collision,
                                key=f"agglodem-point-{p.name}-{tag}", retries=retries, pure=False)
            futures[fut] = p
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=report.n_points, initial=report.n_skipped, unit="point", desc=study.name,
                       dynamic_ncols=True)
        say = bar.write if bar is not None else echo
        said = set()
        try:
            for fut in as_completed([*prep_futures, *futures]):
                if fut in futures:
                    p = futures[fut]
                    try:
                        result = fut.result()
                    except Exception as exc:  # raised R+1 times, or its worker died too often
                        result = {"error": f"{type(exc).__name__}: {exc}"}
                    if "error" in result:
                        report.failed[p.name] = result["error"]
                        say(f"point {p.name} failed: {result['error']}")
                    else:
                        report.n_run += 1
                        if result.get("note"):
                            say(f"point {p.name}: {result['note']}")
                    if bar is not None:
                        bar.update(1)
                        bar.set_postfix_str(f"failed={len(report.failed)}" if report.failed else "")
                else:
                    try:
                        path, messages = fut.result()
                    except Exception as exc:
                        say(f"agglomerate preparation failed: {type(exc).__name__}: {exc}")
                        continue
                    say(f"agglomerate ready: {path}")
                    for m in messages:
                        if m not in said:
                            said.add(m)
                            say(f"  warning: {m}")
        finally:
            if bar is not None:
                bar.close()
    finally:
        for fut in [*futures, *prep_futures]:
            if not fut.done():
                fut.cancel()
        if made:
            client.close()
        if own is not None:
            own.close()
