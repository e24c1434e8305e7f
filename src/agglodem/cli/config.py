"""`agglodem config defaults [--for impact|build]`: every setting with its unit, allowed values and default."""

import click


@click.group("config")
def command():
    """Settings and config files (docs/options.md)."""


@command.command("defaults")
@click.option("--for", "for_command", type=click.Choice(["impact", "build"]), default=None,
              help="Only the tables of that command's --config file, ready to edit (default: every setting).")
def defaults(for_command):
    """Print every setting as TOML with its unit, allowed values and default.

    The [material], [model] and [run] tables are a config file for `agglodem impact --config`;
    [material], [model], [agglomerate] and [agglomerate.preparation] one for `agglodem build --config`.
    """
    from ..settings.docs import defaults_toml

    click.echo(defaults_toml(for_command), nl=False)
