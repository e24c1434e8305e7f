"""The spread of one impact's outcome under changes far below anything physical, and two step rules
compared against it (docs/performance.md, "Session 17: one run's own spread").

    python examples/ensemble_spread.py --at 4e-4 \\
        "table2/o2=runs/extra/g0.01_v3_r2,runs/chaos/r2_k*_t2" \\
        "adaptive/o2=runs/extra/g0.01_v3_r2_ad,runs/chaos/r2_k*_ad" ... [--figure out.png]

Each argument is WAY/STRATUM=RUN,RUN,... (shell patterns allowed): impact run folders of one
step rule (WAY) at one impact orientation (STRATUM), differing only by what the ensemble varies,
e.g. the impact speed changed by parts in 1e9 (`agglodem impact ... -V 3.000000003`). Every run is
read at --at seconds after its first contact from its time series (a run that ended earlier
is refused; one not finished is left out), so runs of different lengths compare at one time.

Prints, per quantity: each stratum's values both ways; the spread between strata (the standard
deviation of each stratum's first run of the first way: one run per orientation, as a study
makes); the spread within a stratum (pooled over every way and stratum with two runs or
more: what a rounding-level change does to one run); and, for exactly two ways, the mean over
strata of (mean of way 2 - mean of way 1) with its standard error from the pooled within-stratum
spread. The figure shows each run's largest fragment over time.
"""

import argparse
import glob
import math
import textwrap
from pathlib import Path

import numpy as np

from agglodem.io.timeseries import read_timeseries

QUANTITIES = ("largest_fragment_size", "n_fragments", "damage_ratio")


def parse_group(text):
    """'WAY/STRATUM=A,B*' -> (way, stratum, [run folders])."""
    key, _, paths = text.partition("=")
    way, _, stratum = key.partition("/")
    if not paths or not stratum:
        raise SystemExit(f"{text!r}: give WAY/STRATUM=RUN,RUN,... (e.g. table2/o2=runs/a,runs/b*)")
    runs = []
    for pattern in paths.split(","):
        found = sorted(glob.glob(pattern)) if any(c in pattern for c in "*?[") else [pattern]
        runs += [Path(p) for p in found]
    unfinished = [r for r in runs if not (r / "summary.json").exists() or (r / "checkpoint.h5").exists()]
    for r in unfinished:
        print(f"{r}: not finished, left out", flush=True)
    runs = [r for r in runs if r not in unfinished]
    if not runs:
        raise SystemExit(f"{text!r}: no finished run folder matches")
    return way, stratum, runs


def values_at(run, after_contact_s):
    """{quantity: value} of `run` at `after_contact_s` after its first contact, and its time series."""
    ts = read_timeseries(run / "timeseries.h5")
    t = ts.columns["time_s"] - ts.attrs["contact_time_s"]
    # a run capped at --at ends within a sample interval of it (the cap counts from the contact step)
    if t[-1] < after_contact_s - (t[-1] - t[-2]):
        raise SystemExit(f"{run}: its time series ends {t[-1]:.6g} s after contact, before --at {after_contact_s:g} s")
    i = min(int(np.searchsorted(t, after_contact_s - 1e-9)), len(t) - 1)
    return {q: float(ts.columns[q][i]) for q in QUANTITIES}, t, ts.columns["largest_fragment_size"]


def spreads(values, ways, strata):
    """values {(way, stratum): [value, ...]} -> (between, within, dof, difference).

    between: the standard deviation over strata of each stratum's first value of ways[0];
    within: the standard deviation within a group, pooled over every group of two or more (dof
    degrees of freedom); difference: for two ways, (mean over the strata both have of
    mean(ways[1]) - mean(ways[0]), its standard error from `within`, the number of strata),
    else None.
    """
    firsts = [values[(ways[0], s)][0] for s in strata if values.get((ways[0], s))]
    between = float(np.std(firsts, ddof=1)) if len(firsts) > 1 else math.nan
    sums, dof = 0.0, 0
    for vals in values.values():
        if len(vals) > 1:
            sums += float(np.var(vals, ddof=1)) * (len(vals) - 1)
            dof += len(vals) - 1
    within = math.sqrt(sums / dof) if dof else math.nan
    if len(ways) != 2 or not dof:
        return between, within, dof, None
    diffs, var = [], 0.0
    for s in strata:
        a, b = values.get((ways[0], s)), values.get((ways[1], s))
        if a and b:
            diffs.append(float(np.mean(b) - np.mean(a)))
            var += within ** 2 * (1 / len(a) + 1 / len(b))
    if not diffs:
        return between, within, dof, None
    return between, within, dof, (float(np.mean(diffs)), math.sqrt(var) / len(diffs), len(diffs))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("groups", nargs="+", help="WAY/STRATUM=RUN,RUN,...")
    parser.add_argument("--at", type=float, required=True, help="time after first contact to compare at [s]")
    parser.add_argument("--figure", type=Path, default=None, help="PNG of the largest fragment over time")
    parser.add_argument("--title", default=None, help="the figure's title (what the runs are)")
    args = parser.parse_args()

    data = {}  # (way, stratum) -> list of ({quantity: value}, t, largest)
    ways, strata = [], []
    for text in args.groups:
        way, stratum, runs = parse_group(text)
        ways += [way] if way not in ways else []
        strata += [stratum] if stratum not in strata else []
        data.setdefault((way, stratum), []).extend(values_at(run, args.at) for run in runs)

    for q in QUANTITIES:
        print(f"\n{q} at {args.at * 1e6:g} us after contact")
        for s in strata:
            print(f"  {s}: " + "; ".join(f"{w} " + ", ".join(f"{v[q]:.6g}" for v, _, _ in data.get((w, s), []))
                                         for w in ways))
        values = {key: [v[q] for v, _, _ in runs] for key, runs in data.items()}
        between, within, dof, difference = spreads(values, ways, strata)
        print(f"  spread between strata (one run each, {ways[0]}) {between:.4g}; within a stratum "
              f"(pooled, {dof} degrees of freedom) {within:.4g}")
        if difference is not None:
            mean, se, n = difference
            print(f"  {ways[1]} - {ways[0]}, mean over {n} strata: {mean:+.4g} +- {se:.3g} "
                  f"({mean / se:+.2f} standard errors)")

    if args.figure is not None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        width = max(4.2 * len(strata), 6.4)
        fig, axes = plt.subplots(1, len(strata), figsize=(width, 3.9), sharey=True, squeeze=False)
        colours = dict(zip(ways, ("tab:blue", "tab:orange", "tab:green", "tab:red")))
        for ax, s in zip(axes[0], strata):
            for w in ways:
                for k, (_, t, largest) in enumerate(data.get((w, s), [])):
                    ax.plot(t * 1e6, largest, color=colours[w], lw=1.0, alpha=0.85, label=w if k == 0 else None)
            ax.set_title(f"{s}: {', '.join(f'{len(data.get((w, s), []))} {w}' for w in ways)}", fontsize=9)
            ax.set_xlim(0, args.at * 1e6)
            ax.set_xlabel("time after first contact (µs)")
            ax.grid(alpha=0.3)
        axes[0][0].set_ylabel("largest fragment (primaries)")
        axes[0][0].legend(fontsize=8)
        if args.title:  # wrapped to the figure's width, so that it is never clipped
            fig.suptitle(textwrap.fill(args.title, width=int(width * 11)), fontsize=10)
        fig.tight_layout()
        fig.savefig(args.figure, dpi=130)
        print(f"\nfigure: {args.figure}")


if __name__ == "__main__":
    main()
