"""Cases: sticking (docs/model.md#verification): sticking velocity of a pair and on a wall, without and with damping;
Delta against (V/V_s)^2."""

from __future__ import annotations

import math

import numpy as np

from ...analysis.measures import delta_parameter
from ...physics.contact.normal import critical_overlap, pull_off_force
from ...physics.materials import Material, wall_parameters
from ..references import _bond_cycle_energy, _jkr_pair_ode_restitution, _sticking_velocity_formula
from ..results import check
from ..shared import GAMMA_STICKING, RADIUS, _mass, _multisection, _pair_batch, _pair_constants, _wall_batch


def _sticking_dt(speed_scale, alpha_f):
    """A step that moves the contact 1/500 of alpha_F at the given speed: the force jumps
    at tear-off, so a step's error in the energy is ~ P_c V dt (relative ~ V dt/alpha_F)."""
    return alpha_f / (500.0 * speed_scale)


#: Run time [s] for a contact near V_s to go in, out and tear off: at gamma = 0.02 a
#: pair at 1.00001 V_s has torn off within 0.5 us; a sphere on the wall (m* = m) is slower.
STICK_RUN_S = {"pair": 1.0e-6, "wall": 1.5e-6}


def case_sticking_undamped(quick=False):
    """Adhesive pair, no damping: sticks below V_s = 1.0348 (P_c^5/(m*^3E*^2R*))^(1/6)
    (0.357 m/s at gamma = 0.02); rebound e = sqrt(1 - (V_s/V)^2) at 2V_s to 1e-3; a sphere on
    a wall of the same gamma: 0.4006 m/s. Bisection on V with two-sphere Simulations."""
    out = []
    material = Material(surface_energy=GAMMA_STICKING, restitution=1.0)
    r_red, m_red, e_star, _, p_c, _, alpha_f = _pair_constants()
    v_s = _sticking_velocity_formula(p_c, m_red, e_star, r_red)
    prefactor = math.sqrt(2.0 * _bond_cycle_energy() * (3.0 / 16.0) ** (1.0 / 3.0))
    out.append(check("prefactor sqrt(2 W (3/16)^(1/3)) vs quoted 1.0348", 1.0348, prefactor, 5e-5, "abs",
                     f"{prefactor:.7f}, from 1/2 m* V_s^2 = W P_c alpha_F"))
    out.append(check("prefactor for P_c = 1.5 pi gamma R*: x 2^(5/6) vs quoted 1.84", 1.84,
                     prefactor * 2.0 ** (5.0 / 6.0), 5e-3, "abs", f"{prefactor * 2 ** (5 / 6):.5f}"))
    out.append(check("pair, gamma = 0.02: V_s formula [m/s] vs quoted 0.357", 0.357, v_s, 5e-4, "abs",
                     f"formula: {v_s:.6f} m/s"))
    dt = _sticking_dt(v_s, alpha_f)
    steps = int(STICK_RUN_S["pair"] / dt)
    rounds = 2 if quick else 3
    low, high, monotone = _multisection(lambda s: _pair_batch(s, material, dt, steps)[0],
                                        0.97 * v_s, 1.03 * v_s, 15, rounds)
    measured = 0.5 * (low + high)
    out.append(check("pair, gamma = 0.02: measured V_s [m/s] (bisection)", v_s, measured, 1e-3, "rel",
                     f"bracket [{low:.6f}, {high:.6f}] m/s, dt = {dt:.2e} s"
                     + ("" if monotone else "; NOT monotone in V")))
    speed = 2.0 * v_s
    _, rel = _pair_batch([speed], material, _sticking_dt(speed, alpha_f), steps)
    out.append(check("pair: e at V = 2 V_s vs sqrt(1 - (V_s/V)^2)", math.sqrt(0.75), rel[0] / speed, 1e-3, "abs"))
    # sphere on an adhesive wall of the same gamma: R* = R, m* = m
    wall_material = Material(wall_surface_energy=GAMMA_STICKING, wall_restitution=1.0)
    wall = wall_parameters(wall_material)
    p_c_w = pull_off_force(GAMMA_STICKING, RADIUS)
    alpha_f_w = critical_overlap(p_c_w, RADIUS, wall.effective_modulus)
    v_w = _sticking_velocity_formula(p_c_w, _mass(), wall.effective_modulus, RADIUS)
    out.append(check("wall, gamma = 0.02: V_s formula [m/s] vs quoted 0.4006", 0.4006, v_w, 5e-5, "abs",
                     f"formula: {v_w:.6f} m/s"))
    dt_w = _sticking_dt(v_w, alpha_f_w)
    steps_w = int(STICK_RUN_S["wall"] / dt_w)
    low, high, monotone = _multisection(lambda s: _wall_batch(s, wall_material, dt_w, steps_w)[0],
                                        0.97 * v_w, 1.03 * v_w, 15, rounds)
    out.append(check("wall, gamma = 0.02: measured V_s [m/s] (bisection)", v_w, 0.5 * (low + high), 1e-3, "rel",
                     f"bracket [{low:.6f}, {high:.6f}] m/s" + ("" if monotone else "; NOT monotone in V")))
    return out


