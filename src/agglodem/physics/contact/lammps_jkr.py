"""Contact laws of the `lammps-jkr` model set: LAMMPS 29Sep2021 `pair_style granular`
(`jkr ... tangential mindlin NULL ... damping tsuji`) and `fix wall/gran granular
hertz/material ... tangential mindlin ... damping tsuji` (docs/lammps-jkr.md).

Only what LAMMPS computes differently from the default laws is here. Its JKR contact radius
and elastic force are the exact JKR relations of `normal.py` (the same functions of the
overlap, written in a closed form); its break point is `MAX_TENSION_OVERLAP_RATIO * alpha_F`.

Signs as in the rest of the package: n points from i to j, overlap alpha > 0 in compression,
P > 0 pushes the spheres apart, F_t is the force on i. SI units: m, s, kg, N, Pa.
Source lines cited as pair_granular.cpp:N and fix_wall_gran.cpp:N are those of
src/GRANULAR/ in Debian's lammps 20220106.git7586adbb6a ("29 Sep 2021 - Update 2").
"""

import math

from numba import njit

from ..._jit import INLINE, JIT
from .tangential import cap_at_sliding_limit, rotate_onto_plane

#: Coefficients c_0 .. c_6 of Tsuji's fit alpha(e) = sum c_k e^k (pair_granular.cpp:986-991).
TSUJI_POLYNOMIAL = (1.2728, -4.2783, 11.087, -22.348, 27.467, -18.022, 4.8218)

#: |h . n| k_t must exceed this times mu F_ncrit for LAMMPS to rotate the history
#: (EPSILON, pair_granular.cpp:53 and :456).
FRAME_UPDATE_TOLERANCE = 1e-10


@njit(**JIT)
def tsuji_damping_coefficient(restitution):
    """Tsuji's alpha(e) [-], the normal damping coefficient LAMMPS derives from its input e.

    alpha = 1.2728 - 4.2783 e + 11.087 e^2 - 22.348 e^3 + 27.467 e^4 - 18.022 e^5 + 4.8218 e^6
    (pair_granular.cpp:986-991; fix_wall_gran.cpp:535-539). Fitted by Tsuji et al. (1992) to the
    Hertz contact with the dashpot `tsuji_normal_damping_force`; alpha(1) = 0.0106, not 0.
    """
    e = restitution
    c = TSUJI_POLYNOMIAL
    return c[0] + e * (c[1] + e * (c[2] + e * (c[3] + e * (c[4] + e * (c[5] + e * c[6])))))


@njit(**INLINE)
def tsuji_stiffness(effective_modulus, contact_radius):
    """k = (4/3) E* a [N/m], the stiffness in LAMMPS's Tsuji dashpot (`knfac`).

    pair_granular.cpp:346 (JKR: a from the JKR closed form) and fix_wall_gran.cpp:1193-1198
    (Hertz: a = sqrt(R* alpha)). It is dP/dalpha of Hertz times 2/3, also for JKR contacts
    (never the JKR dP/dalpha). E* is the mixed modulus (`effective_modulus` of materials.py
    for pairs; `wall_effective_modulus_2021` for the wall).
    """
    return 4.0 / 3.0 * effective_modulus * contact_radius


@njit(**INLINE)
def tsuji_damping_prefactor(alpha_n, reduced_mass, stiffness):
    """eta_n = alpha sqrt(m* k) [N s/m] (`damp_normal_prefactor`, pair_granular.cpp:370-373).

    Both the normal dashpot and the tangential damping coefficient are multiples of it.
    """
    return alpha_n * math.sqrt(reduced_mass * stiffness)


@njit(**INLINE)
def tsuji_normal_damping_force(alpha_n, reduced_mass, stiffness, overlap_rate):
    """F_d^n = alpha sqrt(m* k) dalpha/dt [N], added to P (> 0 repels while approaching).

    LAMMPS: Fdamp = -eta_n v_nr with v_nr = (v_i - v_j) . (x_i - x_j)/r = -dalpha/dt
    (pair_granular.cpp:374). Applied at every contact, stretched JKR bonds included, and never
    clipped (no `limit_damping`, which LAMMPS refuses with jkr).
    """
    return tsuji_damping_prefactor(alpha_n, reduced_mass, stiffness) * overlap_rate


@njit(**INLINE)
def jkr_in_contact(overlap, bonded, break_overlap):
    """Whether a pair interacts this step (LAMMPS's touch test, pair_granular.cpp:266-280).

    Not bonded: alpha > 0 (r < R_i + R_j). Bonded: alpha > break_overlap, with break_overlap =
    MAX_TENSION_OVERLAP_RATIO * alpha_F < 0 (maximum tension, P = -P_c). Both are strict.
    """
    return overlap > (break_overlap if bonded else 0.0)


@njit(**INLINE)
def jkr_critical_normal_force(normal_force, pull_off):
    """F_ncrit = |P + 2 P_c| [N] for JKR contacts (pair_granular.cpp:412-414); P elastic."""
    return abs(normal_force + 2.0 * pull_off)


@njit(**INLINE)
def hertz_critical_normal_force(normal_force, damping_force):
    """F_ncrit = |P + F_d^n| [N] for Hertz contacts (fix_wall_gran.cpp:1255-1256).

    The damping force is inside: near the end of a wall impact P + F_d^n < 0 and the limit is
    mu |P + F_d^n|, not 0.
    """
    return abs(normal_force + damping_force)


