"""`agglodem report STUDY_DIR`: one self-contained HTML page of a study folder.

The page (default STUDY_DIR/report.html, written atomically) shows how far the study is (a study
still running gets a report of its finished points that says so), the regime map as a figure and
as a table (runs that ended without settling marked †), the study's figures, the results table
(one row per finished point), the master curve, the study's settings (its study.toml), the
agglomerates, and the versions and provenance. Figures are embedded PNGs; the page loads nothing
(`agglodem.reporting.html`). The study folder is read, not written: the results table and the
master curve are made in memory from the point folders, as `agglodem plot` makes them.
"""

from __future__ import annotations

import datetime
import math
import warnings
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from ..errors import AgglodemError, InputError, SettingWarning
from . import html as h
from .regime_table import LEGEND, UNSETTLED_MARK, cell_regime, cell_text, point_text, regime_grid

#: File name of the report in the study folder.
REPORT_FILE = "report.html"

#: Caption of each study figure (`agglodem.plotting.study`), in the page's order after the map.
FIGURE_CAPTIONS = {
    "regime_map.png": "Post-impact regime of every finished (γ, V), log axes (paper Fig. 1); grey crosses: points "
                      "not finished yet; n/m: n of m impact orientations agree.",
    "reproducibility.png": "Largest fragment for each impact orientation of the points run with several (Fig. 2).",
    "restitution.png": "Coefficient of restitution against V in the rebound regime, one series per γ (Fig. 5).",
    "coordination.png": "Coordination number before and after the impact at one V (Fig. 7).",
    "fragment_speed.png": "Speed of each fragment over V at the end of the run against its size, one γ (Fig. 10).",
    "fragment_vertical_velocity.png": "Vertical velocity of each fragment over V against its size, one V (Fig. 11).",
    "damage_ratio.png": "Damage ratio against Δ with the fitted master curve (Fig. 13).",
}


def _missing(value) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


def _fmt(spec):
    def fmt(value):
        if _missing(value):
            return "–"
        try:
            return format(float(value), spec) if spec != "d" else str(int(value))
        except (TypeError, ValueError):
            return str(value)

    return fmt


def _yes_no(value):
    return "–" if _missing(value) else ("yes" if bool(value) else f"no {UNSETTLED_MARK}")


def _text(value):
    return "–" if _missing(value) else str(value)


def _microseconds(value):
    return "–" if _missing(value) else f"{1e6 * float(value):.1f}"


#: Columns of the results table: (column of the study's results table, header, format, numeric).
RESULT_COLUMNS = (
    ("point", "point", _text, False),
    ("surface_energy_j_m2", "γ [J/m²]", _fmt("g"), True),
    ("velocity_m_s", "V [m/s]", _fmt("g"), True),
    ("rotation", "rotation", _fmt("d"), True),
    ("regime", "regime", _text, False),
    ("settled", "settled", _yes_no, False),
    ("stop_reason", "stop reason", _text, False),
    ("n_fragments", "fragments", _fmt("d"), True),
    ("largest_fragment_size", "largest fragment [primaries]", _fmt("d"), True),
    ("broken_off_fraction", "broken off", _fmt(".4g"), True),
    ("damage_ratio", "damage ratio", _fmt(".3g"), True),
    ("coefficient_of_restitution", "COR", _fmt(".3f"), True),
    ("delta", "Δ", _fmt(".3g"), True),
    ("time_after_contact_s", "end after contact [µs]", _microseconds, True),
    ("steps", "steps", _fmt("d"), True),
    ("wall_time_s", "wall time [s]", _fmt(".0f"), True),
)


@dataclass
class Report:
    """What `write_report` wrote: the page, the study's points and how many have finished."""

    path: Path
    n_points: int
    n_finished: int

    @property
    def status(self) -> str:
        return f"{self.n_finished} of {self.n_points} points finished"


# --- reading the folder -------------------------------------------------------------------------


def check_study_folder(folder) -> Path:
    """`folder` as a Path; InputError in one line where it is not a study folder."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"{folder} is not a folder; give a study folder (the --output of `agglodem study`)")
    if not (folder / "study.toml").is_file():
        raise InputError(f"{folder} is not a study folder (it holds no study.toml); give the folder that "
                         "`agglodem study --output` wrote")
    return folder


def _study_data(folder: Path):
    """The folder's `StudyData` (in memory); InputError in one line where the folder is no study."""
    from ..plotting.study import StudyData

    check_study_folder(folder)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SettingWarning)  # said when the study was run
        try:
            data = StudyData(folder, refresh=False)
        except AgglodemError as exc:
            raise InputError(f"{folder} holds a study this agglodem cannot read: {exc}") from None
    if data.study is not None and data.study.kind == "collision":
        raise InputError(f"{folder} holds a collision study: the report is of regime maps; its table is "
                         f"{folder / 'results.csv'}, and `agglodem plot {folder}` draws its outcome map")
    return data


