"""Verification against theory: every item of SPEC 12 as a runnable case.

A case is a function `case(quick=False) -> list[CaseResult]`. It drives the real
contact laws, or the real `Simulation`, and compares what they give with a value
derived independently of the engine (closed forms evaluated with mpmath, scipy
quadrature and ODE integration, or the numbers SPEC 12 quotes). `run_cases`
runs them all; `agglodem verify` prints the table.

Units: SI inside; each result states the unit it is expressed in (usually a
dimensionless ratio: a in a0, alpha in alpha_F, P in P_c, T in mu P_e).
Defaults are the paper's Table 2 material (`Material()`), primary radius
R = 2.5e-6 m; where SPEC 12 names gamma = 0.02 J/m^2 that value is used.

Every tolerance is the one SPEC 12 states for that item. Where SPEC 12 prints a
rounded number, the check "the SPEC number is right" compares it with the exact
value to half a unit of its last printed digit, and the engine is compared with
the exact value at the SPEC tolerance.
"""

from __future__ import annotations

import math
import time
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from typing import Callable

import numba
import numpy as np

from .analysis.measures import delta_parameter
from .physics.contact.normal import (
    CRITICAL_OVERLAP_UNIT,
    MAX_TENSION_OVERLAP_RATIO,
    TEAR_OFF_T,
    critical_overlap,
    jkr_force_from_root,
    jkr_normal_force,
    jkr_overlap,
    jkr_root,
    pull_off_force,
    zero_load_radius,
)
from .physics.contact.tangential import (
    critical_tangential_force,
    sliding_limit,
    sliding_limit_eq7,
    tangential_update,
)
from .physics.materials import Material, pair_parameters, particle_mass, wall_parameters
from .simulation import Simulation
from .state.contacts import LOAD

#: Primary radius of the paper [m] (2R = 5 um, Table 2).
RADIUS = 2.5e-6
#: Surface energy SPEC 12 uses for the sticking checks [J/m^2].
GAMMA_STICKING = 0.02
#: Table 2 time steps [s] with impact speeds [m/s] that use them (SPEC 6).
TABLE2_SPEEDS = ((1.3e-8, (0.002, 0.02)), (5.3e-9, (0.2, 0.5)), (1.1e-9, (1.0, 3.0, 5.0)))


# -- results ----------------------------------------------------------------

@dataclass(frozen=True)
class CaseResult:
    """One compared number. kind 'rel': |measured - expected| / |expected| <= tolerance;
    'abs': |measured - expected| <= tolerance (in the unit the name gives)."""

    name: str
    expected: float
    measured: float
    tolerance: float
    kind: str
    passed: bool
    note: str = ""

    @property
    def error(self) -> float:
        """The error in the sense of `kind` (inf if measured is not finite)."""
        return _error(self.expected, self.measured, self.kind)

    def to_dict(self) -> dict:
        """Plain JSON-ready dict (non-finite numbers become None)."""
        d = asdict(self)
        d["error"] = self.error
        for key in ("expected", "measured", "tolerance", "error"):
            if not math.isfinite(d[key]):
                d[key] = None
        return d


def _error(expected, measured, kind):
    if not (math.isfinite(measured) and math.isfinite(expected)):
        return math.inf
    diff = abs(measured - expected)
    if kind == "rel":
        return diff / abs(expected) if expected != 0 else (0.0 if diff == 0 else math.inf)
    if kind == "abs":
        return diff
    raise ValueError(f"kind must be 'rel' or 'abs', got {kind!r}")


def check(name, expected, measured, tolerance, kind="rel", note=""):
    """A `CaseResult`, passed when the error of `kind` is within `tolerance`."""
    expected, measured = float(expected), float(measured)
    return CaseResult(name, expected, measured, float(tolerance), kind,
                      bool(_error(expected, measured, kind) <= tolerance), note)


def check_true(name, condition, note=""):
    """A yes/no result: expected 1, measured 1 or 0, abs tolerance 0."""
    return check(name, 1.0, 1.0 if condition else 0.0, 0.0, "abs", note)


@contextmanager
def _numba_threads(n):
    """Run with n numba threads (clamped to what numba has), then restore the count."""
    before = numba.get_num_threads()
    numba.set_num_threads(max(1, min(n, numba.config.NUMBA_NUM_THREADS)))
    try:
        yield
    finally:
        numba.set_num_threads(before)


# -- independent references (no engine code) ---------------------------------

def _mp():
    import mpmath

    mpmath.mp.dps = 50
    return mpmath


def _jkr_exact(a_ratio):
    """(alpha/alpha_F, P/P_c) at a/a0 = a_ratio, from SPEC 3's closed forms in mpmath."""
    mp = _mp()
    x = mp.mpf(a_ratio)
    alpha_unit = mp.mpf(48) ** (-mp.mpf(1) / 3)  # alpha_F R*/a0^2
    alpha = (x**2 - mp.mpf(2) / 3 * mp.sqrt(x)) / alpha_unit
    x32 = x ** mp.mpf(1.5)
    return alpha, 4 * (x32**2 - x32)


