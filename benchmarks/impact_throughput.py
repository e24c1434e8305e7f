"""Impact throughput, agglodem beside LAMMPS, on one packed 5000-primary agglomerate.

Times N steps of the three impacts (gamma = 1, V = 0.2, dt 5.3e-9), (gamma = 0.02,
V = 1, dt 1.1e-9), (gamma = 1e-5, V = 5, dt 1.1e-9) with 1 and 2 numba threads, and,
where `lmp` is installed, the same positions, speed, dt and step count in LAMMPS on 1
and 2 MPI ranks (an input written from the same agglomerate), and prints the ratios.
LAMMPS's JKR breaks bonds at maximum tension and has no peeling: this compares cost,
not physics. Each agglodem measurement runs in its own process (numba's thread pool
is per process); medians of --repeats.

    python benchmarks/impact_throughput.py [--steps 2000] [--repeats 3] [--no-lammps]
        [--order morton|file] [--agglomerate shared/data/agglomerate_5000_lammps.txt]
        [--baseline-src DIR]

--baseline-src DIR also times the agglodem found in DIR (the `src` folder of another
checkout, e.g. `git worktree add /tmp/base COMMIT` and DIR = /tmp/base/src) in the same
invocation, each repeat running the baseline and then this checkout, and prints this
checkout's speed over the baseline's (the check that a change costs no speed).

The agglomerate is placed 0.1 um above the wall and every primary given (0, 0, -V),
gravity on, the SPEC domain (as `agglodem impact`); bonds are those with alpha >= 0.
Both codes are timed over the same steps 0..N from the same start: agglodem runs 500
warm-up steps (numba compilation, thread start-up), goes back to its step-0 state and
then times N steps; LAMMPS's loop time covers its steps 0..N (its setup is not in it).
(Until session 8, agglodem timed steps 500..500+N instead; for N = 2000 that window cost
agglodem 1-3 % less, 2-3 % more and 5 % less than steps 0..N in the three cases, so the
ratios were off by as much, and LAMMPS's own steps 0..2000 cost 6-18 % more than its
500..2500: the window matters, and both codes must share it; docs/performance.md, round 8.) The last column gives each code's
touching contacts per particle at step N (2 x pairs with R_i + R_j - |x_i - x_j| >= 0, per
particle: LAMMPS's compute contact/atom), a check that both carried the same work.

--order morton (default) numbers the primaries along a Z-order curve before both
codes get them (agglodem.neighbours.ordering.spatial_order), as LAMMPS sorts its
own atoms (atom_modify sort, on by default); --order file keeps the file's order
(random insertion order for the shared agglomerate).
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data" / "agglomerate_5000_lammps.txt"
CASES = ((1.0, 0.2, 5.3e-9), (0.02, 1.0, 1.1e-9), (1e-5, 5.0, 1.1e-9))
WARMUP_STEPS = 500


def load(path, order):
    """Positions and radii [m] of the agglomerate file, in the file's order or in Z-order."""
    from lammps_runner import load_agglomerate_txt
    from agglodem.neighbours.ordering import spatial_order

    x, r = load_agglomerate_txt(path)
    if order == "morton":
        o = spatial_order(x)
        x, r = x[o], r[o]
    return x, r


def impact_simulation(path, order, gamma, velocity, dt, threads, **options):
    """The benchmark's impact at step 0: the agglomerate 0.1 um above the wall, all at (0, 0, -V) [m/s].

    gamma [J/m^2], dt [s]; `options` go to `Simulation` (e.g. skin [m]).
    """
    import agglodem
    from agglodem.simulation import DomainBox

    x, r = load(path, order)
    x = x - x.mean(axis=0)
    x[:, 2] += 1e-7 - (x[:, 2] - r).min()
    v = np.zeros_like(x)
    v[:, 2] = -velocity
    return agglodem.Simulation(x, r, v, agglodem.Material(surface_energy=gamma), dt=dt, threads=threads,
                               domain=DomainBox.around((0.0, 0.0)), **options)


def agglodem_rate(path, order, gamma, velocity, dt, steps, threads):
    """particle-steps/s of impact steps 0..`steps`, timed after a warm-up (one process, `threads`)."""
    import time

    sim = impact_simulation(path, order, gamma, velocity, dt, threads)
    start_state = sim.checkpoint_state()
    sim.run_steps(WARMUP_STEPS)  # compiles the kernels and starts the threads
    sim.restore_state(*start_state)  # bit for bit back to step 0: the window LAMMPS times
    start = time.perf_counter()
    sim.run_steps(steps)
    elapsed = time.perf_counter() - start
    return {"particle_steps_per_s": len(sim.radii) * steps / elapsed, "seconds": elapsed, "rebuilds": sim.n_rebuilds,
            "bonds": int(len(sim.bonds()["i"])), "contacts_per_particle": touching_per_particle(sim)}


