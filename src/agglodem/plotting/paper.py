"""Figures drawn across the snapshots of a run, or across runs, the way the paper shows them.

`force_network_panels_figure(run_dir, times, kinds)`: one figure of several snapshots of one run
(paper Figs 3, 4 and 9): one row of panels per time, one column per kind, every panel on the
same axes (same x range, same height span, same µm per inch) and every panel of a kind on one
colour scale. The kinds:

  "load"         each particle of the centre slice coloured by its contact load, the sum over
                 its particle–particle contacts of the magnitude of the contact force,
                 sum_j sqrt(P_ij^2 + |T_ij|^2) [N] (P the elastic normal force, T the
                 tangential force; damping and the wall contact are not in it; log scale).
                 Not the net force: a particle at rest in a compressed packing has a net
                 force near 0 however hard it is squeezed, while its load shows the squeeze
                 (the paper's "force on the constituent particles" rising after an impact).
  "net"          each particle coloured by the magnitude of its net contact force |sum_j F_ij|
                 [N], the wall contact included (log scale): what moves it.
  "tensile"      bonds with P < 0 as lines, darker and wider with |P| [nN].
  "compressive"  bonds with P > 0, the same way.

The slice holds the centres with |y - y_c| <= 2 R (two primary diameters, as in the run
figures of `plotting/run.py`), y_c the centre of volume of the active particles at each time, so
that a body drifting sideways over milliseconds stays in its slice. Every panel has the same
width and height in µm: the first panel's window, with the wall at its foot, unless a panel's
particles do not fit in it (a rebound drawn hundreds of µs later), in which case that panel's
window is centred on them and its title says so.

`fragment_velocity_figure(runs, time, vertical=False)`: each fragment of each run at one time
after contact as a point, fragment fraction n_f / N (log) against its speed |v_f| / V or its
vertical velocity v_z,f / V, v_f the fragment's mass-weighted mean velocity (paper Figs 10, 11).
Fragments are the bonded clusters of the snapshot (`fragment_id`); particles that left the domain
are left out and counted in the legend.

`vertical_velocity_figure(run_dir)`: the normalised vertical velocity of all particles,
v_z / V, against time after the first contact (paper Fig. 6).

`fragments_and_time_series(run_dir)`: the run figures `fragments.png` (of the last snapshot)
and `timeseries.png` (log time) of `plotting/run.py`, for paper Figs 8 and 12 (a) and (b)-(e).
`save_figure(fig, path)` writes a PNG atomically.
"""

from __future__ import annotations

import math
import textwrap

import numpy as np
from matplotlib.cm import ScalarMappable
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure

from agglodem.errors import InputError

from .run import (COMPRESSIVE_CMAP, FORCE_DECADES, M_TO_UM, N_TO_NN, TENSILE_CMAP, _contact_time, bond_panel,
                  _count, _dark_cmap, _discs, _force_cmap, _format_us, _read_snapshot, _run_label, _save,
                  fragments_figure, mean_coordination, network_slice, read_run, select_snapshots, slice_centre,
                  timeseries_figure)

#: The panel kinds of `force_network_panels_figure`, in the order they are drawn.
KINDS = ("load", "net", "tensile", "compressive")

_KIND_TITLE = {"load": "contact load Σ|F_ij|", "net": "net contact force |ΣF_ij|",
               "tensile": "tensile bond force", "compressive": "compressive bond force"}


def contact_load(arrays):
    """(N,) sum over each particle's bonds of the contact-force magnitude sqrt(P^2 + |T|^2) [N]."""
    n = np.asarray(arrays["radii"]).size
    bond_i = np.asarray(arrays["bond_i"], dtype=np.int64)
    bond_j = np.asarray(arrays["bond_j"], dtype=np.int64)
    p = np.asarray(arrays["bond_normal_force"], dtype=np.float64)
    t = np.asarray(arrays.get("bond_tangential_force", np.zeros((p.size, 3))), dtype=np.float64).reshape(p.size, -1)
    magnitude = np.sqrt(p * p + np.einsum("ij,ij->i", t, t))
    return np.bincount(bond_i, magnitude, minlength=n) + np.bincount(bond_j, magnitude, minlength=n)


def _particle_values(arrays, kind):
    return contact_load(arrays) if kind == "load" else np.asarray(arrays["contact_force"], dtype=np.float64)


