"""Regime-map studies (SPEC 11): study files, points, Dask execution, restart, killed workers,
the results table, the figures, the master curve and predictions.

The end-to-end study is the quick preset scaled down (100 primaries, 2 x 2 grid plus one
repeated point, 20 us after contact) so that the whole file stays within CI time on 2 cores.
"""

import json
import math

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from agglodem.cli.main import main
from support import FAST_PREPARATION_TOML
from agglodem.errors import InputError
from agglodem.plotting.study import FIGURES
from agglodem.sweeps._test_hooks import KILL_ONCE_ENV
from agglodem.sweeps.master_curve import damage_model, fit_master_curve
from agglodem.sweeps.predict import predict
from agglodem.sweeps.study import (
    load_study,
    open_output,
    rotation_seed,
    run_study,
)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

#: The quick preset, shrunk: short preparation stages (plumbing, not SPEC 7 targets; `support`).
TINY = f"""\
preset = "quick"

[study]
name = "tiny"

[agglomerate]
n_particles = 100

{FAST_PREPARATION_TOML}
[axes]
velocities_m_s = [0.2, 5.0]
surface_energies_j_m2 = [1e-4, 1.0]

[[repeats]]
velocities_m_s = [5.0]
surface_energies_j_m2 = [1.0]
rotations = 2

[run]
time_after_contact_s = 20e-6
snapshot_times_s = [0.0, 5e-6]

[execution]
checkpoint_interval_s = 0.5
"""
TINY_POINTS = ["g0.0001_v0.2_r0", "g0.0001_v5_r0", "g1_v0.2_r0", "g1_v5_r0", "g1_v5_r1"]


def write(path, text):
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """The tiny study run once with `agglodem study --workers 2`: (study file, folder, output)."""
    root = tmp_path_factory.mktemp("study")
    study_file = write(root / "tiny.toml", TINY)
    out = root / "out"
    result = CliRunner().invoke(main, ["study", str(study_file), "--output", str(out), "--workers", "2",
                                       "--no-progress"])
    assert result.exit_code == 0, result.output
    return study_file, out, result.output


# --- the study file ---------------------------------------------------------------------------


def test_default_preset_is_the_spec_grid_of_5000_primaries_with_fig2_and_fig5_repeats():
    study = load_study(preset="default")
    assert study.agglomerate.n_particles == 5000
    assert study.axes.velocities == (0.002, 0.02, 0.2, 0.5, 1.0, 3.0, 5.0)
    assert study.axes.surface_energies == (1e-7, 1e-6, 1e-5, 4e-5, 1e-4, 1e-3, 1e-2, 2e-2, 1e-1, 1.0)
    names = {p.name for p in study.points()}
    assert {"g0.02_v1_r3", "g0.02_v5_r3", "g1_v0.2_r3"} <= names  # four impact locations (Figs 2, 5)
    assert len(names) == 70 + 3 * 3 + 5 * 3
    # every point runs to steady state with the default cap (SPEC 8)
    settings = study.impact_settings(study.points()[0])
    assert settings["end_time"] is None and settings["max_time"] is None and settings["early_stop"] is True


def test_a_study_file_of_before_steady_state_still_loads_with_a_fixed_end(tmp_path):
    old_run = "\n[run]\ntime_after_contact_s = 200e-6\nearly_stop = true\nsettle_time_s = 50e-6\nenergy_fraction = 1e-3\n"
    study = load_study(write(tmp_path / "s.toml", TINY.split("[run]")[0] + old_run))
    settings = study.impact_settings(study.points()[0])
    assert settings["settle_time"] == 50e-6 and settings["energy_fraction"] == 1e-3
    assert settings["end_time"] > 200e-6


def test_quick_preset_is_a_three_by_three_map_of_a_few_hundred_primaries():
    study = load_study(preset="quick")
    assert 200 <= study.agglomerate.n_particles <= 300
    assert len(study.axes.velocities) == len(study.axes.surface_energies) == 3
    assert study.run.time_after_contact < 200e-6


def test_resolved_study_file_reloads_to_the_same_study(tmp_path):
    study = load_study(preset="quick")
    again = load_study(write(tmp_path / "s.toml", study.to_toml()))
    assert again == study


