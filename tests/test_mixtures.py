"""Two-material agglomerates (docs/mixtures.md): unlike pairs against theory, each pair type and each
species against the wall with its own parameters, the mixing rules and their overrides, the build
(random and core-shell), the impact's measures per species, the CLI and its record, bad input."""

import math
import warnings

import numpy as np
import pytest

import agglodem
from agglodem.errors import InputError
from agglodem.physics.materials import Material, effective_modulus, particle_mass
from agglodem.physics.species import CrossPair, pair_type
from agglodem.setups.agglomerate import PreparationWarning, preparation_time_step
from agglodem.setups.mixture import Mixture

R1, R2 = 2.5e-6, 2.5e-6
#: species 1: denser, four times stiffer, its own nu, mu and e
SECOND = dict(density=3000.0, youngs_modulus=4.0e8, poisson_ratio=0.25, friction=0.5)


def _e_star(a: Material, b: Material):
    return effective_modulus(a.youngs_modulus, a.poisson_ratio, b.youngs_modulus, b.poisson_ratio)


def _unlike_pair(materials, speed, dt, gap, cross=None, r1=R1, r2=R2):
    """Species 0 (radius r1) and 1 (r2) approaching head-on along x at relative speed `speed`, centre of
    mass at rest."""
    m1, m2 = particle_mass(r1, materials[0].density), particle_mass(r2, materials[1].density)
    x = np.array([[0.0, 0.0, 0.0], [r1 + r2 + gap, 0.0, 0.0]])
    v = np.array([[speed * m2 / (m1 + m2), 0.0, 0.0], [-speed * m1 / (m1 + m2), 0.0, 0.0]])
    return agglodem.Simulation(x, [r1, r2], v, materials, species=[0, 1], cross_pair=cross, wall=False,
                               gravity=False, dt=dt, threads=1)


def test_an_unlike_hertz_pair_has_the_contact_time_and_overlap_of_both_materials():
    """Hertz (gamma = 0), undamped: t_c = 2.8683 (m*^2/(R* E*^2 V))^(1/5), delta_max = (15 m* V^2/(16 E*
    sqrt R*))^(2/5), with E* from both materials' E and nu and m* from each one's density
    (docs/mixtures.md). At 2000 steps a contact, Verlet's error is ~1e-6 and the contact's ends are
    found to a step: 1e-3."""
    a, b = Material(restitution=1.0), Material(restitution=1.0, **SECOND)
    r1, r2 = 1.5e-6, 4.0e-6
    speed = 0.5
    r_red = r1 * r2 / (r1 + r2)
    m1, m2 = particle_mass(r1, a.density), particle_mass(r2, b.density)
    m_red = m1 * m2 / (m1 + m2)
    e_star = _e_star(a, b)
    t_c = 2.8683 * (m_red**2 / (r_red * e_star**2 * speed)) ** 0.2
    delta_max = (15.0 * m_red * speed**2 / (16.0 * e_star * math.sqrt(r_red))) ** 0.4
    dt = t_c / 2000
    sim = _unlike_pair((a, b), speed, dt, gap=0.0, r1=r1, r2=r2)
    assert sim.masses[1] == pytest.approx(m2, rel=1e-15)
    touching, deepest, steps = True, 0.0, 0
    while touching:
        sim.run_steps(1)
        steps += 1
        overlap = r1 + r2 - (sim.positions[1, 0] - sim.positions[0, 0])
        deepest = max(deepest, overlap)
        touching = overlap > 0.0
    assert steps * dt == pytest.approx(t_c, rel=1e-3)
    assert deepest == pytest.approx(delta_max, rel=1e-3)
    assert sim.velocities[0, 0] - sim.velocities[1, 0] == pytest.approx(-speed, rel=1e-5)


@pytest.mark.parametrize("cross, gamma_ab", [(None, math.sqrt(0.02 * 0.08)), (CrossPair(surface_energy=0.01), 0.01)])
def test_an_unlike_jkr_pair_rests_at_the_zero_load_overlap_of_the_cross_surface_energy(cross, gamma_ab):
    """A bonded unlike pair brought to rest by its damping sits at alpha_0 = a0^2/(3 R*),
    a0 = (9 pi gamma_01 R*^2 / E*)^(1/3), gamma_01 = sqrt(gamma_0 gamma_1) by the rule or the
    override (docs/mixtures.md); the relaxation is converged to 1e-6 (as the one-material test)."""
    a = Material(restitution=0.3, surface_energy=0.02)
    b = Material(restitution=0.3, surface_energy=0.08, **SECOND)
    r_red = R1 * R2 / (R1 + R2)
    a0 = (9.0 * math.pi * gamma_ab * r_red**2 / _e_star(a, b)) ** (1.0 / 3.0)
    alpha0 = a0**2 / (3.0 * r_red)
    dt = 0.5 * min(preparation_time_step(0.08, R1, m) for m in (a, b))
    sim = _unlike_pair((a, b), 0.0, dt, gap=0.0, cross=cross)
    assert sim.pair_surface_energies[pair_type(0, 1, 2)] == pytest.approx(gamma_ab, rel=1e-15)
    sim.run_steps(40000)
    overlap = 2 * R1 - (sim.positions[1, 0] - sim.positions[0, 0])
    assert sim.bonds()["i"].size == 1
    assert overlap == pytest.approx(alpha0, rel=1e-6)


