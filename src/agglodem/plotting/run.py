"""Figures of one impact run folder (docs/model.md#measurements; paper Figs 3, 4, 6, 8, 9, 12).

`plot_run(run_dir, times=None)` reads summary.json, timeseries.h5 and snapshots/snapshot_NNNN.h5
(whichever exist) and writes into run_dir/figures/, each file under a temporary name that is
then renamed (`agglodem.io.atomic.atomic_path`):

  timeseries.png          largest fragment size (with the number of fragments), normalised
                          vertical velocity, primary-particle and broken-off percentage, and
                          coordination number (all particles and largest fragment) against
                          time after the first wall contact [us]: Figs 6, 8b-e, 12b-e.
  fragments.png           the final fragments (the last snapshot) as discs of true radius, side
                          view x-z and top view x-y: the largest fragment blue, primary
                          particles grey, other fragments in other colours: Figs 8a, 12a.
  force_network_NNNN.png  the force network of snapshot NNNN: Figs 3, 4, 9.

Force-network conventions (docs/model.md#measurements: "a centre slice two primary diameters thick"):
- The slice holds the particles whose centres satisfy |y - y_c| <= 2 R, R the mean primary
  radius: a slab two primary diameters thick in total
  (`agglodem.analysis.measures.force_network_slice` with its default thickness 4 R). A bond is
  drawn when both its particles are in the slab. y_c is the centre of volume of the active
  particles of the first snapshot (the instant of contact), so every snapshot cuts the same
  plane of the domain. Particles that left the domain are not drawn.
- Left panel: each particle coloured by its total contact-force magnitude |F| [N], log scale,
  one scale for all snapshots of the run (top: the largest in-slice |F| of any snapshot;
  bottom: the smallest nonzero one, at most four decades below the top). Particles with no
  contact force are light grey. Particles are drawn in order of increasing |F|, so force
  chains lie on top.
- Middle and right panels: tensile (P < 0) and compressive (P > 0) bond normal forces as lines
  between the centres; colour darkness and line width grow linearly with |P| [nN], on a scale
  per kind shared by all snapshots (the largest in-slice |P| of any snapshot). The slice's
  particles are shown pale for orientation; white means no bond.
- Title: time after first contact and the mean coordination number 2 B / N over all N particles
  (B bonds), the same quantity as the time series' `coordination_number`.

The time of first contact is the `contact_time_s` attribute of timeseries.h5 (the instant the
snapshot times refer to); without it, it comes from a snapshot (time_s - time_after_contact_s)
or from summary.json `first_contact_time_s`.

A folder without summary.json holds a run that did not finish (it failed, or was stopped):
its figures are drawn from what it wrote, titled "unfinished", with an `UnfinishedRunWarning`.

Figures are drawn on matplotlib's Agg canvas through `matplotlib.figure.Figure` (no pyplot, no
display, no global state).
"""

from __future__ import annotations

import json
import math
import re
import warnings
from pathlib import Path
from typing import NamedTuple

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.collections import EllipseCollection, LineCollection
from matplotlib.colors import ListedColormap, LogNorm, Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from agglodem.analysis.measures import force_network_slice
from agglodem.errors import InputError
from agglodem.io.atomic import atomic_path
from agglodem.io.hdf5_state import read_state
from agglodem.io.timeseries import read_timeseries

class UnfinishedRunWarning(UserWarning):
    """The run folder holds no summary.json: the run failed or was stopped; its figures show it so far."""


#: Resolution of every figure [dots per inch].
DPI = 150

#: Colour of the largest fragment, of primary particles and the palette of the other fragments.
LARGEST_COLOUR = "#1f77b4"
PRIMARY_COLOUR = "#a0a0a0"
FRAGMENT_PALETTE = ("#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
                    "#bcbd22", "#17becf", "#ffbb78", "#98df8a", "#ff9896", "#c5b0d5")

#: Colour maps of the force network (particle |F|; tensile and compressive |P|).
FORCE_CMAP = "viridis"
NO_FORCE_COLOUR = "#dddddd"
TENSILE_CMAP = "Blues"
COMPRESSIVE_CMAP = "Reds"

