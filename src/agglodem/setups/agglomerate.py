"""Agglomerate preparation (docs/preparation.md, paper 2.2) and agglomerate files.

Stages, gravity and the wall off throughout (docs/preparation.md gives the reasons and the
measured figures):

1. insertion: N non-overlapping primaries placed uniformly at random in a sphere of radius
   R (N/phi_0)^(1/3) (random sequential insertion, seeded numpy Generator, cell grid);
2. packing: a centripetal pull a_c towards the centre at the packing surface energy
   gamma_pack, with a preparation drag -c v on every particle (and the spins damped at the same
   rate, see `_run`), until the kinetic energy per particle is below
   `packing_kinetic_energy_ratio` m a_c R;
3. ramp (one per member of a family, each from the same packing): gamma goes from gamma_pack
   to the target (geometrically) while the pull goes to zero, never exceeding
   a_c (gamma/gamma_pack), so the pull never outweighs the cohesion that held the packing;
4. relaxation: target gamma, no pull, drag on, until the kinetic energy per particle is below
   the residual threshold (`residual_kinetic_energy_threshold`);
5. quiet check: no pull, no drag, no gravity; the agglomerate must keep all its bonds.

Measures (docs/preparation.md#measures): R_g is the RMS distance of the particle centres from their
centroid, R_agg = sqrt(5/3) R_g, D = 2 R_agg, phi = sum(R_i^3) / R_agg^3; the mean
coordination number is 2 (bonded pairs) / N, stretched bonds included (docs/model.md#measurements).

An `Agglomerate` saves to an HDF5 file (kind "agglomerate") that reloads exactly and from
which `Agglomerate.simulation()` restarts with every bond and its tangential state.
"""

from __future__ import annotations

import contextlib
import math
import time as wallclock
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from .. import __version__
from ..analysis.fragments import fragment_labels, fragment_sizes
from ..config import check_known_keys
from ..errors import FileFormatError, InputError
from ..io.hdf5_state import read_state, write_state
from ..physics.contact.model import ContactModel, ContactOptions, as_model
from ..physics.contact.normal import critical_overlap, pull_off_force, zero_load_radius
from ..physics.materials import (RAYLEIGH_TIME_DEFAULT_S, TABLE2_TIME_STEPS, Material, pair_parameters, particle_mass,
                                rayleigh_time)
from ..simulation import Simulation
from ..physics.contact.history import BONDED, BREAKS
from ..settings.definitions import MAX_SURFACE_ENERGY, setting
from ..settings.schema import validate
from .mixture import Mixture, assign_species

KIND = "agglomerate"
#: Layout of the agglomerate file inside the agglodem HDF5 container; bump on any change.
LAYOUT_VERSION = 1


#: Table 2 time steps [s] for the default material, largest first; another material gets the
#: same fractions of its Rayleigh time (as `physics.materials.default_time_step`).
TABLE2_STEPS_S = tuple(dt for _, dt in TABLE2_TIME_STEPS)

#: Energy of one bond cycle in units of P_c alpha_F (docs/model.md#normal-contact).
BOND_ENERGY_FACTOR = 0.935503

_CONTACT_KEYS = ("pair_i", "pair_j", "history_f", "history_i", "wall_history_f", "wall_history_i")
_CONTACT_UNITS = {"contacts/pair_i": "1", "contacts/pair_j": "1",
                  "contacts/wall_history_f": "mixed (columns as history_f)", "contacts/wall_history_i": "1"}


class PreparationWarning(UserWarning):
    """A preparation stage ended without meeting its target (the log says which)."""


@dataclass(frozen=True, kw_only=True)
class PreparationSettings:
    """How an agglomerate is prepared; SI units. Stages and defaults: docs/preparation.md.

    insertion_solid_fraction: phi_0 of the insertion sphere, radius R (N/phi_0)^(1/3) [-]
      (0.228: 70 um for 5000 primaries of 5 um, as the LAMMPS reference).
    centripetal_acceleration: a_c of the packing pull [m/s^2] (the paper: g; see the docs).
    packing_surface_energy: gamma_pack during the pull [J/m^2].
    drag_rate: c of the preparation drag -c v [1/s], on in stages 2-4.
    packing_min_time, packing_max_time: bounds of the packing stage [s].
    packing_kinetic_energy_ratio: the packing is stable when KE/particle < this * m a_c R [-].
    ramp_time: duration of the gamma ramp [s]; ramp_updates: how many times gamma and the
      pull are updated during it.
    relax_min_time, relax_max_time: bounds of the relaxation [s].
    residual_kinetic_energy: the relaxation ends when KE/particle (translation and rotation)
      is below this [J] and below residual_bond_energy_fraction times the energy of one bond
      cycle W = 0.935503 P_c alpha_F (`residual_kinetic_energy_threshold`).
    quiet_time: the quiet check without drag [s].
    min_steps_per_bond_period: the ramp and later stages use the largest Table 2 step that
      resolves the zero-load bond period 2 pi sqrt(m*/(1.2 E* a0)) with this many steps.
    check_interval: simulated time between convergence checks [s].
    skin_fraction: Verlet skin in units of the smallest radius [-].
    """

    insertion_solid_fraction: float = 0.228
    centripetal_acceleration: float = 1.0e4
    packing_surface_energy: float = 1.0e-3
    drag_rate: float = 5.0e4
    packing_min_time: float = 150e-6
    packing_max_time: float = 1.0e-3
    packing_kinetic_energy_ratio: float = 1.0e-4
    ramp_time: float = 100e-6
    ramp_updates: int = 200
    relax_min_time: float = 10e-6
    relax_max_time: float = 1.0e-3
    residual_kinetic_energy: float = 1.0e-21
    residual_bond_energy_fraction: float = 1.0e-2
    quiet_time: float = 20e-6
    min_steps_per_bond_period: float = 25.0
    check_interval: float = 5e-6
    skin_fraction: float = 0.5

    def __post_init__(self):
        validate(self)  # ranges and units: agglodem.settings (docs/options.md)
        if self.packing_min_time > self.packing_max_time or self.relax_min_time > self.relax_max_time:
            raise InputError("a stage's min time must not exceed its max time")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "PreparationSettings":
        check_known_keys(cls, d, "preparation settings")
        return cls(**d)


