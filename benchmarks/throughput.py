"""Throughput of the force loop: a dense 5000-sphere JKR cluster (issue: core engine).

A packed cluster of 5 um spheres (the shared LAMMPS-made agglomerate, or any
agglomerate file), gamma = 0.02 J/m^2, dt = 1.1e-9 s (the paper's step at
V > 0.5 m/s), no wall, no gravity, every sphere given the same small random
velocity perturbation so that contacts load and unload. Reports particle-steps
per second for 1 and 2 numba threads, median of repeats, each in its own process
(numba fixes the thread pool per process).

    python benchmarks/throughput.py [--steps 2000] [--repeats 3] [--threads 1 2]
"""

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data" / "agglomerate_5000_lammps.txt"


def load_cluster(path=SHARED):
    data = np.loadtxt(path)
    return data[:, 1:4].copy(), data[:, 4].copy()


def measure(steps, threads, surface_energy=0.02, dt=1.1e-9, seed=0):
    import numba

    from agglodem import Material
    from agglodem.simulation import Simulation

    numba.set_num_threads(threads)
    x, r = load_cluster()
    rng = np.random.default_rng(seed)
    v = rng.normal(0.0, 0.05, x.shape)  # 5 cm/s thermal-like motion: contacts keep changing
    sim = Simulation(x, r, v, Material(surface_energy=surface_energy), wall=False, gravity=False, dt=dt,
                     threads=threads)
    sim.run_steps(200)  # compile and settle
    rebuilds = sim.n_rebuilds
    start = time.perf_counter()
    sim.run_steps(steps)
    elapsed = time.perf_counter() - start
    return {"threads": threads, "steps": steps, "particles": len(r), "seconds": elapsed,
            "particle_steps_per_s": len(r) * steps / elapsed, "bonds": int(len(sim.bonds()["i"])),
            "rebuilds": sim.n_rebuilds - rebuilds}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--child", type=int, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child is not None:
        print(json.dumps(measure(args.steps, args.child)))
        return
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    for threads in args.threads:
        runs = []
        for _ in range(args.repeats):
            out = subprocess.run([sys.executable, __file__, "--steps", str(args.steps), "--child", str(threads)],
                                 check=True, capture_output=True, text=True).stdout
            runs.append(json.loads(out.strip().splitlines()[-1]))
        rates = sorted(r["particle_steps_per_s"] for r in runs)
        med = rates[len(rates) // 2]
        print(f"{threads} thread(s): {med:.3e} particle-steps/s (median of {len(rates)}; "
              f"min {rates[0]:.3e}, max {rates[-1]:.3e}); bonds {runs[0]['bonds']}, "
              f"rebuilds {runs[0]['rebuilds']} in {args.steps} steps")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