#: Lowest |F| of the log colour scale, relative to its top.
FORCE_DECADES = 4.0

_SNAPSHOT_NAME = re.compile(r"^snapshot_(\d+)\.h5$")
M_TO_UM = 1e6
N_TO_NN = 1e9


class Snapshot(NamedTuple):
    """One snapshot file read back (SI units)."""

    index: int
    """NNNN of snapshot_NNNN.h5."""
    time_after_contact: float
    """Time after the first wall contact [s]."""
    arrays: dict
    """positions, radii, velocities, contact_force, fragment_id, bond_i, bond_j,
    bond_normal_force, active."""


class ForceScales(NamedTuple):
    """Colour scales shared by the force networks of one run."""

    particle_force: tuple
    """(vmin, vmax) of the log scale of |F| [N]."""
    tensile: float
    """Top of the tensile |P| scale [N]."""
    compressive: float
    """Top of the compressive P scale [N]."""


# --- pure helpers ----------------------------------------------------------------------------


#: Smallest largest fragment whose coordination the run figure draws (panel d).
MIN_BODY_PRIMARIES = 10

def select_snapshots(snapshot_times, times=None):
    """Positions in `snapshot_times` of the snapshots nearest to each of `times`.

    snapshot_times: time after contact [s] of each snapshot; times: requested times after
    contact [s] (None: all snapshots). Returns sorted unique int positions (a time midway
    between two snapshots takes the earlier one).
    """
    snapshot_times = np.asarray(snapshot_times, dtype=np.float64)
    if times is None:
        return list(range(snapshot_times.size))
    times = np.atleast_1d(np.asarray(times, dtype=np.float64))
    if snapshot_times.size == 0 or times.size == 0:
        return []
    if not np.all(np.isfinite(times)):
        raise InputError(f"snapshot times must be finite seconds after contact, got {times.tolist()}")
    nearest = np.argmin(np.abs(snapshot_times[None, :] - times[:, None]), axis=1)
    return sorted(set(int(k) for k in nearest))


def slice_centre(positions, radii, active=None):
    """Centre of volume (3,) [m] of the (active) particles: the y_c of the force-network slice.

    positions [m] (N, 3); radii [m] (N,); active: (N,) bool or None (all). Volume-weighted,
    i.e. the centre of mass for one density.
    """
    positions = np.asarray(positions, dtype=np.float64)
    weights = np.asarray(radii, dtype=np.float64) ** 3
    if active is not None:
        weights = np.where(np.asarray(active, dtype=bool), weights, 0.0)
    if weights.sum() <= 0:
        raise InputError("no active particle to place the force-network slice on")
    return weights @ positions / weights.sum()


def network_slice(snapshot_arrays, centre):
    """`force_network_slice` of one snapshot, leaving out particles that left the domain."""
    a = snapshot_arrays
    positions = np.array(a["positions"], dtype=np.float64)
    active = np.asarray(a.get("active", np.ones(positions.shape[0], dtype=bool)), dtype=bool)
    positions[~active, 1] = np.nan  # never within the slab
    return force_network_slice(positions, a["radii"], a["bond_i"], a["bond_j"], a["bond_normal_force"],
                               a["contact_force"], centre)


def mean_coordination(snapshot_arrays):
    """Mean coordination number 2 B / N over all particles (docs/model.md#measurements)."""
    n = np.asarray(snapshot_arrays["radii"]).size
    return 2.0 * np.asarray(snapshot_arrays["bond_i"]).size / n if n else math.nan


# --- run folder ------------------------------------------------------------------------------


class RunFiles(NamedTuple):
    """What a run folder holds (None or empty where a file is missing)."""

    folder: Path
    summary: dict
    timeseries: object
    snapshots: list
    """[(index, path)] sorted by index."""


def is_run_folder(path):
    """True when `path` holds summary.json, timeseries.h5 or snapshots/snapshot_NNNN.h5."""
    path = Path(path)
    return path.is_dir() and ((path / "summary.json").is_file() or (path / "timeseries.h5").is_file()
                              or bool(_snapshot_paths(path)))


