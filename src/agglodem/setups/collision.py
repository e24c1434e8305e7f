"""Two agglomerates colliding in free space: no wall (docs/collisions.md).

`collide(a, b, velocity, ...)` turns each agglomerate by its seeded random rotation, puts A
with its centre of mass at the origin and B beside it along +x, its nearest surface `gap`
beyond A's and its centre of mass `impact_parameter` b off A's line of approach (along +y),
and gives them velocities +V m_B/M and -V m_A/M along x (M = m_A + m_B): the centre-of-mass
frame, V the relative approach speed. It runs until the outcome is settled (`CollisionTracker`),
a cap, or a fixed end, and classifies the outcome: miss, bounce, stick, fragment or shatter
(docs/collisions.md). Both agglomerates must be of one material and surface energy (two
materials in one run are not supported yet).

A run folder holds config.json, summary.json (written last), timeseries.h5, fragments.csv (each
fragment's primaries from A and from B) and the end frame as VTK (snapshots/). The
Python API also returns the `Simulation`, so that a caller can look at, or continue, the state.
"""

from __future__ import annotations

import json
import math
import pickle
import time as wallclock
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..analysis.fragments import fragment_labels, fragment_properties
from ..analysis.measures import (coordination_number, damage_ratio, kinetic_energies, rigid_body_motion,
                                 rigid_body_spin)
from ..analysis.tracker import settling_verdict
from ..config import check_known_keys
from ..errors import InputError
from ..io.atomic import atomic_path, atomic_write_json
from ..io.checkpoint import load_checkpoint, save_checkpoint
from ..io.timeseries import TimeSeriesWriter
from ..physics.materials import default_time_step
from ..settings.schema import validate
from ..simulation import GRAVITY_M_S2, Simulation
from .impact import (agglomerate_diameter, check_velocity, config_differences, default_max_time, random_rotation,
                     rotate_history)

#: Outcomes of a collision (docs/collisions.md).
OUTCOMES = ("miss", "bounce", "stick", "fragment", "shatter")
#: The shatter rule's fraction, as the wall regimes' (docs/model.md#regimes).
SHATTER_FRACTION = 0.9

TIMESERIES_COLUMNS = {
    "time_s": "s",
    "n_fragments": "1",
    "largest_fragment_size": "1",
    "broken_off_fraction_a": "1",
    "broken_off_fraction_b": "1",
    "bonds_between": "1",
    "coordination_number": "1",
    "damage_ratio": "1",
    "kinetic_energy_translational_j": "J",
    "kinetic_energy_rotational_j": "J",
    "bond_break_events": "1",
}


@dataclass(frozen=True, kw_only=True)
class CollisionSettings:
    """What a collision run does (docs/collisions.md); SI units.

    velocity: the relative approach speed V [m/s]. impact_parameter: b [m], the offset of B's
    centre of mass from A's line of approach (along +y). rotation_seed, rotation_seed_b: seeded
    random rotations of A and B (None: as prepared). gravity: g along -z on both (a uniform field
    leaves their relative motion alone). end_time: a fixed end [s] from release (None: settled or
    the cap). max_time: the cap [s] after the first contact between them (None: max(1 ms, 4 D/V),
    at most 10 ms, D the larger diameter). dt [s]: a fixed step (None: Table 2's for V). gap [m]:
    between the two at release, along x. sample_interval [s]; settle_time [s]: the settling
    window (None: max(10 sample intervals, D_small/V)); energy_fraction: f of the floor
    f sum m V^2/2 on the bodies' internal kinetic energy (`CollisionTracker`).
    checkpoint_interval, threads: as an impact's.
    """

    velocity: float
    impact_parameter: float = 0.0
    rotation_seed: int | None = None
    rotation_seed_b: int | None = None
    gravity: bool = True
    end_time: float | None = None
    max_time: float | None = None
    dt: float | None = None
    gap: float = 1e-7
    sample_interval: float = 5e-7
    settle_time: float | None = None
    energy_fraction: float = 1e-3
    checkpoint_interval: float = 120.0
    threads: int | None = None

    def __post_init__(self):
        validate(self)

    def to_dict(self):
        return asdict(self)

    @classmethod
    def from_dict(cls, d):
        check_known_keys(cls, d, "collision settings")
        return cls(**d)


