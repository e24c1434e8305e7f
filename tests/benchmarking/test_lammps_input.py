"""The LAMMPS case written for the impact benchmark: data file, input script, log parsing.

Everything but the last tests runs without LAMMPS; those are skipped where no `lmp` is installed.
"""

import math
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from lammps_runner import (
    LammpsError,
    find_lammps,
    load_agglomerate_txt,
    parse_lammps_log,
    run_lammps,
    tangential_damping_ratio,
    tsuji_restitution_input,
    write_lammps_case,
)
from agglodem.errors import FileFormatError, InputError

RADIUS = 2.5e-6
REPO = Path(__file__).resolve().parents[2]
SHARED_AGGLOMERATE = [
    base / "shared" / "data" / "agglomerate_5000_lammps.txt" for base in (REPO, REPO.parent)
]
LAMMPS = find_lammps()
needs_lammps = pytest.mark.skipif(LAMMPS is None, reason="no LAMMPS executable (lmp) installed")


def lattice_agglomerate(n_side=6, overlap=1e-9):
    """n_side³ equal spheres on a cubic lattice, neighbours overlapping by `overlap` [m]."""
    spacing = 2.0 * RADIUS - overlap
    grid = np.arange(n_side) * spacing
    x, y, z = np.meshgrid(grid, grid, grid, indexing="ij")
    positions = np.column_stack([x.ravel(), y.ravel(), z.ravel()]) - grid.mean()
    return positions, np.full(positions.shape[0], RADIUS)


def small_agglomerate(n=200):
    """The first n rows of the shared packed agglomerate, or a lattice where it is absent."""
    for path in SHARED_AGGLOMERATE:
        if path.is_file():
            positions, radii = load_agglomerate_txt(path)
            return positions[:n], radii[:n]
    return lattice_agglomerate()


def read_data_file(path):
    """Header counts, box and the Atoms rows (id type diameter density x y z) of a data file."""
    lines = Path(path).read_text().splitlines()
    n_atoms = int(next(line.split()[0] for line in lines if line.endswith(" atoms")))
    box = {}
    for line in lines:
        words = line.split()
        if len(words) == 4 and words[2].endswith("lo") and words[3].endswith("hi"):
            box[words[2][0]] = (float(words[0]), float(words[1]))
    start = next(i for i, line in enumerate(lines) if line.startswith("Atoms")) + 2
    rows = np.array([[float(w) for w in line.split()] for line in lines[start:] if line.strip()])
    return n_atoms, box, rows


def command_words(script, command):
    """The words of the first input-script line that starts with `command`."""
    for line in script.splitlines():
        words = line.split()
        if words[: len(command.split())] == command.split():
            return words
    raise AssertionError(f"no line starting {command!r} in the input")


@pytest.fixture
def case(tmp_path):
    positions, radii = lattice_agglomerate()
    written = write_lammps_case(
        tmp_path / "case",
        positions,
        radii,
        surface_energy=0.02,
        velocity=1.0,
        dt=1.1e-9,
        n_steps=2000,
    )
    return written, positions, radii


# ---------------------------------------------------------------------------------------------
# Contact parameters


def test_tsuji_inputs_reproduce_the_reference_inputs_for_spec_restitutions():
    assert tsuji_restitution_input(0.95) == pytest.approx(0.922900, abs=5e-7)  # in.impact, 6 digits
    assert tsuji_restitution_input(0.90) == pytest.approx(0.850104, abs=5e-7)


@pytest.mark.parametrize("restitution", [0.5, 0.9, 0.95, 0.99])
def test_tsuji_damping_equals_spec_dashpot_with_hertz_stiffness(restitution):
    """α(e_in)·√(m*·(4/3)E*a) = 2β·√(m*·2E*a) for any m*, E*, a (SPEC 5, LAMMPS tsuji)."""
    c = tsuji_restitution_input(restitution)
    alpha = (1.2728 - 4.2783 * c + 11.087 * c**2 - 22.348 * c**3 + 27.467 * c**4
             - 18.022 * c**5 + 4.8218 * c**6)
    log_e = math.log(restitution)
    beta = -log_e / math.sqrt(math.pi**2 + log_e**2)
    assert alpha * math.sqrt(4.0 / 3.0) == pytest.approx(2.0 * beta * math.sqrt(2.0), rel=1e-12)


