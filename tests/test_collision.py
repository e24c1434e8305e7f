"""Agglomerate-agglomerate collisions (docs/collisions.md): conservation, the set-up, outcomes,
the command line and bad input."""

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

import agglodem
from agglodem.cli.main import main
from agglodem.errors import InputError
from agglodem.setups.collision import (CollisionSettings, CollisionTracker, collide, internal_kinetic_energy,
                                       momenta, place_for_collision)

EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def pair():
    """Two 60-primary agglomerates of gamma = 0.02 J/m^2 from different insertions."""
    return (agglodem.build_agglomerate(60, surface_energy=0.02, seed=1, threads=1),
            agglodem.build_agglomerate(60, surface_energy=0.02, seed=2, threads=1))


@pytest.fixture(scope="module")
def fast_head_on(pair):
    """A head-on collision at 5 m/s, gravity off: bonds break, fragments fly apart."""
    return collide(*pair, 5.0, gravity=False, max_time=100e-6, threads=1)


def test_momentum_and_angular_momentum_are_conserved_to_rounding(fast_head_on):
    """No wall, no gravity: pair forces are equal and opposite and act at one contact point (the
    lever arms R_i - alpha/2 add up to the centres' distance), so P and L change by rounding only:
    at most one machine epsilon per step of their scales sum m|v| and sum |x x m v| + I|w|
    (the bound of the verification's conservation case)."""
    s = fast_head_on.summary
    assert s["steps"] > 1000
    assert s["momentum_change_relative"] <= s["steps"] * EPS
    assert s["angular_momentum_change_relative"] <= s["steps"] * EPS
    assert s["n_fragments"] > 2  # a collision that breaks bonds, so the test exercises them


def test_the_collision_frame_has_no_momentum_and_b_is_one_gap_beyond_a(pair):
    a, b = pair
    settings = CollisionSettings(velocity=2.0, impact_parameter=10e-6, rotation_seed=3, rotation_seed_b=4)
    x, r, v, contacts, parent = place_for_collision(a, b, settings)
    m = r**3
    np.testing.assert_allclose((m[:, None] * v).sum(axis=0), 0.0, atol=1e-16 * m.sum())
    assert v[parent == 0, 0][0] - v[parent == 1, 0][0] == pytest.approx(2.0, rel=1e-15)
    gap = (x[parent == 1, 0] - r[parent == 1]).min() - (x[parent == 0, 0] + r[parent == 0]).max()
    assert gap == pytest.approx(settings.gap, rel=1e-6)
    centre_b = (m[parent == 1, None] * x[parent == 1]).sum(axis=0) / m[parent == 1].sum()
    assert centre_b[1] == pytest.approx(10e-6, rel=1e-9) and abs(centre_b[2]) < 1e-18
    # each agglomerate keeps its bonds, renumbered for B
    assert contacts["pair_i"].size == a.contacts["pair_i"].size + b.contacts["pair_i"].size
    assert (contacts["pair_i"][a.contacts["pair_i"].size:] >= a.n_particles).all()


def test_a_slow_head_on_collision_sticks_and_a_wide_miss_misses(pair):
    slow = collide(*pair, 0.2, threads=1).summary
    assert slow["outcome"] == "stick" and slow["coalesced"] and slow["n_fragments"] == 1
    assert slow["settled"] and slow["bonds_between"] > 0
    d = max(agglodem.setups.impact.agglomerate_diameter(a.positions, a.radii) for a in pair)
    wide = collide(*pair, 0.5, impact_parameter=2 * d, threads=1).summary
    assert wide["outcome"] == "miss" and wide["first_contact_time_s"] is None and wide["settled"]


def test_gravity_does_not_change_the_relative_motion(pair):
    """A uniform field accelerates both bodies alike: the outcome and the bonds are the same; the
    states differ by rounding only (x carries g t^2/2 in each step's sums)."""
    with_g = collide(*pair, 0.2, end_time=30e-6, threads=1)
    without = collide(*pair, 0.2, end_time=30e-6, gravity=False, threads=1)
    assert with_g.summary["bonds_between"] == without.summary["bonds_between"]
    rel = with_g.simulation.positions - with_g.simulation.positions.mean(axis=0)
    rel0 = without.simulation.positions - without.simulation.positions.mean(axis=0)
    np.testing.assert_allclose(rel, rel0, rtol=0, atol=1e-12)


