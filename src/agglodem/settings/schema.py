"""What a setting is, and how one value of it is checked (docs/options.md lists them all).

A `Setting` is the one definition of a user setting: the dataclass field it fills, its
group, TOML table and key, CLI flag, unit, allowed range or choices, default and one line
of doc. The settings themselves are in `definitions.py`; the API dataclasses
(`Material`, `ContactModel`, `ContactOptions`, `PreparationSettings`, `ImpactSettings`),
the study file and the CLI all check values through `Setting.check`, so a range is
written once and every message says the same thing: the setting, its range and its unit.

This module imports nothing of agglodem but its errors: the physics layer uses it. The
contact model's choices are read from physics/contact/model.py's tables when first asked.
"""

from __future__ import annotations

import math
import numbers
import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from ..errors import InputError, SettingWarning

#: Groups, in the order of docs/options.md, with their headings.
GROUPS = {
    "material": "Material (particles)",
    "wall": "Wall",
    "model": "Contact model",
    "preparation": "Agglomerate preparation",
    "impact": "Impact run",
    "collision": "Agglomerate collision",
}

#: Unit -> suffix of the TOML key (STYLE: the unit joins the name at the boundary).
UNIT_SUFFIXES = {"Pa": "pa", "kg/m^3": "kg_m3", "J/m^2": "j_m2", "m/s^2": "m_s2", "1/s": "1_s", "s": "s",
                 "J": "j", "m": "m", "m/s": "m_s", "deg": "deg"}

KINDS = ("float", "int", "bool", "choice", "floats", "str", "strings")

_AUTO = "auto"


@dataclass(frozen=True)
class Range:
    """An interval of allowed values, written as in docs: "(0, inf)", "[0, 0.5)", "[1, inf)"."""

    low: float
    high: float
    low_closed: bool
    high_closed: bool

    @classmethod
    def parse(cls, text: str) -> "Range":
        text = text.strip()
        if text[0] not in "([" or text[-1] not in ")]" or "," not in text:
            raise ValueError(f"not an interval: {text!r}")
        low, high = (float(v) for v in text[1:-1].split(","))
        return cls(low, high, text[0] == "[", text[-1] == "]")

    def __contains__(self, value) -> bool:
        above = value >= self.low if self.low_closed else value > self.low
        below = value <= self.high if self.high_closed else value < self.high
        return bool(above and below)

    def far_outside(self, value, factor=2.0) -> bool:
        """Outside by more than `factor`: above factor x high, or below low / factor (a bound of 0 or
        inf is never passed that way). A value typed in a wrong unit is off by 100 or 1e6; one
        just past a bound (6 m/s against [0.002, 5]) is meant as written."""
        return bool((0 < self.high < math.inf and value > factor * self.high)
                    or (self.low > 0 and value < self.low / factor))

    def __str__(self):
        return (f"{'[' if self.low_closed else '('}{_number(self.low)}, "
                f"{_number(self.high)}{']' if self.high_closed else ')'}")

    def phrase(self, integer=False) -> str:
        """How an error message says it: "positive", ">= 0", "an integer >= 1", "in [0, 0.5)"."""
        if math.isinf(self.high):
            if integer:
                return f"an integer {'>=' if self.low_closed else '>'} {_number(self.low)}"
            if self.low == 0 and not self.low_closed:
                return "positive"
            return f"{'>=' if self.low_closed else '>'} {_number(self.low)}"
        return f"{'an integer ' if integer else ''}in {self}"


#: How messages name an SI unit ("diameter is in metres").
_SI_NAMES = {"m": "metres", "m/s": "metres per second", "s": "seconds", "Pa": "pascals"}


def _number(x) -> str:
    return "inf" if math.isinf(x) else f"{x:g}"


