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
from .tangential import tangential_advance, tangential_prepare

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
def begin_contact(hf, hi, row, overlap, p_c, break_overlap):
    """Bond bookkeeping of a contact at overlap alpha [m] (SPEC 3).

    Breaks a bond stretched past `break_overlap` (history reset, one more break
    counted) and forms one at alpha >= 0 (alpha > 0 without adhesion).
    Returns (in contact, formed at this step).
    """
    if hi[row, BONDED] != 0:
        broken = overlap < break_overlap if p_c > 0.0 else overlap <= 0.0
        if broken:
            reset_history(hf, hi, row)
            if p_c > 0.0:
                hi[row, BREAKS] += 1
            return False, False
        return True, False
    forms = overlap >= 0.0 if p_c > 0.0 else overlap > 0.0
    if not forms:
        return False, False
    hi[row, BONDED] = 1
    hi[row, PEELED] = 1 if p_c == 0.0 else 0  # non-adhesive contacts start post-peeling
    hi[row, BRANCH] = LOAD
    for c in range(hf.shape[1]):
        hf[row, c] = 0.0
    hf[row, JKR_ROOT] = BOND_FORMATION_ROOT
    return True, True


@njit(**INLINE)
def invert_jkr(hf, row, overlap, reduced_radius, a0):
    """t = sqrt(a/a0) of an adhesive contact at overlap alpha, into its history row (SPEC 3)."""
    hf[row, JKR_ROOT] = jkr_root_warm(overlap * reduced_radius / (a0 * a0), hf[row, JKR_ROOT])


@njit(**INLINE)
def jkr_state(t, p_c, a0, effective_modulus):
    """(a [m], P [N], k_n = dP/dalpha [N/m]) of an adhesive contact from t = sqrt(a/a0) (SPEC 3)."""
    a = a0 * t * t
    p = jkr_force_from_root(t, p_c)
    x = t * t * t
    return a, p, 2.0 * effective_modulus * a * (6.0 * x - 3.0) / (6.0 * x - 1.0)


@njit(**INLINE)
def hertz_state(overlap, reduced_radius, effective_modulus):
    """(a [m], P [N], k_n [N/m]) of a non-adhesive contact (SPEC 3)."""
    a = hertz_contact_radius(overlap, reduced_radius)
    return a, hertz_normal_force(overlap, reduced_radius, effective_modulus), 2.0 * effective_modulus * a


@njit(**INLINE)
def normal_state(t, overlap, reduced_radius, p_c, a0, effective_modulus):
    """`jkr_state` from the root t for an adhesive contact (P_c > 0), else `hertz_state` from alpha."""
    if p_c > 0.0:
        return jkr_state(t, p_c, a0, effective_modulus)
    return hertz_state(overlap, reduced_radius, effective_modulus)


@njit(**INLINE)
def prepare_from_state(a, p, k_n, overlap, nx, ny, nz, vcx, vcy, vcz, fx, fy, fz, ux, uy, uz, peeled,
                       reduced_radius, reduced_mass, p_c, max_tension_overlap, params, flags):
    """Normal dashpot and `tangential_prepare` of a contact in the normal state (a, P, k_n) (SPEC 4-5).

    Takes the history values (F_t, u, peeled) and returns values only, with no
    branch (selects), so that the pair loop's pass over a block vectorises.
    Returns `contact_prepare`'s tuple.
    """
    e_star = params.effective_modulus
    k_damp = k_n if flags.normal_damping_stiffness == 0 else 2.0 * e_star * a
    # relative velocity split (SPEC 1)
    vn = vcx * nx + vcy * ny + vcz * nz
    vtx, vty, vtz = vcx - vn * nx, vcy - vn * ny, vcz - vn * nz
    f_dn = normal_damping_force(params.damping, reduced_mass, k_damp, vn)
    fx, fy, fz, ux, uy, uz, radicand, a_t = tangential_prepare(
        fx, fy, fz, ux, uy, uz, peeled, nx, ny, nz, p, p_c, reduced_radius, e_star,
        params.effective_shear_modulus, overlap >= max_tension_overlap)
    return p, f_dn, vtx, vty, vtz, fx, fy, fz, ux, uy, uz, radicand, a_t


