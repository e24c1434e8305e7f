"""The named points of the paper (docs/model.md#the-study) at full scale (5000 primaries), beside the paper.

    python examples/named_points.py --family DIR [--output runs/named] [--threads 2]
    python examples/named_points.py --study STUDY_DIR

--study: read the seven points from a steady-state study folder (`agglodem study --preset
default`) and write them, beside their regime at 200 us, as the first section of the doc.

DIR holds the family made by
    agglodem build --particles 5000 --surface-energy 1e-7 4e-5 0.02 1 --seed 0 --output DIR
(one file per gamma, named gamma_<gamma>.h5). Each point is one `agglodem.impact`
run folder; finished points are reused (resume), so the script can be stopped and rerun.
Writes the table of docs/named_points.md (regime, fragments, broken-off fraction, COR,
damage ratio and wall time beside what the paper reports); the doc's hand-written
"## Findings" section is kept.
"""

import argparse
import json
import time
from pathlib import Path

import agglodem

#: (gamma [J/m^2], V [m/s], what the paper reports): docs/model.md#the-study and the paper's section 3.
POINTS = [
    (1.0, 0.2, "rebound (Figs 3, 5)"),
    (1.0, 5.0, "rebound, lower COR (Figs 4, 5)"),
    (0.02, 0.02, "vibration (Fig 6)"),
    (0.02, 1.0, "fragmentation, about 11 fragments (Figs 2a, 8)"),
    (0.02, 5.0, "fragmentation, more and smaller fragments (Fig 2c)"),
    (4e-5, 0.2, "pancaking (Fig 12)"),
    (1e-7, 5.0, "shattering (Fig 1)"),
]


#: The heading of the hand-written part of the doc, kept when the table is remade.
FINDINGS = "## Findings"


def family_file(folder, gamma):
    from agglodem.cli.build import family_file_name

    path = Path(folder) / family_file_name(gamma)
    if not path.exists():
        raise SystemExit(f"no agglomerate for gamma = {gamma:g} in {folder} (expected {path.name})")
    return path


#: The heading of the steady-state section that `--study` writes (kept when the 200 us table is remade).
STEADY = "## At steady state"


def steady_state_section(study_dir, snapshot_csv):
    """The named points read from a steady-state study folder (orientation 0 of each grid point),
    beside their regime at 200 us after contact (`snapshot_csv`: the 200 us study's results.csv)."""
    import pandas as pd

    from agglodem.sweeps import load_study
    from agglodem.sweeps.study_folder import read_point_summary

    study = load_study(preset="default")  # not the folder's study.toml: a subset may have run there last
    points = {(p.surface_energy, p.velocity): p for p in study.points() if p.rotation == 0}
    snap = pd.read_csv(snapshot_csv)
    snap = snap[snap["rotation"] == 0].set_index(["surface_energy_j_m2", "velocity_m_s"])
    rows, done = [], 0
    for gamma, velocity, paper in POINTS:
        p = points.get((gamma, velocity))
        s = read_point_summary(Path(study_dir), p) if p is not None else None
        before = snap["regime"].get((gamma, velocity), "–")
        if s is None:
            rows.append(f"| {gamma:g} | {velocity:g} | not finished | | | {before} | | | | | | | {paper} |")
            continue
        done += 1
        cor = "—" if s.get("coefficient_of_restitution") is None else f"{s['coefficient_of_restitution']:.3f}"
        stop = 1e6 * (s["simulated_time_s"] - s["first_contact_time_s"])
        rows.append(
            f"| {gamma:g} | {velocity:g} | {'yes' if s['settled'] else '**no** (cap)'} | {stop:.0f} | "
            f"{str(s['stop_reason']).split(':')[0]} | {before} | **{s['regime']}** | {s['n_fragments']} | "
            f"{s['broken_off_fraction']:.3f} | {cor} | {s['damage_ratio']:.3f} | {s['wall_time_s']:.0f} | {paper} |")
    partial = f" (partial: {done} of {len(POINTS)} finished)" if done < len(POINTS) else ""
    return "\n".join([
        f"{STEADY}{partial}", "",
        f"The same seven impacts in the steady-state default study (`{Path(study_dir).resolve().name}`,"
        " orientation 0 of each grid point, 5000 primaries, Table 2 steps; a run ends when its outcome is "
        "settled or at the cap max(1 ms, 4 D/V) after the first contact, docs/model.md#impact-runs), beside "
        "the regime of the same point at 200 µs (docs/regime-map-200us/). Made by `python examples/named_points.py "
        "--study STUDY_DIR`; wall time one numba thread per point.", "",
        "| γ (J/m²) | V (m/s) | settled | stop after contact (µs) | stop rule | regime at 200 µs | at steady state "
        "| fragments | broken-off fraction | COR | damage ratio | wall time (s) | paper |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|", *rows, ""])