def _log_scale(values):
    """(vmin, vmax) [N] of one log colour scale over arrays of nonnegative values."""
    values = np.concatenate([np.ravel(v) for v in values] or [np.zeros(0)])
    positive = values[values > 0]
    if positive.size == 0:
        return 1e-12, 1.0
    top = float(positive.max())
    bottom = max(float(positive.min()), top * 10**-FORCE_DECADES)
    return (bottom if bottom < top else top / 10), top


def _windows(snapshots, slices):
    """Each panel's (x limits, z limits) [µm]: one width and one height for all panels.

    The window is the first panel's (the wall at its foot), except for a panel whose slice
    particles do not fit in it (a rebound drawn hundreds of µs later, or a body that drifted
    sideways): that one is centred on its particles, with the same width and height.
    Returns ([(x_lo, x_hi), ...], [(z_lo, z_hi), ...], [moved, ...]).
    """
    boxes = []
    for snap, sl in zip(snapshots, slices):
        pos = np.asarray(snap.arrays["positions"], dtype=np.float64)[sl.particles] * M_TO_UM
        r = np.asarray(snap.arrays["radii"], dtype=np.float64)[sl.particles] * M_TO_UM
        boxes.append(None if pos.size == 0 else (float(np.min(pos[:, 0] - r)), float(np.max(pos[:, 0] + r)),
                                                 float(np.min(pos[:, 2] - r)), float(np.max(pos[:, 2] + r)),
                                                 float(np.max(r))))
    known = [b for b in boxes if b is not None]
    if not known:
        raise InputError("no particle of the centre slice in any chosen snapshot: nothing to draw")
    r_max = max(b[4] for b in known)
    pad = 0.05 * max(max(b[1] - b[0] for b in known), 4 * r_max)
    width = max(b[1] - b[0] for b in known) + 2 * pad
    # headroom of 3 pads over the first body: a body compacting or starting to rise keeps the window
    height = max(known[0][3] + 3 * pad + 0.6 * r_max, max(b[3] - b[2] for b in known) + 2 * pad)
    first = known[0]
    x0 = 0.5 * (first[0] + first[1]) - 0.5 * width
    home = ((x0, x0 + width), (-0.6 * r_max, -0.6 * r_max + height))
    xs, zs, moved = [], [], []
    for b in boxes:
        slack = 1e-6 * width  # the first panel fits its own window exactly, up to rounding
        fits = b is None or (home[0][0] <= b[0] - pad + slack and b[1] + pad <= home[0][1] + slack
                             and b[3] + pad <= home[1][1] + slack)
        if fits:
            xs.append(home[0])
            zs.append(home[1])
        else:
            cx, cz = 0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3])
            xs.append((cx - 0.5 * width, cx + 0.5 * width))
            zs.append((cz - 0.5 * height, cz + 0.5 * height))
        moved.append(not fits)
    return xs, zs, moved


