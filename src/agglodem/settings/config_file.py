"""Config files for one impact: `agglodem impact --config run.toml`, and the run folder's `run.toml`.

A config file has the study file's tables and keys (docs/options.md, "TOML" column):
[material] (material and wall settings), [model] (contact model) and [run] (impact run
settings), and, only here, the [run] settings a study sets otherwise: `velocity_m_s` (a
study's axis), `rotation_seed`, `end_time_s`, `checkpoint_interval_s`, `threads`, and the frames
a study does not write: `dump_every_steps`, `dump_interval_s`, `dump_format` (docs/outputs.md).
Flags given on the command line override the file key by key. A run folder holds `run.toml`:
every setting the run was given or defaulted to (those it derives, such as the Table 2 step,
are left out and derived again), and `agglodem impact AGGLOMERATE --config RUN/run.toml
--output NEW` runs it again, bit for bit.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from ..errors import InputError
from .definitions import by_group, by_table
from .resolve import model_values
from .schema import UNIT_SUFFIXES

#: Tables of an impact config file, each with the groups of the settings it holds.
IMPACT_TABLES = {"material": ("material", "wall"), "model": ("model",), "run": ("impact",)}
#: The run's velocity: an axis in a study, a [run] key in a config file.
VELOCITY_KEY = "velocity_m_s"


def config_key(s) -> str:
    """The key of setting `s` in a config file: its study-file key, or, for the [run] settings a
    study sets otherwise (velocity, rotation seed, end time, checkpoints, threads), its name with
    the unit's suffix (velocity_m_s, rotation_seed, end_time_s, ...)."""
    if s.toml is not None:
        return s.toml
    return f"{s.name}_{UNIT_SUFFIXES[s.unit]}" if s.unit else s.name


def _table_settings(table):
    if table == "run":  # every impact setting: a config file describes one whole run
        return {config_key(s): s for s in by_group("impact")}
    return {s.toml: s for s in by_table(table)}


def read_impact_config(path) -> dict:
    """{group: {setting name: value}} of an impact config file ("material", "wall", "model",
    "impact"), each value checked; unknown tables or keys are errors that list the known ones."""
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"config file {path} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"config file {path} is not valid TOML: {exc}") from None
    unknown = sorted(set(raw) - set(IMPACT_TABLES))
    if unknown:
        raise InputError(f"{path}: unknown table{'s' if len(unknown) > 1 else ''} "
                         f"{', '.join(f'[{t}]' for t in unknown)}; an impact config has "
                         f"{', '.join(f'[{t}]' for t in IMPACT_TABLES)} (docs/options.md)")
    out = {group: {} for groups in IMPACT_TABLES.values() for group in groups}
    for table, body in raw.items():
        if not isinstance(body, dict):
            raise InputError(f"{path}: [{table}] must be a table, got {body!r}")
        known = _table_settings(table)
        bad = sorted(set(body) - set(known))
        if bad:
            raise InputError(f"{path}: unknown key{'s' if len(bad) > 1 else ''} {', '.join(bad)} in [{table}]; "
                             f"known keys: {', '.join(sorted(known))}")
        for key, value in body.items():
            s = known[key]
            try:
                out[s.group][s.name] = s.check_toml(value, table)
            except InputError as exc:
                raise InputError(f"{path}: {exc}") from None
    return out


def merge_given(from_file: dict, from_flags: dict) -> dict:
    """{group: {name: value}}: the file's values, with each flag given on the command line in place."""
    merged = {group: dict(values) for group, values in from_file.items()}
    for group, values in from_flags.items():
        merged.setdefault(group, {}).update(values)
    return merged


def impact_config_tables(velocity, settings: dict, material, model) -> dict:
    """The TOML tables of a resolved impact (velocity [m/s], `ImpactSettings.to_dict()`, its
    `Material` and `ContactModel`): every setting with a value. Settings the run derives
    (None: the time step from Table 2, the cap from D/V, ...) are left out and derived again.
    """
    run = {VELOCITY_KEY: float(velocity)}
    for s in by_group("impact"):
        value = settings.get(s.name)
        if value is not None and s.name != "velocity":
            run[config_key(s)] = list(value) if isinstance(value, tuple) else value
    mat = {s.toml: getattr(material, s.name) for s in by_table("material")
           if getattr(material, s.name) is not None}
    flat = model_values(model)
    mod = {s.toml: flat[s.name] for s in by_table("model") if flat.get(s.name) is not None}
    return {"material": mat, "model": mod, "run": run}




def impact_config_text(velocity, settings: dict, material, model, header: str = "") -> str:
    """`impact_config_tables` as TOML text."""
    from .toml_text import dumps_toml

    return dumps_toml(impact_config_tables(velocity, settings, material, model), header)


__all__ = ["IMPACT_TABLES", "VELOCITY_KEY", "config_key", "impact_config_tables", "impact_config_text", "merge_given",
           "read_impact_config"]
