"""Normal impact of a prepared agglomerate on the wall (docs/model.md#impact-runs to #regimes).

`impact(agglomerate, velocity, ...)` places the agglomerate a small gap above the
wall (optionally after a seeded random rotation), gives every primary (0, 0, -V),
runs with gravity on until the outcome is settled (docs/model.md#impact-runs, `analysis/tracker.py`), a cap
or a fixed end time, samples the measurements (docs/model.md#measurements) at a fixed interval,
classifies the regime (docs/model.md#regimes) and writes a run folder:

  config.json      resolved settings, material, contact options, agglomerate source
  run.toml         the same settings as a config file: `agglodem impact AGGLOMERATE
                   --config run.toml` runs it again (docs/options.md)
  summary.json     the result (written last: its presence marks a finished run)
  timeseries.h5    the sampled measurements, one dataset per quantity with units
  fragments.csv    the final fragment table
  snapshots/       the frames: at the snapshot times, every dump_every_steps steps or
                   dump_interval seconds, and at the end, as VTK (particles_NNNN.vtu,
                   bonds_NNNN.vtu, wall_NNNN.vtu and their .pvd series, for ParaView) and/or
                   LAMMPS dumps (particles_NNNN.lammpstrj, for OVITO); snapshot_NNNN.h5 at the
                   snapshot times and the end, for the figures (`setups/frames.py`,
                   docs/outputs.md)
  checkpoint.h5    while running; removed when the run has finished
  end_state.h5     the state the run ended in, in the checkpoint's form: `impact(...,
                   resume=True)` with a later end_time or a larger max_time continues
                   from it, bit for bit as if the run had been made that long at once

Every file is written under a temporary name and renamed, so none is ever half-written.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import pickle
import shutil
import signal
import threading
import time as wallclock
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from ..analysis.by_species import fragment_species_share, species_measures
from ..analysis.fragments import fragment_labels, fragment_table
from ..analysis.measures import (
    broken_off_fraction,
    coordination_number,
    damage_ratio,
    delta_parameter,
    kinetic_energies,
    normalised_vertical_velocity,
    primary_fraction,
)
from ..analysis.tracker import ImpactTracker
from ..config import check_known_keys
from ..errors import AgglodemError, InputError, SettingWarning
from ..io.atomic import atomic_path, atomic_write_json
from ..io.checkpoint import load_checkpoint, save_checkpoint
from ..io.timeseries import TimeSeriesWriter
from ..physics.contact.model import as_model
from ..integrate.time_step import AdaptiveStep
from ..physics.materials import default_time_step, particle_mass
from ..physics.walls import PlaneWall
from ..simulation import GRAVITY_M_S2, DomainBox, Simulation
from ..physics.contact.history import FT_X, FT_Z, U_X, U_Z
from ..physics.materials import Material, effective_modulus
from ..settings.definitions import (
    DEFAULT_MAX_TIME_DIAMETERS,
    DEFAULT_MAX_TIME_MAX_S,
    DEFAULT_MAX_TIME_MIN_S,
    DEFAULT_SNAPSHOT_TIMES_S,
    SETTLE_MIN_SAMPLES,
    SETTLE_PERIODS,
)
from ..settings.definitions import setting
from ..settings.schema import validate
from .frames import FrameLog, FrameWriter, dump_step_interval

TIMESERIES_COLUMNS = {
    "time_s": "s",
    "coordination_number": "1",
    "coordination_number_largest": "1",
    "n_fragments": "1",
    "largest_fragment_size": "1",
    "broken_off_fraction": "1",
    "primary_fraction": "1",
    "damage_ratio": "1",
    "normalised_vertical_velocity": "1",
    "kinetic_energy_translational_j": "J",
    "kinetic_energy_rotational_j": "J",
    "wall_force_z_n": "N",
    "n_wall_contacts": "1",
    "bond_break_events": "1",
    "n_active": "1",
}


@dataclass(frozen=True, kw_only=True)
class ImpactSettings:
    """What an impact run does (docs/model.md#impact-runs); SI units, the unit in each docstring.

    velocity: V [m/s], the impact speed. angle [deg]: of the velocity from the wall normal, in
    [0, 90): the agglomerate moves at V (sin angle, 0, -cos angle), its tangential part along +x
    (0: the paper's normal impact; docs/oblique.md). rotation_seed: seeded random rotation of the
    agglomerate before impact (None: as prepared). end_time: a fixed end, simulated time
    [s] from release (None: steady state). max_time [s]: the cap, time after the first
    wall contact (None: max(1 ms, 4 D/V), at most 10 ms). dt [s]: a fixed step (None: Table 2's
    for V, docs/model.md#motion-and-time-step). time_step: "table2" (fixed, the paper's) or "adaptive" (chosen every sample
    interval from the state, never below Table 2's; `integrate/time_step.py`). gap [m]: lowest
    surface above the wall at release.
    sample_interval [s]: time-series interval. snapshot_times [s]: after first contact.
    dump_every_steps, or dump_interval [s]: a frame every so many steps, or so long, from the
    release (None: none; not both). dump_format: the files of every frame, "vtk", "lammps"
    or "both" (`setups/frames.py`, docs/outputs.md).
    early_stop: end once the outcome is settled (`ImpactTracker.decided`; without an
    end_time). settle_time [s]: the settling window (None: `settle_window`);
    energy_fraction [-]: the settling floor's f (`analysis/tracker.py`).
    pancake_apex [m]: the pancaking apex limit (docs/model.md#regimes; None: one primary diameter).
    domain_half_width, domain_height [m]: the box around the initial centre (docs/model.md#material-and-defaults).
    checkpoint_interval [s of wall time] between checkpoints. threads: numba threads.
    """

    velocity: float
    angle: float = 0.0
    rotation_seed: int | None = None
    end_time: float | None = None
    max_time: float | None = None
    dt: float | None = None
    time_step: str = "table2"
    gap: float = 1e-7
    sample_interval: float = 5e-7
    snapshot_times: tuple[float, ...] = DEFAULT_SNAPSHOT_TIMES_S
    dump_every_steps: int | None = None
    dump_interval: float | None = None
    dump_format: str = "vtk"
    early_stop: bool = True
    settle_time: float | None = None
    energy_fraction: float = 1e-3
    pancake_apex: float | None = None
    domain_half_width: float = 0.5e-3
    domain_height: float = 1e-3
    checkpoint_interval: float = 120.0
    threads: int | None = None

    def __post_init__(self):
        validate(self)  # ranges and units: agglodem.settings (docs/options.md)
        if self.time_step == "adaptive" and self.dt is not None:
            raise InputError(f"dt = {self.dt:g} s is a fixed step and time_step = \"adaptive\" chooses it: give one "
                             f"of them (drop --dt, or use --time-step table2)")
        if self.dump_every_steps is not None and self.dump_interval is not None:
            raise InputError("dump_every_steps (--dump-every-steps) and dump_interval (--dump-interval) both set "
                             "when frames are dumped: give one of them")
        object.__setattr__(self, "snapshot_times", tuple(sorted(float(t) for t in self.snapshot_times)))

    def to_dict(self):
        return asdict(self)

    @classmethod
    def from_dict(cls, d):
        check_known_keys(cls, d, "impact settings")
        d = dict(d)
        if "snapshot_times" in d:
            d["snapshot_times"] = tuple(d["snapshot_times"])
        return cls(**d)


def wall_overlap_limit_speed(radius, material):
    """V [m/s] at which Hertz's largest overlap of one primary of `radius` [m] hitting the wall
    reaches its radius: (1/2) m V^2 = (8/15) E* R^(1/2) R^(5/2), E* the particle-wall modulus
    (adhesion only adds to it). 97 m/s for 5 um primaries of paper Table 2; 0.094 R at 5 m/s."""
    e_star = effective_modulus(material.youngs_modulus, material.poisson_ratio, material.wall_modulus,
                               material.wall_poisson)
    return math.sqrt(16.0 * e_star * radius**3 / (15.0 * particle_mass(radius, material.density)))


def check_velocity(velocity, radius, material, label="velocity"):
    """InputError where V [m/s] cannot work for primaries of `radius` [m] of `material`: above
    `wall_overlap_limit_speed` a primary would be pressed more than its radius into the wall, far
    outside what the contact laws describe. (ImpactSettings warns outside the advised range.)"""
    limit = wall_overlap_limit_speed(radius, material)
    if velocity > limit:
        hint = setting("velocity").unit_hint(velocity)
        raise InputError(
            f"{label} = {velocity:g} m/s cannot work: primaries of {2e6 * radius:g} µm would be pressed more than "
            f"their radius into the wall (Hertz), far outside what the contact laws describe; the limit for this "
            f"material and size is {limit:.3g} m/s" + (f"; velocity is in metres per second: {hint}" if hint else ""))


def checkpoint_units(arrays):
    """The units of a checkpoint's arrays: `Simulation.checkpoint_state()`'s, plus "1" for the rest."""
    units = {k: "1" for k in arrays if k not in ("positions", "velocities", "angular_velocities")}
    units.update(acc="m/s^2", ang_acc="rad/s^2", exit_velocity="m/s", wall_force_per_particle="N",
                 ref_positions="m", centripetal_centre="m")
    if "pair_surface_energies" in arrays:  # several materials (docs/mixtures.md)
        units["pair_surface_energies"] = "J/m^2"
    return units


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C stopped an impact run at a checkpoint: `impact(..., resume=True)` continues it.

    output: the run folder; time [s] and step where it stopped."""

    def __init__(self, output, time, step):
        super().__init__(f"interrupted at t = {time:.6g} s (step {step}); checkpoint {Path(output) / 'checkpoint.h5'}")
        self.output, self.time, self.step = Path(output), time, step


@contextlib.contextmanager
def _deferred_interrupt(active):
    """While active (in the main thread): the first Ctrl-C, or a SIGTERM (a batch job's time limit,
    `scancel`, `kill`), sets the returned flag, and the run stops at its next checkpoint; a second
    one interrupts at once. A signal whose handler someone else has set is left to that handler."""
    flag = []
    if not (active and threading.current_thread() is threading.main_thread()):
        yield flag
        return

    def handler(signum, frame):
        if flag:
            raise KeyboardInterrupt
        flag.append(True)

    ours = [sig for sig, default in ((signal.SIGINT, signal.default_int_handler), (signal.SIGTERM, signal.SIG_DFL))
            if signal.getsignal(sig) is default]
    previous = {sig: signal.signal(sig, handler) for sig in ours}
    try:
        yield flag
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def contact_time_after_release(gap, velocity, gravity=GRAVITY_M_S2):
    """Time [s] to close `gap` [m] at initial speed V [m/s] under gravity: gap = V t + g t^2 / 2."""
    return (math.sqrt(velocity * velocity + 2.0 * gravity * gap) - velocity) / gravity


def contact_speed_after_release(contact_time, velocity, gravity=GRAVITY_M_S2):
    """V_c [m/s]: the normal speed V [m/s] at release plus what gravity adds by the first contact,
    `contact_time` [s] later; the COR's denominator (docs/model.md#impact-runs)."""
    return velocity + gravity * contact_time


def agglomerate_diameter(positions, radii):
    """D [m]: twice the largest distance of a primary's surface from the centroid."""
    x = np.asarray(positions, dtype=np.float64)
    return 2.0 * float((np.linalg.norm(x - x.mean(axis=0), axis=1) + np.asarray(radii)).max())


def default_max_time(diameter, velocity):
    """The cap [s] after the first contact: max(1 ms, 4 D/V), at most 10 ms (docs/model.md#impact-runs)."""
    return min(DEFAULT_MAX_TIME_MAX_S, max(DEFAULT_MAX_TIME_MIN_S, DEFAULT_MAX_TIME_DIAMETERS * diameter / velocity))


def wall_vibration_period(masses, radius, material, gravity=GRAVITY_M_S2):
    """Period [s] of the agglomerate bouncing on one wall contact under its own weight.

    T = 2 pi sqrt(M / k), k = dP/d(delta) = (6 E*^2 R P)^(1/3) the Hertz stiffness of a
    sphere of radius R on the wall at the load P = M g, E* the particle-wall modulus. It
    is the slowest oscillation of an agglomerate at rest on the wall (13 us for 60
    primaries of 5 um, 57 us for 5000; internal modes through the bonds are faster,
    0.1-2 us per contact): more wall contacts or wall adhesion only stiffen it.
    """
    total = float(np.sum(masses))
    e_star = effective_modulus(material.youngs_modulus, material.poisson_ratio, material.wall_modulus,
                               material.wall_poisson)
    stiffness = (6.0 * e_star**2 * radius * total * gravity) ** (1.0 / 3.0)
    return 2.0 * math.pi * math.sqrt(total / stiffness)


def random_rotation(seed):
    """A uniformly random rotation matrix from `seed` (the paper's random impact points)."""
    from scipy.spatial.transform import Rotation

    return Rotation.random(random_state=np.random.default_rng(seed)).as_matrix()


def rotate_history(contacts, rot, keys=("history_f", "wall_history_f")):
    """Turn the tangential history vectors (force F_t and unit tangent u) of `contacts`' `keys` by
    the rotation matrix `rot`, in place: the history of an agglomerate turned by `rot`."""
    for key in keys:
        hf = contacts[key]
        hf[:, FT_X:FT_Z + 1] = hf[:, FT_X:FT_Z + 1] @ rot.T
        hf[:, U_X:U_Z + 1] = hf[:, U_X:U_Z + 1] @ rot.T


def place_for_impact(agglomerate, settings, wall=None):
    """(positions, contacts): rotated about the centre of mass, centred on x = y = 0,
    the lowest surface `gap` above the wall (a `PlaneWall`, default z = 0) along its
    normal; tangential history vectors rotated too."""
    wall = PlaneWall() if wall is None else wall
    x = np.array(agglomerate.positions, dtype=np.float64)
    radii = np.asarray(agglomerate.radii, dtype=np.float64)
    contacts = {k: np.array(v, copy=True) for k, v in agglomerate.contacts.items()}
    if getattr(agglomerate, "mixture", None) is not None:
        mass = agglomerate.masses  # two materials: each primary's own density
        centre = (mass @ x) / math.fsum(mass)
    elif np.all(radii == radii[0]):
        centre = x.mean(axis=0)  # identical primaries: centroid = centre of mass
    else:
        mass = radii**3  # the centre of mass of unequal primaries of one density
        centre = (mass @ x) / math.fsum(mass)
    x -= centre
    if settings.rotation_seed is not None:
        rot = random_rotation(settings.rotation_seed)
        x = x @ rot.T
        rotate_history(contacts, rot)
    x += np.asarray(wall.normal) * (settings.gap - (wall.signed_distance(x) - radii).min())
    return x, contacts


@dataclass
class ImpactResult:
    """What an impact run produced: summary (dict), fragments (DataFrame), time series."""

    summary: dict
    fragments: object
    timeseries: dict
    output: Path | None = None

    @property
    def regime(self):
        return self.summary["regime"]


@dataclass
class _RunState:
    """Bookkeeping that must survive a checkpoint along with the simulation state."""

    tracker: ImpactTracker
    rows: list = field(default_factory=list)
    frames: FrameLog = field(default_factory=FrameLog)
    bonds_at_impact: tuple = ()
    coordination_initial: float = 0.0
    wall_time_s: float = 0.0
    stop_reason: str = ""
    #: (time [s], step, reason) of the first sample at which the outcome was settled (docs/model.md#impact-runs)
    first_settled: tuple | None = None
    #: the adaptive step's current interval and extremes (`integrate.time_step.StepRecord`; None: fixed)
    step_record: object = None


def _source_digest(agglomerate):
    h = hashlib.sha256()
    for arr in (agglomerate.positions, agglomerate.radii):
        h.update(np.ascontiguousarray(arr, dtype=np.float64).tobytes())
    return h.hexdigest()[:16]


class ImpactRun:
    """One impact, resumable. Use `impact()` unless you need the steps."""

    def __init__(self, agglomerate, settings: ImpactSettings, output=None, *, agglomerate_path=None, model=None,
                 material=None):
        self.agglomerate = agglomerate
        self.settings = settings
        # the contact model and the material: the agglomerate's unless others are given (docs/model.md)
        self.model = agglomerate.model if model is None else as_model(model)
        if material is not None and not isinstance(material, Material):
            raise InputError("material must be an agglodem Material")
        self.material = agglomerate.material if material is None else material
        # a two-material agglomerate (docs/mixtures.md): the given material replaces species 0's
        self.mixture = getattr(agglomerate, "mixture", None)
        self.materials = ((self.material.with_surface_energy(agglomerate.surface_energy),) if self.mixture is None
                          else self.mixture.materials(self.material.with_surface_energy(agglomerate.surface_energy)))
        self.wall = PlaneWall()
        self.output = None if output is None else Path(output)
        radius = float(np.min(agglomerate.radii))
        for species_material in self.materials:
            check_velocity(settings.velocity, radius, species_material)
        # the step of the most demanding species (the shortest Rayleigh time)
        self.dt = settings.dt if settings.dt is not None else min(
            default_time_step(settings.velocity, radius, m) for m in self.materials)
        self.adaptive = settings.time_step == "adaptive"
        # an oblique impact: V_n towards the wall, V_t along the tangent t (docs/oblique.md)
        self.tangent = np.array([1.0, 0.0, 0.0])
        angle = math.radians(settings.angle)
        self.normal_speed = settings.velocity * math.cos(angle) if settings.angle else settings.velocity
        self.tangential_speed = settings.velocity * math.sin(angle) if settings.angle else 0.0
        self.contact_time = contact_time_after_release(settings.gap, self.normal_speed)
        # the COR's denominator: gravity adds 22 % of V at 0.002 m/s over the default 0.1 um gap
        self.contact_speed = contact_speed_after_release(self.contact_time, self.normal_speed)
        self.diameter = agglomerate_diameter(agglomerate.positions, agglomerate.radii)
        self.max_time = (settings.max_time if settings.max_time is not None
                         else default_max_time(self.diameter, self.normal_speed))
        # a fixed end, or the cap; the settling rules end the run earlier unless end_time is given
        self.fixed_end = settings.end_time is not None
        self.rules_end = settings.early_stop and not self.fixed_end
        self.end_time = settings.end_time if self.fixed_end else self.contact_time + self.max_time
        if self.end_time <= self.contact_time:
            raise InputError(
                f"end_time {self.end_time:.3e} s ends before the agglomerate reaches the wall "
                f"({self.contact_time:.3e} s after release at V_n = {self.normal_speed:g} m/s): use a later end time")
        # the primary size of Delta and of the pancaking apex: the mean of unequal primaries (docs/polydisperse.md)
        self.primary_radius = (0.5 * float(agglomerate.sizes["diameter"]) if getattr(agglomerate, "sizes", None)
                               else radius)
        self.pancake_apex = (settings.pancake_apex if settings.pancake_apex is not None
                             else 2.0 * self.primary_radius)
        positions, contacts = place_for_impact(agglomerate, settings, self.wall)
        if self.model.tangential != agglomerate.model.tangential:
            # one law's tangential history means nothing to another: bonds are kept, springs start unloaded
            for key in ("history_f", "wall_history_f"):
                contacts[key][:, FT_X:U_Z + 1] = 0.0
        n = positions.shape[0]
        # every primary moves towards the wall at V_n, and along it at V_t
        direction = -self.normal_speed * np.asarray(self.wall.normal)
        if self.tangential_speed:
            direction = direction + self.tangential_speed * self.tangent
        velocities = np.tile(direction, (n, 1)) + 0.0  # no -0.0
        # the box around the release point; an oblique impact's is open on the side it slides to (+x),
        # so that sliding along the wall never leaves it, however long the run (or its extension)
        hw = settings.domain_half_width
        self.domain = (DomainBox((-hw, -hw, 0.0), (math.inf, hw, settings.domain_height)) if self.tangential_speed
                       else DomainBox.around((0.0, 0.0), hw, settings.domain_height))
        mixed = {} if self.mixture is None else {"species": agglomerate.species, "cross_pair": self.mixture.cross}
        self.sim = Simulation(
            positions, agglomerate.radii, velocities, self.materials if mixed else self.materials[0],
            angular_velocities=np.zeros((n, 3)), wall=[self.wall], gravity=True, dt=self.dt, model=self.model,
            contacts=contacts, domain=self.domain, threads=settings.threads, **mixed)
        # the simulation's masses (each primary's species) and its weakest bond among the pair types
        self.wall_period = wall_vibration_period(self.sim.masses, radius, self.material)
        self.settle_window = (settings.settle_time if settings.settle_time is not None
                              else max(SETTLE_PERIODS * self.wall_period, SETTLE_MIN_SAMPLES * settings.sample_interval))
        from .agglomerate import weakest_bond_energy

        self.bond_energy = weakest_bond_energy(self.sim, radius)
        self.config = {
            "agglodem_version": __version__,
            "impact": settings.to_dict(),
            "dt_s": self.dt,
            "end_time_s": self.end_time,
            "fixed_end": self.fixed_end,
            "max_time_s": self.max_time,
            "settle_window_s": self.settle_window,
            "wall_vibration_period_s": self.wall_period,
            "agglomerate_diameter_m": self.diameter,
            "contact_time_s": self.contact_time,
            "pancake_apex_m": self.pancake_apex,
            "material": self.material.to_dict(),
            **({"mixture": self.mixture.to_dict()} if self.mixture is not None else {}),
            "surface_energy_j_m2": float(agglomerate.surface_energy),
            "contact_options": self.model.options.to_dict(),
            "contact_model": self.model.to_dict(),
            "wall": self.wall.to_dict(),
            "n_particles": int(len(agglomerate.radii)),
            "agglomerate": {"path": None if agglomerate_path is None else str(agglomerate_path),
                            "seed": getattr(agglomerate, "seed", None),
                            "digest": _source_digest(agglomerate)},
        }
        bonds = self.sim.bonds()
        tracker = ImpactTracker(settings.velocity, normal_speed=self.normal_speed, contact_speed=self.contact_speed,
                                tangent=self.tangent if self.tangential_speed else None,
                                domain_height_m=settings.domain_height,
                                domain_xy_m=(self.domain.lo[0], self.domain.hi[0], self.domain.lo[1],
                                             self.domain.hi[1]),
                                pancake_apex_m=self.pancake_apex, energy_fraction=settings.energy_fraction,
                                settle_time_s=self.settle_window, bond_energy_j=self.bond_energy)
        self.state = _RunState(tracker=tracker, bonds_at_impact=(bonds["i"].copy(), bonds["j"].copy()),
                               coordination_initial=coordination_number(n, bonds["i"], bonds["j"]))
        # adaptive: dt per sample interval (`integrate/time_step.py`), from the Table 2 step up
        self.stepper = AdaptiveStep(self.dt, min(default_time_step(0.0, radius, m) for m in self.materials),
                                    settings.sample_interval, self.materials, self.sim.radii, self.sim.masses,
                                    self.sim.skin, settings.velocity) if self.adaptive else None
        self.state.step_record = self.stepper.first_record() if self.adaptive else None
        self.sample_steps = max(1, int(round(settings.sample_interval / self.dt)))
        self.total_steps = int(round(self.end_time / self.dt))
        # the frames' steps: with a fixed dt counted once; adaptive, from times at the current dt
        self.frames = FrameWriter(
            None if self.output is None else self.output / "snapshots",
            listed_times=[self.contact_time + t for t in settings.snapshot_times], step_of=self._step_of,
            time_of=self._time_of,
            dump_steps=(settings.dump_every_steps if self.adaptive
                        else dump_step_interval(self.dt, settings.dump_every_steps, settings.dump_interval)),
            dump_interval=settings.dump_interval if self.adaptive else None,
            dump_format=settings.dump_format, wall=self.wall, contact_time=self.contact_time,
            contact_forces=self.contact_forces)

    # -- output folder ------------------------------------------------------
    @property
    def checkpoint_path(self):
        return None if self.output is None else self.output / "checkpoint.h5"

    def prepare_output(self, *, overwrite=False, resume=False):
        """Create the run folder; refuse one holding another run unless told (nothing is silently replaced)."""
        if self.output is None:
            return
        out = self.output
        if out.exists() and not out.is_dir():
            raise InputError(f"output {out} is a file; give a folder for the run")
        markers = [p for p in ("summary.json", "checkpoint.h5", "config.json") if (out / p).exists()]
        if markers and not (overwrite or resume):
            raise InputError(f"{out} already holds a run ({', '.join(markers)}): pass --overwrite to replace "
                             f"it or --resume to continue it")
        if markers and overwrite:
            for p in RUN_FILES:
                (out / p).unlink(missing_ok=True)
            snaps = out / "snapshots"
            if snaps.is_dir():
                for p in snaps.iterdir():
                    p.unlink()
        try:
            (out / "snapshots").mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"cannot create the run folder {out}: {exc.strerror}; choose another path") from exc
        if resume and (out / "config.json").exists():
            self.check_same_run()
        else:
            self.write_config()

    def write_config(self):
        """config.json, and run.toml: the settings as a config file that reruns this run."""
        from ..io.atomic import atomic_write_text
        from ..settings.config_file import impact_config_text

        atomic_write_json(self.output / "config.json", self.config)
        source = self.config["agglomerate"]["path"] or "an agglomerate given in Python"
        atomic_write_text(self.output / "run.toml", impact_config_text(
            self.settings.velocity, self.settings.to_dict(), self.material, self.model,
            header=f"agglodem {__version__}: the settings of this run; agglodem impact {source} --config run.toml "
                   f"--output NEW_FOLDER runs it again"))

    def check_same_run(self):
        """Refuse to resume a folder whose run had another agglomerate or other settings, naming them.

        Only the end may differ (end_time, max_time, early_stop): `continue_run` then checks
        that the run can go on from where it is.
        """
        saved = json.loads((self.output / "config.json").read_text())
        differ = config_differences(saved, self.config)
        if differ:
            raise InputError(f"{self.output} holds a run with other settings ({'; '.join(differ)}); resume needs the "
                             f"same agglomerate and settings, only end_time and max_time may change (or use "
                             f"--overwrite)")

    def try_resume(self):
        """Load the checkpoint if there is one; True if the run continues from it."""
        path = self.checkpoint_path
        if path is None or not path.exists():
            return False
        self._restore(path)
        self.continue_run()
        return True

    def _restore(self, path):
        arrays, attrs, groups = load_checkpoint(path)
        scalars = json.loads(attrs["simulation_scalars"])
        self.sim.restore_state(arrays, scalars)
        state = pickle.loads(arrays["run_state"].tobytes())
        if not hasattr(state, "first_settled") or not hasattr(state.tracker, "_rest_since"):
            raise InputError(f"{path} was written by an agglodem from before runs ended at steady state; it cannot "
                             f"be continued: rerun with --overwrite")
        if not hasattr(state, "frames"):  # written before frames had a log: its snapshots are the frames
            state.frames = FrameLog.from_snapshots(state.snapshots_written, state.next_snapshot, self.dt)
        if state.tracker.contact_speed != self.contact_speed:  # written before the COR was over V_c
            state.tracker.rebase_contact_speed(self.contact_speed)
        self.state = state

    def continue_run(self):
        """After a restore: "ended" if these settings end the run exactly where it is, "continues" if
        they end it later; refused if they would have ended it earlier (a run cannot be shortened)."""
        sim, st = self.sim, self.state
        stop_step, why, settled = self._end_step(), ("end_time" if self.fixed_end else "max_time"), None
        if self.rules_end and st.first_settled is not None and st.first_settled[1] <= stop_step:
            stop_step, settled = st.first_settled[1], st.first_settled[2]
            why = f"settled at that sample: {settled}"
        if stop_step < sim.step:
            raise InputError(
                f"{self.output} holds a run that went to t = {sim.time:.6g} s; these settings end it earlier, at "
                f"{self._time_of(stop_step):.6g} s ({why}): a shorter run needs --overwrite")
        if stop_step == sim.step:
            st.stop_reason = f"settled: {settled}" if settled is not None else st.stop_reason
            return "ended"
        st.stop_reason = ""
        return "continues"

    def extend(self, *, progress=False):
        """Continue a finished run in the folder with a later end (end_time, max_time); see `impact`."""
        self.check_same_run()
        saved = json.loads((self.output / "config.json").read_text())
        if _canonical(saved) == _canonical(self.config):
            return load_result(self.output)
        path = self.output / "end_state.h5"
        if not path.exists():
            raise InputError(f"{self.output} holds a finished run without its end state (end_state.h5, which runs "
                             f"keep since they end at steady state); it cannot be continued: rerun it with --overwrite")
        self._restore(path)
        if self.continue_run() == "ended":
            return load_result(self.output)
        self.write_config()
        return self.run(progress=progress)

    def write_checkpoint(self, path=None):
        path = self.checkpoint_path if path is None else path
        if path is None:
            return
        arrays, scalars = self.sim.checkpoint_state()
        arrays["run_state"] = np.frombuffer(pickle.dumps(self.state), dtype=np.uint8)
        save_checkpoint(path, arrays,
                        {"simulation_scalars": json.dumps(scalars), "config": json.dumps(self.config)},
                        units=checkpoint_units(arrays))

    # -- the run ------------------------------------------------------------
    def run(self, *, progress=False):
        """Run (or continue) to steady state, the cap or the fixed end; returns an `ImpactResult`.

        The loop samples on multiples of the sample interval only, so that where a run ends
        does not change its samples: the state it ends in (end_state.h5) continues bit for
        bit. The end's own sample, off that grid, is taken by `_finish`.
        """
        sim, st, s = self.sim, self.state, self.settings
        if sim.step == 0:
            self._sample()
        self.frames.forget_unlogged(st.frames)  # frames after the checkpoint resumed from are written again
        self.frames.observe(sim, st.frames)
        bar = None
        if progress:
            from tqdm import tqdm
            # adaptive: the steps to come are not known, the simulated time is (in us)
            total, initial, unit = ((round(self.end_time * 1e6, 3), round(sim.time * 1e6, 3), "us") if self.adaptive
                                    else (self.total_steps, sim.step, "step"))
            bar = tqdm(total=total, initial=initial, unit=unit, dynamic_ncols=True,
                       desc=f"impact V={s.velocity:g} m/s")
        last_checkpoint = wallclock.monotonic()
        started = wallclock.monotonic() - st.wall_time_s
        with _deferred_interrupt(self.checkpoint_path is not None) as interrupted:
            self._loop(bar, started, last_checkpoint, interrupted)
        st.wall_time_s = wallclock.monotonic() - started
        if self.output is not None:
            self.write_checkpoint(self.output / "end_state.h5")
        return self._finish()

    def _loop(self, bar, started, last_checkpoint, interrupted):
        """The steps of `run`; a Ctrl-C (`interrupted`) stops it at a checkpoint (`RunInterrupted`)."""
        sim, st, s = self.sim, self.state, self.settings
        try:
            while not st.stop_reason and sim.step < self._end_step():
                next_sample = self._next_sample_step()
                target = min(next_sample, self._end_step())
                frame_step = self.frames.next_step(sim.step, st.frames)
                if frame_step is not None:
                    target = min(target, frame_step)
                before = sim.step
                sim.run_steps(target - sim.step)
                self.frames.observe(sim, st.frames)  # snapshots and dumps due here (setups/frames.py)
                if sim.step == next_sample:
                    self._sample()
                    decided, reason = st.tracker.decided()
                    if decided and st.first_settled is None:
                        st.first_settled = (sim.time, sim.step, reason)
                    if self.rules_end and decided:
                        st.stop_reason = f"settled: {reason}"
                st.wall_time_s = wallclock.monotonic() - started
                if bar is not None:
                    if self.adaptive:  # set, not summed: a sum of rounded increments prints as 1.4939999999999998
                        bar.n = min(round(sim.time * 1e6, 3), bar.total)  # the end step may pass the end time
                        bar.update(0)
                    else:
                        bar.update(sim.step - before)
                    bar.set_postfix_str(f"t={sim.time * 1e6:.2f} us" if not self.adaptive
                                        else f"dt={sim.dt:.3g} s ({st.step_record.limited_by})")
                going = self.checkpoint_path is not None and not st.stop_reason and sim.step < self._end_step()
                if going and (interrupted or wallclock.monotonic() - last_checkpoint >= s.checkpoint_interval):
                    self.write_checkpoint()
                    last_checkpoint = wallclock.monotonic()
                    if interrupted:
                        raise RunInterrupted(self.output, sim.time, sim.step)
        finally:
            if bar is not None:
                bar.close()

    # -- where the steps go: whole-run step counts (fixed dt) or interval by interval (adaptive) --
    def _next_sample_step(self):
        """The step of the next sample; adaptive: at a sample, first choose the next interval's step."""
        sim = self.sim
        if not self.adaptive:
            return (sim.step // self.sample_steps + 1) * self.sample_steps
        self.state.step_record = self.stepper.ensure_interval(sim, self.state.step_record)
        return self.state.step_record.interval_end_step

    def _step_of(self, time):
        """The step nearest `time` [s] from release: fixed dt, or the current adaptive dt counted from the
        step where it began (exact within the current interval, which is where it is asked)."""
        if not self.adaptive:
            return int(round(time / self.dt))
        origin_step, origin_time = self.sim._time_origin
        return origin_step + int(round((time - origin_time) / self.sim.dt))

    def _time_of(self, step):
        if not self.adaptive:
            return step * self.dt
        origin_step, origin_time = self.sim._time_origin
        return origin_time + (step - origin_step) * self.sim.dt

    def _end_step(self):
        return self.total_steps if not self.adaptive else self._step_of(self.end_time)

    def _end_reason(self, decided, reason):
        """stop_reason of a run that the settling rules did not end."""
        if self.fixed_end:
            return "end time reached"
        cap = f"cap reached: max_time {self.max_time:.6g} s after the first contact"
        if not self.settings.early_stop:
            return f"{cap} (early_stop off)"
        return f"{cap}; settled at the end ({reason})" if decided else f"{cap}; not settled: {reason}"

    def _measure(self):
        """One row of the measurements (docs/model.md#measurements), and the labels and bonds it used."""
        sim = self.sim
        n = sim.radii.shape[0]
        if not sim.active.any():
            s = self.settings
            raise InputError(
                f"every particle has left the domain (half width {s.domain_half_width:g} m, height "
                f"{s.domain_height:g} m around the release point) by t = {sim.time:.3g} s at V = {s.velocity:g} m/s: "
                "nothing is left to measure; enlarge --domain-half-width and --domain-height, or lower the velocity")
        bonds = sim.bonds()
        bi, bj = bonds["i"], bonds["j"]
        labels = fragment_labels(n, bi, bj)
        largest = labels == 0
        trans, rot = kinetic_energies(sim.velocities, sim.angular_velocities, sim.masses, sim.radii,
                                      members=sim.active)
        impact_i, impact_j = self.state.bonds_at_impact
        row = {
            "time_s": sim.time,
            "coordination_number": coordination_number(n, bi, bj),
            "coordination_number_largest": coordination_number(n, bi, bj, members=largest),
            "n_fragments": int(labels.max()) + 1,
            "largest_fragment_size": int(np.count_nonzero(largest)),
            "broken_off_fraction": broken_off_fraction(labels),
            "primary_fraction": primary_fraction(labels),
            "damage_ratio": damage_ratio((impact_i, impact_j), (bi, bj)) if impact_i.size else 0.0,
            "normalised_vertical_velocity": normalised_vertical_velocity(sim.velocities, None, self.normal_speed),
            "kinetic_energy_translational_j": trans,
            "kinetic_energy_rotational_j": rot,
            "wall_force_z_n": float(sim.wall_force()[2]),
            "n_wall_contacts": int(np.count_nonzero(sim.wall_contacts())),
            "bond_break_events": sim.bond_break_events,
            "n_active": int(np.count_nonzero(sim.active)),
        }
        return row, labels, bonds

    def _sample(self):
        sim = self.sim
        row, labels, bonds = self._measure()
        self.state.rows.append(row)
        self.state.tracker.update(sim.time, sim.positions, sim.velocities, sim.radii, sim.masses, sim.active,
                                  bonds["i"], bonds["j"], sim.wall_contacts(),
                                  angular_velocities=sim.angular_velocities, labels=labels)

    def contact_forces(self):
        """Total contact force on each particle [N], (N, 3): m (a - g) (no other body force acts)."""
        sim = self.sim
        g = np.array([0.0, 0.0, -GRAVITY_M_S2])
        return sim.masses[:, None] * (sim.acc - g)

    @property
    def time_step_rule(self):
        """How dt was chosen: "table2", "fixed" (dt given) or "adaptive"."""
        return "fixed" if self.settings.dt is not None else self.settings.time_step

    def _dt_extremes(self):
        """dt_min_s, dt_mean_s (simulated time over steps) and dt_max_s of the run [s]."""
        sim, record = self.sim, self.state.step_record
        if record is None:
            return {"dt_min_s": self.dt, "dt_mean_s": self.dt, "dt_max_s": self.dt}
        mean = sim.time / sim.step if sim.step else self.dt
        return {"dt_min_s": min(record.dt_min_s, record.dt_s), "dt_mean_s": mean,
                "dt_max_s": max(record.dt_max_s, record.dt_s)}

    def _finish(self):
        sim, st, s = self.sim, self.state, self.settings
        if not st.rows or st.rows[-1]["time_s"] != sim.time:
            self._sample()
        settled, reason = st.tracker.decided()
        if not st.stop_reason:
            st.stop_reason = self._end_reason(settled, reason)
        row, labels, bonds = self._measure()
        table = fragment_table(labels, sim.positions, sim.velocities, sim.radii, sim.masses, sim.wall_contacts(),
                               s.velocity, active=sim.active)
        by_species = None
        if self.mixture is not None:  # docs/mixtures.md
            table["species_1_fraction"] = fragment_species_share(labels, sim.species)
            by_species = species_measures(labels, sim.species, st.bonds_at_impact, (bonds["i"], bonds["j"]))
        tracked = st.tracker.result()
        cor, cor_note = st.tracker.restitution()
        rebound = st.tracker.rebound()
        if cor is not None and row["broken_off_fraction"] != 0:
            cor, cor_note = None, "the agglomerate is broken at the end: the COR is that of an intact agglomerate"
            rebound = {"tangential_restitution": None, "rebound_angle_deg": None, "spin_rad_s": None,
                       "note": cor_note}
        material = self.material
        radius = float(np.min(sim.radii))
        summary = {
            "regime": tracked["regime"],
            "velocity_m_s": s.velocity,
            "surface_energy_j_m2": float(self.agglomerate.surface_energy),
            "n_particles": int(sim.radii.shape[0]),
            "broken_off_fraction": tracked["broken_off_fraction"],
            "primary_fraction": row["primary_fraction"],
            "largest_fragment_size": row["largest_fragment_size"],
            "n_fragments": row["n_fragments"],
            "damage_ratio": row["damage_ratio"],
            "bond_break_events": row["bond_break_events"],
            "delta": delta_parameter(material.density, self.primary_radius, material.youngs_modulus, s.velocity,
                                     self.agglomerate.surface_energy) if self.agglomerate.surface_energy > 0
            else math.inf,
            "coefficient_of_restitution": cor,
            "cor_note": cor_note,
            "angle_deg": s.angle,
            "normal_velocity_m_s": self.normal_speed,
            "contact_normal_speed_m_s": st.tracker.contact_speed,
            "tangential_velocity_m_s": self.tangential_speed,
            "tangential_restitution": rebound["tangential_restitution"],
            "rebound_angle_deg": rebound["rebound_angle_deg"],
            "spin_rad_s": rebound["spin_rad_s"],
            "rebound_note": rebound["note"],
            "first_flight_apex_m": tracked["first_flight_apex_m"],
            "n_wall_impacts": tracked["n_wall_impacts"],
            "first_contact_time_s": tracked["first_contact_time_s"],
            "lift_off_time_s": tracked["lift_off_time_s"],
            "left_domain": tracked["left_domain"],
            "coordination_number_initial": st.coordination_initial,
            "coordination_number_final": row["coordination_number"],
            "coordination_number_final_largest": row["coordination_number_largest"],
            "settled": bool(settled),
            "partition_last_changed_s": st.tracker.partition_last_changed_s,
            "time_after_contact_s": sim.time - self.contact_time,
            "settle_window_s": self.settle_window,
            "max_time_s": self.max_time,
            "simulated_time_s": sim.time,
            "steps": sim.step,
            "dt_s": self.dt,
            "time_step": self.time_step_rule,
            **self._dt_extremes(),
            "wall_time_s": st.wall_time_s,
            "particle_steps_per_s": sim.step * sim.radii.shape[0] / st.wall_time_s if st.wall_time_s > 0 else None,
            "stop_reason": st.stop_reason,
            "rotation_seed": s.rotation_seed,
            "contact_options": self.model.options.to_dict(),
            "contact_model": self.model.to_dict(),
            **({"by_species": by_species, "mixture": self.mixture.to_dict()} if by_species is not None else {}),
            "agglodem_version": __version__,
        }
        series = {k: np.array([r[k] for r in st.rows]) for k in TIMESERIES_COLUMNS}
        if self.output is not None:
            self.frames.finish(sim, st.frames)  # the end frame, unless one was written at this step
            with TimeSeriesWriter(self.output / "timeseries.h5", TIMESERIES_COLUMNS,
                                  attrs={"velocity_m_s": s.velocity,
                                         "surface_energy_j_m2": float(self.agglomerate.surface_energy),
                                         "contact_time_s": self.contact_time}) as writer:
                for r in st.rows:
                    writer.append(**r)
            with atomic_path(self.output / "fragments.csv") as tmp:
                table.to_csv(tmp, index=False)
            atomic_write_json(self.output / "summary.json", summary)
            for p in (self.checkpoint_path, self.checkpoint_path.with_name("checkpoint.h5.prev")):
                p.unlink(missing_ok=True)  # end_state.h5 stays: a later end continues from it
        return ImpactResult(summary=summary, fragments=table, timeseries=series, output=self.output)


#: Config entries that may change when a run is resumed or continued: where it ends.
END_KEYS = ("end_time_s", "fixed_end", "max_time_s", "impact.end_time", "impact.max_time", "impact.early_stop")
#: Entries that never decide a result: paths, versions, threads, checkpoints, frames (a resume may change
#: the dumps: the frames written so far stay, the later ones follow the new settings).
IGNORED_KEYS = ("agglodem_version", "agglomerate.path", "impact.threads", "impact.checkpoint_interval",
                "impact.dump_every_steps", "impact.dump_interval", "impact.dump_format")


def _flatten(d, prefix=""):
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


#: Entries added since runs were first written, with the value that a folder without them ran with.
ADDED_KEYS = {"impact.time_step": "table2", "impact.angle": 0.0}


def _canonical(config, skip=IGNORED_KEYS):
    """The config as {dotted key: JSON text}, without `skip` (tuples and lists compare alike); an entry
    of `ADDED_KEYS` that an older folder lacks counts as its value then."""
    flat = {**ADDED_KEYS, **_flatten(config)}
    return {k: json.dumps(v, sort_keys=True) for k, v in flat.items() if k not in skip}


def config_differences(saved, now, *, allow=END_KEYS):
    """["key: saved -> now", ...] for the entries of two run configs that differ (besides `allow`)."""
    a, b = _canonical(saved, IGNORED_KEYS + tuple(allow)), _canonical(now, IGNORED_KEYS + tuple(allow))
    return [f"{k}: {a.get(k, 'absent')} in the folder, {b.get(k, 'absent')} now"
            for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]


def impact(agglomerate, velocity, *, rotation_seed=None, end_time=None, output=None, overwrite=False,
           resume=False, progress=False, model=None, material=None, **settings):
    """Drop an agglomerate on the wall at `velocity` [m/s]; see `ImpactSettings` for settings.

    agglomerate: an `Agglomerate` or the path of an agglomerate file. model: a
    `ContactModel` or a named set's name (default: the agglomerate's). material: a `Material`
    for the impact, its wall settings included (default: the agglomerate's; its surface energy
    is replaced by the agglomerate's gamma). output: a run folder
    (None: nothing written). resume: continue from the folder's checkpoint; for a finished
    run, return its result, or, given a later end_time or a larger max_time, continue it
    from its end state to the new end, bit for bit as a run made that long from the start.
    A resume whose settings differ otherwise is refused, naming the settings. Returns an
    `ImpactResult`.
    """
    if overwrite and resume:
        raise InputError("overwrite (--overwrite) replaces the run in the folder and resume (--resume) continues "
                         "it: pick one")
    path = None
    if isinstance(agglomerate, (str, Path)):
        from .agglomerate import load_agglomerate

        path = Path(agglomerate).resolve()
        agglomerate = load_agglomerate(path)
    with warnings.catch_warnings(record=True) as advice:  # said once the values are known to work
        warnings.simplefilter("always", SettingWarning)
        cfg = ImpactSettings(velocity=velocity, rotation_seed=rotation_seed, end_time=end_time, **settings)
    run = ImpactRun(agglomerate, cfg, output, agglomerate_path=path, model=model, material=material)
    for w in advice:
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    if output is None:
        return run.run(progress=progress)
    out = Path(output)
    if resume and (out / "summary.json").exists() and not (out / "checkpoint.h5").exists():
        return run.extend(progress=progress)
    # a run that starts afresh and fails leaves the folder as it found it, so that it can be rerun
    fresh = not (resume and any((out / p).exists() for p in ("checkpoint.h5", "config.json")))
    existed = out.exists()
    run.prepare_output(overwrite=overwrite, resume=resume)  # refuses a folder holding a run before writing
    try:
        if resume:
            run.try_resume()
            run.write_config()
        return run.run(progress=progress)
    except RunInterrupted:
        raise
    except (AgglodemError, KeyboardInterrupt) as exc:
        checkpoint = (out / "checkpoint.h5").exists()
        note = None
        if fresh and not checkpoint:
            _remove_run(out, remove_folder=not existed)
            note = f"nothing was kept in {out}"
        elif checkpoint:
            note = (f"the checkpoint in {out} is kept: --resume continues from it, --overwrite starts over with "
                    "other settings")
        if note and isinstance(exc, AgglodemError):
            exc.args = (f"{exc} ({note})",)
        raise


#: What a run writes in its folder (`prepare_output` clears these for --overwrite).
RUN_FILES = ("summary.json", "checkpoint.h5", "checkpoint.h5.prev", "end_state.h5", "config.json", "run.toml",
             "timeseries.h5", "fragments.csv")


def _remove_run(out, *, remove_folder):
    """Delete what a run wrote in `out` (the folder too where the run made it)."""
    if remove_folder:
        shutil.rmtree(out, ignore_errors=True)
        return
    for p in RUN_FILES:
        (out / p).unlink(missing_ok=True)
    snaps = out / "snapshots"
    if snaps.is_dir():
        shutil.rmtree(snaps, ignore_errors=True)


def read_summary(run_dir):
    """summary.json of a finished impact run, in today's form.

    One written before `contact_normal_speed_m_s` divided the COR by V_n; it is read with the COR over
    V_c = V_n + g t_c (t_c: config.json `contact_time_s`), as a run made now reports it: the same
    number at V >= 0.2 m/s to 2.5e-5, 1/1.22 of it at 0.002 m/s (docs/model.md#impact-runs).
    """
    run_dir = Path(run_dir)
    summary = json.loads((run_dir / "summary.json").read_text())
    config_path = run_dir / "config.json"
    if "contact_normal_speed_m_s" in summary or not config_path.is_file():
        return summary
    contact_time = json.loads(config_path.read_text()).get("contact_time_s")
    if contact_time is None:  # not an impact's folder (a collision's)
        return summary
    normal = summary.get("normal_velocity_m_s", summary["velocity_m_s"])
    contact = contact_speed_after_release(contact_time, normal)
    summary["contact_normal_speed_m_s"] = contact
    if summary.get("coefficient_of_restitution") is not None:
        summary["coefficient_of_restitution"] *= normal / contact
    return summary


def load_result(run_dir):
    """An `ImpactResult` from a finished run folder."""
    import pandas as pd

    from ..io.timeseries import read_timeseries

    run_dir = Path(run_dir)
    summary_path = run_dir / "summary.json"
    if not summary_path.exists():
        raise InputError(f"{run_dir} holds no finished run (no summary.json)")
    summary = read_summary(run_dir)
    table = pd.read_csv(run_dir / "fragments.csv")
    series = read_timeseries(run_dir / "timeseries.h5").columns
    return ImpactResult(summary=summary, fragments=table, timeseries=series, output=run_dir)


__all__ = ["ImpactSettings", "ImpactResult", "ImpactRun", "RunInterrupted", "impact", "load_result", "read_summary",
           "place_for_impact", "check_velocity", "wall_overlap_limit_speed"]