def _turned(agglomerate, seed):
    """(positions about the centre of mass, contacts) of `agglomerate`, rotated by `seed` (None: as is)."""
    x = np.array(agglomerate.positions, dtype=np.float64)
    mass = np.asarray(agglomerate.radii, dtype=np.float64) ** 3
    x -= (mass @ x) / math.fsum(mass)
    contacts = {k: np.array(v, copy=True) for k, v in agglomerate.contacts.items() if not k.startswith("wall_")}
    if seed is not None:
        rot = random_rotation(seed)
        x = x @ rot.T
        rotate_history(contacts, rot, keys=("history_f",))
    return x, contacts


def place_for_collision(a, b, settings: CollisionSettings):
    """(positions, radii, velocities, contacts, parent) of A and B set up for the collision (module doc).

    parent: (N_A + N_B,) int, 0 for A's primaries, 1 for B's.
    """
    xa, ca = _turned(a, settings.rotation_seed)
    xb, cb = _turned(b, settings.rotation_seed_b)
    ra, rb = np.asarray(a.radii, dtype=np.float64), np.asarray(b.radii, dtype=np.float64)
    # B's nearest surface `gap` beyond A's farthest along x, offset by b along y
    shift = float(np.max(xa[:, 0] + ra) - np.min(xb[:, 0] - rb)) + settings.gap
    xb = xb + np.array([shift, settings.impact_parameter, 0.0])
    ma, mb = math.fsum(ra**3), math.fsum(rb**3)  # one density: masses in proportion to r^3
    v = settings.velocity
    velocities = np.zeros((ra.size + rb.size, 3))
    velocities[:ra.size, 0] = v * mb / (ma + mb)
    velocities[ra.size:, 0] = -v * ma / (ma + mb)
    n_a = ra.size
    contacts = {"pair_i": np.concatenate([ca["pair_i"], cb["pair_i"] + n_a]),
                "pair_j": np.concatenate([ca["pair_j"], cb["pair_j"] + n_a]),
                "history_f": np.concatenate([ca["history_f"], cb["history_f"]]),
                "history_i": np.concatenate([ca["history_i"], cb["history_i"]])}
    parent = np.concatenate([np.zeros(ra.size, dtype=np.int64), np.ones(rb.size, dtype=np.int64)])
    return np.concatenate([xa, xb]), np.concatenate([ra, rb]), velocities, contacts, parent


def momenta(sim):
    """(P [kg m/s], L [kg m^2/s] about the origin, sum m|v|, sum |x x m v| + I|w|): the total linear and
    angular momentum of `sim`'s particles and the scales their rounding is relative to (as the
    verification's conservation case)."""
    m = sim.masses
    mv = m[:, None] * sim.velocities
    spin = (0.4 * m * sim.radii**2)[:, None] * sim.angular_velocities
    orbit = np.cross(sim.positions, mv)
    return (mv.sum(axis=0), orbit.sum(axis=0) + spin.sum(axis=0), float(np.linalg.norm(mv, axis=1).sum()),
            float(np.linalg.norm(orbit, axis=1).sum() + np.linalg.norm(spin, axis=1).sum()))