# --- measures --------------------------------------------------------------------------------


def agglomerate_radius(positions, radii=None):
    """R_agg = sqrt(5/3) R_g [m], R_g the RMS distance of the centres from their centroid (docs/preparation.md);
    for unequal primaries (`radii` given, not all equal) mass-weighted: R_g^2 = sum m_i |x_i - x_c|^2 / M
    about the centre of mass, m_i in proportion to R_i^3 (docs/polydisperse.md)."""
    x = np.asarray(positions, dtype=np.float64)
    if radii is not None:
        r = np.asarray(radii, dtype=np.float64)
        if not np.all(r == r[0]):
            w = r**3 / math.fsum(r**3)
            d = x - w @ x
            return math.sqrt(5.0 / 3.0) * math.sqrt(float(w @ np.sum(d * d, axis=1)))
    r_g = math.sqrt(float(np.mean(np.sum((x - x.mean(axis=0)) ** 2, axis=1))))
    return math.sqrt(5.0 / 3.0) * r_g


def solid_fraction(positions, radii):
    """phi = sum(R_i^3) / R_agg^3 (docs/preparation.md; N R^3 / R_agg^3 for equal primaries)."""
    return float(np.sum(np.asarray(radii, dtype=np.float64) ** 3)) / agglomerate_radius(positions, radii) ** 3


def _measures(positions, radii, bond_i, bond_j):
    """D [m], phi, mean coordination, bonds and fragments of a state (docs/preparation.md#measures)."""
    n = radii.size
    r_agg = agglomerate_radius(positions, radii)
    labels = fragment_labels(n, bond_i, bond_j)
    return {
        "diameter_m": 2.0 * r_agg,
        "solid_fraction": float(np.sum(radii**3)) / r_agg**3,
        "coordination_number": 2.0 * bond_i.size / n,
        "bonds": int(bond_i.size),
        "fragments": int(fragment_sizes(labels).size),
    }


def _sim_measures(sim):
    rows = np.nonzero(sim.pair_hi[:, BONDED])[0]
    m = _measures(sim.positions, sim.radii, sim.pair_i[rows], sim.pair_j[rows])
    m["kinetic_energy_per_particle_j"] = _ke_per_particle(sim)
    return m


def bond_cycle_energy(surface_energy, radius, material: Material):
    """W = 0.935503 P_c alpha_F [J]: work to break one bond of two primaries of `radius`
    (docs/model.md#normal-contact)."""
    return bond_energy(surface_energy, radius, pair_parameters(material, surface_energy).effective_modulus)


def bond_energy(surface_energy, radius, effective_modulus):
    """W = 0.935503 P_c alpha_F [J] of two primaries of `radius` [m] with E* [Pa] (docs/model.md#normal-contact)."""
    r_red = 0.5 * radius
    p_c = pull_off_force(surface_energy, r_red)
    return BOND_ENERGY_FACTOR * p_c * critical_overlap(p_c, r_red, effective_modulus)


def preparation_time_step(surface_energy, radius, material: Material, min_steps_per_period=25.0):
    """Largest Table 2 step [s] resolving the zero-load bond period with `min_steps_per_period`.

    Period 2 pi sqrt(m*/k_n(a0)), k_n(a0) = 1.2 E* a0 (docs/model.md#normal-contact), for two primaries of
    `radius`. gamma = 1 gives 5.3e-9 s (33.5 steps; 13.7 at 1.3e-8 s), gamma <= 0.2 1.3e-8 s.
    """
    scale = rayleigh_time(radius, material.density, material.youngs_modulus, material.poisson_ratio)
    scale /= RAYLEIGH_TIME_DEFAULT_S
    steps = [dt if scale == 1.0 else dt * scale for dt in TABLE2_STEPS_S]
    if surface_energy <= 0:
        return steps[0]
    params = pair_parameters(material, surface_energy)
    r_red = 0.5 * radius
    a0 = zero_load_radius(pull_off_force(surface_energy, r_red), r_red, params.effective_modulus)
    m_red = 0.5 * particle_mass(radius, material.density)
    period = 2.0 * math.pi * math.sqrt(m_red / (1.2 * params.effective_modulus * a0))
    for dt in steps:
        if period / dt >= min_steps_per_period:
            return dt
    return period / min_steps_per_period


# --- the agglomerate -----------------------------------------------------------------------


