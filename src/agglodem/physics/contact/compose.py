"""The one composition of a contact: normal law, damping, tangential law, in a fixed order.

Every contact, pair or wall, is evaluated here, a block of contacts at a time.
A caller (the pair loop, the wall loop in integrate/stepper.py) measures the
geometry of each contact, does its bond bookkeeping with `begin_contact`, fills
one column of a block's stage data with `stage_contact`, and calls
`evaluate_block`, which runs, for every contact of the block:

  1. the normal law's state: the JKR inversion (adhesive contacts), then
     (a, P, k_n) from the JKR relations, or from Hertz where P_c = 0;
  2. the damping law's normal dashpot, and the tangential law's preparation
     (the spring rotated onto the new tangent plane, the contact radius it uses);
  3. the tangential step and its dashpot, as the model's tangential law says;
  4. the write-back of the contact's history row.

It leaves the force on i, the whole tangential force on i (for the torques) and
the elastic normal force P in the stage data; the caller turns them into its
terms (pair: force on i and torques on i and j; wall: force and torque on i).

The stage data hold one column per contact, so a pass reads each quantity
contiguously; the passes of steps 1-3 that need no branch are written with
selects only and LLVM vectorises them (4 contacts per instruction). Wherever a
contact's step needs a branch (peeling ends during the step, sliding while
peeling, Eq. 7's limit) it is taken by `contact_finish`, one contact at a time,
with the same operations in the same order: results do not depend on which
pass took a contact, nor on how contacts are grouped into blocks.

The model's slots arrive as the integers of `ContactFlags` (model.py); a slot's
branch is the same for every contact of a block, so it costs nothing per contact.
"""

import numpy as np
from numba import njit

from ..._jit import INLINE, JIT
from .history import (BONDED, BRANCH, BREAKS, FT_X, FT_Y, FT_Z, JKR_ROOT, LOAD, P_PREV, PEELED, SLIDING, T_2STAR,
                      T_STAR, U_X, U_Y, U_Z)
from .damping import normal_damping_force, tangential_damping_coefficient
from .normal import (MAX_TENSION_OVERLAP_RATIO, critical_overlap, hertz_contact_radius, hertz_normal_force,
                     jkr_force_from_root, jkr_root_warm, jkr_stiffness, pull_off_force, zero_load_radius)
from .lammps_jkr import (hertz_critical_normal_force, jkr_critical_normal_force, linear_mindlin_step,
                         tsuji_damping_prefactor, tsuji_stiffness)
from .slots import (BREAK_TEAR_OFF, DAMPING_STIFFNESS_JKR, NORMAL_HERTZ, PULL_OFF_PARTICLE, TANGENTIAL_LINEAR,
                    TANGENTIAL_THORNTON_YIN, TORQUE_ARM_CONTACT, TORQUE_ARM_LAMMPS, TORQUE_ARM_RADIUS)
from .tangential import (cap_at_sliding_limit, mindlin_increment, peeling_increment, sliding_limit_eq8,
                         sliding_limit_needs_eq7, tangential_advance, tangential_prepare)

#: t = sqrt(a/a0) when a bond forms at alpha = 0: (2/3)^(1/3).
BOND_FORMATION_ROOT = (2.0 / 3.0) ** (1.0 / 3.0)

#: Contacts per block: a block's stage data (N_STAGE x 128 floats) stay in L1/L2.
BLOCK = 128

# Rows of a block's stage data (one column per contact): geometry, the contact's constants,
# its history, ...
(_OVERLAP, NX, NY, NZ, _VCX, _VCY, _VCZ, _FORMED, _R_RED, _M_RED, _P_C, _A0,
 _MAX_TENSION, _ROOT, _FT_X, _FT_Y, _FT_Z, _U_X, _U_Y, _U_Z, _PEELED) = range(21)
# ... the prepared values of step 2, ...
_PREPARED = 21
(_P, _F_DN, _VT_X, _VT_Y, _VT_Z, _FR_X, _FR_Y, _FR_Z, _UR_X, _UR_Y, _UR_Z, _RADICAND, _A_T) = range(
    _PREPARED, _PREPARED + 13)
