"""The study file of a regime-map study (docs/study.md): its schema, validation and presets.

TOML sections and keys (SI units in the key names), how each value is checked, the frozen
dataclasses a study loads into (`Study` and its sections, `Point`), the presets ("default",
"quick") a file may start from, and the TOML writer for the resolved study. The keys of
[material], [model], [agglomerate.preparation] and [run] are settings of `agglodem.settings`
(docs/options.md), checked there; the study's own tables ([study], [agglomerate], [axes],
[execution], [analysis]) are defined here. Running a study is
`agglodem.sweeps.study_execution`; the public entry is `agglodem.sweeps.study`.
"""

from __future__ import annotations

import copy
import math
import tomllib
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..physics.contact.model import ContactModel, ContactOptions
from ..physics.materials import Material
from ..settings.build import MIX_SETTINGS, mixture_of, mixture_values
from ..settings.definitions import MAX_SURFACE_ENERGY, by_table, setting
from ..settings.resolve import contact_model, model_values
from ..settings.toml_text import dumps_toml

REGIMES = ("rebound", "vibration", "fragmentation", "pancaking", "shattering")
MASTER_CURVE_MODELS = ("weibull", "power_law")


# --- the study file: sections, keys, units -----------------------------------------------------


@dataclass(frozen=True)
class _Key:
    """One TOML key: its name (unit in the name), the field it fills, its type and range."""

    toml: str
    field: str
    kind: str  # float | int | bool | str | floats | strings
    rule: str = ""  # positive | nonnegative | fraction | ""
    optional: bool = False  # may be absent: None


