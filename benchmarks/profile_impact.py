"""Where an impact's time goes: neighbour search, pair forces, integration, measurements, output.

    python benchmarks/profile_impact.py AGGLOMERATE.h5 --velocity 1 [--steps 5000]

Runs the first `--steps` steps of `agglodem.impact` on one thread with the step loop
driven from Python, kernel by kernel, so that each kernel can be timed (the kernels
are the production ones; only the loop around them moves to Python, which adds a
little call overhead to every share). Measurements (the SPEC 9 sample and the
tracker) and output (snapshots, checkpoints) are timed around the run's own methods.
"""

import argparse
import time
from collections import defaultdict

import numba
import numpy as np

import agglodem
from agglodem.integrate import stepper
from agglodem.setups.impact import ImpactRun, ImpactSettings


def profiled_advance(sim, timers):
    """A replacement for Simulation._advance that times each kernel."""

    def advance(n_steps):
        params, consts = sim._pair_params(), sim._constants()
        for _ in range(n_steps):
            t0 = time.perf_counter()
            stale = stepper.kick_drift(sim.positions, sim.velocities, sim.angular_velocities, sim.acc, sim.ang_acc,
                                       sim.active, sim._ref_positions, sim.dt, 0.5 * sim.skin)
            stepper.leave_domain(sim.positions, sim.velocities, sim.active, sim._domain(), sim.step + 1,
                                 sim.exit_step, sim.exit_velocity)
            t1 = time.perf_counter()
            timers["integration"] += t1 - t0
            if stale:
                sim._rebuild()
                t2 = time.perf_counter()
                timers["neighbour search"] += t2 - t1
                t1 = t2
            n_pairs = sim.pair_i.shape[0]
            pair_force, torque_i, torque_j = np.zeros((n_pairs, 3)), np.zeros((n_pairs, 3)), np.zeros((n_pairs, 3))
            stepper.pair_forces(sim.positions, sim.velocities, sim.angular_velocities, sim.radii, sim.masses,
                                sim.active, sim.pair_i, sim.pair_j, sim.pair_hf, sim.pair_hi, pair_force, torque_i,
                                torque_j, sim.dt, params, sim._flags, consts)
            t2 = time.perf_counter()
            timers["pair forces"] += t2 - t1
            stepper.gather_kick(sim.positions, sim.velocities, sim.angular_velocities, sim.acc, sim.ang_acc,
                                sim.radii, sim.masses, sim.inertias, sim.active, sim._csr_start, sim._csr_entries,
                                pair_force, torque_i, torque_j, sim.wall_hf, sim.wall_hi,
                                sim.wall_force_per_particle, sim.dt, sim._wall_params, sim._flags, sim.wall,
                                sim._body(), consts, True)
            timers["integration (wall, body forces, kick)"] += time.perf_counter() - t2
            sim.step += 1
        sim.time = sim.step * sim.dt

    return advance


def timed(method, timers, name):
    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return method(*args, **kwargs)
        finally:
            timers[name] += time.perf_counter() - t0

    return wrapper


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("agglomerate")
    parser.add_argument("--velocity", type=float, default=1.0)
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--checkpoint-interval", type=float, default=10.0, help="wall seconds between checkpoints")
    args = parser.parse_args()
    numba.set_num_threads(1)
    agg = agglodem.load_agglomerate(args.agglomerate)
    warm = ImpactRun(agg, ImpactSettings(velocity=args.velocity, end_time=1e-6, threads=1))
    warm.run()  # compile everything first
    timers = defaultdict(float)
    settings = ImpactSettings(velocity=args.velocity, threads=1, checkpoint_interval=args.checkpoint_interval)
    import tempfile

    run = ImpactRun(agg, settings, tempfile.mkdtemp(prefix="agglodem-profile-"))
    run.prepare_output()
    run.total_steps = args.steps
    run.sim._advance = profiled_advance(run.sim, timers)
    run._sample = timed(run._sample, timers, "measurements")
    run._snapshot = timed(run._snapshot, timers, "output (snapshots)")
    run.write_checkpoint = timed(run.write_checkpoint, timers, "output (checkpoints)")
    start = time.perf_counter()
    run.run()
    total = time.perf_counter() - start
    print(f"{args.steps} steps of {agg.n_particles} primaries at V = {args.velocity} m/s, gamma = "
          f"{agg.surface_energy:g} J/m^2: {total:.2f} s ({agg.n_particles * args.steps / total:.3e} particle-steps/s)")
    print(f"(a checkpoint every {args.checkpoint_interval:g} s of wall time; `agglodem impact` defaults to 120 s)")
    for name, seconds in sorted(timers.items(), key=lambda kv: -kv[1]):
        print(f"  {name:40s} {seconds:8.3f} s  {100 * seconds / total:5.1f} %")
    other = total - sum(timers.values())
    print(f"  {'other (Python loop, finish)':40s} {other:8.3f} s  {100 * other / total:5.1f} %")


if __name__ == "__main__":
    main()
