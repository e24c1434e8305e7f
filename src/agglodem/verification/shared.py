"""Constants and set-ups the verification cases share: the paper's primaries, pair constants,
batches of spheres on the wall or in head-on pairs driven through the real `Simulation`."""

from __future__ import annotations

import math

import numpy as np

from ..physics.contact.normal import critical_overlap, pull_off_force, zero_load_radius
from ..physics.materials import Material, pair_parameters, particle_mass
from ..simulation import Simulation

#: Primary radius of the paper [m] (2R = 5 um, Table 2).
RADIUS = 2.5e-6
#: Surface energy of the sticking checks of docs/model.md#verification [J/m^2].
GAMMA_STICKING = 0.02
#: Table 2 time steps [s] with impact speeds [m/s] that use them (docs/model.md#motion-and-time-step).
TABLE2_SPEEDS = ((1.3e-8, (0.002, 0.02)), (5.3e-9, (0.2, 0.5)), (1.1e-9, (1.0, 3.0, 5.0)))


def _mass():
    return particle_mass(RADIUS, Material().density)


def _pair_constants(surface_energy=GAMMA_STICKING, material=None):
    """(R*, m*, E*, G*, P_c, a0, alpha_F) of two default primaries."""
    material = material or Material()
    params = pair_parameters(material, surface_energy)
    r_red, m_red = RADIUS / 2, _mass() / 2
    p_c = pull_off_force(surface_energy, r_red)
    e_star = params.effective_modulus
    return (r_red, m_red, e_star, params.effective_shear_modulus, p_c, zero_load_radius(p_c, r_red, e_star),
            critical_overlap(p_c, r_red, e_star))


def _hertz_contact_time(mass, radius, e_star, speed):
    """2.8683 (m*^2/(R* E*^2 V))^(1/5) [s] (docs/model.md#verification)."""
    return 2.8683 * (mass**2 / (radius * e_star**2 * speed)) ** 0.2


def _hertz_max_overlap(mass, radius, e_star, speed):
    """(15 m* V^2 / (16 E* sqrt(R*)))^(2/5) [m] (docs/model.md#verification)."""
    return (15.0 * mass * speed**2 / (16.0 * e_star * math.sqrt(radius))) ** 0.4


def _wall_spheres(speeds, material, dt, phase=0.37):
    """One sphere per speed, side by side (10 R apart), falling normally onto the wall.

    Each starts `phase` of a step's travel above contact, so contact begins mid-step
    (a generic phase), gravity off. Returns the Simulation and the start time of contact.
    """
    speeds = np.asarray(speeds, dtype=float)
    n = speeds.size
    x = np.zeros((n, 3))
    x[:, 0] = 10.0 * RADIUS * np.arange(n)
    x[:, 2] = RADIUS + phase * speeds * dt
    v = np.zeros((n, 3))
    v[:, 2] = -speeds
    sim = Simulation(x, np.full(n, RADIUS), v, material, wall=True, gravity=False, dt=dt, threads=1)
    return sim, phase * dt


def _run_until_apart(sim, max_steps, chunk, *, pairs=False):
    """Run in chunks until no contact is left (wall contacts, or bonded pairs), or max_steps."""
    done = 0
    while done < max_steps:
        sim.run_steps(min(chunk, max_steps - done))
        done += chunk
        in_contact = sim.bonds()["i"].size > 0 if pairs else bool(sim.wall_contacts().any())
        if not in_contact:
            return True
    return False


def _pair_batch(speeds, material, dt, n_steps, options=None):
    """Head-on pairs, one per relative approach speed V (each sphere +-V/2), run n_steps.

    Every pair starts touching (alpha = 0, so bonded, docs/model.md#normal-contact): the bond forms at the
    start of a step, which removes the phase error of the force jump to -8/9 P_c.
    Pairs lie 10 R apart across the approach direction and never meet.
    Returns (still bonded per pair, relative separation speed per pair [m/s]).
    """
    speeds = np.asarray(speeds, dtype=float)
    n = speeds.size
    x = np.zeros((2 * n, 3))
    x[0::2, 1] = x[1::2, 1] = 10.0 * RADIUS * np.arange(n)
    x[1::2, 0] = 2.0 * RADIUS
    v = np.zeros((2 * n, 3))
    v[0::2, 0], v[1::2, 0] = 0.5 * speeds, -0.5 * speeds
    sim = Simulation(x, np.full(2 * n, RADIUS), v, material, wall=False, gravity=False, dt=dt,
                     options=options, threads=1)
    sim.run_steps(n_steps)
    b = sim.bonds()
    bonded = np.zeros(n, dtype=bool)
    bonded[b["i"][b["j"] == b["i"] + 1] // 2] = True
    return bonded, sim.velocities[1::2, 0] - sim.velocities[0::2, 0]


def _wall_batch(speeds, material, dt, n_steps):
    """Spheres hitting an adhesive wall, each starting at alpha = 0 (bonded). Returns
    (still in contact, rebound speed / V)."""
    sim, _ = _wall_spheres(speeds, material, dt, phase=0.0)
    sim.run_steps(n_steps)
    return sim.wall_contacts().copy(), sim.velocities[:, 2] / np.asarray(speeds)


def _multisection(stuck_at, low, high, points, rounds):
    """Bracket the sticking speed: each round tries `points` speeds in (low, high) at once.

    stuck_at(speeds) -> bool array. Sticking is monotone in V (below V_s stick, above rebound);
    returns (low, high) with stuck at low and rebound at high, and whether that held.
    """
    monotone = True
    for _ in range(rounds):
        speeds = np.linspace(low, high, points + 2)[1:-1]
        stuck = stuck_at(speeds)
        if np.any(np.diff(stuck.astype(int)) > 0):  # a rebound below a stick
            monotone = False
        below = speeds[stuck]
        above = speeds[~stuck]
        if below.size:
            low = below.max()
        if above.size:
            high = above[above > low].min() if np.any(above > low) else high
    return low, high, monotone


def _touching_cluster(n, rng, overlap):
    """n spheres of RADIUS, each new one touching (overlapping by `overlap` [m]) a random
    earlier one and clear of the rest: a small open aggregate, bonded where alpha >= 0."""
    x = np.zeros((n, 3))
    k = 1
    while k < n:
        parent = x[rng.integers(k)]
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        cand = parent + (2.0 * RADIUS - overlap) * d
        if np.all(np.linalg.norm(x[:k] - cand, axis=1) >= 2.0 * RADIUS - overlap * (1 + 1e-9)):
            x[k] = cand
            k += 1
    return x - x.mean(axis=0)