def _study_running(folder: Path) -> bool:
    """An `agglodem study` holds the folder's lock now."""
    import fcntl

    lock = folder / ".study.lock"
    if not lock.is_file():
        return False
    try:
        with open(lock) as f:
            try:
                fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                return True
            fcntl.flock(f.fileno(), fcntl.LOCK_UN)
    except OSError:
        return False
    return False


def _unfinished(data) -> list[tuple[object, str]]:
    """(point, what its folder holds) of each point of the study without a result."""
    from ..sweeps.study_folder import point_dir

    done = set(data.table["point"]) if len(data.table) else set()
    out = []
    for p in data.points():
        if p.name in done:
            continue
        folder = point_dir(data.folder, p)
        if data.source == "table":
            state = "not in the results table"
        elif (folder / "checkpoint.h5").exists():
            state = "running or interrupted: a checkpoint to continue from"
        elif folder.is_dir():
            state = "started, no checkpoint yet (or failed: see the study's output)"
        else:
            state = "not started"
        out.append((p, state))
    return out


# --- sections -----------------------------------------------------------------------------------


def _status(data, unfinished, running) -> str:
    n_points, n_done = len(data.points()), len(data.table)
    if not unfinished:
        text = f"All {n_points} points finished."
    else:
        states = Counter(state for _, state in unfinished)
        text = (f"Partial: {n_done} of {n_points} points finished; the map, the figures and the tables show the "
                f"finished points only ({'; '.join(f'{n} {s}' for s, n in states.items())}). Run `agglodem report` "
                "again as the study goes on.")
    if running:
        text += " An `agglodem study` is running on this folder now."
    if data.source == "table":
        text += " Read from the folder's results table (it holds no point folders)."
    unsettled = int((~data.table["settled"].astype(bool)).sum()) if len(data.table) and "settled" in data.table else 0
    if unsettled:
        text += f" {unsettled} finished point(s) ended without settling ({UNSETTLED_MARK})."
    return h.element("p", h.escape(text), {"id": "status", "class": "status partial" if unfinished else "status"})


def _tint(colour: str, weight: float = 0.28) -> str:
    """`colour` (#rrggbb) mixed with white: a background that keeps black text readable."""
    rgb = [int(colour[i:i + 2], 16) for i in (1, 3, 5)]
    return "#" + "".join(f"{round(255 - weight * (255 - c)):02x}" for c in rgb)


def _map_table(data) -> str:
    from ..plotting.study import REGIME_STYLE

    pairs = [(p.surface_energy, p.velocity) for p in data.points()]
    gammas, velocities, cells = regime_grid(data.table, pairs)
    wanted = set(pairs)
    headers = ["V [m/s] \\ γ [J/m²]", *(f"{g:g}" for g in gammas)]
    rows = []
    for v in velocities:
        items = [(f"{v:g}", {"class": "num"})]
        for g in gammas:
            rows_here = cells.get((g, v))
            if rows_here is not None:
                text = cell_text(rows_here)
                regime, _ = cell_regime(rows_here)
                colour = REGIME_STYLE.get(regime, ("", "#7f7f7f"))[1]
                detail = "; ".join(f"rotation {int(r['rotation'])}: {r['regime']}, {point_text(r)}"
                                   for _, r in rows_here.sort_values("rotation").iterrows())
                items.append((text, {"class": "unsettled" if UNSETTLED_MARK in text else None,
                                     "style": f"background: {_tint(colour)}", "title": detail,
                                     "data-regime": regime}))
            elif (g, v) in wanted:
                items.append(("·", {"class": "not-finished", "title": "not finished"}))
            else:
                items.append(("", None))
        rows.append((items, None))
    legend = h.element("p", h.escape(LEGEND + "; · not finished."), {"class": "note"})
    return h.table(headers, rows, {"id": "regime-map-table", "class": "regime-map"}) + legend


