"""`agglodem plot RUN_DIR [--times T1,T2,...] [--log-time]`: redraw the figures of a folder."""

import importlib
import sys
from pathlib import Path

import click

from ._common import float_list, report_errors


def _is_study(folder):
    return (folder / "study.toml").is_file() or (folder / "results.csv").is_file()


@click.command("plot")
@click.argument("run_dir", type=click.Path(path_type=Path))
@click.option("--times", type=str, default=None,
              help="Comma-separated times after first contact [s]: draw the force networks of the "
                   "snapshots nearest to them (default: every snapshot).")
@click.option("--log-time", is_flag=True, help="Logarithmic time axis in timeseries.png.")
@report_errors
def command(run_dir, times, log_time):
    """Redraw the figures of an impact run folder (or of a study) into RUN_DIR/figures/."""
    if run_dir.is_dir() and _is_study(run_dir):
        try:
            study = importlib.import_module("agglodem.plotting.study")
        except ModuleNotFoundError as exc:
            if exc.name != "agglodem.plotting.study":
                raise
            click.echo(f"error: {run_dir} holds a study; study plots are not available yet in this agglodem",
                       err=True)
            sys.exit(2)
        written = study.plot_study(run_dir)
    else:
        from ..plotting.run import plot_run

        written = plot_run(run_dir, times=float_list(times) if times else None, log_time=log_time)
    for path in written or ():
        click.echo(str(path))
