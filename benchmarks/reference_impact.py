"""Reference impacts for checking that speed work keeps the physics bit for bit.

    python benchmarks/reference_impact.py build DIR      # two 300-primary agglomerates (seed 3)
    python benchmarks/reference_impact.py run DIR/NAME   # impacts of DIR's agglomerates into DIR/NAME
    python benchmarks/reference_impact.py compare DIR/A DIR/B

`run` impacts gamma = 1e-5 J/m^2 at 5 m/s (shattering, particles leave the domain) and
gamma = 0.02 J/m^2 at 1 m/s, 150 us each, no early stop, one thread. Build once, then
`run` with each version of the code (e.g. a `git worktree` of the older commit on
PYTHONPATH) and `compare`: every time series and every snapshot array must be equal
(summary fields other than timings too); differences are listed.
"""

import argparse
import glob
import json
import os
import sys
from pathlib import Path

import numpy as np

CASES = ((1e-5, 5.0), (0.02, 1.0))
TIMING_KEYS = {"wall_time_s", "particle_steps_per_s", "agglodem_version"}


def build(folder):
    import agglodem

    Path(folder).mkdir(parents=True, exist_ok=True)
    for agg in agglodem.build_agglomerate(300, surface_energy=[g for g, _ in CASES], seed=3, threads=1):
        agg.save(Path(folder) / f"agg_{agg.surface_energy:g}.h5")


def run(out):
    import agglodem

    base = Path(out).resolve().parent
    for gamma, velocity in CASES:
        agg = agglodem.load_agglomerate(base / f"agg_{gamma:g}.h5")
        agglodem.impact(agg, velocity, threads=1, end_time=150e-6, early_stop=False,
                        output=Path(out) / f"g{gamma:g}_v{velocity:g}", overwrite=True)
        print(f"gamma {gamma:g}, V {velocity:g}: done", flush=True)


def _h5_differences(path_a, path_b):
    import h5py

    out = []
    with h5py.File(path_a) as fa, h5py.File(path_b) as fb:
        def walk(group, prefix=""):
            for key in group:
                name = prefix + key
                if isinstance(group[key], h5py.Dataset):
                    x, y = group[key][()], fb[name][()]
                    if x.shape != y.shape or not np.array_equal(x, y, equal_nan=True):
                        out.append(name)
                else:
                    walk(group[key], name + "/")
        walk(fa)
    return out


def compare(a, b):
    same = True
    for run_dir in sorted(os.listdir(a)):
        sa = json.loads((Path(a) / run_dir / "summary.json").read_text())
        sb = json.loads((Path(b) / run_dir / "summary.json").read_text())
        diff = {k: (sa[k], sb.get(k)) for k in sa if k not in TIMING_KEYS and sa[k] != sb.get(k)}
        series = _h5_differences(Path(a) / run_dir / "timeseries.h5", Path(b) / run_dir / "timeseries.h5")
        snaps = [p for p in sorted(glob.glob(str(Path(a) / run_dir / "snapshots" / "*.h5")))
                 if _h5_differences(p, p.replace(str(a), str(b), 1))]
        same &= not (diff or series or snaps)
        print(f"{run_dir}: summary {diff or 'equal'}; time series {series or 'equal'}; "
              f"snapshots {[Path(p).name for p in snaps] or 'equal'}")
    return same


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=["build", "run", "compare"])
    parser.add_argument("paths", nargs="+")
    args = parser.parse_args()
    if args.action == "build":
        build(args.paths[0])
    elif args.action == "run":
        run(args.paths[0])
    else:
        sys.exit(0 if compare(*args.paths[:2]) else 1)


if __name__ == "__main__":
    main()
