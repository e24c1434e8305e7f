"""Shared CLI helpers: error reporting and list parsing."""

import functools
import sys

import click

from ..errors import AgglodemError


def report_errors(func):
    """Turn agglodem errors into one clear line and exit status 2 (no traceback)."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            return func(*args, **kwargs)
        except AgglodemError as exc:
            click.echo(f"error: {exc}", err=True)
            sys.exit(2)
        except KeyboardInterrupt:
            click.echo("interrupted: a run with a checkpoint can be continued with --resume", err=True)
            sys.exit(130)

    return wrapper


def float_list(text):
    """'1e-6, 2e-6' -> [1e-06, 2e-06]; raises click.BadParameter on junk."""
    try:
        return [float(v) for v in text.replace(" ", "").split(",") if v]
    except ValueError as exc:
        raise click.BadParameter(f"expected comma-separated numbers, got {text!r}") from exc
