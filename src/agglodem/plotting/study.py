"""Figures of a regime-map study folder (paper Figs 1, 2, 5, 7, 10, 11, 13).

`plot_study(study_dir)` reads the study (study.toml), its finished points (points/*/summary.json
and fragments.csv; or results.parquet / results.csv when the folder holds only a table),
refreshes results.csv, results.parquet and master_curve.json, and writes into study_dir/figures/,
each file under a temporary name that is then renamed:

  regime_map.png                Fig. 1: V against gamma, log axes, one marker per regime. A point
                                run with several rotations shows its most frequent regime and, when
                                the rotations disagree, how many agree ("3/4"). Points of the study
                                not finished yet are small grey crosses.
  reproducibility.png           Fig. 2: largest fragment size (primaries) for each rotation of the
                                points run with more than one, N = number of fragments on each bar;
                                one panel per V, at gamma = 0.02 J/m^2 as in the paper (else the
                                repeated gamma with the most broken runs).
  restitution.png               Fig. 5: coefficient of restitution against V in the rebound regime,
                                one series per gamma: mean over rotations, error bars their
                                standard deviation, and a least-squares line per gamma.
  coordination.png              Fig. 7: coordination number before and after the impact for each
                                gamma at one V (0.2 m/s when the study has it, else the V with the
                                most regimes), the bar after coloured by regime.
  fragment_speed.png            Fig. 10: |v|/V of each fragment at the end of the run against its
                                fragment fraction, one series per V, at one gamma (0.02 J/m^2 when
                                the study has it, else the gamma with the most broken points).
  fragment_vertical_velocity.png
                                Fig. 11: v_z/V against fragment fraction, one series per gamma, at
                                one V (1 m/s when present, else the V with the most broken points).
  damage_ratio.png              Fig. 13: damage ratio against Delta, log axes, one marker per
                                regime, with the fitted master curve (`sweeps.master_curve`).
                                Points left out of the fit are hollow; D = 0 points are drawn on the
                                lower edge as downward triangles.

A study with an angle axis (docs/oblique.md) draws its normal impacts (angle 0) here.
Fragment velocities are those at the end of each run (the paper's Figs 10 and 11 take a fixed
time, 63 and 47 us after impact); rotation 0 of each point is used. A figure with no data to show
says so on its axes rather than being left out, so a study always gives the same files.
Drawn with matplotlib's Agg canvas through `matplotlib.figure.Figure` (no pyplot).
"""

from __future__ import annotations

import io
import math
from collections import Counter
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from agglodem.errors import InputError
from agglodem.io.atomic import atomic_path

DPI = 150

#: Marker and colour of each regime (docs/model.md#regimes), in the order of the legend.
REGIME_STYLE = {
    "rebound": ("o", "#1f77b4"),
    "vibration": ("s", "#2ca02c"),
    "fragmentation": ("^", "#ff7f0e"),
    "pancaking": ("D", "#8c564b"),
    "shattering": ("X", "#d62728"),
}
UNKNOWN_STYLE = ("P", "#7f7f7f")

FIGURES = ("regime_map.png", "reproducibility.png", "restitution.png", "coordination.png", "fragment_speed.png",
           "fragment_vertical_velocity.png", "damage_ratio.png")


def _style(regime):
    return REGIME_STYLE.get(str(regime), UNKNOWN_STYLE)


def _save(fig, path):
    FigureCanvasAgg(fig)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=DPI)


def _empty(ax, text):
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, wrap=True, color="#555555")
    ax.set_xticks([])
    ax.set_yticks([])


def _regime_legend(ax, regimes, extra=(), **kwargs):
    handles = [Line2D([], [], ls="", marker=_style(r)[0], color=_style(r)[1], label=r, markersize=8)
               for r in REGIME_STYLE if r in set(regimes)] + list(extra)
    if handles:
        ax.legend(handles=handles, **kwargs)


def _g(value):
    return f"{value:g}"


# --- reading the folder -------------------------------------------------------------------------


