"""The five post-impact regimes and the rule that assigns one (docs/model.md#regimes, paper section 3)."""

import math
from enum import StrEnum

from agglodem.errors import InputError


class Regime(StrEnum):
    """Post-impact regime of an agglomerate (docs/model.md#regimes)."""

    REBOUND = "rebound"
    VIBRATION = "vibration"
    FRAGMENTATION = "fragmentation"
    PANCAKING = "pancaking"
    SHATTERING = "shattering"


def classify_regime(
    broken_off_fraction,
    first_flight_apex_m,
    left_domain,
    largest_touches_wall,
    largest_apex_m,
    domain_height_m=1e-3,
    pancake_apex_m=5e-6,
    shatter_fraction=0.9,
):
    """The regime (docs/model.md#regimes) from end-of-run quantities.

    broken_off_fraction: f_b at the end (docs/model.md#measurements).
    first_flight_apex_m: apex [m] of the intact agglomerate's first flight after the
        impact, None or NaN when it never left the wall.
    left_domain: the intact agglomerate left the domain.
    largest_touches_wall: the largest fragment touches the wall at the end.
    largest_apex_m: apex [m] of the largest fragment at the end (NaN while touching).
    domain_height_m: H [m]; pancake_apex_m: one primary diameter 2R [m] (default for
        R = 2.5 um); shatter_fraction: the 0.9 of the shattering rule.

    f_b == 0: rebound if the first-flight apex is >= H or the agglomerate left the
    domain, else vibration (including never leaving the wall). f_b > shatter_fraction:
    shattering (f_b exactly 0.9 is not). Otherwise pancaking if the largest fragment
    touches the wall or its apex is < pancake_apex_m, else fragmentation. The apex is
    the height of the lowest surface at the top of the flight (docs/model.md#regimes), so "an apex
    below one primary diameter above the wall" reads apex < pancake_apex_m, strictly:
    a fragment whose lowest surface rises exactly 2R clear of the wall has fragmented.
    """
    f_b = broken_off_fraction
    if not 0.0 <= f_b <= 1.0:
        raise InputError(f"broken_off_fraction must be in [0, 1], got {f_b}")
    if f_b == 0.0:
        if left_domain or (_finite(first_flight_apex_m) and first_flight_apex_m >= domain_height_m):
            return Regime.REBOUND
        return Regime.VIBRATION
    if f_b > shatter_fraction:
        return Regime.SHATTERING
    if largest_touches_wall:
        return Regime.PANCAKING
    if not _finite(largest_apex_m):
        raise InputError(
            f"largest_apex_m must be finite when the largest fragment is in flight, got {largest_apex_m}"
        )
    return Regime.PANCAKING if largest_apex_m < pancake_apex_m else Regime.FRAGMENTATION


def _finite(value):
    """True for a finite number, False for None or NaN."""
    return value is not None and math.isfinite(value)