def test_the_outcome_rules():
    """Per parent, the share of its primaries outside its main fragment decides (docs/collisions.md)."""
    parent = np.array([0, 0, 0, 1, 1, 1])
    t = CollisionTracker(parent, 1.0, 0.0)
    x = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [10, 0, 0], [11, 0, 0], [12, 0, 0]], float) * 1e-6
    v = np.zeros((6, 3))
    v[3:, 0] = 1.0
    r, m = np.full(6, 0.5e-6), np.ones(6)

    def outcome(bi, bj, seen_contact):
        t._first_contact_time = 0.0 if seen_contact else None
        t.update(1.0 + len(bi) * 1e-3 + seen_contact, x, v, r, m, np.array(bi), np.array(bj))
        t._first_contact_time = 0.0 if seen_contact else None
        return t.outcome()

    assert outcome([0, 1, 3, 4], [1, 2, 4, 5], False) == "miss"
    assert outcome([0, 1, 3, 4], [1, 2, 4, 5], True) == "bounce"
    assert outcome([0, 1, 2, 3, 4], [1, 2, 3, 4, 5], True) == "stick"
    assert outcome([0, 3], [1, 4], True) == "fragment"  # each parent keeps 2 of 3
    assert outcome([], [], True) == "fragment"  # 2/3 lost each: not above 0.9
    big = CollisionTracker(np.repeat([0, 1], 20), 1.0, 0.0)
    xs = np.arange(40)[:, None] * np.array([[3e-6, 0, 0]])
    big.update(1.0, xs, np.zeros((40, 3)), np.full(40, 0.5e-6), np.ones(40), np.zeros(0, int), np.zeros(0, int))
    assert big.outcome() == "shatter"  # every primary alone: 19/20 lost each, above 0.9


def test_a_rigid_body_has_no_internal_kinetic_energy():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(12, 3)) * 1e-5
    r = rng.uniform(1e-6, 3e-6, 12)
    m = r**3
    omega = np.array([1e3, -2e3, 5e2])
    v = np.array([0.3, 0.1, -0.2]) + np.cross(omega, x)  # a rigid translation and rotation
    w = np.tile(omega, (12, 1))
    labels = np.zeros(12, dtype=np.int64)
    ke = 0.5 * (m @ (v * v).sum(axis=1)) + 0.5 * ((0.4 * m * r * r) @ (w * w).sum(axis=1))
    assert internal_kinetic_energy(labels, x, v, w, r, m) <= 1e-12 * ke
    v[0] += 1.0  # one primary moving relative to the rest
    assert internal_kinetic_energy(labels, x, v, w, r, m) > 0.1 * 0.5 * m[0]


def test_the_command_writes_a_run_folder(pair, tmp_path):
    paths = []
    for k, agg in enumerate(pair):
        paths.append(tmp_path / f"a{k}.h5")
        agg.save(paths[-1])
    out = tmp_path / "run"
    result = CliRunner().invoke(main, ["collide", str(paths[0]), str(paths[1]), "-V", "0.5", "--impact-parameter",
                                       "5e-6", "--end-time", "20e-6", "--output", str(out), "--threads", "1"])
    assert result.exit_code == 0, result.output
    assert "collide V=0.5 m/s" in result.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["impact_parameter_m"] == 5e-6 and summary["outcome"] in ("stick", "bounce", "fragment")
    for name in ("config.json", "collision.toml", "timeseries.h5", "fragments.csv", "snapshots/particles_end.vtu"):
        assert (out / name).is_file(), name
    # the folder's collision.toml runs it again, bit for bit
    redo = tmp_path / "redo"
    result = CliRunner().invoke(main, ["collide", str(paths[0]), str(paths[1]), "--config", str(out / "collision.toml"),
                                       "--output", str(redo), "--no-progress"])
    assert result.exit_code == 0, result.output
    assert "collide V=0.5 m/s" not in result.stderr  # the first run showed its bar
    skip = {"wall_time_s", "particle_steps_per_s"}
    again_summary = json.loads((redo / "summary.json").read_text())
    assert {k: v for k, v in again_summary.items() if k not in skip} == {k: v for k, v in summary.items()
                                                                         if k not in skip}
    bad = tmp_path / "bad.toml"
    bad.write_text("[collision]\nangle_deg = 30\n")
    refused = CliRunner().invoke(main, ["collide", str(paths[0]), str(paths[1]), "--config", str(bad)])
    assert refused.exit_code == 2 and "unknown key angle_deg in [collision]" in refused.output
    again = CliRunner().invoke(main, ["collide", str(paths[0]), str(paths[1]), "-V", "0.5", "--output", str(out)])
    assert again.exit_code == 2 and "already holds a finished collision" in again.output


def test_bad_collision_input_is_refused(pair):
    a, b = pair
    with pytest.raises(InputError, match=r"impact_parameter must be >= 0"):
        collide(a, b, 1.0, impact_parameter=-1e-6)
    with pytest.raises(InputError, match=r"velocity must be positive"):
        collide(a, b, 0.0)
    # B is placed one gap beyond A's farthest surface: a gap of 0 or less would start them overlapping
    for gap in (0.0, -1e-6):
        with pytest.raises(InputError, match=r"gap must be positive"):
            collide(a, b, 1.0, gap=gap)
    other = agglodem.build_agglomerate(20, surface_energy=1e-3, seed=3, threads=1)
    with pytest.raises(InputError, match="one material"):
        collide(a, other, 1.0)


