"""The adaptive time step (docs/model.md, "Time step"): its rules, and impact runs with it."""

import math
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

import agglodem
from agglodem.errors import InputError
from agglodem.integrate.time_step import (
    GROWTH_PER_INTERVAL,
    SKIN_FRACTION_PER_STEP,
    STEPS_PER_COLLISION,
    AdaptiveStep,
    StepRecord,
    hertz_collision_time,
)
from agglodem.physics.walls import PlaneWall
from agglodem.physics.materials import Material, default_time_step, effective_modulus, particle_mass
from golden_cases import agglomerate_path
from support import assert_same_run, impact_killed_after_a_checkpoint

R = 2.5e-6
MATERIAL = Material()
MASS = particle_mass(R, MATERIAL.density)
E_STAR = effective_modulus(MATERIAL.youngs_modulus, MATERIAL.poisson_ratio, MATERIAL.youngs_modulus,
                           MATERIAL.poisson_ratio)
SKIN = 0.2 * R


def test_hertz_collision_time_matches_the_equation_of_motion():
    """2.94 alpha_max / v against m x'' = -4/3 E* sqrt(R) x^1.5 integrated by scipy."""
    from scipy.integrate import solve_ivp

    for v in (0.002, 0.2, 5.0):
        k = 4.0 / 3.0 * E_STAR * math.sqrt(R)

        def rhs(t, y):
            return [y[1], -k * max(y[0], 0.0) ** 1.5 / MASS]

        def out(t, y):
            return y[0]
        out.terminal, out.direction = True, -1
        sol = solve_ivp(rhs, (0, 1e-5), [0.0, v], events=out, rtol=1e-11, atol=1e-22, max_step=1e-9,
                        first_step=1e-12)
        # the event at t = 0 is the start (x = 0, rising): the end is the downward crossing
        assert sol.t_events[0].size == 1
        assert hertz_collision_time(v, MASS, R, E_STAR) == pytest.approx(sol.t_events[0][0], rel=1e-4)


def _fake_sim(speed=0.0, k_max=0.0, dt=1.1e-9, n=10):
    v = np.zeros((n, 3))
    v[0, 2] = speed
    return SimpleNamespace(velocities=v, active=np.ones(n, bool), dt=dt, step=0, walls=[PlaneWall()],
                           pair_i=np.array([0, 1]), pair_j=np.array([1, 2]), _max_contact_stiffness=lambda: k_max)


def _stepper(velocity):
    return AdaptiveStep(default_time_step(velocity, R, MATERIAL), default_time_step(0.0, R, MATERIAL), 5e-7,
                        MATERIAL, np.full(10, R), np.full(10, MASS), SKIN, velocity)


def test_at_rest_the_step_grows_by_the_bounded_factor_up_to_the_cap():
    stepper = _stepper(5.0)
    sim = _fake_sim(dt=stepper.dt_floor)
    record = stepper.first_record()
    steps = []
    for _ in range(12):
        record = stepper.start_interval(sim, record)
        steps.append(sim.dt)
    ratios = np.array(steps[1:]) / np.array(steps[:-1])
    assert steps[0] == pytest.approx(GROWTH_PER_INTERVAL * 1.1e-9, rel=1e-12)
    assert np.all(ratios <= GROWTH_PER_INTERVAL * (1 + 1e-12))
    assert steps[-1] == stepper.dt_cap == 1.3e-8 and record.limited_by == "cap"
    # an interval is round(0.5 us / dt) steps
    assert record.interval_end_step == round(5e-7 / 1.3e-8)


@pytest.mark.parametrize("speed", [0.003, 0.05, 0.3, 1.0, 50.0])
def test_the_step_is_the_tightest_rule_for_the_fastest_particle_and_never_below_the_floor(speed):
    """V = 1 m/s: the collision, displacement and skin rules for one particle at `speed` [m/s]."""
    stepper = _stepper(1.0)
    sim = _fake_sim(speed=-speed, dt=stepper.dt_cap)
    record = stepper.start_interval(sim, StepRecord(dt_s=stepper.dt_cap))  # no growth limit from here
    rules = {
        "cap": 1.3e-8,
        "collision": min(hertz_collision_time(2 * speed, 0.5 * MASS, 0.5 * R, E_STAR),
                         hertz_collision_time(speed, MASS, R, E_STAR)) / STEPS_PER_COLLISION,
        # u dt <= V dt_T2(V): no gap closes faster per step than the wall's in the paper's first step;
        # u = speed, both as particle 0's approach to the wall and its speed relative to particle 1
        "displacement": 1.1e-9 * 1.0 / speed,
        "skin": SKIN_FRACTION_PER_STEP * SKIN / (2 * speed),
    }
    rule = min(rules, key=rules.get)
    if rules[rule] <= 1.1e-9:
        rule = "floor"
    assert record.limited_by == rule
    assert sim.dt == pytest.approx(max(1.1e-9, rules[rule] if rule != "floor" else 0.0), rel=1e-12)


