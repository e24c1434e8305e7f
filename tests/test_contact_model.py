"""The contact model's slots: named sets, refused combinations, and walls as data."""

import numpy as np
import pytest

import agglodem
from agglodem.errors import InputError
from agglodem.physics.contact.model import NAMED_MODELS, ContactModel, ContactOptions, as_model


def test_named_sets_and_their_round_trip():
    for name in NAMED_MODELS:
        model = ContactModel.named(name)
        assert model.name == name
        assert ContactModel.from_dict(model.to_dict()) == model
    assert ContactModel.named("thornton-yin") == as_model() == as_model(options=ContactOptions())
    lammps = ContactModel.named("lammps-jkr")
    assert (lammps.tangential, lammps.damping, lammps.options.bond_break) == ("linear-mindlin", "tsuji",
                                                                             "max_tension")
    with pytest.raises(InputError, match="unknown contact model 'lammps'.*lammps-jkr"):
        ContactModel.named("lammps")


@pytest.mark.parametrize("kwargs, message", [
    (dict(normal="hertz"), "'thornton-yin' peels adhesive bonds and needs the normal law 'jkr'"),
    (dict(normal="hertz", tangential="mindlin-deresiewicz", options=ContactOptions(bond_break="max_tension")),
     "bond_break = 'max_tension' belongs to the normal law 'jkr'"),
    (dict(tangential="mindlin-deresiewicz", options=ContactOptions(slide_during_peeling=True)),
     "slide_during_peeling belongs to the tangential law 'thornton-yin'"),
    (dict(tangential="linear-mindlin", damping="tsuji", options=ContactOptions(continuous_sliding_limit=True)),
     "continuous_sliding_limit"),
    (dict(tangential="linear-mindlin", damping="tsuji", options=ContactOptions(normal_damping_stiffness="hertz")),
     "normal_damping_stiffness belongs to the damping law 'restitution'"),
    (dict(tangential="linear-mindlin"), "damping 'tsuji' and tangential 'linear-mindlin' come together"),
    (dict(damping="tsuji"), "damping 'tsuji' and tangential 'linear-mindlin' come together"),
    (dict(tangential_damping_ratio=0.9), "tangential_damping_ratio belongs to the tangential law 'linear-mindlin'"),
    (dict(normal="dmt"), "normal must be one of"),
])
def test_bad_combinations_are_refused_with_what_to_change(kwargs, message):
    with pytest.raises(InputError, match=message):
        ContactModel(**kwargs)


def test_a_model_without_adhesion_refuses_a_surface_energy():
    with pytest.raises(InputError, match="has no adhesion.*use the normal law 'jkr'"):
        agglodem.Simulation([[0, 0, 1e-5]], [2.5e-6], [[0, 0, 0]], agglodem.Material(surface_energy=0.01),
                            model="hertz-mindlin")


def _drop(wall, velocity, position, model=None, steps=3000):
    sim = agglodem.Simulation([position], [2.5e-6], [velocity], agglodem.Material(), wall=wall, gravity=False,
                              dt=1e-9, angular_velocities=[[0.0, 0.0, 0.0]], model=model, threads=1)
    sim.run_steps(steps)
    return sim