@pytest.mark.parametrize("order", ["grouped", "interleaved"])
def test_every_pair_type_and_every_species_on_the_wall_gets_its_own_hertz_force(order):
    """Three pairs (0-0, 0-1, 1-1) pressed to the same overlap, and one primary of each species on the
    wall: the force of each is 4/3 E* sqrt(R*) alpha^(3/2) with its own E* (docs/mixtures.md;
    rounding only: 1e-12). The particles' order does not matter: each pair type's pass takes its own."""
    a = Material(restitution=1.0, wall_youngs_modulus=2.0e9)
    b = Material(restitution=1.0, **SECOND)
    alpha = 20e-9
    r = 2.5e-6
    pairs = [(0, 0), (0, 1), (1, 1)]
    x, species = [], []
    for k, (sa, sb) in enumerate(pairs):
        x += [[k * 30e-6, 0.0, 50e-6], [k * 30e-6 + 2 * r - alpha, 0.0, 50e-6]]
        species += [sa, sb]
    for k, s in enumerate((0, 1)):  # on the wall, alpha into it
        x.append([100e-6 + k * 30e-6, 0.0, r - alpha])
        species.append(s)
    x, species = np.array(x), np.array(species)
    if order == "interleaved":
        perm = np.array([6, 1, 4, 0, 7, 3, 2, 5])
        x, species = x[perm], species[perm]
    else:
        perm = np.arange(8)
    sim = agglodem.Simulation(x, np.full(8, r), np.zeros((8, 3)), (a, b), species=species, gravity=False, dt=1e-10,
                              threads=1)
    force = sim.acc * sim.masses[:, None]
    where = {int(p): k for k, p in enumerate(perm)}  # original index -> row
    materials = (a, b)
    for k, (sa, sb) in enumerate(pairs):
        expected = 4.0 / 3.0 * _e_star(materials[sa], materials[sb]) * math.sqrt(r / 2) * alpha**1.5
        i, j = where[2 * k], where[2 * k + 1]
        assert -force[i, 0] == pytest.approx(expected, rel=1e-12)
        assert force[j, 0] == pytest.approx(expected, rel=1e-12)
    wall = Material(youngs_modulus=2.0e9)  # the wall is the first material's wall, for both species
    for k, s in enumerate((0, 1)):
        m = materials[s]
        e_wall = effective_modulus(m.youngs_modulus, m.poisson_ratio, wall.youngs_modulus, a.poisson_ratio)
        expected = 4.0 / 3.0 * e_wall * math.sqrt(r) * alpha**1.5
        assert force[where[6 + k], 2] == pytest.approx(expected, rel=1e-12)


def test_the_rayleigh_time_and_the_masses_follow_each_species():
    a, b = Material(), Material(**SECOND)
    x = np.array([[0.0, 0.0, 0.0], [10e-6, 0.0, 0.0]])
    sim = agglodem.Simulation(x, [R1, R2], np.zeros((2, 3)), (a, b), species=[0, 1], wall=False, gravity=False)
    from agglodem.physics.materials import rayleigh_time

    assert sim.rayleigh_time == min(rayleigh_time(R1, a.density, a.youngs_modulus, a.poisson_ratio),
                                    rayleigh_time(R2, b.density, b.youngs_modulus, b.poisson_ratio))
    assert sim.masses[1] / sim.masses[0] == pytest.approx(b.density / a.density, rel=1e-15)


def test_a_checkpoint_of_a_mixture_continues_bit_for_bit_with_its_pair_surface_energies():
    a = Material(restitution=0.5, surface_energy=0.02)
    b = Material(restitution=0.5, surface_energy=0.05, **SECOND)
    dt = 0.5 * min(preparation_time_step(0.05, R1, m) for m in (a, b))
    sim = _unlike_pair((a, b), 0.3, dt, gap=0.0)
    sim.pair_surface_energies = [0.02, 0.03, 0.05]
    sim.run_steps(500)
    arrays, scalars = sim.checkpoint_state()
    sim.run_steps(700)
    again = _unlike_pair((a, b), 0.3, dt, gap=0.0)
    again.restore_state(arrays, scalars)
    np.testing.assert_array_equal(again.pair_surface_energies, [0.02, 0.03, 0.05])
    again.run_steps(700)
    np.testing.assert_array_equal(again.positions, sim.positions)
    np.testing.assert_array_equal(again.velocities, sim.velocities)