def test_the_step_shrinks_at_once_when_the_motion_speeds_up():
    stepper = _stepper(1.0)
    sim = _fake_sim(dt=stepper.dt_cap)
    record = stepper.start_interval(sim, StepRecord(dt_s=stepper.dt_cap))
    assert sim.dt == stepper.dt_cap
    sim.velocities[0, 2] = -0.4
    record = stepper.start_interval(sim, record)
    assert sim.dt == pytest.approx(1.1e-9 / 0.4, rel=1e-12) and record.limited_by == "displacement"


def test_a_body_moving_whole_is_not_held_to_the_displacement_rule():
    stepper = _stepper(1.0)
    sim = _fake_sim(dt=stepper.dt_cap)
    sim.velocities[:] = [0.3, 0.0, 0.2]  # flying off the wall: no relative motion, no approach
    record = stepper.start_interval(sim, StepRecord(dt_s=stepper.dt_cap))
    speed = math.hypot(0.3, 0.2)
    # only the rules for what it may yet meet: a primary coming the other way, or a wall
    collision = min(hertz_collision_time(2 * speed, 0.5 * MASS, 0.5 * R, E_STAR),
                    hertz_collision_time(speed, MASS, R, E_STAR)) / STEPS_PER_COLLISION
    assert record.limited_by == "collision" and sim.dt == pytest.approx(collision, rel=1e-12)
    assert sim.dt > 2 * 1.1e-9 * 1.0 / speed  # what the displacement rule would give at this speed


def test_a_stiff_bond_sets_the_step_to_a_fourteenth_of_its_period():
    stepper = _stepper(1.0)
    k = 2000.0  # N/m
    sim = _fake_sim(k_max=k, dt=stepper.dt_cap)
    record = stepper.start_interval(sim, StepRecord(dt_s=stepper.dt_cap))
    period = 2 * math.pi * math.sqrt(0.5 * MASS / k)
    assert period / 14 < stepper.dt_cap
    assert sim.dt == pytest.approx(period / 14, rel=1e-12) and record.limited_by == "bond"


def test_a_fixed_dt_and_the_adaptive_step_are_not_given_together():
    with pytest.raises(InputError, match="drop --dt"):
        agglodem.ImpactSettings(velocity=1.0, dt=1e-9, time_step="adaptive")
    with pytest.raises(InputError, match="time_step must be one of"):
        agglodem.ImpactSettings(velocity=1.0, time_step="fast")


# --- impact runs with the option on: the 60-primary golden agglomerate -----------------------------

@pytest.fixture(scope="module")
def both(tmp_path_factory):
    """gamma = 0.02 at 1 m/s, 60 us from release, Table 2 and adaptive."""
    root = tmp_path_factory.mktemp("steps")
    return {ts: agglodem.impact(agglomerate_path(0.02), 1.0, rotation_seed=1, end_time=60e-6, time_step=ts,
                                output=root / ts, threads=1)
            for ts in ("table2", "adaptive")}


def test_the_adaptive_step_takes_far_fewer_steps_within_its_bounds(both):
    fixed, adaptive = both["table2"].summary, both["adaptive"].summary
    assert fixed["time_step"] == "table2" and adaptive["time_step"] == "adaptive"
    assert fixed["dt_min_s"] == fixed["dt_max_s"] == fixed["dt_mean_s"] == 1.1e-9
    assert 1.1e-9 <= adaptive["dt_min_s"] <= adaptive["dt_mean_s"] <= adaptive["dt_max_s"] <= 1.3e-8
    assert adaptive["dt_mean_s"] == pytest.approx(adaptive["simulated_time_s"] / adaptive["steps"], rel=1e-12)
    assert adaptive["simulated_time_s"] == pytest.approx(60e-6, abs=adaptive["dt_max_s"])
    # the impact itself (~30 us) moves fast and keeps the step near the floor; after it the step
    # grows to ~1e-8 s: 2.29x fewer steps by 60 us, 3.3x by 100 us, 8.7x over the 1 ms cap
    assert fixed["steps"] >= 2 * adaptive["steps"]


