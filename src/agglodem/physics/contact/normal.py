"""Normal contact laws: JKR after Thornton & Yin, and Hertz (docs/model.md#normal-contact).

Sign: overlap alpha > 0 in compression, < 0 while a bond is stretched;
P > 0 pushes the spheres apart. Radii and overlaps in m, forces in N,
moduli in Pa.
"""

import math

import numpy as np

from numba import njit

from ..._jit import INLINE, JIT

#: a/a0 at tear-off, 6^(-2/3); t = sqrt(a/a0) there is 6^(-1/3).
TEAR_OFF_T = 6.0 ** (-1.0 / 3.0)
#: alpha/alpha_F at maximum tension (P = -P_c, a = 2^(-2/3) a0).
MAX_TENSION_OVERLAP_RATIO = -0.4807498567691361
#: alpha_F in units of a0^2/R*: 48^(-1/3).
CRITICAL_OVERLAP_UNIT = 48.0 ** (-1.0 / 3.0)


@njit(**JIT)
def pull_off_force(surface_energy, reference_radius):
    """P_c = 3 pi gamma R [N] (docs/model.md#normal-contact; R = R* by default)."""
    return 3.0 * math.pi * surface_energy * reference_radius


@njit(**JIT)
def zero_load_radius(pull_off, reduced_radius, effective_modulus):
    """a0 = (3 R* P_c / E*)^(1/3) [m], the JKR contact radius at P = 0."""
    return (3.0 * reduced_radius * pull_off / effective_modulus) ** (1.0 / 3.0)


@njit(**JIT)
def critical_overlap(pull_off, reduced_radius, effective_modulus):
    """alpha_F = (3 P_c^2 / (16 R* E*^2))^(1/3) [m], the separation overlap is -alpha_F."""
    return (3.0 * pull_off * pull_off / (16.0 * reduced_radius * effective_modulus**2)) ** (1.0 / 3.0)


@njit(**JIT)
def jkr_overlap(contact_radius, zero_load_radius, reduced_radius):
    """alpha(a) = a^2/R* - (2/3) a0^(3/2) a^(1/2) / R* [m] (docs/model.md#normal-contact, exact)."""
    a = contact_radius
    return (a * a - 2.0 / 3.0 * zero_load_radius**1.5 * math.sqrt(a)) / reduced_radius


@njit(**JIT)
def jkr_normal_force(contact_radius, zero_load_radius, reduced_radius, effective_modulus):
    """P(a) = 4E*/(3R*) (a^3 - a0^(3/2) a^(3/2)) [N] (docs/model.md#normal-contact)."""
    a = contact_radius
    return 4.0 * effective_modulus / (3.0 * reduced_radius) * (a**3 - (zero_load_radius * a) ** 1.5)


@njit(**JIT)
def jkr_root(scaled_overlap):
    """Largest real root t of t^4 - (2/3) t - A = 0, clamped to t >= 6^(-1/3).

    A = alpha R*/a0^2 and t = sqrt(a/a0) (docs/model.md#normal-contact). Ferrari: with m the real root
    of the resolvent cubic m^3 + A m - 1/18 = 0 and s = sqrt(2m),
    t = (s + sqrt(4/(3s) - s^2)) / 2. The cubic is solved in its trigonometric
    (sinh / cosh) form, which has no cancellation for large A; one Newton step
    polishes the root away from tear-off, where f'(t) = 4t^3 - 2/3 vanishes.
    """
    big_a = scaled_overlap
    if big_a > 1e-6:
        q = math.sqrt(3.0 / big_a) / (12.0 * big_a)
        m = 2.0 * math.sqrt(big_a / 3.0) * math.sinh(math.asinh(q) / 3.0)
    elif big_a < -1e-6:
        q = math.sqrt(-3.0 / big_a) / (-12.0 * big_a)
        if q <= 1.0:  # at or beyond tear-off: the double root, clamped
            return TEAR_OFF_T
        m = 2.0 * math.sqrt(-big_a / 3.0) * math.cosh(math.acosh(q) / 3.0)
    else:
        # Cardano near A = 0, where the sinh/cosh forms divide by A
        d = math.sqrt(1.0 / 1296.0 + big_a**3 / 27.0)
        m = np.cbrt(1.0 / 36.0 + d) + np.cbrt(1.0 / 36.0 - d)
    s = math.sqrt(2.0 * m)
    disc = 4.0 / (3.0 * s) - s * s
    t = 0.5 * (s + math.sqrt(disc if disc > 0.0 else 0.0))
    if t <= TEAR_OFF_T:
        return TEAR_OFF_T
    slope = 4.0 * t**3 - 2.0 / 3.0
    if slope > 0.5:
        t -= (t**4 - 2.0 / 3.0 * t - big_a) / slope
    return t