def read_run(run_dir):
    """Read the summary and time series of a run folder and list its snapshots."""
    folder = Path(run_dir)
    if not folder.is_dir():
        what = "is not a folder" if folder.exists() else "does not exist"
        raise InputError(f"{folder} {what}; give a run folder written by `agglodem impact --output`")
    if not is_run_folder(folder):
        raise InputError(f"{folder} is not a run folder: it has no summary.json, timeseries.h5 or "
                         "snapshots/snapshot_NNNN.h5; give a folder written by `agglodem impact --output`")
    summary = {}
    if (folder / "summary.json").is_file():
        try:
            summary = json.loads((folder / "summary.json").read_text())
        except json.JSONDecodeError as exc:
            raise InputError(f"{folder / 'summary.json'} is not valid JSON ({exc})") from exc
    timeseries = read_timeseries(folder / "timeseries.h5") if (folder / "timeseries.h5").is_file() else None
    return RunFiles(folder, summary, timeseries, _snapshot_paths(folder))


def _snapshot_paths(folder):
    snap = Path(folder) / "snapshots"
    if not snap.is_dir():
        return []
    found = [(int(m.group(1)), p) for p in snap.iterdir() if (m := _SNAPSHOT_NAME.match(p.name))]
    return sorted(found)


def _read_snapshot(index, path):
    arrays, attrs, _ = read_state(path, "snapshot")
    return Snapshot(index, float(attrs.get("time_after_contact_s", math.nan)), arrays), attrs


def _contact_time(run, first_snapshot_attrs):
    """Time of first wall contact [s] after release, or None when unknown."""
    candidates = []
    if run.timeseries is not None:
        candidates.append(run.timeseries.attrs.get("contact_time_s"))
    if first_snapshot_attrs:
        t, dt = first_snapshot_attrs.get("time_s"), first_snapshot_attrs.get("time_after_contact_s")
        if t is not None and dt is not None:
            candidates.append(t - dt)
    candidates.append(run.summary.get("first_contact_time_s"))
    for value in candidates:
        if value is not None and math.isfinite(float(value)):
            return float(value)
    return None


# --- entry point -----------------------------------------------------------------------------


def plot_run(run_dir, times=None, *, log_time=False):
    """Draw the figures of an impact run folder into run_dir/figures/; return the files written.

    run_dir: a folder written by `agglodem.setups.impact.impact(..., output=run_dir)`.
    times: times after first contact [s]; the force network is drawn for the snapshot nearest
    to each (None: every snapshot). timeseries.png and fragments.png are always drawn when their
    data exist. log_time: logarithmic time axis in timeseries.png (samples at t <= 0 dropped).
    See the module docstring for what each figure shows.
    """
    run = read_run(run_dir)
    if not run.summary:
        warnings.warn(unfinished_note(run.folder), UnfinishedRunWarning, stacklevel=2)
    out = run.folder / "figures"
    out.mkdir(exist_ok=True)
    snapshots, first_attrs = [], None
    for index, path in run.snapshots:
        snapshot, attrs = _read_snapshot(index, path)
        snapshots.append(snapshot)
        first_attrs = first_attrs or attrs
    label = _run_label(run)
    written = []
    if run.timeseries is not None:
        path = out / "timeseries.png"
        _save(timeseries_figure(run.timeseries, _contact_time(run, first_attrs), label, log_time=log_time), path)
        written.append(path)
    if snapshots:
        final = max(snapshots, key=lambda s: (s.time_after_contact, s.index))
        path = out / "fragments.png"
        _save(fragments_figure(final, label), path)
        written.append(path)
        first = snapshots[0].arrays
        centre = slice_centre(first["positions"], first["radii"], first.get("active"))
        slices = [network_slice(s.arrays, centre) for s in snapshots]
        scales = force_scales(snapshots, slices)
        for k in select_snapshots([s.time_after_contact for s in snapshots], times):
            path = out / f"force_network_{snapshots[k].index:04d}.png"
            _save(force_network_figure(snapshots[k], slices[k], centre, scales, label), path)
            written.append(path)
    return written


