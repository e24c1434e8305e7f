"""Two-material agglomerates on one impact: one material, a random mixture and a core-shell one (docs/mixtures.md).

    python examples/mixture_series.py --gamma 0.02 --velocity 3 -N 5000 --fraction 0.3
        --mix-density 3000 --mix-youngs-modulus 4e8 --mix-surface-energy 0.005
        --output runs/mixtures [--end-time 100e-6] [--threads N] [--figures docs/figures/mixtures]

Builds (seed 0, the same insertion for all three) an agglomerate of one material, one with a share
`--fraction` of species 1 (the --mix-* material) placed at random, and one with species 1 as the
core, in OUTPUT/agglomerates/; impacts each at V in OUTPUT/<case>/ (each skipped where already done,
so the series can be stopped and continued: an impact resumes from its checkpoint); and writes
FIGURES/mixtures.csv and FIGURES/mixtures.png: per species, the share broken off and the share left
as free primaries, and per pair type the damage ratio.
"""

import argparse
import json
from pathlib import Path

CASES = ("one-material", "random", "core-shell")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gamma", type=float, default=0.02, help="gamma of species 0 [J/m^2]")
    parser.add_argument("--velocity", type=float, default=3.0, help="impact speed [m/s]")
    parser.add_argument("-N", "--particles", type=int, default=5000)
    parser.add_argument("--fraction", type=float, default=0.3, help="number fraction of species 1")
    parser.add_argument("--mix-density", type=float, default=3000.0, help="species 1: rho [kg/m^3]")
    parser.add_argument("--mix-youngs-modulus", type=float, default=4e8, help="species 1: E [Pa]")
    parser.add_argument("--mix-surface-energy", type=float, default=0.005, help="species 1: gamma_11 [J/m^2]")
    parser.add_argument("--output", default="runs/mixtures")
    parser.add_argument("--end-time", type=float, default=None, help="fixed end [s] (default: steady state)")
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--figures", default="docs/figures/mixtures")
    args = parser.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    import pandas as pd

    import agglodem

    second = agglodem.Material(density=args.mix_density, youngs_modulus=args.mix_youngs_modulus)
    out = Path(args.output)
    (out / "agglomerates").mkdir(parents=True, exist_ok=True)
    rows = []
    for case in CASES:
        path = out / "agglomerates" / f"gamma_{args.gamma:g}_{case}.h5"
        if not path.is_file():
            mixture = None if case == "one-material" else agglodem.Mixture(
                fraction=args.fraction, arrangement=case, material=second, surface_energy=args.mix_surface_energy)
            agglodem.build_agglomerate(args.particles, surface_energy=args.gamma, progress=True, threads=args.threads,
                                       mixture=mixture).save(path)
        agg = agglodem.load_agglomerate(path)
        run = out / case
        if not (run / "summary.json").is_file():
            agglodem.impact(agg, args.velocity, end_time=args.end_time, output=run, resume=True, progress=True,
                            threads=args.threads)
        s = json.loads((run / "summary.json").read_text())
        by = s.get("by_species") or {}
        row = {"case": case, "diameter_m": agg.diameter, "solid_fraction": agg.solid_fraction,
               "coordination_initial": agg.coordination_number,
               **{k: s[k] for k in ("regime", "broken_off_fraction", "primary_fraction", "n_fragments",
                                    "largest_fragment_size", "damage_ratio", "settled", "stop_reason",
                                    "time_after_contact_s", "steps", "wall_time_s")}}
        for k in ("species_0", "species_1"):
            for m in ("n_primaries", "broken_off_fraction", "primary_fraction"):
                row[f"{k}_{m}"] = (by.get(k) or {}).get(m)
        for t in ("00", "01", "11"):
            row[f"pairs_{t}_bonds_at_impact"] = (by.get(f"pairs_{t}") or {}).get("bonds_at_impact")
            row[f"pairs_{t}_damage_ratio"] = (by.get(f"pairs_{t}") or {}).get("damage_ratio")
        rows.append(row)
        print({k: row[k] for k in ("case", "regime", "broken_off_fraction", "damage_ratio", "species_1_broken_off_fraction")})

    table = pd.DataFrame(rows)
    figures = Path(args.figures)
    figures.mkdir(parents=True, exist_ok=True)
    table.to_csv(figures / "mixtures.csv", index=False)

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), constrained_layout=True)
    x = np.arange(len(CASES))
    ticks = [f"{c}\n({r})" for c, r in zip(table["case"], table["regime"])]
    width = 0.38
    for ax, metric, label in ((axes[0], "broken_off_fraction", "broken off (outside the largest fragment)"),
                              (axes[1], "primary_fraction", "free primaries (fragments of one)")):
        for k, (species, colour) in enumerate((("species_0", "tab:blue"), ("species_1", "tab:orange"))):
            values = [v if v is not None and v == v else np.nan
                      for v in (table[f"{species}_{metric}"] if f"{species}_{metric}" in table else [])]
            if not values:
                continue
            if species == "species_0":  # one material: all primaries are species 0
                values[0] = table[metric][0]
            ax.bar(x + (k - 0.5) * width, values, width, color=colour,
                   label=f"species {k}" + (" (γ = %g J/m²)" % (args.gamma if k == 0 else args.mix_surface_energy)))
        ax.set_xticks(x, ticks)
        ax.set_ylim(0, 1.3 * ax.get_ylim()[1])  # room for the legend
        ax.set_ylabel("fraction of the species' primaries")
        ax.set_title(label, fontsize=10)
        ax.legend(fontsize=8, loc="upper left")
    ax = axes[2]
    for k, (t, colour) in enumerate((("00", "tab:blue"), ("01", "tab:green"), ("11", "tab:orange"))):
        values = [v if v is not None and v == v else np.nan for v in table[f"pairs_{t}_damage_ratio"]]
        if t == "00":
            values[0] = table["damage_ratio"][0]
        ax.bar(x + (k - 1) * 0.27, values, 0.27, color=colour, label=f"pairs {t[0]}–{t[1]}")
    ax.set_xticks(x, ticks)
    ax.set_ylabel("damage ratio")
    ax.set_ylim(0, 1.15)
    ax.set_title("bonds broken, by pair type", fontsize=10)
    ax.legend(fontsize=8, loc="upper left", ncols=3)
    end = "steady state or cap" if args.end_time is None else f"{args.end_time * 1e6:g} µs after contact"
    fig.suptitle(f"N = {args.particles}, V = {args.velocity:g} m/s, {args.fraction:g} of species 1 "
                 f"(ρ = {args.mix_density:g} kg/m³, E = {args.mix_youngs_modulus:g} Pa); {end}", fontsize=10)
    fig.savefig(figures / "mixtures.png", dpi=130)
    print(f"wrote {figures / 'mixtures.csv'} and {figures / 'mixtures.png'}")


if __name__ == "__main__":
    main()
