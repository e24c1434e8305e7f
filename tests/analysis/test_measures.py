"""Scalar measurements of a state (SPEC 9)."""

import numpy as np
import pytest

from agglodem.analysis.fragments import fragment_labels
from agglodem.analysis.measures import (
    bond_overlaps,
    broken_off_fraction,
    centre_of_mass,
    centre_of_mass_velocity,
    coordination_number,
    damage_ratio,
    delta_parameter,
    force_network_slice,
    kinetic_energies,
    normalised_vertical_velocity,
    primary_fraction,
)
from agglodem.errors import InputError


def test_coordination_of_a_three_chain_is_four_thirds():
    # contacts per particle 1, 2, 1 (and particle 3 is a lone primary with 0)
    assert coordination_number(3, [0, 1], [1, 2]) == pytest.approx(4 / 3, rel=1e-15, abs=0.0)
    assert coordination_number(4, [0, 1], [1, 2]) == pytest.approx(1.0, rel=1e-15, abs=0.0)


def test_coordination_over_members_counts_bonds_leaving_the_selection():
    # bond (1, 2) counts for member 1 although 2 is not a member: (1 + 2) / 2
    assert coordination_number(4, [0, 1], [1, 2], members=[0, 1]) == pytest.approx(1.5, rel=1e-15, abs=0.0)
    mask = np.array([True, True, False, False])
    assert coordination_number(4, [0, 1], [1, 2], members=mask) == pytest.approx(1.5, rel=1e-15, abs=0.0)


def test_coordination_over_no_member_is_refused():
    with pytest.raises(InputError, match="no particle"):
        coordination_number(3, [0], [1], members=np.zeros(3, dtype=bool))


def test_bond_overlap_is_negative_for_a_stretched_bond():
    positions = np.array([[0.0, 0.0, 0.0], [4.9e-6, 0.0, 0.0], [4.9e-6, 5.2e-6, 0.0]])
    radii = np.full(3, 2.5e-6)
    alpha = bond_overlaps(positions, radii, [0, 1], [1, 2])
    np.testing.assert_allclose(alpha, [0.1e-6, -0.2e-6], rtol=1e-9)


def test_broken_off_and_primary_fractions_of_a_known_partition():
    # fragments {0..5} (6), {6, 7} (2), {8}, {9}: f_b = 1 - 6/10, primaries 2/10
    labels = fragment_labels(10, [0, 1, 2, 3, 4, 6], [1, 2, 3, 4, 5, 7])
    assert broken_off_fraction(labels) == pytest.approx(0.4, rel=1e-15, abs=0.0)
    assert primary_fraction(labels) == pytest.approx(0.2, rel=1e-15, abs=0.0)


def test_intact_agglomerate_has_no_broken_off_particles():
    labels = fragment_labels(4, [0, 1, 2], [1, 2, 3])
    assert broken_off_fraction(labels) == 0.0
    assert primary_fraction(labels) == 0.0


def test_damage_ratio_counts_reformed_bonds_as_unbroken():
    at_impact = ([0, 1, 2, 3], [1, 2, 3, 4])
    # (0,1) kept, (1,2) broken, (2,3) broke and re-formed (given as (3,2)), (3,4) broken,
    # (5,6) is new and does not count
    now = ([0, 3, 5], [1, 2, 6])
    assert damage_ratio(at_impact, now) == pytest.approx(0.5, rel=1e-15, abs=0.0)


def test_damage_ratio_is_zero_when_nothing_broke_and_one_when_all_did():
    bonds = ([0, 1], [1, 2])
    assert damage_ratio(bonds, bonds) == 0.0
    assert damage_ratio(bonds, ([], [])) == 1.0


def test_damage_ratio_keys_do_not_alias_across_rows():
    # keys i*b + j need b > max index: with b = 3, (0, 5) and (1, 2) would both be 5
    assert damage_ratio(([0], [5]), ([1], [2])) == 1.0