class StudyData:
    """The table of a study folder, the study (None for a bare table) and its master curve.

    refresh: rewrite results.csv, results.parquet and master_curve.json from the point folders
    (`agglodem plot`); False reads the same into memory and writes nothing (`agglodem report`).
    A study folder that holds its table but no point folders (a published study, such as
    docs/regime-map-200us/) is read from its table, which is left as it is. `source` says which:
    "points" or "table".
    """

    def __init__(self, study_dir, refresh=True):
        from agglodem.sweeps.master_curve import fit_study, read_master_curve, study_master_curve
        from agglodem.sweeps.study import load_study, read_results, results_table, write_results

        self.folder = Path(study_dir)
        if not self.folder.is_dir():
            raise InputError(f"{self.folder} is not a folder")
        self.study = None
        self.source = "points"
        has_table = any((self.folder / name).is_file() for name in ("results.parquet", "results.csv"))
        if (self.folder / "study.toml").is_file():
            self.study = load_study(self.folder / "study.toml")
        if self.study is not None and self.study.kind == "collision":  # no wall: no master curve
            self.table = write_results(self.study, self.folder) if refresh else results_table(self.study, self.folder)
            self.master_curve = None
        elif self.study is not None and ((self.folder / "points").is_dir() or not has_table):
            if refresh:
                self.table = write_results(self.study, self.folder)
                self.master_curve = fit_study(self.folder, self.table, self.study)
            else:
                self.table = results_table(self.study, self.folder)
                self.master_curve = study_master_curve(self.table, self.study)
        else:
            self.source = "table"
            self.table = read_results(self.folder)
            self.master_curve = read_master_curve(self.folder)
            if self.master_curve is None:
                self.master_curve = (study_master_curve(self.table, self.study) if self.study is not None
                                     else self._fit_bare(write=refresh))
        # the paper's figures are of normal impacts: a study with an angle axis draws its angle 0
        # points here (the oblique ones: examples/oblique_map.py, docs/oblique.md)
        self.oblique = self.table.iloc[0:0]
        if "angle_deg" in self.table and len(self.table):
            normal = self.table["angle_deg"].fillna(0.0) == 0.0
            self.oblique = self.table[~normal]
            self.table = self.table[normal]

    def _fit_bare(self, write=True):
        from agglodem.io.atomic import atomic_write_json
        from agglodem.sweeps.master_curve import fit_master_curve, select_for_fit

        used, _ = select_for_fit(self.table)
        result = fit_master_curve(used["delta"], used["damage_ratio"]) | {"excluded_regimes": ["pancaking"]}
        if write:
            atomic_write_json(self.folder / "master_curve.json", result)
        return result

    def fragments(self, row):
        """The fragments.csv of a table row's point, or None."""
        import pandas as pd

        path = self.folder / str(row.get("point_dir", Path("points") / str(row["point"]))) / "fragments.csv"
        return pd.read_csv(path) if path.is_file() else None

    def points(self):
        """The study's points that these figures draw: its normal impacts (angle 0); [] without a study."""
        return [] if self.study is None else [p for p in self.study.points() if p.angle == 0.0]

    def unfinished(self):
        """(gamma, V) of the study's points with no row yet."""
        if self.study is None:
            return []
        done = set(self.table["point"]) if len(self.table) else set()
        return sorted({(p.surface_energy, p.velocity) for p in self.study.points()
                       if p.name not in done and p.angle == 0.0})

    def label(self):
        n = self.table["n_particles"].iloc[0] if len(self.table) and "n_particles" in self.table else None
        name = self.study.name if self.study is not None else self.folder.name
        return f"{name}" + (f" · N = {int(n)}" if n is not None else "")


def _cells(table):
    """{(gamma, V): rows} of a table."""
    if len(table) == 0:
        return {}
    return {(float(g), float(v)): rows for (g, v), rows in table.groupby(["surface_energy_j_m2", "velocity_m_s"])}


def plot_study(study_dir):
    """Draw the figures of a study folder into study_dir/figures/; returns the files written. A
    collision study gets its outcome map (`collision_outcome_figure`)."""
    data = StudyData(study_dir)
    out = data.folder / "figures"
    out.mkdir(exist_ok=True)
    written = []
    if data.study is not None and data.study.kind == "collision":
        path = out / "collision_outcomes.png"
        _save(collision_outcome_figure(data), path)
        return [path]
    for name, make in figure_makers().items():
        path = out / name
        _save(make(data), path)
        written.append(path)
    return written


#: Marker and colour of each collision outcome (docs/collisions.md).
COLLISION_STYLE = {"miss": ("o", "lightgrey"), "bounce": ("^", "tab:blue"), "stick": ("s", "tab:green"),
                   "fragment": ("D", "tab:orange"), "shatter": ("X", "tab:red")}