def unfinished_note(folder) -> str:
    """What a run folder without summary.json holds, for the warning of `plot_run`."""
    folder = Path(folder)
    if (folder / "checkpoint.h5").exists():
        state = "it was stopped (interrupted or killed) at its last checkpoint: `agglodem impact ... --resume` continues it"
    else:
        state = "it failed or was stopped before its first checkpoint"
    return f"{folder} holds no summary.json: the run did not finish ({state}); the figures show it up to where it stopped"


def _save(fig, path, tight=False):
    """Render `fig` to PNG at `path` atomically; `tight`: the image cropped or grown to what is drawn."""
    FigureCanvasAgg(fig)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=DPI, **({"bbox_inches": "tight", "pad_inches": 0.1} if tight else {}))


# --- labels ----------------------------------------------------------------------------------


def _sci(value, unit=""):
    """A number for a title: 0.02, 1, 5 or 1×10⁻⁵ (mathtext), with its unit."""
    if value is None:
        return "?"
    value = float(value)
    if value != 0 and not 1e-3 <= abs(value) < 1e4:
        exponent = math.floor(math.log10(abs(value)))
        mantissa = value / 10**exponent
        text = (f"{mantissa:.3g}\\times" if not math.isclose(mantissa, 1.0) else "") + f"10^{{{exponent}}}"
        text = f"${text}$"
    else:
        text = f"{value:.3g}"
    return f"{text} {unit}".strip()


def _run_label(run):
    """'fragmentation · V = 1 m/s · γ = 0.02 J/m² · N = 300' from whatever the folder says."""
    s = run.summary
    attrs = run.timeseries.attrs if run.timeseries is not None else {}
    velocity = s.get("velocity_m_s", attrs.get("velocity_m_s"))
    gamma = s.get("surface_energy_j_m2", attrs.get("surface_energy_j_m2"))
    parts = []
    if s.get("regime"):
        parts.append(str(s["regime"]))
    elif not s:
        parts.append("unfinished")
    if velocity is not None:
        parts.append(f"V = {_sci(velocity, 'm/s')}")
    if gamma is not None:
        parts.append(f"γ = {_sci(gamma, 'J/m²')}")
    if s.get("n_particles") is not None:
        parts.append(f"N = {s['n_particles']}")
    return " · ".join(parts) or run.folder.name


def _count(n, noun):
    """'1 bond', '3 bonds'."""
    return f"{n} {noun}{'s' * (n != 1)}"


def _format_us(seconds):
    """Time [s] as a short string in µs: 0.25 µs, 16 µs, 2345 µs."""
    us = seconds * 1e6
    if not math.isfinite(us):
        return "?"
    if abs(us) >= 100:
        return f"{us:.0f} µs"
    if abs(us) < 5e-3:
        return "0 µs"
    return f"{us:.3g} µs"


# --- timeseries.png --------------------------------------------------------------------------


