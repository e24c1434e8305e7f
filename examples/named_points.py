"""The named points of the paper (docs/model.md#the-study) at full scale (5000 primaries), beside the paper.

    python examples/named_points.py --family DIR [--output runs/named] [--threads 2]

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


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--family", required=True)
    parser.add_argument("--output", default="runs/named")
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--doc", default=str(Path(__file__).resolve().parents[1] / "docs" / "named_points.md"))
    parser.add_argument("--only", type=int, nargs="*", default=None, help="indices of POINTS to run")
    args = parser.parse_args()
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
