"""`agglodem study [STUDY.toml] --output DIR [--preset quick] [--workers N | --scheduler ADDRESS]`."""

import signal
import sys
import threading
from pathlib import Path

import click

from ._common import report_errors


def _interrupt(signum, frame):
    raise KeyboardInterrupt


@click.command("study")
@click.argument("study_file", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option("--output", "-o", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="Study folder (created; rerun the same command there to continue).")
@click.option("--preset", type=click.Choice(["default", "quick"]), default=None,
              help="Start from a preset: default (the paper's Fig. 1 grid, 5000 primaries) or quick "
                   "(250 primaries, 3 x 3).")
@click.option("--workers", "-w", type=click.IntRange(min=1), default=None,
              help="Worker processes of the local Dask cluster, one point each (default: one per core).")
@click.option("--scheduler", type=str, default=None,
              help="Address (tcp://host:8786) or scheduler file of a running Dask scheduler to use instead.")
@click.option("--dry-run", is_flag=True, help="Print the resolved study and how many points would run; run nothing.")
@click.option("--progress/--no-progress", default=True, show_default=True, help="Progress bar over points.")
@report_errors
def command(study_file, output, preset, workers, scheduler, dry_run, progress):
    """Run a regime-map study (docs/study.md): one impact per (gamma, V, rotation) on Dask, one table; or,
    with [study] kind = "collision", one collision per (gamma, V, impact parameter, rotation)
    (docs/collisions.md#a-collision-study)."""
    from ..sweeps.study import check_study, is_finished, load_study, point_dir, run_study

    study = load_study(study_file, preset=preset)  # checks every value, and what each point would refuse
    if dry_run:
        for note in check_study(study, output, workers=workers, scheduler=scheduler):  # and the folder, as a run would, writing nothing
            click.echo(note)
        points = study.points()
        done = sum(is_finished(point_dir(output, p)) for p in points)
        click.echo(study.to_toml())
        click.echo(f"# {len(points)} points, {done} finished, {len(points) - done} to run")
        return
    # SIGTERM (scancel, a batch job's time limit) stops the study as Ctrl-C does: table written
    previous = signal.signal(signal.SIGTERM, _interrupt) if threading.current_thread() is threading.main_thread() \
        else None
    try:
        from ..plotting.run import plot_run

        report = run_study(study, output, workers=workers, scheduler=scheduler, progress=progress,
                           echo=click.echo, draw_point=plot_run)
    except KeyboardInterrupt:
        click.echo(f"interrupted: finished points are kept; rerun the same command to continue in {output}",
                   err=True)
        sys.exit(130)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    click.echo(f"{report.n_points} points: {report.n_skipped} already finished, {report.n_run} run now, "
               f"{len(report.failed)} failed")
    for name, error in report.failed.items():
        click.echo(f"  failed {name}: {error}", err=True)
    click.echo(f"table: {report.output / 'results.csv'} and results.parquet ({len(report.table)} rows)")
    mc = report.master_curve or {}
    if mc.get("fitted"):
        click.echo(f"master curve: {mc['formula']}, Delta0 = {mc['delta0']:.4g}, k = {mc['exponent_k']:.3g} "
                   f"({mc['n_points']} points) -> {report.output / 'master_curve.json'}")
    if report.failed:
        sys.exit(1)
