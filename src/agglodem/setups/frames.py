"""The frames an impact run writes for ParaView and OVITO: when, and what (docs/outputs.md).

A frame is the state of the particles at one step, written to the run folder's snapshots/
as frame NNNN (numbered in the order written):

  particles_NNNN.vtu    the particles (points) with their point data    dump_format vtk, both
  bonds_NNNN.vtu        the contacts (lines) with their cell data        dump_format vtk, both
  wall_NNNN.vtu         the wall, a rectangle under the particles        dump_format vtk, both
  particles_NNNN.lammpstrj  a LAMMPS text dump of the particles          dump_format lammps, both
  snapshot_NNNN.h5      the arrays the figures are drawn from            listed times and the end

and particles.pvd, bonds.pvd and wall.pvd list the VTK frames with their times. Frames are
due at the listed snapshot times (`snapshot_times`, after the first contact), every
`dump_every_steps` steps or every `dump_interval` of simulated time from the release, and at
the end; a step that is due for several reasons writes one frame, so the times of a .pvd are
unique. Writing a frame reads the state and changes nothing in it: a run with frames is the
run without, bit for bit.

`FrameWriter` is the run loop's one contact with all this: `next_step` says where the loop
must stop, `observe` writes what is due where it stopped, `finish` the end frame. What has been
written is a `FrameLog`, kept in the run's checkpoints: after a resume the frames go on from the
checkpoint's, and `forget_unlogged` removes the files of frames written after it, which the
resumed run writes again, so that no frame is missing or written twice.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..analysis.fragments import fragment_labels
from ..io.hdf5_state import write_state
from ..io.lammps_dump import write_lammps_dump
from ..io.vtk import write_bonds_vtu, write_particles_vtu, write_pvd, write_quads_vtu
from ..physics.contact.history import BONDED, FT_X, FT_Z, SLIDING

#: A frame's file: (series, frame number k, extension).
_FRAME_FILE = re.compile(r"^(particles|bonds|wall|snapshot)_(\d+)\.(vtu|lammpstrj|h5)$")
#: VTK series written for every VTK frame, each listed in its own .pvd.
VTK_SERIES = ("particles", "bonds", "wall")


@dataclass
class Frame:
    """One written frame: step, time [s] from release, and which files it has."""

    step: int
    time_s: float
    snapshot: bool  # snapshot_NNNN.h5 (a listed time or the end)
    vtk: bool
    lammps: bool


@dataclass
class FrameLog:
    """The frames written so far (frame k is frames[k]) and how many listed times are done."""

    frames: list = field(default_factory=list)
    next_listed: int = 0

    @classmethod
    def from_snapshots(cls, snapshots_written, next_snapshot, dt):
        """The log of a run checkpointed before frames had a log: (time [s], k) per snapshot."""
        return cls([Frame(int(round(t / dt)), t, True, True, False) for t, _ in snapshots_written], next_snapshot)


def dump_step_interval(dt, every_steps=None, interval=None):
    """Steps between dumps (None: no dumps): `every_steps`, else `interval` [s] in steps of `dt` [s]
    (at least one)."""
    if every_steps is not None:
        return int(every_steps)
    if interval is not None:
        return max(1, int(round(interval / dt)))
    return None


def in_plane_axes(normal):
    """(e1, e2): unit vectors of a plane of unit `normal`, e1 x e2 = normal."""
    n = np.asarray(normal, dtype=np.float64)
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = a - (a @ n) * n
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def wall_rectangle(wall, positions, radii, margin):
    """(4, 3) corners [m] of the rectangle of plane `wall` under the particles: their spheres'
    footprint on it, widened by `margin` [m] on each side (counter-clockwise seen from the free side)."""
    point = np.asarray(wall.point, dtype=np.float64)
    e1, e2 = in_plane_axes(wall.normal)
    rel = np.asarray(positions, dtype=np.float64) - point
    u, v = rel @ e1, rel @ e2
    r = np.asarray(radii, dtype=np.float64)
    u0, u1 = (u - r).min() - margin, (u + r).max() + margin
    v0, v1 = (v - r).min() - margin, (v + r).max() + margin
    return np.array([point + a * e1 + b * e2 for a, b in ((u0, v0), (u1, v0), (u1, v1), (u0, v1))])


class FrameWriter:
    """Writes the frames of one impact run into `folder` (None: none are written).

    listed_times [s]: the listed snapshot times from release; step_of(time) -> the step nearest a
    time [s] and time_of(step) -> its time [s], as the run's clock has them (with an adaptive
    step exact within the current interval, where they are asked); dump_steps: steps between
    dumps, or dump_interval [s]: simulated time between dumps (None: none; a fixed-step run
    gives its interval as dump_steps); dump_format: "vtk", "lammps" or "both"; wall: the run's
    `PlaneWall`; contact_time [s]: first wall contact after release (snapshots store the time
    after it); contact_forces: () -> (N, 3) total contact force on each particle now [N], a new array.
    """

    def __init__(self, folder, *, listed_times, step_of, time_of, dump_steps, dump_format, wall, contact_time,
                 contact_forces, dump_interval=None):
        self.folder = None if folder is None else Path(folder)
        self.listed_times = sorted(set(float(t) for t in listed_times))
        self.step_of, self.time_of = step_of, time_of
        self.dump_steps = dump_steps
        self.dump_interval = dump_interval
        self.vtk = dump_format in ("vtk", "both")
        self.lammps = dump_format in ("lammps", "both")
        self.wall = wall
        self.contact_time = contact_time
        self.contact_forces = contact_forces

    # -- when -----------------------------------------------------------------
    def next_step(self, step, log):
        """The next step after `step` at which a frame is due (None: none before the end)."""
        if self.folder is None:
            return None
        due = []
        if log.next_listed < len(self.listed_times):
            due.append(max(self._listed_step(log.next_listed), step + 1))
        if self.dump_steps is not None:
            due.append((step // self.dump_steps + 1) * self.dump_steps)
        elif self.dump_interval is not None:
            due.append(self._next_dump_step(step))
        return min(due) if due else None

    def _listed_step(self, k):
        return self.step_of(self.listed_times[k])

    def _next_dump_step(self, step):
        """The first step after `step` nearest to a multiple of dump_interval."""
        m = int(np.floor(self.time_of(step) / self.dump_interval)) + 1
        while self.step_of(m * self.dump_interval) <= step:
            m += 1
        return self.step_of(m * self.dump_interval)

    def _dump_due(self, step):
        if self.dump_steps is not None:
            return step % self.dump_steps == 0
        if self.dump_interval is not None:  # the multiple of the interval nearest this step's time is here
            return self.step_of(round(self.time_of(step) / self.dump_interval) * self.dump_interval) == step
        return False

    def observe(self, sim, log):
        """Write the frame due at `sim.step`, if one is (a listed time passed, or a dump step)."""
        if self.folder is None:
            return
        listed = False
        while log.next_listed < len(self.listed_times) and sim.step >= self._listed_step(log.next_listed):
            log.next_listed += 1
            listed = True
        if listed or self._dump_due(sim.step):
            self._write(sim, log, snapshot=listed)

    def finish(self, sim, log):
        """The end frame, with its snapshot for the figures (unless the frame at this step has them)."""
        if self.folder is not None:
            self._write(sim, log, snapshot=True)

    def forget_unlogged(self, log):
        """Remove frame files the log does not hold (written after the checkpoint a run resumed from,
        or the end frame of the run it continues): the run writes them again, on its schedule."""
        if self.folder is None or not self.folder.is_dir():
            return
        for path in self.folder.iterdir():
            m = _FRAME_FILE.match(path.name)
            if m is None:
                continue
            k = int(m.group(2))
            frame = log.frames[k] if k < len(log.frames) else None
            if frame is None or (m.group(1) == "snapshot" and not frame.snapshot):
                path.unlink()

    # -- what -----------------------------------------------------------------
    def _write(self, sim, log, *, snapshot):
        last = log.frames[-1] if log.frames else None
        if last is not None and last.step == sim.step:  # one frame per step: add what it lacks
            if snapshot and not last.snapshot:
                self._write_snapshot(sim, len(log.frames) - 1, self._arrays(sim))
                last.snapshot = True
            return
        k = len(log.frames)
        arrays = self._arrays(sim)
        if self.vtk:
            self._write_vtk(sim, k, arrays)
        if self.lammps:
            self._write_lammps(sim, k, arrays)
        if snapshot:
            self._write_snapshot(sim, k, arrays)
        log.frames.append(Frame(int(sim.step), float(sim.time), snapshot, self.vtk, self.lammps))
        if self.vtk:
            for kind in VTK_SERIES:
                write_pvd(self.folder / f"{kind}.pvd",
                          [(f.time_s, f"{kind}_{i:04d}.vtu") for i, f in enumerate(log.frames) if f.vtk])

    def _arrays(self, sim):
        """What every writer of a frame takes from the state: per particle and per contact, SI units."""
        n = sim.radii.shape[0]
        bonds = sim.bonds()
        rows = np.nonzero(sim.pair_hi[:, BONDED])[0]  # the rows of `bonds()`, in its order
        i, j = bonds["i"], bonds["j"]
        separation = sim.positions[j] - sim.positions[i]
        unit = separation / np.linalg.norm(separation, axis=1)[:, None] if i.size else np.zeros((0, 3))
        force = self.contact_forces()
        torque = sim.inertias[:, None] * sim.ang_acc
        force[~sim.active] = 0.0  # a particle out of the domain feels nothing (its last values are stale)
        torque[~sim.active] = 0.0
        wall_rows = sim.wall_hi[:, BONDED].reshape(-1, n) != 0
        return {
            "labels": fragment_labels(n, i, j),
            "coordination": np.bincount(i, minlength=n) + np.bincount(j, minlength=n),
            "force": force, "torque": torque, "bonds": bonds,
            # the force on the contact's first particle i: P pushes i away from j along the centre line
            "bond_normal": -bonds["normal_force"][:, None] * unit,
            "bond_tangential": sim.pair_hf[rows, FT_X:FT_Z + 1].copy(),
            "bond_sliding": sim.pair_hi[rows, SLIDING] != 0,
            "wall_contacts": int(np.count_nonzero(wall_rows.any(axis=0))),
        }

    def _write_vtk(self, sim, k, a):
        bonds = a["bonds"]
        write_particles_vtu(self.folder / f"particles_{k:04d}.vtu", sim.positions, sim.radii, point_data={
            "velocity_m_s": sim.velocities, "angular_velocity_rad_s": sim.angular_velocities,
            "contact_force_n": np.linalg.norm(a["force"], axis=1), "contact_force_vector_n": a["force"],
            "torque_n_m": a["torque"], "fragment_id": a["labels"], "coordination": a["coordination"],
            "active": sim.active})
        write_bonds_vtu(self.folder / f"bonds_{k:04d}.vtu", sim.positions, bonds["i"], bonds["j"], cell_data={
            "normal_force_n": bonds["normal_force"], "tensile": bonds["normal_force"] < 0,
            "overlap_m": bonds["overlap"], "normal_force_vector_n": a["bond_normal"],
            "tangential_force_n": a["bond_tangential"], "sliding": a["bond_sliding"]})
        active = sim.active if sim.active.any() else np.ones_like(sim.active)
        corners = wall_rectangle(self.wall, sim.positions[active], sim.radii[active], 2.0 * float(sim.radii.max()))
        write_quads_vtu(self.folder / f"wall_{k:04d}.vtu", corners[None], cell_data={
            "force_n": sim.wall_force()[None], "contacts": np.array([a["wall_contacts"]])})

    def _write_lammps(self, sim, k, a):
        x, v, w, f, t = sim.positions, sim.velocities, sim.angular_velocities, a["force"], a["torque"]
        r = sim.radii
        n = r.shape[0]
        columns = {"id": np.arange(1, n + 1), "type": np.ones(n, dtype=np.int64),
                   "x": x[:, 0], "y": x[:, 1], "z": x[:, 2], "vx": v[:, 0], "vy": v[:, 1], "vz": v[:, 2],
                   "radius": r, "omegax": w[:, 0], "omegay": w[:, 1], "omegaz": w[:, 2],
                   "fx": f[:, 0], "fy": f[:, 1], "fz": f[:, 2], "tqx": t[:, 0], "tqy": t[:, 1], "tqz": t[:, 2],
                   "fragment": a["labels"], "coordination": a["coordination"], "active": sim.active}
        # the box: the particles' spheres, shrink-wrapped as LAMMPS's boundary "s" does
        write_lammps_dump(self.folder / f"particles_{k:04d}.lammpstrj", step=sim.step, time_s=sim.time,
                          box_lo=(x - r[:, None]).min(axis=0), box_hi=(x + r[:, None]).max(axis=0),
                          columns=columns)

    def _write_snapshot(self, sim, k, a):
        bonds = a["bonds"]
        write_state(self.folder / f"snapshot_{k:04d}.h5", "snapshot", {
            "positions": sim.positions, "radii": sim.radii, "velocities": sim.velocities,
            "angular_velocities": sim.angular_velocities, "contact_force": np.linalg.norm(a["force"], axis=1),
            "torque": a["torque"], "fragment_id": a["labels"], "bond_i": bonds["i"], "bond_j": bonds["j"],
            "bond_normal_force": bonds["normal_force"], "bond_tangential_force": a["bond_tangential"],
            "active": sim.active,
        }, attrs={"time_s": sim.time, "time_after_contact_s": sim.time - self.contact_time, "step": int(sim.step)},
            units={"contact_force": "N", "torque": "N m", "fragment_id": "1", "bond_i": "1", "bond_j": "1",
                   "bond_normal_force": "N", "bond_tangential_force": "N", "active": "1"})


__all__ = ["Frame", "FrameLog", "FrameWriter", "VTK_SERIES", "dump_step_interval", "in_plane_axes",
           "wall_rectangle"]