def test_tangential_damping_ratio_is_root_of_8g_star_over_2e_star_for_spec_defaults():
    effective_modulus, effective_shear_modulus = 5.4591e7, 1.1333e7  # SPEC 2, 5 digits
    expected = math.sqrt(8.0 * effective_shear_modulus / (2.0 * effective_modulus))
    assert tangential_damping_ratio(0.29) == pytest.approx(expected, rel=1e-4)  # SPEC rounding


def test_restitution_outside_zero_one_is_refused():
    with pytest.raises(InputError, match="restitution"):
        tsuji_restitution_input(1.0)


# ---------------------------------------------------------------------------------------------
# Data file


def test_data_file_holds_every_sphere_with_its_diameter_and_density(case):
    written, positions, radii = case
    n_atoms, _, rows = read_data_file(written.data_path)
    assert n_atoms == len(radii) == written.n_atoms
    assert rows.shape == (len(radii), 7)
    np.testing.assert_array_equal(rows[:, 0], np.arange(1, len(radii) + 1))
    np.testing.assert_array_equal(rows[:, 1], 1)
    np.testing.assert_array_equal(rows[:, 2], 2.0 * radii)  # repr round-trips exactly
    np.testing.assert_array_equal(rows[:, 3], 1490.0)


def test_agglomerate_is_moved_in_z_only_to_a_gap_above_the_wall(case):
    written, positions, radii = case
    _, _, rows = read_data_file(written.data_path)
    np.testing.assert_array_equal(rows[:, 4:6], positions[:, :2])
    shift = rows[:, 6] - positions[:, 2]
    np.testing.assert_allclose(shift, shift[0], rtol=0, atol=1e-18)  # one rigid shift
    assert np.min(rows[:, 6] - radii) == pytest.approx(1e-7, rel=1e-9)  # SPEC 8 default gap


def test_box_contains_the_agglomerate_and_the_wall_plane(case):
    written, _, radii = case
    _, box, rows = read_data_file(written.data_path)
    for axis, column in zip("xyz", (4, 5, 6)):
        low, high = box[axis]
        assert low < np.min(rows[:, column] - radii) and np.max(rows[:, column] + radii) < high
    assert box["z"][0] <= 0.0


def test_domain_box_is_the_spec_domain_around_the_centre(tmp_path):
    positions, radii = lattice_agglomerate()
    positions = positions + [1e-4, -2e-4, 0.0]
    written = write_lammps_case(
        tmp_path, positions, radii, surface_energy=1.0, velocity=0.2, dt=5.3e-9, n_steps=10,
        box="domain", box_margin=0.0,
    )
    _, box, _ = read_data_file(written.data_path)
    assert box["x"] == pytest.approx((1e-4 - 5e-4, 1e-4 + 5e-4), rel=1e-12)
    assert box["y"] == pytest.approx((-2e-4 - 5e-4, -2e-4 + 5e-4), rel=1e-12)
    assert box["z"] == (0.0, 1e-3)


def test_particles_outside_the_domain_are_refused(tmp_path):
    positions, radii = lattice_agglomerate()
    positions[0, 0] += 1e-3
    with pytest.raises(InputError, match="outside the domain"):
        write_lammps_case(tmp_path, positions, radii, surface_energy=1.0, velocity=0.2,
                          dt=5.3e-9, n_steps=10)


@pytest.mark.parametrize(
    "change, message",
    [({"dt": 0.0}, "dt"), ({"n_steps": 1.5}, "n_steps"), ({"poisson_ratio": 0.5}, "poisson"),
     ({"velocity": -1.0}, "velocity"), ({"box": "huge"}, "box")],
)
def test_invalid_parameters_are_refused_by_name(tmp_path, change, message):
    positions, radii = lattice_agglomerate(n_side=2)
    arguments = dict(surface_energy=1.0, velocity=0.2, dt=5.3e-9, n_steps=10) | change
    with pytest.raises(InputError, match=message):
        write_lammps_case(tmp_path, positions, radii, **arguments)