def _jkr_root_exact(scaled_overlap):
    """Largest real root t of t^4 - 2t/3 - A = 0, to ~40 digits (mpmath Newton).

    Started above the root (f is convex for t > 0, so Newton then converges
    monotonically from the right, even next to the double root at tear-off).
    """
    mp = _mp()
    a = mp.mpf(float(scaled_overlap))
    start = max(np.roots([1.0, 0.0, 0.0, -2.0 / 3.0, -float(scaled_overlap)]).real)
    t = mp.mpf(float(start)) * (1 + mp.mpf("1e-3")) + mp.mpf("1e-3")
    for _ in range(200):
        step = (t**4 - 2 * t / 3 - a) / (4 * t**3 - mp.mpf(2) / 3)
        t -= step
        if abs(step) < mp.mpf("1e-45") * t:
            break
    return t


def _jkr_pair_ode_restitution(surface_energy, reduced_radius, reduced_mass, e_star, restitution, speed):
    """Restitution of a head-on JKR contact from an ODE of SPEC 3 and 5 (scipy, no engine code).

    Integrates m* alpha'' = -(P(alpha) + F_d) from bond formation (alpha = 0, rate V)
    to maximum tension on the way out; from there to tear-off the dashpot is off
    (k_n < 0), so the energy equation with the work W_tail finishes the cycle
    (the force is sqrt-singular at tear-off). 0 if the pair sticks.
    """
    from scipy.integrate import quad, solve_ivp
    from scipy.optimize import brentq

    beta = 0.0 if restitution >= 1.0 else -math.log(restitution) / math.hypot(math.pi, math.log(restitution))
    p_c = 3.0 * math.pi * surface_energy * reduced_radius
    a0 = (3.0 * reduced_radius * p_c / e_star) ** (1.0 / 3.0)
    alpha_f = (3.0 * p_c**2 / (16.0 * reduced_radius * e_star**2)) ** (1.0 / 3.0)
    unit = a0 * a0 / reduced_radius
    t_max_tension = 2.0 ** (-1.0 / 3.0)
    alpha_max_tension = (t_max_tension**4 - 2.0 / 3.0 * t_max_tension) * unit

    def rhs(_, y):
        alpha, rate = y
        big_a = alpha / unit
        f = lambda t: t**4 - 2.0 / 3.0 * t - big_a  # noqa: E731
        t = t_max_tension if f(t_max_tension) >= 0 else brentq(
            f, t_max_tension, 2.0 + abs(big_a) ** 0.25, xtol=1e-15, rtol=1e-15)
        x = t**3
        p = 4.0 * p_c * (x * x - x)
        k_n = 2.0 * e_star * a0 * t * t * (6.0 * x - 3.0) / (6.0 * x - 1.0)
        damping = 2.0 * beta * math.sqrt(reduced_mass * k_n) * rate if k_n > 0 else 0.0
        return [rate, -(p + damping) / reduced_mass]

    def out_at_max_tension(_, y):
        return y[0] - alpha_max_tension

    out_at_max_tension.terminal = True
    out_at_max_tension.direction = -1
    sol = solve_ivp(rhs, [0.0, 2e-5], [0.0, speed], events=out_at_max_tension, method="DOP853",
                    rtol=1e-12, atol=[alpha_f * 1e-13, speed * 1e-13], max_step=2e-9)
    if sol.status != 1:
        return 0.0
    # work of the attraction from tear-off to maximum tension, along a/a0 (SPEC 3)
    u = CRITICAL_OVERLAP_UNIT

    def integrand(s):
        return -4.0 * (s**3 - s**1.5) * (2.0 * s - 1.0 / (3.0 * math.sqrt(s))) / u

    w_tail = quad(integrand, 6.0 ** (-2.0 / 3.0), 2.0 ** (-2.0 / 3.0), epsabs=1e-14, epsrel=1e-13)[0]
    energy = 0.5 * reduced_mass * sol.y_events[0][0][1] ** 2 - w_tail * p_c * alpha_f
    return math.sqrt(2.0 * energy / reduced_mass) / speed if energy > 0 else 0.0


def _hertz_wall_ode_restitution(restitution, radius, mass, e_star, speed):
    """Restitution of a damped Hertz sphere-wall impact from an ODE (SPEC 5; scipy only)."""
    from scipy.integrate import solve_ivp

    beta = -math.log(restitution) / math.hypot(math.pi, math.log(restitution))

    def rhs(_, y):
        alpha, rate = y
        alpha = max(alpha, 0.0)
        k_n = 2.0 * e_star * math.sqrt(radius * alpha)
        force = 4.0 / 3.0 * e_star * math.sqrt(radius) * alpha**1.5 + 2.0 * beta * math.sqrt(mass * k_n) * rate
        return [rate, -force / mass]

    def separation(_, y):
        return y[0]

    separation.terminal = True
    separation.direction = -1
    t_c = 2.87 * (mass**2 / (radius * e_star**2 * speed)) ** 0.2
    sol = solve_ivp(rhs, [0.0, 3 * t_c], [0.0, speed], events=separation, method="DOP853", rtol=1e-12,
                    atol=[1e-22, speed * 1e-13], first_step=t_c * 1e-6)
    return -sol.y_events[0][0][1] / speed


