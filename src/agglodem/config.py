"""Shared handling of settings dataclasses."""

from dataclasses import fields

from .errors import InputError


def check_known_keys(cls, d, what):
    """Raise InputError naming any key of `d` that is not a field of dataclass `cls`."""
    known = {f.name for f in fields(cls)}
    unknown = set(d) - known
    if unknown:
        raise InputError(f"unknown {what} {sorted(unknown)}; known: {sorted(known)}")
