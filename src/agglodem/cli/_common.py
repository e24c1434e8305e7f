"""Shared CLI helpers: error reporting, warnings as one line, list parsing, the command as typed."""

import contextlib
import functools
import shlex
import sys
import warnings

import click
from click.core import ParameterSource

from ..errors import AgglodemError


@contextlib.contextmanager
def warnings_as_lines():
    """Show each warning as one line "warning: ..." on stderr (no file name, no source line)."""
    with warnings.catch_warnings():
        def show(message, category, filename, lineno, file=None, line=None):
            click.echo(f"warning: {message}", err=True)

        warnings.showwarning = show
        yield


def report_errors(func):
    """Turn agglodem errors into one clear line and exit status 2 (no traceback); warnings into
    one line each."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            with warnings_as_lines():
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


def _text(value):
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (tuple, list)):
        return ",".join(_text(v) for v in value)
    return str(value)


def command_line(ctx: click.Context, drop=(), add=()) -> str:
    """The command as given: `agglodem NAME` with the arguments and the options given on the command
    line (not their defaults), each as parsed, less the parameters named in `drop`, plus `add`."""
    words = ["agglodem", ctx.info_name]
    for param in ctx.command.params:
        name = param.name
        if name in drop or ctx.get_parameter_source(name) is not ParameterSource.COMMANDLINE:
            continue
        value = ctx.params.get(name)
        if isinstance(param, click.Argument):
            words += [_text(v) for v in value] if param.nargs != 1 else [_text(value)]
        elif param.is_flag:
            if value:
                words.append(param.opts[0])
            elif param.secondary_opts:
                words.append(param.secondary_opts[0])
        elif param.multiple:
            for v in value:
                words += [param.opts[0], _text(v)]
        else:
            words += [param.opts[0], _text(value)]
    return shlex.join([*words, *add])
