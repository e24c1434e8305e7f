"""Config files for one impact (`agglodem impact --config`) and a build (`agglodem build --config`),
run.toml and X.build.toml, `agglodem config defaults`."""

import json
import tomllib
import warnings

import pytest
from click.testing import CliRunner

from agglodem.cli.main import main
from agglodem.settings.build import BUILD_SETTINGS
from agglodem.settings.config_file import config_key, read_impact_config
from agglodem.settings.definitions import SETTINGS
from agglodem.errors import InputError

#: fields of summary.json that are wall-clock or path facts, not results
NOT_RESULTS = {"wall_time_s", "particle_steps_per_s", "output", "agglomerate_path"}


@pytest.fixture(scope="module")
def agglomerate_file(tmp_path_factory):
    from test_agglomerate import FAST

    import agglodem
    from agglodem.setups.agglomerate import PreparationSettings, PreparationWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PreparationWarning)
        agg = agglodem.build_agglomerate(20, surface_energy=0.02, seed=3, threads=1,
                                         settings=PreparationSettings(**FAST))
    return agg.save(tmp_path_factory.mktemp("agg") / "agg.h5")


def _results(run_dir):
    summary = json.loads((run_dir / "summary.json").read_text())
    return {k: v for k, v in summary.items() if k not in NOT_RESULTS and "wall" not in k}


def _impact(*args):
    result = CliRunner().invoke(main, ["impact", *map(str, args), "--no-figures", "--threads", "1"])
    assert result.exit_code == 0, result.output
    return result


def test_config_defaults_is_toml_with_every_setting_at_its_default():
    text = CliRunner().invoke(main, ["config", "defaults"]).output
    tables = tomllib.loads(text)
    printed = {(t, k): v for t, body in tables.items() for k, v in body.items() if not isinstance(v, dict)}
    printed.update({("agglomerate.preparation", k): v for k, v in tables["agglomerate"]["preparation"].items()})
    for s in (*SETTINGS, *BUILD_SETTINGS):
        if s.toml is None and s.table not in ("run", "agglomerate", "collision"):
            assert f"{s.flag or s.name}" in text  # listed as a command-line setting
            continue
        key = (s.table, config_key(s))
        commented = f"# {config_key(s)} =" in text
        if s.default is None or s.required or s.unset:
            assert key not in printed and commented, s.name
        else:
            default = list(s.default) if isinstance(s.default, tuple) else s.default
            assert printed[key] == default, s.name


def test_a_run_folder_holds_run_toml_and_rerunning_it_gives_the_same_run(tmp_path, agglomerate_file):
    first = tmp_path / "first"
    _impact(agglomerate_file, "--velocity", 0.5, "--rotation-seed", 4, "--end-time", 4e-6, "--friction", 0.4,
            "--wall-restitution", 0.8, "--output", first)
    config = tomllib.loads((first / "run.toml").read_text())
    assert config["run"]["velocity_m_s"] == 0.5 and config["run"]["rotation_seed"] == 4
    assert config["material"]["friction"] == 0.4 and config["material"]["wall_restitution"] == 0.8
    again = tmp_path / "again"
    _impact(agglomerate_file, "--config", first / "run.toml", "--output", again)
    assert _results(again) == _results(first)
    assert json.loads((again / "config.json").read_text())["material"] == \
        json.loads((first / "config.json").read_text())["material"]


def test_flags_override_the_config_file_key_by_key(tmp_path, agglomerate_file):
    config = tmp_path / "run.toml"
    config.write_text("[run]\nvelocity_m_s = 1.0\nend_time_s = 3e-6\n\n[material]\nfriction = 0.5\n")
    out = tmp_path / "out"
    _impact(agglomerate_file, "--config", config, "--velocity", 0.25, "--output", out)
    saved = json.loads((out / "config.json").read_text())
    assert saved["impact"]["velocity"] == 0.25 and saved["impact"]["end_time"] == 3e-6
    assert saved["material"]["friction"] == 0.5


def test_an_unknown_key_names_the_table_and_the_known_keys(tmp_path):
    config = tmp_path / "run.toml"
    config.write_text("[run]\nvelocity = 1.0\n")
    with pytest.raises(InputError, match=r"unknown key velocity in \[run\]; known keys: .*velocity_m_s"):
        read_impact_config(config)
    config.write_text("[axes]\nvelocities_m_s = [1.0]\n")
    with pytest.raises(InputError, match=r"unknown table \[axes\]"):
        read_impact_config(config)


def test_a_value_out_of_range_in_the_file_is_refused_with_its_unit(tmp_path):
    config = tmp_path / "run.toml"
    config.write_text("[material]\nrestitution = 1.5\n")
    with pytest.raises(InputError, match=r"restitution.*\(0, 1\]"):
        read_impact_config(config)