def _figures(data) -> tuple[str, str]:
    """(the regime map figure, every other figure) as HTML."""
    from ..plotting.study import figure_makers, figure_png

    parts = {}
    for name, make in figure_makers().items():
        caption = FIGURE_CAPTIONS.get(name, name)
        fig_id = name.removesuffix(".png").replace("_", "-") + "-figure"
        try:
            image = h.png_image(figure_png(make(data)), caption, {"id": fig_id})
        except Exception as exc:  # one figure's fault must not cost the page: said where it would be
            warnings.warn(f"{name} could not be drawn: {type(exc).__name__}: {exc}", stacklevel=2)
            image = h.element("p", h.escape(f"{name} could not be drawn: {type(exc).__name__}: {exc}"),
                              {"class": "note", "id": fig_id})
        parts[name] = h.element("figure", image + h.element("figcaption", h.escape(caption)))
    first = parts.pop("regime_map.png")
    return first, "".join(parts.values())


def _results_table(data) -> str:
    table = data.table
    if len(table) == 0:
        return h.element("p", "No point has finished yet.", {"class": "note"})
    table = table.sort_values(["surface_energy_j_m2", "velocity_m_s", "rotation"])
    if "time_after_contact_s" not in table and {"simulated_time_s", "first_contact_time_s"} <= set(table):
        table = table.assign(time_after_contact_s=table["simulated_time_s"] - table["first_contact_time_s"])
    headers = [header for _, header, _, _ in RESULT_COLUMNS]
    rows = []
    for _, row in table.iterrows():
        items = []
        for column, _, fmt, numeric in RESULT_COLUMNS:
            cls = "num" if numeric else ("reason" if column == "stop_reason" else column)
            items.append((fmt(row.get(column)), {"class": cls}))
        settled = row.get("settled")
        unsettled = not _missing(settled) and not bool(settled)
        rows.append((items, {"class": "unsettled" if unsettled else None, "data-point": row["point"]}))
    note = h.element("p", h.escape(
        f"One row per finished point ({len(table)}); every column of every point is in results.csv and "
        f"results.parquet (`agglodem plot` writes them). {UNSETTLED_MARK}: ended without settling."), {"class": "note"})
    return h.table(headers, rows, {"id": "results-table"}) + note


def _unfinished_list(unfinished) -> str:
    if not unfinished:
        return ""
    rows = [([p.name, f"{p.surface_energy:g}", f"{p.velocity:g}", str(p.rotation), state], None)
            for p, state in unfinished]
    return (h.element("h3", f"Points not finished ({len(unfinished)})")
            + h.table(["point", "γ [J/m²]", "V [m/s]", "rotation", "state"], rows, {"id": "unfinished-table"}))


def _master_curve(data) -> str:
    mc = data.master_curve or {}
    if not mc.get("fitted"):
        text = f"Not fitted: {mc.get('reason', 'no finished points')}."
    else:
        text = (f"{mc.get('formula', mc.get('model'))}: Δ0 = {mc['delta0']:.4g}, k = {mc['exponent_k']:.3g}, "
                f"from {mc.get('n_points', '?')} points with D > 0")
        if mc.get("excluded_regimes"):
            text += f"; regimes left out: {', '.join(mc['excluded_regimes'])}"
        text += "."
    return h.element("p", h.escape(text), {"id": "master-curve"})


def _settings(data) -> str:
    study = data.study
    a, axes = study.agglomerate, study.axes
    summary = {
        "name": study.name, "points": f"{len(study.points())} ({len(axes.surface_energies)} γ × "
                                      f"{len(axes.velocities)} V"
                                      + (f" × {len(axes.angles)} angles" if axes.angles != (0.0,) else "")
                                      + f" × {axes.rotations} rotation(s)"
                                      + (f", plus {len(study.repeats)} [[repeats]]" if study.repeats else "") + ")"
                                      + (f"; this page shows the {len(data.points())} normal impacts (angle 0; "
                                         "the oblique ones: docs/oblique.md)" if axes.angles != (0.0,) else ""),
        "surface energies γ [J/m²]": ", ".join(f"{g:g}" for g in axes.surface_energies),
        "velocities V [m/s]": ", ".join(f"{v:g}" for v in axes.velocities),
        "agglomerate": f"{a.n_particles} primaries of {a.diameter * 1e6:g} µm, seed {a.seed}",
        "contact model": study.model.name,
        "end of each run": ("steady state, or the cap" if study.run.time_after_contact is None
                            else f"{study.run.time_after_contact * 1e6:g} µs after the first contact (fixed)"),
    }
    text = (data.folder / "study.toml").read_text()
    return (h.key_value_table(summary, {"id": "settings-summary"})
            + h.element("p", "The resolved study (study.toml in the folder; every key, SI units in the key names; "
                             "docs/study.md):", {"class": "note"})
            + h.element("pre", h.escape(text), {"id": "study-toml"}))


