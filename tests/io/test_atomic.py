import json
import math

import numpy as np
import pytest

from agglodem.errors import InputError
from agglodem.io.atomic import atomic_path, atomic_write_json, atomic_write_text


def test_atomic_path_renames_the_temporary_file_onto_the_target(tmp_path):
    target = tmp_path / "out.txt"
    with atomic_path(target) as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith(".out.txt.tmp-")
        tmp.write_text("done")
        assert not target.exists()
    assert target.read_text() == "done"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_exception_inside_atomic_path_leaves_no_file_and_no_temporary(tmp_path):
    target = tmp_path / "out.txt"
    with pytest.raises(RuntimeError, match="interrupted"):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []


def test_exception_inside_atomic_path_keeps_the_previous_file(tmp_path):
    target = tmp_path / "out.txt"
    atomic_write_text(target, "old")
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(target) as tmp:
            tmp.write_text("new")
            raise KeyboardInterrupt
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_missing_parent_directory_is_an_input_error_naming_it(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        atomic_write_text(tmp_path / "nope" / "out.txt", "x")


def test_parent_that_is_a_file_is_an_input_error(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(InputError, match="is not a directory"):
        atomic_write_text(tmp_path / "file" / "out.txt", "x")


def test_json_is_sorted_indented_with_numpy_converted_and_nan_as_null(tmp_path):
    target = tmp_path / "meta.json"
    obj = {"b": np.float64(1.5), "a": np.arange(3), "nan": math.nan, "inf": np.inf,
           "nested": {"n": np.int64(7), "t": (1, np.bool_(True))}}
    atomic_write_json(target, obj)
    text = target.read_text()
    assert json.loads(text) == {"a": [0, 1, 2], "b": 1.5, "inf": None, "nan": None,
                                "nested": {"n": 7, "t": [1, True]}}
    assert text.index('"a"') < text.index('"b"') and '\n  "a"' in text
    assert "NaN" not in text and text.endswith("\n")


def test_json_of_an_unsupported_object_says_what_to_convert(tmp_path):
    with pytest.raises(InputError, match="convert it"):
        atomic_write_json(tmp_path / "x.json", {"x": object()})
    assert list(tmp_path.iterdir()) == []
