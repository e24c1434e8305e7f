"""The default model's answers, bit for bit, against the golden files (tests/golden_cases.py)."""

import json

import numpy as np
import pytest

import golden_cases as golden

pytestmark = pytest.mark.slow


def _assert_equal_arrays(name, expected, actual):
    missing = sorted(set(expected) ^ set(actual))
    assert not missing, f"{name}: arrays present on one side only: {missing}"
    differ = [k for k in expected if expected[k].shape != actual[k].shape
              or not np.array_equal(expected[k], actual[k], equal_nan=True)]
    assert not differ, f"{name}: arrays differ from the golden file: {differ}"


def test_builds_are_bit_identical():
    import agglodem

    for name, agg in golden.build_cases().items():
        pinned = agglodem.load_agglomerate(golden.GOLDEN_DIR / f"{name}.h5")
        expected = {"positions": pinned.positions, "velocities": pinned.velocities,
                    "angular_velocities": pinned.angular_velocities, "radii": pinned.radii,
                    **{f"contacts/{k}": v for k, v in pinned.contacts.items()}}
        actual = {"positions": agg.positions, "velocities": agg.velocities,
                  "angular_velocities": agg.angular_velocities, "radii": agg.radii,
                  **{f"contacts/{k}": v for k, v in agg.contacts.items()}}
        _assert_equal_arrays(name, expected, actual)
        assert agg.packing == pinned.packing


@pytest.fixture(scope="module")
def impacts():
    return golden.impact_cases()


def test_every_golden_case_is_run(impacts):
    pinned = {p.stem for p in golden.GOLDEN_DIR.glob("*.npz")}
    assert pinned == set(impacts)


@pytest.mark.parametrize("name", [c[0] for c in golden.IMPACTS] + [c[0] for c in golden.OPTION_CASES]
                         + ["adhesive_wall", "polydisperse"])
def test_impacts_are_bit_identical(impacts, name):
    arrays, results = impacts[name]
    with np.load(golden.GOLDEN_DIR / f"{name}.npz") as f:
        expected = {k: f[k] for k in f.files}
    _assert_equal_arrays(name, expected, {k: np.asarray(v) for k, v in arrays.items()})
    pinned = json.loads((golden.GOLDEN_DIR / f"{name}.json").read_text())
    now = json.loads(json.dumps(golden._jsonable(results)))
    # every pinned value must be the same; fields added since the files were made are not compared
    for group, values in pinned.items():
        differ = [k for k in values if now[group].get(k, "absent") != values[k]]
        assert not differ, f"{name}: {group} differs from the golden file in {differ}"