@dataclass(frozen=True)
class Setting:
    """One user setting, defined once.

    name: the dataclass field (unique over all settings); group: a key of `GROUPS`;
    unit: SI unit ("" if dimensionless); doc: one line for help texts and docs/options.md;
    default: the dataclass default (`required` if there is none); kind: one of `KINDS`;
    range: allowed values of a number (each element of "floats"), e.g. "(0, inf)";
    choices: allowed values of a "choice", a tuple or a function returning one (read late,
    from the contact model's tables); optional: None is allowed (its meaning is in doc);
    owner: the dataclass whose field it is (None: a study-file key only); also_owners: other
    dataclasses with the same field, meaning the same (`CollisionSettings` shares the run's); table and toml:
    TOML table and key (toml "auto": name plus the unit suffix; None: not in the study file);
    flag: CLI option ("auto": --name-with-dashes; None: not on the CLI); short: its short
    form; note: said after the range in error messages; unset: what leaving it out means where
    that is not the default (said in help texts and docs). advised: the range agglodem is made
    for, e.g. "[0.002, 5]": a value outside it is allowed but warned about (`advise`), and
    advised_why says why; mistaken_units: ((unit, factor to the SI unit), ...), units the number may
    have been written in by mistake, e.g. (("um", 1e-6),): the messages then say "did you mean".
    """

    name: str
    group: str
    unit: str
    doc: str
    default: object = None
    kind: str = "float"
    range: str | None = None
    choices: tuple | Callable | None = None
    optional: bool = False
    required: bool = False
    owner: str | None = None
    also_owners: tuple = ()
    table: str | None = None
    toml: str | None = _AUTO
    flag: str | None = _AUTO
    short: str | None = None
    note: str = ""
    unset: str = ""
    advised: str | None = None
    advised_why: str = ""
    mistaken_units: tuple = ()
    _range: Range | None = field(default=None, init=False, repr=False, compare=False)
    _advised: Range | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        if self.group not in GROUPS:
            raise ValueError(f"setting {self.name}: unknown group {self.group!r}")
        if self.kind not in KINDS:
            raise ValueError(f"setting {self.name}: unknown kind {self.kind!r}")
        if self.range is not None:
            object.__setattr__(self, "_range", Range.parse(self.range))
        if self.advised is not None:
            object.__setattr__(self, "_advised", Range.parse(self.advised))
        if self.toml == _AUTO:
            suffix = UNIT_SUFFIXES.get(self.unit)
            object.__setattr__(self, "toml", f"{self.name}_{suffix}" if suffix else self.name)
        if self.flag == _AUTO:
            object.__setattr__(self, "flag", "--" + self.name.replace("_", "-"))
        if self.toml is not None and self.table is None:
            raise ValueError(f"setting {self.name}: a TOML key needs a table")

    # -- what is allowed --
    def allowed_choices(self) -> tuple:
        c = self.choices
        return tuple(c() if callable(c) else c or ())

    def allowed(self) -> str:
        """The allowed values as docs/options.md writes them."""
        if self.kind == "choice":
            return ", ".join(f'"{c}"' for c in self.allowed_choices())
        if self.kind == "bool":
            return "true, false"
        text = str(self._range) if self._range is not None else ""
        if self.kind == "floats":
            text = f"list, each in {text}" if text else "list"
        if self.kind == "int":
            text = f"integer in {text}" if text else "integer"
        if self._advised is not None:
            text += f"; warned outside {self._advised}"
        return text

    # -- the advised range --
    @property
    def advised_range(self) -> Range | None:
        """The advised range as a `Range` (None: none)."""
        return self._advised

    def unit_hint(self, value) -> str:
        """ "did you mean 5e-06 m (5 um)?" where `value` is far outside the advised range
        (`Range.far_outside`) and would be inside it in one of `mistaken_units`; "" otherwise."""
        if self._advised is None or not isinstance(value, numbers.Real) or not self._advised.far_outside(value):
            return ""  # far outside implies outside
        for unit, factor in self.mistaken_units:
            if value * factor in self._advised:
                return f"did you mean {value * factor:g} {self.unit} ({value:g} {unit})?"
        return ""

    def advise(self, value, label: str | None = None) -> None:
        """Warn (`SettingWarning`) where an allowed value is outside the advised range."""
        if self._advised is None or value is None:
            return
        values = value if self.kind == "floats" else (value,)
        for v in values:
            if isinstance(v, numbers.Real) and math.isfinite(v) and v not in self._advised:
                warnings.warn(self.advice(v, label), SettingWarning, stacklevel=3)

    def advice(self, value, label: str | None = None) -> str:
        """The message of `advise` for one value outside the advised range."""
        label = self.name if label is None else label
        unit = f" {self.unit}" if self.unit else ""
        why = f" ({self.advised_why})" if self.advised_why else ""
        hint = self.unit_hint(value)
        shown = f"{value:g}" if float(f"{value:g}") not in self._advised else repr(value)  # 5.000000005, not 5
        return (f"{label} = {shown}{unit} is outside {self._advised}{unit}, the range agglodem is made "
                f"for{why}" + (f"; {self.in_units()}: {hint}" if hint else ""))

    def in_units(self) -> str:
        """ "diameter is in metres", "velocity is in metres per second"."""
        return f"{self.name} is in {_SI_NAMES.get(self.unit, self.unit)}"

    # -- checking --
    def check(self, value, label: str | None = None):
        """`value` if it is allowed (numbers of "floats" as a tuple), else InputError naming the
        setting (`label`, default its name), the allowed values and the unit."""
        label = self.name if label is None else label
        unit = f" ({self.unit})" if self.unit else ""
        note = f" {self.note}" if self.note else ""
        if value is None:
            if self.optional:
                return None
            raise InputError(f"{label} must be given{unit}")
        if self.kind == "bool":
            if not isinstance(value, bool):
                raise InputError(f"{label} must be true or false, got {value!r}")
            return value
        if self.kind == "choice":
            choices = self.allowed_choices()
            if not isinstance(value, str) or value not in choices:
                raise InputError(f"{label} must be one of {list(choices)}{note}, got {value!r}")
            return value
        if self.kind == "str":
            if not isinstance(value, str):
                raise InputError(f"{label} must be a string, got {value!r}")
            return value
        if self.kind == "strings":
            if isinstance(value, str) or not isinstance(value, Iterable) or not all(
                    isinstance(v, str) for v in value):
                raise InputError(f"{label} must be a list of strings, got {value!r}")
            return tuple(value)
        if self.kind == "floats":
            if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
                raise InputError(f"{label} must be a list of numbers{unit}, got {value!r}")
            return tuple(self._check_number(v, label, unit, note, " in it") for v in value)
        return self._check_number(value, label, unit, note, "")

    def _check_number(self, value, label, unit, note, where):
        integer = self.kind == "int"
        wanted = numbers.Integral if integer else numbers.Real
        if isinstance(value, bool) or not isinstance(value, wanted):
            raise InputError(f"{label} must be {'an integer' if integer else 'a number'}{unit}, "
                             f"got {value!r}{where}")
        if self._range is not None and value not in self._range:
            omit = " or omitted" if self.optional else ""
            raise InputError(f"{label} must be {self._range.phrase(integer)}{unit}{omit}{note}, got {value!r}{where}")
        if not integer and not math.isfinite(value):
            raise InputError(f"{label} must be finite{unit}, got {value!r}{where}")
        return value

    # -- file and command-line forms --
    @property
    def toml_label(self) -> str:
        """"[table] key", how the study file's messages name it."""
        return f"[{self.table}] {self.toml}"

    def check_toml(self, value, table: str | None = None):
        """A study-file value (of `[table]`, default its own), checked and converted (ints to
        float for a float setting)."""
        value = self.check(value, f"[{table or self.table}] {self.toml}")
        if self.kind == "float" and value is not None:
            return float(value)
        if self.kind == "floats":
            return tuple(float(v) for v in value)
        return value


def validate(obj, owner: str | None = None) -> None:
    """Check every field of dataclass `obj` that a setting defines (InputError on the first bad one);
    warn (`SettingWarning`) of a value outside its advised range."""
    from .definitions import by_owner

    for setting in by_owner(owner or type(obj).__name__):
        setting.check(getattr(obj, setting.name))
    for setting in by_owner(owner or type(obj).__name__):
        setting.advise(getattr(obj, setting.name))


__all__ = ["GROUPS", "Range", "Setting", "validate"]