def collision_outcome_figure(data):
    """A collision study's outcomes: one panel per gamma, relative speed V against impact parameter b,
    one marker per finished point (orientations side by side), labelled with the fraction of the
    primaries not in the largest fragment."""
    table = data.table
    gammas = sorted({float(g) for g in table["surface_energy_j_m2"]}) if len(table) else []
    fig = Figure(figsize=(4.2 * max(1, len(gammas)), 3.8), layout="constrained")
    axes = fig.subplots(1, max(1, len(gammas)), squeeze=False)
    if not gammas:
        _empty(axes[0, 0], "no finished collision yet")
    for ax, g in zip(axes[0], gammas):
        rows = table[table["surface_energy_j_m2"] == g]
        seen = set()
        for _, row in rows.iterrows():
            marker, colour = COLLISION_STYLE.get(row["outcome"], ("?", "black"))
            offset = 0.06 * int(row["rotation"])
            label = row["outcome"] if row["outcome"] not in seen else None
            seen.add(row["outcome"])
            ax.scatter(row["velocity_m_s"] * (1 + offset), row["impact_parameter_m"] * 1e6, marker=marker,
                       color=colour, s=60, label=label, edgecolors="black", linewidths=0.5)
            lost = 1.0 - row["largest_fragment_size"] / (row["n_a"] + row["n_b"])
            ax.annotate(f"{lost:.2f}", (row["velocity_m_s"] * (1 + offset), row["impact_parameter_m"] * 1e6),
                        textcoords="offset points", xytext=(5, 5), fontsize=7)
        ax.set_xscale("log")
        ax.set_xlabel("relative speed V [m/s]")
        ax.set_ylabel("impact parameter b [µm]")
        ax.set_title(f"γ = {_g(g)} J/m²", fontsize=10)
        ax.legend(fontsize=7, loc="best")
    fig.suptitle(f"{data.label()}: collision outcomes (labels: fraction outside the largest fragment)",
                 fontsize=10)
    return fig


def figure_makers() -> dict:
    """{file name: function of a `StudyData` returning its `Figure`}, in the order of `FIGURES`."""
    return {
        "regime_map.png": regime_map_figure,
        "reproducibility.png": reproducibility_figure,
        "restitution.png": restitution_figure,
        "coordination.png": coordination_figure,
        "fragment_speed.png": fragment_speed_figure,
        "fragment_vertical_velocity.png": fragment_vertical_velocity_figure,
        "damage_ratio.png": damage_ratio_figure,
    }


def figure_png(fig) -> bytes:
    """A figure as PNG bytes (for a page that embeds it)."""
    FigureCanvasAgg(fig)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI)
    return buffer.getvalue()


# --- Fig. 1 -------------------------------------------------------------------------------------


def regime_map_figure(data):
    fig = Figure(figsize=(7.0, 5.0))
    ax = fig.add_subplot()
    cells = _cells(data.table)
    regimes, capped = [], False
    for (g, v), rows in cells.items():
        counts = Counter(rows["regime"])
        regime, n = counts.most_common(1)[0]
        regimes.append(regime)
        marker, colour = _style(regime)
        ax.scatter([g], [v], marker=marker, color=colour, s=80, zorder=3, edgecolors="black", linewidths=0.5)
        if n < len(rows):
            ax.annotate(f"{n}/{len(rows)}", (g, v), textcoords="offset points", xytext=(7, 6), fontsize=7)
        if "settled" in rows and not rows["settled"].fillna(True).astype(bool).all():
            capped = True  # reached the cap unsettled: its regime is that of its last state
            ax.scatter([g], [v], marker="o", facecolors="none", edgecolors="black", s=260, linewidths=1.0,
                       zorder=2)
    todo = data.unfinished()
    if todo:
        ax.scatter([g for g, _ in todo], [v for _, v in todo], marker="+", color="#bbbbbb", s=30, zorder=2,
                   label="not finished")
    if not cells and not todo:
        _empty(ax, "no finished points")
        return fig
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("surface energy γ [J/m²]")
    ax.set_ylabel("impact velocity V [m/s]")
    ax.set_title(f"Post-impact regimes (Fig. 1)\n{data.label()}", fontsize=10)
    ax.grid(True, which="major", alpha=0.3)
    extra = []
    if capped:
        extra.append(Line2D([], [], ls="", marker="o", markerfacecolor="none", markeredgecolor="black",
                            markersize=13, label="not settled: the cap\nended it (regime of\nits last state)"))
    if todo:
        extra.append(Line2D([], [], ls="", marker="+", color="#bbbbbb", markersize=8, label="not finished"))
    _regime_legend(ax, regimes, extra=extra, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8,
                   frameon=False)
    fig.subplots_adjust(right=0.75)
    return fig