def test_without_a_velocity_the_impact_says_where_to_give_it(tmp_path, agglomerate_file):
    config = tmp_path / "run.toml"
    config.write_text("[run]\nend_time_s = 3e-6\n")
    result = CliRunner().invoke(main, ["impact", str(agglomerate_file), "--config", str(config), "--output",
                                       str(tmp_path / "out")])
    assert result.exit_code == 2
    assert "give --velocity V [m/s] (or velocity_m_s in [run] of --config)" in result.output
    assert not (tmp_path / "out").exists()


def test_no_progress_keeps_the_bar_out_of_a_log(tmp_path, agglomerate_file):
    args = [agglomerate_file, "-V", "0.5", "--end-time", "3e-6"]
    shown = _impact(*args, "--output", tmp_path / "a")
    assert "impact V=0.5 m/s" in shown.stderr
    quiet = _impact(*args, "--output", tmp_path / "b", "--no-progress")
    assert "impact V=0.5 m/s" not in quiet.stderr and "it/s" not in quiet.stderr and "step/s" not in quiet.stderr
    assert json.loads(quiet.stdout)["steps"] == json.loads(shown.stdout)["steps"]


def test_a_run_ending_at_a_snapshot_time_lists_each_time_once_in_its_pvd(tmp_path, agglomerate_file):
    import re

    import agglodem
    from agglodem.setups.impact import contact_time_after_release

    out = tmp_path / "out"
    # a study's fixed end (time_after_contact): the end, 2 us after contact, is also the last snapshot time
    agglodem.impact(agglomerate_file, 1.0, end_time=contact_time_after_release(1e-7, 1.0) + 2e-6,
                    snapshot_times=(0.0, 1e-6, 2e-6), output=out, threads=1)
    for kind in ("particles", "bonds"):
        times = re.findall(r'timestep="([^"]+)"', (out / "snapshots" / f"{kind}.pvd").read_text())
        assert len(times) == 3 and len(set(times)) == 3, times


# --- agglodem build --config ----------------------------------------------------------------------


def _build(*args):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # short stages do not converge (PreparationWarning)
        result = CliRunner().invoke(main, ["build", *map(str, args), "--threads", "1", "--no-progress"])
    assert result.exit_code == 0, result.output
    return result


def _same_agglomerate(a, b):
    """Bit for bit: every array, the contacts, and what the preparation recorded but its wall times."""
    import numpy as np

    arrays = ("positions", "radii", "velocities", "angular_velocities")
    for name in arrays:
        x, y = np.asarray(getattr(a, name)), np.asarray(getattr(b, name))
        assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), name
    assert set(a.contacts) == set(b.contacts)
    for name in a.contacts:
        assert np.asarray(a.contacts[name]).tobytes() == np.asarray(b.contacts[name]).tobytes(), name

    def log(agg):
        return [{k: v for k, v in stage.items() if "wall" not in k} for stage in agg.log]

    assert (a.surface_energy, a.material, a.model, a.seed, a.settings, a.packing, log(a)) == \
        (b.surface_energy, b.material, b.model, b.seed, b.settings, b.packing, log(b))


@pytest.fixture
def loose_packings_written(monkeypatch):
    """Stages as short as these tests' leave loose packings, which `agglodem build` would not write
    (tests/test_cli_failures.py): these tests are of the files, so take them as holding together."""
    from agglodem.setups import agglomerate

    monkeypatch.setattr(agglomerate.Agglomerate, "holds_together", property(lambda self: True))


def test_a_build_records_its_settings_and_a_rebuild_from_them_is_bit_identical(tmp_path, loose_packings_written):
    from test_settings import FAST_FLAGS

    from agglodem.setups.agglomerate import load_agglomerate

    family = tmp_path / "family"
    _build("-N", 24, "-g", 1e-5, 0.02, "--seed", 5, "--friction", 0.4, "--torque-arm", "radius", *FAST_FLAGS,
           "-o", family)
    assert sorted(p.name for p in family.iterdir()) == ["gamma_0.02.build.toml", "gamma_0.02.h5",
                                                        "gamma_1e-05.build.toml", "gamma_1e-05.h5"]
    record = tomllib.loads((family / "gamma_0.02.build.toml").read_text())
    assert {k: v for k, v in record["agglomerate"].items() if k != "preparation"} == {
        "n_particles": 24, "diameter_m": 5e-6, "seed": 5, "surface_energies_j_m2": [0.02]}
    assert record["agglomerate"]["preparation"]["ramp_updates"] == 8
    assert record["material"]["friction"] == 0.4 and "surface_energy_j_m2" not in record["material"]
    assert record["model"]["torque_arm"] == "radius" and record["model"]["name"] == "custom"
    # one member of the family, prepared alone from its record: the same packing, the same agglomerate
    again = tmp_path / "again.h5"
    _build("--config", family / "gamma_0.02.build.toml", "-o", again)
    _same_agglomerate(load_agglomerate(again), load_agglomerate(family / "gamma_0.02.h5"))
    assert tomllib.loads((tmp_path / "again.build.toml").read_text()) == record
    # flags override the file key by key
    other = tmp_path / "other.h5"
    _build("--config", family / "gamma_0.02.build.toml", "-N", 20, "--wall-friction", 0.1, "-g", 0.03, "-o", other)
    changed = tomllib.loads((tmp_path / "other.build.toml").read_text())
    assert changed["agglomerate"]["n_particles"] == 20 and changed["agglomerate"]["surface_energies_j_m2"] == [0.03]
    assert changed["material"]["wall_friction"] == 0.1 and changed["material"]["friction"] == 0.4
    assert changed["agglomerate"]["seed"] == 5 and changed["agglomerate"]["preparation"] == record["agglomerate"][
        "preparation"]
    assert load_agglomerate(other).n_particles == 20