@pytest.mark.parametrize("model", ["thornton-yin", "lammps-jkr"])
# sticking, then micro-slip and unloading; gross sliding. (Not near the onset of sliding: there a
# contact slides or not on rounding, and the paper's tangential dashpot switches off while sliding.)
@pytest.mark.parametrize("tangential_velocity", [(0.05, -0.02), (1.5, -1.0)])
def test_a_tilted_wall_gives_the_rotated_impact(model, tangential_velocity):
    """Walls as data: the same oblique impact on the wall z = 0 and on a wall tilted by a rotation,
    with the start rotated too, ends in the rotated state (to rounding: only the frame differs)."""
    from scipy.spatial.transform import Rotation

    rot = Rotation.from_euler("xyz", [0.4, -0.7, 1.1]).as_matrix()
    v0 = np.array([*tangential_velocity, -1.0])
    x0 = np.array([1e-6, 2e-6, 2.5523e-6])  # first touch between steps, not at one (to rounding)
    flat = _drop(True, v0, x0, model)
    tilted = _drop(agglodem.PlaneWall(point=(0.0, 0.0, 0.0), normal=tuple(rot @ [0.0, 0.0, 1.0])),
                   rot @ v0, rot @ x0, model)
    assert flat.velocities[0, 2] > 0.5 and flat.wall_hi[0, 0] == 0  # it rebounded
    np.testing.assert_allclose(tilted.velocities[0], rot @ flat.velocities[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(tilted.angular_velocities[0], rot @ flat.angular_velocities[0], rtol=0,
                               atol=1e-12 * np.abs(flat.angular_velocities).max())
    np.testing.assert_allclose(tilted.positions[0], rot @ flat.positions[0], rtol=0, atol=1e-17)


def test_two_walls_each_act_on_their_side():
    """A sphere between two parallel walls bounces off each: the loop takes walls as a list."""
    floor = agglodem.PlaneWall()
    ceiling = agglodem.PlaneWall(point=(0.0, 0.0, 8e-6), normal=(0.0, 0.0, -1.0), restitution=1.0)
    sim = _drop([floor, ceiling], [0.0, 0.0, 1.0], [0.0, 0.0, 4e-6], steps=6000)
    # up at 1 m/s: off the elastic ceiling 1.5 um away (~1.5 us), 3 um down to the floor (~4.5 us),
    # and up again at the floor's measured restitution for e = 0.90, 0.89098 (docs/model.md)
    assert sim.velocities[0, 2] == pytest.approx(0.89098, rel=2e-3)
    assert sim.wall_hi.shape[0] == 2


def test_wall_rejects_a_zero_normal():
    with pytest.raises(InputError, match="wall normal must not be zero"):
        agglodem.PlaneWall(normal=(0.0, 0.0, 0.0))


def test_an_impact_runs_another_model_and_records_it(tmp_path):
    """An agglomerate built with the paper's model, impacted with lammps-jkr: the bonds are kept,
    the tangential springs start unloaded (another law's history), and config.json says which model."""
    import json

    from golden_cases import agglomerate_path

    agg = agglodem.load_agglomerate(agglomerate_path(0.02))
    assert agg.model == ContactModel.named("thornton-yin")
    assert np.any(agg.contacts["history_f"][:, :3] != 0.0)  # prepared springs carry force
    result = agglodem.impact(agg, 1.0, model="lammps-jkr", end_time=3e-6, early_stop=False,
                             output=tmp_path / "run", threads=1)
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    assert config["contact_model"] == ContactModel.named("lammps-jkr").to_dict()
    assert result.summary["contact_model"]["name"] == "lammps-jkr"
    from agglodem.setups.impact import ImpactRun, ImpactSettings

    run = ImpactRun(agg, ImpactSettings(velocity=1.0, end_time=3e-6), model="lammps-jkr")
    assert run.sim.bonds()["i"].size == agg.n_bonds
    assert np.all(run.sim.pair_hf[:, :6] == 0.0)


def test_an_agglomerate_keeps_its_model_in_its_file(tmp_path):
    from test_agglomerate import FAST

    from agglodem.setups.agglomerate import PreparationSettings

    agg = agglodem.build_agglomerate(20, surface_energy=0.0, seed=2, model="hertz-mindlin", threads=1,
                                     settings=PreparationSettings(**FAST))
    path = agg.save(tmp_path / "agg.h5")
    again = agglodem.load_agglomerate(path)
    assert again.model == ContactModel.named("hertz-mindlin") and again == agg
    with pytest.raises(InputError, match="has no adhesion"):
        agglodem.build_agglomerate(20, surface_energy=0.01, seed=2, model="hertz-mindlin")
