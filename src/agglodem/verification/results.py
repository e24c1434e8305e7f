"""What a verification case returns: one `CaseResult` per compared number (`check`, `check_true`)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class CaseResult:
    """One compared number. kind 'rel': |measured - expected| / |expected| <= tolerance;
    'abs': |measured - expected| <= tolerance (in the unit the name gives)."""

    name: str
    expected: float
    measured: float
    tolerance: float
    kind: str
    passed: bool
    note: str = ""

    @property
    def error(self) -> float:
        """The error in the sense of `kind` (inf if measured is not finite)."""
        return _error(self.expected, self.measured, self.kind)

    def to_dict(self) -> dict:
        """Plain JSON-ready dict (non-finite numbers become None)."""
        d = asdict(self)
        d["error"] = self.error
        for key in ("expected", "measured", "tolerance", "error"):
            if not math.isfinite(d[key]):
                d[key] = None
        return d


def _error(expected, measured, kind):
    if not (math.isfinite(measured) and math.isfinite(expected)):
        return math.inf
    diff = abs(measured - expected)
    if kind == "rel":
        return diff / abs(expected) if expected != 0 else (0.0 if diff == 0 else math.inf)
    if kind == "abs":
        return diff
    raise ValueError(f"kind must be 'rel' or 'abs', got {kind!r}")


def check(name, expected, measured, tolerance, kind="rel", note=""):
    """A `CaseResult`, passed when the error of `kind` is within `tolerance`."""
    expected, measured = float(expected), float(measured)
    return CaseResult(name, expected, measured, float(tolerance), kind,
                      bool(_error(expected, measured, kind) <= tolerance), note)


def check_true(name, condition, note=""):
    """A yes/no result: expected 1, measured 1 or 0, abs tolerance 0."""
    return check(name, 1.0, 1.0 if condition else 0.0, 0.0, "abs", note)