def _sticking_velocity_formula(pull_off, reduced_mass, e_star, reduced_radius):
    """V_s = 1.0348 (P_c^5/(m*^3 E*^2 R*))^(1/6) [m/s], with the exact prefactor.

    1/2 m* V_s^2 = W P_c alpha_F (energy per bond cycle), so the prefactor is
    sqrt(2 W (3/16)^(1/3)) = 1.034835 (W = 0.935503, SPEC 12).
    """
    prefactor = math.sqrt(2.0 * _bond_cycle_energy() * (3.0 / 16.0) ** (1.0 / 3.0))
    return prefactor * (pull_off**5 / (reduced_mass**3 * e_star**2 * reduced_radius)) ** (1.0 / 6.0)


def _bond_cycle_energy():
    """W / (P_c alpha_F) = integral of -P dalpha from -alpha_F to 0 (scipy quad, closed forms)."""
    from scipy.integrate import quad

    u = CRITICAL_OVERLAP_UNIT

    def integrand(s):  # -P(a) dalpha/da, with s = a/a0
        return -4.0 * (s**3 - s**1.5) * (2.0 * s - 1.0 / (3.0 * math.sqrt(s))) / u

    return quad(integrand, 6.0 ** (-2.0 / 3.0), (2.0 / 3.0) ** (2.0 / 3.0), epsabs=1e-13, epsrel=1e-13)[0]


# -- shared set-ups ----------------------------------------------------------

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
    """2.8683 (m*^2/(R* E*^2 V))^(1/5) [s] (SPEC 12)."""
    return 2.8683 * (mass**2 / (radius * e_star**2 * speed)) ** 0.2


def _hertz_max_overlap(mass, radius, e_star, speed):
    """(15 m* V^2 / (16 E* sqrt(R*)))^(2/5) [m] (SPEC 12)."""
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

    Every pair starts touching (alpha = 0, so bonded, SPEC 3): the bond forms at the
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


# -- cases: JKR normal law (SPEC 3) ------------------------------------------

#: SPEC 12 table: name, a/a0 (exact), printed alpha/alpha_F, printed P/P_c.
JKR_TABLE = (
    ("tear-off", 6.0 ** (-2.0 / 3.0), -1.0, -5.0 / 9.0),
    ("maximum tension", 2.0 ** (-2.0 / 3.0), -0.480750, -1.0),
    ("bond forms", (2.0 / 3.0) ** (2.0 / 3.0), 0.0, -8.0 / 9.0),
    ("zero load", 1.0, 1.211414, 0.0),
    ("sample a=0.5a0", 0.5, -0.804637, -0.914214),
    ("sample a=1.5a0", 1.5, 5.209697, 6.151531),
    ("sample a=2a0", 2.0, 11.110569, 20.686292),
)


def case_jkr_key_points(quick=False):
    """SPEC 12 table, forward (a -> alpha, P) with the engine's laws in SI, to 1e-12."""
    r_red, _, e_star, _, p_c, a0, alpha_f = _pair_constants()
    out = []
    worst_table, worst_name = 0.0, ""
    for name, a_ratio, alpha_printed, p_printed in JKR_TABLE:
        a = a_ratio * a0
        alpha = jkr_overlap(a, a0, r_red) / alpha_f
        p = jkr_normal_force(a, a0, r_red, e_star) / p_c
        alpha_exact, p_exact = (float(v) for v in _jkr_exact(a_ratio))
        for what, exact, got in (("alpha/alpha_F", alpha_exact, alpha), ("P/P_c", p_exact, p)):
            kind = "rel" if abs(exact) > 1e-9 else "abs"  # alpha = 0 and P = 0 rows: absolute
            out.append(check(f"{name}: {what}", exact, got, 1e-12, kind, "engine law in SI vs mpmath closed form"))
        for printed, exact in ((alpha_printed, alpha_exact), (p_printed, p_exact)):
            if abs(printed - exact) > worst_table:
                worst_table, worst_name = abs(printed - exact), name
    out.append(check("SPEC table printed to 6 decimals (largest deviation)", 0.0, worst_table, 5e-7, "abs",
                     f"worst row: {worst_name or 'none'}"))
    # the engine's constants for the special points
    out.append(check("maximum tension alpha/alpha_F constant", float(_jkr_exact(2 ** (-2 / 3))[0]),
                     MAX_TENSION_OVERLAP_RATIO, 1e-12, "rel", "normal.MAX_TENSION_OVERLAP_RATIO"))
    out.append(check("tear-off root t = 6^(-1/3)", 6.0 ** (-1.0 / 3.0), TEAR_OFF_T, 1e-15, "rel"))
    return out


