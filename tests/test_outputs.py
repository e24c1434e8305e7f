"""The frames of an impact run (docs/outputs.md): dumps every N steps or every dt, what the VTK and
LAMMPS files hold, read back with meshio and OVITO, unique .pvd times, no effect on results, and
no frame missing or written twice after a resume (issue 19, item 4).

Impacts use the golden 60-primary agglomerate (tests/data/golden), a few microseconds long.
"""

import pickle
import re

import meshio
import numpy as np
import pytest
from click.testing import CliRunner

import agglodem
from agglodem.cli.main import main
from agglodem.errors import InputError
from agglodem.io.checkpoint import load_checkpoint
from agglodem.io.hdf5_state import read_state
from agglodem.setups.frames import FrameLog, FrameWriter, in_plane_axes, wall_rectangle
from agglodem.setups.impact import ImpactRun, ImpactSettings
from agglodem.physics.walls import PlaneWall
from golden_cases import agglomerate_path

AGGLOMERATE = agglomerate_path(0.02)
V = 1.0
END = 3e-6  # [s] from release; the wall is reached at 0.1 us, dt = 1.1 ns: 2727 steps
EVERY = 200
SKIP = {"wall_time_s", "particle_steps_per_s"}


def _run(out, **settings):
    settings = {"end_time": END, "threads": 1, "snapshot_times": (0.0, 1e-6), **settings}
    run = ImpactRun(agglodem.load_agglomerate(AGGLOMERATE), ImpactSettings(velocity=V, **settings), out)
    run.prepare_output()
    return run, run.run()


def _pvd_times(path):
    return [float(t) for t in re.findall(r'timestep="([^"]+)"', path.read_text())]


def _frame_files(folder):
    return sorted(p.name for p in folder.iterdir() if not p.name.startswith("."))


@pytest.fixture(scope="module")
def dumped(tmp_path_factory):
    """A run with a dump every EVERY steps in both formats, one listed time on a dump step."""
    out = tmp_path_factory.mktemp("dumped") / "run"
    probe = ImpactRun(agglodem.load_agglomerate(AGGLOMERATE), ImpactSettings(velocity=V, end_time=END))
    on_dump = 5 * EVERY * probe.dt - probe.contact_time  # after contact, at step 5 EVERY exactly
    run, result = _run(out, dump_every_steps=EVERY, dump_format="both", snapshot_times=(0.0, on_dump, 2e-6))
    return run, result, out / "snapshots"


# --- when frames are written ------------------------------------------------------------------


def test_frames_are_the_dump_steps_the_listed_times_and_the_end_each_once(dumped):
    run, result, snaps = dumped
    listed = {int(round((run.contact_time + t) / run.dt)) for t in run.settings.snapshot_times}
    end = result.summary["steps"]
    expected = sorted(set(range(0, end + 1, EVERY)) | listed | {end})
    frames = run.state.frames.frames
    assert [f.step for f in frames] == expected
    assert 5 * EVERY in listed  # a listed time on a dump step is one frame, with its snapshot
    assert [f.step for f in frames if f.snapshot] == sorted(listed | {end})
    for kind in ("particles", "bonds", "wall"):
        times = _pvd_times(snaps / f"{kind}.pvd")
        assert times == [f.time_s for f in frames] and len(set(times)) == len(times), kind
        assert np.all(np.diff(times) > 0)
    n = len(frames)
    names = set(_frame_files(snaps))
    for k in range(n):
        for name in (f"particles_{k:04d}.vtu", f"bonds_{k:04d}.vtu", f"wall_{k:04d}.vtu",
                     f"particles_{k:04d}.lammpstrj"):
            assert name in names
    h5 = sorted(int(m.group(1)) for m in map(re.compile(r"snapshot_(\d+)\.h5").fullmatch, names) if m)
    assert h5 == [k for k, f in enumerate(frames) if f.snapshot]


def test_a_dump_interval_is_rounded_to_whole_steps_from_the_release(tmp_path):
    run, result = _run(tmp_path / "run", dump_interval=251.4 * 1.1e-9, dump_format="lammps", snapshot_times=())
    steps = [f.step for f in run.state.frames.frames]
    assert steps[:3] == [0, 251, 502]
    assert steps[-1] == result.summary["steps"]
    assert not any((tmp_path / "run" / "snapshots").glob("*.vtu"))  # lammps only
    assert not (tmp_path / "run" / "snapshots" / "particles.pvd").exists()


