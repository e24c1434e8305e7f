"""Cost of a window of the benchmark impacts, by Verlet skin and by the window's first step.

    python benchmarks/step_cost.py [--cases 012] [--skins 0.2] [--starts 0] [--steps 2000] [--threads 1]

For each impact of `impact_throughput.py`, one `Simulation` per skin (a fraction of
the smallest radius) is built from the same start; each (skin, start) window is
timed as steps start..start+steps, min of `--rounds` rounds in this one process (the
state goes back to step 0 before each round, bit for bit). Prints µs a step, the
rebuilds in the window and a fingerprint of the final positions and spins: the
skin must not change the results (each listed pair that is not in contact adds
exactly zero), so the fingerprints of one start must agree across skins.

    --skins 0.1 0.15 0.2 0.3      the skin scan of performance.md, round 8
    --starts 0 500                steps 0..2000 against 500..2500: what the timed window costs
"""

import argparse
import hashlib
import sys
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import impact_throughput  # the benchmark's cases and agglomerate

from agglodem.simulation import DEFAULT_SKIN_FRACTION


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", default="012", help="impact_throughput cases to run (default 012)")
    parser.add_argument("--skins", type=float, nargs="+", default=[DEFAULT_SKIN_FRACTION],
                        help=f"Verlet skins, fractions of the smallest radius (default: agglodem's "
                             f"{DEFAULT_SKIN_FRACTION})")
    parser.add_argument("--starts", type=int, nargs="+", default=[0], help="first steps of the timed windows")
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--agglomerate", default=str(impact_throughput.SHARED))
    args = parser.parse_args()
    numba.set_num_threads(args.threads)
    print(f"# {args.threads} thread(s), {args.steps} steps a window, min of {args.rounds} rounds")
    print("gamma_J_m2  V_m_s  skin  start  us_per_step  rebuilds  fingerprint")
    smallest = impact_throughput.load(args.agglomerate, "morton")[1].min()  # radius [m], the skins' unit
    for case in args.cases:
        gamma, velocity, dt = impact_throughput.CASES[int(case)]
        sims = {skin: impact_throughput.impact_simulation(args.agglomerate, "morton", gamma, velocity, dt,
                                                          args.threads, skin=skin * smallest)
                for skin in args.skins}
        starts = {skin: sim.checkpoint_state() for skin, sim in sims.items()}
        for sim in sims.values():
            sim.run_steps(50)  # compile, start the threads
        best, rebuilds, fingerprint = {}, {}, {}
        for _ in range(args.rounds):
            for skin, sim in sims.items():  # interleaved, so that drift of the machine hits all alike
                for first in args.starts:
                    sim.restore_state(*starts[skin])
                    sim.run_steps(first)
                    done_before = sim.n_rebuilds
                    begin = time.perf_counter()
                    sim.run_steps(args.steps)
                    seconds = time.perf_counter() - begin
                    key = (skin, first)
                    best[key] = min(best.get(key, np.inf), seconds)
                    rebuilds[key] = sim.n_rebuilds - done_before
                    fingerprint[key] = hashlib.sha1(sim.positions.tobytes()
                                                    + sim.angular_velocities.tobytes()).hexdigest()[:10]
        for skin, first in best:
            key = (skin, first)
            print(f"{gamma:<10g}  {velocity:<5g}  {skin:<4g}  {first:<5d}  {best[key] / args.steps * 1e6:<11.0f}  "
                  f"{rebuilds[key]:<8d}  {fingerprint[key]}", flush=True)


if __name__ == "__main__":
    main()