def write_steady_section(doc, section):
    """Put `section` first under the page title, in place of an earlier one."""
    text = doc.read_text()
    title, _, rest = text.partition("\n\n")
    if STEADY in rest:
        start = rest.index(STEADY)
        end = rest.find("\n## ", start + 1)
        rest = rest[:start] + rest[end + 1 if end >= 0 else len(rest):]
    doc.write_text(f"{title}\n\n{section}\n{rest}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--family", help="the family folder (runs the 200 us points)")
    parser.add_argument("--study", help="a steady-state study folder: write its named points (runs nothing)")
    parser.add_argument("--snapshot", default=str(Path(__file__).resolve().parents[1] / "docs" / "regime-map"
                                                  / "results.csv"))
    parser.add_argument("--output", default="runs/named")
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--doc", default=str(Path(__file__).resolve().parents[1] / "docs" / "named_points.md"))
    parser.add_argument("--only", type=int, nargs="*", default=None, help="indices of POINTS to run")
    args = parser.parse_args()
    if args.study:
        write_steady_section(Path(args.doc), steady_state_section(args.study, args.snapshot))
        print(f"wrote the steady-state section of {args.doc}")
        return
    if not args.family:
        parser.error("give --family (run the points) or --study (read them from a study)")
    rows = []
    for k, (gamma, velocity, paper) in enumerate(POINTS):
        if args.only is not None and k not in args.only:
            continue
        out = Path(args.output) / f"g{gamma:g}_v{velocity:g}"
        start = time.monotonic()
        result = agglodem.impact(family_file(args.family, gamma), velocity, output=out, resume=True,
                                 progress=True, threads=args.threads)
        s = result.summary
        print(f"gamma {gamma:g}, V {velocity:g}: {s['regime']} ({time.monotonic() - start:.0f} s)", flush=True)
        rows.append((gamma, velocity, paper, s))
    lines = [
        "# The paper's named points at full scale",
        "",
        "## At 200 µs after contact (the earlier default end)",
        "",
        "5000 primaries, one packing per family (`agglodem build --particles 5000 --surface-energy 1e-7 4e-5 "
        "0.02 1 --seed 0`), default impact settings (Table 2 time steps, end 200 us after first contact or "
        "the early stop). Made by `python examples/named_points.py`; wall time is that of each run as it "
        f"ran ({args.threads or 'default'} numba thread(s) per point).",
        "",
        "| γ (J/m²) | V (m/s) | regime | fragments | broken-off fraction | COR | damage ratio | bond breaks | "
        "simulated (µs) | wall time (s) | paper |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for gamma, velocity, paper, s in rows:
        cor = "—" if s["coefficient_of_restitution"] is None else f"{s['coefficient_of_restitution']:.3f}"
        lines.append(
            f"| {gamma:g} | {velocity:g} | {s['regime']} | {s['n_fragments']} | {s['broken_off_fraction']:.3f} | "
            f"{cor} | {s['damage_ratio']:.3f} | {s['bond_break_events']} | {s['simulated_time_s'] * 1e6:.1f} | "
            f"{s['wall_time_s']:.0f} | {paper} |")
    doc = Path(args.doc)
    # hand-written findings below the table are kept when the table is remade
    kept = doc.read_text().partition(FINDINGS)[2] if doc.exists() else ""
    doc.write_text("\n".join(lines) + "\n" + (f"\n{FINDINGS}{kept}" if kept else ""))
    print(json.dumps([r[3] for r in rows], indent=1))


if __name__ == "__main__":
    main()
