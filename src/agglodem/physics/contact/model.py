"""Contact-model options (SPEC 3-5) and the one function that applies a contact.

Every option defaults to the paper's reading; every result file records them.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from enum import IntEnum
from typing import NamedTuple

from numba import njit

from ..._jit import INLINE, JIT
from ...config import check_known_keys
from ...errors import InputError
from ...state.contacts import BONDED, BRANCH, BREAKS, FT_X, FT_Y, FT_Z, JKR_ROOT, LOAD, P_PREV, PEELED, SLIDING
from ...state.contacts import T_2STAR, T_STAR, U_X, U_Y, U_Z
from .damping import normal_damping_force, tangential_damping_coefficient
from .normal import (
    MAX_TENSION_OVERLAP_RATIO,
    critical_overlap,
    hertz_contact_radius,
    hertz_normal_force,
    jkr_force_from_root,
    jkr_root_warm,
    pull_off_force,
    zero_load_radius,
)
from .tangential import tangential_update

#: t = sqrt(a/a0) when a bond forms at alpha = 0: (2/3)^(1/3).
BOND_FORMATION_ROOT = (2.0 / 3.0) ** (1.0 / 3.0)


class PullOffRadius(IntEnum):
    """Radius in P_c = 3 pi gamma R (SPEC 3)."""

    EFFECTIVE = 0  #: R* (Johnson, paper Eq. 5; default)
    PARTICLE = 1  #: R_i, the literal Table 1 reading (smaller sphere; the wall: R_i = R*)


class BondBreak(IntEnum):
    """Where a stretched JKR bond breaks (SPEC 3)."""

    TEAR_OFF = 0  #: alpha < -alpha_F (default)
    MAX_TENSION = 1  #: alpha < -0.48075 alpha_F, P = -P_c (as LAMMPS `jkr`)


class NormalDampingStiffness(IntEnum):
    """Stiffness in the normal dashpot (SPEC 5)."""

    JKR = 0  #: k_n = dP/dalpha, off where negative (default)
    HERTZ = 1  #: 2 E* a with the JKR radius (LAMMPS)


class TorqueArm(IntEnum):
    """Lever arm of tangential forces (SPEC 1)."""

    CONTACT = 0  #: l_i = R_i - alpha/2; conserves angular momentum (default)
    RADIUS = 1  #: R_i


_ENUMS = {
    "pull_off_radius": PullOffRadius,
    "bond_break": BondBreak,
    "normal_damping_stiffness": NormalDampingStiffness,
    "torque_arm": TorqueArm,
}


@dataclass(frozen=True, kw_only=True)
class ContactOptions:
    """Choices the paper leaves open (SPEC 3-5); defaults follow the paper.

    pull_off_radius : "effective" (R*) or "particle" (R_i).
    bond_break : "tear_off" (-alpha_F) or "max_tension" (-0.48075 alpha_F, LAMMPS).
    slide_during_peeling : apply the sliding limit during peeling too (default False).
    continuous_sliding_limit : T_s = min(Eq. 7, Eq. 8) (default False: switch at -0.3 P_c).
    normal_damping_stiffness : "jkr" (dP/dalpha) or "hertz" (2 E* a).
    torque_arm : "contact" (R - alpha/2) or "radius" (R).
    """

    pull_off_radius: str = "effective"
    bond_break: str = "tear_off"
    slide_during_peeling: bool = False
    continuous_sliding_limit: bool = False
    normal_damping_stiffness: str = "jkr"
    torque_arm: str = "contact"

    def __post_init__(self):
        for name, enum in _ENUMS.items():
            value = getattr(self, name)
            allowed = [m.name.lower() for m in enum]
            if value not in allowed:
                raise InputError(f"{name} must be one of {allowed}, got {value!r}")
        for name in ("slide_during_peeling", "continuous_sliding_limit"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(f"{name} must be true or false, got {getattr(self, name)!r}")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "ContactOptions":
        check_known_keys(cls, d, "contact options")
        return cls(**d)

    def flags(self) -> "ContactFlags":
        """The integer form the kernels take."""
        return ContactFlags(
            pull_off_radius=int(PullOffRadius[self.pull_off_radius.upper()]),
            bond_break=int(BondBreak[self.bond_break.upper()]),
            slide_during_peeling=bool(self.slide_during_peeling),
            continuous_sliding_limit=bool(self.continuous_sliding_limit),
            normal_damping_stiffness=int(NormalDampingStiffness[self.normal_damping_stiffness.upper()]),
            torque_arm=int(TorqueArm[self.torque_arm.upper()]),
        )


class ContactFlags(NamedTuple):
    """ContactOptions as plain ints and bools for numba kernels."""

    pull_off_radius: int
    bond_break: int
    slide_during_peeling: bool
    continuous_sliding_limit: bool
    normal_damping_stiffness: int
    torque_arm: int


@njit(**JIT)
def reset_history(hf, hi, row):
    """Forget a contact's history (a broken bond has no memory; SPEC 3). Keeps BREAKS."""
    for c in range(hf.shape[1]):
        hf[row, c] = 0.0
    hi[row, BONDED] = 0
    hi[row, PEELED] = 0
    hi[row, BRANCH] = LOAD
    hi[row, SLIDING] = 0


