"""`agglodem collide A.h5 B.h5 --velocity V --output DIR`: two agglomerates colliding, no wall
(docs/collisions.md)."""

import json

import click

from ..settings.definitions import by_owner
from ._common import report_errors
from ._settings import given, setting_options

#: The run settings a collision shares with an impact, and its own (docs/options.md).
_SETTINGS = by_owner("CollisionSettings")


@click.command("collide")
@click.argument("agglomerate_a", type=click.Path(dir_okay=False))
@click.argument("agglomerate_b", type=click.Path(dir_okay=False))
@setting_options(settings=_SETTINGS)
@click.option("--output", "-o", type=click.Path(file_okay=False), default=None,
              help="Run folder (config.json, summary.json, timeseries.h5, fragments.csv, snapshots/).")
@click.option("--overwrite", is_flag=True, help="Replace a collision already in the folder.")
@click.option("--resume", is_flag=True, help="Continue the unfinished collision in the folder from its checkpoint.")
@click.option("--config", "config_file", type=click.Path(dir_okay=False), default=None,
              help="TOML file with a [collision] table of these settings under their keys with units "
                   "(velocity_m_s, impact_parameter_m, gravity, max_time_s, ...); flags override it "
                   "(docs/collisions.md). A run folder's collision.toml reruns that collision.")
@click.option("--progress/--no-progress", default=True, show_default=True,
              help="A progress bar on stderr (off: for logs of long runs).")
@report_errors
def command(agglomerate_a, agglomerate_b, output, overwrite, resume, config_file, progress, **kwargs):
    """Collide agglomerate A with agglomerate B at relative speed --velocity, no wall.

    A sits at the origin, B beside it along +x (its nearest surface --gap away) and
    --impact-parameter off A's line of approach (along +y); both move towards each other in their
    centre-of-mass frame. The run ends when the outcome is settled (miss, bounce, stick, fragment
    or shatter), at the cap --max-time after the first contact, or at a fixed --end-time
    (docs/collisions.md). Both agglomerates must be of one material and surface energy.

    With --output the run writes checkpoints (every --checkpoint-interval seconds, and at a
    Ctrl-C, which stops it there); --resume continues it, bit for bit.
    """
    from ..errors import InputError
    from ..setups.collision import collide
    from ..simulation import say_if_compiling

    settings = given(kwargs, settings=_SETTINGS)
    if config_file is not None:
        from ..settings.config_file import read_collision_config

        settings = {**read_collision_config(config_file), **settings}
    if "velocity" not in settings:
        raise InputError("the relative speed is missing: give --velocity V [m/s] (or velocity_m_s in [collision] "
                         "of --config)")
    say_if_compiling()
    from ..setups.impact import RunInterrupted

    try:
        result = collide(agglomerate_a, agglomerate_b, settings.pop("velocity"), output=output, overwrite=overwrite,
                         resume=resume, progress=progress, **settings)
    except RunInterrupted as exc:
        click.echo(f"interrupted at t = {exc.time:.6g} s (step {exc.step}), checkpoint written to "
                   f"{exc.output / 'checkpoint.h5'}; continue with the same command and --resume", err=True)
        raise SystemExit(130)
    click.echo(json.dumps(result.summary, indent=2))