def internal_kinetic_energy(labels, positions, velocities, angular_velocities, radii, masses):
    """Kinetic energy [J] of the bodies (fragments `labels`) less that of their rigid motion: sum over
    bodies of KE - M v_c^2/2 - w . L/2, L the body's angular momentum about its centre of mass and w
    its spin (`rigid_body_motion`). Zero for single primaries and for bodies that move rigidly."""
    x = np.asarray(positions, dtype=np.float64)
    v = np.asarray(velocities, dtype=np.float64)
    w = np.zeros_like(x) if angular_velocities is None else np.asarray(angular_velocities, dtype=np.float64)
    m = np.asarray(masses, dtype=np.float64)
    r = np.asarray(radii, dtype=np.float64)
    sizes = np.bincount(labels)
    total = 0.0
    order = np.argsort(labels, kind="stable")
    starts = np.concatenate([[0], np.cumsum(sizes)])
    for body in np.flatnonzero(sizes > 1):
        idx = order[starts[body]:starts[body + 1]]
        mb, xb, vb, wb, rb = m[idx], x[idx], v[idx], w[idx], r[idx]
        ke = 0.5 * float(mb @ np.sum(vb * vb, axis=1)) + 0.5 * float((0.4 * mb * rb * rb) @ np.sum(wb * wb, axis=1))
        rigid = rigid_body_motion(xb, vb, wb, mb, rb)
        rigid_ke = 0.5 * rigid.mass * float(rigid.velocity @ rigid.velocity) + 0.5 * float(
            rigid.spin @ rigid.angular_momentum)
        total += max(ke - rigid_ke, 0.0)
    return total