def _agglomerates(data) -> str:
    from ..setups.agglomerate import load_agglomerate
    from ..sweeps.study_folder import agglomerate_path

    rows = []
    for g in data.study.axes.surface_energies:
        path = agglomerate_path(data.study, data.folder, g)
        if not path.is_file():
            rows.append(([f"{g:g}", str(path), "not prepared yet", "", "", "", ""], None))
            continue
        try:
            agg = load_agglomerate(path)
        except AgglodemError as exc:
            rows.append(([f"{g:g}", str(path), f"cannot be read: {exc}", "", "", "", ""], None))
            continue
        rows.append(([f"{g:g}", str(path), str(agg.n_particles), f"{agg.diameter * 1e6:.2f}",
                      f"{agg.solid_fraction:.4f}", f"{agg.coordination_number:.3f}", agg.agglodem_version], None))
    return h.table(["γ [J/m²]", "file", "primaries", "D [µm]", "solid fraction", "coordination",
                    "prepared with agglodem"], rows, {"id": "agglomerates-table"})


def _provenance(data) -> str:
    from .provenance import machine, versions

    table = data.table
    study = {"study folder": str(data.folder.resolve()), "study file": str((data.folder / "study.toml").resolve())}
    if len(table) and "agglodem_version" in table:
        study["points run with agglodem"] = ", ".join(f"{v} ({n} points)" for v, n in
                                                      Counter(map(str, table["agglodem_version"])).items())
    if len(table) and "wall_time_s" in table:
        study["wall time of the finished points"] = f"{float(table['wall_time_s'].sum()) / 3600:.2f} h (one point " \
                                                    "per process; the sum, not the elapsed time)"
    if data.source == "points" and len(table):
        stamps = [(data.folder / "points" / str(p) / "summary.json").stat().st_mtime for p in table["point"]]
        first, last = (datetime.datetime.fromtimestamp(t, datetime.timezone.utc).replace(microsecond=0)
                       for t in (min(stamps), max(stamps)))
        study["points finished"] = f"between {first:%Y-%m-%d %H:%M} and {last:%Y-%m-%d %H:%M} UTC"
    return (h.element("h3", "The study") + h.key_value_table(study, {"id": "study-provenance"})
            + h.element("h3", "This report") + h.key_value_table({**machine(), "command": f"agglodem report "
                                                                  f"{data.folder}"}, {"id": "report-provenance"})
            + h.element("h3", "Versions (of the agglodem that wrote this report)")
            + h.key_value_table(versions(), {"id": "versions"}))


# --- the page -----------------------------------------------------------------------------------


def report_html(study_dir) -> tuple[str, int, int]:
    """(the page, points of the study, points finished) of a study folder."""
    folder = Path(study_dir)
    data = _study_data(folder)
    unfinished = _unfinished(data)
    running = _study_running(folder)
    regime_figure, other_figures = _figures(data)
    n_points, n_done = len(data.points()), len(data.table)
    title = f"agglodem study report: {data.study.name}"
    nav = h.element("nav", "".join(h.element("a", text, {"href": f"#{anchor}"}) for anchor, text in (
        ("map", "Regime map"), ("figures", "Figures"), ("results", "Results"), ("settings", "Settings"),
        ("agglomerates", "Agglomerates"), ("provenance", "Versions and provenance"))))
    body = "".join([
        h.element("header", h.element("h1", h.escape(title)) + h.element(
            "p", h.escape(f"{data.label()} · {n_done} of {n_points} points finished"), {"class": "note"})
                  + _status(data, unfinished, running) + nav),
        h.section("map", "Regime map", regime_figure + _map_table(data)),
        h.section("figures", "Figures", other_figures),
        h.section("results", "Results", _results_table(data) + _unfinished_list(unfinished)
                  + h.element("h3", "Master curve") + _master_curve(data)),
        h.section("settings", "Settings", _settings(data)),
        h.section("agglomerates", "Agglomerates", _agglomerates(data)),
        h.section("provenance", "Versions and provenance", _provenance(data)),
    ])
    return h.page(title, body), n_points, n_done


def write_report(study_dir, output=None) -> Report:
    """Write the report of a study folder to `output` (default STUDY_DIR/report.html), atomically."""
    from ..io.atomic import atomic_write_text, check_writable_parent

    folder = check_study_folder(study_dir)
    path = check_writable_parent(folder / REPORT_FILE if output is None else Path(output))
    text, n_points, n_done = report_html(study_dir)
    atomic_write_text(path, text)
    return Report(path=path, n_points=n_points, n_finished=n_done)


__all__ = ["FIGURE_CAPTIONS", "REPORT_FILE", "RESULT_COLUMNS", "Report", "check_study_folder", "report_html",
           "write_report"]