def test_the_adaptive_step_keeps_the_outcome(both):
    fixed, adaptive = both["table2"].summary, both["adaptive"].summary
    assert adaptive["regime"] == fixed["regime"]
    assert adaptive["largest_fragment_size"] == pytest.approx(fixed["largest_fragment_size"], abs=2)
    assert adaptive["n_fragments"] == pytest.approx(fixed["n_fragments"], abs=2)
    # the samples stay about one sample interval apart
    times = both["adaptive"].timeseries["time_s"]
    assert np.all(np.abs(np.diff(times)[:-1] - 5e-7) <= 0.5 * adaptive["dt_max_s"])


def test_an_adaptive_run_killed_and_resumed_ends_bit_identical(both, tmp_path):
    path = agglomerate_path(0.02)
    common = ["--velocity", "1", "--rotation-seed", "1", "--end-time", "60e-6", "--time-step", "adaptive",
              "--threads", "1", "--no-figures"]
    out = tmp_path / "killed"
    assert impact_killed_after_a_checkpoint(path, common, out, linger_s=0.5)  # a checkpoint mid-run
    resumed = subprocess.run([sys.executable, "-m", "agglodem.cli.main", "impact", str(path), *common,
                              "--output", str(out), "--resume"], capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    assert_same_run(agglodem.load_result(out), agglodem.load_result(both["adaptive"].output))


def test_an_adaptive_run_extended_equals_one_made_that_long(both, tmp_path):
    import shutil

    folder = tmp_path / "extended"
    shutil.copytree(both["adaptive"].output, folder)
    path = agglomerate_path(0.02)
    agglodem.impact(path, 1.0, rotation_seed=1, end_time=80e-6, time_step="adaptive", output=folder, resume=True,
                    threads=1)
    agglodem.impact(path, 1.0, rotation_seed=1, end_time=80e-6, time_step="adaptive", output=tmp_path / "long",
                    threads=1)
    assert_same_run(agglodem.load_result(folder), agglodem.load_result(tmp_path / "long"))


def test_a_run_made_with_the_table2_step_is_not_resumed_adaptive(both, tmp_path):
    import shutil

    folder = tmp_path / "fixed"
    shutil.copytree(both["table2"].output, folder)
    with pytest.raises(InputError, match="time_step"):
        agglodem.impact(agglomerate_path(0.02), 1.0, rotation_seed=1, end_time=80e-6, time_step="adaptive",
                        output=folder, resume=True)


def test_an_adaptive_run_dumps_every_interval_of_simulated_time(tmp_path):
    result = agglodem.impact(agglomerate_path(0.02), 1.0, rotation_seed=1, end_time=12e-6, time_step="adaptive",
                             dump_interval=1e-6, dump_format="lammps", snapshot_times=(), output=tmp_path / "run",
                             threads=1)
    import pickle

    from agglodem.io.checkpoint import load_checkpoint

    # the frames written are in the run's log, kept in its end state
    arrays, _, _ = load_checkpoint(tmp_path / "run" / "end_state.h5")
    frames = pickle.loads(arrays["run_state"].tobytes()).frames.frames
    times = np.array([f.time_s for f in frames])
    dt_max = result.summary["dt_max_s"]
    assert result.summary["dt_max_s"] > result.summary["dt_min_s"]  # the step did change
    # a frame at release, then at the step nearest each microsecond, then the end: unique, in order
    assert np.all(np.diff(times) > 0)
    interval_frames = times[1:-1]
    assert np.allclose(interval_frames, np.round(interval_frames / 1e-6) * 1e-6, rtol=0, atol=0.5 * dt_max)
    assert len(interval_frames) == 11
    assert len(list((tmp_path / "run" / "snapshots").glob("particles_*.lammpstrj"))) == len(frames)


def test_an_adaptive_runs_progress_counts_simulated_microseconds_to_the_end_time(tmp_path, capsys):
    import re

    agglodem.impact(agglomerate_path(0.02), 1.0, rotation_seed=1, end_time=5e-6, time_step="adaptive", threads=1,
                    output=tmp_path / "run", progress=True)
    bars = [line for line in re.split(r"[\r\n]", capsys.readouterr().err) if line.startswith("impact V=1 m/s")]
    counts = [re.search(r"\| ([0-9.]+)/([0-9.]+) \[", line) for line in bars]
    counts = [(m.group(1), m.group(2)) for m in counts if m]
    assert counts and counts[-1] == ("5.0", "5.0")  # the end step passes 5 us by a fraction of a step
    assert all(len(n.partition(".")[2]) <= 3 for n, _ in counts)  # microseconds to the nanosecond, no more