#: The master curves of `sweeps.master_curve.FORMULAS` as typeset in a legend.
MASTER_CURVE_MATHTEXT = {"weibull": r"$D = 1 - \exp[-(\Delta/\Delta_0)^k]$", "power_law": r"$D = (\Delta/\Delta_0)^k$"}


# --- Fig. 2 -------------------------------------------------------------------------------------

#: The surface energy of the paper's Fig. 2 (largest fragment over orientations at V = 1, 3, 5 m/s).
FIG2_SURFACE_ENERGY_J_M2 = 0.02


def reproducibility_figure(data):
    cells = {k: rows for k, rows in _cells(data.table).items() if len(rows) > 1}
    if not cells:
        fig = Figure(figsize=(6.0, 3.5))
        _empty(fig.add_subplot(), "no point was run with more than one rotation\n"
                                  "(add [[repeats]] with rotations > 1 to the study)")
        return fig
    # the paper's Fig. 2 is gamma = 0.02 J/m^2; else the repeated gamma with the most broken runs
    gamma = _pick({g for g, _ in cells}, FIG2_SURFACE_ENERGY_J_M2, lambda g: sum(
        int((rows["broken_off_fraction"] > 0).sum()) for (gg, _), rows in cells.items() if gg == g))
    cells = {k: rows for k, rows in cells.items() if k[0] == gamma}
    gammas = [gamma]
    velocities = sorted({v for _, v in cells})
    fig = Figure(figsize=(max(6.0, 3.0 * len(velocities) + 1.0), 2.8 * len(gammas) + 1.4))
    axes = fig.subplots(len(gammas), len(velocities), squeeze=False)
    for i, g in enumerate(gammas):
        for j, v in enumerate(velocities):
            ax = axes[i][j]
            rows = cells.get((g, v))
            if rows is None:
                ax.set_axis_off()
                continue
            rows = rows.sort_values("rotation")
            x = np.arange(len(rows))
            colours = [_style(r)[1] for r in rows["regime"]]
            ax.bar(x, rows["largest_fragment_size"], color=colours, edgecolor="black", linewidth=0.5)
            for xi, (size, nf) in enumerate(zip(rows["largest_fragment_size"], rows["n_fragments"])):
                ax.annotate(f"N={int(nf)}", (xi, size), textcoords="offset points", xytext=(0, 2), ha="center",
                            fontsize=7)
            ax.set_xticks(x, [f"r{int(r)}" for r in rows["rotation"]])
            ax.set_ylim(0, max(float(rows["largest_fragment_size"].max()) * 1.18, 1.0))
            ax.set_title(f"γ = {_g(g)} J/m², V = {_g(v)} m/s", fontsize=9)
            if j == 0:
                ax.set_ylabel("largest fragment [primaries]")
    fig.suptitle(f"Largest fragment over impact orientations (Fig. 2)\n{data.label()}", fontsize=10)
    shown = set().union(*(set(rows["regime"]) for rows in cells.values()))
    handles = [Line2D([], [], ls="", marker="s", color=_style(r)[1], label=r) for r in REGIME_STYLE if r in shown]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return fig


# --- Fig. 5 -------------------------------------------------------------------------------------


