"""Cases: the adaptive time step (docs/model.md, "Time step"): two-body impacts and an undamped
cluster impact run with dt chosen by `integrate.time_step.AdaptiveStep`, as an impact run with
`time_step = "adaptive"` chooses it (floor: Table 2's step for the speed; intervals of 0.5 us)."""

from __future__ import annotations

import math

import numpy as np

from ...integrate.time_step import STEPS_PER_COLLISION, AdaptiveStep, run_adaptive
from ...physics.materials import Material, default_time_step, pair_parameters, wall_parameters
from ...simulation import Simulation
from ..references import _sticking_velocity_formula
from ..results import check
from ..shared import (
    GAMMA_STICKING,
    RADIUS,
    TABLE2_SPEEDS,
    _hertz_contact_time,
    _mass,
    _multisection,
    _pair_constants,
    _touching_cluster,
    _wall_spheres,
)
from .wall import DAMPED_HERTZ_RESTITUTION, _velocity_verlet_hertz_restitution

#: The impact run's sample interval [s]: the adaptive step is chosen once per interval.
INTERVAL_S = 5e-7


def _stepper(sim, speed, material):
    """The controller an impact at `speed` [m/s] would use for `sim`."""
    return AdaptiveStep(default_time_step(speed, RADIUS, material), default_time_step(0.0, RADIUS, material),
                        INTERVAL_S, material, sim.radii, sim.masses, sim.skin, speed)


def _adaptive_wall_restitution(nominal, speed):
    """e of one damped Hertz sphere-wall impact at `speed`, dt chosen by the adaptive rules; and the dt."""
    material = Material(wall_restitution=nominal)
    sim, _ = _wall_spheres([speed], material, default_time_step(speed, RADIUS, material))
    stepper = _stepper(sim, speed, material)
    t_c = _hertz_contact_time(_mass(), RADIUS, wall_parameters(material).effective_modulus, speed)
    touched = []

    def apart(s):
        touched.append(bool(s.wall_contacts().any()))
        return any(touched) and not touched[-1]

    record = run_adaptive(sim, stepper, 4.0 * t_c + 2 * INTERVAL_S, chunk=5, until=apart)
    return sim.velocities[0, 2] / speed, record, t_c


def case_adaptive_restitution(quick=False):
    """Damped Hertz wall impacts at the Table 2 speeds with the adaptive step: e = 0.89098 (0.90)
    and 0.94536 (0.95) to 1.5e-3, the tolerance of the fixed Table 2 steps."""
    out = []
    for nominal, spec_value in DAMPED_HERTZ_RESTITUTION.items():
        for _, speeds in TABLE2_SPEEDS:
            for v in speeds[:1] if quick else speeds:
                e, record, t_c = _adaptive_wall_restitution(nominal, v)
                out.append(check(f"e = {nominal:.2f}, V = {v:g} m/s, adaptive dt", spec_value, e, 1.5e-3, "abs",
                                 f"dt {record.dt_min_s:.2e}-{record.dt_max_s:.2e} s (floor "
                                 f"{default_time_step(v, RADIUS, Material()):.2e}), ~{t_c / record.dt_s:.0f} "
                                 f"steps per contact; set by: {record.limited_by}"))
    return out


def _pair_sticks(speeds, material, adaptive, steps_run_s):
    """Bonded after a head-on pair impact at each speed (one pair per Simulation, the dt of one speed)."""
    stuck = []
    for v in speeds:
        x = np.array([[0.0, 0.0, 0.0], [2.0 * RADIUS + 1e-9, 0.0, 0.0]])
        u = np.array([[0.5 * v, 0.0, 0.0], [-0.5 * v, 0.0, 0.0]])
        floor = default_time_step(v, RADIUS, material)
        sim = Simulation(x, np.full(2, RADIUS), u, material, wall=False, gravity=False, dt=floor, threads=1)
        if adaptive:
            run_adaptive(sim, _stepper(sim, v, material), steps_run_s)
        else:
            sim.run(steps_run_s)
        stuck.append(sim.bonds()["i"].size > 0)
    return np.array(stuck)