def force_network_panels_figure(run_dir, times, kinds=("load",), *, times_across=False, columns=None, title=None):
    """Paper Figs 3, 4, 9: the centre slice of run `run_dir` at the snapshots nearest to `times`.

    times: times after first contact [s]; kinds: a subset of `KINDS`. One kind: the panels fill
    a grid of `columns` columns (default up to 3). Several: one row per time and one column per
    kind, or with `times_across` one column per time and one row per kind. Returns the Figure.
    """
    kinds = tuple(kinds)
    bad = [k for k in kinds if k not in KINDS]
    if bad or not kinds:
        raise InputError(f"force-network panel kinds must be among {', '.join(KINDS)}; got {list(kinds)}")
    run = read_run(run_dir)
    loaded = [_read_snapshot(index, path) for index, path in run.snapshots]
    if not loaded:
        raise InputError(f"{run.folder} has no snapshots/snapshot_NNNN.h5 to draw")
    everything = [s for s, _ in loaded]
    picked = [everything[k] for k in select_snapshots([s.time_after_contact for s in everything], times)]
    # the slab through each snapshot's own centre of volume: the same plane of the body while it
    # moves (at the impact itself the centre has not moved)
    slices = [network_slice(s.arrays, slice_centre(s.arrays["positions"], s.arrays["radii"],
                                                   s.arrays.get("active"))) for s in picked]
    x_lims, z_lims, moved = _windows(picked, slices)

    # each particle kind's values in each slice, once: for its colour scale and its panels
    values = {k: [_particle_values(s.arrays, k)[sl.particles] for s, sl in zip(picked, slices)]
              for k in kinds if k in ("load", "net")}
    scales = {k: _log_scale(v) for k, v in values.items()}
    for kind, sign, attr in (("tensile", -1.0, "tensile_bonds"), ("compressive", 1.0, "compressive_bonds")):
        if kind in kinds:
            tops = [float(np.max(sign * np.asarray(s.arrays["bond_normal_force"])[getattr(sl, attr)], initial=0.0))
                    for s, sl in zip(picked, slices)]
            scales[kind] = max(tops) or 1e-9

    n = len(picked)
    if len(kinds) == 1:
        n_cols = columns or min(n, 3)
        n_rows = math.ceil(n / n_cols)
        cells = [(k // n_cols, k % n_cols, kinds[0], k) for k in range(n)]
    elif times_across:
        n_rows, n_cols = len(kinds), n
        cells = [(row, col, kind, col) for row, kind in enumerate(kinds) for col in range(n)]
    else:
        n_rows, n_cols = n, len(kinds)
        cells = [(row, col, kind, row) for row in range(n) for col, kind in enumerate(kinds)]
    width = x_lims[0][1] - x_lims[0][0]
    height = z_lims[0][1] - z_lims[0][0]
    panel_w = 3.4 if n_cols <= 3 else 2.7
    panel_h = min(max(panel_w * height / width, 1.6), 9.0)
    fig = Figure(figsize=(panel_w * n_cols + 0.6, panel_h * n_rows + 2.4), layout="constrained")
    axes = np.atleast_2d(fig.subplots(n_rows, n_cols, squeeze=False))
    letters = "abcdefghijklmnopqrstuvwxyz"
    for k, (row, col, kind, s_k) in enumerate(cells):
        ax = axes[row, col]
        snap, sl = picked[s_k], slices[s_k]
        _panel(ax, snap, sl, kind, scales[kind], x_lims[s_k], z_lims[s_k],
               values[kind][s_k] if kind in values else None)
        head = f"({letters[k]}) {_format_us(snap.time_after_contact)}, Z = {mean_coordination(snap.arrays):.3f}"
        if len(kinds) > 1 and (row == 0 if not times_across else col == 0):
            head = f"{_KIND_TITLE[kind]}\n{head}"
        ax.set_title(head + ("\nwindow moved with the body" if moved[s_k] else ""), fontsize=9)
        if col == 0:
            ax.set_ylabel("z [µm]")
        if row == n_rows - 1 or (len(kinds) == 1 and k + n_cols >= n):
            ax.set_xlabel("x [µm]")
    for k in range(len(cells), n_rows * n_cols):
        axes.flat[k].set_visible(False)
    _colour_bars(fig, axes, kinds, scales, times_across)
    thickness = 4.0 * float(np.mean(everything[0].arrays["radii"])) * M_TO_UM
    note = (f"centre slice |y − y_c| ≤ {thickness / 2:.2g} µm (two primary diameters thick, y_c the centre of "
            "the particles at each time); every panel the same size and scale; Z: mean coordination number 2B/N")
    # wrapped to the figure's width (~11 characters an inch at 10 pt), so that no line is cut off
    fig.suptitle((title or _run_label(run)) + "\n" + textwrap.fill(note, int(11 * fig.get_figwidth())),
                 fontsize=10)
    return fig


def _panel(ax, snap, sl, kind, scale, x_lim, z_lim, values=None):
    """One panel; values: the slice particles' force of a particle kind [N]."""
    a = snap.arrays
    positions = np.asarray(a["positions"], dtype=np.float64) * M_TO_UM
    radii = np.asarray(a["radii"], dtype=np.float64) * M_TO_UM
    members = sl.particles
    x, z, r = positions[members, 0], positions[members, 2], radii[members]
    if z_lim[0] < 0:  # the wall is in the window
        ax.axhspan(-1e9, 0.0, facecolor="0.85", edgecolor="0.6", hatch="///", lw=0.0, zorder=0)
        ax.axhline(0.0, color="0.3", lw=1.0, zorder=1)
    if kind in ("load", "net"):
        vmin, vmax = scale
        order = np.argsort(values)
        shown = np.where(values[order] > 0, np.clip(values[order], vmin, vmax), vmin * 1e-3)
        _discs(ax, x[order], z[order], r[order], array=shown, cmap=_force_cmap(), norm=LogNorm(vmin, vmax),
               edge="0.35", lw=0.15)
    else:
        bonds = sl.tensile_bonds if kind == "tensile" else sl.compressive_bonds
        sign = -1.0 if kind == "tensile" else 1.0
        bond_panel(ax, positions, x, z, r, np.asarray(a["bond_i"], dtype=np.int64)[bonds],
                   np.asarray(a["bond_j"], dtype=np.int64)[bonds],
                   sign * np.asarray(a["bond_normal_force"], dtype=np.float64)[bonds], scale,
                   _dark_cmap(TENSILE_CMAP if kind == "tensile" else COMPRESSIVE_CMAP))
    ax.set_xlim(*x_lim)
    ax.set_ylim(*z_lim)
    ax.set_aspect("equal", adjustable="box")
    ax.tick_params(labelsize=8)


def _colour_bars(fig, axes, kinds, scales, times_across=False):
    # a bar below a column is 0.8 of its width; ~17 characters an inch at 8 pt
    label_chars = int(17 * 0.8 * fig.get_figwidth() * (1 if len(kinds) == 1 else 1 / axes.shape[1]))
    for k, kind in enumerate(kinds):
        if len(kinds) == 1:
            ax, where = axes, "bottom"
        elif times_across:
            ax, where = axes[k, :], "right"
        else:
            ax, where = axes[:, k], "bottom"
        if kind in ("load", "net"):
            vmin, vmax = scales[kind]
            mappable = ScalarMappable(LogNorm(vmin, vmax), _force_cmap())
            if where == "bottom":
                what = ("contact load Σ_j |F_ij| of the particle [N] (P and T, particle contacts)" if kind == "load"
                        else "net contact force |Σ_j F_ij| on the particle [N] (wall included)")
                what += "; log; grey: none"
            else:  # a row's title already says which force; a short label fits beside it
                what = "Σ_j |F_ij| [N]" if kind == "load" else "|Σ_j F_ij| [N]"
            bar = fig.colorbar(mappable, ax=ax, location=where, extend="min", shrink=0.8,
                               aspect=40 if where == "bottom" else 15)
            bar.set_label(textwrap.fill(what, label_chars) if where == "bottom" else what, fontsize=8)
        else:
            top = scales[kind]
            cmap = _dark_cmap(TENSILE_CMAP if kind == "tensile" else COMPRESSIVE_CMAP)
            bar = fig.colorbar(ScalarMappable(Normalize(0.0, top * N_TO_NN), cmap), ax=ax, location=where,
                               shrink=0.8, aspect=40 if where == "bottom" else 15)
            bar.set_label(f"{kind} bond normal force |P| [nN]" if where == "bottom" else "|P| [nN]", fontsize=8)
        bar.ax.tick_params(labelsize=8)


# --- fragments at one time -----------------------------------------------------------------------


def fragment_velocities(arrays):
    """Fragments of one snapshot: (sizes (F,), mass-weighted mean velocities (F, 3) [m/s], n_left).

    Mass is taken as radius cubed (one density); particles that left the domain are left out
    and counted in n_left.
    """
    active = np.asarray(arrays.get("active", np.ones(np.asarray(arrays["radii"]).size, dtype=bool)), dtype=bool)
    labels = np.asarray(arrays["fragment_id"], dtype=np.int64)[active]
    mass = np.asarray(arrays["radii"], dtype=np.float64)[active] ** 3
    velocity = np.asarray(arrays["velocities"], dtype=np.float64)[active]
    if labels.size == 0:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 3)), int(np.count_nonzero(~active))
    _, labels = np.unique(labels, return_inverse=True)
    sizes = np.bincount(labels)
    total = np.bincount(labels, mass)
    mean = np.column_stack([np.bincount(labels, mass * velocity[:, d]) / total for d in range(3)])
    return sizes, mean, int(np.count_nonzero(~active))


