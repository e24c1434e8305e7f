"""Oblique impacts (docs/oblique.md): a single sphere through `impact(angle=...)` against the
rigid-body gross-sliding limit, the oblique set-up of an agglomerate, and bad input."""

import json
import math

import numpy as np
import pytest

import agglodem
from agglodem.errors import InputError
from agglodem.setups.impact import ImpactSettings
from support import one_sphere

RADIUS = 2.5e-6
#: One sphere's wall contact lasts ~0.26 us at these speeds, less than the default 0.5 us sample
#: interval, which can miss it altogether (analysis/tracker.py): sample at a twentieth of it.
SAMPLE_S = 2e-8


@pytest.fixture(scope="module")
def sliding():
    """One sphere at 1 m/s, 75 deg from the normal: V_t/V_n = 3.73, above the gross-sliding
    threshold (7/2) mu (1 + e) = 1.99 of the default wall (mu 0.3, e 0.89)."""
    return agglodem.impact(one_sphere(), 1.0, angle=75.0, max_time=100e-6, sample_interval=SAMPLE_S, threads=1)


def test_a_sliding_sphere_loses_mu_one_plus_e_normal_speeds_of_tangential_speed(sliding):
    s = sliding.summary
    v_n, v_t = math.cos(math.radians(75.0)), math.sin(math.radians(75.0))
    assert s["normal_velocity_m_s"] == pytest.approx(v_n, rel=1e-15)
    assert s["tangential_velocity_m_s"] == pytest.approx(v_t, rel=1e-15)
    e, mu = s["coefficient_of_restitution"], 0.3
    # the damped Hertz wall's e for nominal 0.90 (docs/model.md#verification), 1.5e-3 at Table 2 steps;
    # the tracker reads v_z one sample (2e-8 s) after lift-off: g x 2e-8 s lower, 1e-6 of V_n
    assert e == pytest.approx(0.89098, abs=2e-3)
    # rigid-body limit: v_t2 = V_t - mu (1 + e) V_n; the impulse is within 1e-3 of it (verify oblique-sliding)
    expected = 1.0 - mu * (1.0 + e) * v_n / v_t
    assert s["tangential_restitution"] == pytest.approx(expected, rel=1e-3)
    # spin 5 mu (1 + e) V_n / (2 R) about +y; the engine's lever arm R - delta/2 is up to 0.3 % shorter at 1 m/s and 75 deg
    spin = s["spin_rad_s"]
    assert spin[1] == pytest.approx(5.0 * mu * (1.0 + e) * v_n / (2.0 * RADIUS), rel=1e-2)
    assert abs(spin[0]) < 1e-9 * abs(spin[1]) and abs(spin[2]) < 1e-9 * abs(spin[1])
    # the rebound angle of the centre: atan(v_t2 / v_n2)
    angle = math.degrees(math.atan2(expected * v_t, e * v_n))
    assert s["rebound_angle_deg"] == pytest.approx(angle, abs=0.05)
    assert s["angle_deg"] == 75.0 and s["rebound_note"] == ""


def test_a_normal_impact_reports_no_tangential_restitution():
    s = agglodem.impact(one_sphere(), 0.2, max_time=60e-6, sample_interval=SAMPLE_S, threads=1).summary
    assert s["angle_deg"] == 0.0 and s["tangential_velocity_m_s"] == 0.0
    assert s["tangential_restitution"] is None and "normal impact" in s["rebound_note"]
    assert s["rebound_angle_deg"] == pytest.approx(0.0, abs=1e-9)
    assert s["coefficient_of_restitution"] == pytest.approx(0.89098, abs=2e-3)


@pytest.fixture(scope="module")
def small():
    return agglodem.build_agglomerate(30, surface_energy=0.02, seed=5, threads=1)


def test_an_oblique_agglomerate_moves_along_x_and_its_box_is_open_that_way(small):
    agg = small
    run = agglodem.setups.impact.ImpactRun(agg, ImpactSettings(velocity=0.5, angle=30.0, end_time=30e-6))
    v = run.sim.velocities
    np.testing.assert_allclose(v[:, 0], 0.5 * math.sin(math.radians(30.0)), rtol=1e-15)
    np.testing.assert_allclose(v[:, 2], -0.5 * math.cos(math.radians(30.0)), rtol=1e-15)
    assert run.domain.hi[0] == math.inf and run.domain.lo[0] == -0.5e-3
    # the time to the wall and the cap follow the normal speed
    assert run.contact_time == pytest.approx(agglodem.setups.impact.contact_time_after_release(
        1e-7, 0.5 * math.cos(math.radians(30.0))), rel=1e-15)


@pytest.mark.parametrize("angle", [-1.0, 90.0, 120.0])
def test_an_angle_outside_zero_to_ninety_degrees_is_refused(angle):
    with pytest.raises(InputError, match=r"angle must be in \[0, 90\)"):
        ImpactSettings(velocity=1.0, angle=angle)


def test_the_cli_takes_the_angle_and_records_it(small, tmp_path):
    from click.testing import CliRunner

    from agglodem.cli.main import main

    path = tmp_path / "small.h5"
    small.save(path)
    out = tmp_path / "run"
    result = CliRunner().invoke(main, ["impact", str(path), "-V", "0.5", "--angle", "40", "--end-time", "20e-6",
                                       "--output", str(out), "--no-figures", "--threads", "1"])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["angle_deg"] == 40.0
    assert summary["tangential_velocity_m_s"] == pytest.approx(0.5 * math.sin(math.radians(40.0)), rel=1e-15)
    assert "angle_deg = 40.0" in (out / "run.toml").read_text()
    # the folder's run.toml runs it again, bit for bit (the angle included)
    again = tmp_path / "again"
    result = CliRunner().invoke(main, ["impact", str(path), "--config", str(out / "run.toml"), "--output",
                                       str(again), "--no-figures"])
    assert result.exit_code == 0, result.output
    redo = json.loads((again / "summary.json").read_text())
    assert {k: v for k, v in redo.items() if k not in ("wall_time_s", "particle_steps_per_s")} == \
        {k: v for k, v in summary.items() if k not in ("wall_time_s", "particle_steps_per_s")}


def test_a_tracker_from_a_checkpoint_older_than_oblique_impacts_goes_on_as_a_normal_impact():
    """Checkpoints pickle the tracker: one written before these fields existed unpickles with a
    normal impact's defaults and keeps working (a study resumed across versions)."""
    import pickle

    from agglodem.analysis.tracker import ImpactTracker

    tracker = ImpactTracker(0.5, domain_half_width_m=1e-4)
    for name in ("normal_speed", "contact_speed", "tangent", "domain_xy_m", "_lift_off_velocity", "_lift_off_spin"):
        del tracker.__dict__[name]
    old = pickle.loads(pickle.dumps(tracker))
    assert old.normal_speed == 0.5 and old.tangent is None and old.domain_xy_m == (-1e-4, 1e-4, -1e-4, 1e-4)
    assert old.contact_speed == 0.5  # its COR, if it had one, was over V_n
    x = np.array([[0.0, 0.0, 3e-6]])
    old.update(0.0, x, np.array([[0.0, 0.0, -0.5]]), np.array([2.5e-6]), np.array([1e-13]), np.array([True]),
               np.zeros(0, np.int64), np.zeros(0, np.int64), np.array([False]))
    assert old.decided()[0] is False and old.rebound()["tangential_restitution"] is None