# ... the tangential step where a vectorised pass took it (_STEP): spring F_t, force on i, tangential
# force on i, and after peeling the new u, T*, T**, branch and sliding flag ...
(_STEP, _FS_X, _FS_Y, _FS_Z, FORCE_X, FORCE_Y, FORCE_Z, TANGENTIAL_X, TANGENTIAL_Y, TANGENTIAL_Z, _NEW_U_X,
 _NEW_U_Y, _NEW_U_Z, _NEW_T_STAR, _NEW_T_2STAR, _NEW_BRANCH, _NEW_SLIDING) = range(_PREPARED + 13, _PREPARED + 30)
# ... and the history that step reads (copied in only for the blocks that take it).
(_T_STAR, _T_2STAR, _BRANCH, _P_PREV) = range(_PREPARED + 30, _PREPARED + 34)
# the linear spring (LAMMPS) keeps its normal dashpot coefficient eta_n [N s/m] where the
# Thornton-Yin law keeps the peeling radicand, and its new history in the spring-force rows
_ETA_N = _RADICAND
# Two rows the caller keeps for itself (the pair loop: the torque arms of i and j).
CALLER_A, CALLER_B = _PREPARED + 34, _PREPARED + 35
N_STAGE = _PREPARED + 36
#: Rows the callers read after `evaluate_block`: force on i [N] (FORCE_*), whole tangential
#: force on i incl. damping [N] (TANGENTIAL_*), and the elastic normal force P [N].
NORMAL_FORCE = _P
# _STEP: the contact's tangential step is left to `contact_finish`, or was taken while peeling, or
# after peeling (Mindlin-Deresiewicz with Eq. 8's sliding limit), or by the linear spring
_STEP_SCALAR, _STEP_PEELING, _STEP_MINDLIN, _STEP_LINEAR = 0.0, 1.0, 2.0, 3.0


@njit(**JIT)
def reset_history(hf, hi, row):
    """Forget a contact's history (a broken bond has no memory; docs/model.md#normal-contact). Keeps BREAKS."""
    for c in range(hf.shape[1]):
        hf[row, c] = 0.0
    hi[row, BONDED] = 0
    hi[row, PEELED] = 0
    hi[row, BRANCH] = LOAD
    hi[row, SLIDING] = 0


@njit(**JIT)
def contact_constants(surface_energy, radius_i, radius_j, reduced_radius, effective_modulus, flags):
    """(P_c [N], a0 [m], break overlap [m], maximum-tension overlap [m]) of a contact (docs/model.md#normal-contact).

    The normal law's constants: radius_j = 0 marks the wall (R* = R_i). A contact
    without adhesion (gamma = 0, or the Hertz normal law) gives zeros.
    """
    if surface_energy <= 0.0 or flags.normal == NORMAL_HERTZ:
        return 0.0, 0.0, 0.0, 0.0
    r_ref = reduced_radius
    if flags.pull_off_radius == PULL_OFF_PARTICLE:
        r_ref = min(radius_i, radius_j) if radius_j > 0.0 else radius_i
    p_c = pull_off_force(surface_energy, r_ref)
    a0 = zero_load_radius(p_c, reduced_radius, effective_modulus)
    alpha_f = critical_overlap(p_c, reduced_radius, effective_modulus)
    max_tension = MAX_TENSION_OVERLAP_RATIO * alpha_f
    return p_c, a0, (-alpha_f if flags.bond_break == BREAK_TEAR_OFF else max_tension), max_tension


