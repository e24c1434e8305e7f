"""Impact runs on small agglomerates: physics sanity, bookkeeping, outputs, resume."""

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

import agglodem
from agglodem.errors import InputError
from agglodem.setups.impact import (
    ImpactRun,
    ImpactSettings,
    agglomerate_diameter,
    contact_time_after_release,
    default_max_time,
    place_for_impact,
)
from golden_cases import agglomerate_path
from support import assert_same_run, impact_killed_after_a_checkpoint

N_SMALL = 200


@pytest.fixture(scope="module")
def family(tmp_path_factory):
    """One 200-primary packing ramped to gamma = 1e-7 and 1 J/m^2 (SPEC 7), saved to files."""
    folder = tmp_path_factory.mktemp("family")
    members = agglodem.build_agglomerate(N_SMALL, surface_energy=[1e-7, 1.0], seed=11)
    paths = {}
    for agg in members:
        paths[agg.surface_energy] = folder / f"agg_{agg.surface_energy:g}.h5"
        agg.save(paths[agg.surface_energy])
    return {agg.surface_energy: agg for agg in members}, paths


def test_contact_time_solves_the_approach_under_gravity():
    t = contact_time_after_release(1e-7, 0.002)
    assert 0.002 * t + 0.5 * 9.81 * t * t == pytest.approx(1e-7, rel=1e-12)  # exact kinematics


def test_placement_puts_the_lowest_surface_one_gap_above_the_wall_and_rotates_history(family):
    agg = family[0][1.0]
    settings = ImpactSettings(velocity=0.2, rotation_seed=4)
    x, contacts = place_for_impact(agg, settings)
    assert (x[:, 2] - agg.radii).min() == pytest.approx(settings.gap, rel=1e-9)
    # a rotation keeps every pair distance and every tangential-force magnitude
    i, j = agg.contacts["pair_i"], agg.contacts["pair_j"]
    d0 = np.linalg.norm(agg.positions[j] - agg.positions[i], axis=1)
    d1 = np.linalg.norm(x[j] - x[i], axis=1)
    np.testing.assert_allclose(d1, d0, rtol=1e-12)  # rounding of one rotation
    f0 = np.linalg.norm(agg.contacts["history_f"][:, :3], axis=1)
    f1 = np.linalg.norm(contacts["history_f"][:, :3], axis=1)
    np.testing.assert_allclose(f1, f0, rtol=1e-12, atol=0)


def test_strong_agglomerate_at_low_speed_stays_intact(family):
    result = agglodem.impact(family[0][1.0], 0.02, end_time=40e-6)
    s = result.summary
    assert s["broken_off_fraction"] == 0.0
    assert s["n_fragments"] == 1
    assert s["regime"] == "vibration"  # intact, and V <= 0.14 m/s cannot reach H (SPEC 10)


def test_weak_agglomerate_at_high_speed_shatters(family):
    result = agglodem.impact(family[0][1e-7], 5.0, end_time=15e-6)
    s = result.summary
    assert s["regime"] == "shattering"
    assert s["broken_off_fraction"] > 0.9
    assert s["damage_ratio"] > 0.9
    # the fragment table accounts for every primary exactly once
    assert result.fragments["size"].sum() == N_SMALL


def test_momentum_before_contact_is_the_free_fall_of_the_agglomerate(family):
    # before touching the wall only gravity acts on the whole: p_z = -M (V + g t)
    agg = family[0][1.0]
    run = ImpactRun(agg, ImpactSettings(velocity=0.5, gap=2e-6, end_time=6e-6, early_stop=False))
    run.sim.run(2e-6)
    p = (run.sim.masses[:, None] * run.sim.velocities).sum(axis=0)
    total = run.sim.masses.sum()
    assert p[2] == pytest.approx(-total * (0.5 + 9.81 * run.sim.time), rel=1e-9)  # contact forces cancel
    assert abs(p[0]) < 1e-12 * total and abs(p[1]) < 1e-12 * total


