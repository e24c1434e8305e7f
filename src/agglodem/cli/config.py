"""`agglodem config defaults`: every setting with its unit, allowed values and default."""

import click


@click.group("config")
def command():
    """Settings and config files (docs/options.md)."""


@command.command("defaults")
def defaults():
    """Print every setting as TOML with its unit, allowed values and default.

    The [material], [model] and [run] tables are a config file for `agglodem impact --config`.
    """
    from ..settings.docs import defaults_toml

    click.echo(defaults_toml(), nl=False)
