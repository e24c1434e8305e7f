import numpy as np
import pytest

from agglodem.errors import InputError
from agglodem.io.checkpoint import load_checkpoint, previous_checkpoint_path, save_checkpoint
from agglodem.physics.contact.history import N_FLOAT, N_INT


def checkpoint(step):
    rng = np.random.default_rng(step)
    arrays = {"positions": rng.normal(size=(30, 3)), "velocities": rng.normal(size=(30, 3)),
              "angular_velocities": rng.normal(size=(30, 3))}
    arrays["positions"][0] = [-0.0, np.nan, np.inf]
    groups = {"contacts": {"pairs": rng.integers(0, 30, size=(10, 2)),
                           "history_f": rng.normal(size=(10, N_FLOAT)),
                           "history_i": rng.integers(0, 2, size=(10, N_INT))}}
    attrs = {"step": step, "time_s": step * 1e-9, "config": {"seed": 1, "gamma_j_m2": 0.02}}
    return arrays, attrs, groups


def test_checkpoint_reloads_bit_exact(tmp_path):
    arrays, attrs, groups = checkpoint(5)
    path = tmp_path / "checkpoint.h5"
    save_checkpoint(path, arrays, attrs, units={"contacts/pairs": "1"}, groups=groups)
    got_arrays, got_attrs, got_groups = load_checkpoint(path)
    assert got_attrs == attrs
    for name, arr in arrays.items():
        assert got_arrays[name].tobytes() == arr.tobytes() and got_arrays[name].dtype == arr.dtype
    for name, arr in groups["contacts"].items():
        assert got_groups["contacts"][name].tobytes() == arr.tobytes()


def test_rotation_keeps_the_previous_checkpoint_as_prev(tmp_path):
    path = tmp_path / "checkpoint.h5"
    prev = previous_checkpoint_path(path)
    assert prev.name == "checkpoint.h5.prev"
    for step in (1, 2, 3):
        arrays, attrs, groups = checkpoint(step)
        save_checkpoint(path, arrays, attrs, units={"contacts/pairs": "1"}, groups=groups)
    assert load_checkpoint(path)[1]["step"] == 3
    assert load_checkpoint(prev)[1]["step"] == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["checkpoint.h5", "checkpoint.h5.prev"]


def test_failed_checkpoint_leaves_current_and_prev_untouched(tmp_path):
    path = tmp_path / "checkpoint.h5"
    for step in (1, 2):
        save_checkpoint(path, checkpoint(step)[0], {"step": step})
    with pytest.raises(InputError, match="no unit"):
        save_checkpoint(path, {"unknown_array": np.zeros(3)}, {"step": 3})
    assert load_checkpoint(path)[1]["step"] == 2
    assert load_checkpoint(previous_checkpoint_path(path))[1]["step"] == 1
    assert len(list(tmp_path.iterdir())) == 2
