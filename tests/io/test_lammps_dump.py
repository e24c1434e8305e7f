"""LAMMPS text dumps: the items in LAMMPS's order, integer and real columns, bad input refused."""

import numpy as np
import pytest

from agglodem.errors import InputError
from agglodem.io.lammps_dump import DIGITS, write_lammps_dump


def test_a_frame_has_the_lammps_items_in_order_and_round_trips_to_its_digits(tmp_path):
    rng = np.random.default_rng(3)
    x = rng.uniform(-1e-5, 1e-5, size=(5, 3))
    fragment = np.array([0, 0, 1, 2, 0])
    path = tmp_path / "f.lammpstrj"
    write_lammps_dump(path, step=42, time_s=4.62e-8, box_lo=x.min(0), box_hi=x.max(0),
                      columns={"id": np.arange(1, 6), "x": x[:, 0], "y": x[:, 1], "z": x[:, 2],
                               "fragment": fragment, "active": np.array([True, True, False, True, True])})
    lines = path.read_text().splitlines()
    assert lines[:6] == ["ITEM: TIME", "4.62e-08", "ITEM: TIMESTEP", "42", "ITEM: NUMBER OF ATOMS", "5"]
    assert lines[6] == "ITEM: BOX BOUNDS ss ss ss"
    box = np.array([[float(v) for v in line.split()] for line in lines[7:10]])
    assert np.array_equal(box, np.column_stack([x.min(0), x.max(0)]))  # exact: the box is written in full
    assert lines[10] == "ITEM: ATOMS id x y z fragment active"
    rows = [line.split() for line in lines[11:]]
    assert len(rows) == 5 and all(len(r) == 6 for r in rows)
    assert [r[0] for r in rows] == ["1", "2", "3", "4", "5"]
    assert [r[4] for r in rows] == ["0", "0", "1", "2", "0"] and [r[5] for r in rows] == ["1", "1", "0", "1", "1"]
    back = np.array([[float(v) for v in r[1:4]] for r in rows])
    np.testing.assert_allclose(back, x, rtol=10.0 ** (1 - DIGITS), atol=0)


def test_no_atoms_is_still_a_frame(tmp_path):
    path = tmp_path / "f.lammpstrj"
    write_lammps_dump(path, step=0, time_s=0.0, box_lo=(0, 0, 0), box_hi=(1, 1, 1), columns={"id": np.zeros(0, int)})
    assert path.read_text().splitlines()[5] == "0" and path.read_text().endswith("ITEM: ATOMS id\n")


@pytest.mark.parametrize("kwargs, message", [
    ({"columns": {}}, "at least one column"),
    ({"columns": {"id": np.arange(3), "x": np.zeros(2)}}, "column 'x'"),
    ({"columns": {"bad name": np.arange(3)}}, "without spaces"),
    ({"box_lo": (2, 0, 0)}, "box bounds"),
    ({"box_hi": (np.nan, 1, 1)}, "box bounds"),
])
def test_bad_frames_are_refused_and_nothing_is_written(tmp_path, kwargs, message):
    args = {"step": 1, "time_s": 1e-9, "box_lo": (0, 0, 0), "box_hi": (1, 1, 1), "columns": {"id": np.arange(3)}}
    args.update(kwargs)
    with pytest.raises(InputError, match=message):
        write_lammps_dump(tmp_path / "f.lammpstrj", **args)
    assert list(tmp_path.iterdir()) == []
