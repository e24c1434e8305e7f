"""Fragments are the connected components of the bond graph, canonically labelled (SPEC 9, 10)."""

import numpy as np
import pytest

from agglodem.analysis.fragments import fragment_labels, fragment_properties, fragment_sizes, fragment_table
from agglodem.errors import InputError

G = 9.81


def test_chain_pair_and_lone_primary_are_three_fragments_largest_first():
    labels = fragment_labels(7, [4, 0, 1, 2], [5, 1, 2, 3])
    np.testing.assert_array_equal(labels, [0, 0, 0, 0, 1, 1, 2])
    np.testing.assert_array_equal(fragment_sizes(labels), [4, 2, 1])
    assert labels.dtype == np.int64


def test_fragments_of_equal_size_are_ordered_by_smallest_member():
    # {0, 4} (size 2) holds particle 0, yet the two triplets come first; of those,
    # {1, 2, 3} has the smaller lowest index.
    labels = fragment_labels(8, [6, 5, 1, 2, 0], [7, 7, 3, 3, 4])
    np.testing.assert_array_equal(labels, [2, 0, 0, 0, 2, 1, 1, 1])


def test_unbonded_particles_are_primaries_in_index_order():
    np.testing.assert_array_equal(fragment_labels(4, [], []), [0, 1, 2, 3])


def test_labels_do_not_depend_on_bond_order_orientation_or_duplicates():
    rng = np.random.default_rng(1)
    bond_i = rng.integers(0, 200, 150)
    bond_j = rng.integers(0, 200, 150)
    reference = fragment_labels(200, bond_i, bond_j)
    order = rng.permutation(150)
    shuffled = fragment_labels(200, np.r_[bond_j[order], bond_i[:10]], np.r_[bond_i[order], bond_j[:10]])
    np.testing.assert_array_equal(shuffled, reference)


def test_labels_match_scipy_connected_components_on_random_graphs():
    # an independent component finder: same partition, and canonical order by (size desc, min member)
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    rng = np.random.default_rng(7)
    for n, n_bonds in ((1, 0), (50, 30), (500, 420), (3000, 2900)):
        bond_i, bond_j = rng.integers(0, n, n_bonds), rng.integers(0, n, n_bonds)
        labels = fragment_labels(n, bond_i, bond_j)
        count, raw = connected_components(coo_matrix((np.ones(n_bonds), (bond_i, bond_j)), shape=(n, n)),
                                          directed=False)
        assert labels.max() + 1 == count
        pairs = set(zip(raw, labels))
        assert len(pairs) == count  # a one-to-one map between the two labellings
        sizes = np.bincount(labels)
        first = np.array([np.flatnonzero(labels == k)[0] for k in range(count)])
        assert all((sizes[k], -first[k]) > (sizes[k + 1], -first[k + 1]) for k in range(count - 1))


def test_bond_index_outside_the_particles_is_refused():
    with pytest.raises(InputError, match=r"\[0, 3\)"):
        fragment_labels(3, [0], [3])


def _two_fragment_state():
    """Fragment 0: particles 0-2 in flight; fragment 1: particles 3-4 on the wall."""
    positions = np.array(
        [[0.0, 0.0, 10e-6], [4e-6, 0.0, 12e-6], [8e-6, 2e-6, 14e-6], [0.0, 50e-6, 2e-6],
         [5e-6, 50e-6, 2.4e-6]]  # fmt: skip
    )
    velocities = np.array(
        [[0.1, 0.0, 0.4], [0.1, 0.2, 0.5], [0.0, 0.0, 0.6], [0.0, 0.0, -0.1], [0.0, 0.0, 0.1]]
    )
    radii = np.array([2.5e-6, 2.0e-6, 3.0e-6, 2.5e-6, 2.5e-6])
    masses = np.array([1.0, 2.0, 1.0, 1.0, 1.0]) * 1e-13
    wall_contact = positions[:, 2] < radii
    labels = fragment_labels(5, [0, 1, 3], [1, 2, 4])
    return labels, positions, velocities, radii, masses, wall_contact


