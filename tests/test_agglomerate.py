"""Agglomerate preparation (SPEC 7): targets scaled to small N, exact files, bad input."""

import json
import math
import warnings

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from agglodem.cli.build import command as build_command
from agglodem.errors import FileFormatError, InputError
from agglodem.io.hdf5_state import write_state
from agglodem.physics.materials import Material
from agglodem.setups import agglomerate as prep
from agglodem.setups.agglomerate import (
    PreparationSettings,
    PreparationWarning,
    agglomerate_radius,
    build_agglomerate,
    build_family,
    insert_random,
    load_agglomerate,
    preparation_time_step,
    residual_kinetic_energy_threshold,
)

N_SMALL = 300
FAMILY_GAMMAS = (1e-7, 0.02)
#: Paper targets for 5000 primaries of 5 um (SPEC 7); at the same phi, D scales as N^(1/3).
D_5000, PHI_TARGET = 105e-6, 0.54

#: Short stages: for tests of files and plumbing, not of the targets.
FAST = dict(packing_min_time=4e-6, packing_max_time=12e-6, ramp_time=4e-6, ramp_updates=8, relax_min_time=0.0,
            relax_max_time=4e-6, quiet_time=2e-6, check_interval=2e-6)


def fast_build(n=200, gamma=1e-5, seed=1):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PreparationWarning)
        return build_agglomerate(n, surface_energy=gamma, seed=seed, threads=1, settings=PreparationSettings(**FAST))