def test_dumps_every_steps_and_every_interval_together_are_refused():
    with pytest.raises(InputError, match="give one of them"):
        ImpactSettings(velocity=1.0, dump_every_steps=10, dump_interval=1e-8)
    with pytest.raises(InputError, match="dump_format must be one of"):
        ImpactSettings(velocity=1.0, dump_format="xyz")


def test_frames_change_no_result(dumped, tmp_path):
    run, result, _ = dumped
    plain, plain_result = _run(tmp_path / "plain", snapshot_times=run.settings.snapshot_times)
    assert len(plain.state.frames.frames) == 4  # the listed times and the end only
    a, _ = run.sim.checkpoint_state()
    b, _ = plain.sim.checkpoint_state()
    for key in a:
        assert np.array_equal(a[key], b[key], equal_nan=True), key
    for key in result.timeseries:
        assert np.array_equal(result.timeseries[key], plain_result.timeseries[key]), key
    assert result.fragments.equals(plain_result.fragments)
    assert ({k: v for k, v in result.summary.items() if k not in SKIP}
            == {k: v for k, v in plain_result.summary.items() if k not in SKIP})


# --- what a frame holds, read with the readers users use --------------------------------------


def test_the_last_vtk_frame_holds_the_end_state_read_back_with_meshio(dumped):
    run, _, snaps = dumped
    sim = run.sim
    k = len(run.state.frames.frames) - 1
    particles = meshio.read(snaps / f"particles_{k:04d}.vtu")
    data = particles.point_data
    assert np.array_equal(particles.points, sim.positions)
    assert np.array_equal(data["radius_m"], sim.radii)
    assert np.array_equal(data["velocity_m_s"], sim.velocities)
    assert np.array_equal(data["angular_velocity_rad_s"], sim.angular_velocities)
    assert np.any(sim.angular_velocities != 0)
    force = run.contact_forces()
    assert np.array_equal(data["contact_force_vector_n"], force)
    assert np.array_equal(data["contact_force_n"], np.linalg.norm(force, axis=1))
    assert np.array_equal(data["torque_n_m"], sim.inertias[:, None] * sim.ang_acc)
    assert np.any(data["torque_n_m"] != 0)
    for key in ("fragment_id", "coordination", "active"):
        assert data[key].shape == (60,)

    bonds = sim.bonds()
    lines = meshio.read(snaps / f"bonds_{k:04d}.vtu")
    assert np.array_equal(lines.cells[0].data, np.column_stack([bonds["i"], bonds["j"]]))
    cell = {name: values[0] for name, values in lines.cell_data.items()}
    assert np.array_equal(cell["normal_force_n"], bonds["normal_force"])
    # the vector: |P| along the centre line, pushing i away from j where P > 0
    unit = sim.positions[bonds["j"]] - sim.positions[bonds["i"]]
    unit /= np.linalg.norm(unit, axis=1)[:, None]
    np.testing.assert_allclose(cell["normal_force_vector_n"], -bonds["normal_force"][:, None] * unit, rtol=0,
                               atol=1e-15 * np.abs(bonds["normal_force"]).max())
    tangential = cell["tangential_force_n"]
    assert tangential.shape == (bonds["i"].size, 3) and np.any(tangential != 0)
    # tangential: in the contact plane (to the rounding of the last step's rotation of the spring)
    along = np.abs(np.sum(tangential * unit, axis=1))
    assert np.all(along <= 1e-6 * np.linalg.norm(tangential, axis=1) + 1e-30)
    assert set(np.unique(cell["sliding"])) <= {0, 1}

    wall = meshio.read(snaps / f"wall_{k:04d}.vtu")
    assert wall.cells[0].type == "quad" and wall.cells[0].data.shape == (1, 4)
    corners = wall.points[wall.cells[0].data[0]]
    assert np.all(corners[:, 2] == 0.0)  # the plane z = 0
    x, r = sim.positions[sim.active], sim.radii[sim.active]
    assert corners[:, 0].min() < (x[:, 0] - r).min() and corners[:, 0].max() > (x[:, 0] + r).max()
    assert corners[:, 1].min() < (x[:, 1] - r).min() and corners[:, 1].max() > (x[:, 1] + r).max()
    assert np.array_equal(wall.cell_data["force_n"][0][0], sim.wall_force())
    assert wall.cell_data["contacts"][0][0] == np.count_nonzero(sim.wall_contacts()) > 0

    arrays, attrs, _ = read_state(snaps / f"snapshot_{k:04d}.h5", "snapshot")
    assert np.array_equal(arrays["angular_velocities"], sim.angular_velocities)
    assert np.array_equal(arrays["bond_tangential_force"], tangential)
    assert attrs["step"] == sim.step


