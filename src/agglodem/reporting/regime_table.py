"""The regime map as text: one cell per (gamma, V) with a letter for the regime, the number of
fragments or the coefficient of restitution, and a dagger where the run ended without settling.

Used by the study report (`agglodem report`) and by examples/steady_state_map.py.
"""

from __future__ import annotations

import math
from collections import Counter

#: One letter per regime, as the map tables write them.
LETTERS = {"rebound": "R", "vibration": "V", "fragmentation": "F", "pancaking": "P", "shattering": "S"}
#: Marks a run that ended without settling (at the cap, or at a fixed end).
UNSETTLED_MARK = "†"
#: What the letters and marks mean, for a caption under a map table.
LEGEND = ("R rebound, V vibration, F fragmentation (number of fragments), P pancaking (number of fragments), "
          "S shattering; e the coefficient of restitution where the agglomerate lifted off intact; "
          f"{UNSETTLED_MARK} the run ended without settling (it reached the cap max_time or a fixed end; its regime "
          "is that of its last state); n/m: n of the m impact orientations in the regime shown; ×m: all m agree")


def _number(value):
    """`value` as a float, or None where it is missing (None, NaN, not a number)."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return None if math.isnan(x) else x


def unsettled(row) -> bool:
    """The run of a results-table row ended without settling (False where the table does not say)."""
    settled = row.get("settled")
    return settled is not None and _number(settled) is not None and not bool(settled)


def point_text(row) -> str:
    """One point of a results table: letter, fragments for F/P, COR for an intact agglomerate;
    '†' where the run ended without settling. E.g. "F 12", "R e=0.73", "S †"."""
    regime = str(row["regime"])
    text = LETTERS.get(regime, regime)
    if text in ("F", "P") and _number(row.get("n_fragments")) is not None:
        text += f" {int(row['n_fragments'])}"
    cor = _number(row.get("coefficient_of_restitution"))
    if text in ("R", "V") and cor is not None:
        text += f" e={cor:.2f}"
    return f"{text} {UNSETTLED_MARK}" if unsettled(row) else text


def cell_regime(rows) -> tuple[str, int]:
    """(most frequent regime, how many rows have it) of the rows of one (gamma, V), the first row's
    regime winning a tie (the order of the rows: rotation 0 first)."""
    counts = Counter(str(r) for r in rows["regime"])
    best = max(counts.values())
    regime = next(str(r) for r in rows["regime"] if counts[str(r)] == best)
    return regime, best


def cell_text(rows) -> str:
    """The map cell of the rows of one (gamma, V) (one per impact orientation): `point_text` of a
    single row; for several, the most frequent regime's letter, "n/m" where the orientations
    disagree, and '†' where any of them ended without settling."""
    rows = rows.sort_values("rotation") if "rotation" in rows else rows
    if len(rows) == 1:
        return point_text(rows.iloc[0])
    regime, n = cell_regime(rows)
    text = LETTERS.get(regime, regime) + (f" {n}/{len(rows)}" if n < len(rows) else f" ×{len(rows)}")
    return f"{text} {UNSETTLED_MARK}" if any(unsettled(r) for _, r in rows.iterrows()) else text


def regime_grid(table, points=()):
    """(gammas ascending, velocities descending, {(gamma, V): rows}) of a results table; `points`,
    (gamma, V) pairs of a study, adds the axis values no finished point has yet."""
    cells = {} if len(table) == 0 else {
        (float(g), float(v)): rows for (g, v), rows in table.groupby(["surface_energy_j_m2", "velocity_m_s"])}
    pairs = set(cells) | {(float(g), float(v)) for g, v in points}
    gammas = sorted({g for g, _ in pairs})
    velocities = sorted({v for _, v in pairs}, reverse=True)
    return gammas, velocities, cells


__all__ = ["LEGEND", "LETTERS", "UNSETTLED_MARK", "cell_regime", "cell_text", "point_text", "regime_grid", "unsettled"]
