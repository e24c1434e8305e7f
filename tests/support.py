"""Helpers shared by tests (importable: tests/ is on pytest's pythonpath)."""

import subprocess
import sys
import time

import numpy as np

#: A study file's [agglomerate.preparation] with short stages, for studies of small agglomerates in
#: tests (plumbing, not the preparation's targets).
FAST_PREPARATION_TOML = """\
[agglomerate.preparation]
packing_min_time_s = 20e-6
packing_max_time_s = 60e-6
ramp_time_s = 10e-6
ramp_updates = 20
relax_min_time_s = 0.0
relax_max_time_s = 10e-6
quiet_time_s = 2e-6
check_interval_s = 2e-6
"""


def touching_chain(n, radius=2.5e-6, squeeze=1e-9):
    """n spheres on the x axis, each pair overlapping by `squeeze` [m]."""
    x = np.zeros((n, 3))
    x[:, 0] = np.arange(n) * (2 * radius - squeeze)
    return x, np.full(n, radius)


def impact_killed_after_a_checkpoint(agglomerate, args, out, *, linger_s=0.0, timeout_s=300):
    """Start `agglodem impact AGGLOMERATE *args --checkpoint-interval 0 --output OUT`, kill it once its
    first checkpoint is written (and `linger_s` later, for a checkpoint mid-run); True if it was killed
    unfinished with a checkpoint on disk."""
    proc = subprocess.Popen([sys.executable, "-m", "agglodem.cli.main", "impact", str(agglomerate), *map(str, args),
                             "--checkpoint-interval", "0", "--output", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + timeout_s
    while not (out / "checkpoint.h5").exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(linger_s)
    proc.kill()
    proc.wait()
    return (out / "checkpoint.h5").exists() and not (out / "summary.json").exists()


#: Summary entries that are not results: they differ between two runs of the same impact.
NOT_RESULTS = {"wall_time_s", "particle_steps_per_s"}


def assert_same_run(a, b):
    """Two `ImpactResult`s are the same run: time series, fragments and summary, bit for bit."""
    for key in a.timeseries:
        assert np.array_equal(a.timeseries[key], b.timeseries[key]), key
    assert a.fragments.equals(b.fragments)
    assert {k: v for k, v in a.summary.items() if k not in NOT_RESULTS} == {
        k: v for k, v in b.summary.items() if k not in NOT_RESULTS}


def one_sphere(material=None, radius=2.5e-6, surface_energy=0.0):
    """A one-primary 'agglomerate' (no bonds): the sphere of two-body theory, through the impact and
    collision drivers."""
    import agglodem
    from agglodem.physics.contact.history import N_FLOAT, N_INT
    from agglodem.setups.agglomerate import Agglomerate, PreparationSettings

    material = agglodem.Material() if material is None else material
    none_f, none_i = np.zeros((0, N_FLOAT)), np.zeros((0, N_INT), dtype=np.int64)
    return Agglomerate(
        positions=np.zeros((1, 3)), radii=np.array([radius]), velocities=np.zeros((1, 3)),
        angular_velocities=np.zeros((1, 3)),
        contacts={"pair_i": np.zeros(0, np.int64), "pair_j": np.zeros(0, np.int64), "history_f": none_f,
                  "history_i": none_i, "wall_history_f": np.zeros((1, N_FLOAT)),
                  "wall_history_i": np.zeros((1, N_INT), dtype=np.int64)},
        surface_energy=surface_energy, material=material, model=agglodem.ContactModel.named("thornton-yin"),
        seed=0, settings=PreparationSettings(), packing={})