def _read_lammps_dump(path):
    """A LAMMPS text dump read by its specification, independently of agglodem's writer."""
    lines = path.read_text().splitlines()
    items = {}
    at = 0
    while at < len(lines):
        assert lines[at].startswith("ITEM: "), lines[at]
        name = lines[at][6:]
        if name.startswith("BOX BOUNDS"):
            items["BOX BOUNDS"] = (name.split()[2:], np.array([[float(v) for v in lines[at + d].split()]
                                                             for d in (1, 2, 3)]))
            at += 4
        elif name.startswith("ATOMS"):
            n = int(items["NUMBER OF ATOMS"])
            items["ATOMS"] = (name.split()[1:], [line.split() for line in lines[at + 1:at + 1 + n]])
            at += 1 + n
        else:
            items[name] = lines[at + 1]
            at += 2
    return items


def test_the_lammps_dump_follows_the_lammps_format_and_holds_the_vtk_frame(dumped):
    run, _, snaps = dumped
    sim = run.sim
    k = len(run.state.frames.frames) - 1
    path = snaps / f"particles_{k:04d}.lammpstrj"
    assert path.read_text().splitlines()[0:5:2] == ["ITEM: TIME", "ITEM: TIMESTEP", "ITEM: NUMBER OF ATOMS"]
    items = _read_lammps_dump(path)
    assert int(items["TIMESTEP"]) == sim.step and float(items["TIME"]) == sim.time
    assert int(items["NUMBER OF ATOMS"]) == 60
    flags, box = items["BOX BOUNDS"]
    assert flags == ["ss", "ss", "ss"]
    names, rows = items["ATOMS"]
    assert names[:9] == ["id", "type", "x", "y", "z", "vx", "vy", "vz", "radius"]
    table = {name: [row[c] for row in rows] for c, name in enumerate(names)}
    assert [int(v) for v in table["id"]] == list(range(1, 61))
    x = np.array([[float(v) for v in table[c]] for c in ("x", "y", "z")]).T
    np.testing.assert_allclose(x, sim.positions, rtol=1e-8)
    spheres_lo, spheres_hi = (sim.positions - sim.radii[:, None]).min(0), (sim.positions + sim.radii[:, None]).max(0)
    np.testing.assert_allclose(box, np.column_stack([spheres_lo, spheres_hi]), rtol=0, atol=0)
    w = np.array([[float(v) for v in table[c]] for c in ("omegax", "omegay", "omegaz")]).T
    np.testing.assert_allclose(w, sim.angular_velocities, rtol=1e-8)
    tq = np.array([[float(v) for v in table[c]] for c in ("tqx", "tqy", "tqz")]).T
    np.testing.assert_allclose(tq, sim.inertias[:, None] * sim.ang_acc, rtol=1e-8)
    assert [int(v) for v in table["active"]] == sim.active.astype(int).tolist()


def test_ovito_opens_the_lammps_dumps_as_one_trajectory(dumped):
    pytest.importorskip("ovito", reason="OVITO's Python module (pip install ovito, the [ovito] extra)")
    from ovito.io import import_file

    run, _, snaps = dumped
    frames = run.state.frames.frames
    pipeline = import_file(str(snaps / "particles_*.lammpstrj"))
    assert pipeline.source.num_frames == len(frames)
    last = pipeline.compute(len(frames) - 1)
    sim = run.sim
    assert last.attributes["Timestep"] == sim.step and last.attributes["Time"] == pytest.approx(sim.time)
    p = last.particles
    order = np.argsort(p["Particle Identifier"][...])
    np.testing.assert_allclose(p["Position"][...][order], sim.positions, rtol=1e-8)
    # OVITO keeps radius and some other properties in single precision
    np.testing.assert_allclose(p["Radius"][...][order], sim.radii, rtol=1e-6)
    np.testing.assert_allclose(p["Angular Velocity"][...][order], sim.angular_velocities, rtol=1e-6)
    np.testing.assert_allclose(p["Torque"][...][order], sim.inertias[:, None] * sim.ang_acc, rtol=1e-6)
    np.testing.assert_allclose(p["Force"][...][order], run.contact_forces(), rtol=1e-6)
    assert "fragment" in p.keys() and not any(last.cell.pbc)