def _inversion_samples(quick):
    n = 40 if quick else 150
    near = -1.0 + np.logspace(-8, -1, 15 if quick else 36)
    return np.unique(np.concatenate([
        near, np.linspace(-1.0 + 1e-8, 0.0, n), np.linspace(0.0, 20.0, n), np.logspace(1.3, 7, n // 2),
        [MAX_TENSION_OVERLAP_RATIO, 1.2114137288, 0.0]]))


def case_jkr_inversion(quick=False):
    """alpha -> P (SPEC 3) against a 50-digit root of t^4 - 2t/3 - A = 0.

    SPEC 3: |dP| <= 1e-11 P_c for alpha >= -(1-1e-8) alpha_F. Read as |dP| <= 1e-11
    max(|P|, P_c): absolute wherever |P| <= P_c (the whole stretched range), relative in
    deep compression, where float64 cannot hold P to 1e-11 P_c (P reaches 1e10 P_c here).
    Away from tear-off (alpha >= -0.9 alpha_F) the same measure to 1e-12.
    """
    from .physics.contact import normal

    warm = getattr(normal, "jkr_root_warm", None)  # the warm-started root the force loop uses
    ratios = _inversion_samples(quick)
    worst = {"closed": [0.0, 0.0, 0.0, 0.0], "warm": [0.0, 0.0, 0.0, 0.0]}
    previous = None
    for r in ratios:
        big_a = float(r) * CRITICAL_OVERLAP_UNIT
        t_ref = _jkr_root_exact(big_a)
        p_ref = float(4 * (t_ref**6 - t_ref**3))
        scale = max(abs(p_ref), 1.0)
        tries = [("closed", jkr_root(big_a))]
        if warm is not None:
            guesses = [float(t_ref) * (1 + 1e-3), (2.0 / 3.0) ** (1.0 / 3.0)]
            if previous is not None:
                guesses.append(previous)
            tries += [("warm", warm(big_a, g)) for g in guesses]
        for key, t in tries:
            err = abs(jkr_force_from_root(t, 1.0) - p_ref) / scale
            w = worst[key]
            if err > w[0]:
                w[0], w[1] = err, r
            if r >= -0.9 and err > w[2]:
                w[2], w[3] = err, r
        previous = float(t_ref)
    out = []
    for key, label in (("closed", "jkr_root"), ("warm", "jkr_root_warm")):
        if key == "warm" and warm is None:
            continue
        w = worst[key]
        extra = "; 3 guesses per sample (near, far, bond-formation root)" if key == "warm" else ""
        out.append(check(f"{label}: |dP|/max(|P|, P_c), alpha >= -(1-1e-8) alpha_F", 0.0, w[0], 1e-11, "abs",
                         f"{ratios.size} samples up to {ratios.max():.0e} alpha_F; worst at alpha/alpha_F = "
                         f"{w[1]:.10g}{extra}"))
        out.append(check(f"{label}: |dP|/max(|P|, P_c), alpha >= -0.9 alpha_F", 0.0, w[2], 1e-12, "abs",
                         f"worst at alpha/alpha_F = {w[3]:.6g}"))
    # at tear-off the root is the double root t = 6^(-1/3): P = -5/9 P_c, sqrt(eps)-conditioned
    at = jkr_force_from_root(jkr_root(-CRITICAL_OVERLAP_UNIT), 1.0)
    out.append(check("alpha = -alpha_F: P/P_c", -5.0 / 9.0, at, 3e-8, "abs", "sqrt(eps) conditioning (SPEC 3)"))
    beyond = [jkr_root(-(1.0 + e) * CRITICAL_OVERLAP_UNIT) for e in (1e-12, 1e-6, 0.5)]
    out.append(check_true("beyond tear-off the root stays on the branch t >= 6^(-1/3)",
                          all(t >= TEAR_OFF_T for t in beyond), "t/t_F - 1 = "
                          + ", ".join(f"{t / TEAR_OFF_T - 1:.1e}" for t in beyond)))
    return out


def case_bond_cycle_energy(quick=False):
    """W = integral of -P dalpha over -alpha_F..0 = 0.935503 P_c alpha_F (SPEC 12)."""
    from scipy.integrate import quad

    w = _bond_cycle_energy()  # closed forms, no engine code
    mp = _mp()
    xt, xf = 6 ** (-mp.mpf(2) / 3), (mp.mpf(2) / 3) ** (mp.mpf(2) / 3)
    unit = mp.mpf(48) ** (-mp.mpf(1) / 3)
    w_mp = mp.quad(lambda s: -4 * (s**3 - s**1.5) * (2 * s - 1 / (3 * mp.sqrt(s))) / unit, [xt, xf])

    # the engine's inversion, integrated over alpha (the force it would apply)
    def engine_p(r):
        return jkr_force_from_root(jkr_root(r * CRITICAL_OVERLAP_UNIT), 1.0)

    w_engine = -quad(engine_p, -1.0, 0.0, points=[MAX_TENSION_OVERLAP_RATIO], epsabs=1e-13, epsrel=1e-12,
                     limit=200)[0]
    return [
        check("W/(P_c alpha_F), scipy quad of the closed forms", 0.935503, w, 5e-7, "abs",
              f"mpmath: {mp.nstr(w_mp, 12)}; SPEC prints 6 decimals"),
        check("W/(P_c alpha_F), quad vs mpmath", float(w_mp), w, 1e-12, "rel"),
        check("W/(P_c alpha_F) from the engine's P(alpha)", float(w_mp), w_engine, 1e-9, "rel",
              "quad over alpha of jkr_root + jkr_force_from_root (quadrature limited)"),
    ]


# -- cases: Hertz and damping at the wall (SPEC 5, 12) -------------------------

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
    1e-6 of SPEC 12 at 100 steps holds when it begins on a step (the sphere placed touching,
    as SPEC's numbers 6e-6 at 50 steps were measured); at an arbitrary phase it needs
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


#: SPEC 12: measured restitution of the damped Hertz wall for nominal e.
DAMPED_HERTZ_RESTITUTION = {0.90: 0.89098, 0.95: 0.94536}


def case_damped_restitution(quick=False):
    """Hertz sphere-wall with SPEC 5 damping: 0.89098 (e = 0.90), 0.94536 (e = 0.95), measured
    from the velocity after separation; 1.5e-3 at Table-2 steps, 1e-4 at >= 500 steps/contact."""
    out = []
    m = _mass()
    e_star = wall_parameters(Material()).effective_modulus
    for nominal, spec_value in DAMPED_HERTZ_RESTITUTION.items():
        ode = _hertz_wall_ode_restitution(nominal, RADIUS, m, e_star, 0.2)
        out.append(check(f"e = {nominal:.2f}: SPEC value vs ODE", ode, spec_value, 5e-6, "abs",
                         f"solve_ivp: {ode:.7f}; SPEC prints 5 decimals"))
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


# -- cases: sticking (SPEC 12) -------------------------------------------------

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
    out.append(check("prefactor sqrt(2 W (3/16)^(1/3)) vs SPEC 1.0348", 1.0348, prefactor, 5e-5, "abs",
                     f"{prefactor:.7f}, from 1/2 m* V_s^2 = W P_c alpha_F"))
    out.append(check("prefactor for P_c = 1.5 pi gamma R*: x 2^(5/6) vs SPEC 1.84", 1.84,
                     prefactor * 2.0 ** (5.0 / 6.0), 5e-3, "abs", f"{prefactor * 2 ** (5 / 6):.5f}"))
    out.append(check("pair, gamma = 0.02: V_s formula [m/s] vs SPEC 0.357", 0.357, v_s, 5e-4, "abs",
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
    out.append(check("wall, gamma = 0.02: V_s formula [m/s] vs SPEC 0.4006", 0.4006, v_w, 5e-5, "abs",
                     f"formula: {v_w:.6f} m/s"))
    dt_w = _sticking_dt(v_w, alpha_f_w)
    steps_w = int(STICK_RUN_S["wall"] / dt_w)
    low, high, monotone = _multisection(lambda s: _wall_batch(s, wall_material, dt_w, steps_w)[0],
                                        0.97 * v_w, 1.03 * v_w, 15, rounds)
    out.append(check("wall, gamma = 0.02: measured V_s [m/s] (bisection)", v_w, 0.5 * (low + high), 1e-3, "rel",
                     f"bracket [{low:.6f}, {high:.6f}] m/s" + ("" if monotone else "; NOT monotone in V")))
    return out


#: SPEC 12 regression values for the damped pair (e = 0.95, gamma = 0.02).
DAMPED_STICKING_RATIO = 1.1512
DAMPED_STICKING_RESTITUTION = {0.5: 0.5294, 1.0: 0.8522, 3.0: 0.9324}


def case_sticking_damped(quick=False):
    """Adhesive pair with SPEC 5 damping (e = 0.95, gamma = 0.02): V_s = 1.1512 x undamped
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
        out.append(check("damped V_s / undamped: SPEC 1.1512 vs ODE", ode_vs / v_s0, DAMPED_STICKING_RATIO, 5e-5,
                         "abs", f"solve_ivp: {ode_vs / v_s0:.6f} ({ode_vs:.5f} m/s)"))
    v_guess = DAMPED_STICKING_RATIO * v_s0
    out.append(check("damped V_s [m/s]: SPEC 0.411 vs 1.1512 x undamped", 0.411, v_guess, 5e-4, "abs"))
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
    """Delta = 12.77 (V/V_s,pair)^2 for identical primaries, nu = 0.29 (SPEC 12)."""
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
        check("Delta/(V/V_s)^2 vs SPEC 12.77", 12.77, ratios[1], 5e-3, "abs", f"computed {ratios[1]:.6f}"),
        check("Delta/(V/V_s)^2 vs closed form in nu", closed, ratios[1], 1e-12, "rel"),
        check("Delta/(V/V_s)^2 independent of V", ratios[0], ratios[2], 1e-12, "rel"),
    ]


# -- cases: tangential law (SPEC 4, 12) ---------------------------------------

def _tangential_state():
    return dict(fx=0.0, fy=0.0, fz=0.0, ux=0.0, uy=0.0, uz=0.0, t_star=0.0, t_2star=0.0, branch=LOAD,
                peeled=True)


def _tangential_step(s, slip, p, p_prev, p_c, r_red, e_star, g_star, mu, outer=True, slide=False):
    """One call of the engine's tangential_update with slip `slip` along +x, n = +z."""
    (s["fx"], s["fy"], s["fz"], s["ux"], s["uy"], s["uz"], s["t_star"], s["t_2star"], s["branch"], s["peeled"],
     sliding, k_t) = tangential_update(
        s["fx"], s["fy"], s["fz"], s["ux"], s["uy"], s["uz"], s["t_star"], s["t_2star"], s["branch"],
        s["peeled"], slip, 0.0, 0.0, 0.0, 0.0, 1.0, p, p_prev, p_c, r_red, e_star, g_star, mu, outer, slide, False)
    return sliding, k_t


#: SPEC 12 path 0 -> 0.6 -> 0 -> -0.6 -> +0.6 delta_s and T/(mu P_e) at each end.
MINDLIN_PATH = ((0.6, 0.74702), (0.0, -0.08166), (-0.6, -0.74702), (0.6, 0.74702))


def case_mindlin_masing(quick=False):
    """Mindlin loading / Masing unloading at constant P (post-peeling), driven through
    tangential_update with 1e4 steps per delta_s = 3 mu P_e/(16 G* a): T at the path's ends
    0.74702, -0.08166, -0.74702, +0.74702 mu P_e to 1e-4; the whole path against the
    closed-form curves of SPEC 12."""
    r_red, _, e_star, g_star, p_c, _, _ = _pair_constants()
    mu = Material().friction
    p = 0.5 * p_c
    p_e = p + 2.0 * p_c
    a = (0.75 * r_red * p_e / e_star) ** (1.0 / 3.0)  # Eq. 6
    delta_s = 3.0 * mu * p_e / (16.0 * g_star * a)
    per_unit = 10_000
    d = delta_s / per_unit
    s = _tangential_state()

    def mindlin(x):  # T/(mu P_e) on the virgin curve, x in delta_s
        return math.copysign(1.0 - (1.0 - abs(x)) ** 1.5, x)

    def masing(x_rev, t_rev, x):  # from the reversal (x_rev, t_rev), either direction
        sign = 1.0 if x > x_rev else -1.0
        return t_rev + sign * 2.0 * (1.0 - (1.0 - abs(x - x_rev) / 2.0) ** 1.5)

    out = []
    position, worst = 0, 0.0
    reversal = None
    for k, (target, printed) in enumerate(MINDLIN_PATH):
        goal = int(round(target * per_unit))
        direction = 1 if goal > position else -1
        while position != goal:
            _tangential_step(s, direction * d, p, p, p_c, r_red, e_star, g_star, mu)
            position += direction
            x = position / per_unit
            t = -s["fx"] / (mu * p_e)  # the spring resists the slip: T = -F_t . x
            exact = mindlin(x) if reversal is None else masing(*reversal, x)
            worst = max(worst, abs(t - exact))
        t_end = -s["fx"] / (mu * p_e)
        exact_end = mindlin(target) if reversal is None else masing(*reversal, target)
        out.append(check(f"T/(mu P_e) at leg {k + 1} end (delta = {target:+.1f} delta_s)", printed, t_end, 1e-4,
                         "abs", f"closed form {exact_end:+.6f}"))
        if k == 0:
            reversal = (target, t_end)
        elif k == 2:  # Masing from +0.6 reaches the virgin curve at -0.6; reloading starts there
            reversal = (target, t_end)
    out.append(check("largest |T - closed form| along the path [mu P_e]", 0.0, worst, 1e-4, "abs",
                     "1e4 steps per delta_s"))
    return out


def _peeling_radius(t, p, p_c, r_red, e_star, g_star, outer):
    """Eq. 5, written here independently of the engine."""
    root = math.sqrt(max(4.0 * p * p_c + 4.0 * p_c * p_c - t * t * e_star / (4.0 * g_star), 0.0))
    return (0.75 * r_red * (p + 2.0 * p_c + (root if outer else -root)) / e_star) ** (1.0 / 3.0)


def case_peeling(quick=False):
    """Peeling at constant P: dT/ddelta = 8 G* a(T), a from Eq. 5, until T_c =
    4 sqrt((P P_c + P_c^2) G*/E*); the driven law against solve_ivp, and the step at
    which peeling completes is the one where |T| reaches T_c."""
    from scipy.integrate import solve_ivp

    r_red, _, e_star, g_star, p_c, _, _ = _pair_constants()
    mu = Material().friction
    out = []
    for label, p_ratio, outer in (("P = 0, outer branch", 0.0, True), ("P = -0.8 P_c, inner branch", -0.8, False)):
        p = p_ratio * p_c
        t_c = 4.0 * math.sqrt((p * p_c + p_c * p_c) * g_star / e_star)
        out.append(check(f"{label}: T_c law", t_c, critical_tangential_force(p, p_c, g_star, e_star), 1e-14, "rel"))

        def rhs(_, y):
            return [8.0 * g_star * _peeling_radius(y[0], p, p_c, r_red, e_star, g_star, outer)]

        def reaches_t_c(_, y):
            return y[0] - t_c

        reaches_t_c.terminal = True
        a_start = _peeling_radius(0.0, p, p_c, r_red, e_star, g_star, outer)
        delta_guess = 2.0 * t_c / (8.0 * g_star * a_start)
        ref = solve_ivp(rhs, [0.0, delta_guess * 4], [0.0], events=reaches_t_c, dense_output=True, method="DOP853",
                        rtol=1e-12, atol=t_c * 1e-14)
        delta_c = ref.t_events[0][0]
        n = 20_000
        d = delta_c / n
        s = _tangential_state()
        s["peeled"] = False
        history = []
        completed_at = None
        for k in range(1, int(1.5 * n)):
            before = math.hypot(s["fx"], s["fy"])
            _tangential_step(s, d, p, p, p_c, r_red, e_star, g_star, mu, outer=outer)
            if s["peeled"]:
                completed_at = (k, before)
                break
            history.append(math.hypot(s["fx"], s["fy"]))
        history = np.array(history)
        worst = 0.0
        for frac in (0.25, 0.5, 0.75, 0.95):
            k = int(frac * n)
            worst = max(worst, abs(history[k - 1] - ref.sol(k * d)[0]) / t_c)
        # explicit Euler: global error <= (d/2) max|dT/ddelta'| ... ~ d/delta_c relative
        # the law is explicit (a from the step's starting T): first order, error ~ 1/n of T_c
        out.append(check(f"{label}: peeling T(delta) vs solve_ivp [T_c]", 0.0, worst, 1.0 / n, "abs",
                         f"{n} steps to T_c; first-order law, error ~ 1/n"))
        if completed_at is None:
            out.append(check_true(f"{label}: peeling completes", False))
            continue
        k, before = completed_at
        unclamped = before + 8.0 * g_star * _peeling_radius(before, p, p_c, r_red, e_star, g_star, outer) * d
        out.append(check_true(f"{label}: completes at the step |T| reaches T_c", before < t_c <= unclamped,
                              f"step {k}: |T| {before / t_c:.6f} -> {unclamped / t_c:.6f} T_c"))
        # one step of quantisation plus the first-order error of T
        out.append(check(f"{label}: slip at completion [delta_c of solve_ivp]", 1.0, k / n, 2.0 / n, "abs"))
        t_s = sliding_limit(p, p_c, mu, False)
        out.append(check(f"{label}: |F_t| after completion = T_s (T_c > T_s)", t_s, math.hypot(s["fx"], s["fy"]),
                         1e-12, "rel", f"T_c/T_s = {t_c / t_s:.4f}"))
    return out


def case_sliding_criteria(quick=False):
    """At P = -0.3 P_c, Eq. 7 gives 1.7151 mu P_c and Eq. 8 1.7000 mu P_c (SPEC 12); the
    paper's switch and the continuous option's crossing at -0.32523 P_c (SPEC 4)."""
    from scipy.optimize import brentq

    mp = _mp()
    _, _, _, _, p_c, _, _ = _pair_constants()
    mu = Material().friction
    p = -0.3 * p_c
    pm = -mp.mpf("0.3")
    sq = mp.sqrt(pm + 1)
    eq7_exact = float((pm + 2 + 2 * sq) * ((3 * pm + 4 + 4 * sq) / (3 * pm + 6 + 6 * sq)) ** 1.5)
    eq7 = sliding_limit_eq7(p, p_c, mu) / (mu * p_c)
    cross = brentq(lambda r: sliding_limit_eq7(r * p_c, p_c, mu) - mu * (r + 2.0) * p_c, -0.5, -0.31, xtol=1e-14)
    return [
        check("Eq. 7 at P = -0.3 P_c [mu P_c] vs SPEC 1.7151", 1.7151, eq7, 5e-5, "abs", f"engine {eq7:.8f}"),
        check("Eq. 7 at P = -0.3 P_c [mu P_c] vs mpmath", eq7_exact, eq7, 1e-13, "rel"),
        check("sliding limit at P = -0.3 P_c is Eq. 8 [mu P_c]", 1.7, sliding_limit(p, p_c, mu, False) / (mu * p_c),
              1e-13, "rel"),
        check("sliding limit just below -0.3 P_c is Eq. 7 [mu P_c]", eq7_exact,
              sliding_limit(p * (1 + 1e-12), p_c, mu, False) / (mu * p_c), 1e-10, "rel"),
        check("Eq. 7 = Eq. 8 at P/P_c (continuous option)", -0.32523, cross, 5e-6, "abs", f"{cross:.8f}"),
    ]


def case_oblique_sliding(quick=False):
    """Oblique sphere-wall impact in gross sliding (default wall, e = 0.90): tangential
    impulse mu (1 + e_m) m V_n with e_m the measured normal restitution (~0.891)."""
    material = Material()
    m = _mass()
    e_star = wall_parameters(material).effective_modulus
    v_n, v_t = 0.2, 1.0
    t_c = _hertz_contact_time(m, RADIUS, e_star, v_n)
    dt = t_c / 1000.0
    sim, _ = _wall_spheres([v_n], material, dt)
    sim.velocities[0, 0] = v_t
    _run_until_apart(sim, 5000, 100)
    e_m = sim.velocities[0, 2] / v_n
    impulse = m * (v_t - sim.velocities[0, 0])
    slip = sim.velocities[0, 0] - RADIUS * sim.angular_velocities[0, 1]  # v_c,x = v_x - l w_y
    mu = material.wall_friction
    return [
        check("normal restitution e_m of the oblique impact", DAMPED_HERTZ_RESTITUTION[0.90], e_m, 1e-4, "abs",
              "SPEC: 0.891 for the default wall"),
        check("tangential impulse / (mu (1 + e_m) m V_n)", 1.0, impulse / (mu * (1.0 + e_m) * m * v_n), 1e-3, "rel",
              "F_t first builds up to mu P over a few steps: ~1e-4 short at 1000 steps/contact"),
        check_true("slides throughout (slip speed still > 0 at separation)", slip > 0.0,
                   f"slip at separation {slip:.4f} m/s of {v_t} m/s"),
    ]


# -- cases: conservation, rebuilds, determinism (SPEC 1, 3, 12) ----------------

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
    # Rounding bound: Newton's third law and the SPEC 1 arms cancel exactly in each kick
    # (and a drift leaves x x v unchanged), so only rounding changes the totals: each step
    # rounds every m v and I w once (relative eps), at most steps * eps * scale if every
    # rounding had the same sign (random signs give ~ sqrt(steps) eps).
    bound = steps * np.finfo(float).eps
    note = (f"{n} spheres, {bonds0} bonds at start, {sim.bond_break_events} break events, "
            f"{sim.n_rebuilds} list builds, {steps} steps of {sim.dt:.2e} s")
    return {"momentum": dp / sp, "angular_momentum": dl / sl, "bound": bound, "note": note}


def case_conservation(quick=False):
    """Isolated adhesive cluster (gravity and wall off): total momentum and angular momentum
    (orbital + spin, with SPEC 1 arms l = R - alpha/2) stay constant to rounding."""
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
    """A small cluster impact is bit-identical with 1 and 2 numba threads (SPEC: no atomics,
    fixed summation order)."""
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


# -- registry ------------------------------------------------------------------

@dataclass(frozen=True)
class Case:
    """A verification case: `run(quick)` returns its results."""

    id: str
    spec: str
    run: Callable[[bool], list]


CASES = (
    Case("jkr-key-points", "JKR key points, forward a -> alpha, P, to 1e-12", case_jkr_key_points),
    Case("jkr-inversion", "JKR inversion alpha -> P to the accuracy of SPEC 3", case_jkr_inversion),
    Case("bond-cycle-energy", "energy per bond cycle W = 0.935503 P_c alpha_F", case_bond_cycle_energy),
    Case("hertz-wall", "Hertz sphere-wall: contact time, max overlap, |e^2-1|", case_hertz_wall),
    Case("damped-restitution", "damped Hertz wall: 0.89098 (e=0.90), 0.94536 (e=0.95)", case_damped_restitution),
    Case("sticking-undamped", "sticking velocity, no damping: pair 0.357, wall 0.4006 m/s, e at 2V_s",
         case_sticking_undamped),
    Case("sticking-damped", "sticking with damping: 1.1512 x V_s, e at 0.5/1/3 m/s", case_sticking_damped),
    Case("delta-scaling", "Delta = 12.77 (V/V_s)^2", case_delta_scaling),
    Case("mindlin-masing", "Mindlin loading / Masing unloading path", case_mindlin_masing),
    Case("peeling", "peeling dT/ddelta = 8G*a(T) up to T_c", case_peeling),
    Case("sliding-criteria", "Eq. 7 / Eq. 8 at P = -0.3 P_c", case_sliding_criteria),
    Case("oblique-sliding", "oblique gross sliding: impulse mu (1+e_m) m V_n", case_oblique_sliding),
    Case("conservation", "momentum and angular momentum of an isolated cluster", case_conservation),
    Case("bond-survives-rebuild", "bonded pair survives a rebuild in -alpha_F <= alpha < 0",
         case_bond_survives_rebuild),
    Case("determinism", "bit-identical with 1 and 2 threads", case_determinism),
)


def run_case(case: Case, quick=False):
    """Run one case; its results' names are prefixed with the case id. Restores numba's
    thread count afterwards. Returns (results, seconds)."""
    start = time.perf_counter()
    with _numba_threads(numba.get_num_threads()):
        results = case.run(quick)
    seconds = time.perf_counter() - start
    return [CaseResult(f"{case.id}: {r.name}", r.expected, r.measured, r.tolerance, r.kind, r.passed, r.note)
            for r in results], seconds


def run_cases(quick=False, select=None):
    """Run every case (or those whose id contains one of `select`) -> list[CaseResult]."""
    out = []
    for case in CASES:
        if select and not any(s in case.id for s in select):
            continue
        out.extend(run_case(case, quick)[0])
    return out