#: Newton is used only where f'(t) = 4t^3 - 2/3 >= this (t >= 0.69, alpha >= -0.21 alpha_F);
#: nearer tear-off the closed form is used (the root is sqrt(eps)-conditioned there).
NEWTON_MIN_SLOPE = 0.6


@njit(**JIT)
def jkr_root_warm(scaled_overlap, guess):
    """The root of `jkr_root`, by Newton from `guess` (last step's t) where that is safe.

    Converges quadratically from a nearby guess (a few iterations per step);
    falls back to the closed form near tear-off, for a bad guess, or if
    Newton has not converged to rounding in 8 iterations.
    """
    t = guess
    for _ in range(8):
        t3 = t * t * t
        slope = 4.0 * t3 - 2.0 / 3.0
        if slope < NEWTON_MIN_SLOPE:
            return jkr_root(scaled_overlap)
        step = (t3 * t - 2.0 / 3.0 * t - scaled_overlap) / slope
        t -= step
        if abs(step) <= 1e-8 * t:
            # quadratic convergence (f''/2f' < 2 here): one more step reaches rounding
            t3 = t * t * t
            return t - (t3 * t - 2.0 / 3.0 * t - scaled_overlap) / (4.0 * t3 - 2.0 / 3.0)
    return jkr_root(scaled_overlap)


@njit(**JIT)
def jkr_contact_radius(overlap, zero_load_radius, reduced_radius):
    """JKR contact radius a(alpha) [m] on the branch a >= 6^(-2/3) a0 (docs/model.md#normal-contact)."""
    a0 = zero_load_radius
    t = jkr_root(overlap * reduced_radius / (a0 * a0))
    return a0 * t * t


@njit(**INLINE)
def jkr_force_from_root(t, pull_off):
    """P = 4 P_c (t^6 - t^3) [N] with t = sqrt(a/a0) (docs/model.md#normal-contact)."""
    t3 = t * t * t
    return 4.0 * pull_off * (t3 * t3 - t3)


@njit(**INLINE)
def jkr_stiffness(contact_radius, x, effective_modulus):
    """k_n = dP/dalpha = 2E*a (6x - 3)/(6x - 1) [N/m], x = (a/a0)^(3/2) (Table 1): the one formula."""
    return 2.0 * effective_modulus * contact_radius * (6.0 * x - 3.0) / (6.0 * x - 1.0)


@njit(**JIT)
def jkr_normal_stiffness(contact_radius, zero_load_radius, effective_modulus):
    """k_n = dP/dalpha = 2E*a (6x - 3)/(6x - 1), x = (a/a0)^(3/2) [N/m] (Table 1).

    Positive above maximum tension, zero there, negative towards tear-off.
    """
    return jkr_stiffness(contact_radius, (contact_radius / zero_load_radius) ** 1.5, effective_modulus)


@njit(**JIT)
def hertz_contact_radius(overlap, reduced_radius):
    """a = sqrt(R* alpha) [m] for alpha > 0, else 0."""
    return math.sqrt(reduced_radius * overlap) if overlap > 0.0 else 0.0


@njit(**JIT)
def hertz_normal_force(overlap, reduced_radius, effective_modulus):
    """P = (4/3) E* sqrt(R*) alpha^(3/2) [N] for alpha > 0, else 0 (docs/model.md#normal-contact)."""
    if overlap <= 0.0:
        return 0.0
    return 4.0 / 3.0 * effective_modulus * math.sqrt(reduced_radius) * overlap**1.5
