"""`agglodem impact AGGLOMERATE.h5 --velocity V --output DIR` and every impact, material, wall
and contact-model setting as a flag (docs/options.md)."""

import json
import sys
from pathlib import Path

import click

from ..errors import InputError
from ._common import command_line, report_errors
from ._settings import given, setting_options


@click.command("impact")
@click.argument("agglomerate", type=click.Path(dir_okay=False))
@setting_options("impact")
@setting_options("material", "wall", "model")
@click.option("--output", "-o", type=click.Path(file_okay=False), required=True, help="Run folder.")
@click.option("--overwrite", is_flag=True, help="Replace a run already in the folder.")
@click.option("--resume", is_flag=True, help="Continue the run in the folder from its checkpoint; a finished "
              "run goes on from its end state given a later --end-time or a larger --max-time (docs/model.md).")
@click.option("--config", "config_file", type=click.Path(dir_okay=False), default=None,
              help="TOML file of settings: [material], [model] and [run] as in a study file, plus velocity_m_s "
              "in [run]; flags override it (docs/options.md). A run folder's run.toml reruns that run.")
@click.option("--figures/--no-figures", default=True, show_default=True, help="Draw the run's figures.")
@click.option("--progress/--no-progress", default=True, show_default=True,
              help="A progress bar on stderr (off: for logs of long runs).")
@report_errors
def command(agglomerate, output, overwrite, resume, config_file, figures, progress, **kwargs):
    """Drop a prepared agglomerate on the wall and classify what happens once it has settled.

    The run ends at steady state, or at the cap --max-time after the first contact, or at a
    fixed --end-time (docs/model.md, "Impact runs"); summary.json says which ended it.

    The material, wall and contact-model flags change the agglomerate's for this run (its
    surface energy stays the one it was prepared with); docs/options.md lists every setting.

    Frames of the particles go to snapshots/ in the --output folder at the --snapshot-times, every --dump-every-steps
    steps or --dump-interval seconds, and at the end: VTK for ParaView and/or LAMMPS dumps for OVITO
    (--dump-format); docs/outputs.md lists every file, array and unit.
    """
    from ..settings.config_file import merge_given, read_impact_config
    from ..settings.resolve import contact_model, material
    from ..setups.impact import RunInterrupted, impact

    if overwrite and resume:
        raise InputError("--overwrite replaces the run in the folder and --resume continues it: pick one")
    flags = {"impact": given(kwargs, "impact"), "material": given(kwargs, "material"), "wall": given(kwargs, "wall"),
             "model": given(kwargs, "model")}
    values = merge_given(read_impact_config(config_file), flags) if config_file else flags
    settings = values["impact"]
    if "velocity" not in settings:
        raise InputError("the impact speed is missing: give --velocity V [m/s] (or velocity_m_s in [run] of --config)")
    materials, models = {**values["material"], **values["wall"]}, values["model"]
    base = None
    if materials or (models and "name" not in models):
        from ..setups.agglomerate import load_agglomerate

        base = load_agglomerate(agglomerate)
    from ..simulation import say_if_compiling
    say_if_compiling()  # the first Simulation compiles the engine
    try:
        result = impact(
            agglomerate, settings.pop("velocity"), output=output, overwrite=overwrite, resume=resume, progress=progress,
            material=material(materials, base.material) if materials else None,
            model=contact_model(models, None if "name" in models else base.model) if models else None,
            **settings,
        )
    except KeyboardInterrupt as exc:
        again = command_line(click.get_current_context(), drop=("overwrite", "resume"), add=("--resume",))
        if isinstance(exc, RunInterrupted):
            click.echo(f"interrupted at t = {exc.time:.6g} s (step {exc.step}), checkpoint written to "
                       f"{exc.output / 'checkpoint.h5'}; continue with: {again}", err=True)
        elif (Path(output) / "checkpoint.h5").exists():
            click.echo(f"interrupted; the last checkpoint is in {Path(output) / 'checkpoint.h5'}; continue with: "
                       f"{again}", err=True)
        elif (Path(output) / "config.json").exists():
            click.echo(f"interrupted before the run's first checkpoint; start it again with: {again}", err=True)
        else:
            click.echo(f"interrupted before the run's first checkpoint; nothing was kept in {output}: rerun the "
                       "same command", err=True)
        sys.exit(130)
    if figures:
        try:
            from ..plotting.run import plot_run
        except ModuleNotFoundError:
            pass
        else:
            plot_run(output)
    click.echo(json.dumps(result.summary, indent=2))
