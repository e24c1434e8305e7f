"""The position-based measures of benchmarks/lammps_comparison.py on hand-made positions.

Neither LAMMPS nor numba is needed: these run in about a second.
"""

import math

import numpy as np
import pytest

from lammps_comparison import (
    CASES,
    X_T,
    agreement,
    break_separation,
    broken_contacts,
    centre_of_mass_velocity,
    coordination,
    effective_modulus,
    fragment_labels,
    read_lammps_data_atoms,
    read_lammps_dump,
    snapshot_measures,
    touching_pairs,
    wall_touching,
    write_lammps_input,
)
from lammps_runner import write_lammps_case

R = 2.5e-6
GAMMA = 0.02
SEP = float(break_separation(R, R, GAMMA))


def test_break_separation_is_maximum_tension():
    # alpha_b = -0.48075 alpha_F (docs/lammps-jkr.md), alpha_F = (3 P_c^2 / (16 R* E*^2))^(1/3)
    r_star, e_star = R / 2, effective_modulus()
    p_c = 3 * math.pi * GAMMA * r_star
    alpha_f = (3 * p_c**2 / (16 * r_star * e_star**2)) ** (1 / 3)
    assert SEP == pytest.approx(0.48075 * alpha_f, rel=1e-4)
    assert 6e-9 < SEP < 8e-9
    assert break_separation(R, R, 0.0) == 0.0
    # one value per pair
    assert break_separation(np.array([R, R]), np.array([R, 2 * R]), GAMMA).shape == (2,)


def test_touching_pairs_and_coordination():
    # a chain 0-1-2 (0-1 exactly touching: alpha = 0 counts), 3 close to 2 but not touching, 4 far
    x = np.zeros((5, 3))
    x[:, 0] = [0.0, 2 * R, 4 * R - 1e-9, 6 * R - 1e-9 + 1e-12, 40 * R]
    radii = np.full(5, R)
    i, j = touching_pairs(x, radii)
    assert list(zip(i.tolist(), j.tolist())) == [(0, 1), (1, 2)]
    assert coordination(x, radii) == pytest.approx(2 * 2 / 5)


def test_broken_contacts_use_the_break_distance():
    x = np.zeros((4, 3))
    radii = np.full(4, R)
    x[1, 0] = 2 * R + 0.99 * SEP  # stretched, not broken
    x[2, 0] = 10 * R
    x[3, 0] = 12 * R + 1.01 * SEP  # beyond the break distance
    assert broken_contacts(x, radii, [0, 2], [1, 3], SEP) == 1
    assert broken_contacts(x, radii, [0, 2], [1, 3], np.array([SEP, 2 * SEP])) == 0


def test_fragments_by_the_break_distance():
    radii = np.full(7, R)
    x = np.zeros((7, 3))
    # fragment of 3 (a chain, one link stretched within the break distance), far from the rest
    x[0:3, 0] = [0.0, 2 * R, 4 * R + 0.5 * SEP]
    # fragment of 2 whose link is just beyond the break distance: two singles, then a pair
    x[3:5, 0] = [20 * R, 22 * R + 1.01 * SEP]
    x[5:7, 0] = [40 * R, 42 * R - 1e-8]
    labels, sizes = fragment_labels(x, radii, GAMMA)
    assert sizes.tolist() == [3, 2, 1, 1]
    assert labels.tolist() == [0, 0, 0, 2, 3, 1, 1]
    # ties: of two fragments of 2, {1, 2} and {0, 3}, the one with the smallest member is 0
    x = np.zeros((4, 3))
    x[:, 0] = [0.0, 20 * R, 22 * R - 1e-9, 2 * R - 1e-9]
    labels, sizes = fragment_labels(x, radii[:4], GAMMA)
    assert sizes.tolist() == [2, 2] and labels.tolist() == [0, 1, 1, 0]


def test_centre_of_mass_velocity_and_wall():
    v = np.array([[0, 0, 1.0], [0, 0, -1.0], [2.0, 0, 0]])
    m = np.array([3.0, 1.0, 1.0])
    assert centre_of_mass_velocity(v, m).tolist() == pytest.approx([0.4, 0.0, 0.4])
    assert centre_of_mass_velocity(v, m, np.array([True, True, False])).tolist() == pytest.approx(
        [0.0, 0.0, 0.5])
    x = np.array([[0, 0, R], [0, 0, R + 1e-12], [0, 0, 0.5 * R]])
    assert wall_touching(x, np.full(3, R)) == 2


