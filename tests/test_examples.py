"""The statistics of examples/ensemble_spread.py (docs/performance.md, "Session 17")."""

import importlib.util
import math
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _example(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_ensemble_spreads_are_the_pooled_and_stratified_statistics():
    spreads = _example("ensemble_spread").spreads
    values = {("t2", "o1"): [1.0, 3.0], ("ad", "o1"): [2.0, 6.0], ("t2", "o2"): [5.0], ("ad", "o2"): [4.0]}
    between, within, dof, (mean, se, n) = spreads(values, ["t2", "ad"], ["o1", "o2"])
    # by hand: first runs 1 and 5; group variances 2 and 8 with one degree of freedom each;
    # o1: 4 - 2, o2: 4 - 5; variance 5 (1/2 + 1/2) + 5 (1 + 1) over 2^2
    assert between == pytest.approx(math.sqrt(8.0))
    assert (within, dof) == (pytest.approx(math.sqrt(5.0)), 2)
    assert (mean, se, n) == (pytest.approx(0.5), pytest.approx(math.sqrt(15.0) / 2), 2)
    # one way, or no group of two: no difference
    assert spreads(values, ["t2"], ["o1", "o2"])[3] is None
    assert spreads({("t2", "o1"): [1.0], ("ad", "o1"): [2.0]}, ["t2", "ad"], ["o1"])[3] is None


def test_a_group_without_runs_says_how_to_write_one(tmp_path):
    parse_group = _example("ensemble_spread").parse_group
    with pytest.raises(SystemExit, match="WAY/STRATUM=RUN"):
        parse_group("table2=" + str(tmp_path))
    with pytest.raises(SystemExit, match="no finished run folder"):
        parse_group(f"table2/o1={tmp_path}/nothing*")
