"""Contact damping, Eqs. 9-10 (docs/model.md#damping). Forces in N, stiffness in N/m, mass in kg."""

import math

from numba import njit

from ..._jit import INLINE


@njit(**INLINE)
def normal_damping_force(damping, reduced_mass, normal_stiffness, overlap_rate):
    """F_d^n = 2 beta sqrt(m* max(k_n, 0)) dalpha/dt [N], added to P (Eq. 9).

    Off where k_n < 0 (beyond maximum tension); never |k_n|, which diverges at tear-off.
    """
    # computed for every contact and selected (vectorises); max() keeps the square root real where unused
    force = 2.0 * damping * math.sqrt(max(reduced_mass * normal_stiffness, 0.0)) * overlap_rate
    return 0.0 if normal_stiffness <= 0.0 else force


@njit(**INLINE)
def tangential_damping_coefficient(damping, reduced_mass, tangential_stiffness):
    """c_t = 2 beta sqrt(m* k_t) [N s/m]; F_d^t = -c_t v_t (Eq. 10), k_t = 8 G* a theta."""
    coefficient = 2.0 * damping * math.sqrt(max(reduced_mass * tangential_stiffness, 0.0))
    return 0.0 if tangential_stiffness <= 0.0 else coefficient  # a select, as above


def restitution_damping_ratio(restitution):
    """beta = -ln e / sqrt(pi^2 + ln^2 e) (Eqs. 9-10); 0 for e = 1."""
    ln_e = math.log(restitution)
    return -ln_e / math.sqrt(math.pi**2 + ln_e**2)


def damping_law_coefficient(restitution, law):
    """The coefficient a damping law needs from the restitution e: beta ("restitution") or alpha ("tsuji")."""
    if law == "tsuji":
        from .lammps_jkr import tsuji_damping_coefficient

        return float(tsuji_damping_coefficient(restitution))
    return restitution_damping_ratio(restitution)
