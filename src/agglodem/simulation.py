"""`Simulation`: particle state, contact history and the run loop (public API).

Units: SI throughout (m, s, kg, N). The wall is the plane z = 0 (docs/model.md#conventions).
"""

from __future__ import annotations

import math
import sys
import warnings
from dataclasses import dataclass

import numba
import numpy as np

from .errors import InputError, NumericalInstabilityError
from .neighbours.verlet import particle_pair_index
from .integrate.stepper import (STATUS_NON_FINITE, BodyForces, Domain, advance, evaluate_forces,
                                max_normal_stiffness, rebuild, uniform_constants)
from .physics.contact.model import as_model
from .physics.materials import particle_mass, rayleigh_time
from .physics.species import (CrossPair, check_materials, check_species, contact_table, n_pair_types,
                              pair_parameters_of, pair_surface_energies)
from .physics.walls import PlaneWall, wall_table
from .physics.contact.history import BONDED, BREAKS, N_FLOAT, N_INT, P_PREV

GRAVITY_M_S2 = 9.81

#: Steps run in one numba call between Python-side checks (progress, stop requests).
CHUNK_STEPS = 2000
#: Verlet skin in units of the smallest radius: halves the rebuilds of 0.1 for ~15 % more listed pairs.
DEFAULT_SKIN_FRACTION = 0.2


#: First compilation of the engine, measured (docs/performance.md): about 5 min of one core.
FIRST_COMPILE_S = 300
_compile_notice_given = False


def engine_cached() -> bool | None:
    """Whether numba's cache holds the engine's contact loop for this source: False means the
    next run compiles the engine; None where numba's internals do not say. (Here and not in
    `_kernel_cache`: a kernel's cache key covers the modules it imports, that one included.)"""
    try:
        from .integrate import stepper

        return bool(stepper.contact_forces._cache._cache_file._load_index())
    except Exception:  # internals of another numba release: say nothing rather than guess
        return None


def say_if_compiling():
    """Print once per process that numba compiles the engine when its cache does not hold it (a
    first run after installing or updating: minutes at 0 %). Called before a run with a progress
    bar, and by the commands before they set up their first Simulation, which compiles already."""
    global _compile_notice_given
    if _compile_notice_given:
        return
    _compile_notice_given = True
    if engine_cached() is False:
        print(f"agglodem: compiling the engine (first run only, about {FIRST_COMPILE_S // 60} min; cached "
              "afterwards)", file=sys.stderr, flush=True)


def check_time_step(dt, rayleigh, label="dt"):
    """`dt` [s] as a float if it is positive, finite and at most the Rayleigh time `rayleigh` [s]
    (docs/model.md#motion-and-time-step), else InputError saying the limit (`Simulation.dt`; a study checks
    its [run] dt_s so)."""
    value = float(dt)
    if not (value > 0 and math.isfinite(value)):
        raise InputError(f"{label} must be positive, got {dt!r}")
    if value > rayleigh:
        raise InputError(
            f"{label} = {value:.3e} s exceeds the Rayleigh time {rayleigh:.3e} s (docs/model.md#motion-and-time-step): "
            f"use dt <= {rayleigh:.3e} s (the paper uses 0.02-0.25 of it)")
    return value


class StabilityWarning(UserWarning):
    """The time step resolves a contact's period with fewer than ~10 steps (docs/model.md#motion-and-time-step)."""