def _snapshot_at(run_dir, time):
    run = read_run(run_dir)
    loaded = [_read_snapshot(index, path)[0] for index, path in run.snapshots]
    if not loaded:
        raise InputError(f"{run.folder} has no snapshots/snapshot_NNNN.h5")
    k = select_snapshots([s.time_after_contact for s in loaded], [time])[0]
    snap = loaded[k]
    if not math.isclose(snap.time_after_contact, time, rel_tol=0.02, abs_tol=0.5e-6):
        raise InputError(f"{run.folder} has no snapshot near {_format_us(time)} after contact (nearest: "
                         f"{_format_us(snap.time_after_contact)}); run it with that time in snapshot_times")
    return run, snap


def fragment_velocity_figure(runs, time, *, vertical=False, legend_title=None):
    """Paper Figs 10 (vertical False: |v_f| / V) and 11 (True: v_z,f / V) at `time` after contact [s].

    runs: [(run folder, legend label)]. Returns the Figure.
    """
    fig = Figure(figsize=(7.5, 5.2), layout="constrained")
    ax = fig.subplots()
    markers = "osD^vP*X"
    for k, (run_dir, label) in enumerate(runs):
        run, snap = _snapshot_at(run_dir, time)
        velocity_scale = float(run.summary.get("velocity_m_s") or math.nan)
        sizes, velocity, n_left = fragment_velocities(snap.arrays)
        n = np.asarray(snap.arrays["radii"]).size
        y = velocity[:, 2] / velocity_scale if vertical else np.linalg.norm(velocity, axis=1) / velocity_scale
        note = f"{_count(sizes.size, 'fragment')}" + (f", {n_left} left the domain" if n_left else "")
        ax.scatter(sizes / n, y, s=22, marker=markers[k % len(markers)], alpha=0.7, lw=0.5,
                   edgecolors="k", label=f"{label} ({note})", zorder=3)
    ax.set_xscale("log")
    ax.axhline(1.0 if not vertical else 0.0, color="0.5", lw=0.8, ls=":")
    ax.set_xlabel("fragment fraction $n_f / N$ [-]")
    ax.set_ylabel("vertical velocity $v_{z,f} / V$ [-]" if vertical else "speed $|v_f| / V$ [-]")
    ax.grid(True, color="0.9", lw=0.6)
    ax.legend(title=legend_title, fontsize=8, title_fontsize=9, frameon=False, loc="best")
    what = "vertical velocity" if vertical else "speed (all three components)"
    ax.set_title(f"fragment {what} against size, {_format_us(time)} after first contact\n"
                 "$v_f$: the fragment's mass-weighted mean velocity", fontsize=10)
    return fig