def test_bond_bookkeeping_is_consistent(family):
    run = ImpactRun(family[0][1e-7], ImpactSettings(velocity=3.0, end_time=10e-6))
    result = run.run()
    s = result.summary
    n_impact = run.state.bonds_at_impact[0].size
    now = run.sim.bonds()
    # every bond lost since impact took at least one break event
    lost = n_impact - np.count_nonzero(np.isin(run.state.bonds_at_impact[0] * N_SMALL + run.state.bonds_at_impact[1],
                                               now["i"] * N_SMALL + now["j"]))
    assert s["bond_break_events"] >= lost
    assert s["damage_ratio"] == pytest.approx(lost / n_impact, rel=1e-12)
    assert s["coordination_number_final"] == pytest.approx(2 * now["i"].size / N_SMALL, rel=1e-12)


def test_run_folder_holds_every_output(family, tmp_path):
    out = tmp_path / "run"
    result = agglodem.impact(family[0][1e-7], 1.0, output=out, end_time=6e-6)
    summary = json.loads((out / "summary.json").read_text())
    for key in ("regime", "velocity_m_s", "surface_energy_j_m2", "n_particles", "broken_off_fraction",
                "primary_fraction", "largest_fragment_size", "n_fragments", "damage_ratio", "delta",
                "coefficient_of_restitution", "coordination_number_initial", "coordination_number_final",
                "simulated_time_s", "steps", "wall_time_s", "agglodem_version", "settled", "stop_reason",
                "partition_last_changed_s", "max_time_s", "settle_window_s"):
        assert key in summary
    assert summary == json.loads(json.dumps(result.summary))
    assert (out / "config.json").exists() and (out / "fragments.csv").exists()
    assert (out / "timeseries.h5").exists()
    assert (out / "snapshots" / "particles.pvd").exists()
    assert not (out / "checkpoint.h5").exists()  # removed once finished
    assert (out / "end_state.h5").exists()  # kept: a later end continues from it
    assert summary["stop_reason"] == "end time reached"
    loaded = agglodem.load_result(out)
    assert loaded.summary == summary


def test_a_folder_holding_a_run_is_not_overwritten_silently(family, tmp_path):
    out = tmp_path / "run"
    agglodem.impact(family[0][1.0], 0.2, output=out, end_time=2e-6)
    with pytest.raises(InputError, match="already holds a run"):
        agglodem.impact(family[0][1.0], 0.2, output=out, end_time=2e-6)
    agglodem.impact(family[0][1.0], 0.2, output=out, end_time=2e-6, overwrite=True)


@pytest.mark.parametrize("kwargs, match", [
    ({"velocity": 0.0}, "velocity"),
    ({"velocity": -1.0}, "velocity"),
    ({"velocity": float("nan")}, "velocity"),
    ({"velocity": 1.0, "end_time": 1e-9}, "before the agglomerate reaches the wall"),
])
def test_bad_impact_input_is_refused(family, kwargs, match):
    v = kwargs.pop("velocity")
    with pytest.raises(InputError, match=match):
        agglodem.impact(family[0][1.0], v, **kwargs)