def restitution_figure(data):
    fig = Figure(figsize=(6.0, 4.2))
    ax = fig.add_subplot()
    t = data.table
    rebound = t[(t["regime"] == "rebound")] if len(t) else t
    if "coefficient_of_restitution" in t:
        rebound = rebound[np.isfinite(rebound["coefficient_of_restitution"].astype(float))]
    if len(rebound) == 0:
        _empty(ax, "no point in the rebound regime")
        return fig
    for g, rows in rebound.groupby("surface_energy_j_m2"):
        stats = rows.groupby("velocity_m_s")["coefficient_of_restitution"].agg(["mean", "std", "count"])
        v = stats.index.to_numpy(dtype=float)
        err = np.nan_to_num(stats["std"].to_numpy(dtype=float))
        line = ax.errorbar(v, stats["mean"], yerr=err, marker="o", ls="", capsize=3, label=f"γ = {_g(g)} J/m²")
        if len(v) >= 2:
            slope, intercept = np.polyfit(v, stats["mean"].to_numpy(dtype=float), 1)
            vv = np.linspace(v.min(), v.max(), 50)
            ax.plot(vv, slope * vv + intercept, ls="--", color=line[0].get_color(), lw=1,
                    label=f"fit: {intercept:.3f} {'-' if slope < 0 else '+'} {abs(slope):.3g} V")
    ax.set_xlabel("impact velocity V [m/s]")
    ax.set_ylabel("coefficient of restitution")
    ax.set_title(f"Rebound: coefficient of restitution (Fig. 5)\n{data.label()}", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


# --- Fig. 7 -------------------------------------------------------------------------------------


def _pick(values, preferred, score):
    """`preferred` if among `values`, else the value of highest score (ties: the smallest value)."""
    values = sorted(values)
    for v in values:
        if math.isclose(v, preferred, rel_tol=1e-9):
            return v
    return max(values, key=lambda v: (score(v), -v)) if values else None


def coordination_figure(data):
    fig = Figure(figsize=(7.0, 4.2))
    ax = fig.add_subplot()
    t = data.table
    if len(t) == 0:
        _empty(ax, "no finished points")
        return fig
    v0 = _pick(set(t["velocity_m_s"]), 0.2, lambda v: t[t["velocity_m_s"] == v]["regime"].nunique())
    rows = t[t["velocity_m_s"] == v0]
    stats = rows.groupby("surface_energy_j_m2").agg(
        before=("coordination_number_initial", "mean"), after=("coordination_number_final", "mean"),
        regime=("regime", lambda r: Counter(r).most_common(1)[0][0]))
    x = np.arange(len(stats))
    w = 0.38
    ax.bar(x - w / 2, stats["before"], w, color="#cccccc", edgecolor="black", linewidth=0.5, label="before impact")
    ax.bar(x + w / 2, stats["after"], w, color=[_style(r)[1] for r in stats["regime"]], edgecolor="black",
           linewidth=0.5, label="after impact")
    ax.set_xticks(x, [f"{_g(g)}\n{r}" for g, r in zip(stats.index, stats["regime"])], fontsize=7)
    ax.set_xlabel("surface energy γ [J/m²] and regime")
    ax.set_ylabel("mean coordination number")
    ax.set_title(f"Coordination number by regime, V = {_g(v0)} m/s (Fig. 7)\n{data.label()}", fontsize=10)
    handles = [Line2D([], [], ls="", marker="s", color="#cccccc", markeredgecolor="black", label="before impact")]
    handles += [Line2D([], [], ls="", marker="s", color=_style(r)[1], label=f"after: {r}")
                for r in REGIME_STYLE if r in set(stats["regime"])]
    ax.legend(handles=handles, fontsize=7, loc="upper left")
    ax.set_ylim(0, float(max(stats["before"].max(), stats["after"].max())) * 1.35 + 1e-9)
    fig.tight_layout()
    return fig


# --- Figs 10, 11 --------------------------------------------------------------------------------


def _broken(t):
    return t[(t["broken_off_fraction"] > 0) & (t["rotation"] == 0)] if len(t) else t


def _fragment_figure(data, fixed_column, preferred, series_column, value_column, ylabel, title, fixed_unit,
                     series_unit):
    """One panel per series (shared axes): the series' clouds of fragments lie over each other
    when drawn on one axes (shattered runs put thousands of primaries at the same fraction)."""
    broken = _broken(data.table)
    if len(broken) == 0:
        fig = Figure(figsize=(6.4, 4.4))
        _empty(fig.add_subplot(), "no point broke (no fragments to show)")
        return fig

    def score(x):  # most points in the fragmentation regime, then most broken points
        rows = broken[broken[fixed_column] == x]
        return int((rows["regime"] == "fragmentation").sum()), len(rows)

    fixed = _pick(set(broken[fixed_column]), preferred, score)
    rows = broken[broken[fixed_column] == fixed].sort_values(series_column)
    series = [(row, frags) for _, row in rows.iterrows()
              if (frags := data.fragments(row)) is not None and len(frags) > 0]
    if not series:
        fig = Figure(figsize=(6.4, 4.4))
        _empty(fig.add_subplot(), "no fragments.csv in the point folders")
        return fig
    ncols = min(4, len(series))
    nrows = math.ceil(len(series) / ncols)
    # never narrower than the two title lines (one panel of 3.8 in clipped them)
    fig = Figure(figsize=(max(3.2 * ncols + 0.6, 6.4), 2.6 * nrows + 1.2), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, sharex=True, sharey=True)
    for k, ax in enumerate(axes.flat):
        if k >= len(series):
            ax.set_axis_off()
            continue
        row, frags = series[k]
        ax.scatter(frags["fragment_fraction"], frags[value_column], s=10, alpha=0.6, color=f"C{k % 10}")
        ax.set_xscale("log")
        ax.axhline(0.0, color="black", lw=0.5)
        ax.grid(True, alpha=0.3)
        ax.set_title(f"{series_unit[0]} = {_g(row[series_column])} {series_unit[1]} ({row['regime']}, "
                     f"{len(frags)} fragments)", fontsize=8)
        if k % ncols == 0:
            ax.set_ylabel(ylabel)
        if k // ncols == nrows - 1 or k + ncols >= len(series):
            ax.set_xlabel("fragment fraction $n_f / N$")
    fig.suptitle(f"{title}\n{fixed_unit[0]} = {_g(fixed)} {fixed_unit[1]}, end of run · {data.label()}", fontsize=10)
    return fig


def fragment_speed_figure(data):
    return _fragment_figure(data, "surface_energy_j_m2", 0.02, "velocity_m_s", "speed_over_v", "$|v_f| / V$",
                            "Fragment speed (Fig. 10)", ("γ", "J/m²"), ("V", "m/s"))


def fragment_vertical_velocity_figure(data):
    return _fragment_figure(data, "velocity_m_s", 1.0, "surface_energy_j_m2", "vz_over_v", "$v_{z,f} / V$",
                            "Fragment vertical velocity (Fig. 11)", ("V", "m/s"), ("γ", "J/m²"))


# --- Fig. 13 ------------------------------------------------------------------------------------


def damage_ratio_figure(data):
    from agglodem.sweeps.master_curve import damage_model

    fig = Figure(figsize=(6.6, 4.6))
    ax = fig.add_subplot()
    t = data.table
    if len(t) == 0:
        _empty(ax, "no finished points")
        return fig
    t = t[np.isfinite(t["delta"].astype(float))]
    mc = data.master_curve or {}
    excluded = set(mc.get("excluded_regimes", ()))
    positive = t[t["damage_ratio"] > 0]["damage_ratio"]
    floor = 10 ** math.floor(math.log10(positive.min())) / 3 if len(positive) else 1e-3
    for regime, rows in t.groupby("regime"):
        marker, colour = _style(regime)
        hollow = regime in excluded
        for zero, part in ((False, rows[rows["damage_ratio"] > 0]), (True, rows[rows["damage_ratio"] <= 0])):
            if len(part) == 0:
                continue
            y = np.full(len(part), floor) if zero else part["damage_ratio"]
            ax.scatter(part["delta"], y, marker="v" if zero else marker, s=40, zorder=3,
                       facecolors="none" if hollow else colour, edgecolors=colour, linewidths=1.2)
    if mc.get("fitted"):
        lo, hi = float(t["delta"].min()), float(t["delta"].max())
        d = np.logspace(math.log10(lo) - 0.3, math.log10(hi) + 0.3, 200)
        ax.plot(d, damage_model(d, mc["delta0"], mc["exponent_k"], mc["model"]), color="black", lw=1.2,
                label=f"{MASTER_CURVE_MATHTEXT.get(mc['model'], mc['formula'])}\n"
                      f"$\\Delta_0$ = {mc['delta0']:.3g}, $k$ = {mc['exponent_k']:.3g}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_ylim(floor / 1.5, 1.5)
    ax.set_xlabel(r"$\Delta = \rho R^{5/3} E^{2/3} V^2 / \gamma^{5/3}$")
    ax.set_ylabel("damage ratio (broken / bonds at impact)")
    ax.set_title(f"Damage ratio against Δ (Fig. 13)\n{data.label()}", fontsize=10)
    handles = [Line2D([], [], ls="", marker=_style(r)[0], color=_style(r)[1],
                      markerfacecolor="none" if r in excluded else _style(r)[1],
                      label=r + (" (not fitted)" if r in excluded else "")) for r in REGIME_STYLE
               if r in set(t["regime"])]
    if (t["damage_ratio"] <= 0).any():
        handles.append(Line2D([], [], ls="", marker="v", color="#555555", markerfacecolor="none",
                              label="D = 0 (on the lower edge)"))
    handles += ax.get_legend_handles_labels()[0]
    ax.legend(handles=handles, fontsize=7, loc="lower right")
    ax.grid(True, which="major", alpha=0.3)
    fig.tight_layout()
    return fig


__all__ = ["plot_study", "figure_makers", "figure_png", "FIGURES", "REGIME_STYLE", "StudyData"]