def touching_per_particle(sim):
    """2 x (listed pairs of active particles with R_i + R_j - |x_i - x_j| >= 0) / N, as LAMMPS's contact/atom."""
    i, j = sim.pair_i, sim.pair_j
    gap = np.linalg.norm(sim.positions[j] - sim.positions[i], axis=1) - sim.radii[i] - sim.radii[j]
    touching = (gap <= 0.0) & sim.active[i] & sim.active[j]
    return 2.0 * int(touching.sum()) / len(sim.radii)


def lammps_rate(path, order, gamma, velocity, dt, steps, ranks, repeats, workdir):
    from lammps_runner import run_lammps_median, write_lammps_case

    x, r = load(path, order)
    directory = Path(workdir) / f"g{gamma:g}_v{velocity:g}"
    write_lammps_case(directory, x, r, surface_energy=gamma, velocity=velocity, dt=dt, n_steps=steps)
    return run_lammps_median(directory, ranks, repeats=repeats)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agglomerate", default=str(SHARED))
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--no-lammps", action="store_true")
    parser.add_argument("--order", choices=("morton", "file"), default="morton",
                        help="particle numbering given to both codes (default: Z-order)")
    parser.add_argument("--baseline-src", default=None,
                        help="also time the agglodem of this src folder, interleaved, and print the ratio")
    parser.add_argument("--child", nargs=5, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        gamma, velocity, dt, steps, threads = args.child
        print(json.dumps(agglodem_rate(args.agglomerate, args.order, float(gamma), float(velocity), float(dt),
                                       int(steps), int(threads))))
        return
    from lammps_runner import find_lammps, lammps_version

    exe = None if args.no_lammps else find_lammps()
    print(f"# {args.steps} steps per run, median of {args.repeats}; load average {os.getloadavg()[0]:.2f}; "
          f"LAMMPS: {lammps_version(exe) if exe else 'not used'}; particle order: {args.order}")
    if args.baseline_src:
        print(f"# baseline: the agglodem in {args.baseline_src}, timed before this checkout in each repeat")
    print("gamma_J_m2  V_m_s  dt_s     cores  agglodem_pps  lammps_pps  ratio  contacts_per_particle_at_N"
          + ("  baseline_pps  vs_baseline" if args.baseline_src else ""))
    workdir = tempfile.mkdtemp(prefix="agglodem-bench-")
    for gamma, velocity, dt in CASES:
        for cores in args.threads:
            rates, base_rates, contacts = [], [], None
            child = [sys.executable, __file__, "--agglomerate", args.agglomerate, "--order", args.order,
                     "--child", str(gamma), str(velocity), str(dt), str(args.steps), str(cores)]
            for _ in range(args.repeats):
                if args.baseline_src:
                    env = {**os.environ, "PYTHONPATH": args.baseline_src}
                    out = subprocess.run(child, check=True, capture_output=True, text=True, env=env).stdout
                    base_rates.append(json.loads(out.strip().splitlines()[-1])["particle_steps_per_s"])
                out = subprocess.run(child, check=True, capture_output=True, text=True).stdout
                run = json.loads(out.strip().splitlines()[-1])
                rates.append(run["particle_steps_per_s"])
                contacts = run["contacts_per_particle"]
            ours = statistics.median(rates)
            vs_base = ""
            if base_rates:
                base = statistics.median(base_rates)
                vs_base = f"  {base:<12.3e}  {ours / base:.3f}"
            theirs, their_contacts = None, None
            if exe:
                lammps = lammps_rate(args.agglomerate, args.order, gamma, velocity, dt, args.steps, cores,
                                     args.repeats, workdir)
                theirs, their_contacts = lammps["particle_steps_per_s"], lammps["last_thermo"].get("c_cnav")
            ratio = f"{ours / theirs:.2f}" if theirs else "-"
            print(f"{gamma:<10g}  {velocity:<5g}  {dt:<7.2g}  {cores:<5d}  {ours:<12.3e}  "
                  f"{(f'{theirs:.3e}' if theirs else '-'):<10}  {ratio:<5}  "
                  f"{contacts:.2f} / {(f'{their_contacts:.2f}' if their_contacts is not None else '-')}{vs_base}",
                  flush=True)
    print(f"# load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
