"""Impacts with the Table 2 step beside the adaptive step: outcome, steps and wall time of each.

    python benchmarks/adaptive_steps.py                      # the 60-primary golden agglomerates
    python benchmarks/adaptive_steps.py --agglomerate AGG.h5 --velocity 1 3 5 --end-time 100e-6

Without --agglomerate it runs the three cases of docs/performance.md (round 11) on the golden
agglomerates of tests/data/golden/ (gamma = 0.02 at 1 and 0.2 m/s, gamma = 1e-5 at 5 m/s), to
steady state. Each run in this process, one after the other, one numba thread unless --threads.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

GOLDEN = Path(__file__).resolve().parent.parent / "tests" / "data" / "golden"
DEFAULT_CASES = ((GOLDEN / "build_g0.02.h5", 1.0), (GOLDEN / "build_g1e-05.h5", 5.0), (GOLDEN / "build_g0.02.h5", 0.2))
KEYS = ("regime", "settled", "n_fragments", "largest_fragment_size", "damage_ratio", "coefficient_of_restitution",
        "steps", "simulated_time_s", "dt_mean_s", "dt_max_s", "wall_time_s", "stop_reason")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agglomerate", type=Path, default=None)
    parser.add_argument("--velocity", type=float, nargs="+", default=None, help="m/s (with --agglomerate)")
    parser.add_argument("--end-time", type=float, default=None, help="a fixed end [s] from release (default: steady state)")
    parser.add_argument("--rotation-seed", type=int, default=None)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    import agglodem

    cases = DEFAULT_CASES if args.agglomerate is None else [(args.agglomerate, v) for v in args.velocity or (1.0,)]
    for path, velocity in cases:
        agg = agglodem.load_agglomerate(path)
        row = {"agglomerate": path.name, "gamma_j_m2": agg.surface_energy, "velocity_m_s": velocity}
        for time_step in ("table2", "adaptive"):
            s = agglodem.impact(agg, velocity, time_step=time_step, end_time=args.end_time,
                                rotation_seed=args.rotation_seed, threads=args.threads).summary
            row[time_step] = {k: s[k] for k in KEYS}
        row["step_ratio"] = row["table2"]["steps"] / row["adaptive"]["steps"]
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