@dataclass(eq=False)
class Agglomerate:
    """A prepared agglomerate (docs/preparation.md): state, bonds with tangential history, provenance.

    positions [m], velocities [m/s], angular_velocities [rad/s]: (N, 3); radii [m]: (N,).
    contacts: `Simulation.contact_state()` (pair_i, pair_j, history_f, history_i,
    wall_history_f, wall_history_i). surface_energy: gamma [J/m^2] it was prepared with;
    material: with that gamma; model: the `ContactModel` (options: its options); seed: of the insertion.
    settings: the `PreparationSettings`; packing: measures after the pull, before the ramp
    (where the targets of docs/preparation.md apply); log: one dict per stage (simulated time, steps, wall
    time, dt, KE/particle, D, phi, coordination, bonds, breaks). Equality is exact.
    """

    positions: np.ndarray
    radii: np.ndarray
    velocities: np.ndarray
    angular_velocities: np.ndarray
    contacts: dict
    surface_energy: float
    material: Material
    model: ContactModel
    seed: int
    settings: PreparationSettings
    packing: dict
    log: list = field(default_factory=list)
    agglodem_version: str = __version__
    #: how the primary sizes were drawn (`PrimarySizes.to_dict()`; None: equal primaries, the paper's)
    sizes: dict | None = None
    #: each primary's species (N,) and the second material (docs/mixtures.md); None: one material
    species: np.ndarray | None = None
    mixture: Mixture | None = None

    @property
    def materials(self) -> tuple:
        """The species' materials, each with its gamma: (material,) or (species 0, species 1)."""
        first = self.material.with_surface_energy(self.surface_energy)
        return (first,) if self.mixture is None else self.mixture.materials(first)

    @property
    def masses(self) -> np.ndarray:
        """Primary masses [kg], each of its species' density."""
        densities = np.array([m.density for m in self.materials])
        return particle_mass(self.radii, densities[0] if self.species is None else densities[self.species])

    @property
    def options(self) -> ContactOptions:
        """The contact options of the agglomerate's model."""
        return self.model.options

    # -- measures --
    @property
    def n_particles(self) -> int:
        return int(self.radii.size)

    @property
    def bonds(self):
        """(i, j) index arrays of the bonded pairs (stretched bonds included)."""
        rows = np.nonzero(self.contacts["history_i"][:, BONDED])[0]
        return self.contacts["pair_i"][rows], self.contacts["pair_j"][rows]

    @property
    def n_bonds(self) -> int:
        return int(self.bonds[0].size)

    @property
    def diameter(self) -> float:
        """Agglomerate diameter D = 2 sqrt(5/3) R_g [m] (docs/preparation.md)."""
        return 2.0 * agglomerate_radius(self.positions, self.radii)

    @property
    def solid_fraction(self) -> float:
        """phi = sum(R_i^3) / R_agg^3 (docs/preparation.md)."""
        return solid_fraction(self.positions, self.radii)

    @property
    def coordination_number(self) -> float:
        """Mean bonded contacts per particle, 2 B / N (docs/model.md#measurements)."""
        return 2.0 * self.n_bonds / self.n_particles

    @property
    def kinetic_energy_per_particle(self) -> float:
        """Translational plus rotational kinetic energy per particle [J]."""
        m = self.masses
        trans = 0.5 * float(np.dot(m, np.sum(self.velocities**2, axis=1)))
        rot = 0.5 * float(np.dot(0.4 * m * self.radii**2, np.sum(self.angular_velocities**2, axis=1)))
        return (trans + rot) / self.n_particles

    @property
    def holds_together(self) -> bool:
        """The quiet check broke no bond and left one fragment."""
        quiet = [s for s in self.log if s.get("stage") == "quiet"]
        return bool(quiet) and quiet[-1]["bond_breaks"] == 0 and quiet[-1]["fragments"] == 1

    def measures(self) -> dict:
        """D [m], phi, coordination, bonds, fragments and KE/particle [J] now."""
        m = _measures(self.positions, self.radii, *self.bonds)
        m["kinetic_energy_per_particle_j"] = self.kinetic_energy_per_particle
        return m

    # -- restart --
    def simulation(self, **kwargs) -> Simulation:
        """A `Simulation` restarted from this agglomerate with its bonds (docs/model.md#normal-contact).

        The material carries the agglomerate's gamma, and the model is the agglomerate's;
        keyword arguments go to `Simulation` (default here: wall=False, gravity=False,
        the preparation conditions; the impact stage places it above the wall).
        """
        kwargs.setdefault("wall", False)
        kwargs.setdefault("gravity", False)
        if "options" not in kwargs:
            kwargs.setdefault("model", self.model)
        if self.mixture is not None:
            kwargs.setdefault("species", self.species)
            kwargs.setdefault("cross_pair", self.mixture.cross)
        return Simulation(self.positions, self.radii, self.velocities,
                          self.materials if self.mixture is not None else self.materials[0],
                          angular_velocities=self.angular_velocities,
                          contacts={k: np.array(v, copy=True) for k, v in self.contacts.items()}, **kwargs)

    # -- files --
    def save(self, path) -> Path:
        """Write the agglomerate to an HDF5 file (atomically: no partial file is ever left)."""
        path = Path(path)
        write_state(
            path, KIND,
            arrays={"positions": self.positions, "radii": self.radii, "velocities": self.velocities,
                    "angular_velocities": self.angular_velocities,
                    **({"species": self.species} if self.mixture is not None else {})},
            groups={"contacts": {k: self.contacts[k] for k in _CONTACT_KEYS}},
            units={**_CONTACT_UNITS, **({"species": "1"} if self.mixture is not None else {})},
            attrs={
                "agglomerate_layout_version": np.int64(LAYOUT_VERSION),
                "n_particles": np.int64(self.n_particles),
                "surface_energy_j_m2": float(self.surface_energy),
                "seed": np.int64(self.seed),
                "material": asdict(self.material),
                "contact_options": self.options.to_dict(),
                "contact_model": self.model.to_dict(),
                "preparation_settings": self.settings.to_dict(),
                "packing": self.packing,
                "preparation_log": self.log,
                "measures": self.measures(),
                "prepared_with_agglodem_version": self.agglodem_version,
                **({"primary_sizes": self.sizes} if self.sizes is not None else {}),
                **({"mixture": self.mixture.to_dict()} if self.mixture is not None else {}),
            },
        )
        return path

    def __eq__(self, other):
        if not isinstance(other, Agglomerate):
            return NotImplemented
        arrays = ("positions", "radii", "velocities", "angular_velocities")
        return (all(_same_array(getattr(self, a), getattr(other, a)) for a in arrays)
                and set(self.contacts) == set(other.contacts)
                and all(_same_array(self.contacts[k], other.contacts[k]) for k in self.contacts)
                and (self.species is None) == (other.species is None)
                and (self.species is None or _same_array(self.species, other.species))
                and (self.surface_energy, self.material, self.model, self.seed, self.settings, self.packing,
                     self.log, self.agglodem_version, self.sizes, self.mixture)
                == (other.surface_energy, other.material, other.model, other.seed, other.settings,
                    other.packing, other.log, other.agglodem_version, other.sizes, other.mixture))

    def __repr__(self):
        return (f"Agglomerate(N={self.n_particles}, gamma={self.surface_energy:g} J/m^2, "
                f"D={self.diameter * 1e6:.2f} um, phi={self.solid_fraction:.4f}, "
                f"Z={self.coordination_number:.3f}, bonds={self.n_bonds}, seed={self.seed})")


