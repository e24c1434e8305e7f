"""`agglodem impact AGGLOMERATE.h5 --velocity V --output DIR`."""

import json

import click

from ._common import float_list, report_errors


@click.command("impact")
@click.argument("agglomerate", type=click.Path(dir_okay=False))
@click.option("--velocity", "-V", type=float, required=True, help="Impact speed V [m/s], normal to the wall.")
@click.option("--rotation-seed", type=int, default=None, help="Seeded random rotation before impact.")
@click.option("--end-time", type=float, default=None,
              help="Simulated time [s] from release (default: approach + 200 us after first contact).")
@click.option("--dt", type=float, default=None, help="Time step [s] (default: paper Table 2 for V).")
@click.option("--sample-interval", type=float, default=5e-7, show_default=True,
              help="Time-series interval [s].")
@click.option("--snapshot-times", type=str, default=None,
              help="Comma-separated snapshot times [s] after first contact.")
@click.option("--no-early-stop", is_flag=True, help="Run to the end time even once the regime is decided.")
@click.option("--checkpoint-interval", type=float, default=120.0, show_default=True,
              help="Wall-clock seconds between checkpoints.")
@click.option("--threads", type=int, default=None, help="numba threads (default: all cores).")
@click.option("--output", "-o", type=click.Path(file_okay=False), required=True, help="Run folder.")
@click.option("--overwrite", is_flag=True, help="Replace a run already in the folder.")
@click.option("--resume", is_flag=True, help="Continue the run in the folder from its checkpoint.")
@click.option("--figures/--no-figures", default=True, show_default=True, help="Draw the run's figures.")
@report_errors
def command(agglomerate, velocity, rotation_seed, end_time, dt, sample_interval, snapshot_times,
            no_early_stop, checkpoint_interval, threads, output, overwrite, resume, figures):
    """Drop a prepared agglomerate on the wall and classify what happens (SPEC 8-10)."""
    from ..setups.impact import DEFAULT_SNAPSHOT_TIMES_S, impact

    result = impact(
        agglomerate, velocity, rotation_seed=rotation_seed, end_time=end_time, output=output,
        overwrite=overwrite, resume=resume, progress=True, dt=dt, sample_interval=sample_interval,
        snapshot_times=float_list(snapshot_times) if snapshot_times else DEFAULT_SNAPSHOT_TIMES_S,
        early_stop=not no_early_stop, checkpoint_interval=checkpoint_interval, threads=threads,
    )
    if figures:
        try:
            from ..plotting.run import plot_run
        except ModuleNotFoundError:
            pass
        else:
            plot_run(output)
    click.echo(json.dumps(result.summary, indent=2))
