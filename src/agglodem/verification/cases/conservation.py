"""Cases: conservation, rebuilds, determinism (docs/model.md#conventions, #normal-contact, #verification)."""

from __future__ import annotations

import numba
import numpy as np

from ...physics.contact.normal import MAX_TENSION_OVERLAP_RATIO
from ...physics.materials import Material
from ...simulation import Simulation
from ..results import check, check_true
from ..shared import GAMMA_STICKING, RADIUS, _pair_constants, _touching_cluster


def cluster_conservation_drift(options=None, quick=False, speed=0.3):
    """Run an isolated 40-sphere adhesive cluster (gamma = 0.02, gravity and wall off,
    random velocities of scale `speed` [m/s] and spins of scale speed/R) and return the
    largest drifts of total momentum and angular momentum (orbital about the initial centre
    of mass, plus spin), each divided by its scale (sum m|v|, sum |x x m v| + I|w|), with
    the rounding bound and a description."""
    rng = np.random.default_rng(20240727)
    n = 40
    material = Material(surface_energy=GAMMA_STICKING)
    _, _, _, _, _, _, alpha_f = _pair_constants()
    x = _touching_cluster(n, rng, 0.5 * alpha_f)
    v = rng.normal(scale=speed, size=(n, 3))
    w = rng.normal(scale=speed / RADIUS, size=(n, 3))
    sim = Simulation(x, np.full(n, RADIUS), v, material, angular_velocities=w, wall=False, gravity=False,
                     options=options, threads=1)
    m, inertia = sim.masses[:, None], sim.inertias[:, None]
    bonds0 = sim.bonds()["i"].size

    def totals():
        p = np.sum(m * sim.velocities, axis=0)
        orbital = np.cross(sim.positions, m * sim.velocities)
        l_tot = np.sum(orbital + inertia * sim.angular_velocities, axis=0)
        scale_p = np.sum(m[:, 0] * np.linalg.norm(sim.velocities, axis=1))
        scale_l = np.sum(np.linalg.norm(orbital, axis=1)) + np.sum(inertia[:, 0] * np.linalg.norm(
            sim.angular_velocities, axis=1))
        return p, l_tot, scale_p, scale_l

    p0, l0, sp, sl = totals()
    chunks, chunk = (10, 1000) if quick else (20, 1500)
    dp = dl = 0.0
    for _ in range(chunks):
        sim.run_steps(chunk)
        p, l_tot, sp_now, sl_now = totals()
        sp, sl = min(sp, sp_now), min(sl, sl_now)
        dp = max(dp, float(np.linalg.norm(p - p0)))
        dl = max(dl, float(np.linalg.norm(l_tot - l0)))
    steps = chunks * chunk
    # Rounding bound: Newton's third law and the arms of docs/model.md#conventions cancel exactly in each kick
    # (and a drift leaves x x v unchanged), so only rounding changes the totals: each step
    # rounds every m v and I w once (relative eps), at most steps * eps * scale if every
    # rounding had the same sign (random signs give ~ sqrt(steps) eps).
    bound = steps * np.finfo(float).eps
    note = (f"{n} spheres, {bonds0} bonds at start, {sim.bond_break_events} break events, "
            f"{sim.n_rebuilds} list builds, {steps} steps of {sim.dt:.2e} s")
    return {"momentum": dp / sp, "angular_momentum": dl / sl, "bound": bound, "note": note}


def case_conservation(quick=False):
    """Isolated adhesive cluster (gravity and wall off): total momentum and angular momentum
    (orbital + spin, with the arms l = R - alpha/2 of docs/model.md#conventions) stay constant to rounding."""
    d = cluster_conservation_drift(quick=quick)
    return [
        check("|Delta momentum| / sum m|v|", 0.0, d["momentum"], d["bound"], "abs", d["note"]),
        check("|Delta angular momentum| / sum (|x x m v| + I|w|)", 0.0, d["angular_momentum"], d["bound"], "abs",
              "about the initial centre of mass; tolerance steps * eps (rounding bound)"),
    ]