def test_point_folders_are_named_from_their_values_and_rotations_from_the_base_seed(tmp_path):
    study = load_study(write(tmp_path / "s.toml", TINY))
    points = study.points()
    assert [p.name for p in points] == TINY_POINTS
    seeds = {p.rotation: p.rotation_seed for p in points}
    assert all(p.rotation_seed == seeds[p.rotation] for p in points)  # same orientation k at every (gamma, V)
    expected = int(np.random.SeedSequence(0, spawn_key=(1,)).generate_state(1)[0])
    assert seeds[1] == rotation_seed(0, 1) == expected
    other = load_study(write(tmp_path / "t.toml", TINY.replace('name = "tiny"', 'name = "tiny"\nseed = 7')))
    assert other.points()[0].rotation_seed != points[0].rotation_seed


def test_end_time_is_the_approach_plus_the_time_after_contact(tmp_path):
    from agglodem.setups.impact import contact_time_after_release

    study = load_study(write(tmp_path / "s.toml", TINY))
    settings = study.impact_settings(study.points()[0])
    assert settings["end_time"] == contact_time_after_release(1e-7, 0.2) + 20e-6
    assert settings["threads"] == 1 and settings["rotation_seed"] == study.points()[0].rotation_seed


@pytest.mark.parametrize("edit, message", [
    ("[axes]\nvelocities_m_s = [0.2, 5.0]\nsurface_energies_j_m2 = [1e-4, 1.0]\nspeed = 3",
     "unknown key speed in [axes]"),
    ("[material]\nyoungs_modulus_pa = -1e8", "[material] youngs_modulus_pa must be positive"),
    ("[run]\ntime_after_contact_s = -2e-5", "[run] time_after_contact_s must be positive"),
    ("[axes]\nvelocities_m_s = []\nsurface_energies_j_m2 = [1e-4]", "velocities_m_s has no values"),
    ("[axes]\nvelocities_m_s = [0.2]\nsurface_energies_j_m2 = [-1e-4]", "surface_energies_j_m2 must be positive"),
    ("[agglomerate]\nn_particles = -5", "n_particles must be >= 2"),
    ("[agglomerate.preparation]\ndrag_rate_1_s = -1.0", "drag_rate_1_s must be >= 0"),
    ("[materials]\ndensity_kg_m3 = 1000.0", "unknown section or key materials"),
    ("[contact]\nbond_break = \"sometimes\"", "bond_break must be one of"),
    ("[[repeats]]\nvelocities_m_s = [3.0]\nrotations = 4", "not on the [axes] velocities_m_s"),
    ("[execution]\nretries = -1", "[execution] retries must be >= 0"),
    ("[axes]\nvelocities_m_s = [0.2, 0.2]\nsurface_energies_j_m2 = [1e-4]", "repeats a value"),
])
def test_bad_study_files_are_refused_with_the_key_named(tmp_path, edit, message):
    base = 'preset = "quick"\n'
    with pytest.raises(InputError) as err:
        load_study(write(tmp_path / "bad.toml", base + edit))
    assert message in str(err.value)


def test_unknown_preset_and_invalid_toml_are_refused(tmp_path):
    with pytest.raises(InputError, match="unknown preset"):
        load_study(preset="huge")
    with pytest.raises(InputError, match="not valid TOML"):
        load_study(write(tmp_path / "bad.toml", "[axes\n"))
    with pytest.raises(InputError, match="does not exist"):
        load_study(tmp_path / "missing.toml")


def test_an_output_folder_holding_another_study_or_other_files_is_refused(tmp_path):
    study = load_study(write(tmp_path / "s.toml", TINY))
    open_output(study, tmp_path / "out")
    other = load_study(write(tmp_path / "o.toml", TINY + "\n[material]\nyoungs_modulus_pa = 2e8\n"))
    with pytest.raises(InputError, match="holds another study .*youngs_modulus_pa"):
        open_output(other, tmp_path / "out")
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "summary.json").write_text("{}")
    with pytest.raises(InputError, match="holds no study.toml"):
        open_output(study, tmp_path / "run")
    # more points on the same study are welcome: only the axes changed
    wider = load_study(write(tmp_path / "w.toml", TINY.replace("[0.2, 5.0]", "[0.2, 1.0, 5.0]", 1)))
    assert "2 new point(s)" in open_output(wider, tmp_path / "out")[0]