# --- resume: no frame missing, none twice ------------------------------------------------------


class Killed(Exception):
    """The process died: no `finally` of the run writes anything more."""


def test_a_run_killed_after_frames_past_its_checkpoint_resumes_to_the_same_frames(dumped, tmp_path, monkeypatch):
    ref_run, _, ref = dumped
    settings = dict(dump_every_steps=EVERY, dump_format="both", snapshot_times=ref_run.settings.snapshot_times,
                    end_time=END, threads=1, checkpoint_interval=0.0)
    real = ImpactRun.write_checkpoint

    def dies_at_step_1500(self, path=None):
        # checkpoints until step 700, none after (as if the interval had not come round), killed at 1500
        if path is None and self.sim.step >= 1500:
            raise Killed
        if path is None and self.sim.step > 700:
            return
        real(self, path)

    out = tmp_path / "run"
    monkeypatch.setattr(ImpactRun, "write_checkpoint", dies_at_step_1500)
    with pytest.raises(Killed):
        agglodem.impact(AGGLOMERATE, V, output=out, **settings)
    monkeypatch.undo()
    arrays, _, _ = load_checkpoint(out / "checkpoint.h5")
    logged = len(pickle.loads(arrays["run_state"].tobytes()).frames.frames)
    on_disk = len(list((out / "snapshots").glob("particles_*.vtu")))
    assert on_disk > logged  # frames were written after the checkpoint: the resume must not repeat them
    agglodem.impact(AGGLOMERATE, V, output=out, resume=True, **settings)
    _assert_same_frames(ref, out / "snapshots")


def _assert_same_frames(a, b):
    assert _frame_files(a) == _frame_files(b)
    for name in _frame_files(a):
        if name.endswith(".h5"):
            x, xa, _ = read_state(a / name, "snapshot")
            y, ya, _ = read_state(b / name, "snapshot")
            assert all(xa[key] == ya[key] for key in ("time_s", "time_after_contact_s", "step")), name
            assert x.keys() == y.keys() and all(np.array_equal(x[key], y[key]) for key in x), name
        else:
            assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_a_finished_run_continued_to_a_later_end_has_the_frames_of_a_run_made_that_long(dumped, tmp_path):
    _, _, ref = dumped
    ref_run = dumped[0]
    settings = dict(dump_every_steps=EVERY, dump_format="both", snapshot_times=ref_run.settings.snapshot_times,
                    threads=1)
    out = tmp_path / "run"
    agglodem.impact(AGGLOMERATE, V, output=out, end_time=END - 1.05e-6, **settings)  # ends between dumps
    agglodem.impact(AGGLOMERATE, V, output=out, end_time=END, resume=True, **settings)
    _assert_same_frames(ref, out / "snapshots")


def test_a_finished_run_continued_with_dumps_keeps_its_frames_and_dumps_from_there(dumped, tmp_path):
    ref_run = dumped[0]
    listed = ref_run.settings.snapshot_times
    out = tmp_path / "run"
    first = agglodem.impact(AGGLOMERATE, V, output=out, end_time=END - 1.05e-6, snapshot_times=listed, threads=1)
    end = first.summary["steps"]
    run = ImpactRun(agglodem.load_agglomerate(AGGLOMERATE),
                    ImpactSettings(velocity=V, end_time=END, snapshot_times=listed, dump_every_steps=EVERY,
                                   threads=1), out)
    assert run.extend().summary["steps"] == ref_run.sim.step
    steps = [f.step for f in run.state.frames.frames]
    before = [f.step for f in ref_run.state.frames.frames if f.snapshot and f.step < end]
    after = [f.step for f in ref_run.state.frames.frames if f.step > end]
    assert steps == before + after  # the listed frames before, every frame of the dumped run after
    assert run.config["impact"]["dump_every_steps"] == EVERY  # config.json says what the frames after follow


# --- the command line and the config file ------------------------------------------------------