def timeseries_figure(timeseries, contact_time, label, *, log_time=False):
    """Figs 6, 8b-e, 12b-e: the time series of a run against time after first contact [µs]."""
    c = timeseries.columns
    time = np.asarray(c["time_s"], dtype=np.float64)
    if contact_time is None:
        t, xlabel = time * 1e6, "time after release [µs]"
    else:
        t, xlabel = (time - contact_time) * 1e6, "time after first wall contact [µs]"
    keep = t > 0 if log_time else np.ones(t.size, dtype=bool)
    t = t[keep]

    def col(name, scale=1.0):
        return np.asarray(c[name], dtype=np.float64)[keep] * scale if name in c else None

    fig = Figure(figsize=(11, 7.5), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    (ax_a, ax_b), (ax_c, ax_d) = axes
    n_particles = col("n_active")
    n_total = None if n_particles is None or n_particles.size == 0 else float(np.asarray(c["n_active"])[0])

    largest = col("largest_fragment_size")
    if largest is not None:
        ax_a.plot(t, largest, color="C0", lw=1.6, label="largest fragment size")
    ax_a.set_ylabel("largest fragment size [particles]", color="C0")
    ax_a.tick_params(axis="y", colors="C0")
    if n_total:
        ax_a.set_ylim(0, 1.05 * n_total)
    n_fragments = col("n_fragments")
    if n_fragments is not None:
        twin = ax_a.twinx()
        twin.plot(t, n_fragments, color="C1", lw=1.2, ls="--", label="number of fragments")
        twin.set_ylabel("number of fragments", color="C1")
        twin.tick_params(axis="y", colors="C1")
        twin.yaxis.set_major_locator(MaxNLocator(integer=True))
        twin.set_ylim(0, max(1.05 * float(np.max(n_fragments, initial=1)), 2))
    ax_a.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax_a.set_title("(a) largest fragment and number of fragments")

    velocity = col("normalised_vertical_velocity")
    if velocity is not None:
        ax_b.plot(t, velocity, color="k", lw=1.4)
    ax_b.axhline(0.0, color="0.6", lw=0.8, ls=":")
    ax_b.set_ylabel("normalised vertical velocity $\\bar v_z / V$ [-]")
    ax_b.set_title("(b) mean vertical velocity of all particles")

    primary = col("primary_fraction", 100.0)
    broken = col("broken_off_fraction", 100.0)
    if primary is not None:
        ax_c.plot(t, primary, color="C2", lw=1.6, label="primary particles ($N_{size 1}/N$)")
    if broken is not None:
        ax_c.plot(t, broken, color="C3", lw=1.2, ls="--", label="broken off ($1 - N_{largest}/N$)")
    ax_c.set_ylim(-2, 102)
    ax_c.set_ylabel("percentage of particles [%]")
    ax_c.legend(loc="best", fontsize=9, frameon=False)
    ax_c.set_title("(c) primary-particle and broken-off percentage")

    coordination = col("coordination_number")
    coordination_largest = col("coordination_number_largest")
    if coordination is not None:
        ax_d.plot(t, coordination, color="C4", lw=1.6, label="all particles")
    if coordination_largest is not None:
        legend = "largest fragment"  # not `label`: that is the figure's title
        if largest is not None:
            # a shattered run's largest fragment is a primary or a dimer, one and then the other:
            # its coordination (0 or 1) says nothing of a body; drawn only while it is one
            coordination_largest = np.where(largest >= MIN_BODY_PRIMARIES, coordination_largest, np.nan)
            legend += f" (while of {MIN_BODY_PRIMARIES} primaries or more)"
        ax_d.plot(t, coordination_largest, color="C5", lw=1.2, ls="--", label=legend)
    ax_d.set_ylabel("mean coordination number [-]")
    ax_d.legend(loc="best", fontsize=9, frameon=False)
    ax_d.set_title("(d) mean coordination number")

    for ax in axes.flat:
        ax.grid(True, color="0.9", lw=0.6)
        if log_time:
            ax.set_xscale("log")
        elif contact_time is not None and t.size and t.min() < 0:
            ax.axvline(0.0, color="0.5", lw=0.8, ls=":")
    for ax in axes[1]:
        ax.set_xlabel(xlabel + (" (log scale)" if log_time else ""))
    if t.size == 0:
        ax_a.text(0.5, 0.5, "no samples", transform=ax_a.transAxes, ha="center", va="center")
    fig.suptitle(label)
    return fig


# --- fragments.png ---------------------------------------------------------------------------


def fragment_colours(fragment_id):
    """(N, 4) RGBA colour of each particle: largest fragment blue, primaries grey, others cycled."""
    from matplotlib.colors import to_rgba_array

    fragment_id = np.asarray(fragment_id, dtype=np.int64)
    sizes = np.bincount(fragment_id)
    palette = to_rgba_array((LARGEST_COLOUR, PRIMARY_COLOUR) + FRAGMENT_PALETTE)
    slot = np.empty(sizes.size, dtype=np.int64)
    multi = np.flatnonzero(sizes > 1)  # labels sorted by decreasing size: 0 first
    slot[sizes <= 1] = 1
    slot[multi] = 2 + (np.arange(multi.size) - 1) % len(FRAGMENT_PALETTE)
    if multi.size and multi[0] == 0:
        slot[0] = 0
    return palette[slot[fragment_id]]


def _discs(ax, x, y, r, colours=None, *, array=None, cmap=None, norm=None, edge=None, lw=0.25, zorder=2):
    """Circles of radius r at (x, y), in data units (axes must have equal aspect)."""
    kw = dict(widths=2 * r, heights=2 * r, angles=np.zeros_like(r), units="xy",
              offsets=np.column_stack([x, y]), offset_transform=ax.transData, zorder=zorder)
    discs = EllipseCollection(**kw)
    if array is not None:
        discs.set_array(array)
        discs.set_cmap(cmap)
        discs.set_norm(norm)
    else:
        discs.set_facecolor(colours)
    discs.set_edgecolor(edge if edge is not None else ("face" if array is None else "none"))
    discs.set_linewidth(lw)
    ax.add_collection(discs)
    return discs


def _frame(ax, x, y, r, *, wall=False, margin=0.05):
    """Limits around discs (x, y, r), equal aspect; a hatched wall below z = 0 when near it."""
    if x.size == 0:
        x, y, r = np.zeros(1), np.zeros(1), np.ones(1)
    lo_x, hi_x = float(np.min(x - r)), float(np.max(x + r))
    lo_y, hi_y = float(np.min(y - r)), float(np.max(y + r))
    pad = margin * max(hi_x - lo_x, hi_y - lo_y, 2 * float(np.max(r)))
    lo_x, hi_x, lo_y, hi_y = lo_x - pad, hi_x + pad, lo_y - pad, hi_y + pad
    if wall:
        if lo_y < 3 * float(np.max(r)):
            lo_y = min(lo_y, -0.6 * float(np.max(r)))
        ax.axhspan(-1e9, 0.0, facecolor="0.85", edgecolor="0.6", hatch="///", lw=0.0, zorder=0)
        ax.axhline(0.0, color="0.3", lw=1.0, zorder=1)
    ax.set_xlim(lo_x, hi_x)
    ax.set_ylim(lo_y, hi_y)
    ax.set_aspect("equal", adjustable="box")


def fragments_figure(snapshot, label):
    """Figs 8a, 12a: the final fragments, side view x-z and top view x-y, discs of true radius."""
    a = snapshot.arrays
    active = np.asarray(a.get("active", np.ones(len(a["radii"]), dtype=bool)), dtype=bool)
    fragment_id = np.asarray(a["fragment_id"], dtype=np.int64)
    colours = fragment_colours(fragment_id)
    pos = np.asarray(a["positions"], dtype=np.float64)[active] * M_TO_UM
    r = np.asarray(a["radii"], dtype=np.float64)[active] * M_TO_UM
    colours = colours[active]
    sizes = np.bincount(fragment_id)
    n_primary = int(np.count_nonzero(sizes == 1))
    n_other = int(np.count_nonzero(sizes > 1)) - (1 if sizes[0] > 1 else 0)

    fig = Figure(figsize=(12, 6), layout="constrained")
    side, top = fig.subplots(1, 2)
    for ax, (h, v, depth), title, ylabel in (
        (side, (0, 2, 1), "side view (x–z, seen along +y)", "z (height above the wall) [µm]"),
        (top, (0, 1, 2), "top view (x–y, seen from above)", "y [µm]"),
    ):
        # far particles first and paler; near ones drawn over them
        far = pos[:, depth] if depth == 1 else -pos[:, depth]
        order = np.argsort(-far)
        face, edge = _shaded(colours, far)
        _discs(ax, pos[order, h], pos[order, v], r[order], face[order], edge=edge[order], lw=0.5)
        _frame(ax, pos[:, h], pos[:, v], r, wall=ax is side)
        ax.set_xlabel("x [µm]")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(True, color="0.92", lw=0.5, zorder=-1)

    handles = []
    if sizes[0] > 1:
        handles.append(_legend_disc(LARGEST_COLOUR, f"largest fragment ({sizes[0]} particles)"))
    if n_other:
        sizes_other = sizes[(sizes > 1) & (np.arange(sizes.size) > 0)]
        span = (f"{sizes_other.min()} particles" if sizes_other.min() == sizes_other.max()
                else f"{sizes_other.min()}–{sizes_other.max()} particles")
        cycle = ", colours repeat" if n_other > len(FRAGMENT_PALETTE) else ""
        handles.append(_legend_disc(FRAGMENT_PALETTE[0], f"{n_other} other fragment{'s' * (n_other > 1)} "
                                    f"({span}{cycle})"))
    if n_primary:
        handles.append(_legend_disc(PRIMARY_COLOUR, f"{n_primary} primary particle{'s' * (n_primary > 1)}"))
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), frameon=False)
    left = int(np.count_nonzero(~active))
    extra = f" · {_count(left, 'particle')} left the domain (not shown)" if left else ""
    fig.suptitle(f"{label}\nfinal fragments at {_format_us(snapshot.time_after_contact)} after first contact: "
                 f"{sizes.size} fragment{'s' * (sizes.size > 1)}{extra}")
    return fig