@njit(**INLINE)
def begin_contact(hf, hi, row, overlap, p_c, break_overlap, flags):
    """Bond bookkeeping of a contact at overlap alpha [m] (the normal law's life cycle, docs/model.md#normal-contact).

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
    # only the Thornton-Yin law peels, and only adhesive contacts: the others start post-peeling
    hi[row, PEELED] = 1 if p_c == 0.0 or flags.tangential != TANGENTIAL_THORNTON_YIN else 0
    hi[row, BRANCH] = LOAD
    for c in range(hf.shape[1]):
        hf[row, c] = 0.0
    hf[row, JKR_ROOT] = BOND_FORMATION_ROOT
    return True, True


@njit(**INLINE)
def stage_contact(stage, rows, m, row, overlap, nx, ny, nz, vcx, vcy, vcz, formed, reduced_radius, reduced_mass,
                  p_c, a0, max_tension_overlap, hf, hi):
    """Put contact `row` into column m of a block: geometry, constants and history.

    overlap alpha [m], unit normal n from i to the other body, relative contact
    velocity v_c of i at the half step [m/s], R* [m], m* [kg], and the constants
    of `contact_constants`. Returns m + 1.
    """
    stage[_OVERLAP, m] = overlap
    stage[NX, m] = nx
    stage[NY, m] = ny
    stage[NZ, m] = nz
    stage[_VCX, m] = vcx
    stage[_VCY, m] = vcy
    stage[_VCZ, m] = vcz
    stage[_FORMED, m] = 1.0 if formed else 0.0
    stage[_R_RED, m] = reduced_radius
    stage[_M_RED, m] = reduced_mass
    stage[_P_C, m] = p_c
    stage[_A0, m] = a0
    stage[_MAX_TENSION, m] = max_tension_overlap
    stage[_FT_X, m] = hf[row, FT_X]
    stage[_FT_Y, m] = hf[row, FT_Y]
    stage[_FT_Z, m] = hf[row, FT_Z]
    stage[_U_X, m] = hf[row, U_X]
    stage[_U_Y, m] = hf[row, U_Y]
    stage[_U_Z, m] = hf[row, U_Z]
    stage[_PEELED, m] = 1.0 if hi[row, PEELED] != 0 else 0.0
    rows[m] = row
    return m + 1


@njit(**INLINE)
def invert_jkr(hf, row, overlap, reduced_radius, a0):
    """t = sqrt(a/a0) of an adhesive contact at overlap alpha, into its history row (docs/model.md#normal-contact)."""
    hf[row, JKR_ROOT] = jkr_root_warm(overlap * reduced_radius / (a0 * a0), hf[row, JKR_ROOT])


@njit(**INLINE)
def jkr_state(t, p_c, a0, effective_modulus):
    """(a [m], P [N], k_n = dP/dalpha [N/m]) of an adhesive contact from t = sqrt(a/a0) (docs/model.md#normal-contact).

    k_n = 2E*a (6x - 3)/(6x - 1) with x = (a/a0)^(3/2) = t^3 (Table 1).
    """
    a = a0 * t * t
    return a, jkr_force_from_root(t, p_c), jkr_stiffness(a, t * t * t, effective_modulus)


@njit(**INLINE)
def hertz_state(overlap, reduced_radius, effective_modulus):
    """(a [m], P [N], k_n [N/m]) of a non-adhesive contact (docs/model.md#normal-contact)."""
    a = hertz_contact_radius(overlap, reduced_radius)
    return a, hertz_normal_force(overlap, reduced_radius, effective_modulus), 2.0 * effective_modulus * a


@njit(**INLINE)
def normal_state(t, overlap, reduced_radius, p_c, a0, effective_modulus):
    """`jkr_state` from the root t for an adhesive contact (P_c > 0), else `hertz_state` from alpha."""
    if p_c > 0.0:
        return jkr_state(t, p_c, a0, effective_modulus)
    return hertz_state(overlap, reduced_radius, effective_modulus)


@njit(**INLINE)
def damping_stiffness(a, k_n, effective_modulus, flags):
    """The stiffness in the normal dashpot [N/m]: k_n = dP/dalpha (default) or 2 E* a (docs/model.md#damping)."""
    return k_n if flags.normal_damping_stiffness == DAMPING_STIFFNESS_JKR else 2.0 * effective_modulus * a


@njit(**INLINE)
def prepare_from_state(a, p, k_n, overlap, nx, ny, nz, vcx, vcy, vcz, fx, fy, fz, ux, uy, uz, peeled,
                       reduced_radius, reduced_mass, p_c, max_tension_overlap, params, flags):
    """Step 2 of a contact in the normal state (a, P, k_n): normal dashpot and `tangential_prepare`.

    Takes the history values (F_t, u, peeled) and returns values only, with no
    branch (selects), so that a pass over a block vectorises. Returns
    (P [N], normal dashpot force [N], v_t [m/s] (3), the rotated F_t [N] (3) and
    u (3), the peeling radicand [N^2], the tangential contact radius [m]).
    """
    e_star = params.effective_modulus
    k_damp = damping_stiffness(a, k_n, e_star, flags)
    # relative velocity split (docs/model.md#conventions)
    vn = vcx * nx + vcy * ny + vcz * nz
    vtx, vty, vtz = vcx - vn * nx, vcy - vn * ny, vcz - vn * nz
    f_dn = normal_damping_force(params.damping, reduced_mass, k_damp, vn)
    fx, fy, fz, ux, uy, uz, radicand, a_t = tangential_prepare(
        fx, fy, fz, ux, uy, uz, peeled, nx, ny, nz, p, p_c, reduced_radius, e_star,
        params.effective_shear_modulus, overlap >= max_tension_overlap)
    return p, f_dn, vtx, vty, vtz, fx, fy, fz, ux, uy, uz, radicand, a_t


@njit(**INLINE)
def _prepare_into(stage, k, a, p, k_n, params, flags):
    """`prepare_from_state` for contact k of a block, from its stage column into it."""
    (p, f_dn, vtx, vty, vtz, fx, fy, fz, ux, uy, uz, radicand, a_t) = prepare_from_state(
        a, p, k_n, stage[_OVERLAP, k], stage[NX, k], stage[NY, k], stage[NZ, k], stage[_VCX, k],
        stage[_VCY, k], stage[_VCZ, k], stage[_FT_X, k], stage[_FT_Y, k], stage[_FT_Z, k], stage[_U_X, k],
        stage[_U_Y, k], stage[_U_Z, k], stage[_PEELED, k] != 0.0, stage[_R_RED, k], stage[_M_RED, k],
        stage[_P_C, k], stage[_MAX_TENSION, k], params, flags)
    stage[_P, k] = p
    stage[_F_DN, k] = f_dn
    stage[_VT_X, k] = vtx
    stage[_VT_Y, k] = vty
    stage[_VT_Z, k] = vtz
    stage[_FR_X, k] = fx
    stage[_FR_Y, k] = fy
    stage[_FR_Z, k] = fz
    stage[_UR_X, k] = ux
    stage[_UR_Y, k] = uy
    stage[_UR_Z, k] = uz
    stage[_RADICAND, k] = radicand
    stage[_A_T, k] = a_t


@njit(**INLINE)
def damped_contact_force(nx, ny, nz, p, f_dn, ftx, fty, ftz, vtx, vty, vtz, k_t, sliding, reduced_mass, damping):
    """(force on i [N] (3), whole tangential force [N] (3)) from P, the normal dashpot and the spring F_t.

    Tangential damping acts after the sliding limit, not while sliding (docs/model.md#damping).
    """
    if not sliding:
        c_t = tangential_damping_coefficient(damping, reduced_mass, k_t)
        ftx -= c_t * vtx
        fty -= c_t * vty
        ftz -= c_t * vtz
    fn = p + f_dn
    return (-fn * nx + ftx, -fn * ny + fty, -fn * nz + ftz, ftx, fty, ftz)


@njit(**INLINE)
def _store_step(stage, k, step, fx, fy, fz, k_t, sliding, params):
    """Store a vectorised pass's step of contact k: `_STEP`, the spring F_t and the damped forces."""
    fix, fiy, fiz, ftx, fty, ftz = damped_contact_force(
        stage[NX, k], stage[NY, k], stage[NZ, k], stage[_P, k], stage[_F_DN, k], fx, fy, fz,
        stage[_VT_X, k], stage[_VT_Y, k], stage[_VT_Z, k], k_t, sliding, stage[_M_RED, k], params.damping)
    stage[_STEP, k] = step
    stage[_FS_X, k] = fx
    stage[_FS_Y, k] = fy
    stage[_FS_Z, k] = fz
    stage[FORCE_X, k] = fix
    stage[FORCE_Y, k] = fiy
    stage[FORCE_Z, k] = fiz
    stage[TANGENTIAL_X, k] = ftx
    stage[TANGENTIAL_Y, k] = fty
    stage[TANGENTIAL_Z, k] = ftz


@njit(**INLINE)
def _peeling_increment_at(stage, k, dt, params, flags):
    """The peeling step of contact k of a block: (F_t [N] (3), k_t [N/m], whether it applies).

    It applies where the bond has not peeled, peels before and after the increment,
    and no sliding limit acts while peeling.
    """
    fx, fy, fz, radicand, k_t = peeling_increment(
        stage[_FR_X, k], stage[_FR_Y, k], stage[_FR_Z, k], stage[_A_T, k], stage[_VT_X, k] * dt,
        stage[_VT_Y, k] * dt, stage[_VT_Z, k] * dt, stage[_P, k], stage[_P_C, k], params.effective_modulus,
        params.effective_shear_modulus)
    peeling = (stage[_PEELED, k] == 0.0 and stage[_RADICAND, k] > 0.0 and radicand > 0.0
               and not flags.slide_during_peeling)
    return fx, fy, fz, k_t, peeling


@njit(**INLINE)
def _peeling_step_into(stage, k, dt, params, flags):
    """The step of contact k of a block if it is peeling and stays so through the step.

    Sets `_STEP` (peeling: this is its step; scalar: `contact_finish` must run) and
    the new spring force, force on i and tangential force. No branch: vectorises.
    """
    fx, fy, fz, k_t, peeling = _peeling_increment_at(stage, k, dt, params, flags)
    _store_step(stage, k, _STEP_PEELING if peeling else _STEP_SCALAR, fx, fy, fz, k_t, False, params)


@njit(**INLINE)
def _tangential_step_into(stage, k, dt, params, flags):
    """The step of contact k of a block wherever no branch is needed, for blocks of peeled bonds.

    Computes the step of a bond that keeps peeling and the Mindlin-Deresiewicz
    step (after peeling, or once peeling is complete before the increment), and
    keeps the one the contact takes: `_STEP` says which, or `_STEP_SCALAR` where
    `contact_finish` must run (peeling ends during the step, sliding while
    peeling, Eq. 7's limit, which needs a power). No branch: vectorises.
    """
    g_star, mu = params.effective_shear_modulus, params.friction
    p, p_c, a_t = stage[_P, k], stage[_P_C, k], stage[_A_T, k]
    fx, fy, fz = stage[_FR_X, k], stage[_FR_Y, k], stage[_FR_Z, k]
    dx, dy, dz = stage[_VT_X, k] * dt, stage[_VT_Y, k] * dt, stage[_VT_Z, k] * dt
    peeled = stage[_PEELED, k] != 0.0
    # peeling that goes on through the step (no sliding limit)
    pfx, pfy, pfz, pk_t, peeling = _peeling_increment_at(stage, k, dt, params, flags)
    # Mindlin-Deresiewicz after peeling, or from a new loading where peeling completed before the increment
    mindlin = (peeled or not stage[_RADICAND, k] > 0.0) and not sliding_limit_needs_eq7(
        p, p_c, flags.continuous_sliding_limit)
    branch = stage[_BRANCH, k] if peeled else float(LOAD)
    p_prev = stage[_P, k] if stage[_FORMED, k] != 0.0 else stage[_P_PREV, k]  # Delta P = 0 at formation
    (mfx, mfy, mfz, ux, uy, uz, t_star, t_2star, m_branch, mk_t, released) = mindlin_increment(
        fx, fy, fz, stage[_UR_X, k], stage[_UR_Y, k], stage[_UR_Z, k], stage[_T_STAR, k], stage[_T_2STAR, k],
        branch, dx, dy, dz, p, p_prev, p_c, a_t, g_star, mu)
    mfx, mfy, mfz, sliding = cap_at_sliding_limit(mfx, mfy, mfz, sliding_limit_eq8(p, p_c, mu))
    # released (P_e <= 0): no spring force, no sliding, a new loading next time
    sliding = sliding and not released and not peeling
    m_branch = float(LOAD) if sliding or released else m_branch
    fx = pfx if peeling else (0.0 if released else mfx)
    fy = pfy if peeling else (0.0 if released else mfy)
    fz = pfz if peeling else (0.0 if released else mfz)
    k_t = pk_t if peeling else (0.0 if released else mk_t)
    _store_step(stage, k, _STEP_PEELING if peeling else (_STEP_MINDLIN if mindlin else _STEP_SCALAR), fx, fy, fz,
                k_t, sliding, params)
    stage[_NEW_U_X, k] = ux
    stage[_NEW_U_Y, k] = uy
    stage[_NEW_U_Z, k] = uz
    stage[_NEW_T_STAR, k] = t_star
    stage[_NEW_T_2STAR, k] = t_2star
    stage[_NEW_BRANCH, k] = m_branch
    stage[_NEW_SLIDING, k] = 1.0 if sliding else 0.0


@njit(**INLINE)
def contact_finish(hf, hi, row, nx, ny, nz, p, f_dn, vtx, vty, vtz, fx, fy, fz, ux, uy, uz, radicand, a_t,
                   reduced_mass, p_c, dt, params, flags):
    """The tangential step and damping of one contact, with branches; updates its history row.

    Returns (force on i [N] (3), whole tangential force on i [N] (3)).
    """
    # slip over the step: v_t dt (docs/model.md#conventions)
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
                                reduced_mass, params.damping)


