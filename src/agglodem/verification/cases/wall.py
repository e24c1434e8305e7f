"""Cases: Hertz and damping at the wall (docs/model.md#damping, #verification): undamped contact time, overlap and
restitution; damped restitution."""

from __future__ import annotations

import math

import numpy as np

from ...physics.materials import Material, wall_parameters
from ..references import _hertz_wall_ode_restitution
from ..results import check
from ..shared import (
    RADIUS,
    TABLE2_SPEEDS,
    _hertz_contact_time,
    _hertz_max_overlap,
    _mass,
    _run_until_apart,
    _wall_spheres,
)


def _velocity_verlet_hertz_restitution(speed, dt, gap, mass, radius, e_star):
    """e of an undamped Hertz sphere-wall impact by a plain velocity-Verlet loop (no engine code)."""
    def accel(z):
        return 4.0 / 3.0 * e_star * math.sqrt(radius) * max(radius - z, 0.0) ** 1.5 / mass

    z, v = radius + gap, -speed
    a = accel(z)
    touched = False
    for _ in range(1_000_000):
        v += 0.5 * dt * a
        z += dt * v
        a = accel(z)
        v += 0.5 * dt * a
        touched = touched or z < radius
        if touched and z > radius:
            break
    return v / speed


def case_hertz_wall(quick=False):
    """Undamped Hertz sphere-wall impacts (e = 1, gravity off) in the real Simulation:
    contact time and maximum overlap to 1e-3; |e^2 - 1| <= 1e-6 at >= 100 steps/contact.

    The velocity-Verlet error in e depends on where in a step the contact begins: the
    1e-6 of docs/model.md#verification at 100 steps holds when it begins on a step (the sphere placed touching,
    as the quoted 6e-6 at 50 steps were measured); at an arbitrary phase it needs
    ~300 steps (1.4e-5 at 100). Both are checked, and the engine against a plain
    velocity-Verlet loop.
    """
    material = Material(wall_restitution=1.0)
    e_star = wall_parameters(material).effective_modulus
    m = _mass()
    speeds = np.array([0.02, 0.2, 2.0])
    t_c = _hertz_contact_time(m, RADIUS, e_star, speeds)
    dt = t_c.min() / 400.0
    sim, t_start = _wall_spheres(speeds, material, dt)
    n = speeds.size
    end = np.full(n, np.nan)
    z_hist = []
    steps = int(1.2 * t_c.max() / dt) + 10
    for k in range(steps):
        z_prev = sim.positions[:, 2].copy()
        sim.run_steps(1)
        z = sim.positions[:, 2]
        z_hist.append(z.copy())
        crossed = np.isnan(end) & (z_prev <= RADIUS) & (z > RADIUS)
        # contact ends where z returns to R, between the two samples (linear in time)
        frac = (RADIUS - z_prev[crossed]) / (z[crossed] - z_prev[crossed])
        end[crossed] = (k + frac) * dt
        if not np.isnan(end).any() and not sim.wall_contacts().any():
            break
    z_hist = np.array(z_hist)
    out = []
    for s in range(n):
        # parabola through the three samples around the lowest point
        i = int(np.argmin(z_hist[:, s]))
        z0, z1, z2 = z_hist[i - 1, s], z_hist[i, s], z_hist[i + 1, s]
        z_min = z1 - (z2 - z0) ** 2 / (8.0 * (z2 - 2.0 * z1 + z0))
        v = speeds[s]
        out.append(check(f"V = {v:g} m/s: contact time [s]", t_c[s], end[s] - t_start, 1e-3, "rel",
                         f"{t_c[s] / dt:.0f} steps per contact; prefactor 2.8683 (exact 2.868266)"))
        out.append(check(f"V = {v:g} m/s: maximum overlap [m]", _hertz_max_overlap(m, RADIUS, e_star, v),
                         RADIUS - z_min, 1e-3, "rel"))
        e = sim.velocities[s, 2] / v
        out.append(check(f"V = {v:g} m/s, contact begins mid-step: |e^2 - 1|", 0.0, abs(e * e - 1.0), 1e-6, "abs",
                         f"{t_c[s] / dt:.0f} steps per contact"))
    # exactly 100 steps per contact, contact beginning on a step (sphere placed touching)
    v = 0.2
    dt = _hertz_contact_time(m, RADIUS, e_star, v) / 100.0
    sim, _ = _wall_spheres([v], material, dt, phase=0.0)
    _run_until_apart(sim, 400, 50)
    e = sim.velocities[0, 2] / v
    out.append(check("V = 0.2 m/s, 100 steps per contact, begins on a step: |e^2 - 1|", 0.0, abs(e * e - 1.0), 1e-6,
                     "abs"))
    # the engine is plain velocity Verlet: same e as an independent loop, mid-step start
    sim, _ = _wall_spheres([v], material, dt, phase=0.37)
    _run_until_apart(sim, 400, 50)
    ref = _velocity_verlet_hertz_restitution(v, dt, 0.37 * v * dt, m, RADIUS, e_star)
    out.append(check("V = 0.2 m/s, 100 steps, mid-step start: e vs plain velocity Verlet", ref,
                     sim.velocities[0, 2] / v, 1e-10, "abs", f"|e^2 - 1| = {abs(ref * ref - 1):.2e} for both"))
    return out