def test_cli_refuses_both_workers_and_scheduler(tmp_path):
    result = CliRunner().invoke(main, ["study", "--preset", "quick", "--output", str(tmp_path / "o"),
                                       "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"])
    assert result.exit_code == 2
    assert "not both" in result.output


# --- running ---------------------------------------------------------------------------------


def test_tiny_study_runs_every_point_and_writes_one_table(tiny):
    _, out, output = tiny
    assert "5 points: 0 already finished, 5 run now, 0 failed" in output
    for ext in ("csv", "parquet"):
        table = pd.read_csv(out / "results.csv") if ext == "csv" else pd.read_parquet(out / "results.parquet")
        assert sorted(table["point"]) == TINY_POINTS
        summary = json.loads((out / "points" / "g1_v5_r1" / "summary.json").read_text())
        flat = {k for k, v in summary.items() if not isinstance(v, dict)}
        assert flat <= set(table.columns)  # every summary field (nested ones flattened)
        assert {"surface_energy_j_m2", "velocity_m_s", "rotation", "rotation_seed", "delta"} <= set(table.columns)
    row = table.set_index("point").loc["g1_v5_r1"]
    assert row["damage_ratio"] == summary["damage_ratio"]
    assert row["delta"] == pytest.approx(1490 * 2.5e-6 ** (5 / 3) * 1e8 ** (2 / 3) * 25.0, rel=1e-12)  # Eq. 11
    assert (out / "agglomerates" / "gamma_0.0001.h5").is_file() and (out / "agglomerates" / "gamma_1.h5").is_file()
    assert load_study(out / "study.toml") == load_study(tiny[0])


def test_low_surface_energy_shatters_where_high_surface_energy_holds(tiny):
    table = pd.read_parquet(tiny[1] / "results.parquet").set_index("point")
    assert table.loc["g0.0001_v5_r0", "regime"] == "shattering"  # Delta ~ 1e7
    assert table.loc["g1_v0.2_r0", "broken_off_fraction"] == 0.0  # Delta ~ 6e-3: intact
    assert table["regime"].nunique() >= 2


def test_restart_skips_finished_points(tiny):
    study_file, out, _ = tiny
    stamps = {p: (out / "points" / p / "summary.json").stat().st_mtime_ns for p in TINY_POINTS}
    result = CliRunner().invoke(main, ["study", str(study_file), "--output", str(out), "--no-progress"])
    assert result.exit_code == 0, result.output
    assert "5 points: 5 already finished, 0 run now" in result.output
    assert stamps == {p: (out / "points" / p / "summary.json").stat().st_mtime_ns for p in TINY_POINTS}


def test_a_killed_worker_loses_no_point_and_unfinished_points_rerun(tiny, tmp_path, monkeypatch):
    """On an existing scheduler (as on a cluster), kill a worker mid-run, after its point's first
    checkpoint: the point is rerun from the checkpoint and ends as the uninterrupted run did.
    Then a point left unfinished is rerun on restart (local cluster), the others kept."""
    from distributed import LocalCluster

    _, ref_out, _ = tiny
    text = TINY.replace("n_particles = 100", f"n_particles = 100\ndirectory = \"{ref_out / 'agglomerates'}\"")
    text = text.replace("checkpoint_interval_s = 0.5", "checkpoint_interval_s = 0.0")
    study = load_study(write(tmp_path / "kill.toml", text))
    marker = tmp_path / "killed"
    monkeypatch.setenv(KILL_ONCE_ENV, str(marker))
    out = tmp_path / "out"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        report = run_study(study, out, scheduler=cluster.scheduler_address, progress=False, echo=lambda *a: None)
    assert marker.is_file(), "no worker was killed"
    killed = marker.read_text().split()[0]
    assert report.failed == {} and report.n_run == 5
    for name in TINY_POINTS:
        got = json.loads((out / "points" / name / "summary.json").read_text())
        ref = json.loads((ref_out / "points" / name / "summary.json").read_text())
        for key in ("regime", "steps", "damage_ratio", "n_fragments", "largest_fragment_size", "bond_break_events"):
            assert got[key] == ref[key], (name, key, killed)
    # an unfinished point (its summary lost) is rerun on restart; the others are kept
    monkeypatch.delenv(KILL_ONCE_ENV)
    (out / "points" / "g1_v0.2_r0" / "summary.json").unlink()
    again = run_study(study, out, workers=1, progress=False, echo=lambda *a: None)
    assert (again.n_skipped, again.n_run) == (4, 1)
    assert sorted(pd.read_csv(out / "results.csv")["point"]) == TINY_POINTS