@njit(**INLINE)
def _prepare_linear_into(stage, k, a, p, params):
    """Step 2 of the linear spring (LAMMPS): Tsuji's dashpot on (4/3) E* a, v_t, the spring history.

    eta_n = alpha(e) sqrt(m* (4/3) E* a), F_d = eta_n dalpha/dt (docs/lammps-jkr.md); the
    history (a displacement [m]) is rotated by the step itself. No branch: vectorises.
    """
    nx, ny, nz = stage[NX, k], stage[NY, k], stage[NZ, k]
    vn = stage[_VCX, k] * nx + stage[_VCY, k] * ny + stage[_VCZ, k] * nz
    eta_n = tsuji_damping_prefactor(params.damping, stage[_M_RED, k], tsuji_stiffness(params.effective_modulus, a))
    stage[_P, k] = p
    stage[_F_DN, k] = eta_n * vn
    stage[_ETA_N, k] = eta_n
    stage[_VT_X, k] = stage[_VCX, k] - vn * nx
    stage[_VT_Y, k] = stage[_VCY, k] - vn * ny
    stage[_VT_Z, k] = stage[_VCZ, k] - vn * nz
    stage[_A_T, k] = a


@njit(**INLINE)
def _linear_step_into(stage, k, dt, params):
    """Step 3 of the linear spring (LAMMPS `tangential mindlin`), damping inside its Coulomb cap.

    The cap is mu |P + 2 P_c| on an adhesive contact, mu |P + F_d| without adhesion (LAMMPS's
    Hertz wall). Stores the new history in the spring-force rows. No branch: vectorises.
    """
    p, f_dn, p_c = stage[_P, k], stage[_F_DN, k], stage[_P_C, k]
    nx, ny, nz = stage[NX, k], stage[NY, k], stage[NZ, k]
    vtx, vty, vtz = stage[_VT_X, k], stage[_VT_Y, k], stage[_VT_Z, k]
    f_crit = jkr_critical_normal_force(p, p_c) if p_c > 0.0 else hertz_critical_normal_force(p, f_dn)
    hx, hy, hz, ftx, fty, ftz, sliding = linear_mindlin_step(
        stage[_FT_X, k], stage[_FT_Y, k], stage[_FT_Z, k], nx, ny, nz, vtx * dt, vty * dt, vtz * dt,
        stage[_A_T, k], params.effective_shear_modulus, params.tangential_damping_ratio * stage[_ETA_N, k],
        vtx, vty, vtz, params.friction, f_crit)
    fn = p + f_dn
    stage[_STEP, k] = _STEP_LINEAR
    stage[_FS_X, k] = hx
    stage[_FS_Y, k] = hy
    stage[_FS_Z, k] = hz
    stage[FORCE_X, k] = -fn * nx + ftx
    stage[FORCE_Y, k] = -fn * ny + fty
    stage[FORCE_Z, k] = -fn * nz + ftz
    stage[TANGENTIAL_X, k] = ftx
    stage[TANGENTIAL_Y, k] = fty
    stage[TANGENTIAL_Z, k] = ftz
    stage[_NEW_SLIDING, k] = 1.0 if sliding else 0.0