@njit(**JIT)
def contact_constants(surface_energy, radius_i, radius_j, reduced_radius, effective_modulus, flags):
    """(P_c [N], a0 [m], break overlap [m], maximum-tension overlap [m]) of a contact (SPEC 3).

    radius_j = 0 marks the wall (R* = R_i). Non-adhesive contacts (gamma = 0) give zeros.
    """
    if surface_energy <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    r_ref = reduced_radius
    if flags.pull_off_radius == 1:
        r_ref = min(radius_i, radius_j) if radius_j > 0.0 else radius_i
    p_c = pull_off_force(surface_energy, r_ref)
    a0 = zero_load_radius(p_c, reduced_radius, effective_modulus)
    alpha_f = critical_overlap(p_c, reduced_radius, effective_modulus)
    max_tension = MAX_TENSION_OVERLAP_RATIO * alpha_f
    return p_c, a0, (-alpha_f if flags.bond_break == 0 else max_tension), max_tension


@njit(**INLINE)
def apply_contact(
    hf, hi, row, overlap, nx, ny, nz, vcx, vcy, vcz,
    reduced_radius, reduced_mass, p_c, a0, break_overlap, max_tension_overlap, dt, params, flags,
):
    """Evaluate one contact and update its history row in place (SPEC 3-5).

    Geometry in: overlap alpha [m], unit normal n (from i to the other body),
    relative contact velocity v_c of i [m/s] at the half step, R* [m], m* [kg],
    and the constants of `contact_constants`; dt [s] (0: no slip increment).
    Returns (fx, fy, fz, tx, ty, tz, normal_force): the force on i [N], the whole
    tangential force on i incl. damping (tx, ty, tz) [N] for the torques, and the
    elastic normal force P [N]. All zero if there is no contact.
    """
    e_star = params.effective_modulus
    bonded = hi[row, BONDED] != 0
    if bonded:
        broken = overlap < break_overlap if p_c > 0.0 else overlap <= 0.0
        if broken:
            reset_history(hf, hi, row)
            if p_c > 0.0:
                hi[row, BREAKS] += 1
            return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    else:
        forms = overlap >= 0.0 if p_c > 0.0 else overlap > 0.0
        if not forms:
            return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        hi[row, BONDED] = 1
        hi[row, PEELED] = 1 if p_c == 0.0 else 0  # non-adhesive contacts start post-peeling
        hi[row, BRANCH] = LOAD
        for c in range(hf.shape[1]):
            hf[row, c] = 0.0
        hf[row, JKR_ROOT] = BOND_FORMATION_ROOT

    # normal force and stiffness (SPEC 3)
    if p_c > 0.0:
        t = jkr_root_warm(overlap * reduced_radius / (a0 * a0), hf[row, JKR_ROOT])
        hf[row, JKR_ROOT] = t
        a = a0 * t * t
        p = jkr_force_from_root(t, p_c)
        x = t * t * t
        k_n = 2.0 * e_star * a * (6.0 * x - 3.0) / (6.0 * x - 1.0)
    else:
        a = hertz_contact_radius(overlap, reduced_radius)
        p = hertz_normal_force(overlap, reduced_radius, e_star)
        k_n = 2.0 * e_star * a
    if not bonded:
        hf[row, P_PREV] = p  # Delta P = 0 at formation
    k_damp = k_n if flags.normal_damping_stiffness == 0 else 2.0 * e_star * a

    # relative velocity split, slip over the step (SPEC 1)
    vn = vcx * nx + vcy * ny + vcz * nz
    vtx, vty, vtz = vcx - vn * nx, vcy - vn * ny, vcz - vn * nz
    f_dn = normal_damping_force(params.damping, reduced_mass, k_damp, vn)

    outer = overlap >= max_tension_overlap
    (ftx, fty, ftz, ux, uy, uz, t_star, t_2star, branch, peeled, sliding, k_t) = tangential_update(
        hf[row, FT_X], hf[row, FT_Y], hf[row, FT_Z], hf[row, U_X], hf[row, U_Y], hf[row, U_Z],
        hf[row, T_STAR], hf[row, T_2STAR], hi[row, BRANCH], hi[row, PEELED] != 0,
        vtx * dt, vty * dt, vtz * dt, nx, ny, nz,
        p, hf[row, P_PREV], p_c, reduced_radius, e_star, params.effective_shear_modulus,
        params.friction, outer, flags.slide_during_peeling, flags.continuous_sliding_limit,
    )
    hf[row, FT_X], hf[row, FT_Y], hf[row, FT_Z] = ftx, fty, ftz
    hf[row, U_X], hf[row, U_Y], hf[row, U_Z] = ux, uy, uz
    hf[row, T_STAR], hf[row, T_2STAR] = t_star, t_2star
    hf[row, P_PREV] = p
    hi[row, BRANCH] = branch
    hi[row, PEELED] = 1 if peeled else 0
    hi[row, SLIDING] = 1 if sliding else 0

    # tangential damping after the sliding limit, not while sliding (SPEC 5)
    if not sliding:
        c_t = tangential_damping_coefficient(params.damping, reduced_mass, k_t)
        ftx -= c_t * vtx
        fty -= c_t * vty
        ftz -= c_t * vtz

    fn = p + f_dn
    return (-fn * nx + ftx, -fn * ny + fty, -fn * nz + ftz, ftx, fty, ftz, p)


@njit(**JIT)
def lever_arm(radius, overlap, torque_arm):
    """l = R - alpha/2 (default, SPEC 1) or R [m]."""
    return radius - 0.5 * overlap if torque_arm == 0 else radius
