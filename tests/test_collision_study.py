"""A collision study (docs/collisions.md, "A collision study"): the study file's kind and impact-parameter
axis, its points and names, a run on Dask that gives one row per collision, a restart, its outcome
figure, and what a collision study refuses."""

import json

import pytest
from click.testing import CliRunner

from agglodem.cli.main import main
from agglodem.errors import InputError
from agglodem.sweeps.study_schema import load_study
from support import FAST_PREPARATION_TOML

#: Two agglomerates of 40 primaries, short preparation stages (plumbing, not the preparation's
#: targets), head-on and off-centre at two speeds, 5 us after their first contact.
COLLISIONS = f"""\
[study]
name = "tiny-collisions"
kind = "collision"

[agglomerate]
n_particles = 40

{FAST_PREPARATION_TOML}
[axes]
velocities_m_s = [0.5, 3.0]
surface_energies_j_m2 = [0.02]
impact_parameters_m = [0.0, 1e-5]

[run]
time_after_contact_s = 5e-6
"""


def _write(tmp_path, text):
    path = tmp_path / "collisions.toml"
    path.write_text(text)
    return path


def test_a_collision_study_has_one_point_per_speed_impact_parameter_and_rotation(tmp_path):
    study = load_study(_write(tmp_path, COLLISIONS))
    points = study.points()
    assert study.kind == "collision" and len(points) == 4
    assert {p.name for p in points} == {"g0.02_v0.5_b0_r0", "g0.02_v0.5_b1e-05_r0", "g0.02_v3_b0_r0",
                                        "g0.02_v3_b1e-05_r0"}
    p = points[0]
    assert p.collision and p.rotation_seed_b not in (None, p.rotation_seed)
    settings = study.collision_settings(p)
    assert settings["impact_parameter"] == p.impact_parameter and settings["rotation_seed_b"] == p.rotation_seed_b
    assert settings["end_time"] == pytest.approx(1e-7 / p.velocity + 5e-6, rel=1e-15)
    # an impact study keeps its identity: the kind enters only when it is "collision"
    assert "kind" not in load_study(preset="quick").identity()
    assert study.identity()["kind"] == "collision"
    assert study.to_toml_dict()["study"]["kind"] == "collision"


@pytest.mark.parametrize("edit, match", [
    (("impact_parameters_m = [0.0, 1e-5]", "impact_parameters_m = [0.0, 1e-5]\nangles_deg = [0, 30]"),
     "angles_deg is an axis of impacts on the wall"),
    (('kind = "collision"', 'kind = "impact"'), "impact_parameters_m is an axis of a collision study"),
    (('kind = "collision"', 'kind = "crash"'), "kind must be one of impact, collision"),
    (("impact_parameters_m = [0.0, 1e-5]", "impact_parameters_m = [-1e-6]"), "impact_parameters_m must be >= 0"),
])
def test_a_collision_study_refuses_what_it_cannot_run(tmp_path, edit, match):
    with pytest.raises(InputError, match=match):
        load_study(_write(tmp_path, COLLISIONS.replace(*edit)))


def test_a_collision_study_runs_every_collision_writes_one_table_and_restarts(tmp_path):
    path = _write(tmp_path, COLLISIONS)
    out = tmp_path / "out"
    args = ["study", str(path), "--output", str(out), "--workers", "1", "--no-progress"]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    assert "4 points: 0 already finished, 4 run now, 0 failed" in result.output
    import pandas as pd

    table = pd.read_csv(out / "results.csv")
    assert len(table) == 4 and set(table["outcome"]) <= {"miss", "bounce", "stick", "fragment", "shatter"}
    assert set(table["impact_parameter_m"]) == {0.0, 1e-5} and "angle_deg" not in table
    assert (table["n_a"] == 40).all() and (table["n_b"] == 40).all()
    # each point is the study's: speed, b and both rotations as the study gives them
    study = load_study(path)
    for p in study.points():
        config = json.loads((out / "points" / p.name / "config.json").read_text())["collision"]
        assert (config["velocity"], config["impact_parameter"]) == (p.velocity, p.impact_parameter)
        assert (config["rotation_seed"], config["rotation_seed_b"]) == (p.rotation_seed, p.rotation_seed_b)
    assert table["stop_reason"].str.len().gt(0).all() and (table["simulated_time_s"] > 0).all()
    again = CliRunner().invoke(main, args)
    assert again.exit_code == 0 and "4 already finished, 0 run now" in again.output
    plot = CliRunner().invoke(main, ["plot", str(out)])
    assert plot.exit_code == 0, plot.output
    assert (out / "figures" / "collision_outcomes.png").read_bytes()[:4] == b"\x89PNG"
    report = CliRunner().invoke(main, ["report", str(out)])
    assert report.exit_code == 2 and "holds a collision study" in report.output