def _shaded(colours, depth, paling=0.45):
    """Face and edge RGBA of discs: paler with depth (0 near .. `paling` far), edges darker."""
    depth = np.asarray(depth, dtype=np.float64)
    span = np.ptp(depth) if depth.size else 0.0
    share = (depth - depth.min()) / span if span > 0 else np.zeros_like(depth)
    face = np.array(colours, dtype=np.float64)
    face[:, :3] += (1.0 - face[:, :3]) * (paling * share)[:, None]
    edge = face.copy()
    edge[:, :3] *= 0.6
    return face, edge


def _legend_disc(colour, text):
    return Line2D([], [], ls="", marker="o", markersize=9, markerfacecolor=colour, markeredgecolor=colour,
                  label=text)


# --- force_network_NNNN.png ------------------------------------------------------------------


def force_scales(snapshots, slices):
    """Colour scales shared by all force networks of a run (see the module docstring)."""
    forces = np.concatenate([np.asarray(s.particle_force, dtype=np.float64) for s in slices] or [np.zeros(0)])
    positive = forces[forces > 0]
    top = float(positive.max()) if positive.size else 1.0
    bottom = max(float(positive.min()), top * 10**-FORCE_DECADES) if positive.size else top * 10**-FORCE_DECADES
    if bottom >= top:
        bottom = top / 10
    tensile, compressive = [0.0], [0.0]
    for snap, sl in zip(snapshots, slices):
        p = np.asarray(snap.arrays["bond_normal_force"], dtype=np.float64)
        tensile.append(float(np.max(-p[sl.tensile_bonds], initial=0.0)))
        compressive.append(float(np.max(p[sl.compressive_bonds], initial=0.0)))
    return ForceScales((bottom, top), max(tensile) or 1e-9, max(compressive) or 1e-9)