# ---------------------------------------------------------------------------------------------
# Input script


def test_input_sets_jkr_gamma_dt_speed_steps_and_gravity(case):
    written, _, _ = case
    script = written.input_path.read_text()
    assert command_words(script, "read_data") == ["read_data", written.data_path.name]
    pair = command_words(script, "pair_coeff")
    assert pair[3:8] == ["jkr", "100000000.0", repr(tsuji_restitution_input(0.95)), "0.29", "0.02"]
    assert pair[8:14] == ["tangential", "mindlin", "NULL", repr(tangential_damping_ratio(0.29)),
                          "0.3", "damping"] and pair[14] == "tsuji"
    assert command_words(script, "timestep") == ["timestep", "1.1e-09"]
    assert command_words(script, "run") == ["run", "2000"]
    assert command_words(script, "velocity") == ["velocity", "all", "set", "0.0", "0.0", "-1.0",
                                                 "units", "box"]
    gravity = command_words(script, "fix grav")
    assert gravity[3:] == ["gravity", "9.81", "vector", "0.0", "0.0", "-1.0"]
    assert command_words(script, "fix integ")[3] == "nve/sphere"


def test_wall_is_hertz_of_the_particle_material_on_z_zero(case):
    written, _, _ = case
    wall = command_words(written.input_path.read_text(), "fix wall")
    youngs_modulus, nu = 1e8, 0.29
    assert wall[3:6] == ["wall/gran", "granular", "hertz/material"]
    assert float(wall[6]) == pytest.approx(youngs_modulus / (1 + nu), rel=1e-15)  # 7.751938e7
    assert float(wall[7]) == tsuji_restitution_input(0.90)
    assert wall[8:11] == ["0.29", "tangential", "mindlin"]
    shear_effective = youngs_modulus / (4 * (1 + nu) * (2 - nu))  # G* = 1.1333e7 (SPEC 2)
    assert float(wall[11]) == pytest.approx(8 * shear_effective, rel=1e-15)  # 9.066594e7
    assert wall[12:16] == [repr(tangential_damping_ratio(0.29)), "0.3", "damping", "tsuji"]
    assert wall[-3:] == ["zplane", "0.0", "NULL"]


# ---------------------------------------------------------------------------------------------
# Agglomerate text files and logs


def test_load_agglomerate_txt_sorts_by_id_and_reads_metres(tmp_path):
    path = tmp_path / "agg.txt"
    path.write_text("# id x y z radius\n2 4e-6 5e-6 6e-6 2.5e-6\n1 1e-6 2e-6 3e-6 2.4e-6\n")
    positions, radii = load_agglomerate_txt(path)
    np.testing.assert_array_equal(positions, [[1e-6, 2e-6, 3e-6], [4e-6, 5e-6, 6e-6]])
    np.testing.assert_array_equal(radii, [2.4e-6, 2.5e-6])


def test_load_agglomerate_txt_refuses_other_columns(tmp_path):
    path = tmp_path / "agg.txt"
    path.write_text("1 1e-6 2e-6 3e-6\n")
    with pytest.raises(FileFormatError, match="5 columns"):
        load_agglomerate_txt(path)


LOG_TAIL = """\
LAMMPS (29 Sep 2021 - Update 2)
Step Time KinEng c_cnav c_zmin CPU
       0            0 9.7520272e-12          0.2        1e-07            0
    2000      2.2e-06 9.7460524e-12          0.2 1.3550973e-06   0.14198617
Loop time of 0.142336 on 2 procs for 2000 steps with 200 atoms

99.7% CPU use with 2 MPI tasks x 1 OpenMP threads

MPI task timing breakdown:
Section |  min time  |  avg time  |  max time  |%varavg| %total
---------------------------------------------------------------
Pair    | 0.0035952  | 0.0037692  | 0.0039432  |   0.3 |  2.65
Neigh   | 0.062763   | 0.066698   | 0.070632   |   1.5 | 46.86
Comm    | 0.059259   | 0.062702   | 0.066144   |   1.4 | 44.05
Other   |            | 0.004287   |            |       |  3.01
"""