def _check(section, key: _Key, value):
    """The value of `key` in `[section]`, converted and range-checked, or InputError."""
    where = f"[{section}] {key.toml}"
    kind = key.kind
    if kind == "bool":
        if not isinstance(value, bool):
            raise InputError(f"{where} must be true or false, got {value!r}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise InputError(f"{where} must be a string, got {value!r}")
        return value
    if kind == "strings":
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise InputError(f"{where} must be a list of strings, got {value!r}")
        return tuple(value)
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(f"{where} must be an integer, got {value!r}")
        return _check_range(where, key.rule, value)
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(f"{where} must be a number, got {value!r}")
        return _check_range(where, key.rule, float(value))
    if kind == "floats":
        if not isinstance(value, list):
            raise InputError(f"{where} must be a list of numbers, got {value!r}")
        out = []
        for v in value:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise InputError(f"{where} must be a list of numbers, got {v!r} in it")
            out.append(_check_range(where, key.rule, float(v)))
        return tuple(out)
    raise AssertionError(kind)


def _check_range(where, rule, value):
    if isinstance(value, float) and not math.isfinite(value):
        raise InputError(f"{where} must be finite, got {value!r}")
    if rule == "positive" and not value > 0:
        raise InputError(f"{where} must be positive, got {value!r}")
    if rule == "nonnegative" and not value >= 0:
        raise InputError(f"{where} must be >= 0, got {value!r}")
    if rule == "fraction" and not 0 < value < 1:
        raise InputError(f"{where} must be in (0, 1), got {value!r}")
    return value


def _read_table(section, table, keys, defaults):
    """{field: value} from a TOML table: unknown keys are errors, absent keys take defaults."""
    if not isinstance(table, dict):
        raise InputError(f"[{section}] must be a table, got {table!r}")
    by_name = {k.toml: k for k in keys}
    unknown = sorted(set(table) - set(by_name))
    if unknown:
        raise InputError(f"unknown key{'s' if len(unknown) > 1 else ''} {', '.join(unknown)} in [{section}]; "
                         f"known keys: {', '.join(sorted(by_name))}")
    out = {}
    for key in keys:
        if key.toml in table:
            out[key.field] = _check(section, key, table[key.toml])
        else:
            out[key.field] = defaults.get(key.field)
    return out


def _read_settings(section, table, settings, extra=()):
    """{setting name: value} of the keys a TOML table gives (`agglodem.settings` checks each);
    unknown keys are errors, absent ones are left out (the dataclass defaults apply)."""
    if not isinstance(table, dict):
        raise InputError(f"[{section}] must be a table, got {table!r}")
    by_key = {s.toml: s for s in settings}
    unknown = sorted(set(table) - set(by_key) - set(extra))
    if unknown:
        raise InputError(f"unknown key{'s' if len(unknown) > 1 else ''} {', '.join(unknown)} in [{section}]; "
                         f"known keys: {', '.join(sorted(by_key))}")
    return {by_key[k].name: by_key[k].check_toml(v, section) for k, v in table.items() if k in by_key}


def _mixture_settings(mixture) -> dict:
    """{name: value or None} of every mix_* and cross_* setting of a study's `Mixture` (or None)."""
    values = mixture_values(mixture)
    return {m.name: values.get(m.name) for m in MIX_SETTINGS}


def _write_settings(values, settings):
    """{toml key: value} of the settings' values, None values left out (TOML has no null)."""
    out = {}
    for s in settings:
        value = values[s.name]
        if value is not None:
            out[s.toml] = list(value) if isinstance(value, tuple) else value
    return out


def _write_table(fields_values, keys):
    """{toml key: value} of a section, None values left out (TOML has no null)."""
    out = {}
    for key in keys:
        value = fields_values[key.field]
        if value is None:
            continue
        out[key.toml] = list(value) if isinstance(value, tuple) else value
    return out


def _wrap(section, func, **kwargs):
    """Build an agglodem object; its InputError names the section it came from."""
    try:
        return func(**kwargs)
    except InputError as exc:
        raise InputError(f"[{section}]: {exc}") from exc


_AGGLOMERATE_KEYS = (
    _Key("n_particles", "n_particles", "int"),
    _Key("diameter_m", "diameter", "float", "positive"),
    _Key("seed", "seed", "int", "nonnegative"),
    _Key("directory", "directory", "str", optional=True),
    _Key("size_distribution", "size_distribution", "str"),
    _Key("size_spread", "size_spread", "float", "nonnegative"),
    _Key("size_file", "size_file", "str", optional=True),
)

_AXES_KEYS = (
    _Key("velocities_m_s", "velocities", "floats", "positive"),
    _Key("surface_energies_j_m2", "surface_energies", "floats", "positive"),
    _Key("rotations", "rotations", "int", "positive"),
    _Key("angles_deg", "angles", "floats", "nonnegative"),
    _Key("impact_parameters_m", "impact_parameters", "floats", "nonnegative"),
)

_EXECUTION_KEYS = (
    _Key("checkpoint_interval_s", "checkpoint_interval", "float", "nonnegative"),
    _Key("threads_per_point", "threads_per_point", "int", "positive"),
    _Key("retries", "retries", "int", "nonnegative"),
    _Key("run_figures", "run_figures", "bool"),
)

_ANALYSIS_KEYS = (
    _Key("master_curve_model", "master_curve_model", "str"),
    _Key("master_curve_exclude_regimes", "master_curve_exclude_regimes", "strings"),
)

#: What a study's points are: impacts on the wall (the regime map) or agglomerate-agglomerate collisions.
STUDY_KINDS = ("impact", "collision")

_STUDY_KEYS = (
    _Key("name", "name", "str"),
    _Key("kind", "kind", "str"),
    _Key("seed", "seed", "int", "nonnegative"),
)

#: [contact] is the name of the options' table before [model] held them; still read.
_SECTIONS = ("study", "material", "model", "contact", "agglomerate", "axes", "repeats", "run", "execution",
             "analysis")


# --- the study dataclasses ----------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class AgglomerateSpec:
    """The agglomerates of a study (docs/preparation.md): one packing, one gamma-ramped member per gamma.

    n_particles: N primaries; diameter: primary diameter 2R [m]; seed: of the random
    insertion; directory: a folder of `agglodem build` files gamma_<G>.h5 to use instead of
    building them (None: build into OUTPUT/agglomerates/); preparation: `PreparationSettings`.
    """

    n_particles: int = 5000
    diameter: float = 5e-6
    seed: int = 0
    directory: str | None = None
    size_distribution: str = "mono"
    size_spread: float = 0.0
    size_file: str | None = None
    preparation: object = None
    #: a second material (`Mixture`, docs/mixtures.md; the mix_* and cross_* keys); None: one material
    mixture: object = None

    def __post_init__(self):
        from ..setups.agglomerate import PreparationSettings

        if self.n_particles < 2:
            raise InputError(f"[agglomerate] n_particles must be >= 2, got {self.n_particles}")
        if self.preparation is None:
            object.__setattr__(self, "preparation", PreparationSettings())
        self.sizes  # checks the size keys

    @property
    def sizes(self):
        """The primaries' `PrimarySizes` (docs/polydisperse.md)."""
        from ..setups.sizes import PrimarySizes

        return _wrap("agglomerate", PrimarySizes, diameter=self.diameter, distribution=self.size_distribution,
                     spread=self.size_spread, file=self.size_file)

    @property
    def radius(self) -> float:
        """Primary radius R [m]."""
        return 0.5 * self.diameter


@dataclass(frozen=True, kw_only=True)
class Axes:
    """Velocities V [m/s], surface energies gamma [J/m^2], rotations per (gamma, V, angle) and
    impact angles [deg] from the wall normal (docs/oblique.md; default the paper's 0 alone)."""

    velocities: tuple
    surface_energies: tuple
    rotations: int = 1
    angles: tuple = (0.0,)
    #: a collision study's offsets b [m] of B from A's line of approach (docs/collisions.md)
    impact_parameters: tuple = (0.0,)

    def check(self, section="axes"):
        for name, unit in (("velocities", "m_s"), ("surface_energies", "j_m2"), ("angles", "deg"),
                           ("impact_parameters", "m")):
            values = getattr(self, name)
            if not values:
                raise InputError(f"[{section}] {name}_{unit} has no values; give at least one")
            if len(set(values)) != len(values):
                raise InputError(f"[{section}] {name}_{unit} repeats a value: {list(values)}")
            labels = [f"{v:g}" for v in values]
            if len(set(labels)) != len(labels):
                raise InputError(f"[{section}] {name}_{unit} has values that agree to 6 significant digits "
                                 f"({list(values)}); point folders are named from them")
        steep = [a for a in self.angles if not 0.0 <= a < 90.0]
        if steep:
            raise InputError(f"[{section}] angles_deg must be in [0, 90) (from the wall normal), got {steep}")
        too_big = [g for g in self.surface_energies if g > MAX_SURFACE_ENERGY]
        if too_big:
            raise InputError(f"[{section}] surface_energies_j_m2 must be <= {MAX_SURFACE_ENERGY:g}, got {too_big}")


@dataclass(frozen=True, kw_only=True)
class RunSpec:
    """What each impact does (`ImpactSettings`, docs/model.md#impact-runs): SI units.

    time_after_contact [s]: a fixed end, this long after the first wall contact (None: each
    run ends at steady state or at max_time, docs/model.md#impact-runs). The other fields are `ImpactSettings`'s.
    """

    time_after_contact: float | None
    max_time: float | None
    dt: float | None
    time_step: str
    sample_interval: float
    snapshot_times: tuple
    early_stop: bool
    settle_time: float | None
    energy_fraction: float
    pancake_apex: float | None
    gap: float
    domain_half_width: float
    domain_height: float

    def end_time(self, velocity, angle=0.0):
        """Fixed end [s] from release for an impact at V [m/s] and `angle` [deg]: the approach at the
        normal speed V cos(angle), plus time_after_contact (None without one: steady state)."""
        from ..setups.impact import contact_time_after_release

        if self.time_after_contact is None:
            return None
        normal = velocity * math.cos(math.radians(angle)) if angle else velocity
        return contact_time_after_release(self.gap, normal) + self.time_after_contact

    def impact_settings(self, velocity, *, checkpoint_interval, threads, angle=0.0):
        """Keyword arguments of `agglodem.impact` besides the agglomerate and V."""
        return dict(end_time=self.end_time(velocity, angle), max_time=self.max_time, dt=self.dt, time_step=self.time_step,
                    sample_interval=self.sample_interval,
                    snapshot_times=tuple(self.snapshot_times), early_stop=self.early_stop,
                    settle_time=self.settle_time, energy_fraction=self.energy_fraction,
                    pancake_apex=self.pancake_apex, gap=self.gap, domain_half_width=self.domain_half_width,
                    domain_height=self.domain_height, checkpoint_interval=checkpoint_interval,
                    threads=threads)


def _run_defaults():
    return {s.name: s.default for s in by_table("run")}


@dataclass(frozen=True, kw_only=True)
class Execution:
    """How points run: wall seconds between checkpoints, numba threads per point, retries of a
    point whose task raised or whose worker died, and whether each run draws its own figures."""

    checkpoint_interval: float = 60.0
    threads_per_point: int = 1
    retries: int = 3
    run_figures: bool = False


@dataclass(frozen=True, kw_only=True)
class AnalysisSpec:
    """The master curve of damage ratio against Delta (paper Fig. 13): model and exclusions."""

    master_curve_model: str = "weibull"
    master_curve_exclude_regimes: tuple = ("pancaking",)

    def __post_init__(self):
        if self.master_curve_model not in MASTER_CURVE_MODELS:
            raise InputError(f"[analysis] master_curve_model must be one of {list(MASTER_CURVE_MODELS)}, "
                             f"got {self.master_curve_model!r}")
        bad = [r for r in self.master_curve_exclude_regimes if r not in REGIMES]
        if bad:
            raise InputError(f"[analysis] master_curve_exclude_regimes: unknown regime(s) {bad}; "
                             f"regimes are {list(REGIMES)}")


@dataclass(frozen=True)
class Point:
    """One impact of a study: gamma [J/m^2], V [m/s], rotation index and its seed, angle [deg]; or, in a
    collision study, one collision: impact_parameter b [m] (None: an impact), and B rotated by
    `rotation_seed_b`."""

    surface_energy: float
    velocity: float
    rotation: int
    rotation_seed: int
    angle: float = 0.0
    impact_parameter: float | None = None

    @property
    def collision(self) -> bool:
        return self.impact_parameter is not None

    @property
    def rotation_seed_b(self) -> int | None:
        """Seed of B's rotation in a collision: SeedSequence(rotation_seed, spawn_key=(1,)), so A and B differ."""
        if not self.collision:
            return None
        return int(np.random.SeedSequence(int(self.rotation_seed), spawn_key=(1,)).generate_state(1)[0])

    @property
    def name(self) -> str:
        """Folder name, e.g. g1e-05_v0.2_r0, or g0.02_v1_a30_r0 at 30 deg (normal impacts keep their names),
        or g0.02_v1_b2e-05_r0 for a collision at b = 20 um."""
        if self.collision:
            return f"g{self.surface_energy:g}_v{self.velocity:g}_b{self.impact_parameter:g}_r{self.rotation}"
        angle = f"_a{self.angle:g}" if self.angle else ""
        return f"g{self.surface_energy:g}_v{self.velocity:g}{angle}_r{self.rotation}"


def rotation_seed(base_seed, rotation):
    """Seed of rotation k from the study's base seed: numpy SeedSequence(base, spawn_key=(k,)).

    The same k gives the same orientation at every (gamma, V): the paper's impact locations.
    """
    return int(np.random.SeedSequence(int(base_seed), spawn_key=(int(rotation),)).generate_state(1)[0])


@dataclass(frozen=True, kw_only=True)
class Study:
    """A regime-map study: base configuration plus axes (module docstring). Load with
    `load_study`; `points()` expands it; `run_study` runs it."""

    name: str = "regime-map"
    seed: int = 0
    #: "impact" (the regime map) or "collision": each point collides the gamma's agglomerate with a
    #: copy of itself, rotated otherwise, at relative speed V and impact parameter b (docs/collisions.md)
    kind: str = "impact"
    material: Material = field(default_factory=Material)
    model: ContactModel = field(default_factory=lambda: ContactModel.named("thornton-yin"))
    agglomerate: AgglomerateSpec = field(default_factory=AgglomerateSpec)
    axes: Axes
    repeats: tuple = ()
    run: RunSpec
    execution: Execution = field(default_factory=Execution)
    analysis: AnalysisSpec = field(default_factory=AnalysisSpec)

    def __post_init__(self):
        if self.kind not in STUDY_KINDS:
            raise InputError(f"[study] kind must be one of {', '.join(STUDY_KINDS)}, got {self.kind!r}")
        self.axes.check()
        for k, ax in enumerate((self.axes, *self.repeats)):
            section = "axes" if k == 0 else f"repeats[{k - 1}]"
            if self.kind == "impact" and tuple(ax.impact_parameters) != (0.0,):
                raise InputError(f"[{section}] impact_parameters_m is an axis of a collision study: add "
                                 "[study] kind = \"collision\", or drop it")
            if self.kind == "collision" and tuple(ax.angles) != (0.0,):
                raise InputError(f"[{section}] angles_deg is an axis of impacts on the wall; a collision study "
                                 "has impact_parameters_m instead")
        if not self.model.adhesive:
            raise InputError(f"[model] normal law {self.model.normal!r} has no adhesion, and a study's surface "
                             "energies are positive: use the normal law 'jkr'")
        self.check_points()
        for k, rep in enumerate(self.repeats):
            section = f"repeats[{k}]"
            rep.check(section)
            for name, unit in (("velocities", "m_s"), ("surface_energies", "j_m2"), ("angles", "deg")):
                off = [v for v in getattr(rep, name) if v not in getattr(self.axes, name)]
                if off:
                    raise InputError(f"[{section}] {name}_{unit} {off} not on the [axes] {name}_{unit} "
                                     f"{list(getattr(self.axes, name))}; repeats choose points of the map"
                                     + _velocity_unit_hint(self.axes.velocities if name == "velocities" else ()))

    def check_points(self):
        """Refuse what the preparation or an impact of any point would refuse, and warn where they would
        (`SettingWarning`), naming the study file's keys: `agglodem study --dry-run` checks the same."""
        from ..physics.materials import rayleigh_time
        from ..setups.agglomerate import check_preparation_steps
        from ..setups.impact import check_velocity
        from ..simulation import check_time_step

        a, m = self.agglomerate, self.material
        from ..setups.agglomerate import primary_radii

        smallest, _ = primary_radii(a.sizes, a.n_particles, a.seed)  # the time steps follow the smallest
        check_preparation_steps(smallest, self.axes.surface_energies, m, self.model, a.preparation,
                                label="[agglomerate] diameter_m")
        setting("diameter").advise(a.diameter, "[agglomerate] diameter_m")
        for v in self.axes.velocities:
            check_velocity(v, a.radius, m, label="[axes] velocities_m_s")
        for v in self.axes.velocities:
            setting("velocity").advise(v, "[axes] velocities_m_s")
        if self.run.dt is not None:
            check_time_step(self.run.dt, rayleigh_time(0.5 * smallest, m.density, m.youngs_modulus, m.poisson_ratio),
                            label="[run] dt_s")

    @property
    def contact(self) -> ContactOptions:
        """The contact options of the study's model."""
        return self.model.options

    # -- points --
    def points(self) -> list[Point]:
        """Every point: the grid (gamma x V x angle x rotations) and the repeats, in gamma, V, angle,
        rotation order."""
        collision = self.kind == "collision"
        count = {}
        for g in self.axes.surface_energies:
            for v in self.axes.velocities:
                for a in self.axes.impact_parameters if collision else self.axes.angles:
                    count[(g, v, a)] = self.axes.rotations
        for rep in self.repeats:
            for g in rep.surface_energies:
                for v in rep.velocities:
                    for a in rep.impact_parameters if collision else rep.angles:
                        count[(g, v, a)] = max(count[(g, v, a)], rep.rotations)
        seeds = [rotation_seed(self.seed, k) for k in range(max(count.values()))]
        if collision:  # the third key is the impact parameter
            return [Point(g, v, k, seeds[k], 0.0, b) for (g, v, b), n in sorted(count.items()) for k in range(n)]
        return [Point(g, v, k, seeds[k], a) for (g, v, a), n in sorted(count.items()) for k in range(n)]

    def delta(self, velocity, surface_energy):
        """Delta = rho R^(5/3) E^(2/3) V^2 / gamma^(5/3) (Eq. 11) for this study's primaries (R the
        mean radius of unequal ones, as an impact's summary)."""
        from ..analysis.measures import delta_parameter

        m = self.material
        return delta_parameter(m.density, self.agglomerate.radius, m.youngs_modulus, velocity, surface_energy)

    def collision_settings(self, point: Point) -> dict:
        """`agglodem.collide` keyword arguments of a collision point, besides A, B and V: b, both
        rotations, and the [run] settings a collision shares (docs/collisions.md); gravity on."""
        r, e = self.run, self.execution
        end = None if r.time_after_contact is None else r.gap / point.velocity + r.time_after_contact
        return dict(impact_parameter=point.impact_parameter, rotation_seed=point.rotation_seed,
                    rotation_seed_b=point.rotation_seed_b, end_time=end, max_time=r.max_time, dt=r.dt, gap=r.gap,
                    sample_interval=r.sample_interval, settle_time=r.settle_time, energy_fraction=r.energy_fraction,
                    checkpoint_interval=e.checkpoint_interval, threads=e.threads_per_point)

    def impact_settings(self, point: Point) -> dict:
        """`agglodem.impact` keyword arguments of a point (threads and checkpoints from [execution])."""
        e = self.execution
        return dict(rotation_seed=point.rotation_seed, angle=point.angle,
                    **self.run.impact_settings(point.velocity, checkpoint_interval=e.checkpoint_interval,
                                               threads=e.threads_per_point, angle=point.angle))

    # -- file form --
    def to_toml_dict(self) -> dict:
        """The resolved study as TOML tables (every key; unit in each key name)."""
        return {
            "study": {"name": self.name, "seed": self.seed, **({"kind": self.kind} if self.kind != "impact" else {})},
            "material": _write_settings(asdict(self.material), by_table("material")),
            "model": _write_settings(model_values(self.model), by_table("model")),
            "agglomerate": {**_write_table(vars(self.agglomerate), _AGGLOMERATE_KEYS),
                            **_write_settings(_mixture_settings(self.agglomerate.mixture), MIX_SETTINGS),
                            "preparation": _write_settings(self.agglomerate.preparation.to_dict(),
                                                           by_table("agglomerate.preparation"))},
            "axes": _write_table(asdict(self.axes), _AXES_KEYS),
            "repeats": [_write_table(asdict(r), _AXES_KEYS) for r in self.repeats],
            "run": _write_settings(asdict(self.run), by_table("run")),
            "execution": _write_table(asdict(self.execution), _EXECUTION_KEYS),
            "analysis": _write_table(asdict(self.analysis), _ANALYSIS_KEYS),
        }

    def to_toml(self) -> str:
        return dumps_toml(self.to_toml_dict(), header=f"agglodem study (resolved): {self.name}")

    def identity(self) -> dict:
        """What decides the result of a point: two studies with the same identity share folders.

        (The agglomerate files themselves are checked against the study when a point needs them.)
        """
        d = self.to_toml_dict()
        d["agglomerate"].pop("directory", None)  # where the files are is not what they are
        if d["agglomerate"].get("size_distribution") == "mono":  # studies from before sizes could differ
            for key in ("size_distribution", "size_spread", "size_file"):
                d["agglomerate"].pop(key, None)
        if d["run"].get("time_step") == "table2":
            del d["run"]["time_step"]  # the step studies had before the option: their folders stay theirs
        kind = {"kind": self.kind} if self.kind != "impact" else {}  # impact studies keep their identity
        return {"seed": self.seed, **kind, **{k: d[k] for k in ("material", "model", "agglomerate", "run")}}


def _velocity_unit_hint(velocities) -> str:
    """ "; velocity is in metres per second: did you mean [0.2, 1] m/s ([20, 100] cm/s)?" where a
    velocity is far outside the advised range (`Range.far_outside`) and every velocity read in one
    of the units likely meant would be in it; "" otherwise."""
    s = setting("velocity")
    if not velocities or not any(s.advised_range.far_outside(v) for v in velocities):
        return ""
    for unit, factor in s.mistaken_units:
        if all(v * factor in s.advised_range for v in velocities):
            meant = ", ".join(f"{v * factor:g}" for v in velocities)
            given = ", ".join(f"{v:g}" for v in velocities)
            return f"; {s.in_units()}: did you mean [{meant}] m/s ([{given}] {unit})?"
    return ""


def _study_from_tables(raw: dict) -> Study:
    from ..setups.agglomerate import PreparationSettings

    unknown = sorted(set(raw) - set(_SECTIONS) - {"preset", "_base_dir", "_repeats_of_preset"})
    if unknown:
        raise InputError(f"unknown section{'s' if len(unknown) > 1 else ''} or key {', '.join(unknown)} in the "
                         f"study file; known: preset, {', '.join(f'[{s}]' for s in _SECTIONS)}")
    top = _read_table("study", raw.get("study", {}), _STUDY_KEYS, {"name": "regime-map", "seed": 0, "kind": "impact"})

    material = _wrap("material", Material,
                     **_read_settings("material", raw.get("material", {}), by_table("material")))

    model = _read_settings("model", raw.get("model", {}), by_table("model"))
    options = {s.name for s in by_table("model") if s.owner == "ContactOptions"}
    legacy = _read_settings("contact", raw.get("contact", {}), [s for s in by_table("model") if s.name in options])
    both = sorted(set(legacy) & set(model))
    if both:
        raise InputError(f"{', '.join(both)} given in [model] and in [contact]; [model] holds the options now: "
                         "drop [contact]")
    model = _wrap("model", contact_model, values={**legacy, **model})
    agg_raw = dict(raw.get("agglomerate", {}))
    prep_raw = agg_raw.pop("preparation", {})
    mix_keys = {m.toml for m in MIX_SETTINGS}
    mix_raw = {k: agg_raw.pop(k) for k in list(agg_raw) if k in mix_keys}
    agg = _read_table("agglomerate", agg_raw, _AGGLOMERATE_KEYS,
                      {"n_particles": 5000, "diameter": 5e-6, "seed": 0, "directory": None,
                       "size_distribution": "mono", "size_spread": 0.0, "size_file": None})
    prep = _read_settings("agglomerate.preparation", prep_raw, by_table("agglomerate.preparation"))
    agg["preparation"] = _wrap("agglomerate.preparation", PreparationSettings, **prep)
    if agg["directory"] is not None:
        agg["directory"] = str((Path(raw.get("_base_dir", ".")) / agg["directory"]).resolve())
    if agg["size_file"] is not None:  # as the directory: relative to the study file
        agg["size_file"] = str((Path(raw.get("_base_dir", ".")) / agg["size_file"]).resolve())
    agg["mixture"] = _wrap("agglomerate", mixture_of, values=_read_settings("agglomerate", mix_raw, MIX_SETTINGS),
                           material=material)
    agglomerate = AgglomerateSpec(**agg)

    axes_raw = raw.get("axes")
    if axes_raw is None:
        raise InputError("the study file has no [axes]: give velocities_m_s and surface_energies_j_m2")
    ax = _read_table("axes", axes_raw, _AXES_KEYS, {"rotations": 1, "angles": (0.0,), "impact_parameters": (0.0,)})
    for k in ("velocities", "surface_energies"):
        if ax[k] is None:
            raise InputError(f"[axes] needs {k}_{'m_s' if k == 'velocities' else 'j_m2'}")
    axes = Axes(**ax)

    reps_raw = raw.get("repeats", [])
    if not isinstance(reps_raw, list):
        raise InputError("repeats must be an array of tables ([[repeats]])")
    repeats = []
    for k, rep in enumerate(reps_raw):
        r = _read_table(f"repeats[{k}]", rep, _AXES_KEYS, {"rotations": 1})
        for name in ("velocities", "surface_energies", "angles", "impact_parameters"):
            if r[name] is None:
                r[name] = getattr(axes, name)
        repeats.append(Axes(**r))
    preset = raw.get("_repeats_of_preset")
    if preset:
        axes.check()  # the axes' own faults first
    for rep in repeats if preset else ():  # [[repeats]] the user did not write: say what they did write
        for name, unit in (("velocities", "m_s"), ("surface_energies", "j_m2")):
            off = [v for v in getattr(rep, name) if v not in getattr(axes, name)]
            if off:
                raise InputError(
                    f"[axes] {name}_{unit} {list(getattr(axes, name))} leaves out {off}, where the preset {preset!r} "
                    f"repeats points with more rotations (its [[repeats]]); add them to [axes], or give your own "
                    f"[[repeats]] (`repeats = []` for none)"
                    + _velocity_unit_hint(axes.velocities if name == "velocities" else ()))

    run = RunSpec(**{**_run_defaults(), **_read_settings("run", raw.get("run", {}), by_table("run"))})
    _wrap("run", _check_impact_settings, run=run, velocities=axes.velocities)
    execution = Execution(**_read_table("execution", raw.get("execution", {}), _EXECUTION_KEYS, asdict(Execution())))
    analysis = AnalysisSpec(**_read_table("analysis", raw.get("analysis", {}), _ANALYSIS_KEYS,
                                          asdict(AnalysisSpec())))
    return Study(name=top["name"], seed=top["seed"], kind=top["kind"], material=material, model=model, agglomerate=agglomerate,
                 axes=axes, repeats=tuple(repeats), run=run, execution=execution, analysis=analysis)


def _check_impact_settings(run: RunSpec, velocities):
    """Let `ImpactSettings` check the combination once per velocity (its own rules)."""
    from ..errors import SettingWarning
    from ..setups.impact import ImpactSettings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SettingWarning)  # `Study.check_points` warns, naming the study's keys
        for v in velocities:
            ImpactSettings(velocity=v, **{k: x for k, x in run.impact_settings(v, checkpoint_interval=0.0,
                                                                                threads=None).items()})


