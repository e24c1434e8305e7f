"""Exceptions that tell the user what to change, and the warning of a value outside its advised range."""


class AgglodemError(Exception):
    """Base class for agglodem errors."""


class InputError(AgglodemError, ValueError):
    """A parameter or array given by the user is invalid; the message says what to change."""


class NumericalInstabilityError(AgglodemError, FloatingPointError):
    """The state became non-finite during a run; the message names step and particle."""

    def __init__(self, message, step=None, particle=None):
        super().__init__(message)
        self.step = step
        self.particle = particle


class FileFormatError(AgglodemError, ValueError):
    """A file is not an agglodem file of a compatible version."""


class SettingWarning(UserWarning):
    """A value is allowed but outside the range agglodem is made for (a unit mix-up, or a case its
    defaults do not fit); the message says which range and, where a unit was likely confused, which
    value was likely meant."""
