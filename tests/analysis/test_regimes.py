"""Every branch and boundary of the regime rule of SPEC 10."""

import math

import pytest

from agglodem.analysis.regimes import Regime, classify_regime
from agglodem.errors import InputError

H = 1e-3
NAN = math.nan


def classify(f_b, first_apex=None, left=False, touches=False, apex=NAN):
    return classify_regime(f_b, first_apex, left, touches, apex, domain_height_m=H)


@pytest.mark.parametrize(
    ("first_apex", "left", "expected"),
    [
        (2e-3, False, Regime.REBOUND),
        (H, False, Regime.REBOUND),  # apex exactly H reaches the top
        (math.nextafter(H, 0.0), False, Regime.VIBRATION),
        (0.5e-3, True, Regime.REBOUND),  # left the domain (e.g. through a side)
        (0.5e-3, False, Regime.VIBRATION),
        (None, False, Regime.VIBRATION),  # never left the wall
        (NAN, False, Regime.VIBRATION),
    ],
)
def test_intact_agglomerate_rebounds_only_if_its_first_flight_reaches_the_top(first_apex, left, expected):
    assert classify(0.0, first_apex, left) is expected


@pytest.mark.parametrize("f_b", [math.nextafter(0.9, 1.0), 0.95, 1.0])
def test_more_than_ninety_percent_broken_off_is_shattering(f_b):
    assert classify(f_b, touches=True) is Regime.SHATTERING
    assert classify(f_b, apex=1.0) is Regime.SHATTERING


def test_exactly_ninety_percent_broken_off_is_not_shattering():
    assert classify(0.9, touches=True) is Regime.PANCAKING
    assert classify(0.9, apex=1e-4) is Regime.FRAGMENTATION


@pytest.mark.parametrize("f_b", [1e-4, 0.5, 0.9])
def test_largest_fragment_on_the_wall_is_pancaking(f_b):
    assert classify(f_b, touches=True) is Regime.PANCAKING


def test_largest_fragment_hopping_lower_than_one_diameter_is_pancaking():
    assert classify(0.3, apex=4.9e-6) is Regime.PANCAKING
    assert classify(0.3, apex=math.nextafter(5e-6, 0.0)) is Regime.PANCAKING


def test_largest_fragment_clearing_one_diameter_is_fragmentation():
    assert classify(0.3, apex=5e-6) is Regime.FRAGMENTATION  # apex < 2R is strict
    assert classify(0.3, apex=1e-4) is Regime.FRAGMENTATION


def test_pancake_apex_is_a_parameter():
    assert classify_regime(0.3, None, False, False, 8e-6, pancake_apex_m=1e-5) is Regime.PANCAKING


def test_shatter_fraction_is_a_parameter():
    assert classify_regime(0.85, None, False, True, NAN, shatter_fraction=0.8) is Regime.SHATTERING


def test_first_flight_is_irrelevant_once_particles_broke_off():
    assert classify(0.01, first_apex=2e-3, left=True, touches=True) is Regime.PANCAKING


def test_largest_fragment_in_flight_without_an_apex_is_refused():
    with pytest.raises(InputError, match="largest_apex_m"):
        classify(0.3, touches=False, apex=NAN)


@pytest.mark.parametrize("f_b", [-0.1, 1.1, NAN])
def test_broken_off_fraction_outside_zero_one_is_refused(f_b):
    with pytest.raises(InputError, match="broken_off_fraction"):
        classify(f_b)


def test_regime_values_are_the_spec_names():
    assert [r.value for r in Regime] == ["rebound", "vibration", "fragmentation", "pancaking", "shattering"]
    assert Regime("pancaking") is Regime.PANCAKING