@njit(**INLINE)
def contact_prepare(hf, hi, row, formed, overlap, nx, ny, nz, vcx, vcy, vcz,
                    reduced_radius, reduced_mass, p_c, a0, max_tension_overlap, params, flags):
    """Normal force, normal dashpot and `tangential_prepare` of a contact in contact (SPEC 3-5).

    Needs `invert_jkr` first (adhesive contacts). Returns (P [N], normal dashpot
    force [N], tangential velocity v_t [m/s] (3), the rotated F_t [N] (3) and u (3),
    the peeling radicand [N^2], the tangential contact radius [m]) for
    `contact_finish`.
    """
    a, p, k_n = normal_state(hf[row, JKR_ROOT], overlap, reduced_radius, p_c, a0, params.effective_modulus)
    if formed:
        hf[row, P_PREV] = p  # Delta P = 0 at formation
    return prepare_from_state(a, p, k_n, overlap, nx, ny, nz, vcx, vcy, vcz, hf[row, FT_X], hf[row, FT_Y],
                              hf[row, FT_Z], hf[row, U_X], hf[row, U_Y], hf[row, U_Z], hi[row, PEELED] != 0,
                              reduced_radius, reduced_mass, p_c, max_tension_overlap, params, flags)


@njit(**INLINE)
def contact_finish(hf, hi, row, nx, ny, nz, p, f_dn, vtx, vty, vtz, fx, fy, fz, ux, uy, uz, radicand, a_t,
                   reduced_mass, p_c, dt, params, flags):
    """The tangential step and damping from `contact_prepare`'s output; updates the history row.

    Returns (fx, fy, fz, tx, ty, tz, normal_force) as `apply_contact`.
    """
    # slip over the step: v_t dt (SPEC 1)
    (ftx, fty, ftz, ux, uy, uz, t_star, t_2star, branch, peeled, sliding, k_t) = tangential_advance(
        fx, fy, fz, ux, uy, uz, radicand, a_t, hf[row, T_STAR], hf[row, T_2STAR], hi[row, BRANCH],
        hi[row, PEELED] != 0, vtx * dt, vty * dt, vtz * dt, p, hf[row, P_PREV], p_c,
        params.effective_modulus, params.effective_shear_modulus, params.friction,
        flags.slide_during_peeling, flags.continuous_sliding_limit)
    hf[row, FT_X], hf[row, FT_Y], hf[row, FT_Z] = ftx, fty, ftz
    hf[row, U_X], hf[row, U_Y], hf[row, U_Z] = ux, uy, uz
    hf[row, T_STAR], hf[row, T_2STAR] = t_star, t_2star
    hf[row, P_PREV] = p
    hi[row, BRANCH] = branch
    hi[row, PEELED] = 1 if peeled else 0
    hi[row, SLIDING] = 1 if sliding else 0

    return damped_contact_force(nx, ny, nz, p, f_dn, ftx, fty, ftz, vtx, vty, vtz, k_t, sliding,
                                reduced_mass, params.damping) + (p,)


@njit(**INLINE)
def damped_contact_force(nx, ny, nz, p, f_dn, ftx, fty, ftz, vtx, vty, vtz, k_t, sliding, reduced_mass, damping):
    """(force on i [N] (3), whole tangential force [N] (3)) from P, the normal dashpot and the spring F_t.

    Tangential damping acts after the sliding limit, not while sliding (SPEC 5).
    """
    if not sliding:
        c_t = tangential_damping_coefficient(damping, reduced_mass, k_t)
        ftx -= c_t * vtx
        fty -= c_t * vty
        ftz -= c_t * vtz
    fn = p + f_dn
    return (-fn * nx + ftx, -fn * ny + fty, -fn * nz + ftz, ftx, fty, ftz)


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

    The pair loop calls the four stages itself, each for a block of contacts
    (integrate/stepper.py); the wall contact calls this.
    """
    in_contact, formed = begin_contact(hf, hi, row, overlap, p_c, break_overlap)
    if not in_contact:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    if p_c > 0.0:
        invert_jkr(hf, row, overlap, reduced_radius, a0)
    (p, f_dn, vtx, vty, vtz, fx, fy, fz, ux, uy, uz, radicand, a_t) = contact_prepare(
        hf, hi, row, formed, overlap, nx, ny, nz, vcx, vcy, vcz, reduced_radius, reduced_mass, p_c, a0,
        max_tension_overlap, params, flags)
    return contact_finish(hf, hi, row, nx, ny, nz, p, f_dn, vtx, vty, vtz, fx, fy, fz, ux, uy, uz, radicand, a_t,
                          reduced_mass, p_c, dt, params, flags)


@njit(**JIT)
def lever_arm(radius, overlap, torque_arm):
    """l = R - alpha/2 (default, SPEC 1) or R [m]."""
    return radius - 0.5 * overlap if torque_arm == 0 else radius