def case_bond_survives_rebuild(quick=False):
    """A bonded pair, pulled apart quasi-statically (displacement steps, zero velocity),
    keeps its bond through neighbour-list rebuilds anywhere in -alpha_F <= alpha < 0 and
    loses it just beyond -alpha_F. The skin (1e-3 alpha_F) is smaller than every stretch,
    so the pair is kept only because it is bonded, not because it is a candidate. A free
    third sphere far away is moved by more than the skin at each station, so that every
    station's step rebuilds the list (a rigid shift of the pair would not: the list is
    rebuilt on relative displacement)."""
    material = Material(surface_energy=GAMMA_STICKING)
    _, _, _, _, p_c, _, alpha_f = _pair_constants()
    skin = 1e-3 * alpha_f
    far = 100.0 * RADIUS
    x = np.array([[0.0, 0.0, 0.0], [2.0 * RADIUS, 0.0, 0.0], [far, 0.0, 0.0]])
    sim = Simulation(x, np.full(3, RADIUS), np.zeros((3, 3)), material, wall=False, gravity=False, dt=1e-11,
                     skin=skin, threads=1)
    stations = list(-np.linspace(0.01, 0.99, 12 if quick else 40)) + [
        MAX_TENSION_OVERLAP_RATIO, -0.999, -1.0 + 1e-6, -1.0 - 1e-6, -1.05]
    stations = sorted(stations, reverse=True)  # pulled further apart at each station
    out = []
    failures = []
    for k, r in enumerate(stations):
        shift = (k + 1) * 4.0 * skin  # the far sphere moves > skin: the next step rebuilds the list
        sim.positions[1] = [2.0 * RADIUS - r * alpha_f, 0.0, 0.0]
        sim.positions[2] = [far, shift, 0.0]
        sim.velocities[:] = 0.0
        builds = sim.n_rebuilds
        sim.run_steps(1)
        alpha = 2.0 * RADIUS - np.linalg.norm(sim.positions[1] - sim.positions[0])
        bonded = sim.bonds()["i"].size == 1
        should = alpha >= -alpha_f
        if bonded != should or sim.n_rebuilds == builds:
            failures.append(f"alpha = {alpha / alpha_f:.7f} alpha_F: bonded={bonded}, rebuilt="
                            f"{sim.n_rebuilds > builds}")
        if r in (MAX_TENSION_OVERLAP_RATIO, -1.0 + 1e-6, -1.0 - 1e-6):
            out.append(check_true(f"alpha = {r:+.7f} alpha_F after a rebuild: "
                                  + ("bonded" if should else "broken"), bonded == should and
                                  sim.n_rebuilds > builds))
        if not bonded and not should:
            break
    out.insert(0, check("stations where bond state after a rebuild is wrong", 0.0, len(failures), 0.0, "abs",
                        "; ".join(failures) or f"{k + 1} stations, each with a list rebuild"))
    return out


def case_determinism(quick=False):
    """A small cluster impact is bit-identical with 1 and 2 numba threads (no atomics, a fixed summation
    order: docs/model.md#motion-and-time-step)."""
    rng = np.random.default_rng(7)
    n = 40
    material = Material(surface_energy=GAMMA_STICKING)
    _, _, _, _, _, _, alpha_f = _pair_constants()
    x = _touching_cluster(n, rng, 0.5 * alpha_f)
    x[:, 2] += RADIUS + 0.01e-6 - x[:, 2].min()
    v = np.zeros((n, 3))
    v[:, 2] = -3.0
    w = rng.normal(scale=1e4, size=(n, 3))
    states = []
    threads = (1, min(2, numba.config.NUMBA_NUM_THREADS))
    # 400 steps reach the wall, rebuild the list ~10 times and break bonds; kept short because
    # a 2-thread run on cores that other work keeps busy can take ~10 ms a step
    steps = 300 if quick else 400
    for t in threads:
        sim = Simulation(x, np.full(n, RADIUS), v, material, angular_velocities=w, wall=True, gravity=True,
                         dt=1.1e-9, threads=t)
        sim.run_steps(steps)
        c = sim.contact_state()
        states.append([sim.positions, sim.velocities, sim.angular_velocities, c["pair_i"], c["pair_j"],
                       c["history_f"], c["history_i"], c["wall_history_f"], c["wall_history_i"]])
        extra = (f"{sim.bond_break_events} break events, {int(sim.wall_contacts().sum())} on the wall, "
                 f"{sim.n_rebuilds} list builds")
    same = all(a.shape == b.shape and a.tobytes() == b.tobytes() for a, b in zip(*states))
    note = f"threads {threads[0]} vs {threads[1]}, {steps} steps at V = 3 m/s; {extra}"
    if threads[1] == 1:
        note += "; numba has only one thread here: comparison is trivial"
    return [check_true("final state bit-identical", same, note)]