@pytest.mark.parametrize("text, message", [
    ("[agglomerate]\nn_primaries = 30\n",
     r"unknown key n_primaries in \[agglomerate\]; known keys: cross_friction, cross_restitution, "
     r"cross_surface_energy_j_m2, diameter_m, mix_arrangement, mix_density_kg_m3, mix_fraction, .*n_particles, seed, "
     r"size_distribution, size_file, size_spread, surface_energies_j_m2"),
    ("[run]\nvelocity_m_s = 1.0\n",
     r"unknown table \[run\]; a build config has \[material\], \[model\], \[agglomerate\], "
     r"\[agglomerate.preparation\]"),
    ("[agglomerate.prep]\nramp_time_s = 1e-5\n", r"unknown table \[agglomerate.prep\]"),
    ("[agglomerate.preparation]\nramp_time = 1e-5\n",
     r"unknown key ramp_time in \[agglomerate.preparation\]; known keys: .*ramp_time_s"),
    ("[agglomerate]\nsurface_energies_j_m2 = [0.02, 12]\n",
     r"\[agglomerate\] surface_energies_j_m2 must be in \[0, 10\] \(J/m\^2\), got 12 in it"),
    ("[agglomerate]\nn_particles = 1\n", r"\[agglomerate\] n_particles must be an integer >= 2, got 1"),
    ("[material]\nsurface_energy_j_m2 = 0.02\n", r"unknown key surface_energy_j_m2 in \[material\]"),
])
def test_a_build_config_with_an_unknown_or_bad_key_is_one_line_naming_it(tmp_path, text, message):
    import re

    config = tmp_path / "build.toml"
    config.write_text(text)
    result = CliRunner().invoke(main, ["build", "--config", str(config), "-g", "0.02", "-o", str(tmp_path / "a.h5")])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and re.search(message, lines[0]), result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["build.toml"]


def test_a_build_without_surface_energies_says_where_to_give_them(tmp_path):
    config = tmp_path / "build.toml"
    config.write_text("[agglomerate]\nn_particles = 30\n")
    result = CliRunner().invoke(main, ["build", "--config", str(config), "-o", str(tmp_path / "a.h5")])
    assert result.exit_code == 2
    assert "give --surface-energy G [G ...] [J/m^2] (or surface_energies_j_m2 in [agglomerate] of --config)" in \
        result.output


def test_a_config_file_value_is_named_by_its_key(tmp_path):
    config = tmp_path / "run.toml"
    config.write_text("[run]\nvelocity_m_s = -1.0\n")
    with pytest.raises(InputError, match=r"\[run\] velocity_m_s must be positive \(m/s\), got -1.0"):
        read_impact_config(config)


@pytest.mark.parametrize("command, tables, reader", [
    ("build", {"material", "model", "agglomerate"}, "read_build_config"),
    ("impact", {"material", "model", "run"}, "read_impact_config"),
])
def test_config_defaults_for_a_command_is_a_config_file_it_reads(tmp_path, command, tables, reader):
    from agglodem.settings import config_file

    text = CliRunner().invoke(main, ["config", "defaults", "--for", command]).output
    assert set(tomllib.loads(text)) == tables
    path = tmp_path / "defaults.toml"
    path.write_text(text)
    values = getattr(config_file, reader)(path)
    if command == "build":
        # surface energies: required; size_file and the second material's mix_* values: omitted by default
        # (no file; the first material's), and TOML has no null
        omitted = {s.name for s in BUILD_SETTINGS} - set(values["preparation"])
        assert {"surface_energies", "size_file", "mix_density", "cross_surface_energy"} <= omitted
        assert omitted == {s.name for s in BUILD_SETTINGS if s.default is None}
        assert values["preparation"]["n_particles"] == 5000 and values["preparation"]["seed"] == 0
        assert "# surface_energies_j_m2 =" in text
        assert tomllib.loads(text)["agglomerate"]["preparation"]["ramp_updates"] == 200
