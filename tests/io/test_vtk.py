import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest

from agglodem.errors import InputError
from agglodem.io.vtk import write_bonds_vtu, write_particles_vtu, write_pvd, write_quads_vtu


@pytest.fixture
def particles():
    rng = np.random.default_rng(7)
    n = 40
    return rng.uniform(0, 1e-4, size=(n, 3)), rng.uniform(2e-6, 3e-6, size=n), rng


def test_particles_vtu_reads_back_with_meshio(tmp_path, particles):
    positions, radii, rng = particles
    velocity = rng.normal(size=(len(radii), 3))
    fragment = rng.integers(0, 5, size=len(radii))
    on_wall = rng.random(len(radii)) > 0.5
    path = tmp_path / "particles_000001.vtu"
    write_particles_vtu(path, positions, radii,
                        {"velocity_m_s": velocity, "fragment_id": fragment, "on_wall": on_wall})
    mesh = meshio.read(path)
    assert np.array_equal(mesh.points, positions)
    assert mesh.cells[0].type == "vertex" and len(mesh.cells[0].data) == len(radii)
    assert np.array_equal(mesh.point_data["radius_m"], radii)
    assert np.array_equal(mesh.point_data["velocity_m_s"], velocity)
    assert np.array_equal(mesh.point_data["fragment_id"], fragment)
    assert np.array_equal(mesh.point_data["on_wall"], on_wall.astype(np.uint8))


def test_bonds_vtu_reads_back_with_meshio(tmp_path, particles):
    positions, _, rng = particles
    bond_i = np.array([0, 3, 7, 9])
    bond_j = np.array([1, 4, 8, 39])
    force = np.array([1e-6, -2e-6, 0.0, 3e-7])
    path = tmp_path / "bonds.vtu"
    write_bonds_vtu(path, positions, bond_i, bond_j,
                    {"normal_force_n": force, "tensile": force < 0})
    mesh = meshio.read(path)
    assert mesh.cells[0].type == "line"
    assert np.array_equal(mesh.cells[0].data, np.column_stack([bond_i, bond_j]))
    assert np.array_equal(mesh.cell_data["normal_force_n"][0], force)
    assert np.array_equal(mesh.cell_data["tensile"][0], [0, 1, 0, 0])


def test_zero_bonds_still_write_a_valid_grid(tmp_path, particles):
    path = tmp_path / "bonds.vtu"
    write_bonds_vtu(path, particles[0], [], np.array([], dtype=np.int64),
                    {"normal_force_n": np.zeros(0)})
    piece = ET.parse(path).getroot().find("UnstructuredGrid/Piece")
    assert piece.get("NumberOfCells") == "0"
    assert piece.get("NumberOfPoints") == str(len(particles[0]))


@pytest.mark.parametrize("kwargs, message", [
    ({"positions": np.zeros((4, 2))}, "shape \\(N, 3\\)"),
    ({"radii": np.zeros(3)}, "radii"),
    ({"point_data": {"v": np.zeros((4, 2))}}, "data 'v'"),
    ({"point_data": {"radius_m": np.zeros(4)}}, "taken"),
])
def test_particle_arrays_of_wrong_shape_are_refused(tmp_path, kwargs, message):
    args = {"positions": np.zeros((4, 3)), "radii": np.ones(4), "point_data": {}}
    args.update(kwargs)
    with pytest.raises(InputError, match=message):
        write_particles_vtu(tmp_path / "p.vtu", **args)


def test_bond_indices_out_of_range_are_refused(tmp_path):
    with pytest.raises(InputError, match="bond indices"):
        write_bonds_vtu(tmp_path / "b.vtu", np.zeros((4, 3)), [0], [4])


def test_pvd_lists_times_and_relative_files(tmp_path):
    path = tmp_path / "particles.pvd"
    write_pvd(path, [(0.0, "particles_000000.vtu"), (1.5e-6, "snap/particles_000001.vtu")])
    root = ET.parse(path).getroot()
    assert root.get("type") == "Collection"
    sets = root.findall("Collection/DataSet")
    assert [float(d.get("timestep")) for d in sets] == [0.0, 1.5e-6]
    assert [d.get("file") for d in sets] == ["particles_000000.vtu", "snap/particles_000001.vtu"]
    with pytest.raises(InputError, match="relative"):
        write_pvd(path, [(0.0, tmp_path / "abs.vtu")])


def test_quads_read_back_with_meshio(tmp_path):
    corners = np.array([[[0, 0, 0], [1, 0, 0], [1, 2, 0], [0, 2, 0]],
                        [[0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]]], dtype=float)
    force = np.array([[0.0, 0.0, 1e-6], [0.0, 0.0, 0.0]])
    path = tmp_path / "wall.vtu"
    write_quads_vtu(path, corners, {"force_n": force, "contacts": np.array([3, 0])})
    mesh = meshio.read(path)
    assert mesh.cells[0].type == "quad"
    assert np.array_equal(mesh.points[mesh.cells[0].data], corners)
    assert np.array_equal(mesh.cell_data["force_n"][0], force)
    assert np.array_equal(mesh.cell_data["contacts"][0], [3, 0])
    with pytest.raises(InputError, match="n_quads, 4, 3"):
        write_quads_vtu(path, corners[:, :3])