def vertical_velocity_figure(run_dir, *, log_time=False):
    """Paper Fig. 6: mean vertical velocity of all particles over V against time after contact."""
    run = read_run(run_dir)
    if run.timeseries is None:
        raise InputError(f"{run.folder} has no timeseries.h5")
    c = run.timeseries.columns
    contact = run.timeseries.attrs.get("contact_time_s", run.summary.get("first_contact_time_s"))
    if contact is None:
        raise InputError(f"{run.folder} records no first-contact time")
    t = (np.asarray(c["time_s"], dtype=np.float64) - float(contact)) * 1e6
    v = np.asarray(c["normalised_vertical_velocity"], dtype=np.float64)
    keep = t > 0 if log_time else t >= 0
    fig = Figure(figsize=(7.5, 4.5), layout="constrained")
    ax = fig.subplots()
    ax.plot(t[keep], v[keep], color="k", lw=1.0)
    ax.axhline(0.0, color="0.6", lw=0.8, ls=":")
    if log_time:
        ax.set_xscale("log")
    ax.set_xlabel("time after first wall contact [µs]" + (" (log scale)" if log_time else ""))
    ax.set_ylabel("normalised vertical velocity $\\bar v_z / V$ [-]")
    ax.grid(True, color="0.9", lw=0.6)
    ax.set_title(_run_label(run), fontsize=10)
    return fig


def fragments_and_time_series(run_dir):
    """Paper Figs 8 and 12: (the final fragments figure, the time-series figure on a log time axis)."""
    run = read_run(run_dir)
    loaded = [_read_snapshot(index, path) for index, path in run.snapshots]
    if not loaded or run.timeseries is None:
        raise InputError(f"{run.folder} needs snapshots and timeseries.h5 for these figures")
    final = max((s for s, _ in loaded), key=lambda s: (s.time_after_contact, s.index))
    label = _run_label(run)
    return (fragments_figure(final, label),
            timeseries_figure(run.timeseries, _contact_time(run, loaded[0][1]), label, log_time=True))


def save_figure(fig, path):
    """Write `fig` as a PNG at `path` (atomically), grown where a label reaches past its edge."""
    _save(fig, path, tight=True)


__all__ = ["KINDS", "fragments_and_time_series", "save_figure", "contact_load", "force_network_panels_figure", "fragment_velocities", "fragment_velocity_figure",
           "vertical_velocity_figure"]