def test_delta_for_the_default_material_matches_a_hand_calculation():
    # rho = 1490, R = 2.5e-6 m, E = 1e8 Pa, gamma = 0.02 J/m^2, V = 1 m/s.
    # R/gamma = 1.25e-4 = 0.05^3, so (R/gamma)^(5/3) = 0.05^5; E^(2/3) = 10^(16/3).
    expected = 1490 * 0.05**5 * 10 ** (16 / 3)  # = 100.3159...
    delta = delta_parameter(1490.0, 2.5e-6, 1e8, 1.0, 0.02)
    assert delta == pytest.approx(expected, rel=1e-13, abs=0.0)  # power rounding only
    assert delta == pytest.approx(100.316, rel=1e-5, abs=0.0)
    assert delta_parameter(1490.0, 2.5e-6, 1e8, 3.0, 0.02) == pytest.approx(9 * expected, rel=1e-13, abs=0.0)


def test_normalised_vertical_velocity_plain_and_mass_weighted():
    velocities = np.array([[0.0, 0.0, 1.0], [5.0, 0.0, -0.5], [0.0, 0.0, 0.5]])
    masses = np.array([1.0, 2.0, 1.0])
    assert normalised_vertical_velocity(velocities, None, 2.0) == pytest.approx(1 / 6, rel=1e-14, abs=0.0)
    weighted = normalised_vertical_velocity(velocities, masses, 2.0)
    assert weighted == pytest.approx(0.5 / 4 / 2, rel=1e-14, abs=0.0)
    selected = normalised_vertical_velocity(velocities, None, 2.0, members=[0, 2])
    assert selected == pytest.approx(0.375, rel=1e-14, abs=0.0)


def test_kinetic_energies_use_solid_sphere_inertia():
    m, r = 9.752e-14, 2.5e-6
    velocities = np.array([[0.3, 0.0, -0.4], [0.0, 0.0, 0.0]])
    spins = np.array([[0.0, 0.0, 0.0], [1e4, 0.0, 0.0]])
    translational, rotational = kinetic_energies(velocities, spins, [m, m], [r, r])
    assert translational == pytest.approx(0.5 * m * 0.25, rel=1e-14, abs=0.0)
    assert rotational == pytest.approx(0.5 * 0.4 * m * r**2 * 1e8, rel=1e-14, abs=0.0)


def test_centre_of_mass_and_its_velocity_are_mass_weighted():
    positions = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [0.0, 6.0, 9.0]])
    masses = np.array([1.0, 1.0, 1.0])
    np.testing.assert_allclose(centre_of_mass(positions, masses), [1.0, 2.0, 3.0], rtol=1e-15)
    np.testing.assert_allclose(centre_of_mass(positions, [3.0, 1.0, 0.0]), [0.75, 0.0, 0.0], rtol=1e-15)
    np.testing.assert_allclose(centre_of_mass_velocity(positions, masses, members=[0, 1]), [1.5, 0, 0])


def test_force_network_slice_keeps_in_slice_particles_and_splits_bonds_by_sign():
    r = 2.5e-6
    # default thickness 4R: |y - y_c| <= 2R = 5 um keeps particles 0-2, not 3
    positions = np.array([[0.0, -5e-6, 0.0], [5e-6, 0.0, 0.0], [0.0, 4e-6, 5e-6], [5e-6, 6e-6, 5e-6]])
    radii = np.full(4, r)
    bond_i = np.array([0, 0, 1, 2, 1])
    bond_j = np.array([1, 2, 2, 3, 3])
    bond_force = np.array([-1e-8, 2e-8, 0.0, -3e-8, 4e-8])
    particle_force = np.array([1e-8, 2e-8, 3e-8, 4e-8])
    piece = force_network_slice(positions, radii, bond_i, bond_j, bond_force, particle_force, np.zeros(3))
    np.testing.assert_array_equal(piece.particles, [0, 1, 2])
    np.testing.assert_array_equal(piece.particle_force, [1e-8, 2e-8, 3e-8])
    np.testing.assert_array_equal(piece.tensile_bonds, [0])
    np.testing.assert_array_equal(piece.compressive_bonds, [1])  # bond 2 has P = 0
    wide = force_network_slice(
        positions, radii, bond_i, bond_j, bond_force, particle_force, np.zeros(3), thickness=20e-6
    )
    np.testing.assert_array_equal(wide.tensile_bonds, [0, 3])
    np.testing.assert_array_equal(wide.compressive_bonds, [1, 4])