class CollisionTracker:
    """The outcome of a collision from sampled states (docs/collisions.md).

    parent: (N,) 0 for A's primaries, 1 for B's; speed: V [m/s]; settle_time_s: the window W [s];
    energy_fraction: f of the floor on the bodies' internal kinetic energy.
    `update` takes each sample; `decided` says whether the outcome is settled:
      1. the fragment partition has not changed for W, and
      2. no two bodies can meet again: each pair of bodies (fragments) is moving apart, or its
         centres' closest approach on straight paths is farther than the sum of their bounding
         radii; and
      3. the bodies have stopped vibrating: their internal kinetic energy (what is left of the
         kinetic energy once each body's rigid translation and rotation are taken out) is at most
         f sum_i m_i V^2/2, or below the work W_b to break one bond (`bond_energy_j`: then no bond
         can break, though primaries may still roll on each other, which the contact law does not
         resist: the floppy modes of a loose agglomerate keep their energy for milliseconds);
         2 and 3 held for W.
    Without a wall nothing else can change the partition. A body's vibration below the floor may
    still break a weak bond later, which the window makes unlikely.
    """

    def __init__(self, parent, speed, settle_time_s, energy_fraction=1e-3, bond_energy_j=None, gravity=0.0):
        self.parent = np.asarray(parent, dtype=np.int64)
        self.n_parent = np.bincount(self.parent, minlength=2)
        self.speed = float(speed)
        self.settle_time_s = float(settle_time_s)
        self.energy_fraction = float(energy_fraction)
        self.bond_energy_j = bond_energy_j
        self.gravity = float(gravity)
        self._momentum_a0 = None
        self._labels = None
        self._time = None
        self._partition_since = None
        self._apart_since = None
        self._first_contact_time = None
        self._why = "no sample yet"

    def update(self, time_s, positions, velocities, radii, masses, bond_i, bond_j, labels=None,
               angular_velocities=None):
        if labels is None:
            labels = fragment_labels(self.parent.size, bond_i, bond_j)
        self._time = time_s
        if self._labels is None or not np.array_equal(labels, self._labels):
            self._partition_since = time_s
        self._labels = labels
        bi, bj = np.asarray(bond_i, dtype=np.int64), np.asarray(bond_j, dtype=np.int64)
        between = int(np.count_nonzero(self.parent[bi] != self.parent[bj]))
        # A and B have touched once A's momentum has changed by more than gravity's pull: a contact
        # shorter than the sample interval leaves no bond at a sample but does leave that
        a = self.parent == 0
        momentum_a = np.asarray(masses)[a] @ np.asarray(velocities)[a]
        if self._momentum_a0 is None:
            self._momentum_a0 = (time_s, momentum_a)
        t0, p0 = self._momentum_a0
        pull = np.array([0.0, 0.0, -self.gravity * float(np.sum(np.asarray(masses)[a])) * (time_s - t0)])
        exchanged = float(np.linalg.norm(momentum_a - p0 - pull)) > 1e-9 * float(np.linalg.norm(p0))
        if (between or exchanged) and self._first_contact_time is None:
            self._first_contact_time = time_s
        self.bonds_between = between
        apart, self._why = self._apart(labels, positions, velocities, radii, masses)
        if apart:
            internal = internal_kinetic_energy(labels, positions, velocities, angular_velocities, radii, masses)
            floor = self.energy_fraction * 0.5 * float(np.sum(masses)) * self.speed**2
            self.internal_energy_j = internal
            if self.bond_energy_j is not None and internal < self.bond_energy_j:
                self._why = f"{self._why}; their internal kinetic energy cannot break a bond"
            elif internal > floor:
                apart, self._why = False, (f"{self._why}, but they still vibrate: internal kinetic energy "
                                           f"{internal:.3g} J is {internal / floor:.3g} times the floor {floor:.3g} J")
        self._apart_since = (self._apart_since if self._apart_since is not None else time_s) if apart else None

    @property
    def first_contact_time_s(self):
        """Time [s] of the first sample with a bond between A and B (None: none yet)."""
        return self._first_contact_time

    @property
    def partition_last_changed_s(self):
        return self._partition_since

    def _apart(self, labels, positions, velocities, radii, masses):
        """(True, what) when no two bodies can meet again, else (False, why not)."""
        props = fragment_properties(labels, positions, velocities, radii, masses, np.zeros(labels.size, bool), 1.0)
        n = props.size.size
        if n == 1:
            return True, "one body"
        x = np.asarray(positions, dtype=np.float64)
        reach = np.zeros(n)
        np.maximum.at(reach, labels, np.linalg.norm(x - props.centre[labels], axis=1) + np.asarray(radii))
        for start in range(0, n, 512):  # pairs (I, J > I), in blocks of rows to bound the memory
            rows = np.arange(start, min(start + 512, n))
            d = props.centre[None, :, :] - props.centre[rows, None, :]
            u = props.velocity[None, :, :] - props.velocity[rows, None, :]
            closing = np.einsum("ijk,ijk->ij", d, u)
            uu = np.maximum(np.einsum("ijk,ijk->ij", u, u), 1e-300)
            # closest distance of the centres on straight paths (now, if they are moving apart)
            t_min = np.maximum(-closing / uu, 0.0)
            gap2 = np.einsum("ijk,ijk->ij", d + u * t_min[..., None], d + u * t_min[..., None])
            meet = (gap2 < (reach[rows, None] + reach[None, :]) ** 2) & (np.arange(n)[None, :] > rows[:, None])
            meet &= (closing < 0.0) | (np.linalg.norm(d, axis=2) < reach[rows, None] + reach[None, :])
            if meet.any():
                i, j = np.argwhere(meet)[0]
                return False, (f"bodies {rows[i]} and {j} (of {n}) may still meet: their paths pass within the "
                               f"sum of their sizes")
        return True, f"the {n} bodies are moving apart"

    def decided(self):
        if self._time is None:
            return False, "no sample yet"
        if self._apart_since is None:
            return False, self._why
        return settling_verdict(self._time, self._partition_since, self._apart_since, self.settle_time_s, self._why,
                                self.outcome)

    def parents(self):
        """{a, b: (main fragment, kept fraction)}: the fragment holding most of each parent's primaries."""
        out = {}
        for p, name in ((0, "a"), (1, "b")):
            counts = np.bincount(self._labels[self.parent == p], minlength=int(self._labels.max()) + 1)
            main = int(np.argmax(counts))
            out[name] = (main, counts[main] / self.n_parent[p])
        return out

    def outcome(self):
        """miss, bounce, stick, fragment or shatter (docs/collisions.md) of the latest sample."""
        parents = self.parents()
        (main_a, kept_a), (main_b, kept_b) = parents["a"], parents["b"]
        lost_a, lost_b = 1.0 - kept_a, 1.0 - kept_b
        if lost_a > SHATTER_FRACTION and lost_b > SHATTER_FRACTION:
            return "shatter"
        if lost_a == 0.0 and lost_b == 0.0:
            if main_a == main_b:
                return "stick"
            return "miss" if self._first_contact_time is None else "bounce"
        return "fragment"


