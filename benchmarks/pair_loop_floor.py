"""The pair loop beside its floor: the same pairs, reads and writes, with a trivial contact law.

    python benchmarks/pair_loop_floor.py [--cases 012] [--steps 1000] [--calls 100] [--threads 1]

For each impact of `impact_throughput.py` (cases 0, 1, 2), runs `--steps` steps from
the start, then times on that state, min of 5 rounds of `--calls` calls each:
- agglodem's pair loop (`stepper.pair_forces`: JKR after Thornton & Yin, the SPEC 4
  tangential state machine, damping);
- a floor loop over the same listed pairs that reads and writes what any contact law
  with tangential history must (positions, velocities and spins of both particles,
  the bond flag, the history row's spring force and direction, the pair's row of
  force and torques), with a linear normal spring and a linear tangential increment
  in place of the law.
The difference is what the contact law itself costs. Each timed call starts from the
same history, so both loops see the same contacts. Then whole steps are timed from that
state (`run_steps(--calls)`, min of 5, back to the state before each), and the step with
the floor loop in place of the pair loop is estimated as step - law. A benchmark ratio
R to LAMMPS becomes R x step / floor_step with a free contact law. Attribution only:
the floor is not physics.
"""

import argparse
import math
import sys
import time
from pathlib import Path

import numba
import numpy as np
from numba import njit, prange

sys.path.insert(0, str(Path(__file__).resolve().parent))
import impact_throughput  # the benchmark's cases and agglomerate

from agglodem.integrate import stepper
from agglodem.physics.contact.history import BONDED, FT_X, FT_Y, FT_Z, U_X, U_Y, U_Z


@njit(parallel=True, nogil=True, error_model="numpy")
def floor_pair_forces(positions, velocities, omegas, radii, active, pair_i, pair_j, hf, hi, terms,
                      normal_stiffness, tangential_stiffness, dt):
    """pair_forces' memory traffic with a linear law: k_n [N/m] x overlap, F_t -= k_t [N/m] x v_t dt."""
    for p in prange(pair_i.shape[0]):
        i = pair_i[p]
        j = pair_j[p]
        touching = False
        if active[i] and active[j]:
            dx = positions[j, 0] - positions[i, 0]
            dy = positions[j, 1] - positions[i, 1]
            dz = positions[j, 2] - positions[i, 2]
            dist = math.sqrt(dx * dx + dy * dy + dz * dz)
            overlap = radii[i] + radii[j] - dist
            touching = hi[p, BONDED] != 0 or overlap >= 0.0
        if not touching:
            for c in range(stepper.N_PAIR_TERMS):
                terms[p, c] = 0.0
            continue
        nx, ny, nz = dx / dist, dy / dist, dz / dist
        li = radii[i] - 0.5 * overlap
        lj = radii[j] - 0.5 * overlap
        wx = li * omegas[i, 0] + lj * omegas[j, 0]
        wy = li * omegas[i, 1] + lj * omegas[j, 1]
        wz = li * omegas[i, 2] + lj * omegas[j, 2]
        vx = velocities[i, 0] - velocities[j, 0] + wy * nz - wz * ny
        vy = velocities[i, 1] - velocities[j, 1] + wz * nx - wx * nz
        vz = velocities[i, 2] - velocities[j, 2] + wx * ny - wy * nx
        vn = vx * nx + vy * ny + vz * nz
        # the direction u is read as the SPEC 4 step reads it; 0 x u keeps the read
        tx = hf[p, FT_X] - tangential_stiffness * dt * (vx - vn * nx) + 0.0 * hf[p, U_X]
        ty = hf[p, FT_Y] - tangential_stiffness * dt * (vy - vn * ny) + 0.0 * hf[p, U_Y]
        tz = hf[p, FT_Z] - tangential_stiffness * dt * (vz - vn * nz) + 0.0 * hf[p, U_Z]
        hf[p, FT_X] = tx
        hf[p, FT_Y] = ty
        hf[p, FT_Z] = tz
        fn = normal_stiffness * overlap
        cx = ny * tz - nz * ty
        cy = nz * tx - nx * tz
        cz = nx * ty - ny * tx
        terms[p, stepper.FORCE] = -fn * nx + tx
        terms[p, stepper.FORCE + 1] = -fn * ny + ty
        terms[p, stepper.FORCE + 2] = -fn * nz + tz
        for d, c in enumerate((cx, cy, cz)):
            terms[p, stepper.TORQUE_I + d] = li * c
            terms[p, stepper.TORQUE_J + d] = lj * c