@njit(**INLINE)
def _evaluate_linear_block(stage, rows, m, hf, hi, dt, params):
    """Steps 2-4 for a block under the linear spring and Tsuji's dashpot (the `lammps-jkr` set)."""
    e_star = params.effective_modulus
    for k in range(m):
        a, p_el, k_n = normal_state(stage[_ROOT, k], stage[_OVERLAP, k], stage[_R_RED, k], stage[_P_C, k],
                                    stage[_A0, k], e_star)
        _prepare_linear_into(stage, k, a, p_el, params)
    for k in range(m):
        _linear_step_into(stage, k, dt, params)
    for k in range(m):
        row = rows[k]
        hf[row, FT_X] = stage[_FS_X, k]
        hf[row, FT_Y] = stage[_FS_Y, k]
        hf[row, FT_Z] = stage[_FS_Z, k]
        hf[row, P_PREV] = stage[_P, k]
        hi[row, SLIDING] = 1 if stage[_NEW_SLIDING, k] != 0.0 else 0


@njit(**INLINE)
def evaluate_block(stage, rows, m, adhesive, hf, hi, dt, params, flags):
    """Steps 1-4 of the module docstring for the m contacts staged in a block.

    `adhesive`: every staged contact has P_c > 0 (the vectorised JKR pass).
    dt [s] is the step (0: no slip increment, at the start of a stage).
    Leaves FORCE_*, TANGENTIAL_* and NORMAL_FORCE in the stage data; updates the
    history rows `rows[:m]` of hf, hi.
    """
    e_star = params.effective_modulus
    # 1. the normal law
    for k in range(m):
        if stage[_P_C, k] > 0.0:
            invert_jkr(hf, rows[k], stage[_OVERLAP, k], stage[_R_RED, k], stage[_A0, k])
            stage[_ROOT, k] = hf[rows[k], JKR_ROOT]
    if flags.tangential == TANGENTIAL_LINEAR:
        _evaluate_linear_block(stage, rows, m, hf, hi, dt, params)
        return
    # 2. its state, the normal dashpot and the tangential preparation
    if adhesive:
        for k in range(m):  # vectorised: no branch, contiguous columns
            a, p_el, k_n = jkr_state(stage[_ROOT, k], stage[_P_C, k], stage[_A0, k], e_star)
            _prepare_into(stage, k, a, p_el, k_n, params, flags)
    else:
        for k in range(m):  # some non-adhesive contact (Hertz): scalar
            a, p_el, k_n = normal_state(stage[_ROOT, k], stage[_OVERLAP, k], stage[_R_RED, k],
                                        stage[_P_C, k], stage[_A0, k], e_star)
            _prepare_into(stage, k, a, p_el, k_n, params, flags)
    # 3. the tangential step, vectorised: where most contacts of the block peel, for those that keep
    # peeling; where most are past peeling (a broken-up agglomerate, the wall), also for the
    # Mindlin-Deresiewicz step. `contact_finish` takes the rest.
    n_peeled = 0
    for k in range(m):
        n_peeled += 1 if stage[_PEELED, k] != 0.0 else 0
    if 2 * n_peeled < m:
        for k in range(m):
            _peeling_step_into(stage, k, dt, params, flags)
    else:
        for k in range(m):
            row = rows[k]
            stage[_T_STAR, k] = hf[row, T_STAR]
            stage[_T_2STAR, k] = hf[row, T_2STAR]
            stage[_BRANCH, k] = hi[row, BRANCH]
            stage[_P_PREV, k] = hf[row, P_PREV]
        for k in range(m):
            _tangential_step_into(stage, k, dt, params, flags)
    # 4. the history
    for k in range(m):
        row = rows[k]
        if stage[_FORMED, k] != 0.0:
            hf[row, P_PREV] = stage[_P, k]  # Delta P = 0 at formation
        step = stage[_STEP, k]
        if step != _STEP_SCALAR:
            # what contact_finish writes for it (while peeling, u, T*, T** and the branch do not change)
            hf[row, FT_X] = stage[_FS_X, k]
            hf[row, FT_Y] = stage[_FS_Y, k]
            hf[row, FT_Z] = stage[_FS_Z, k]
            hf[row, P_PREV] = stage[_P, k]
            hi[row, SLIDING] = 0
            if step == _STEP_MINDLIN:
                hf[row, U_X] = stage[_NEW_U_X, k]
                hf[row, U_Y] = stage[_NEW_U_Y, k]
                hf[row, U_Z] = stage[_NEW_U_Z, k]
                hf[row, T_STAR] = stage[_NEW_T_STAR, k]
                hf[row, T_2STAR] = stage[_NEW_T_2STAR, k]
                hi[row, BRANCH] = np.int64(stage[_NEW_BRANCH, k])
                hi[row, PEELED] = 1
                hi[row, SLIDING] = 1 if stage[_NEW_SLIDING, k] != 0.0 else 0
        else:
            (stage[FORCE_X, k], stage[FORCE_Y, k], stage[FORCE_Z, k], stage[TANGENTIAL_X, k],
             stage[TANGENTIAL_Y, k], stage[TANGENTIAL_Z, k]) = contact_finish(
                hf, hi, row, stage[NX, k], stage[NY, k], stage[NZ, k], stage[_P, k], stage[_F_DN, k],
                stage[_VT_X, k], stage[_VT_Y, k], stage[_VT_Z, k], stage[_FR_X, k], stage[_FR_Y, k],
                stage[_FR_Z, k], stage[_UR_X, k], stage[_UR_Y, k], stage[_UR_Z, k], stage[_RADICAND, k],
                stage[_A_T, k], stage[_M_RED, k], stage[_P_C, k], dt, params, flags)