def test_the_cli_writes_dumps_and_a_config_file_reruns_them(tmp_path):
    args = ["impact", str(AGGLOMERATE), "--velocity", "1", "--end-time", "1e-6", "--no-figures", "--threads", "1",
            "--snapshot-times", "0", "--dump-every-steps", "300", "--dump-format", "lammps"]
    result = CliRunner().invoke(main, [*args, "--output", str(tmp_path / "a")])
    assert result.exit_code == 0, result.output
    dumps = sorted(p.name for p in (tmp_path / "a" / "snapshots").glob("*.lammpstrj"))
    assert dumps == [f"particles_{k:04d}.lammpstrj" for k in range(6)]  # 0, 91 (contact), 300, 600, 900, 909 (end)
    toml = (tmp_path / "a" / "run.toml").read_text()
    assert "dump_every_steps = 300" in toml and 'dump_format = "lammps"' in toml
    again = CliRunner().invoke(main, ["impact", str(AGGLOMERATE), "--config", str(tmp_path / "a" / "run.toml"),
                                      "--no-figures", "--output", str(tmp_path / "b")])
    assert again.exit_code == 0, again.output
    _assert_same_frames(tmp_path / "a" / "snapshots", tmp_path / "b" / "snapshots")


def test_both_dump_flags_are_one_clean_error(tmp_path):
    result = CliRunner().invoke(main, ["impact", str(AGGLOMERATE), "--velocity", "1", "--dump-every-steps", "10",
                                       "--dump-interval", "1e-8", "--output", str(tmp_path / "a")])
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert "--dump-every-steps" in result.output and "--dump-interval" in result.output
    assert not (tmp_path / "a").exists()


# --- the pieces, without a run -----------------------------------------------------------------


class _Sim:
    def __init__(self, step):
        self.step = step


def test_the_schedule_stops_at_each_due_step_once():
    # a clock of one second a step: times are steps
    clock = dict(step_of=lambda t: int(round(t)), time_of=float)
    writer = FrameWriter("unused", listed_times=[7, 7, 30], dump_steps=10, dump_format="vtk", wall=PlaneWall(),
                         contact_time=0.0, contact_forces=None, **clock)
    log, step, stops = FrameLog(), 0, []
    while step < 45:
        step = writer.next_step(step, log)
        stops.append(step)
        # what observe does, without writing
        while log.next_listed < len(writer.listed_times) and step >= writer.listed_times[log.next_listed]:
            log.next_listed += 1
    assert stops == [7, 10, 20, 30, 40, 50]
    assert FrameWriter(None, listed_times=[7], dump_steps=10, dump_format="vtk", wall=PlaneWall(), contact_time=0.0,
                       contact_forces=None, **clock).next_step(0, FrameLog()) is None  # no folder, no stops
    # every 2.5 s of simulated time instead: the steps nearest 2.5, 5, 7.5, ... (7 and 30 listed)
    writer = FrameWriter("unused", listed_times=[7, 30], dump_steps=None, dump_interval=2.5, dump_format="vtk",
                         wall=PlaneWall(), contact_time=0.0, contact_forces=None, **clock)
    log, step, stops = FrameLog(), 0, []
    while step < 12:
        step = writer.next_step(step, log)
        stops.append((step, writer._dump_due(step)))
        while log.next_listed < len(writer.listed_times) and step >= writer.listed_times[log.next_listed]:
            log.next_listed += 1
    assert stops == [(2, True), (5, True), (7, False), (8, True), (10, True), (12, True)]


def test_a_log_from_before_frames_had_one_takes_the_snapshots_as_its_frames():
    log = FrameLog.from_snapshots([(1.1e-7, 0), (2.2e-7, 1)], 2, 1.1e-9)
    assert [(f.step, f.snapshot, f.vtk, f.lammps) for f in log.frames] == [(100, True, True, False),
                                                                            (200, True, True, False)]
    assert log.next_listed == 2


def test_the_wall_rectangle_lies_in_the_plane_and_covers_the_footprint():
    wall = PlaneWall(point=(1.0, 2.0, 3.0), normal=(1.0, 1.0, 0.0))
    e1, e2 = in_plane_axes(wall.normal)
    np.testing.assert_allclose(np.cross(e1, e2), wall.normal, atol=1e-15)
    rng = np.random.default_rng(2)
    x = rng.normal(size=(20, 3)) + np.array(wall.point)
    r = np.full(20, 0.1)
    corners = wall_rectangle(wall, x, r, 0.05)
    np.testing.assert_allclose((corners - np.array(wall.point)) @ np.array(wall.normal), 0.0, atol=1e-12)
    u = (x - np.array(wall.point)) @ e1
    cu = (corners - np.array(wall.point)) @ e1
    assert cu.min() == pytest.approx((u - r).min() - 0.05) and cu.max() == pytest.approx((u + r).max() + 0.05)
    # counter-clockwise seen from the free side: the quad's normal is the wall's
    normal = np.cross(corners[1] - corners[0], corners[2] - corners[1])
    assert normal @ np.array(wall.normal) > 0
