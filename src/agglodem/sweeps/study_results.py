"""The results table of a study: one row per finished point (inputs, Delta, summary fields).

Written as OUTPUT/results.csv and OUTPUT/results.parquet after every run of the study.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import InputError
from ..io.atomic import atomic_path
from .study_folder import read_point_summary
from .study_schema import Study


#: Columns that come first in the table, in this order.
INPUT_COLUMNS = ("point", "surface_energy_j_m2", "velocity_m_s", "angle_deg", "impact_parameter_m", "rotation",
                 "rotation_seed", "rotation_seed_b", "delta", "regime", "outcome")


def _flatten(d, prefix=""):
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}_"))
        elif isinstance(v, (list, tuple)):
            out[f"{prefix}{k}"] = json.dumps(v)
        else:
            out[f"{prefix}{k}"] = v
    return out


def results_table(study: Study, output):
    """One row per finished point of the study: inputs, Delta and every summary.json field."""
    import pandas as pd

    rows = []
    for p in study.points():
        summary = read_point_summary(output, p)
        if summary is None:
            continue
        row = {"point": p.name, "surface_energy_j_m2": p.surface_energy, "velocity_m_s": p.velocity,
               "angle_deg": p.angle, "rotation": p.rotation, "rotation_seed": p.rotation_seed,
               "delta": summary.get("delta", study.delta(p.velocity, p.surface_energy))}
        if p.collision:  # no wall, no angle: the offset of B and B's own rotation
            del row["angle_deg"]
            row["impact_parameter_m"] = p.impact_parameter
            row["rotation_seed_b"] = p.rotation_seed_b
        for k, v in _flatten(summary).items():
            row.setdefault(k, v)
        row["point_dir"] = str(Path("points") / p.name)
        rows.append(row)
    table = pd.DataFrame(rows)
    if table.empty:
        return pd.DataFrame(columns=list(INPUT_COLUMNS))
    first = [c for c in INPUT_COLUMNS if c in table]
    table = table[first + [c for c in table.columns if c not in first]]
    for c in table.columns:  # None (no COR once broken, no apex without a flight) -> NaN
        if table[c].dtype == object and all(_numeric_or_none(v) for v in table[c]):
            table[c] = pd.to_numeric(table[c].astype(float))
    return table


def _numeric_or_none(v):
    return v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))


def write_results(study: Study, output):
    """results.csv and results.parquet (atomically) from the finished points; returns the table."""
    output = Path(output)
    table = results_table(study, output)
    with atomic_path(output / "results.csv") as tmp:
        table.to_csv(tmp, index=False)
    with atomic_path(output / "results.parquet") as tmp:
        table.to_parquet(tmp, index=False)
    return table


def read_results(output):
    """The results table of a study folder (parquet if present, else CSV)."""
    import pandas as pd

    output = Path(output)
    if (output / "results.parquet").is_file():
        return pd.read_parquet(output / "results.parquet")
    if (output / "results.csv").is_file():
        return pd.read_csv(output / "results.csv")
    raise InputError(f"{output} holds no results table (results.parquet or results.csv); run `agglodem study` "
                     "first")