def _min_call_time(call, hf0, hi0, calls, rounds=5):
    """Min over `rounds` of the mean time [s] of `calls` calls of call(hf, hi), each round from hf0, hi0."""
    best = math.inf
    for _ in range(rounds):
        hf, hi = hf0.copy(), hi0.copy()
        start = time.perf_counter()
        for _ in range(calls):
            call(hf, hi)
        best = min(best, (time.perf_counter() - start) / calls)
    return best


def _min_step_time(sim, steps, rounds=5):
    """Min over `rounds` of the mean time [s] of a step of sim.run_steps(steps), each round from the same state."""
    state = sim.checkpoint_state()
    best = math.inf
    for _ in range(rounds):
        sim.restore_state(*state)
        start = time.perf_counter()
        sim.run_steps(steps)
        best = min(best, (time.perf_counter() - start) / steps)
    sim.restore_state(*state)
    return best


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", default="012", help="impact_throughput cases to run (default 012)")
    parser.add_argument("--steps", type=int, default=1000, help="steps from the start before timing")
    parser.add_argument("--calls", type=int, default=100)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--agglomerate", default=str(impact_throughput.SHARED))
    args = parser.parse_args()
    numba.set_num_threads(args.threads)
    print(f"# {args.threads} thread(s); state after {args.steps} steps; min of 5 rounds of {args.calls} calls")
    print("gamma_J_m2  V_m_s  listed_pairs  bonded  pair_loop_us  floor_us  law_us  law_ns_per_bonded  "
          "step_us  floor_step_us")
    for case in args.cases:
        gamma, velocity, dt = impact_throughput.CASES[int(case)]
        sim = impact_throughput.impact_simulation(args.agglomerate, "morton", gamma, velocity, dt, args.threads)
        sim.run_steps(args.steps)
        params, flags, consts = sim._pair_params(), sim._flags, sim._constants()
        terms = np.zeros((sim.pair_i.shape[0], stepper.N_PAIR_TERMS))

        def real(hf, hi, sim=sim, terms=terms, dt=dt, params=params, flags=flags, consts=consts):
            stepper.pair_forces(sim.positions, sim.velocities, sim.angular_velocities, sim.radii, sim.masses,
                                sim.active, sim.pair_i, sim.pair_j, hf, hi, terms, dt, params, flags, consts)

        def floor(hf, hi, sim=sim, terms=terms, dt=dt):
            floor_pair_forces(sim.positions, sim.velocities, sim.angular_velocities, sim.radii, sim.active,
                              sim.pair_i, sim.pair_j, hf, hi, terms, 1e3, 1e3, dt)

        for call in (real, floor):  # compile
            call(sim.pair_hf.copy(), sim.pair_hi.copy())
        t_real = _min_call_time(real, sim.pair_hf, sim.pair_hi, args.calls)
        t_floor = _min_call_time(floor, sim.pair_hf, sim.pair_hi, args.calls)
        bonded = int((sim.pair_hi[:, BONDED] != 0).sum())
        t_step = _min_step_time(sim, args.calls)
        law = t_real - t_floor
        print(f"{gamma:<10g}  {velocity:<5g}  {sim.pair_i.shape[0]:<12d}  {bonded:<6d}  {t_real * 1e6:<12.0f}  "
              f"{t_floor * 1e6:<8.0f}  {law * 1e6:<6.0f}  {law / max(bonded, 1) * 1e9:<17.0f}  "
              f"{t_step * 1e6:<7.0f}  {(t_step - law) * 1e6:.0f}", flush=True)


if __name__ == "__main__":
    main()