@pytest.fixture(scope="module")
def family():
    """A small family at the default settings: one packing, two surface energies."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", PreparationWarning)
        return build_family(FAMILY_GAMMAS, n_particles=N_SMALL, seed=3, threads=1)


@pytest.fixture(scope="module")
def small():
    return fast_build()


# --- measures and stages ----------------------------------------------------------------------


def test_sqrt_five_thirds_radius_of_gyration_is_the_radius_of_a_uniform_ball():
    rng = np.random.default_rng(7)
    x = rng.uniform(-1, 1, size=(400_000, 3))
    x = 3e-5 * x[np.einsum("ij,ij->i", x, x) <= 1]
    assert agglomerate_radius(x) == pytest.approx(3e-5, rel=2e-3)  # sampling noise ~ 1/sqrt(n)


def test_random_insertion_places_non_overlapping_spheres_inside_the_region():
    r, region = 2.5e-6, 30e-6
    x = insert_random(500, r, region, np.random.default_rng(0))
    assert np.all(np.linalg.norm(x, axis=1) <= region - r)
    d = np.linalg.norm(x[:, None] - x[None], axis=2) + np.eye(500)
    assert d.min() >= 2 * r
    assert np.array_equal(x, insert_random(500, r, region, np.random.default_rng(0)))


def test_ramp_step_resolves_the_gamma_one_bond_period():
    m = Material()
    assert preparation_time_step(1.0, 2.5e-6, m) == 5.3e-9  # 13.7 steps of 1.3e-8 s per period, 33.5 of 5.3e-9
    assert preparation_time_step(0.02, 2.5e-6, m) == 1.3e-8
    assert preparation_time_step(0.0, 2.5e-6, m) == 1.3e-8


def test_residual_threshold_is_a_fraction_of_a_bond_cycle_at_low_gamma():
    s, m = PreparationSettings(), Material()
    w = 0.935503 * 3 * math.pi * 1e-7 * 1.25e-6 * 4.09e-12  # P_c alpha_F at gamma = 1e-7
    assert residual_kinetic_energy_threshold(1e-7, 2.5e-6, m, s) == pytest.approx(1e-2 * w, rel=2e-3)
    assert residual_kinetic_energy_threshold(1.0, 2.5e-6, m, s) == s.residual_kinetic_energy


# --- targets, scaled to N -----------------------------------------------------------------------


def test_packing_diameter_scales_as_cube_root_of_n(family):
    d_target = D_5000 * (N_SMALL / 5000) ** (1 / 3)
    for a in family:
        assert a.packing["diameter_m"] == pytest.approx(d_target, rel=0.05)


def scaled_solid_fraction(n):
    """0.54 carried to N with the measured finite-size law phi(N) ~ phi_inf (1 + 0.62 N^(-1/3)).

    R_agg from the centres leaves out part of the outer shell, which weighs more at small N
    (docs/preparation.md: 0.538 at N = 5000, 0.567 +- 0.009 at N = 300 over five seeds).
    """
    return PHI_TARGET * (1 + 0.62 * n ** (-1 / 3)) / (1 + 0.62 * 5000 ** (-1 / 3))


def test_packing_solid_fraction_meets_the_target_scaled_to_n(family):
    assert family[0].packing["solid_fraction"] == pytest.approx(scaled_solid_fraction(N_SMALL), abs=0.02)


def test_family_members_come_from_one_packing(family):
    a, b = family
    assert a.packing == b.packing
    assert [s["stage"] for s in a.log[:2]] == ["insertion", "packing"] and a.log[:2] == b.log[:2]
    assert [x.surface_energy for x in family] == list(FAMILY_GAMMAS)
    assert [x.material.surface_energy for x in family] == list(FAMILY_GAMMAS)


def test_every_member_holds_together_in_a_quiet_relaxation(family):
    for a in family:
        quiet = a.log[-1]
        assert quiet["stage"] == "quiet" and quiet["drag_rate_1_s"] == 0 and quiet["centripetal_acceleration_m_s2"] == 0
        assert quiet["bond_breaks"] == 0
        assert quiet["fragments"] == 1
        assert a.holds_together


def test_every_member_ends_below_its_residual_kinetic_energy(family):
    for a in family:
        relax = a.log[-2]
        assert relax["stage"] == "relaxation" and relax["converged"]
        threshold = relax["kinetic_energy_threshold_j"]
        assert a.kinetic_energy_per_particle < threshold


def test_high_gamma_jkr_overlap_compacts_but_low_gamma_does_not(family):
    low, high = family
    assert low.solid_fraction == pytest.approx(low.packing["solid_fraction"], abs=0.01)
    assert high.solid_fraction >= low.solid_fraction


def test_restart_from_an_agglomerate_keeps_every_bond(family):
    a = family[0]
    sim = a.simulation()
    assert sim.bonds()["i"].size == a.n_bonds
    assert sim.bond_break_events == 0  # the counters start at zero in the file
    sim.run_steps(1000)
    assert sim.bond_break_events == 0


# --- files ------------------------------------------------------------------------------------


def test_reload_round_trip_is_exact(family, tmp_path):
    for a in family:
        path = a.save(tmp_path / f"g{a.surface_energy:g}.h5")
        b = load_agglomerate(path)
        assert b == a
        for name in ("positions", "radii", "velocities", "angular_velocities"):
            assert getattr(b, name).tobytes() == getattr(a, name).tobytes()
        assert b.material == a.material and b.options == a.options and b.settings == a.settings


def test_reloaded_agglomerate_runs_exactly_as_the_original(small, tmp_path):
    b = load_agglomerate(small.save(tmp_path / "a.h5"))
    s1, s2 = small.simulation(), b.simulation()
    s1.run_steps(300)
    s2.run_steps(300)
    assert s1.positions.tobytes() == s2.positions.tobytes()
    assert s1.pair_hf.tobytes() == s2.pair_hf.tobytes()


def _contents(path):
    out = {}
    with h5py.File(path, "r") as f:
        for key, value in f.attrs.items():
            if key != "created_utc":
                out[key] = value
        f.visititems(lambda name, node: out.__setitem__(name, node[()].tobytes())
                     if isinstance(node, h5py.Dataset) else None)
    log = out.pop("preparation_log")
    return out, log


def test_same_seed_gives_the_same_file(small, tmp_path):
    again = fast_build()
    (c1, log1), (c2, log2) = _contents(small.save(tmp_path / "a.h5")), _contents(again.save(tmp_path / "b.h5"))
    assert c1 == c2
    def without_wall_time(text):
        return [{k: v for k, v in stage.items() if k != "wall_time_s"} for stage in json.loads(text)]

    assert without_wall_time(log1) == without_wall_time(log2)
    other = fast_build(seed=2)
    assert not np.array_equal(other.positions, small.positions)


def test_interrupted_save_leaves_no_file(small, tmp_path, monkeypatch):
    def fail(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(h5py.Group, "create_dataset", fail)
    with pytest.raises(KeyboardInterrupt):
        small.save(tmp_path / "a.h5")
    assert list(tmp_path.iterdir()) == []


# --- bad input --------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [1, 0, -5, 2.5, True])
def test_fewer_than_two_particles_is_refused(n):
    with pytest.raises(InputError, match="n_particles"):
        build_agglomerate(n, surface_energy=1e-5)


@pytest.mark.parametrize("gamma", [-1e-9, 10.5, math.nan, math.inf, "0.1", [1e-5, 11.0], []])
def test_surface_energy_outside_zero_to_ten_is_refused(gamma):
    with pytest.raises(InputError, match="surface.energ"):
        build_agglomerate(10, surface_energy=gamma)


def test_unwritable_output_is_refused(small, tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        small.save(tmp_path / "missing" / "a.h5")
    with pytest.raises(InputError, match="directory"):
        small.save(tmp_path)


def test_a_file_that_is_not_an_agglomerate_is_refused(tmp_path, small):
    text = tmp_path / "a.txt"
    text.write_text("not hdf5")
    with pytest.raises(FileFormatError, match="not an HDF5"):
        load_agglomerate(text)
    other = tmp_path / "c.h5"
    write_state(other, "checkpoint", {"positions": np.zeros((2, 3))})
    with pytest.raises(FileFormatError, match="checkpoint"):
        load_agglomerate(other)
    with pytest.raises(InputError, match="no such file"):
        load_agglomerate(tmp_path / "none.h5")


def test_an_agglomerate_of_another_layout_or_format_version_is_refused(tmp_path, small):
    path = small.save(tmp_path / "a.h5")
    with h5py.File(path, "r+") as f:
        f.attrs["agglomerate_layout_version"] = np.int64(99)
    with pytest.raises(FileFormatError, match="layout version 99"):
        load_agglomerate(path)
    path = small.save(tmp_path / "b.h5")
    with h5py.File(path, "r+") as f:
        f.attrs["agglodem_format_version"] = np.int64(99)
    with pytest.raises(FileFormatError, match="format version 99"):
        load_agglomerate(path)
    path = small.save(tmp_path / "c.h5")
    with h5py.File(path, "r+") as f:
        del f["contacts/history_f"]
    with pytest.raises(FileFormatError, match="lacks"):
        load_agglomerate(path)


# --- command line -----------------------------------------------------------------------------


@pytest.fixture
def fast_cli(monkeypatch):
    class Fast(PreparationSettings):
        def __init__(self, **kwargs):
            super().__init__(**{**FAST, **kwargs})

    monkeypatch.setattr(prep, "PreparationSettings", Fast)
    # stages this short leave loose packings, which the CLI would not write (tests/test_cli_failures.py):
    # these tests are of the files, so take them as holding together
    monkeypatch.setattr(prep.Agglomerate, "holds_together", property(lambda self: True))


def test_cli_builds_one_file_per_surface_energy_in_a_folder(tmp_path, fast_cli):
    out = tmp_path / "family"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PreparationWarning)
        result = CliRunner().invoke(build_command, ["--particles", "200", "--surface-energy", "1e-5", "0.02",
                                                    "--seed", "4", "--threads", "1", "--no-progress",
                                                    "--output", str(out)])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.iterdir()) == ["gamma_0.02.build.toml", "gamma_0.02.h5", "gamma_1e-05.build.toml",
                                                     "gamma_1e-05.h5"]  # each file and its settings
    a, b = load_agglomerate(out / "gamma_1e-05.h5"), load_agglomerate(out / "gamma_0.02.h5")
    assert a.packing == b.packing and a.seed == b.seed == 4
    for word in ("D =", "phi =", "coordination =", "KE/particle =", "bonds =", "wall time ="):
        assert result.output.count(word) == 3  # the packing and two members


def test_cli_interrupted_build_writes_no_file_for_the_unfinished_member(tmp_path, fast_cli, monkeypatch):
    real_finish = prep.finish
    calls = []

    def finish(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real_finish(*args, **kwargs)

    monkeypatch.setattr(prep, "finish", finish)
    out = tmp_path / "family"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PreparationWarning)
        result = CliRunner().invoke(build_command, ["-N", "200", "-g", "1e-5", "0.02", "--threads", "1",
                                                    "--no-progress", "-o", str(out)])
    assert result.exit_code == 130
    # complete; no temporary file left
    assert sorted(p.name for p in out.iterdir()) == ["gamma_1e-05.build.toml", "gamma_1e-05.h5"]


@pytest.mark.parametrize("args, message", [
    (["-N", "1", "-g", "0.1"], "--particles must be an integer >= 2"),
    (["-N", "100", "-g", "12"], "surface_energy must be in"),
    (["-N", "100", "-g", "0.1", "0.1"], "distinct"),
])
def test_cli_bad_input_is_a_clear_error(tmp_path, args, message):
    result = CliRunner().invoke(build_command, [*args, "-o", str(tmp_path / "a.h5")])
    assert result.exit_code == 2
    assert message in result.output
    assert list(tmp_path.iterdir()) == []


def test_cli_refuses_an_unwritable_output_before_building(tmp_path):
    result = CliRunner().invoke(build_command, ["-N", "100", "-g", "0.1", "-o", str(tmp_path / "no" / "a.h5")])
    assert result.exit_code == 2 and "does not exist" in result.output
    (tmp_path / "a.h5").write_text("")
    result = CliRunner().invoke(build_command, ["-N", "100", "-g", "0.1", "-o", str(tmp_path / "a.h5")])
    assert result.exit_code == 2 and "--overwrite" in result.output
