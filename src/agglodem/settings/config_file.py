"""Config files: `agglodem impact --config run.toml` and `agglodem build --config build.toml`, and the
settings files a run folder (`run.toml`) and an agglomerate file (`X.build.toml`) are written with.

A config file has the study file's tables and keys (the "study file" column of docs/options.md).
For one impact: [material] (material and wall settings), [model] (contact model) and [run]
(impact run settings), and, only here, the [run] settings a study sets otherwise:
`velocity_m_s` (a study's axis), `rotation_seed`, `end_time_s`, `checkpoint_interval_s`,
`threads`, and the frames a study does not write: `dump_every_steps`, `dump_interval_s`,
`dump_format` (docs/outputs.md). For a build: [material], [model], [agglomerate] (`n_particles`, `diameter_m`, `seed`,
and, only here, `surface_energies_j_m2`) and [agglomerate.preparation]. Flags given on the
command line override the file key by key.

A run folder holds `run.toml`: every setting the run was given or defaulted to (those it
derives, such as the Table 2 step, are left out and derived again), and `agglodem impact
AGGLOMERATE --config RUN/run.toml --output NEW` runs it again, bit for bit. Beside each
agglomerate file `X.h5` that `agglodem build` writes is `X.build.toml`, its settings:
`agglodem build --config X.build.toml --output NEW.h5` prepares it again, bit for bit.
"""

from __future__ import annotations

import tomllib
from dataclasses import replace
from pathlib import Path

from ..errors import InputError
from .build import BUILD_SETTINGS, mixture_values
from .definitions import by_group, by_owner, by_table
from .resolve import model_values
from .schema import UNIT_SUFFIXES

#: Tables of an impact config file, each with the groups of the settings it holds.
IMPACT_TABLES = {"material": ("material", "wall"), "model": ("model",), "run": ("impact",)}
#: Tables of a build config file, each with the groups of the settings it holds.
BUILD_TABLES = {"material": ("material", "wall"), "model": ("model",), "agglomerate": ("preparation",),
                "agglomerate.preparation": ("preparation",)}
#: The run's velocity: an axis in a study, a [run] key in a config file.
VELOCITY_KEY = "velocity_m_s"
#: The build's surface energies: an axis in a study, an [agglomerate] key in a build config file.
SURFACE_ENERGIES_KEY = "surface_energies_j_m2"
#: The build's own settings by name.
BUILD_BY_NAME = {s.name: s for s in BUILD_SETTINGS}
#: Suffix of the settings file written beside an agglomerate file (X.h5 -> X.build.toml).
BUILD_RECORD_SUFFIX = ".build.toml"


def config_key(s) -> str:
    """The key of setting `s` in a config file: its study-file key, or, for the settings a study
    sets otherwise (velocity, rotation seed, end time, checkpoints, threads, surface energies), its
    name with the unit's suffix (velocity_m_s, rotation_seed, end_time_s, surface_energies_j_m2, ...)."""
    if s.toml is not None:
        return s.toml
    return f"{s.name}_{UNIT_SUFFIXES[s.unit]}" if s.unit else s.name


def config_only(s) -> bool:
    """Setting `s` is a key of a config file but not of a study file (a study sets it otherwise, or,
    for a collision's own settings, has none)."""
    return s.toml is None and (s.table in ("run", "collision") or s in BUILD_SETTINGS)


def table_settings(table) -> dict:
    """{config key: setting} of a config file's `[table]` (impact and build tables alike)."""
    if table == "run":  # every impact setting: a config file describes one whole run
        return {config_key(s): s for s in by_group("impact")}
    if table == "collision":  # every setting of a collision, its own and those it shares with an impact
        return {config_key(s): s for s in by_owner("CollisionSettings")}
    settings = by_table(table)
    if table == "agglomerate":  # the build's own settings first, as `agglodem config defaults` lists them
        settings = (*BUILD_SETTINGS, *settings)
    return {config_key(s): s for s in settings}


def _checked(s, value, table, key):
    """A config file's value of setting `s`, checked and converted as the study file's
    (`Setting.check_toml`), its messages naming `[table] key` (also for a key a study file lacks)."""
    return (s if s.toml == key else replace(s, toml=key)).check_toml(value, table)


def _read_config(path, tables: dict, what: str) -> dict:
    """{group: {setting name: value}} of a config file with `tables` ({table: groups}), each value
    checked; unknown tables or keys are errors that name them and list the known ones."""
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"config file {path} does not exist") from None
    except IsADirectoryError:
        raise InputError(f"config file {path} is a folder; give the TOML file") from None
    except UnicodeDecodeError:
        raise InputError(f"config file {path} is not a text file; give a TOML file") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"config file {path} is not valid TOML: {exc}") from None
    allowed = ", ".join(f"[{t}]" for t in tables)
    out = {group: {} for groups in tables.values() for group in groups}

    def read(table, body):
        if table not in tables:
            raise InputError(f"{path}: unknown table [{table}]; {what} has {allowed} (docs/options.md)")
        if not isinstance(body, dict):
            raise InputError(f"{path}: [{table}] must be a table, got {body!r}")
        known = table_settings(table)
        subtables = {k: v for k, v in body.items() if isinstance(v, dict)}
        bad = sorted(set(body) - set(known) - set(subtables))
        if bad:
            raise InputError(f"{path}: unknown key{'s' if len(bad) > 1 else ''} {', '.join(bad)} in [{table}]; "
                             f"known keys: {', '.join(sorted(known))}")
        for key, value in body.items():
            if key in subtables:
                read(f"{table}.{key}", value)
                continue
            s = known[key]
            try:
                out[s.group][s.name] = _checked(s, value, table, key)
            except InputError as exc:
                raise InputError(f"{path}: {exc}") from None

    unknown = sorted(set(raw) - {t.partition(".")[0] for t in tables})
    if unknown:
        raise InputError(f"{path}: unknown table{'s' if len(unknown) > 1 else ''} "
                         f"{', '.join(f'[{t}]' for t in unknown)}; {what} has {allowed} (docs/options.md)")
    for table, body in raw.items():
        read(table, body)
    return out