def test_log_parser_reads_loop_time_steps_atoms_and_version():
    parsed = parse_lammps_log(LOG_TAIL)
    assert parsed["loop_time_s"] == 0.142336
    assert (parsed["n_procs"], parsed["n_steps"], parsed["n_atoms"]) == (2, 2000, 200)
    assert parsed["particle_steps_per_s"] == pytest.approx(200 * 2000 / 0.142336, rel=1e-15)
    assert parsed["lammps_version"] == "29 Sep 2021 - Update 2"
    assert parsed["cpu_use_percent"] == 99.7
    assert parsed["breakdown_s"] == {
        "Pair": 0.0037692, "Neigh": 0.066698, "Comm": 0.062702, "Other": 0.004287
    }
    assert parsed["last_thermo"] == {
        "Step": 2000.0, "Time": 2.2e-06, "KinEng": 9.7460524e-12, "c_cnav": 0.2, "c_zmin": 1.3550973e-06,
        "CPU": 0.14198617,
    }


def test_log_parser_takes_the_thermo_row_of_the_last_run():
    second_run = ("Step Time KinEng c_cnav c_zmin CPU\n"
                  "    2000      2.2e-06 9.7460524e-12          0.2 1.3550973e-06            0\n"
                  "    4000      4.4e-06 9.7400000e-12          3.5 1.2000000e-06   0.15\n"
                  "Loop time of 0.15 on 2 procs for 2000 steps with 200 atoms\n")
    parsed = parse_lammps_log(LOG_TAIL + "WARNING: a line between runs\n" + second_run)
    assert parsed["last_thermo"]["Step"] == 4000.0
    assert parsed["last_thermo"]["c_cnav"] == 3.5


def test_log_without_loop_time_is_an_error_quoting_its_tail():
    with pytest.raises(LammpsError, match="ERROR: Lost atoms"):
        parse_lammps_log("LAMMPS (29 Sep 2021)\nERROR: Lost atoms: original 200 current 199\n")


def test_missing_executable_is_a_lammps_error(case):
    written, _, _ = case
    with pytest.raises(LammpsError, match="could not start"):
        run_lammps(written.directory, 1, exe=str(written.directory / "no-such-lmp"))


def test_find_lammps_honours_the_environment_override(monkeypatch, tmp_path):
    monkeypatch.setenv("AGGLODEM_LAMMPS", str(tmp_path / "missing-lmp"))
    assert find_lammps() is None


# ---------------------------------------------------------------------------------------------
# Runs (LAMMPS installed)


def _tiny_case(directory):
    positions, radii = small_agglomerate()
    return write_lammps_case(directory, positions, radii, surface_energy=0.02, velocity=1.0,
                             dt=1.1e-9, n_steps=2000)


@needs_lammps
def test_tiny_run_on_one_rank_reports_its_loop_time(tmp_path):
    written = _tiny_case(tmp_path)
    result = run_lammps(written, 1)
    assert result["loop_time_s"] > 0.0
    assert (result["n_steps"], result["n_atoms"], result["n_ranks"]) == (2000, written.n_atoms, 1)
    assert result["particle_steps_per_s"] == pytest.approx(
        written.n_atoms * 2000 / result["loop_time_s"], rel=1e-12
    )
    assert result["lammps_version"]


@needs_lammps
@pytest.mark.skipif(
    shutil.which("mpirun") is None or (os.cpu_count() or 1) < 2, reason="needs mpirun and 2 cores"
)
def test_tiny_run_on_two_ranks_keeps_every_atom(tmp_path):
    written = _tiny_case(tmp_path)
    result = run_lammps(written, 2)
    assert (result["n_procs"], result["n_atoms"]) == (2, written.n_atoms)


@needs_lammps
def test_failing_input_raises_with_the_lammps_error_line(tmp_path):
    written = _tiny_case(tmp_path)
    script = written.input_path.read_text().replace("run 2000", "no_such_command")
    written.input_path.write_text(script)
    with pytest.raises(LammpsError, match="ERROR"):
        run_lammps(written, 1)