def _damped_wall_restitution(wall_restitution, speeds, dt):
    material = Material(wall_restitution=wall_restitution)
    sim, _ = _wall_spheres(speeds, material, dt)
    e_star = wall_parameters(material).effective_modulus
    t_c = _hertz_contact_time(_mass(), RADIUS, e_star, min(speeds))
    separated = _run_until_apart(sim, int(3 * t_c / dt) + 100, max(10, int(0.2 * t_c / dt)))
    return sim.velocities[:, 2] / np.asarray(speeds), separated


#: docs/model.md#verification: measured restitution of the damped Hertz wall for nominal e.
DAMPED_HERTZ_RESTITUTION = {0.90: 0.89098, 0.95: 0.94536}


def case_damped_restitution(quick=False):
    """Hertz sphere-wall with the default damping (docs/model.md#damping): 0.89098 (e = 0.90), 0.94536 (e = 0.95),
    measured from the velocity after separation; 1.5e-3 at Table-2 steps, 1e-4 at >= 500
    steps/contact."""
    out = []
    m = _mass()
    e_star = wall_parameters(Material()).effective_modulus
    for nominal, spec_value in DAMPED_HERTZ_RESTITUTION.items():
        ode = _hertz_wall_ode_restitution(nominal, RADIUS, m, e_star, 0.2)
        out.append(check(f"e = {nominal:.2f}: quoted value vs ODE", ode, spec_value, 5e-6, "abs",
                         f"solve_ivp: {ode:.7f}; quoted with 5 decimals"))
        for dt, speeds in TABLE2_SPEEDS:
            measured, separated = _damped_wall_restitution(nominal, speeds, dt)
            for v, e in zip(speeds, measured):
                steps = _hertz_contact_time(m, RADIUS, e_star, v) / dt
                out.append(check(f"e = {nominal:.2f}, V = {v:g} m/s, dt = {dt:.2g} s (Table 2)", spec_value, e,
                                 1.5e-3, "abs", f"~{steps:.0f} steps per contact"
                                 + ("" if separated else "; NOT separated")))
        fine_speeds = (0.02, 0.2, 3.0)
        dt = _hertz_contact_time(m, RADIUS, e_star, max(fine_speeds)) / 500.0
        measured, separated = _damped_wall_restitution(nominal, fine_speeds, dt)
        for v, e in zip(fine_speeds, measured):
            steps = _hertz_contact_time(m, RADIUS, e_star, v) / dt
            out.append(check(f"e = {nominal:.2f}, V = {v:g} m/s, >= 500 steps per contact", spec_value, e, 1e-4,
                             "abs", f"~{steps:.0f} steps per contact" + ("" if separated else "; NOT separated")))
    return out