def read_impact_config(path) -> dict:
    """{group: {setting name: value}} of an impact config file ("material", "wall", "model",
    "impact"), each value checked; unknown tables or keys are errors that list the known ones."""
    return _read_config(path, IMPACT_TABLES, "an impact config")


def read_build_config(path) -> dict:
    """{group: {setting name: value}} of a build config file ("material", "wall", "model",
    "preparation": the `PreparationSettings` fields, the diameter, n_particles, seed and
    surface_energies), each value checked; unknown tables or keys are errors that list the known ones."""
    return _read_config(path, BUILD_TABLES, "a build config")


def read_collision_config(path) -> dict:
    """{setting name: value} of a collision config file: one [collision] table of `CollisionSettings`'
    settings under their config keys (velocity_m_s, impact_parameter_m, rotation_seed_b, gravity,
    max_time_s, ...; docs/collisions.md), each value checked."""
    groups = _read_config(path, {"collision": ("collision", "impact")}, "a collision config")
    return {**groups["impact"], **groups["collision"]}


def merge_given(from_file: dict, from_flags: dict) -> dict:
    """{group: {name: value}}: the file's values, with each flag given on the command line in place."""
    merged = {group: dict(values) for group, values in from_file.items()}
    for group, values in from_flags.items():
        merged.setdefault(group, {}).update(values)
    return merged


def _plain(value):
    return list(value) if isinstance(value, tuple) else value


def _material_and_model_tables(material, model) -> dict:
    """[material] and [model] of a resolved `Material` and `ContactModel`: every setting with a value
    (the particles' surface energy is the build's or the agglomerate's, not a [material] key)."""
    mat = {s.toml: getattr(material, s.name) for s in by_table("material") if getattr(material, s.name) is not None}
    flat = model_values(model)
    mod = {s.toml: flat[s.name] for s in by_table("model") if flat.get(s.name) is not None}
    return {"material": mat, "model": mod}


def impact_config_tables(velocity, settings: dict, material, model) -> dict:
    """The TOML tables of a resolved impact (velocity [m/s], `ImpactSettings.to_dict()`, its
    `Material` and `ContactModel`): every setting with a value. Settings the run derives
    (None: the time step from Table 2, the cap from D/V, ...) are left out and derived again.
    """
    run = {VELOCITY_KEY: float(velocity)}
    for s in by_group("impact"):
        value = settings.get(s.name)
        if value is not None and s.name != "velocity":
            run[config_key(s)] = _plain(value)
    return {**_material_and_model_tables(material, model), "run": run}


def impact_config_text(velocity, settings: dict, material, model, header: str = "") -> str:
    """`impact_config_tables` as TOML text."""
    from .toml_text import dumps_toml

    return dumps_toml(impact_config_tables(velocity, settings, material, model), header)


def build_config_tables(agglomerate) -> dict:
    """The TOML tables that prepare `agglomerate` (an `Agglomerate`) again: its number of primaries,
    primary diameter [m], seed and surface energy, material, contact model and `PreparationSettings`,
    every setting with a value."""
    import numpy as np

    diameter = 2.0 * float(np.min(agglomerate.radii))  # radii are 0.5 * diameter: doubling is exact
    sizes = {}
    if agglomerate.sizes is not None:  # unequal primaries: the mean diameter and how they were drawn
        diameter = float(agglomerate.sizes["diameter"])
        sizes = {"size_distribution": agglomerate.sizes["distribution"], "size_spread": agglomerate.sizes["spread"],
                 **({"size_file": agglomerate.sizes["file"]} if agglomerate.sizes["file"] is not None else {})}
    prep = agglomerate.settings.to_dict()
    # a second material (docs/mixtures.md): its mix_* and cross_* keys
    mixed = {config_key(BUILD_BY_NAME[name]): _plain(value)
             for name, value in mixture_values(getattr(agglomerate, "mixture", None)).items()}
    return {
        **_material_and_model_tables(agglomerate.material, agglomerate.model),
        "agglomerate": {"n_particles": int(agglomerate.n_particles), "diameter_m": diameter, **sizes, **mixed,
                        "seed": int(agglomerate.seed), SURFACE_ENERGIES_KEY: [float(agglomerate.surface_energy)],
                        "preparation": {s.toml: _plain(prep[s.name]) for s in by_table("agglomerate.preparation")
                                        if prep.get(s.name) is not None}},
    }


def build_config_text(agglomerate, header: str = "") -> str:
    """`build_config_tables` as TOML text."""
    from .toml_text import dumps_toml

    return dumps_toml(build_config_tables(agglomerate), header)


def build_record_path(agglomerate_path) -> Path:
    """The settings file written beside an agglomerate file: X.h5 -> X.build.toml."""
    path = Path(agglomerate_path)
    return path.with_name(path.stem + BUILD_RECORD_SUFFIX) if path.suffix == ".h5" else \
        path.with_name(path.name + BUILD_RECORD_SUFFIX)


__all__ = ["BUILD_RECORD_SUFFIX", "BUILD_TABLES", "IMPACT_TABLES", "SURFACE_ENERGIES_KEY", "VELOCITY_KEY",
           "build_config_tables", "build_config_text", "build_record_path", "config_key", "config_only",
           "impact_config_tables", "impact_config_text", "merge_given", "read_build_config", "read_collision_config",
           "read_impact_config",
           "table_settings"]