@njit(**INLINE)
def linear_mindlin_step(hx, hy, hz, nx, ny, nz, dx, dy, dz, contact_radius, effective_shear_modulus,
                        tangential_damping, vx, vy, vz, friction, critical_normal_force):
    """One step of LAMMPS's `tangential mindlin` law (pair_granular.cpp:421-533).

    Inputs: the stored history h (hx, hy, hz) [m], an accumulated tangential displacement of i
    relative to j; the new unit normal n (either orientation); the slip of i over the step
    Delta delta (dx, dy, dz) [m] (LAMMPS: v_tr dt, tangential); the contact radius a [m]; G* [Pa];
    the tangential damping coefficient c_t [N s/m] (LAMMPS: x_gammat * eta_n); the tangential
    relative velocity of i at the contact v_t (vx, vy, vz) [m/s]; mu; F_ncrit [N].

    1. Rotate h onto the plane normal to n keeping |h|, where |h . n| k_t > 1e-10 mu F_ncrit.
    2. h += Delta delta.
    3. F_t = -k_t h - c_t v_t with k_t = 8 G* a.
    4. If |F_t| > mu F_ncrit (damping included): F_t is scaled to mu F_ncrit and h is set to
       the elastic part of the capped force, h = -(F_t + c_t v_t)/k_t; where h = 0, F_t = 0.

    Returns (hx, hy, hz [m], fx, fy, fz [N], sliding): the new history, the whole tangential
    force on i (damping included; it opposes the slip), and whether the cap acted.
    """
    k_t = 8.0 * effective_shear_modulus * contact_radius
    limit = friction * critical_normal_force
    rx, ry, rz = rotate_onto_plane(hx, hy, hz, nx, ny, nz)
    rotate = abs(hx * nx + hy * ny + hz * nz) * k_t > FRAME_UPDATE_TOLERANCE * limit
    hx = (rx if rotate else hx) + dx
    hy = (ry if rotate else hy) + dy
    hz = (rz if rotate else hz) + dz
    fx = -k_t * hx - tangential_damping * vx
    fy = -k_t * hy - tangential_damping * vy
    fz = -k_t * hz - tangential_damping * vz
    cx, cy, cz, sliding = cap_at_sliding_limit(fx, fy, fz, limit)
    has_history = hx * hx + hy * hy + hz * hz != 0.0
    # k_t = 0 only at a = 0 (a Hertz contact at alpha = 0), where F_t = 0 and the cap never acts
    inv_k = -1.0 / (k_t if k_t != 0.0 else 1.0)
    if sliding:
        if has_history:
            hx, hy, hz = inv_k * (cx + tangential_damping * vx), inv_k * (cy + tangential_damping * vy), \
                inv_k * (cz + tangential_damping * vz)
            fx, fy, fz = cx, cy, cz
        else:
            fx, fy, fz = 0.0, 0.0, 0.0
    return hx, hy, hz, fx, fy, fz, sliding


# -- set-up: the moduli LAMMPS forms from its inputs --------------------------------------


@njit(**JIT)
def pair_effective_modulus(youngs_modulus, poisson_ratio):
    """E* = E / (2 (1 - nu^2)) [Pa], `mix_stiffnessE` of two like spheres (pair_granular.cpp:1780-1784).

    LAMMPS stores (4/3) E* (pair_granular.cpp:1008-1011) and multiplies by 3/4 before JKR
    (pair_granular.cpp:267). Mixed types without their own pair_coeff get E* without the 4/3
    (pair_granular.cpp:1217-1219, a 2021 bug); this model set has one type.
    """
    return 1.0 / (2.0 * (1.0 - poisson_ratio * poisson_ratio) / youngs_modulus)


@njit(**JIT)
def pair_tangential_stiffness_factor(youngs_modulus, poisson_ratio):
    """8 G* [Pa] for `mindlin NULL`, 1/G* = 2 x 2 (2 - nu)(1 + nu)/E (pair_granular.cpp:1021-1023, 1790-1794).

    The same G* as 1/G* = (2 - nu1)/G1 + (2 - nu2)/G2; k_t = 8 G* a per contact.
    """
    return 8.0 / (2.0 * 2.0 * (2.0 - poisson_ratio) * (1.0 + poisson_ratio) / youngs_modulus)


@njit(**JIT)
def wall_effective_modulus_2021(youngs_modulus_input, poisson_ratio):
    """E* of `fix wall/gran ... hertz/material E e nu` in 2021: E / (2 (1 - nu)) [Pa] (fix_wall_gran.cpp:160).

    Not E/(2(1 - nu^2)) (a wall of the particle material): pass E_in = E/(1 + nu) to get that.
    """
    return youngs_modulus_input / (2.0 * (1.0 - poisson_ratio))


@njit(**JIT)
def wall_tangential_stiffness_factor_2021(youngs_modulus_input, poisson_ratio):
    """k_t/a of the wall's `mindlin NULL` in 2021: E (2 - nu)(1 + nu)/4 [Pa] (fix_wall_gran.cpp:248).

    Not 8 G* = 2E/((2 - nu)(1 + nu)): pass the stiffness 8 G* explicitly instead of NULL.
    """
    return youngs_modulus_input / 4.0 * (2.0 - poisson_ratio) * (1.0 + poisson_ratio)
