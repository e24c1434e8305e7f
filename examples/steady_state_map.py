"""The regime map at steady state beside the same points at 200 us after contact.

    python examples/steady_state_map.py STUDY_DIR [--snapshot docs/regime-map-200us/results.csv]
        [--output docs/regime-map]

STUDY_DIR: a folder of `agglodem study --preset default` run with the steady-state defaults
(runs end when the outcome is settled, or at the cap max(1 ms, 4 D/V) <= 10 ms after the
first contact). --snapshot: the results table of the same study run to a fixed 200 us after
contact (same seeds, same orientations, and an engine that gives the same bits, so each point
is the same impact seen earlier). Writes OUTPUT/results.csv (one row per finished point, both
regimes side by side), OUTPUT/README.md (the map, capped points marked, and the point
table), OUTPUT/figures/ (the study's figures) and OUTPUT/archive/ (each finished point's
summary, config, run.toml and fragments: `examples/study_archive.py restore` puts them into a
new study folder, which then runs only the rest); a study still running gives a table labelled
partial. The hand-written "## Findings" section of an existing README.md is kept.
"""

import argparse
from pathlib import Path

import pandas as pd

from agglodem.reporting.regime_table import point_text as cell

KEY = ["surface_energy_j_m2", "velocity_m_s", "rotation"]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study_dir")
    parser.add_argument("--snapshot", default="docs/regime-map-200us/results.csv")
    parser.add_argument("--output", default="docs/regime-map")
    parser.add_argument("--expected-points", type=int, default=94, help="points of the full study")
    parser.add_argument("--preset", default="default",
                        help="the study whose points the page shows (the folder's study.toml is that of the "
                             "last `agglodem study` run there, which may have been a subset run first)")
    args = parser.parse_args()

    from agglodem.sweeps import load_study, results_table
    from agglodem.sweeps.study_archive import archive_study

    # from the points' summaries, so that a study still running gives its finished points
    steady = results_table(load_study(preset=args.preset), args.study_dir)
    if steady.empty:
        raise SystemExit(f"no point of {args.study_dir} has finished yet")
    snap = pd.read_csv(args.snapshot)[KEY + ["rotation_seed", "regime", "n_fragments", "largest_fragment_size"]]
    table = steady.merge(snap, on=KEY, how="left", suffixes=("", "_200us"))
    mismatch = table["rotation_seed_200us"].notna() & (table["rotation_seed_200us"] != table["rotation_seed"])
    if mismatch.any():
        raise SystemExit(f"{int(mismatch.sum())} points were impacted in another orientation in {args.snapshot}")
    table["stop_after_contact_s"] = table["simulated_time_s"] - table["first_contact_time_s"]
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    archived = archive_study(args.study_dir, out / "archive")  # the results outlive the study folder
    print(f"{len(archived)} point(s) archived in {out / 'archive'}")
    cols = KEY + ["settled", "stop_reason", "stop_after_contact_s", "partition_last_changed_s", "regime_200us",
                  "regime", "n_fragments_200us", "n_fragments", "largest_fragment_size_200us",
                  "largest_fragment_size", "broken_off_fraction", "coefficient_of_restitution", "damage_ratio",
                  "steps", "wall_time_s"]
    table = table.sort_values(KEY)
    table[cols].to_csv(out / "results.csv", index=False)

    n, n_settled = len(table), int(table["settled"].sum())
    partial = n < args.expected_points
    lines = [f"# Regime map at steady state{' (partial)' if partial else ''}", ""]
    if partial:
        lines += [f"**Partial: {n} of the study's {args.expected_points} points have finished**; the study is "
                  "resumable and this page is rewritten by the command below when it has. The finished points "
                  "are kept in `archive/` (each point's summary, settings and fragments); to go on with the "
                  "study in a new folder:", "",
                  "    python examples/study_archive.py restore docs/regime-map/archive runs/regime-map-ss",
                  "    agglodem study --preset default --output runs/regime-map-ss", ""]
    lines += [f"`python examples/steady_state_map.py {args.study_dir}` from `agglodem study --preset default "
              f"--output {args.study_dir}` (5000 primaries, steady-state defaults). {n_settled} of {n} points "
              "settled by rule; † marks a point that reached the cap max(1 ms, 4 D/V), at most 10 ms after "
              "the first contact, without settling (its regime is that of its last state). The points took "
              f"{table['wall_time_s'].sum() / 3600:.1f} core-hours, one numba thread each, "
              f"{table['steps'].sum() / 1e6:.1f} million steps (wall time per point in the table below; a "
              "resumed point's time is summed over its pieces, and two points shared the machine's two cores).",
              "",
              "R rebound, V vibration, F fragmentation (fragments), P pancaking (fragments), S shattering; "
              "e the COR where the agglomerate lifted off intact.", ""]
    grid = table[table["rotation"] == 0]
    gammas = sorted(grid["surface_energy_j_m2"].unique())
    velocities = sorted(grid["velocity_m_s"].unique(), reverse=True)
    lines.append("| V (m/s) \\ γ (J/m²) | " + " | ".join(f"{g:g}" for g in gammas) + " |")
    lines.append("|---|" + "---|" * len(gammas))
    for v in velocities:
        cells = []
        for g in gammas:
            row = grid[(grid["velocity_m_s"] == v) & (grid["surface_energy_j_m2"] == g)]
            cells.append(cell(row.iloc[0]) if len(row) else "")
        lines.append(f"| {v:g} | " + " | ".join(cells) + " |")
    lines += ["", "## Every point", "",
              "| γ | V | rot. | settled | stop after contact (µs) | regime at 200 µs | at steady state | "
              "fragments 200 µs → end | largest 200 µs → end | steps | wall s | stop reason |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for _, r in table.iterrows():
        before = r["regime_200us"] if isinstance(r["regime_200us"], str) else "–"
        frag = (f"{int(r['n_fragments_200us'])} → {int(r['n_fragments'])}" if not pd.isna(r["n_fragments_200us"])
                else f"{int(r['n_fragments'])}")
        big = (f"{int(r['largest_fragment_size_200us'])} → {int(r['largest_fragment_size'])}"
               if not pd.isna(r["largest_fragment_size_200us"]) else f"{int(r['largest_fragment_size'])}")
        lines.append(f"| {r['surface_energy_j_m2']:g} | {r['velocity_m_s']:g} | {int(r['rotation'])} | "
                     f"{'yes' if r['settled'] else '**no**'} | {1e6 * r['stop_after_contact_s']:.0f} | {before} | "
                     f"{r['regime']} | {frag} | {big} | {int(r['steps'])} | {r['wall_time_s']:.0f} | "
                     f"{str(r['stop_reason']).replace('|', '/')} |")
    # the study's figures (Figs 1, 2, 5, 7, 10, 11, 13), drawn from what has finished
    import shutil

    from agglodem.plotting.study import plot_study

    (out / "figures").mkdir(exist_ok=True)
    drawn = [shutil.copy(path, out / "figures" / path.name) for path in plot_study(args.study_dir)]
    lines += ["", "## Figures", "", "The study's figures from the finished points (`agglodem plot STUDY_DIR`); the "
              "regime map rings each point the cap ended unsettled.", ""]
    lines += [f"![{Path(path).stem}]" + f"(figures/{Path(path).name})" for path in drawn]  # one image each
    findings = ""
    readme = out / "README.md"
    if readme.exists() and "## Findings" in readme.read_text():
        findings = readme.read_text()[readme.read_text().index("## Findings"):]
    readme.write_text("\n".join(lines) + "\n" + ("\n" + findings if findings else ""))
    print(f"{n} points ({n_settled} settled) -> {out}")


if __name__ == "__main__":
    main()