# --- presets ----------------------------------------------------------------------------------------

#: The paper's regime map (docs/model.md#the-study) with its agglomerate (5000 primaries, Table 2), plus four
#: impact orientations where the paper looks at them: gamma = 0.02 at V = 1, 3, 5 (Fig. 2) and the
#: rebound points of gamma = 1 (Fig. 5 error bars).
DEFAULT_PRESET = {
    "study": {"name": "regime-map", "seed": 0},
    "agglomerate": {"n_particles": 5000, "diameter_m": 5e-6, "seed": 0},
    "axes": {"velocities_m_s": [0.002, 0.02, 0.2, 0.5, 1.0, 3.0, 5.0],
             "surface_energies_j_m2": [1e-7, 1e-6, 1e-5, 4e-5, 1e-4, 1e-3, 1e-2, 2e-2, 1e-1, 1.0],
             "rotations": 1},
    "repeats": [
        {"surface_energies_j_m2": [0.02], "velocities_m_s": [1.0, 3.0, 5.0], "rotations": 4},
        {"surface_energies_j_m2": [1.0], "velocities_m_s": [0.2, 0.5, 1.0, 3.0, 5.0], "rotations": 4},
    ],
}

#: A laptop-sized map: 250 primaries, 3 x 3 points spanning rebound to shattering, 50 us after
#: contact, two orientations at one point (so that every figure has data).
QUICK_PRESET = {
    "study": {"name": "quick", "seed": 0},
    "agglomerate": {"n_particles": 250, "diameter_m": 5e-6, "seed": 0},
    "axes": {"velocities_m_s": [0.2, 1.0, 5.0], "surface_energies_j_m2": [1e-4, 1e-2, 1.0], "rotations": 1},
    "repeats": [{"surface_energies_j_m2": [1e-2], "velocities_m_s": [1.0], "rotations": 2}],
    "run": {"time_after_contact_s": 50e-6, "snapshot_times_s": [0.0, 1e-6, 10e-6]},
    "execution": {"checkpoint_interval_s": 30.0},
}

