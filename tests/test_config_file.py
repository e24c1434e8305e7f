"""Config files for one impact (`agglodem impact --config`), run.toml, `agglodem config defaults`."""

import json
import tomllib
import warnings

import pytest
from click.testing import CliRunner

from agglodem.cli.main import main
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
    for s in SETTINGS:
        if s.toml is None and s.table != "run":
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