def _dark_cmap(name):
    """The upper three quarters of a sequential colour map: light (small) to dark (large)."""
    from matplotlib import colormaps

    return ListedColormap(colormaps[name](np.linspace(0.25, 1.0, 256)), name=f"{name}_upper")


def _bond_lines(ax, segments, magnitude, top, cmap):
    """Bonds as lines, darker and thicker with larger |P| (linear in |P| / top)."""
    order = np.argsort(magnitude)
    share = np.clip(magnitude[order] / top, 0.0, 1.0)
    lines = LineCollection(segments[order], cmap=cmap, norm=Normalize(0.0, top * N_TO_NN),
                           linewidths=0.5 + 2.5 * share, capstyle="round", zorder=3)
    lines.set_array(magnitude[order] * N_TO_NN)
    ax.add_collection(lines)
    return lines


def bond_panel(ax, positions, x, z, r, bond_i, bond_j, magnitude, top, cmap):
    """One kind of bond as lines (`_bond_lines`) over the slice's particles (x, z, r) drawn pale for
    orientation; positions: every particle's [µm], bond_i/bond_j the drawn bonds' ends, magnitude |P| [N]."""
    pale = np.tile(np.array([[0.93, 0.93, 0.93, 1.0]]), (x.size, 1))
    _discs(ax, x, z, r, pale, edge=(0.82, 0.82, 0.82, 1.0), lw=0.3, zorder=2)
    segments = np.stack([positions[bond_i][:, [0, 2]], positions[bond_j][:, [0, 2]]], axis=1)
    return _bond_lines(ax, segments, magnitude, top, cmap)


