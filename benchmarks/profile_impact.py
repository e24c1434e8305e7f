"""Where an impact's time goes: neighbour search, pair forces, integration, measurements, output.

    python benchmarks/profile_impact.py AGGLOMERATE.h5 --velocity 1 [--steps 20000] [--threads 1]

Runs the first `--steps` steps of `agglodem.impact` as in production, timing the
engine (`Simulation._advance`, the compiled step loop), the measurements (the SPEC 9
sample and the tracker) and the output (snapshots, checkpoints) around the run's own
methods. The engine's time is then split by kernel: in the state the run reached,
each kernel is timed in a compiled loop (no Python call overhead) and charged with
the number of calls the run made (one per step; one per list rebuild for the
neighbour search); the engine's measured time is split in proportion (timed alone,
kernels run with warm caches, so their sum differs from the engine's time; the ratio
is printed).
"""

import argparse
import tempfile
import time
from collections import defaultdict

import numba
import numpy as np
from numba import njit

import agglodem
from agglodem.integrate import stepper
from agglodem.setups.impact import ImpactRun, ImpactSettings


@njit
def _repeat_gather_kick_drift(n, x, v, w, a, aa, m, inertia, active, start, entries, terms, wall_terms, wf, dt, body,
                              ref, half_skin, domain, exit_step, exit_velocity):
    for _ in range(n):
        stepper.gather_kick_drift(x, v, w, a, aa, m, inertia, active, start, entries, terms, wall_terms, wf, dt, body,
                                  ref, half_skin, domain, 0, exit_step, exit_velocity)


@njit
def _repeat_contact_forces(n, x, v, w, r, m, active, pi, pj, hf, hi, terms, walls, whf, whi, wall_terms, dt,
                           params, flags, consts):
    for _ in range(n):
        stepper.contact_forces(x, v, w, r, m, active, pi, pj, hf, hi, terms, walls, whf, whi, wall_terms, dt,
                               params, flags, consts)


@njit
def _repeat_rebuild(n, x, r, active, ref, skin, pi, pj, hf, hi):
    for _ in range(n):
        stepper.rebuild(x, r, active, ref, skin, pi, pj, hf, hi)


def kernel_seconds(sim, repeats):
    """Seconds per call of each kernel, in the simulation's current state (state is copied)."""
    x, v, w = sim.positions.copy(), sim.velocities.copy(), sim.angular_velocities.copy()
    a, aa, ref = sim.acc.copy(), sim.ang_acc.copy(), sim._ref_positions.copy()
    hf, hi, whf, whi = sim.pair_hf.copy(), sim.pair_hi.copy(), sim.wall_hf.copy(), sim.wall_hi.copy()
    n_pairs = sim.pair_i.shape[0]
    terms = np.zeros((n_pairs, stepper.N_PAIR_TERMS))
    wall_terms = np.zeros((sim._wall_table.point.shape[0] * x.shape[0], stepper.N_WALL_TERMS))
    active = sim.active.copy()
    exit_step, exit_velocity = sim.exit_step.copy(), sim.exit_velocity.copy()
    wf = np.zeros_like(x)
    table, consts = sim._contact_table(), sim._constants()  # the pair types' parameters
    # dt = 0 keeps the kicks from moving the copied state far from the run's state
    # the step's two parallel regions, as `stepper.advance` runs them (its first kick of a call
    # and last gather are one step of many)
    calls = {
        "contact forces (pairs and wall)": lambda n: _repeat_contact_forces(
            n, x, v, w, sim.radii, sim.masses, sim.active, sim.pair_i, sim.pair_j, hf, hi, terms,
            sim._wall_table, whf, whi, wall_terms, sim.dt, table, sim._flags, consts),
        "integration (gather, kicks, drift, domain exits)": lambda n: _repeat_gather_kick_drift(
            n, x, v, w, a, aa, sim.masses, sim.inertias, active, sim._csr_start, sim._csr_entries, terms,
            wall_terms, wf, 0.0, sim._body(), ref, 0.5 * sim.skin, sim._domain(), exit_step, exit_velocity),
        "neighbour search (per rebuild)": lambda n: _repeat_rebuild(
            n, x, sim.radii, sim.active, ref, sim.skin, sim.pair_i, sim.pair_j, sim.pair_hf.copy(),
            sim.pair_hi.copy()),
    }
    out = {}
    for name, call in calls.items():
        n = max(1, repeats // 20) if name.startswith("neighbour") else repeats
        call(1)  # compile
        start = time.perf_counter()
        call(n)
        out[name] = (time.perf_counter() - start) / n
    return out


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
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--checkpoint-interval", type=float, default=120.0, help="wall seconds between checkpoints")
    args = parser.parse_args()
    numba.set_num_threads(args.threads)
    agg = agglodem.load_agglomerate(args.agglomerate)
    ImpactRun(agg, ImpactSettings(velocity=args.velocity, threads=args.threads)).sim.run_steps(10)  # compile
    timers = defaultdict(float)
    settings = ImpactSettings(velocity=args.velocity, threads=args.threads,
                              checkpoint_interval=args.checkpoint_interval)
    run = ImpactRun(agg, settings, tempfile.mkdtemp(prefix="agglodem-profile-"))
    run.prepare_output()
    run.total_steps = args.steps
    sim = run.sim
    builds = sim.n_rebuilds
    sim._advance = timed(sim._advance, timers, "engine")
    run._sample = timed(run._sample, timers, "measurements (samples, tracker)")
    run.frames.observe = timed(run.frames.observe, timers, "output (frames)")
    run.frames.finish = timed(run.frames.finish, timers, "output (frames)")
    run.write_checkpoint = timed(run.write_checkpoint, timers, "output (checkpoints)")
    start = time.perf_counter()
    run.run()
    total = time.perf_counter() - start
    steps, rebuilds = sim.step, sim.n_rebuilds - builds
    per_call = kernel_seconds(sim, repeats=200)
    engine = timers.pop("engine")
    isolated = {name: seconds * (rebuilds if name.startswith("neighbour") else steps)
                for name, seconds in per_call.items()}
    # kernels timed alone run with warm caches and other timing noise: split the engine's
    # measured time in proportion to them rather than trusting their sum
    scale = engine / sum(isolated.values())
    shares = {name: seconds * scale for name, seconds in isolated.items()}
    shares.update(timers)
    shares["other (Python, finish)"] = max(total - engine - sum(timers.values()), 0.0)
    print(f"{steps} steps of {agg.n_particles} primaries at V = {args.velocity} m/s, gamma = "
          f"{agg.surface_energy:g} J/m^2, dt = {sim.dt:.3g} s, {args.threads} thread(s): {total:.2f} s "
          f"({agg.n_particles * steps / total:.3e} particle-steps/s); {rebuilds} list rebuilds, "
          f"{sim.pair_i.shape[0]} listed pairs at the end")
    print(f"(a checkpoint every {args.checkpoint_interval:g} s of wall time, as `agglodem impact`; "
          f"a sample every {settings.sample_interval:g} s of simulated time)")
    for name, seconds in sorted(shares.items(), key=lambda kv: -kv[1]):
        print(f"  {name:50s} {seconds:8.3f} s  {100 * seconds / total:5.1f} %")
    print(f"  (engine {engine:.3f} s, split by kernel costs timed alone; their sum was {1 / scale:.2f} x the engine)")
    for name, seconds in per_call.items():
        print(f"  per call, alone: {name:50s} {seconds * 1e6:9.1f} us")


if __name__ == "__main__":
    main()
