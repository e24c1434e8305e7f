"""Contact damping, Eqs. 9-10 (SPEC 5). Forces in N, stiffness in N/m, mass in kg."""

import math

from numba import njit

from ..._jit import JIT


@njit(**JIT)
def normal_damping_force(damping, reduced_mass, normal_stiffness, overlap_rate):
    """F_d^n = 2 beta sqrt(m* max(k_n, 0)) dalpha/dt [N], added to P (Eq. 9).

    Off where k_n < 0 (beyond maximum tension); never |k_n|, which diverges at tear-off.
    """
    if normal_stiffness <= 0.0:
        return 0.0
    return 2.0 * damping * math.sqrt(reduced_mass * normal_stiffness) * overlap_rate


@njit(**JIT)
def tangential_damping_coefficient(damping, reduced_mass, tangential_stiffness):
    """c_t = 2 beta sqrt(m* k_t) [N s/m]; F_d^t = -c_t v_t (Eq. 10), k_t = 8 G* a theta."""
    if tangential_stiffness <= 0.0:
        return 0.0
    return 2.0 * damping * math.sqrt(reduced_mass * tangential_stiffness)