@njit(**JIT)
def apply_contact(hf, hi, row, overlap, nx, ny, nz, vcx, vcy, vcz, reduced_radius, reduced_mass, p_c, a0,
                  break_overlap, max_tension_overlap, dt, params, flags):
    """Evaluate one contact through `evaluate_block` (a block of one) and update its history row.

    For tests and single-contact studies; the force loops stage whole blocks.
    Geometry and constants as `stage_contact`; break overlap [m] as
    `contact_constants`. Returns (force on i [N] (3), whole tangential force on i
    incl. damping [N] (3), elastic normal force P [N]); all zero out of contact.
    """
    in_contact, formed = begin_contact(hf, hi, row, overlap, p_c, break_overlap, flags)
    if not in_contact:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    stage = np.empty((N_STAGE, 1))
    rows = np.empty(1, dtype=np.int64)
    stage_contact(stage, rows, 0, row, overlap, nx, ny, nz, vcx, vcy, vcz, formed, reduced_radius, reduced_mass,
                  p_c, a0, max_tension_overlap, hf, hi)
    evaluate_block(stage, rows, 1, p_c > 0.0, hf, hi, dt, params, flags)
    return (stage[FORCE_X, 0], stage[FORCE_Y, 0], stage[FORCE_Z, 0], stage[TANGENTIAL_X, 0],
            stage[TANGENTIAL_Y, 0], stage[TANGENTIAL_Z, 0], stage[NORMAL_FORCE, 0])


@njit(**INLINE)
def lever_arm(radius, overlap, torque_arm):
    """Arm of a pair's tangential force in its torque [m]: R - alpha/2 (default), or R (option "radius")."""
    return radius if torque_arm == TORQUE_ARM_RADIUS else radius - 0.5 * overlap


@njit(**INLINE)
def velocity_arm(radius, overlap, torque_arm):
    """Arm of the spin in the contact velocity [m]: R - alpha/2 (default), or R ("radius", "lammps")."""
    return radius - 0.5 * overlap if torque_arm == TORQUE_ARM_CONTACT else radius


@njit(**INLINE)
def wall_lever_arm(radius, overlap, torque_arm):
    """Arm of a wall contact's tangential force in the torque [m]: as a pair's, but R for "lammps"."""
    return radius if torque_arm == TORQUE_ARM_LAMMPS else lever_arm(radius, overlap, torque_arm)