@pytest.mark.parametrize("kwargs, match", [
    (dict(species=[0, 2]), "species must be in 0 .. 1"),
    (dict(species=[0, 1, 1]), "one entry per particle"),
    (dict(species=[0, 0.5]), "whole numbers"),
    (dict(species=None), "need a species array"),
])
def test_bad_species_are_refused_saying_what_to_change(kwargs, match):
    x = np.array([[0.0, 0.0, 0.0], [10e-6, 0.0, 0.0]])
    with pytest.raises(InputError, match=match):
        agglodem.Simulation(x, [R1, R2], np.zeros((2, 3)), (Material(), Material(**SECOND)), wall=False, **kwargs)


@pytest.mark.parametrize("kwargs, match", [
    (dict(fraction=1.5), r"mix_fraction\) must be a number in \[0, 1\]"),
    (dict(fraction=-0.1), r"in \[0, 1\]"),
    (dict(fraction=0.3, arrangement="layered"), "random, core-shell"),
    (dict(fraction=0.3, surface_energy=-1.0), "gamma_11"),
])
def test_bad_mixtures_are_refused(kwargs, match):
    with pytest.raises(InputError, match=match):
        Mixture(**kwargs)
    with pytest.raises(InputError, match="cross-pair restitution must be > 0"):
        CrossPair(restitution=0.0)


def test_a_second_material_cannot_set_the_wall_modulus():
    x = np.array([[0.0, 0.0, 0.0], [10e-6, 0.0, 0.0]])
    with pytest.raises(InputError, match="the wall is one body"):
        agglodem.Simulation(x, [R1, R2], np.zeros((2, 3)), (Material(), Material(wall_youngs_modulus=1e9)),
                            species=[0, 1])


# -- agglomerates --------------------------------------------------------------------------------

N = 60


@pytest.fixture(scope="module")
def random_mixture():
    mixture = Mixture(fraction=0.3, material=Material(**SECOND), surface_energy=0.05)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PreparationWarning)
        return agglodem.build_agglomerate(N, surface_energy=0.02, seed=3, threads=1, mixture=mixture)


def test_a_random_mixture_has_its_share_of_species_1_and_holds_together(random_mixture, tmp_path):
    agg = random_mixture
    assert agg.holds_together
    assert int(agg.species.sum()) == round(0.3 * N)
    assert agg.masses[agg.species == 1][0] / agg.masses[agg.species == 0][0] == pytest.approx(3000 / 1490, rel=1e-15)
    first, second = agg.materials
    assert (first.surface_energy, second.surface_energy, second.density) == (0.02, 0.05, 3000.0)
    # the ramp ends at each pair type's own gamma; the step serves the stiffer species
    ramp = next(s for s in agg.log if s["stage"] == "ramp")
    assert ramp["dt_s"] == min(preparation_time_step(0.05, R1, m, agg.settings.min_steps_per_bond_period)
                               for m in agg.materials)
    path = tmp_path / "mix.h5"
    agg.save(path)
    back = agglodem.load_agglomerate(path)
    assert back == agg and back.mixture == agg.mixture
    sim = back.simulation()
    np.testing.assert_array_equal(sim.pair_surface_energies, [0.02, math.sqrt(0.02 * 0.05), 0.05])


