"""The output folder of a study: study.toml, one folder per point, the agglomerate files.

Creating or reopening a folder (a folder holding another study is refused), where each point
and each agglomerate lives, and which points are finished (what a restart skips). The layout is
described in `agglodem.sweeps.study`.
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np

from ..errors import AgglodemError, InputError, SettingWarning
from ..io.atomic import atomic_write_text
from .study_schema import Point, Study, load_study

#: Name of an agglomerate file of a family, as `agglodem build --output FOLDER` writes it.
AGGLOMERATE_FILE = "gamma_{:g}.h5"


# --- the output folder --------------------------------------------------------------------------


def _differences(a, b, prefix=""):
    """Dotted keys whose values differ between two nested dicts."""
    out = []
    for k in sorted(set(a) | set(b)):
        x, y = a.get(k, "<absent>"), b.get(k, "<absent>")
        if isinstance(x, dict) and isinstance(y, dict):
            out += _differences(x, y, f"{prefix}{k}.")
        elif x != y:
            out.append(f"{prefix}{k}: {x!r} there, {y!r} here")
    return out


def study_differences(a: Study, b: Study) -> str:
    """What decides a result and differs between studies a and b, in words ("" if nothing: the
    axes, execution and analysis settings may differ)."""
    diff = _differences(a.identity(), b.identity())
    return "; ".join(diff[:5]) + ("; ..." if len(diff) > 5 else "")


def open_output(study: Study, output) -> list[str]:
    """Create or reopen a study folder; write study.toml. Returns notes for the user.

    Refuses a file, a non-empty folder that holds no study, and a folder holding a study
    that differs in anything but its axes, execution and analysis settings (`check_output`).
    """
    out = Path(output)
    notes = check_output(study, out)
    saved_path = out / "study.toml"
    try:
        (out / "points").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the study folder {out}: {exc.strerror}") from exc
    atomic_write_text(saved_path, study.to_toml())
    return notes


def check_output(study: Study, output) -> list[str]:
    """What `open_output` refuses, refused without writing anything; returns its notes."""
    out = Path(output)
    notes = []
    if out.exists() and not out.is_dir():
        raise InputError(f"output {out} is a file; give a folder for the study")
    saved_path = out / "study.toml"
    if saved_path.exists():
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", SettingWarning)  # said of the study being run already
                saved = load_study(saved_path)
        except AgglodemError as exc:
            raise InputError(f"{out} holds a study.toml this agglodem cannot read ({exc}); "
                             "use another --output") from exc
        diff = study_differences(saved, study)
        if diff:
            raise InputError(f"{out} holds another study ({diff}); use another --output, or the study file "
                             f"saved there ({saved_path})")
        old, new = {p.name for p in saved.points()}, {p.name for p in study.points()}
        if old != new:
            notes.append(f"axes changed: {len(new - old)} new point(s), {len(old - new)} no longer in the study "
                         "(their folders are kept)")
    elif out.exists() and any(p for p in out.iterdir() if not p.name.startswith(".")):
        raise InputError(f"{out} is not empty and holds no study.toml (another run or study?); "
                         "give an empty or new folder")
    return notes


def point_dir(output, point: Point) -> Path:
    return Path(output) / "points" / point.name


def is_finished(run_dir) -> bool:
    """A run folder holds a finished impact: summary.json and no checkpoint (`impact` semantics)."""
    run_dir = Path(run_dir)
    return (run_dir / "summary.json").is_file() and not (run_dir / "checkpoint.h5").exists()


def read_point_summary(output, point: Point) -> dict | None:
    """summary.json of a finished point, checked to be this point's run; None if unfinished.

    `impact(..., resume=True)` returns a finished folder's result whatever settings it is given,
    so a folder holding a run of another V, gamma or rotation is an error here, not a result.
    """
    run_dir = point_dir(output, point)
    if not is_finished(run_dir):
        return None
    summary = json.loads((run_dir / "summary.json").read_text())
    if point.collision:  # a collision's rotations are in its config.json (docs/collisions.md)
        config = json.loads((run_dir / "config.json").read_text()).get("collision", {})
        found = (summary.get("velocity_m_s"), summary.get("surface_energy_j_m2"), summary.get("impact_parameter_m"),
                 config.get("rotation_seed"), config.get("rotation_seed_b"))
        wanted = (point.velocity, point.surface_energy, point.impact_parameter, point.rotation_seed,
                  point.rotation_seed_b)
        if found != wanted:
            raise InputError(f"{run_dir} holds a collision of V = {found[0]} m/s, gamma = {found[1]} J/m^2, b = "
                             f"{found[2]} m, rotation seeds {found[3]} and {found[4]}, not this point's {wanted}; "
                             "move it away")
        return summary
    from ..setups.impact import read_summary

    summary = read_summary(run_dir)  # an older summary's COR over V_c, as today's
    found = (summary.get("velocity_m_s"), summary.get("surface_energy_j_m2"), summary.get("rotation_seed"),
             summary.get("angle_deg", 0.0))  # runs from before oblique impacts were normal ones
    if found != (point.velocity, point.surface_energy, point.rotation_seed, point.angle):
        raise InputError(f"{run_dir} holds a run of V = {found[0]} m/s, gamma = {found[1]} J/m^2, rotation seed "
                         f"{found[2]}, angle {found[3]} deg, not this point's ({point.velocity}, "
                         f"{point.surface_energy}, {point.rotation_seed}, {point.angle}); move it away")
    return summary


def agglomerate_path(study: Study, output, surface_energy) -> Path:
    """The agglomerate file of gamma: in [agglomerate] directory, or OUTPUT/agglomerates/."""
    folder = Path(study.agglomerate.directory) if study.agglomerate.directory else Path(output) / "agglomerates"
    return folder / AGGLOMERATE_FILE.format(surface_energy)


def check_agglomerate(agglomerate, study: Study, surface_energy, path) -> None:
    """InputError unless the agglomerate file is the one the study describes."""
    spec = study.agglomerate
    radius = float(np.min(agglomerate.radii))
    wanted = {
        "surface_energy_j_m2": float(surface_energy), "n_particles": spec.n_particles, "diameter_m": spec.diameter,
        "seed": spec.seed, "material": study.material.with_surface_energy(0.0).to_dict(),
        "model": study.model.to_dict(), "preparation": spec.preparation.to_dict(),
    }
    found = {
        "surface_energy_j_m2": float(agglomerate.surface_energy), "n_particles": agglomerate.n_particles,
        "diameter_m": 2.0 * radius, "seed": agglomerate.seed,
        "material": agglomerate.material.with_surface_energy(0.0).to_dict(),
        "model": agglomerate.model.to_dict(), "preparation": agglomerate.settings.to_dict(),
    }
    if not spec.sizes.mono or agglomerate.sizes is not None:  # unequal primaries: the mean and the draw
        wanted["sizes"] = spec.sizes.to_dict()
        found["sizes"] = agglomerate.sizes
        found["diameter_m"] = (agglomerate.sizes or {}).get("diameter", found["diameter_m"])
    if spec.mixture is not None or getattr(agglomerate, "mixture", None) is not None:  # docs/mixtures.md
        wanted["mixture"] = None if spec.mixture is None else spec.mixture.to_dict()
        found["mixture"] = None if agglomerate.mixture is None else agglomerate.mixture.to_dict()
    if math.isclose(found["diameter_m"], wanted["diameter_m"], rel_tol=1e-12):
        found["diameter_m"] = wanted["diameter_m"]
    diff = _differences(found, wanted)
    if diff:
        raise InputError(f"agglomerate {path} is not the study's ({'; '.join(diff[:4])}); "
                         "rebuild it or fix the study file")