def force_network_figure(snapshot, network, centre, scales, label):
    """Figs 3, 4, 9: |F| per particle, tensile and compressive bond forces in the centre slice."""
    a = snapshot.arrays
    positions = np.asarray(a["positions"], dtype=np.float64) * M_TO_UM
    radii = np.asarray(a["radii"], dtype=np.float64) * M_TO_UM
    bond_i = np.asarray(a["bond_i"], dtype=np.int64)
    bond_j = np.asarray(a["bond_j"], dtype=np.int64)
    force = np.asarray(a["bond_normal_force"], dtype=np.float64)
    members = network.particles
    x, z, r = positions[members, 0], positions[members, 2], radii[members]

    fig = Figure(figsize=(16, 6.2), layout="constrained")
    axes = fig.subplots(1, 3, sharex=True, sharey=True)
    ax_f, ax_t, ax_c = axes
    for ax in axes:
        _frame(ax, x, z, r, wall=True)
        ax.set_xlabel("x [µm]")
    ax_f.set_ylabel("z (height above the wall) [µm]")

    # (a) particles coloured by |F|, small forces first
    vmin, vmax = scales.particle_force
    cmap = _force_cmap()
    pf = np.asarray(network.particle_force, dtype=np.float64)
    order = np.argsort(pf)
    shown = np.where(pf[order] > 0, np.clip(pf[order], vmin, vmax), vmin * 1e-3)
    _discs(ax_f, x[order], z[order], r[order], array=shown, cmap=cmap, norm=LogNorm(vmin, vmax),
           edge="0.35", lw=0.2)
    bar = fig.colorbar(ScalarMappable(LogNorm(vmin, vmax), cmap), ax=ax_f, location="bottom", extend="min",
                       shrink=0.9, pad=0.02)
    bar.set_label("total contact force |F| on the particle [N] (log; grey: none)")
    ax_f.set_title("(a) particle force")

    # (b), (c) bonds; slice particles pale for orientation
    for ax, bonds, sign, top, cmap_name, title, what in (
        (ax_t, network.tensile_bonds, -1.0, scales.tensile, TENSILE_CMAP, "(b) tensile bond force", "tensile"),
        (ax_c, network.compressive_bonds, 1.0, scales.compressive, COMPRESSIVE_CMAP, "(c) compressive bond force",
         "compressive"),
    ):
        bar_cmap = _dark_cmap(cmap_name)
        bond_panel(ax, positions, x, z, r, bond_i[bonds], bond_j[bonds], sign * force[bonds], top, bar_cmap)
        bar = fig.colorbar(ScalarMappable(Normalize(0.0, top * N_TO_NN), bar_cmap), ax=ax, location="bottom",
                           shrink=0.9, pad=0.02)
        bar.set_label(f"{what} normal force |P| [nN] ({_count(bonds.size, 'bond')} in the slice)")
        ax.set_title(title)

    thickness = 4.0 * float(np.mean(a["radii"]))
    half = thickness / 2 * M_TO_UM
    y_c = round(centre[1] * M_TO_UM, 1) + 0.0  # no "-0.0"
    fig.suptitle(f"{label}\n{_format_us(snapshot.time_after_contact)} after first contact · mean "
                 f"coordination number {mean_coordination(a):.2f} · centre slice |y − y_c| ≤ {half:.2g} µm, "
                 f"y_c = {y_c:.1f} µm (two primary diameters thick): {_count(members.size, 'particle')}")
    return fig


def _force_cmap():
    from matplotlib import colormaps

    return colormaps[FORCE_CMAP].with_extremes(under=NO_FORCE_COLOUR)