def default_settle_time(diameter_small, speed, sample_interval):
    """The settling window [s]: max(10 sample intervals, D_small/V) (docs/collisions.md)."""
    return max(10.0 * sample_interval, diameter_small / speed)


@dataclass
class CollisionResult:
    summary: dict
    fragments: object
    timeseries: dict
    simulation: Simulation
    output: Path | None = None

    @property
    def outcome(self):
        return self.summary["outcome"]


def _load(agglomerate):
    if isinstance(agglomerate, (str, Path)):
        from .agglomerate import load_agglomerate

        return load_agglomerate(Path(agglomerate)), str(Path(agglomerate).resolve())
    return agglomerate, None


#: Config entries that never decide a result: a resume may change them (`config_differences`' allow).
_IGNORED = ("agglodem_version", "agglomerates.a", "agglomerates.b", "collision.threads",
            "collision.checkpoint_interval")


def collide(a, b, velocity, *, output=None, overwrite=False, resume=False, progress=False, model=None,
            **settings):
    """Collide agglomerates `a` and `b` (each an `Agglomerate` or a file) at relative speed `velocity`
    [m/s]; see `CollisionSettings` and docs/collisions.md. output: a run folder (None: nothing written),
    which holds checkpoint.h5 while the run goes on (every `checkpoint_interval` s of wall time, and at
    a Ctrl-C, which stops the run there); resume: continue from it, bit for bit as if never stopped
    (the same agglomerates and settings; only threads and the checkpoint interval may change).
    Returns a `CollisionResult`."""
    from .impact import RunInterrupted, _deferred_interrupt, checkpoint_units

    if overwrite and resume:
        raise InputError("overwrite (--overwrite) replaces the collision in the folder and resume (--resume) "
                         "continues it: pick one")
    a, path_a = _load(a)
    b, path_b = _load(b)
    cfg = CollisionSettings(velocity=velocity, **settings)
    if a.material.to_dict() != b.material.to_dict() or a.surface_energy != b.surface_energy:
        raise InputError(
            f"A and B differ in material or surface energy (gamma {a.surface_energy:g} and {b.surface_energy:g} "
            f"J/m^2): a collision runs one material; prepare both with the same material and surface energy")
    if getattr(a, "mixture", None) is not None or getattr(b, "mixture", None) is not None:
        raise InputError("a collision of two-material agglomerates is not supported yet "
                         "(docs/mixtures.md#what-is-not-here): collide agglomerates of one material")
    model = a.model if model is None else model
    check_velocity(velocity, float(min(a.radii.min(), b.radii.min())), a.material)
    out = None if output is None else Path(output)
    if out is not None:
        if (out / "summary.json").exists() and not overwrite:
            raise InputError(f"{out} already holds a finished collision (summary.json): pass --overwrite to "
                             f"replace it")
        if (out / "checkpoint.h5").exists() and not (overwrite or resume):
            raise InputError(f"{out} holds an unfinished collision (checkpoint.h5): pass --resume to continue it "
                             f"or --overwrite to replace it")
        if overwrite:
            for name in ("summary.json", "checkpoint.h5", "checkpoint.h5.prev"):
                (out / name).unlink(missing_ok=True)
        (out / "snapshots").mkdir(parents=True, exist_ok=True)
    positions, radii, velocities, contacts, parent = place_for_collision(a, b, cfg)
    radius = float(radii.min())
    dt = cfg.dt if cfg.dt is not None else default_time_step(velocity, radius, a.material)
    d_a, d_b = agglomerate_diameter(a.positions, a.radii), agglomerate_diameter(b.positions, b.radii)
    flight = cfg.gap / velocity  # until the first contact
    max_time = cfg.max_time if cfg.max_time is not None else default_max_time(max(d_a, d_b), velocity)
    end_time = cfg.end_time if cfg.end_time is not None else flight + max_time
    window = cfg.settle_time if cfg.settle_time is not None else default_settle_time(
        min(d_a, d_b), velocity, cfg.sample_interval)
    sim = Simulation(positions, radii, velocities, a.material.with_surface_energy(a.surface_energy),
                     angular_velocities=np.zeros_like(positions), wall=False, gravity=cfg.gravity, dt=dt,
                     model=model, contacts=contacts, threads=cfg.threads)
    config = {"agglodem_version": __version__, "collision": cfg.to_dict(), "dt_s": dt, "end_time_s": end_time,
              "max_time_s": max_time, "settle_window_s": window, "diameter_a_m": d_a, "diameter_b_m": d_b,
              "n_a": int(a.radii.size), "n_b": int(b.radii.size), "material": a.material.to_dict(),
              "surface_energy_j_m2": float(a.surface_energy), "contact_model": sim.model.to_dict(),
              "agglomerates": {"a": path_a, "b": path_b}}
    checkpoint = None if out is None else out / "checkpoint.h5"
    if resume and checkpoint is not None and checkpoint.exists():
        differ = config_differences(json.loads((out / "config.json").read_text()), config, allow=_IGNORED)
        if differ:
            raise InputError(f"{out} holds a collision with other settings ({'; '.join(differ)}); resume needs the "
                             f"same agglomerates and settings (or use --overwrite)")
    if out is not None:
        atomic_write_json(out / "config.json", config)
        from ..io.atomic import atomic_write_text

        atomic_write_text(out / "collision.toml", collision_config_text(
            cfg, header=f"agglodem {__version__}: the settings of this collision; agglodem collide A B --config "
                        f"collision.toml --output NEW_FOLDER runs it again"))
    from .agglomerate import bond_cycle_energy

    bond_energy = bond_cycle_energy(a.surface_energy, radius, a.material) if a.surface_energy > 0 else None
    bonds0 = sim.bonds()
    # what must survive a checkpoint besides the simulation state
    state = {"tracker": CollisionTracker(parent, velocity, window, cfg.energy_fraction, bond_energy,
                                         GRAVITY_M_S2 if cfg.gravity else 0.0), "rows": [],
             "initial": (bonds0["i"].copy(), bonds0["j"].copy()), "momenta": momenta(sim), "wall_time_s": 0.0}
    if resume and checkpoint is not None and checkpoint.exists():
        arrays, attrs, _ = load_checkpoint(checkpoint)
        sim.restore_state(arrays, json.loads(attrs["simulation_scalars"]))
        state = pickle.loads(arrays["run_state"].tobytes())
    tracker, rows, initial = state["tracker"], state["rows"], state["initial"]
    p0, l0, scale_p0, scale_l0 = state["momenta"]

    def write_checkpoint():
        arrays, scalars = sim.checkpoint_state()
        arrays["run_state"] = np.frombuffer(pickle.dumps(state), dtype=np.uint8)
        save_checkpoint(checkpoint, arrays, {"simulation_scalars": json.dumps(scalars)},
                        units=checkpoint_units(arrays))

    def sample():
        bonds = sim.bonds()
        labels = fragment_labels(radii.size, bonds["i"], bonds["j"])
        tracker.update(sim.time, sim.positions, sim.velocities, radii, sim.masses, bonds["i"], bonds["j"], labels,
                       angular_velocities=sim.angular_velocities)
        parents = tracker.parents()
        trans, rot = kinetic_energies(sim.velocities, sim.angular_velocities, sim.masses, radii)
        rows.append({"time_s": sim.time, "n_fragments": int(labels.max()) + 1,
                     "largest_fragment_size": int(np.count_nonzero(labels == 0)),
                     "broken_off_fraction_a": 1.0 - parents["a"][1], "broken_off_fraction_b": 1.0 - parents["b"][1],
                     "bonds_between": tracker.bonds_between,
                     "coordination_number": coordination_number(radii.size, bonds["i"], bonds["j"]),
                     "damage_ratio": damage_ratio(initial, (bonds["i"], bonds["j"])) if initial[0].size else 0.0,
                     "kinetic_energy_translational_j": trans, "kinetic_energy_rotational_j": rot,
                     "bond_break_events": sim.bond_break_events})
        return labels, bonds

    sample_steps = max(1, int(round(cfg.sample_interval / dt)))
    total_steps = int(round(end_time / dt))
    started = wallclock.monotonic() - state["wall_time_s"]
    last_checkpoint = wallclock.monotonic()
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=total_steps, initial=sim.step, unit="step", dynamic_ncols=True,
                   desc=f"collide V={velocity:g} m/s")
    if not rows:
        sample()
    stop_reason = ""
    try:
        with _deferred_interrupt(checkpoint is not None) as interrupted:
            while sim.step < total_steps:
                target = min((sim.step // sample_steps + 1) * sample_steps, total_steps)
                before = sim.step
                sim.run_steps(target - sim.step)
                if bar is not None:
                    bar.update(sim.step - before)
                if sim.step % sample_steps == 0:
                    sample()
                    decided, reason = tracker.decided()
                    if decided and cfg.end_time is None:
                        stop_reason = f"settled: {reason}"
                        break
                state["wall_time_s"] = wallclock.monotonic() - started
                due = interrupted or wallclock.monotonic() - last_checkpoint >= cfg.checkpoint_interval
                if checkpoint is not None and sim.step < total_steps and due:
                    write_checkpoint()
                    last_checkpoint = wallclock.monotonic()
                    if interrupted:
                        raise RunInterrupted(out, sim.time, sim.step)
    finally:
        if bar is not None:
            bar.close()
    wall_time = wallclock.monotonic() - started
    if not rows or rows[-1]["time_s"] != sim.time:
        sample()
    settled, reason = tracker.decided()
    if not stop_reason:
        stop_reason = ("end time reached" if cfg.end_time is not None else
                       f"cap reached: max_time {max_time:.6g} s; " + (f"settled at the end ({reason})" if settled
                                                                       else f"not settled: {reason}"))
    bonds = sim.bonds()
    labels = fragment_labels(radii.size, bonds["i"], bonds["j"])
    p1, l1, scale_p1, scale_l1 = momenta(sim)
    scale_p, scale_l = max(scale_p0, scale_p1), max(scale_l0, scale_l1)
    parents = tracker.parents()
    largest = labels == 0
    summary = {
        "outcome": tracker.outcome(),
        "velocity_m_s": velocity,
        "impact_parameter_m": cfg.impact_parameter,
        "surface_energy_j_m2": float(a.surface_energy),
        "n_a": int(a.radii.size), "n_b": int(b.radii.size),
        "n_fragments": int(labels.max()) + 1,
        "largest_fragment_size": int(np.count_nonzero(largest)),
        "broken_off_fraction_a": 1.0 - parents["a"][1],
        "broken_off_fraction_b": 1.0 - parents["b"][1],
        "coalesced": parents["a"][0] == parents["b"][0],
        "bonds_between": tracker.bonds_between,
        "damage_ratio": rows[-1]["damage_ratio"],
        "largest_fragment_spin_rad_s": [float(c) for c in rigid_body_spin(
            sim.positions, sim.velocities, sim.angular_velocities, sim.masses, radii, members=largest)],
        "momentum_change_relative": _relative(np.linalg.norm(p1 - p0), scale_p) if not cfg.gravity else None,
        "angular_momentum_change_relative": _relative(np.linalg.norm(l1 - l0), scale_l) if not cfg.gravity else None,
        "internal_kinetic_energy_j": internal_kinetic_energy(labels, sim.positions, sim.velocities,
                                                             sim.angular_velocities, radii, sim.masses),
        "first_contact_time_s": tracker.first_contact_time_s,
        "partition_last_changed_s": tracker.partition_last_changed_s,
        "settled": bool(settled),
        "stop_reason": stop_reason,
        "settle_window_s": window,
        "max_time_s": max_time,
        "simulated_time_s": sim.time,
        "steps": sim.step,
        "dt_s": dt,
        "wall_time_s": wall_time,
        "particle_steps_per_s": sim.step * radii.size / wall_time if wall_time > 0 else None,
        "contact_model": sim.model.to_dict(),
        "agglodem_version": __version__,
    }
    table = _fragment_table(labels, parent, sim, radii)
    series = {k: np.array([r[k] for r in rows]) for k in TIMESERIES_COLUMNS}
    if out is not None:
        from ..io.vtk import write_particles_vtu

        write_particles_vtu(out / "snapshots" / "particles_end.vtu", sim.positions, radii,
                            {"velocity": sim.velocities, "parent": parent, "fragment": labels})
        with TimeSeriesWriter(out / "timeseries.h5", TIMESERIES_COLUMNS, attrs={"velocity_m_s": velocity}) as w:
            for r in rows:
                w.append(**r)
        with atomic_path(out / "fragments.csv") as tmp:
            table.to_csv(tmp, index=False)
        atomic_write_json(out / "summary.json", summary)
        for path in (checkpoint, checkpoint.with_name("checkpoint.h5.prev")):
            path.unlink(missing_ok=True)
    return CollisionResult(summary=summary, fragments=table, timeseries=series, simulation=sim, output=out)


def collision_config_text(settings: CollisionSettings, header: str = "") -> str:
    """The [collision] table of a config file that `agglodem collide --config` reads: every setting
    with a value, under its config key (docs/collisions.md)."""
    from ..settings.config_file import config_key
    from ..settings.definitions import by_owner
    from ..settings.toml_text import dumps_toml

    values = settings.to_dict()
    table = {config_key(s): values[s.name] for s in by_owner("CollisionSettings") if values[s.name] is not None}
    return dumps_toml({"collision": table}, header)


def _relative(change, scale):
    """change / scale; 0 where both are 0 (a head-on line of spheres has no orbital angular momentum)."""
    if scale == 0.0:
        return 0.0 if change == 0.0 else math.inf
    return float(change / scale)


def _fragment_table(labels, parent, sim, radii):
    """One row per fragment: size, primaries from A and from B, centre and velocity of mass."""
    import pandas as pd

    props = fragment_properties(labels, sim.positions, sim.velocities, radii, sim.masses,
                                np.zeros(labels.size, bool), GRAVITY_M_S2)
    n = props.size.size
    from_a = np.bincount(labels[parent == 0], minlength=n)
    return pd.DataFrame({
        "fragment": np.arange(n), "size": props.size, "from_a": from_a, "from_b": props.size - from_a,
        "centre_x_m": props.centre[:, 0], "centre_y_m": props.centre[:, 1], "centre_z_m": props.centre[:, 2],
        "velocity_x_m_s": props.velocity[:, 0], "velocity_y_m_s": props.velocity[:, 1],
        "velocity_z_m_s": props.velocity[:, 2]})


__all__ = ["CollisionResult", "CollisionSettings", "CollisionTracker", "OUTCOMES", "collide",
           "internal_kinetic_energy", "momenta", "place_for_collision"]