def test_missing_agglomerate_file_is_a_clear_error(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        agglodem.impact(tmp_path / "nope.h5", 1.0)


def _impact_cli(*args):
    return subprocess.run([sys.executable, "-m", "agglodem.cli.main", "impact", *map(str, args)],
                          capture_output=True, text=True)


def test_resume_after_a_kill_ends_bit_identical(family, tmp_path):
    path = family[1][1e-7]
    common = ["--velocity", "2.0", "--end-time", "8e-6", "--rotation-seed", "3", "--no-figures"]
    ref = _impact_cli(path, *common, "--output", tmp_path / "ref")
    assert ref.returncode == 0, ref.stderr
    # the same run, killed once its first checkpoint is written, then resumed
    out = tmp_path / "killed"
    assert impact_killed_after_a_checkpoint(path, common, out)
    resumed = _impact_cli(path, *common, "--output", out, "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert_same_run(agglodem.load_result(tmp_path / "ref"), agglodem.load_result(out))


def test_resume_of_a_finished_run_with_other_settings_is_refused(family, tmp_path):
    out = tmp_path / "run"
    agglodem.impact(family[0][1.0], 0.2, output=out, end_time=2e-6)
    again = agglodem.impact(family[0][1.0], 0.2, output=out, end_time=2e-6, resume=True)
    assert again.summary["velocity_m_s"] == 0.2
    with pytest.raises(InputError, match="other settings"):
        agglodem.impact(family[0][1.0], 3.0, output=out, end_time=2e-6, resume=True)


# --- steady state (SPEC 8): the golden 60-primary agglomerates ---------------------------------



def test_the_default_cap_is_four_crossing_times_between_one_and_ten_milliseconds():
    agg = agglodem.load_agglomerate(agglomerate_path(0.02))
    d = agglomerate_diameter(agg.positions, agg.radii)
    assert 20e-6 < d < 40e-6  # 60 primaries of 5 um
    assert default_max_time(d, 5.0) == 1e-3
    assert default_max_time(d, 0.02) == pytest.approx(4 * d / 0.02, rel=1e-15)
    assert default_max_time(d, 0.002) == 10e-3


@pytest.fixture(scope="module")
def settled_slow(tmp_path_factory):
    """The gamma = 0.02 golden agglomerate dropped at 0.002 m/s, run to steady state."""
    out = tmp_path_factory.mktemp("steady") / "run"
    return out, agglodem.impact(agglomerate_path(0.02), 0.002, output=out)


def test_an_impact_at_two_millimetres_per_second_settles_by_rule_not_by_the_cap(settled_slow):
    s = settled_slow[1].summary
    assert s["settled"] is True
    assert s["stop_reason"].startswith(f"settled: {s['regime']}: ")
    assert s["time_after_contact_s"] < s["max_time_s"] == 10e-3
    # held for the settling window: nothing changed in the last settle_window_s
    assert s["simulated_time_s"] - s["partition_last_changed_s"] >= s["settle_window_s"]
    # a COR only where the agglomerate really flew, otherwise the reason
    if s["coefficient_of_restitution"] is None:
        assert s["cor_note"]
    else:
        assert 0 < s["coefficient_of_restitution"] <= 1 and s["cor_note"] == ""


def test_the_cor_is_over_the_speed_gravity_gave_the_agglomerate_at_the_wall(settled_slow):
    """Over the 0.1 um gap gravity takes 2 mm/s to sqrt(V^2 + 2 g h) = 2.44 mm/s; the COR divides by that."""
    result = settled_slow[1]
    s = result.summary
    assert s["contact_normal_speed_m_s"] == pytest.approx(np.sqrt(0.002**2 + 2 * 9.81 * 1e-7), rel=1e-12)
    # v_z at lift-off from the time series: the mean v_z/V of the sample (all primaries, one size, intact)
    row = int(np.flatnonzero(np.asarray(result.timeseries["time_s"]) == s["lift_off_time_s"])[0])
    vz = result.timeseries["normalised_vertical_velocity"][row] * 0.002
    cor = s["coefficient_of_restitution"]
    if cor is not None:
        assert cor * s["contact_normal_speed_m_s"] == pytest.approx(vz, rel=1e-12)
    else:  # this run settles 61 us into its first flight, too soon for a COR: its note gives the ratio
        assert f"(v_z/V_c = {vz / s['contact_normal_speed_m_s']:.3g})" in s["cor_note"]


def test_a_summary_from_before_the_contact_speed_is_read_with_its_cor_over_it(settled_slow, tmp_path):
    from agglodem.setups.impact import read_summary

    out, result = settled_slow
    old = dict(result.summary)
    contact = old.pop("contact_normal_speed_m_s")
    if old["coefficient_of_restitution"] is None:  # no lift-off in this run: give it one to convert
        old["coefficient_of_restitution"], old["cor_note"] = 0.5, ""
    cor_now = old["coefficient_of_restitution"]
    old["coefficient_of_restitution"] = cor_now * contact / 0.002  # what the earlier code wrote: v_z/V
    folder = tmp_path / "old"
    shutil.copytree(out, folder)
    (folder / "summary.json").write_text(json.dumps(old))
    read = read_summary(folder)
    assert read["contact_normal_speed_m_s"] == pytest.approx(contact, rel=1e-12)
    assert read["coefficient_of_restitution"] == pytest.approx(cor_now, rel=1e-12)
    assert agglodem.load_result(folder).summary == read


def test_a_settled_run_continued_to_twice_its_stop_time_keeps_its_outcome_bit_for_bit(settled_slow, tmp_path):
    out, first = settled_slow
    end = 2 * first.summary["simulated_time_s"]
    folder = tmp_path / "continued"
    shutil.copytree(out, folder)
    continued = agglodem.impact(agglomerate_path(0.02), 0.002, end_time=end, output=folder, resume=True)
    for key in ("regime", "n_fragments", "largest_fragment_size", "broken_off_fraction"):
        assert continued.summary[key] == first.summary[key], key
    assert continued.summary["simulated_time_s"] == pytest.approx(end, rel=1e-12)
    assert continued.summary["stop_reason"] == "end time reached" and continued.summary["settled"] is True
    # the same as a run made that long from the start
    agglodem.impact(agglomerate_path(0.02), 0.002, end_time=end, output=tmp_path / "at_once")
    assert_same_run(agglodem.load_result(folder), agglodem.load_result(tmp_path / "at_once"))
    # and the finished run, resumed with its own settings, is returned as it is
    again = agglodem.impact(agglomerate_path(0.02), 0.002, output=out, resume=True)
    assert again.summary == json.loads(json.dumps(first.summary))


def test_a_run_that_reaches_its_cap_is_not_settled_and_a_larger_cap_continues_it(tmp_path):
    path = agglomerate_path(0.02)
    first = agglodem.impact(path, 1.0, rotation_seed=1, max_time=4e-6, output=tmp_path / "cap")
    assert first.summary["settled"] is False
    assert first.summary["stop_reason"].startswith("cap reached: max_time 4e-06 s after the first contact; "
                                                   "not settled: ")
    # agglodem impact ... --resume --max-time: on from the end state, as if made with that cap
    cli = _impact_cli(path, "--velocity", "1", "--rotation-seed", "1", "--max-time", "9e-6", "--resume",
                      "--no-figures", "--output", tmp_path / "cap")
    assert cli.returncode == 0, cli.stderr
    ref = agglodem.impact(path, 1.0, rotation_seed=1, max_time=9e-6, output=tmp_path / "ref")
    assert ref.summary["settled"] is False
    assert_same_run(agglodem.load_result(tmp_path / "cap"), agglodem.load_result(tmp_path / "ref"))


def test_a_refused_resume_names_the_setting_that_differs(tmp_path):
    path, out = agglomerate_path(0.02), tmp_path / "run"
    agglodem.impact(path, 0.2, output=out, end_time=2e-6)
    with pytest.raises(InputError, match=r"impact\.gap: 1e-07 in the folder, 2e-07 now"):
        agglodem.impact(path, 0.2, output=out, end_time=2e-6, gap=2e-7, resume=True)
    with pytest.raises(InputError, match=r"impact\.velocity: 0\.2 in the folder, 0\.3 now"):
        agglodem.impact(path, 0.3, output=out, end_time=2e-6, resume=True)
    with pytest.raises(InputError, match="these settings end it earlier.*a shorter run needs --overwrite"):
        agglodem.impact(path, 0.2, output=out, end_time=1.5e-6, resume=True)