def test_table_matches_hand_computed_centre_velocity_and_apex():
    labels, positions, velocities, radii, masses, wall_contact = _two_fragment_state()
    table = fragment_table(labels, positions, velocities, radii, masses, wall_contact, impact_speed=2.0)
    first = table.iloc[0]
    # masses 1 : 2 : 1 -> weights 1/4, 1/2, 1/4
    assert first["size"] == 3
    assert first["fragment_fraction"] == pytest.approx(0.6, rel=1e-15, abs=0.0)
    assert first["centre_x_m"] == pytest.approx((0 + 8e-6 + 8e-6) / 4, rel=1e-14, abs=0.0)
    assert first["centre_y_m"] == pytest.approx(2e-6 / 4, rel=1e-14, abs=0.0)
    assert first["centre_z_m"] == pytest.approx((10e-6 + 24e-6 + 14e-6) / 4, rel=1e-14, abs=0.0)
    assert first["velocity_z_m_s"] == pytest.approx(0.5, rel=1e-14, abs=0.0)
    speed = np.sqrt(0.075**2 + 0.1**2 + 0.5**2)
    assert first["speed_over_v"] == pytest.approx(speed / 2.0, rel=1e-14, abs=0.0)
    assert first["vz_over_v"] == pytest.approx(0.25, rel=1e-14, abs=0.0)
    assert not first["touches_wall"]
    # lowest surface: particle 0 at 10 - 2.5 = 7.5 um (particle 1: 10, particle 2: 11)
    assert first["z_low_m"] == pytest.approx(7.5e-6, rel=1e-14, abs=0.0)
    assert first["apex_m"] == pytest.approx(7.5e-6 + 0.25 / (2 * G), rel=1e-14, abs=0.0)
    second = table.iloc[1]
    assert second["touches_wall"] and np.isnan(second["apex_m"])
    assert second["z_low_m"] == pytest.approx(-0.5e-6, rel=1e-12, abs=0.0)


def test_table_columns_are_named_with_units():
    labels, positions, velocities, radii, masses, wall_contact = _two_fragment_state()
    table = fragment_table(labels, positions, velocities, radii, masses, wall_contact, 1.0)
    assert list(table.columns) == [
        "fragment", "size", "fragment_fraction", "centre_x_m", "centre_y_m", "centre_z_m",
        "velocity_x_m_s", "velocity_y_m_s", "velocity_z_m_s", "speed_over_v", "vz_over_v",
        "touches_wall", "z_low_m", "apex_m",
    ]  # fmt: skip
    np.testing.assert_array_equal(table["fragment"], [0, 1])


def test_left_domain_column_needs_every_member_gone():
    labels, positions, velocities, radii, masses, wall_contact = _two_fragment_state()
    active = np.array([False, False, True, True, True])
    table = fragment_table(labels, positions, velocities, radii, masses, wall_contact, 1.0, active=active)
    np.testing.assert_array_equal(table["left_domain"], [False, False])
    active[2] = False
    table = fragment_table(labels, positions, velocities, radii, masses, wall_contact, 1.0, active=active)
    np.testing.assert_array_equal(table["left_domain"], [True, False])


def test_apex_of_a_rigid_fragment_is_the_same_at_every_instant_of_a_ballistic_flight():
    labels, positions, velocities, radii, masses, _ = _two_fragment_state()
    velocities[:3] = [0.1, 0.05, 0.5]  # fragment 0 translates rigidly
    in_flight = np.zeros(5, dtype=bool)
    apexes = []
    for t in (0.0, 1e-3, 0.05):
        x = positions + velocities * t + 0.5 * np.array([0.0, 0.0, -G]) * t**2
        v = velocities + np.array([0.0, 0.0, -G]) * t
        apexes.append(fragment_properties(labels, x, v, radii, masses, in_flight).apex[0])
    assert apexes == pytest.approx([apexes[0]] * 3, rel=1e-12, abs=0.0)  # rounding of z + v^2/2g


def test_vectorised_properties_agree_with_a_loop_over_fragments():
    rng = np.random.default_rng(7)
    n = 300
    labels = fragment_labels(n, rng.integers(0, n, 250), rng.integers(0, n, 250))
    positions = rng.uniform(0, 1e-4, (n, 3))
    velocities = rng.normal(0, 1, (n, 3))
    radii = rng.uniform(2e-6, 3e-6, n)
    masses = rng.uniform(0.5, 1.5, n) * 1e-13
    wall_contact = rng.random(n) < 0.1
    props = fragment_properties(labels, positions, velocities, radii, masses, wall_contact)
    for f in range(props.size.size):
        member = labels == f
        m = masses[member]
        assert props.size[f] == member.sum()
        np.testing.assert_allclose(props.centre[f], m @ positions[member] / m.sum(), rtol=1e-12)
        np.testing.assert_allclose(
            props.velocity[f], m @ velocities[member] / m.sum(), rtol=1e-12, atol=1e-15  # cancellation
        )
        assert props.touches_wall[f] == wall_contact[member].any()
        assert props.z_low[f] == np.min(positions[member, 2] - radii[member])
    assert np.all(np.diff(props.size) <= 0)
