"""Helpers shared by tests (importable: tests/ is on pytest's pythonpath)."""

import subprocess
import sys
import time

import numpy as np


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