#: Regression values of docs/model.md#verification for the damped pair (e = 0.95, gamma = 0.02).
DAMPED_STICKING_RATIO = 1.1512
DAMPED_STICKING_RESTITUTION = {0.5: 0.5294, 1.0: 0.8522, 3.0: 0.9324}


def case_sticking_damped(quick=False):
    """Adhesive pair with the default damping (e = 0.95, gamma = 0.02): V_s = 1.1512 x undamped
    (0.411 m/s), e = 0.5294 / 0.8522 / 0.9324 at 0.5 / 1 / 3 m/s, to 2e-3."""
    out = []
    material = Material(surface_energy=GAMMA_STICKING, restitution=0.95)
    r_red, m_red, e_star, _, p_c, _, alpha_f = _pair_constants()
    v_s0 = _sticking_velocity_formula(p_c, m_red, e_star, r_red)
    ode_vs = None
    if not quick:
        from scipy.optimize import brentq

        ode_vs = brentq(lambda v: _jkr_pair_ode_restitution(GAMMA_STICKING, r_red, m_red, e_star, 0.95, v) - 1e-7,
                        1.05 * v_s0, 1.25 * v_s0, xtol=1e-8)
        out.append(check("damped V_s / undamped: quoted 1.1512 vs ODE", ode_vs / v_s0, DAMPED_STICKING_RATIO, 5e-5,
                         "abs", f"solve_ivp: {ode_vs / v_s0:.6f} ({ode_vs:.5f} m/s)"))
    v_guess = DAMPED_STICKING_RATIO * v_s0
    out.append(check("damped V_s [m/s]: quoted 0.411 vs 1.1512 x undamped", 0.411, v_guess, 5e-4, "abs"))
    dt = _sticking_dt(v_guess, alpha_f)
    low, high, monotone = _multisection(lambda s: _pair_batch(s, material, dt, int(STICK_RUN_S["pair"] / dt))[0],
                                        0.97 * v_guess, 1.03 * v_guess, 15, 2 if quick else 3)
    measured = 0.5 * (low + high)
    out.append(check("damped V_s / undamped V_s (bisection)", DAMPED_STICKING_RATIO, measured / v_s0, 2e-3, "rel",
                     f"bracket [{low:.6f}, {high:.6f}] m/s" + ("" if monotone else "; NOT monotone in V")))
    speeds = list(DAMPED_STICKING_RESTITUTION)
    dt = _sticking_dt(max(speeds), alpha_f)
    _, rel = _pair_batch(speeds, material, dt, int(STICK_RUN_S["pair"] / dt))
    for v, e in zip(speeds, rel / np.asarray(speeds)):
        note = f"dt = {dt:.2e} s"
        if not quick:
            note += f"; ODE: {_jkr_pair_ode_restitution(GAMMA_STICKING, r_red, m_red, e_star, 0.95, v):.5f}"
        out.append(check(f"damped pair: e at V = {v:g} m/s", DAMPED_STICKING_RESTITUTION[v], e, 2e-3, "abs", note))
    return out


def case_delta_scaling(quick=False):
    """Delta = 12.77 (V/V_s,pair)^2 for identical primaries, nu = 0.29 (docs/model.md#verification)."""
    material = Material(surface_energy=GAMMA_STICKING)
    r_red, m_red, e_star, _, p_c, _, _ = _pair_constants()
    v_s = _sticking_velocity_formula(p_c, m_red, e_star, r_red)
    ratios = []
    for v in (0.1, 1.0, 5.0):
        d = delta_parameter(material.density, RADIUS, material.youngs_modulus, v, GAMMA_STICKING)
        ratios.append(d / (v / v_s) ** 2)
    # closed form: Delta/(V/V_s)^2 = k^2 (8 (3pi/2)^5/(2pi/3)^3)^(1/3) (1 - nu^2)^(2/3), k = 1.034835
    nu = material.poisson_ratio
    k2 = 2.0 * _bond_cycle_energy() * (3.0 / 16.0) ** (1.0 / 3.0)
    closed = k2 * (8.0 * (1.5 * math.pi) ** 5 / (2.0 * math.pi / 3.0) ** 3) ** (1.0 / 3.0) * (1 - nu * nu) ** (2 / 3)
    return [
        check("Delta/(V/V_s)^2 vs quoted 12.77", 12.77, ratios[1], 5e-3, "abs", f"computed {ratios[1]:.6f}"),
        check("Delta/(V/V_s)^2 vs closed form in nu", closed, ratios[1], 1e-12, "rel"),
        check("Delta/(V/V_s)^2 independent of V", ratios[0], ratios[2], 1e-12, "rel"),
    ]