PRESETS = {"default": DEFAULT_PRESET, "quick": QUICK_PRESET}


def _merge(base: dict, override: dict) -> dict:
    """Tables merge key by key; other values (arrays of tables included) replace."""
    out = copy.deepcopy(base)
    for k, v in override.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def load_study(path=None, *, preset=None) -> Study:
    """A `Study` from a TOML file, a preset name ("default", "quick"), or a file on a preset.

    A file may name its base with a top-level `preset = "quick"`; its tables then override
    the preset's key by key (`[[repeats]]` replaces the preset's list). Unknown sections or
    keys, values out of range and empty axes raise InputError naming the key.
    """
    raw = {}
    if path is not None:
        path = Path(path)
        if not path.is_file():
            raise InputError(f"study file {path} does not exist")
        try:
            raw = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"{path} is not valid TOML: {exc}") from exc
    name = raw.pop("preset", None)
    if name is not None and preset is not None and name != preset:
        raise InputError(f"the study file names preset {name!r} but {preset!r} was asked for")
    name = name or preset or ("default" if path is None else None)
    base = {}
    if name is not None:
        if name not in PRESETS:
            raise InputError(f"unknown preset {name!r}; presets: {', '.join(PRESETS)}")
        base = PRESETS[name]
    merged = _merge(base, raw)
    if base.get("repeats") and "repeats" not in raw:
        merged["_repeats_of_preset"] = name
    if path is not None:
        merged["_base_dir"] = str(path.resolve().parent)  # relative paths in the file are from its folder
    return _study_from_tables(merged)


# --- TOML writing (tomllib only reads) ------------------------------------------------------------


