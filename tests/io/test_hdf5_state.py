import h5py
import numpy as np
import pytest

from agglodem.errors import FileFormatError, InputError
from agglodem.io.hdf5_state import FORMAT_VERSION, read_header, read_state, write_state
from agglodem.physics.contact.history import FLOAT_COLUMNS, INT_COLUMNS, N_FLOAT, N_INT


def all_bit_patterns(rng, shape):
    """float64 array from random bits: NaNs with payloads, denormals, +-inf, -0.0 included."""
    bits = rng.integers(0, 2**63, size=shape, dtype=np.uint64) * np.uint64(2)
    bits[..., 0] |= np.uint64(1)
    arr = bits.view(np.float64)
    arr.flat[:6] = [np.nan, -np.nan, np.inf, -np.inf, -0.0, 5e-324]
    return arr


@pytest.fixture
def state(tmp_path):
    rng = np.random.default_rng(20240501)
    n, n_c = 50, 120
    arrays = {
        "positions": all_bit_patterns(rng, (n, 3)),
        "velocities": rng.normal(size=(n, 3)),
        "radii": np.full(n, 2.5e-6),
        "ids": rng.integers(-(2**62), 2**62, size=n, dtype=np.int64),
        "mask": rng.random(n) > 0.5,
    }
    groups = {"contacts": {
        "pairs": rng.integers(0, n, size=(n_c, 2), dtype=np.int64),
        "history_f": all_bit_patterns(rng, (n_c, N_FLOAT)),
        "history_i": rng.integers(0, 3, size=(n_c, N_INT), dtype=np.int64),
    }}
    attrs = {
        "surface_energy_j_m2": 0.02,
        "seed": 12345,
        "prepared": True,
        "label": "gamma=0.02",
        "gravity_m_s2": np.array([0.0, 0.0, -9.81]),
        "material": {"youngs_modulus_pa": 1e8, "poisson_ratio": 0.29, "odd": [float("nan"), -0.0]},
        "options": {"arms": "contact", "count_stretched": True, "axes": [1, 2, 3]},
        "nothing": None,
    }
    units = {"ids": "1", "mask": "1", "contacts/pairs": "1"}
    path = tmp_path / "agg.h5"
    write_state(path, "agglomerate", arrays, attrs, units, groups)
    return path, arrays, attrs, groups


def same_bits(a, b):
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def test_arrays_roundtrip_bit_exact_including_nan_inf_and_negative_zero(state):
    path, arrays, _, groups = state
    got_arrays, _, got_groups = read_state(path, "agglomerate")
    assert list(got_arrays) == list(arrays)
    for name, arr in arrays.items():
        assert same_bits(got_arrays[name], arr), name
    for name, arr in groups["contacts"].items():
        assert same_bits(got_groups["contacts"][name], arr), name


def test_attrs_roundtrip_with_nested_dicts_restored(state):
    path, _, attrs, _ = state
    _, got, _ = read_state(path, "agglomerate")
    assert got["surface_energy_j_m2"] == 0.02 and type(got["surface_energy_j_m2"]) is float
    assert got["seed"] == 12345 and type(got["seed"]) is int
    assert got["prepared"] is True and got["label"] == "gamma=0.02"
    assert same_bits(got["gravity_m_s2"], attrs["gravity_m_s2"])
    assert got["options"] == attrs["options"] and got["nothing"] is None
    material = got["material"]
    assert material["youngs_modulus_pa"] == 1e8 and np.isnan(material["odd"][0])
    assert np.signbit(material["odd"][1])
    assert set(got) == set(attrs)


def test_header_gives_kind_version_and_units_of_every_dataset(state):
    path = state[0]
    header = read_header(path)
    assert header["kind"] == "agglomerate" and header["format_version"] == FORMAT_VERSION
    assert header["created_utc"].endswith("Z")
    assert header["units"]["positions"] == "m" and header["units"]["velocities"] == "m/s"
    assert header["units"]["contacts/pairs"] == "1"
    with h5py.File(path) as f:
        assert list(f["contacts/history_f"].attrs["columns"]) == list(FLOAT_COLUMNS)
        assert list(f["contacts/history_i"].attrs["columns"]) == list(INT_COLUMNS)
        assert len(f["contacts/history_f"].attrs["column_units"]) == N_FLOAT
        assert all(ds.compression is None for ds in (f["positions"], f["contacts/history_f"]))


def test_empty_contact_history_roundtrips(tmp_path):
    path = tmp_path / "s.h5"
    groups = {"contacts": {"history_f": np.empty((0, N_FLOAT)),
                           "history_i": np.empty((0, N_INT), dtype=np.int64)}}
    write_state(path, "checkpoint", {}, {}, {}, groups)
    _, _, got = read_state(path, "checkpoint")
    assert got["contacts"]["history_f"].shape == (0, N_FLOAT)
    assert got["contacts"]["history_i"].dtype == np.int64


def test_wrong_kind_names_expected_and_found(state):
    with pytest.raises(FileFormatError, match="holds a 'agglomerate', expected .*'checkpoint'"):
        read_state(state[0], "checkpoint")


def test_newer_format_version_asks_to_upgrade(state):
    path = state[0]
    with h5py.File(path, "r+") as f:
        f.attrs["agglodem_format_version"] = np.int64(FORMAT_VERSION + 1)
    with pytest.raises(FileFormatError, match="format version 2.*upgrade agglodem"):
        read_state(path, "agglomerate")


def test_changed_history_columns_are_refused(state):
    path = state[0]
    with h5py.File(path, "r+") as f:
        f["contacts/history_i"].attrs["columns"] = ["bonded", "peeled", "branch", "breaks", "x"]
    with pytest.raises(FileFormatError, match="contact-history layout"):
        read_state(path, "agglomerate")


def test_not_hdf5_and_hdf5_without_agglodem_attributes_are_format_errors(tmp_path):
    text = tmp_path / "notes.h5"
    text.write_text("not hdf5")
    with pytest.raises(FileFormatError, match="not an HDF5 file"):
        read_state(text, "agglomerate")
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f["x"] = np.zeros(3)
    with pytest.raises(FileFormatError, match="without agglodem_kind"):
        read_state(foreign, "agglomerate")


def test_missing_file_is_an_input_error_naming_it(tmp_path):
    with pytest.raises(InputError, match="no such file: .*missing.h5"):
        read_state(tmp_path / "missing.h5", "agglomerate")


def test_dataset_without_unit_is_refused_and_nothing_written(tmp_path):
    path = tmp_path / "s.h5"
    with pytest.raises(InputError, match="no unit for dataset 'overlaps'"):
        write_state(path, "checkpoint", {"overlaps": np.zeros(3)}, {}, {})
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kwargs, message", [
    ({"arrays": {"history_f": np.zeros((3, 5))}}, "history_f"),
    ({"arrays": {"names": np.array(["a"])}}, "only numeric or bool"),
    ({"attrs": {"agglodem_kind": "x"}}, "reserved"),
    ({"attrs": {"when": object()}}, "attribute 'when'"),
    ({"units": {"typo": "m"}}, "not written"),
    ({"groups": {"positions": {}}}, "both an array and a group"),
])
def test_invalid_input_is_refused_with_what_to_change(tmp_path, kwargs, message):
    args = {"arrays": {"positions": np.zeros((2, 3))}, "attrs": {}, "units": {}, "groups": None}
    args.update(kwargs)
    with pytest.raises(InputError, match=message):
        write_state(tmp_path / "s.h5", "checkpoint", **args)
    assert list(tmp_path.iterdir()) == []