def test_snapshot_measures_of_a_rebounding_pair_and_a_lost_primary():
    radii = np.full(3, R)
    start = np.array([[0.0, 0.0, R + 1e-7], [2 * R - 1e-9, 0.0, R + 1e-7], [4 * R - 2e-9, 0.0, R + 1e-7]])
    i, j = touching_pairs(start, radii)
    later = start + [0.0, 0.0, 1e-6]
    later[2, 0] += 1e-6  # primary 2 has come off
    v = np.array([[0.0, 0.0, 0.3], [0.0, 0.0, 0.5], [0.0, 0.0, -1.0]])
    m = snapshot_measures(later, v, radii, i, j, GAMMA, 2.0)
    assert m["broken_contacts"] == 1 and m["broken_percent"] == pytest.approx(50.0)
    assert m["largest_fragment"] == 2 and m["fragments"] == 2
    assert m["coordination"] == pytest.approx(2 / 3)
    assert m["vz_over_V"] == pytest.approx(0.2)
    assert m["wall_touching"] == 0


def test_agreement_in_per_cent():
    def row(step, broken, largest, coord, vz):
        return {"step": step, "time_us": step * 1e-3, "broken_contacts": broken, "largest_fragment": largest,
                "coordination": coord, "vz_over_V": vz}

    table = {"lammps": [row(0, 0, 100, 4.0, -1.0), row(20000, 10, 90, 3.0, 0.20)],
             "agglodem": [row(0, 0, 100, 4.0, -1.0), row(20000, 11, 88, 3.3, 0.25)]}
    a = agreement(table, "agglodem", n_initial=200, n=100)
    assert a["at_end"]["broken_percent_of_value"] == pytest.approx(10.0)
    assert a["at_end"]["broken_percent_of_contacts"] == pytest.approx(0.5)
    assert a["at_end"]["largest_percent_of_N"] == pytest.approx(-2.0)
    assert a["at_end"]["coordination_percent"] == pytest.approx(10.0)
    assert a["at_end"]["vz_percent_of_V"] == pytest.approx(5.0)


def test_dump_reader_sorts_ids_and_skips_a_cut_snapshot(tmp_path):
    def block(step, rows):
        head = [f"ITEM: TIMESTEP", str(step), "ITEM: NUMBER OF ATOMS", "2", "ITEM: BOX BOUNDS mm mm mm",
                "0 1", "0 1", "0 1", "ITEM: ATOMS id x y z vx vy vz"]
        return head + rows

    text = block(0, ["2 4 5 6 0.4 0.5 0.6", "1 1 2 3 0.1 0.2 0.3"])
    text += block(100, ["1 1.5 2 3 0.1 0.2 0.3", "2 4 5 6.5 0.4 0.5 0.6"])
    text += block(200, ["1 1.5 2 3 0.1 0.2 0.3"])  # cut short
    path = tmp_path / "snapshots.dump"
    path.write_text("\n".join(text) + "\n")
    snaps = read_lammps_dump(path)
    assert [s[0] for s in snaps] == [0, 100]
    assert snaps[0][1].tolist() == [[1, 2, 3], [4, 5, 6]]
    assert snaps[0][2].tolist() == [[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]]
    assert snaps[1][1][1].tolist() == [4, 5, 6.5]


def test_data_file_round_trip_and_input(tmp_path):
    rng = np.random.default_rng(3)
    x = rng.uniform(-1e-5, 1e-5, (20, 3))
    x[:, 2] += 1e-7 - (x[:, 2] - R).min()
    write_lammps_case(tmp_path, x, np.full(20, R), surface_energy=GAMMA, velocity=1.0, dt=1.1e-9, n_steps=10)
    positions, radii = read_lammps_data_atoms(tmp_path / "impact.data")
    assert np.array_equal(radii, np.full(20, R))
    assert np.allclose(positions, x, rtol=0, atol=1e-20)
    text = write_lammps_input(tmp_path, CASES["v1"]).read_text()
    assert "jkr 100000000.0 0.929199 0.29 0.02 tangential mindlin NULL 0.911272 0.3 damping tsuji" in text
    assert "hertz/material 77519380.0 0.862122 0.29 tangential mindlin 90665940.0 0.911272 0.3" in text
    assert f"dump snp all custom {CASES['v1'].every} " in text and X_T == 0.911272