def _same_array(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def load_agglomerate(path) -> Agglomerate:
    """Read an agglomerate file written by `Agglomerate.save` (exact arrays).

    Raises InputError if the file is missing, FileFormatError if it is not an agglodem
    agglomerate or has a layout this agglodem does not read.
    """
    arrays, attrs, groups = read_state(path, KIND)
    layout = attrs.get("agglomerate_layout_version")
    if layout != LAYOUT_VERSION:
        raise FileFormatError(f"{path}: agglomerate layout version {layout!r}, this agglodem "
                              f"{__version__} reads version {LAYOUT_VERSION}; rebuild it with `agglodem build`")
    missing = [a for a in ("positions", "radii", "velocities", "angular_velocities") if a not in arrays]
    missing += [f"contacts/{k}" for k in _CONTACT_KEYS if k not in groups.get("contacts", {})]
    missing += [a for a in ("surface_energy_j_m2", "seed", "material", "contact_options",
                            "preparation_settings", "packing", "preparation_log", "prepared_with_agglodem_version")
                if a not in attrs]
    if missing:
        raise FileFormatError(f"{path}: agglomerate file lacks {missing}")
    try:
        material = Material.from_dict(attrs["material"])
        # files from before the model slots hold the default model's options only
        model = (ContactModel.from_dict(attrs["contact_model"]) if "contact_model" in attrs
                 else as_model(options=ContactOptions.from_dict(attrs["contact_options"])))
        settings = PreparationSettings.from_dict(attrs["preparation_settings"])
        mixture = Mixture.from_dict(attrs["mixture"]) if "mixture" in attrs else None
        if (mixture is None) != ("species" not in arrays):
            raise InputError("a two-material agglomerate needs both its species array and its mixture record")
    except InputError as exc:
        raise FileFormatError(f"{path}: {exc}") from exc
    return Agglomerate(
        positions=arrays["positions"], radii=arrays["radii"], velocities=arrays["velocities"],
        angular_velocities=arrays["angular_velocities"],
        contacts={k: groups["contacts"][k] for k in _CONTACT_KEYS},
        surface_energy=float(attrs["surface_energy_j_m2"]), material=material, model=model,
        seed=int(attrs["seed"]), settings=settings, packing=attrs["packing"], log=attrs["preparation_log"],
        agglodem_version=str(attrs["prepared_with_agglodem_version"]),
        sizes=attrs.get("primary_sizes"),
        species=None if mixture is None else np.asarray(arrays["species"], dtype=np.int64), mixture=mixture,
    )


# --- stage 1: random sequential insertion ------------------------------------------------------


def insert_random(n_particles, radius, region_radius, rng, max_attempts_per_particle=1000):
    """Centres [m] of N spheres of `radius` [m], non-overlapping, uniform in a sphere (docs/preparation.md, stage 1).

    Random sequential insertion: candidates uniform in the ball of radius
    region_radius - radius, accepted when no accepted centre is closer than 2 radius
    (checked on a cubic cell grid of side 2 radius). rng: a numpy Generator.
    """
    limit = region_radius - radius
    if limit <= 0:
        raise InputError(f"insertion sphere of radius {region_radius:.3e} m cannot hold a sphere of "
                         f"radius {radius:.3e} m")
    cell = 2.0 * radius
    contact2 = cell * cell
    grid: dict[tuple[int, int, int], list[int]] = {}
    centres = np.empty((n_particles, 3))
    count = 0
    attempts = 0
    max_attempts = max_attempts_per_particle * n_particles
    while count < n_particles:
        batch = rng.uniform(-limit, limit, size=(4096, 3))
        for p in batch[np.einsum("ij,ij->i", batch, batch) <= limit * limit]:
            attempts += 1
            if attempts > max_attempts:
                raise InputError(f"random insertion placed only {count} of {n_particles} spheres; "
                                 "lower insertion_solid_fraction")
            key = (int(math.floor(p[0] / cell)), int(math.floor(p[1] / cell)), int(math.floor(p[2] / cell)))
            if not _free(p, key, grid, centres, contact2):
                continue
            centres[count] = p
            grid.setdefault(key, []).append(count)
            count += 1
            if count == n_particles:
                break
    return centres


def insert_random_sized(radii, region_radius, rng, max_attempts_per_particle=1000):
    """Centres [m] of spheres of unequal `radii` [m], non-overlapping, uniform in a sphere (stage 1 for
    polydisperse primaries, docs/polydisperse.md).

    As `insert_random`, the largest first (a large sphere finds room while the region is empty),
    each candidate uniform in the ball of radius region_radius - R_i, accepted when it overlaps no
    accepted sphere (checked on a cubic grid of side 2 max R). Returns the centres in the order of
    `radii`.
    """
    radii = np.asarray(radii, dtype=np.float64)
    n = radii.size
    if region_radius - radii.max() <= 0:
        raise InputError(f"insertion sphere of radius {region_radius:.3e} m cannot hold a sphere of "
                         f"radius {radii.max():.3e} m")
    cell = 2.0 * float(radii.max())
    grid: dict[tuple[int, int, int], list[int]] = {}
    centres = np.empty((n, 3))
    attempts = 0
    max_attempts = max_attempts_per_particle * n
    for count, i in enumerate(np.argsort(-radii, kind="stable")):
        limit = region_radius - radii[i]
        while True:
            p = rng.uniform(-limit, limit, size=3)
            if p @ p > limit * limit:
                continue
            attempts += 1
            if attempts > max_attempts:
                raise InputError(f"random insertion placed only {count} of {n} spheres; "
                                 "lower insertion_solid_fraction")
            key = (int(math.floor(p[0] / cell)), int(math.floor(p[1] / cell)), int(math.floor(p[2] / cell)))
            if _free_sized(p, radii[i], key, grid, centres, radii):
                centres[i] = p
                grid.setdefault(key, []).append(int(i))
                break
    return centres


def _grid_neighbours(key, grid):
    """The accepted spheres in the 27 grid cells around cell `key`."""
    kx, ky, kz = key
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                yield from grid.get((kx + dx, ky + dy, kz + dz), ())


def _free_sized(p, r, key, grid, centres, radii):
    for q in _grid_neighbours(key, grid):
        d = p - centres[q]
        if d @ d < (r + radii[q]) ** 2:
            return False
    return True


def _free(p, key, grid, centres, contact2):
    for q in _grid_neighbours(key, grid):
        d = p - centres[q]
        if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < contact2:
            return False
    return True


# --- stages 2-5 ------------------------------------------------------------------------------


@dataclass
class _Packing:
    """The packed state shared by every member of a family."""

    positions: np.ndarray
    velocities: np.ndarray
    angular_velocities: np.ndarray
    contacts: dict
    radii: np.ndarray
    measures: dict
    log: list
    species: np.ndarray | None = None


@contextlib.contextmanager
def _bar(progress, total, desc):
    """A tqdm bar over `total` steps, or None without progress."""
    if not progress:
        yield None
        return
    from tqdm import tqdm
    with tqdm(total=total, unit="step", desc=desc, leave=False, dynamic_ncols=True) as bar:
        yield bar


def _run(sim, n_steps, bar):
    """Advance n_steps, then damp the spins as the drag damps translation; update the bar.

    The engine's preparation drag acts on velocities only, and a primary held between two
    opposite bonds spins about their axis without slip or damping (no twisting or rolling
    resistance, docs/model.md#tangential-contact): such spins would persist for ever. So while the drag is on, the
    angular velocities are multiplied by exp(-c n dt) after each chunk of n steps.
    """
    done = sim.run_steps(n_steps)
    if sim.drag_rate > 0:
        sim.angular_velocities *= math.exp(-sim.drag_rate * done * sim.dt)
    if bar is not None:
        bar.update(done)
        bar.set_postfix_str(f"KE/particle={_ke_per_particle(sim):.2e} J")


def _mark(sim):
    """(wall clock, step, bond breaks) at the start of a stage, for `_record`."""
    return wallclock.perf_counter(), sim.step, sim.bond_break_events


def _record(sim, stage, mark, **extra):
    """Log entry of a stage begun at `mark`: settings in force, cost, and the measures now."""
    start_wall, start_step, breaks_before = mark
    entry = {"stage": stage, "surface_energy_j_m2": float(sim.surface_energy),
             "centripetal_acceleration_m_s2": float(sim.centripetal_acceleration),
             "drag_rate_1_s": float(sim.drag_rate), "dt_s": float(sim.dt),
             "steps": int(sim.step - start_step), "simulated_time_s": float((sim.step - start_step) * sim.dt),
             "wall_time_s": float(wallclock.perf_counter() - start_wall),
             "bond_breaks": int(sim.bond_break_events - breaks_before)}
    entry.update(_sim_measures(sim))
    entry.update(extra)
    return entry


def _until(sim, settings, min_time, max_time, converged, bar):
    """Run check_interval chunks until `converged(sim)` (after min_time) or max_time."""
    check = max(1, int(round(settings.check_interval / sim.dt)))
    n_min = int(round(min_time / sim.dt))
    n_max = int(round(max_time / sim.dt))
    done = 0
    while done < n_max:
        todo = min(check, n_max - done)
        _run(sim, todo, bar)
        done += todo
        if done >= n_min and converged(sim):
            return True
    return False


def _ke_per_particle(sim):
    return sum(sim.kinetic_energy()) / sim.radii.size


def _packing_gamma(settings, model):
    """gamma_pack [J/m^2]: the settings' value, or 0 for a model without adhesion."""
    return settings.packing_surface_energy if model.adhesive else 0.0


def _species_materials(material, mixture):
    """The species' materials of a build: (material,) or the mixture's two (gamma as they carry it)."""
    return (material,) if mixture is None else mixture.materials(material)


def _preparation_simulation(positions, radii, velocities, material, mixture, species, gamma, **kwargs):
    """A preparation `Simulation` with every pair type at surface energy `gamma` [J/m^2]."""
    if mixture is None:
        return Simulation(positions, radii, velocities, material.with_surface_energy(gamma), **kwargs)
    materials = tuple(m.with_surface_energy(gamma) for m in mixture.materials(material))
    cross = replace(mixture.cross, surface_energy=gamma) if mixture.cross.surface_energy is not None else mixture.cross
    return Simulation(positions, radii, velocities, materials, species=species, cross_pair=cross, **kwargs)


def _mixed_time_step(surface_energy, radius, materials, min_steps_per_period=25.0):
    """`preparation_time_step` of the most demanding species (docs/mixtures.md): an unlike pair's
    E* and m* lie between its two species', so its bond period does too."""
    return min(preparation_time_step(surface_energy, radius, m, min_steps_per_period) for m in materials)


def pack(n_particles, radius, *, seed, material, model, settings, progress=False, threads=None,
         radii=None, mixture=None) -> _Packing:
    """Stages 1-2: insertion and the centripetal pull at gamma_pack (docs/preparation.md, stages 1-2).

    radii: (n_particles,) unequal primary radii [m] (docs/polydisperse.md; `radius` is then their
    smallest); None: all equal to `radius`. mixture: a `Mixture` (docs/mixtures.md): the species
    are given after the insertion; None: one material."""
    s = settings
    rng = np.random.default_rng(seed)
    t0 = wallclock.perf_counter()
    if radii is None:
        region = radius * (n_particles / s.insertion_solid_fraction) ** (1.0 / 3.0)
        positions = insert_random(n_particles, radius, region, rng)
        radii = np.full(n_particles, float(radius))
    else:
        radii = np.asarray(radii, dtype=np.float64)
        region = (math.fsum(radii**3) / s.insertion_solid_fraction) ** (1.0 / 3.0)
        positions = insert_random_sized(radii, region, rng)
    species = None if mixture is None else assign_species(positions, radii, mixture, seed)
    log = [{"stage": "insertion", "region_radius_m": region, "wall_time_s": wallclock.perf_counter() - t0,
            **_measures(positions, radii, np.zeros(0, np.int64), np.zeros(0, np.int64))}]

    sim = _preparation_simulation(positions, radii, np.zeros((n_particles, 3)), material, mixture, species,
                                  _packing_gamma(s, model), wall=False, gravity=False,
                                  dt=_mixed_time_step(0.0, radius, _species_materials(material, mixture)),
                                  model=model, skin=s.skin_fraction * radius, threads=threads)
    mark = _mark(sim)
    sim.centripetal_acceleration = s.centripetal_acceleration
    sim.centripetal_centre = np.zeros(3)
    sim.drag_rate = s.drag_rate
    threshold = s.packing_kinetic_energy_ratio * float(sim.masses.min()) * s.centripetal_acceleration * radius
    with _bar(progress, int(round(s.packing_max_time / sim.dt)), "packing") as bar:
        stable = _until(sim, s, s.packing_min_time, s.packing_max_time,
                        lambda sim: _ke_per_particle(sim) < threshold, bar)
    entry = _record(sim, "packing", mark, kinetic_energy_threshold_j=threshold, converged=stable)
    log.append(entry)
    if not stable:
        warnings.warn(f"packing not stable after {s.packing_max_time:.3e} s: KE/particle "
                      f"{entry['kinetic_energy_per_particle_j']:.3e} J > {threshold:.3e} J", PreparationWarning,
                      stacklevel=3)
    measures = {k: entry[k] for k in ("diameter_m", "solid_fraction", "coordination_number", "bonds",
                                      "kinetic_energy_per_particle_j")}
    return _Packing(sim.positions.copy(), sim.velocities.copy(), sim.angular_velocities.copy(),
                    sim.contact_state(), radii, measures, log, species)


def residual_kinetic_energy_threshold(surface_energy, radius, material, settings) -> float:
    """KE per particle [J] below which the relaxation ends (docs/preparation.md).

    min(residual_kinetic_energy, residual_bond_energy_fraction * W(gamma)), W the energy of
    one bond cycle; residual_kinetic_energy alone at gamma = 0.
    """
    cap = settings.residual_kinetic_energy
    if surface_energy <= 0:
        return cap
    return min(cap, settings.residual_bond_energy_fraction * bond_cycle_energy(surface_energy, radius, material))


def _ramp_value(start, end, s):
    """gamma at ramp fraction s: geometric between two positive values, else linear."""
    if start > 0 and end > 0:
        return start * (end / start) ** s
    return start + (end - start) * s


def weakest_bond_energy(sim, radius) -> float | None:
    """W [J] (`bond_energy`) of the weakest bond between primaries of `radius` [m] among `sim`'s pair
    types, at the surface energies now in force and each type's E*; None without adhesion."""
    table = sim._contact_table().pair
    energies = [bond_energy(g, radius, table[t, 0]) for t, g in enumerate(sim.pair_surface_energies) if g > 0]
    return min(energies) if energies else None


def _relaxation_threshold(sim, radius, settings, material) -> float:
    """`residual_kinetic_energy_threshold` of the weakest bond among the pair types now in force."""
    gammas = sim.pair_surface_energies
    if gammas.size == 1:
        return residual_kinetic_energy_threshold(float(gammas[0]), radius, material, settings)
    weakest = weakest_bond_energy(sim, radius)
    cap = settings.residual_kinetic_energy
    return cap if weakest is None else min(cap, settings.residual_bond_energy_fraction * weakest)


def finish(packing: _Packing, surface_energy, *, seed, material, model, settings, progress=False,
           threads=None, mixture=None) -> Agglomerate:
    """Stages 3-5 for one gamma, from a packing: ramp, relaxation, quiet check (docs/preparation.md).

    mixture: the packing's `Mixture` (docs/mixtures.md): each pair type's gamma ramps from
    gamma_pack to its own target, the pull lowered by the weakest."""
    s = settings
    radius = float(packing.radii.min())
    g_pack = _packing_gamma(s, model)
    target = material.with_surface_energy(surface_energy)
    targets = ([float(surface_energy)] if mixture is None
               else [float(g) for g in mixture.pair_surface_energies(target)])
    dt = _mixed_time_step(max(g_pack, *targets), radius, _species_materials(target, mixture),
                          s.min_steps_per_bond_period)
    sim = _preparation_simulation(packing.positions, packing.radii, packing.velocities, material, mixture,
                                  packing.species, g_pack, angular_velocities=packing.angular_velocities,
                                  wall=False, gravity=False, dt=dt, model=model, skin=s.skin_fraction * radius,
                                  threads=threads,
                                  contacts={k: np.array(v, copy=True) for k, v in packing.contacts.items()})
    sim.centripetal_centre = np.zeros(3)
    sim.centripetal_acceleration = s.centripetal_acceleration
    sim.drag_rate = s.drag_rate
    log = []
    tag = f"gamma={surface_energy:g}"

    # stage 3: ramp gamma, lower the pull
    mark = _mark(sim)
    n_ramp = max(s.ramp_updates, int(round(s.ramp_time / dt)))
    with _bar(progress, n_ramp, f"ramp {tag}") as bar:
        done = 0
        for k in range(s.ramp_updates):
            frac = (k + 1) / s.ramp_updates
            gammas = [_ramp_value(g_pack, g, frac) for g in targets]
            pull = s.centripetal_acceleration * (1.0 - frac)
            if g_pack > 0:
                pull *= min(1.0, min(gammas) / g_pack)
            sim.pair_surface_energies = gammas
            sim.centripetal_acceleration = pull
            todo = int(round(n_ramp * frac)) - done
            _run(sim, todo, bar)
            done += todo
    sim.pair_surface_energies = targets
    sim.centripetal_acceleration = 0.0
    log.append(_record(sim, "ramp", mark))

    # stage 4: relax with drag
    threshold = _relaxation_threshold(sim, radius, s, material)
    mark = _mark(sim)
    with _bar(progress, int(round(s.relax_max_time / dt)), f"relax {tag}") as bar:
        quiet = _until(sim, s, s.relax_min_time, s.relax_max_time, lambda sim: _ke_per_particle(sim) < threshold, bar)
    log.append(_record(sim, "relaxation", mark, kinetic_energy_threshold_j=threshold, converged=quiet))
    if not quiet:
        warnings.warn(f"{tag}: relaxation did not reach KE/particle < {threshold:.3e} J in "
                      f"{s.relax_max_time:.3e} s", PreparationWarning, stacklevel=3)

    # stage 5: quiet check, no drag
    sim.drag_rate = 0.0
    mark = _mark(sim)
    n_quiet = int(round(s.quiet_time / dt))
    with _bar(progress, n_quiet, f"quiet {tag}") as bar:
        _run(sim, n_quiet, bar)
    entry = _record(sim, "quiet", mark)
    log.append(entry)
    if surface_energy > 0 and (entry["bond_breaks"] or entry["fragments"] != 1):
        warnings.warn(f"{tag}: the quiet check broke {entry['bond_breaks']} bonds and left "
                      f"{entry['fragments']} fragments", PreparationWarning, stacklevel=3)

    state = sim.contact_state()
    # Break counters start from zero in the agglomerate, so that a run restarted from it
    # (`Simulation.bond_break_events`) counts its own breaks; the log keeps the preparation's.
    state["history_i"][:, BREAKS] = 0
    state["wall_history_i"][:, BREAKS] = 0
    return Agglomerate(
        positions=sim.positions.copy(), radii=sim.radii.copy(), velocities=sim.velocities.copy(),
        angular_velocities=sim.angular_velocities.copy(), contacts=state, surface_energy=float(surface_energy),
        material=material.with_surface_energy(surface_energy), model=model, seed=int(seed), settings=s,
        packing=dict(packing.measures), log=[*packing.log, *log], species=packing.species, mixture=mixture,
    )


# --- public API ------------------------------------------------------------------------------


def check_surface_energies(surface_energy):
    """(single, [gamma, ...]): gamma [J/m^2] as floats, each in [0, 10], distinct."""
    single = not isinstance(surface_energy, Iterable) or isinstance(surface_energy, (str, bytes))
    values = [surface_energy] if single else list(surface_energy)
    if not values:
        raise InputError("give at least one surface energy")
    out = []
    for g in values:
        if isinstance(g, bool) or not isinstance(g, (int, float, np.integer, np.floating)):
            raise InputError(f"surface_energy must be a number in J/m^2, got {g!r}")
        g = float(g)
        if not (math.isfinite(g) and 0.0 <= g <= MAX_SURFACE_ENERGY):
            raise InputError(f"surface_energy must be in [0, {MAX_SURFACE_ENERGY:g}] J/m^2, got {g!r}")
        out.append(g)
    if len(set(out)) != len(out):
        raise InputError(f"surface energies must be distinct, got {out}")
    return single, out


#: Stages of the preparation whose length is a time [s]: (setting, stage), each must span a step.
_TIMED_STAGES = (("packing_max_time", "packing"), ("relax_max_time", "relaxation"), ("quiet_time", "quiet check"))


def check_preparation_steps(diameter, surface_energies, material, model, settings, label="diameter"):
    """InputError where the preparation of primaries of `diameter` [m] cannot work: a stage
    (packing_max_time, relax_max_time, quiet_time) shorter than the time step, which scales with the
    primary size (the Rayleigh time), would not run at all. Where the diameter was likely written in
    another unit the message says so first."""
    radius = 0.5 * diameter
    packing_dt = preparation_time_step(0.0, radius, material)
    g_pack = _packing_gamma(settings, model)
    member_dt = max(preparation_time_step(max(g_pack, g), radius, material, settings.min_steps_per_bond_period)
                    for g in surface_energies)
    short = [(name, stage, getattr(settings, name), dt) for (name, stage), dt
             in zip(_TIMED_STAGES, (packing_dt, member_dt, member_dt)) if getattr(settings, name) < dt]
    if not short:
        return
    hint = setting("diameter").unit_hint(diameter)
    stages = ", ".join(f"{name} {t:g} s" for name, _, t, _ in short)
    cause = (f"primaries of {diameter:g} m make the preparation's time step {max(dt for *_, dt in short):.3g} s, "
             f"longer than {stages}: {'those stages' if len(short) > 1 else 'that stage'} would not run")
    if hint:
        raise InputError(f"{label} is in metres: {diameter:g} m; {hint} ({cause})")
    raise InputError(f"{label} = {diameter:g} m cannot be prepared: {cause}; lengthen them or use smaller primaries")


def _check_common(n_particles, diameter, seed, material, options, model, settings):
    if isinstance(n_particles, bool) or not isinstance(n_particles, (int, np.integer)) or n_particles < 2:
        raise InputError(f"n_particles must be an integer >= 2, got {n_particles!r}")
    if isinstance(diameter, bool) or not isinstance(diameter, (int, float)) or not (math.isfinite(diameter)
                                                                                  and diameter > 0):
        raise InputError(f"diameter (primary diameter 2R, m) must be positive, got {diameter!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"seed must be an integer >= 0, got {seed!r}")
    material = Material() if material is None else material
    if not isinstance(material, Material):
        raise InputError("material must be an agglodem Material")
    model = as_model(model, options)
    settings = PreparationSettings() if settings is None else settings
    if not isinstance(settings, PreparationSettings):
        raise InputError("settings must be a PreparationSettings")
    return int(n_particles), float(diameter), int(seed), material, model, settings


def primary_radii(sizes, n_particles, seed):
    """(smallest diameter [m], radii [m] or None for equal primaries) of a `PrimarySizes` draw."""
    from .sizes import draw_diameters

    if sizes.mono:
        return float(sizes.diameter), None
    radii = 0.5 * draw_diameters(sizes, n_particles, seed)
    return 2.0 * float(radii.min()), radii


def iter_family(surface_energies, *, n_particles=5000, diameter=5e-6, seed=0, material=None, options=None,
                model=None, settings=None, progress=False, threads=None, size_distribution="mono",
                size_spread=0.0, size_file=None, mixture=None) -> Iterator[Agglomerate]:
    """One packing, then yield one gamma-ramped agglomerate per surface energy, as each is done.

    Arguments as for `build_agglomerate`; `surface_energies` a sequence of gamma [J/m^2].
    """
    from .sizes import PrimarySizes

    _, gammas = check_surface_energies(surface_energies)
    n, diameter, seed, material, model, settings = _check_common(n_particles, diameter, seed, material, options,
                                                                 model, settings)
    if max(gammas) > 0 and not model.adhesive:
        raise InputError(f"the normal law {model.normal!r} has no adhesion: build with surface energy 0, or use "
                         f"the normal law 'jkr'")
    if mixture is not None and not isinstance(mixture, Mixture):
        raise InputError("mixture must be an agglodem Mixture (or None: one material)")
    if mixture is not None and not model.adhesive and mixture.surface_energy:
        raise InputError(f"the normal law {model.normal!r} has no adhesion: give the mixture surface energy 0")
    sizes = PrimarySizes(diameter=diameter, distribution=size_distribution, spread=size_spread, file=size_file)
    smallest, radii = primary_radii(sizes, n, seed)
    # the time steps follow the smallest primary (docs/polydisperse.md), and the most demanding species
    for species_material in _species_materials(material, mixture):
        check_preparation_steps(smallest, gammas, species_material, model, settings)
    setting("diameter").advise(diameter)
    common = dict(seed=seed, material=material, model=model, settings=settings, progress=progress,
                  threads=threads)

    def members():
        packing = pack(n, 0.5 * smallest, radii=radii, mixture=mixture, **common)
        for gamma in gammas:
            agglomerate = finish(packing, gamma, mixture=mixture, **common)
            if not sizes.mono:
                agglomerate.sizes = sizes.to_dict()
            yield agglomerate

    return members()


def build_family(surface_energies, **kwargs) -> list[Agglomerate]:
    """Agglomerates from one packing, one per surface energy [J/m^2]; see `build_agglomerate`."""
    return list(iter_family(surface_energies, **kwargs))


def build_agglomerate(n_particles=5000, diameter=5e-6, *, surface_energy, seed=0, material=None, options=None,
                      model=None, settings=None, progress=False, threads=None, size_distribution="mono",
                      size_spread=0.0, size_file=None, mixture=None):
    """Prepare an agglomerate of `n_particles` primaries of `diameter` [m] (docs/preparation.md).

    mixture: a `Mixture`, a second material for a share of the primaries, at random or as a
    core (docs/mixtures.md); None: one material, the paper's.

    size_distribution "mono" (the paper's: every primary `diameter`), "lognormal" or "normal"
    (mean `diameter`, standard deviation size_spread x diameter) or "file" (diameters [m] drawn from
    size_file); docs/polydisperse.md.

    surface_energy: gamma [J/m^2] in [0, 10], or a sequence of them for a family: one
    packing, then one ramped agglomerate per gamma (returns a list, in the order given).
    seed: of the random insertion. material: `Material` (its surface_energy is replaced by
    gamma); model: a `ContactModel` or a named set's name (default "thornton-yin"), or
    options: `ContactOptions` of the default model; settings: `PreparationSettings`; progress: tqdm bars;
    threads: numba threads. Returns an `Agglomerate` (or a list of them).
    """
    single, gammas = check_surface_energies(surface_energy)
    family = build_family(gammas, n_particles=n_particles, diameter=diameter, seed=seed, material=material,
                          options=options, model=model, settings=settings, progress=progress, threads=threads,
                          size_distribution=size_distribution, size_spread=size_spread, size_file=size_file,
                          mixture=mixture)
    return family[0] if single else family