@dataclass(frozen=True)
class DomainBox:
    """Axis-aligned box [m]: particles leaving it are taken out of the force loop (docs/model.md#impact-runs)."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]

    @classmethod
    def around(cls, centre_xy, half_width=0.5e-3, height=1.0e-3):
        """The impact domain |x - x_c|, |y - y_c| <= half_width, 0 <= z <= height
        (docs/model.md#material-and-defaults)."""
        cx, cy = centre_xy
        return cls((cx - half_width, cy - half_width, 0.0), (cx + half_width, cy + half_width, height))


def _as_array(name, value, shape):
    try:
        arr = np.array(value, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be numeric, got {type(value).__name__}") from exc
    if arr.shape != shape:
        raise InputError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.argwhere(~np.isfinite(arr))[0][0])
        raise InputError(f"{name} has a non-finite value (first at particle {bad})")
    return arr


def _walls(wall):
    """The list of `PlaneWall` a `Simulation`'s `wall` argument means."""
    if wall is True:
        return [PlaneWall()]
    if wall is False or wall is None:
        return []
    walls = [wall] if isinstance(wall, PlaneWall) else list(wall)
    if not all(isinstance(w, PlaneWall) for w in walls):
        raise InputError("wall must be True, False, an agglodem PlaneWall or a list of them")
    return walls


def _num_threads(threads):
    if threads is None:
        return
    if not (1 <= threads <= numba.config.NUMBA_NUM_THREADS):
        raise InputError(f"threads must be in [1, {numba.config.NUMBA_NUM_THREADS}], got {threads}")
    numba.set_num_threads(threads)


class Simulation:
    """A DEM simulation of adhesive spheres and plane walls.

    positions (N, 3) [m], radii (N,) [m], velocities (N, 3) [m/s], material : Material, or
    one per species (a tuple; docs/mixtures.md) with species (N,): each particle's index
    into it, and cross_pair: a `CrossPair` with the unlike pair's own gamma, mu, e (default:
    the mixing rules).
    angular_velocities (N, 3) [rad/s] (default zero); wall: True for the plane z = 0 of
    the material's wall properties, False for none, or a `PlaneWall` or a list of them;
    gravity: g = (0, 0, -9.81) m/s^2; domain: a `DomainBox` or None (no box);
    dt [s]: default 0.1 of the Rayleigh time (`impact` picks the paper's Table 2 steps);
    model: a `ContactModel` or the name of a named set (default "thornton-yin", the paper's);
    options: `ContactOptions` of the default model (give a model or options, not both);
    skin [m]: Verlet skin (default 0.2 of the smallest radius; results do not depend on it).
    contacts: history to start from (a dict as returned by `contact_state()`), else
    every pair with alpha >= 0 starts bonded (docs/model.md#normal-contact).
    """

    def __init__(self, positions, radii, velocities, material, *, species=None, cross_pair=None,
                 angular_velocities=None, wall=True, gravity=True, domain=None, dt=None, options=None, model=None,
                 skin=None, contacts=None, threads=None):
        materials = check_materials(material)
        radii = np.array(radii, dtype=np.float64, copy=True).reshape(-1)
        n = radii.shape[0]
        if n < 1:
            raise InputError("a simulation needs at least one particle")
        if not np.all(np.isfinite(radii)) or np.any(radii <= 0):
            raise InputError("radii must be positive and finite")
        if cross_pair is not None and not isinstance(cross_pair, CrossPair):
            raise InputError("cross_pair must be an agglodem CrossPair (or None: the mixing rules)")
        self.materials = materials
        self.material = materials[0]
        self.species = check_species(species, n, len(materials))
        self.cross_pair = CrossPair() if cross_pair is None else cross_pair
        self.model = as_model(model, options)
        self.options = self.model.options
        self.positions = _as_array("positions", positions, (n, 3))
        self.velocities = _as_array("velocities", velocities, (n, 3))
        self.angular_velocities = (np.zeros((n, 3)) if angular_velocities is None
                                   else _as_array("angular_velocities", angular_velocities, (n, 3)))
        self.radii = radii
        self.masses = particle_mass(radii, np.array([m.density for m in materials])[self.species])
        self.inertias = 0.4 * self.masses * radii**2
        self.walls = _walls(wall)
        self.wall = bool(self.walls)
        self.gravity = bool(gravity)
        self.domain = domain
        self.skin = float(DEFAULT_SKIN_FRACTION * radii.min() if skin is None else skin)
        if not (self.skin > 0 and math.isfinite(self.skin)):
            raise InputError(f"skin must be positive, got {skin!r}")
        self.threads = threads
        _num_threads(threads)

        t_r = min(rayleigh_time(radii[self.species == s].min(), m.density, m.youngs_modulus, m.poisson_ratio)
                  for s, m in enumerate(materials) if np.any(self.species == s))
        self.rayleigh_time = t_r
        self.time = 0.0
        self.step = 0
        self._time_origin = (0, 0.0)  # (step, time) where the current dt took effect
        self.dt = 0.1 * t_r if dt is None else dt
        self.active = np.ones(n, dtype=np.bool_)
        self.exit_step = np.full(n, -1, dtype=np.int64)
        self.exit_velocity = np.full((n, 3), np.nan)
        self.acc = np.zeros((n, 3))
        self.ang_acc = np.zeros((n, 3))
        self.wall_force_per_particle = np.zeros((n, 3))
        self.n_rebuilds = 0
        self._dropped_breaks = 0
        self._pair_surface_energies = np.zeros(0)
        self.pair_surface_energies = pair_surface_energies(materials, self.cross_pair)
        self.centripetal_acceleration = 0.0
        self.centripetal_centre = np.zeros(3)
        self.drag_rate = 0.0
        self._flags = self.model.flags()
        self._wall_table = wall_table(self.walls, materials, self.model)

        self.pair_i = np.zeros(0, dtype=np.int64)
        self.pair_j = np.zeros(0, dtype=np.int64)
        self.pair_hf = np.zeros((0, N_FLOAT))
        self.pair_hi = np.zeros((0, N_INT), dtype=np.int64)
        # one block of n rows per wall (row w n + i); one block of zeros without walls, so that
        # contact states and files keep their layout
        n_rows = max(len(self.walls), 1) * n
        self.wall_hf = np.zeros((n_rows, N_FLOAT))
        self.wall_hi = np.zeros((n_rows, N_INT), dtype=np.int64)
        if contacts is not None:
            self._set_contacts(contacts)
        self._ref_positions = self.positions.copy()
        self._rebuild()
        self._start_stage()

    # -- parameters that a stage may change --------------------------------
    @property
    def dt(self) -> float:
        """Time step [s]; may be changed between runs (the limits of docs/model.md#motion-and-time-step apply)."""
        return self._dt

    @dt.setter
    def dt(self, value):
        self._dt = check_time_step(value, self.rayleigh_time)
        self._time_origin = (self.step, self.time)

    @property
    def surface_energy(self) -> float:
        """Particle-particle surface energy gamma [J/m^2] now in force (with several species: the
        first species' own pairs; `pair_surface_energies` has every pair type's)."""
        return float(self._pair_surface_energies[0])

    @surface_energy.setter
    def surface_energy(self, value):
        if len(self.materials) > 1:
            raise InputError("a simulation of several materials sets gamma per pair type: assign "
                             "pair_surface_energies (one value per pair type, docs/mixtures.md)")
        self.pair_surface_energies = [value]

    @property
    def pair_surface_energies(self) -> np.ndarray:
        """gamma [J/m^2] now in force per pair type (species a <= b: type physics.species.pair_type(a, b))."""
        return self._pair_surface_energies.copy()

    @pair_surface_energies.setter
    def pair_surface_energies(self, values):
        values = np.array(values, dtype=np.float64).reshape(-1)
        n_types = n_pair_types(len(self.materials))
        if values.shape != (n_types,):
            raise InputError(f"pair_surface_energies needs {n_types} values (one per pair type), got {values.size}")
        for value in values:
            if not (math.isfinite(value) and value >= 0):
                raise InputError(f"surface_energy must be >= 0 J/m^2, got {float(value)!r}")
            if value > 0 and not self.model.adhesive:
                raise InputError(f"the normal law {self.model.normal!r} has no adhesion, so surface_energy must be 0 "
                                 f"(got {float(value)!r} J/m^2): use the normal law 'jkr' for an adhesive contact")
        self._pair_surface_energies = values
        self._table = contact_table(self.species, self.materials, values, self.cross_pair, self.model)

    def _body(self):
        g = -GRAVITY_M_S2 if self.gravity else 0.0
        c = self.centripetal_centre
        return BodyForces(0.0, 0.0, g, float(self.centripetal_acceleration), float(c[0]), float(c[1]),
                          float(c[2]), float(self.drag_rate))

    def _domain(self):
        if self.domain is None:
            return Domain(False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        (lx, ly, lz), (hx, hy, hz) = self.domain.lo, self.domain.hi
        return Domain(True, float(lx), float(ly), float(lz), float(hx), float(hy), float(hz))

    def _contact_table(self):
        """The pair types' parameters, as the kernels read them (`physics.species.ContactTable`)."""
        return self._table

    def _pair_params(self):
        """The first pair type's `ContactParameters` (the only one with one material)."""
        return pair_parameters_of(self._table, 0)

    def _constants(self):
        return uniform_constants(self.radii, self.masses, self._table, self._flags)

    # -- neighbour list and stage start -------------------------------------
    def _rebuild(self):
        (self.pair_i, self.pair_j, self.pair_hf, self.pair_hi, self._csr_start, self._csr_entries,
         dropped) = rebuild(self.positions, self.radii, self.active, self._ref_positions, self.skin,
                            self.pair_i, self.pair_j, self.pair_hf, self.pair_hi)
        self._dropped_breaks += int(dropped)
        self.n_rebuilds += 1

    def _start_stage(self):
        """Accelerations for the first half kick, and the time-step resolution warning."""
        bad, _ = evaluate_forces(
            self.positions, self.velocities, self.angular_velocities, self.acc, self.ang_acc, self.radii,
            self.masses, self.inertias, self.active, self.pair_i, self.pair_j, self.pair_hf, self.pair_hi,
            self._csr_start, self._csr_entries, self._wall_table, self.wall_hf, self.wall_hi,
            self.wall_force_per_particle, self._table, self._flags, self._body(), self._constants())
        if bad:
            self._raise_non_finite()
        self._check_resolution()

    def _check_resolution(self):
        k_max = self._max_contact_stiffness()
        if k_max <= 0:
            return
        m_star = 0.5 * self.masses.min()
        period = 2.0 * math.pi * math.sqrt(m_star / k_max)
        if self.dt > 0.1 * period:
            warnings.warn(
                f"dt = {self.dt:.3e} s resolves the stiffest contact period {period:.3e} s with "
                f"{period / self.dt:.1f} steps (fewer than 10, docs/model.md#motion-and-time-step); "
                f"consider dt <= {0.1 * period:.3e} s",
                StabilityWarning, stacklevel=3)

    def _max_contact_stiffness(self):
        """Largest normal stiffness k_n = dP/dalpha [N/m] among bonded pairs, from the model's normal law."""
        return float(max_normal_stiffness(self.positions, self.radii, self.masses, self.pair_i, self.pair_j,
                                          self.pair_hi, self._table, self._flags))

    # -- running ------------------------------------------------------------
    def run(self, duration, *, progress=False, callback=None, callback_interval=None):
        """Advance by `duration` seconds of simulated time (rounded to whole steps).

        callback(sim) is called every `callback_interval` seconds of simulated time
        (rounded to steps) and may return True to stop early. Returns the steps run.
        """
        duration = float(duration)
        if not (math.isfinite(duration) and duration >= 0):
            raise InputError(f"duration must be >= 0 s, got {duration!r}")
        n_total = int(round(duration / self.dt))
        return self.run_steps(n_total, progress=progress, callback=callback,
                              callback_steps=None if callback_interval is None
                              else max(1, int(round(callback_interval / self.dt))))

    def run_steps(self, n_steps, *, progress=False, callback=None, callback_steps=None):
        """Advance by n_steps steps; see `run`."""
        _num_threads(self.threads)
        bar = None
        if progress:
            from tqdm import tqdm

            say_if_compiling()
            bar = tqdm(total=n_steps, unit="step", desc="simulating", leave=False, dynamic_ncols=True)
        chunk = callback_steps or CHUNK_STEPS
        done = 0
        try:
            while done < n_steps:
                todo = min(chunk, n_steps - done)
                self._advance(todo)
                done += todo
                if bar is not None:
                    bar.update(todo)
                    bar.set_postfix_str(f"t={self.time:.3e} s")
                if callback is not None and callback(self):
                    break
        finally:
            if bar is not None:
                bar.close()
        return done

    def _advance(self, n_steps):
        (status, steps_done, n_bad, self.pair_i, self.pair_j, self.pair_hf, self.pair_hi, self._csr_start,
         self._csr_entries, n_rebuilds, dropped) = advance(
            n_steps, self.step, self.dt, self.positions, self.velocities, self.angular_velocities, self.acc,
            self.ang_acc, self.radii, self.masses, self.inertias, self.active, self._ref_positions, self.skin,
            self.pair_i, self.pair_j, self.pair_hf, self.pair_hi, self._csr_start, self._csr_entries,
            self._wall_table, self.wall_hf, self.wall_hi, self.wall_force_per_particle, self.exit_step,
            self.exit_velocity, self._table, self._flags, self._body(), self._domain(), self._constants())
        self.step += steps_done
        origin_step, origin_time = self._time_origin
        self.time = origin_time + (self.step - origin_step) * self.dt
        self.n_rebuilds += n_rebuilds
        self._dropped_breaks += dropped
        if status == STATUS_NON_FINITE:
            self._raise_non_finite()

    def _raise_non_finite(self):
        state = np.concatenate([self.positions, self.velocities, self.angular_velocities, self.acc,
                                self.ang_acc], axis=1)
        bad = np.nonzero(~np.all(np.isfinite(state), axis=1))[0]
        first = int(bad[0]) if bad.size else -1
        raise NumericalInstabilityError(
            f"non-finite state at step {self.step} (t = {self.time:.6e} s), particle {first} "
            f"({bad.size} particles affected); reduce dt (now {self.dt:.3e} s) or check the input",
            step=self.step, particle=first)

    # -- observables --------------------------------------------------------
    def bonds(self):
        """Bonded pairs now: dict of arrays i, j, overlap [m], normal_force [N] (P, elastic)."""
        rows = np.nonzero(self.pair_hi[:, BONDED])[0]
        i, j = self.pair_i[rows], self.pair_j[rows]
        dist = np.linalg.norm(self.positions[j] - self.positions[i], axis=1)
        return {"i": i, "j": j, "overlap": self.radii[i] + self.radii[j] - dist,
                "normal_force": self.pair_hf[rows, P_PREV].copy()}

    def wall_force(self):
        """Total force the particles exert on the wall now [N], shape (3,)."""
        return self.wall_force_per_particle.sum(axis=0)

    def wall_contacts(self):
        """Boolean (N,): particle in contact with a wall."""
        n = self.radii.shape[0]
        return np.any(self.wall_hi[:, BONDED].reshape(-1, n) != 0, axis=0)

    @property
    def bond_break_events(self) -> int:
        """Number of bond-break events since the start (docs/model.md#measurements)."""
        return self._dropped_breaks + int(self.pair_hi[:, BREAKS].sum())

    def kinetic_energy(self):
        """Translational and rotational kinetic energy [J] of the active particles."""
        a = self.active
        trans = 0.5 * float(np.sum(self.masses[a] * np.sum(self.velocities[a] ** 2, axis=1)))
        rot = 0.5 * float(np.sum(self.inertias[a] * np.sum(self.angular_velocities[a] ** 2, axis=1)))
        return trans, rot

    # -- exact state for checkpoints ----------------------------------------
    _STATE_ARRAYS = ("positions", "velocities", "angular_velocities", "acc", "ang_acc", "active", "exit_step",
                     "exit_velocity", "wall_force_per_particle", "pair_i", "pair_j", "pair_hf", "pair_hi",
                     "wall_hf", "wall_hi", "_ref_positions")
    _STATE_SCALARS = ("time", "step", "n_rebuilds", "_dropped_breaks", "centripetal_acceleration", "drag_rate",
                      "_dt")

    def checkpoint_state(self):
        """(arrays, scalars): everything needed to continue bit for bit (see `restore_state`)."""
        arrays = {name.lstrip("_"): np.array(getattr(self, name), copy=True) for name in self._STATE_ARRAYS}
        arrays["centripetal_centre"] = self.centripetal_centre.copy()
        scalars = {name.lstrip("_"): getattr(self, name) for name in self._STATE_SCALARS}
        scalars["surface_energy"] = self.surface_energy
        if len(self.materials) > 1:
            arrays["pair_surface_energies"] = self.pair_surface_energies
        scalars["time"] = float(self.time)
        scalars["time_origin_step"], scalars["time_origin_time"] = self._time_origin
        return arrays, scalars

    def restore_state(self, arrays, scalars):
        """Continue from `checkpoint_state()` output (same particles, material and settings)."""
        n = self.radii.shape[0]
        if arrays["positions"].shape != (n, 3):
            raise InputError(f"checkpoint holds {arrays['positions'].shape[0]} particles, this simulation {n}")
        for name in self._STATE_ARRAYS:
            setattr(self, name, np.array(arrays[name.lstrip("_")], copy=True))
        self.centripetal_centre = np.array(arrays["centripetal_centre"], dtype=np.float64)
        for name in self._STATE_SCALARS:
            setattr(self, name, type(getattr(self, name))(scalars[name.lstrip("_")]))
        self.pair_surface_energies = (arrays["pair_surface_energies"] if "pair_surface_energies" in arrays
                                      else [scalars["surface_energy"]])
        self.step = int(scalars["step"])
        self._time_origin = (int(scalars["time_origin_step"]), float(scalars["time_origin_time"]))
        self._csr_start, self._csr_entries = particle_pair_index(n, self.pair_i, self.pair_j)

    # -- contact state in and out -------------------------------------------
    def contact_state(self):
        """Contacts with history (bonded pairs, and wall contacts) as plain arrays."""
        rows = np.nonzero(self.pair_hi[:, BONDED])[0]
        return {"pair_i": self.pair_i[rows].copy(), "pair_j": self.pair_j[rows].copy(),
                "history_f": self.pair_hf[rows].copy(), "history_i": self.pair_hi[rows].copy(),
                "wall_history_f": self.wall_hf.copy(), "wall_history_i": self.wall_hi.copy()}

    def _set_contacts(self, contacts):
        n = self.radii.shape[0]
        i = np.asarray(contacts["pair_i"], dtype=np.int64)
        j = np.asarray(contacts["pair_j"], dtype=np.int64)
        hf = np.asarray(contacts["history_f"], dtype=np.float64)
        hi = np.asarray(contacts["history_i"], dtype=np.int64)
        if i.shape != j.shape or hf.shape != (i.size, N_FLOAT) or hi.shape != (i.size, N_INT):
            raise InputError("contacts: pair_i, pair_j, history_f, history_i have inconsistent shapes")
        if i.size and (i.min() < 0 or j.max() >= n or np.any(i >= j)):
            raise InputError("contacts: pairs must satisfy 0 <= i < j < N")
        order = np.argsort(i * n + j, kind="stable")
        self.pair_i, self.pair_j = i[order], j[order]
        self.pair_hf, self.pair_hi = hf[order].copy(), hi[order].copy()
        if "wall_history_f" in contacts:
            rows = self.wall_hf.shape[0]
            wall_hf = np.asarray(contacts["wall_history_f"], dtype=np.float64)
            if wall_hf.size != rows * N_FLOAT:
                raise InputError(f"contacts: wall history for {wall_hf.size // N_FLOAT} contacts, this simulation "
                                 f"has {rows} (one per particle and wall)")
            self.wall_hf = wall_hf.reshape(rows, N_FLOAT).copy()
            self.wall_hi = np.array(contacts["wall_history_i"], dtype=np.int64).reshape(rows, N_INT)