def test_one_material_is_not_changed_by_the_mixture_code(random_mixture):
    """A mixture of fraction 0 is no mixture: the agglomerate is the one-material one, bit for bit."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PreparationWarning)
        plain = agglodem.build_agglomerate(20, surface_energy=0.02, seed=3, threads=1)
        zero = agglodem.build_agglomerate(20, surface_energy=0.02, seed=3, threads=1, mixture=Mixture(fraction=0.0))
    np.testing.assert_array_equal(plain.positions, zero.positions)
    assert int(zero.species.sum()) == 0


def test_a_core_shell_mixture_has_species_1_inside():
    mixture = Mixture(fraction=0.25, arrangement="core-shell", material=Material(**SECOND))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PreparationWarning)
        agg = agglodem.build_agglomerate(N, surface_energy=0.02, seed=3, threads=1, mixture=mixture)
    assert int(agg.species.sum()) == round(0.25 * N)
    centre = (agg.masses @ agg.positions) / agg.masses.sum()
    r = np.linalg.norm(agg.positions - centre, axis=1)
    # chosen as the nearest at insertion; the packing moves primaries, the core stays inside
    assert r[agg.species == 1].max() < np.percentile(r[agg.species == 0], 75)
    assert r[agg.species == 1].mean() < 0.6 * r[agg.species == 0].mean()


def test_an_impact_of_a_mixture_reports_fragments_and_damage_per_species(random_mixture, tmp_path):
    result = agglodem.impact(random_mixture, 2.0, end_time=20e-6, threads=1, output=tmp_path / "run")
    s = result.summary
    by = s["by_species"]
    assert by["species_0"]["n_primaries"] + by["species_1"]["n_primaries"] == N
    assert by["species_1"]["n_primaries"] == round(0.3 * N)
    bonds = sum(by[f"pairs_{t}"]["bonds_at_impact"] for t in ("00", "01", "11"))
    assert bonds == round(random_mixture.coordination_number * N / 2)
    # the whole damage ratio is the bond-weighted mean of the types'
    mean = sum(by[f"pairs_{t}"]["bonds_at_impact"] * (by[f"pairs_{t}"]["damage_ratio"] or 0.0)
               for t in ("00", "01", "11")) / bonds
    assert s["damage_ratio"] == pytest.approx(mean, rel=1e-12)
    for k in ("species_0", "species_1"):
        assert by[k]["broken_off_fraction"] == pytest.approx(1.0 - by[k]["largest_fragment_share"], abs=1e-15)
    table = result.fragments
    share = (table["species_1_fraction"] * table["size"]).sum()
    assert share == pytest.approx(round(0.3 * N), rel=1e-12)
    assert s["mixture"]["fraction"] == 0.3


def test_the_build_command_takes_a_second_material_and_its_record_rebuilds_it(tmp_path):
    import subprocess
    import sys

    from click.testing import CliRunner

    from agglodem.cli.main import main

    out = tmp_path / "mix.h5"
    args = ["build", "-N", "30", "-g", "0.02", "--mix-fraction", "0.4", "--mix-density", "3000",
            "--mix-youngs-modulus", "4e8", "--mix-surface-energy", "0.05", "--cross-friction", "0.2",
            "--mix-arrangement", "core-shell", "--threads", "1", "--no-progress"]
    result = CliRunner().invoke(main, [*args, "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert "species 1 (core-shell): 12 of 30" in result.output
    record = (tmp_path / "mix.build.toml").read_text()
    assert "mix_fraction = 0.4" in record and 'mix_arrangement = "core-shell"' in record
    again = tmp_path / "again.h5"
    done = subprocess.run([sys.executable, "-m", "agglodem.cli.main", "build", "--config", str(tmp_path / "mix.build.toml"),
                           "-o", str(again), "--threads", "1", "--no-progress"], cwd="/", capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    a, b = agglodem.load_agglomerate(out), agglodem.load_agglomerate(again)
    assert a == b or (np.array_equal(a.positions, b.positions) and np.array_equal(a.species, b.species))
    assert a.mixture.cross.friction == 0.2 and a.mixture.material.density == 3000.0
    assert int(a.species.sum()) == 12
    bad = CliRunner().invoke(main, ["build", "-N", "30", "-g", "0.02", "--mix-fraction", "1.5", "-o",
                                    str(tmp_path / "x.h5")])
    assert bad.exit_code == 2 and "mix-fraction" in bad.output
    lonely = CliRunner().invoke(main, ["build", "-N", "30", "-g", "0.02", "--mix-density", "3000", "-o",
                                       str(tmp_path / "x.h5")])
    assert lonely.exit_code == 2 and "mix_fraction is 0" in lonely.output


def test_a_study_file_takes_the_mixture_keys_and_writes_them_back(tmp_path):
    from agglodem.sweeps.study_schema import load_study

    path = tmp_path / "study.toml"
    path.write_text("""
[agglomerate]
n_particles = 40
mix_fraction = 0.5
mix_density_kg_m3 = 2500.0
cross_surface_energy_j_m2 = 0.001

[axes]
velocities_m_s = [1.0]
surface_energies_j_m2 = [0.02]
""")
    study = load_study(path)
    m = study.agglomerate.mixture
    assert m.fraction == 0.5 and m.material.density == 2500.0 and m.cross.surface_energy == 0.001
    tables = study.to_toml_dict()["agglomerate"]
    assert tables["mix_fraction"] == 0.5 and tables["cross_surface_energy_j_m2"] == 0.001
    path.write_text(path.read_text().replace("mix_fraction = 0.5", "mix_fraction = 2.0"))
    with pytest.raises(InputError, match="mix_fraction"):
        load_study(path)