def test_a_second_run_on_the_same_folder_is_refused_while_one_runs(tiny):
    import fcntl

    study_file, out, _ = tiny
    with open(out / ".study.lock", "a+") as f:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(InputError, match="another `agglodem study` is running"):
            run_study(load_study(study_file), out, progress=False, echo=lambda *a: None)


# --- figures, master curve, predictions --------------------------------------------------------


def test_plot_draws_every_study_figure(tiny):
    _, out, _ = tiny
    result = CliRunner().invoke(main, ["plot", str(out)])
    assert result.exit_code == 0, result.output
    for name in FIGURES:
        path = out / "figures" / name
        assert path.read_bytes()[:8] == PNG_SIGNATURE, name
        assert str(path) in result.output
    mc = json.loads((out / "master_curve.json").read_text())
    assert mc["excluded_regimes"] == ["pancaking"] and "fitted" in mc


def test_master_curve_fit_recovers_the_parameters_of_exact_data():
    delta = np.logspace(-1, 5, 25)
    damage = damage_model(delta, 300.0, 0.7)
    fit = fit_master_curve(np.append(delta, 1e-3), np.append(damage, 0.0))
    assert fit["fitted"] and fit["n_points"] == 25 and fit["n_zero_damage"] == 1
    assert fit["delta0"] == pytest.approx(300.0, rel=1e-6)  # exact data: only round-off
    assert fit["exponent_k"] == pytest.approx(0.7, rel=1e-6)
    power = fit_master_curve(delta[:8], 2e-3 * delta[:8] ** 0.5, model="power_law")
    assert power["exponent_k"] == pytest.approx(0.5, rel=1e-6)
    assert not fit_master_curve([1.0, 2.0], [0.1, 0.2])["fitted"]


def test_predict_on_a_simulated_point_gives_its_regime_at_zero_distance(tiny):
    _, out, _ = tiny
    table = pd.read_parquet(out / "results.parquet").set_index("point")
    p = predict(out, 5.0, 1e-4)
    assert p.regime == table.loc["g0.0001_v5_r0", "regime"]
    assert p.distance_decades == 0.0 and p.nearest_point == "g0.0001_v5"
    assert p.delta == pytest.approx(table.loc["g0.0001_v5_r0", "delta"], rel=1e-12)


def test_predict_inside_the_map_interpolates_and_reports_the_distance(tiny):
    _, out, _ = tiny
    result = CliRunner().invoke(main, ["predict", "--study", str(out), "--velocity", "1", "--surface-energy",
                                       "0.01", "--json"])
    assert result.exit_code == 0, result.output
    p = json.loads(result.output)
    assert p["inside_map"] and len(p["regimes_around"]) == 4
    assert 0.0 <= p["damage_ratio_map"] <= 1.0
    assert p["distance_velocity_decades"] == pytest.approx(math.log10(5.0), rel=1e-12)
    assert p["distance_surface_energy_decades"] == pytest.approx(2.0, rel=1e-12)
    text = CliRunner().invoke(main, ["predict", "--study", str(out), "-V", "1", "-g", "0.01"]).output
    assert "regime:" in text and "nearest simulated point" in text


def test_predict_refuses_a_folder_without_a_study_and_bad_values(tmp_path, tiny):
    with pytest.raises(InputError, match="holds no study"):
        predict(tmp_path, 1.0, 0.01)
    with pytest.raises(InputError, match="velocity must be a positive"):
        predict(tiny[1], -1.0, 0.01)


def test_prepare_agglomerate_makes_the_agglomerate_the_study_run_made(tiny, tmp_path):
    """A script's preparation ahead of the study (prepare_agglomerate) is the study's own: the same
    arrays, bit for bit, from a folder with no cached packing; an existing file is kept."""
    from agglodem.setups.agglomerate import load_agglomerate
    from agglodem.sweeps.study_execution import prepare_agglomerate

    study_file, out, _ = tiny
    study = load_study(study_file)
    path = prepare_agglomerate(study, tmp_path / "ahead", 1.0)
    assert path == tmp_path / "ahead" / "agglomerates" / "gamma_1.h5"
    mine, theirs = load_agglomerate(path), load_agglomerate(out / "agglomerates" / "gamma_1.h5")
    for name in ("positions", "radii", "velocities", "angular_velocities"):
        np.testing.assert_array_equal(getattr(mine, name), getattr(theirs, name))
    for name in ("pair_i", "pair_j", "history_f", "history_i"):
        np.testing.assert_array_equal(mine.contacts[name], theirs.contacts[name])
    stamp = path.stat().st_mtime_ns
    assert prepare_agglomerate(study, tmp_path / "ahead", 1.0) == path and path.stat().st_mtime_ns == stamp