def test_a_killed_collision_resumes_bit_for_bit(pair, tmp_path):
    import subprocess
    import sys
    import time

    paths = []
    for k, agg in enumerate(pair):
        paths.append(tmp_path / f"a{k}.h5")
        agg.save(paths[-1])
    args = [str(paths[0]), str(paths[1]), "-V", "1", "--end-time", "150e-6", "--threads", "1"]
    whole = tmp_path / "whole"
    assert CliRunner().invoke(main, ["collide", *args, "--output", str(whole)]).exit_code == 0
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "agglodem.cli.main", "collide", *args, "--checkpoint-interval",
                             "0", "--output", str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 300
    while not (out / "checkpoint.h5").exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)  # a checkpoint mid-run (the whole run takes several seconds)
    proc.kill()
    proc.wait()
    assert (out / "checkpoint.h5").exists() and not (out / "summary.json").exists()
    refused = CliRunner().invoke(main, ["collide", *args, "--output", str(out)])
    assert refused.exit_code == 2 and "--resume" in refused.output
    other = CliRunner().invoke(main, ["collide", *args[:-4], "--end-time", "160e-6", "--threads", "1", "--output",
                                      str(out), "--resume"])
    assert other.exit_code == 2 and "end_time" in other.output
    resumed = CliRunner().invoke(main, ["collide", *args, "--output", str(out), "--resume"])
    assert resumed.exit_code == 0, resumed.output
    a, b = (json.loads((d / "summary.json").read_text()) for d in (whole, out))
    skip = {"wall_time_s", "particle_steps_per_s"}
    assert {k: v for k, v in a.items() if k not in skip} == {k: v for k, v in b.items() if k not in skip}
    assert not (out / "checkpoint.h5").exists()


def test_a_contact_between_samples_is_seen_from_the_momentum_it_exchanged():
    """No bond between A and B at any sample, but A's momentum changed: they touched (a bounce, not a
    miss); under gravity alone A's momentum changes by M_A g t, which is not a contact."""
    parent = np.array([0, 0, 1, 1])
    x = np.array([[0, 0, 0], [1, 0, 0], [5, 0, 0], [6, 0, 0]], float) * 1e-6
    r, m = np.full(4, 0.5e-6), np.ones(4)
    none = np.zeros(0, np.int64)
    v = np.array([[1.0, 0, 0], [1.0, 0, 0], [-1.0, 0, 0], [-1.0, 0, 0]])
    t = CollisionTracker(parent, 2.0, 0.0, gravity=9.81)
    t.update(0.0, x, v, r, m, np.array([0]), np.array([1]))
    falling = v - np.array([0.0, 0.0, 9.81 * 1e-3])
    t.update(1e-3, x, falling, r, m, np.array([0]), np.array([1]))
    assert t.first_contact_time_s is None
    bounced = -falling
    bounced[:, 2] = falling[:, 2]
    t.update(2e-3, x, bounced - np.array([0.0, 0.0, 9.81 * 1e-3]), r, m, np.array([0]), np.array([1]))
    assert t.first_contact_time_s == 2e-3
    assert t.bonds_between == 0 and none.size == 0


def test_two_spheres_stick_below_the_jkr_sticking_speed_and_bounce_above_it_with_its_restitution():
    """One-primary agglomerates, undamped (e = 1), gamma = 0.02: a pair sticks below
    V_s = 1.0348 (P_c^5/(m*^3 E*^2 R*))^(1/6) = 0.357 m/s and rebounds above it with
    e = sqrt(1 - (V_s/V)^2) (docs/model.md#verification), so the outcome rules and the driver
    are checked against two-body theory. 10 % either side of V_s is far beyond the step's effect
    on V_s (1e-3 at these steps); e to 5e-3 at dt = 1 ns (~150 steps per contact)."""
    from agglodem.verification import _pair_constants
    from agglodem.verification.references import _sticking_velocity_formula
    from support import one_sphere

    material = agglodem.Material(surface_energy=0.02, restitution=1.0)
    sphere = one_sphere(material, surface_energy=0.02)
    r_red, m_red, e_star, _, p_c, _, _ = _pair_constants()
    v_s = _sticking_velocity_formula(p_c, m_red, e_star, r_red)
    assert v_s == pytest.approx(0.357, abs=5e-4)
    # undamped, the stuck pair vibrates for ever, its kinetic energy peaking above one bond's work (the
    # adhesive well adds to it): the run ends at the cap, not settled, and stuck
    stuck = collide(sphere, sphere, 0.9 * v_s, dt=1e-9, gravity=False, max_time=60e-6, threads=1)
    assert stuck.outcome == "stick" and stuck.summary["bonds_between"] == 1
    assert not stuck.summary["settled"] and "cap reached" in stuck.summary["stop_reason"]
    speed = 1.5 * v_s
    bounced = collide(sphere, sphere, speed, dt=1e-9, gravity=False, threads=1)
    assert bounced.outcome == "bounce" and bounced.summary["settled"]
    v = bounced.simulation.velocities[:, 0]
    assert (v[0] - v[1]) / speed == pytest.approx(-math.sqrt(1.0 - (v_s / speed) ** 2), abs=5e-3)