def case_adaptive_sticking(quick=False):
    """Undamped adhesive pair (gamma = 0.02): the sticking velocity with the adaptive step is no
    further from V_s = 0.357 m/s than with the fixed Table 2 step (5.3e-9 s) plus 1e-3 V_s.

    The verify case `sticking-undamped` resolves the tear-off with alpha_F/500 per step; at the
    paper's 5.3e-9 s a pair near V_s moves 0.12 alpha_F a step, and the force jumps at tear-off,
    so the fixed step itself misses V_s by per cents: the option is held to the step it replaces."""
    material = Material(surface_energy=GAMMA_STICKING, restitution=1.0)
    r_red, m_red, e_star, _, p_c, _, _ = _pair_constants()
    v_s = _sticking_velocity_formula(p_c, m_red, e_star, r_red)
    rounds = 2 if quick else 3
    measured = {}
    for label, adaptive in (("Table 2", False), ("adaptive", True)):
        low, high, _ = _multisection(lambda s, a=adaptive: _pair_sticks(s, material, a, 2e-6),
                                     0.8 * v_s, 1.2 * v_s, 9, rounds)
        measured[label] = 0.5 * (low + high)
    err_fixed = abs(measured["Table 2"] - v_s)
    return [check("pair V_s [m/s], adaptive vs formula (bound: the Table 2 step's error + 1e-3 V_s)", v_s,
                  measured["adaptive"], err_fixed + 1e-3 * v_s, "abs",
                  f"Table 2 step: {measured['Table 2']:.5f} m/s; adaptive: {measured['adaptive']:.5f} m/s; "
                  f"formula {v_s:.5f} m/s")]


def _hertz_energy(sim, material):
    """Kinetic plus elastic (Hertz, 8/15 E* sqrt(R*) alpha^5/2) energy [J] of `sim` (gamma = 0, mu = 0)."""
    trans, rot = sim.kinetic_energy()
    e_pair = pair_parameters(material).effective_modulus
    e_wall = wall_parameters(material).effective_modulus
    b = sim.bonds()
    r_red = sim.radii[b["i"]] * sim.radii[b["j"]] / (sim.radii[b["i"]] + sim.radii[b["j"]])
    pair = np.sum(8.0 / 15.0 * e_pair * np.sqrt(r_red) * np.clip(b["overlap"], 0.0, None) ** 2.5)
    wall = 0.0
    for plane in sim.walls:
        wall_overlap = np.clip(sim.radii - plane.signed_distance(sim.positions), 0.0, None)
        wall += float(np.sum(8.0 / 15.0 * e_wall * np.sqrt(sim.radii) * wall_overlap ** 2.5))
    return trans + rot + float(pair) + wall


def case_adaptive_energy(quick=False):
    """An undamped (e = 1), non-adhesive, frictionless 40-sphere cluster hits the wall at 1 m/s
    (gravity off) with the adaptive step: the energy (kinetic + Hertz elastic) changes by no more
    than the worst velocity-Verlet error of one isolated Hertz impact at the rules' coarsest
    resolution (20 steps per contact, plain loop, any phase) times the contact events counted, each
    event's energy being at most twice one sphere's share of the impact energy."""
    material = Material(restitution=1.0, wall_restitution=1.0, friction=0.0, wall_friction=0.0)
    rng = np.random.default_rng(5)
    n, speed = 40, 1.0
    x = _touching_cluster(n, rng, 0.0)
    x *= 1.002  # 0.2 % gaps: no contact at the start, so the energy starts as kinetic only
    x[:, 2] += RADIUS + 1e-8 - x[:, 2].min()
    v = np.zeros((n, 3))
    v[:, 2] = -speed
    sim = Simulation(x, np.full(n, RADIUS), v, material, wall=True, gravity=False,
                     dt=default_time_step(speed, RADIUS, material), threads=1)
    e0 = _hertz_energy(sim, material)
    events = {"pairs": set(), "count": 0, "wall": np.zeros(n, bool)}

    def count(s):
        b = s.bonds()
        now = set(zip(b["i"].tolist(), b["j"].tolist()))
        events["count"] += len(now - events["pairs"])
        events["pairs"] = now
        wall = s.wall_contacts()
        events["count"] += int(np.count_nonzero(wall & ~events["wall"]))
        events["wall"] = wall.copy()
        return False

    record = run_adaptive(sim, _stepper(sim, speed, material), (3e-6 if quick else 6e-6), chunk=5, until=count)
    drift = abs(_hertz_energy(sim, material) - e0) / e0
    # one isolated impact, 20 steps per contact, worst of 19 phases (independent plain loop)
    m, e_star = _mass(), wall_parameters(material).effective_modulus
    t_c = _hertz_contact_time(m, RADIUS, e_star, speed)
    per_impact = max(abs(_velocity_verlet_hertz_restitution(speed, t_c / STEPS_PER_COLLISION,
                                                            p * speed * t_c / STEPS_PER_COLLISION, m, RADIUS,
                                                            e_star) ** 2 - 1.0) for p in np.linspace(0.05, 0.95, 19))
    # an event's collision energy is at most m V^2 (two spheres closing at 2V, m* = m/2): twice one
    # sphere's share of E_0 = n m V^2 / 2
    bound = 2.0 * per_impact * max(1, events["count"]) / n
    return [check("|Delta E| / E_0, adaptive step", 0.0, drift, bound, "abs",
                  f"{events['count']} contact events on {n} spheres; per impact |e^2 - 1| <= {per_impact:.1e} at "
                  f"20 steps; dt {record.dt_min_s:.2e}-{record.dt_max_s:.2e} s ({sim.step} steps, "
                  f"{sim.time * 1e6:.2f} us)")]