# --- the archive: a study's results apart from its folder -----------------------------------------


def test_an_archived_study_restored_elsewhere_gives_the_same_table_and_runs_nothing_again(tiny, tmp_path):
    from agglodem.sweeps.study import results_table
    from agglodem.sweeps.study_archive import ARCHIVED_FILES, COMPRESSED, archive_study, restore_archive

    study_file, out, _ = tiny
    archive = tmp_path / "archive"
    assert archive_study(out, archive) == TINY_POINTS
    assert archive_study(out, archive) == []  # nothing changed: nothing copied
    assert sorted(p.name for p in (archive / "points" / "g1_v5_r1").iterdir()) == sorted(
        n + ".gz" if n in COMPRESSED else n for n in ARCHIVED_FILES)
    assert not (archive / "agglomerates").exists()

    fresh = tmp_path / "fresh"
    assert restore_archive(archive, fresh) == TINY_POINTS
    study = load_study(fresh / "study.toml")
    pd.testing.assert_frame_equal(results_table(study, fresh), results_table(load_study(study_file), out))
    result = CliRunner().invoke(main, ["study", str(study_file), "--output", str(fresh), "--no-progress"])
    assert result.exit_code == 0, result.output
    assert "5 points: 5 already finished, 0 run now" in result.output
    assert not (fresh / "points" / "g1_v5_r1" / "snapshots").exists()  # restored, not rerun
    for name in ARCHIVED_FILES:  # the same bytes as the study wrote, the gzipped ones too
        assert (fresh / "points" / "g1_v5_r1" / name).read_bytes() == (out / "points" / "g1_v5_r1" / name).read_bytes()


def test_a_restore_keeps_the_points_a_folder_has_and_refuses_another_study(tiny, tmp_path):
    from agglodem.sweeps.study_archive import archive_study, restore_archive

    study_file, out, _ = tiny
    archive = tmp_path / "archive"
    archive_study(out, archive)
    target = tmp_path / "target"
    restore_archive(archive, target)
    mine = target / "points" / "g1_v5_r0" / "summary.json"
    mine.write_text(mine.read_text().replace('"regime"', '"regime_note": "mine", "regime"', 1))
    (target / "points" / "g1_v5_r1" / "summary.json").unlink()
    assert restore_archive(archive, target) == []  # g1_v5_r1 is there, unfinished: left to the study
    assert '"regime_note": "mine"' in mine.read_text()

    other = tmp_path / "other"
    open_output(load_study(write(tmp_path / "other.toml", TINY.replace('name = "tiny"', 'name = "tiny"\nseed = 7'))),
                other)
    with pytest.raises(InputError, match="another study"):
        restore_archive(archive, other)
    with pytest.raises(InputError, match="another study .*seed"):
        archive_study(other, archive)
    with pytest.raises(InputError, match="not a study archive"):
        restore_archive(tmp_path / "nothing", target)


def test_archiving_a_study_run_on_fewer_axes_keeps_the_archives_wider_study(tiny, tmp_path):
    from agglodem.sweeps.study_archive import archive_study, restore_archive

    _, out, _ = tiny
    archive = tmp_path / "archive"
    archive_study(out, archive)
    narrow = tmp_path / "narrow"
    narrow_toml = TINY.replace("velocities_m_s = [0.2, 5.0]\n", "velocities_m_s = [5.0]\n", 1)
    open_output(load_study(write(tmp_path / "narrow.toml", narrow_toml)), narrow)
    restore_archive(archive, narrow)  # the narrow folder gets every archived point
    assert sorted(p.name for p in (narrow / "points").iterdir()) == TINY_POINTS
    archive_study(narrow, archive)
    assert [p.name for p in load_study(archive / "study.toml").points()] == TINY_POINTS
