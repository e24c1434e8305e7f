"""Velocity Verlet for translation and rotation, with the force loop (SPEC 1, 5, 6).

One step:
  1. kick-drift (prange over particles): v += dt/2 a, w += dt/2 dw/dt, x += dt v;
     take particles that left the domain out;
  2. if the displacements since the last build spread by more than the skin
     (see kick_drift), rebuild the list;
  3. pair forces (prange over blocks of pairs): each pair writes its own force and
     torques and updates its own history row, with half-step velocities (SPEC 5);
  4. gather and kick (prange over particles): sum the pair terms in the fixed order
     of the CSR index, add the wall contact and body forces, v += dt/2 a.
No atomics and a fixed summation order: results do not depend on the thread count.
All quantities SI.
"""

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from .._jit import INLINE, JIT, JIT_UNCACHED, PJIT
from ..neighbours.verlet import candidate_pairs, merge_history, particle_pair_index
from ..physics.contact.model import (apply_contact, begin_contact, contact_constants, contact_finish,
                                     damped_contact_force, invert_jkr, jkr_state, lever_arm, normal_state,
                                     prepare_from_state)
from ..physics.contact.tangential import (cap_at_sliding_limit, mindlin_increment, peeling_increment,
                                          sliding_limit_eq8, sliding_limit_needs_eq7)
from ..state.contacts import (BONDED, BRANCH, FT_X, FT_Y, FT_Z, JKR_ROOT, LOAD, P_PREV, PEELED, SLIDING, T_2STAR,
                              T_STAR, U_X, U_Y, U_Z)

STATUS_DONE = 0
STATUS_NON_FINITE = 2
STATUS_STOP_WANTED = 3


class BodyForces(NamedTuple):
    """Accelerations on every particle [m/s^2], and a preparation drag rate [1/s].

    gravity (gx, gy, gz); a centripetal pull of magnitude `centripetal` towards
    (cx, cy, cz) (SPEC 7); drag -drag_rate * v (0 outside preparation).
    """

    gx: float
    gy: float
    gz: float
    centripetal: float
    cx: float
    cy: float
    cz: float
    drag_rate: float


class UniformConstants(NamedTuple):
    """Per-contact constants shared by every contact when all spheres are alike.

    `uniform` False: the kernels form them per contact from the radii and masses.
    Pair: R* [m], m* [kg], P_c [N], a0 [m], break and maximum-tension overlaps [m];
    wall_*: the same for a particle-wall contact (R* = R, m* = m).
    """

    uniform: bool
    reduced_radius: float
    reduced_mass: float
    pull_off: float
    zero_load_radius: float
    break_overlap: float
    max_tension_overlap: float
    wall_pull_off: float
    wall_zero_load_radius: float
    wall_break_overlap: float
    wall_max_tension_overlap: float


def uniform_constants(radii, masses, pair_params, wall_params, flags):
    """`UniformConstants` for these spheres (uniform only if all radii and masses are equal)."""
    uniform = radii.size > 0 and bool(np.all(radii == radii[0]) and np.all(masses == masses[0]))
    if not uniform:
        return UniformConstants(False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    r, m = float(radii[0]), float(masses[0])
    r_red, m_red = r * r / (r + r), m * m / (m + m)
    pc = contact_constants(pair_params.surface_energy, r, r, r_red, pair_params.effective_modulus, flags)
    wc = contact_constants(wall_params.surface_energy, r, 0.0, r, wall_params.effective_modulus, flags)
    return UniformConstants(True, r_red, m_red, *pc, *wc)


class Domain(NamedTuple):
    """Axis-aligned box [m]; particles that leave it stop interacting (SPEC 8)."""

    enabled: bool
    lo_x: float
    lo_y: float
    lo_z: float
    hi_x: float
    hi_y: float
    hi_z: float


@njit(**PJIT)
def kick_drift(positions, velocities, omegas, acc, ang_acc, active, ref_positions, dt, half_skin,
               domain, step, exit_step, exit_velocity):
    """First half kick and drift, and exits from the domain; True when the neighbour list must be rebuilt.

    A particle outside the domain after its drift is taken out of the force loop
    and its exit (step number `step`, velocity) recorded (SPEC 8): every step, so
    that an exit is recorded at its step whatever the skin.

    Pair distances change only by relative motion: if every displacement d_i since
    the build lies within skin/2 of one common vector c, no pair has closed by more
    than the skin (|d_i - d_j| <= |d_i - c| + |c - d_j|). c is the centre of the
    displacements' bounding box, so an agglomerate flying or bouncing as a whole
    does not trigger rebuilds. The box's half-diagonal bounds max |d_i - c| from
    above; only when that bound exceeds skin/2 is max |d_i - c| itself measured
    (at most sqrt(3) x smaller: ~25 % fewer rebuilds in the benchmark impacts).
    """
    n = positions.shape[0]
    h = 0.5 * dt
    lo_x = lo_y = lo_z = np.inf
    hi_x = hi_y = hi_z = -np.inf
    for i in prange(n):
        if not active[i]:
            continue
        for d in range(3):
            velocities[i, d] += h * acc[i, d]
            omegas[i, d] += h * ang_acc[i, d]
            positions[i, d] += dt * velocities[i, d]
        x, y, z = positions[i, 0], positions[i, 1], positions[i, 2]
        sx = x - ref_positions[i, 0]
        sy = y - ref_positions[i, 1]
        sz = z - ref_positions[i, 2]
        lo_x = min(lo_x, sx)
        lo_y = min(lo_y, sy)
        lo_z = min(lo_z, sz)
        hi_x = max(hi_x, sx)
        hi_y = max(hi_y, sy)
        hi_z = max(hi_z, sz)
        if domain.enabled and (x < domain.lo_x or x > domain.hi_x or y < domain.lo_y or y > domain.hi_y
                               or z < domain.lo_z or z > domain.hi_z):
            active[i] = False
            exit_step[i] = step
            for d in range(3):
                exit_velocity[i, d] = velocities[i, d]
    if hi_x < lo_x:
        return False  # no active particle
    ex, ey, ez = hi_x - lo_x, hi_y - lo_y, hi_z - lo_z
    if 0.25 * (ex * ex + ey * ey + ez * ez) <= half_skin * half_skin:
        return False
    # the bound failed: measure max |d_i - c| itself
    return _farthest_from(positions, ref_positions, active, 0.5 * (lo_x + hi_x), 0.5 * (lo_y + hi_y),
                          0.5 * (lo_z + hi_z)) > half_skin * half_skin


@njit(**PJIT)
def _farthest_from(positions, ref_positions, active, cx, cy, cz):
    """max |d_i - c|^2 over active particles [m^2], d_i the displacement since the last build."""
    far = 0.0
    for i in prange(positions.shape[0]):
        if active[i]:
            sx = positions[i, 0] - ref_positions[i, 0] - cx
            sy = positions[i, 1] - ref_positions[i, 1] - cy
            sz = positions[i, 2] - ref_positions[i, 2] - cz
            far = max(far, sx * sx + sy * sy + sz * sz)
    return far


#: Columns of the per-pair terms the pair loop writes and the gather sums, one row per
#: pair (one row read per neighbour, not three arrays): force on i [N], torque on i and on j [N m].
FORCE, TORQUE_I, TORQUE_J = 0, 3, 6
N_PAIR_TERMS = 9
#: Pairs per block of the pair loop: a block's stage data (61 x 128 floats) stay in L1/L2.
PAIR_BLOCK = 128
# Rows of a block's stage data (one column per contact, so that a pass reads each quantity
# contiguously and vectorises): geometry, the pair's constants, its history, ...
(_OVERLAP, _NX, _NY, _NZ, _VCX, _VCY, _VCZ, _ARM_I, _ARM_J, _FORMED, _R_RED, _M_RED, _P_C, _A0,
 _MAX_TENSION, _ROOT, _FT_X, _FT_Y, _FT_Z, _U_X, _U_Y, _U_Z, _PEELED) = range(23)
# ... `contact_prepare`'s values, ...
_PREPARED = 23
(_P, _F_DN, _VT_X, _VT_Y, _VT_Z, _FR_X, _FR_Y, _FR_Z, _UR_X, _UR_Y, _UR_Z, _RADICAND, _A_T) = range(
    _PREPARED, _PREPARED + 13)
# ... the tangential step where a vectorised pass took it (_STEP): spring F_t, force on i, tangential
# force on i, and after peeling the new u, T*, T**, branch and sliding flag ...
(_STEP, _FS_X, _FS_Y, _FS_Z, _FI_X, _FI_Y, _FI_Z, _FTI_X, _FTI_Y, _FTI_Z, _NEW_U_X, _NEW_U_Y, _NEW_U_Z,
 _NEW_T_STAR, _NEW_T_2STAR, _NEW_BRANCH, _NEW_SLIDING) = range(_PREPARED + 13, _PREPARED + 30)
# ... and the history that step reads (copied in only for the blocks that take it).
(_T_STAR, _T_2STAR, _BRANCH, _P_PREV) = range(_PREPARED + 30, _PREPARED + 34)
_N_STAGE = _PREPARED + 34
# _STEP: the contact's tangential step is left to `contact_finish`, or was taken while peeling, or
# after peeling (Mindlin-Deresiewicz with Eq. 8's sliding limit)
_STEP_SCALAR, _STEP_PEELING, _STEP_MINDLIN = 0.0, 1.0, 2.0


@njit(**INLINE)
def pair_constants(i, j, radii, masses, params, flags, consts):
    """(R* [m], m* [kg], P_c [N], a0 [m], break and maximum-tension overlaps [m]) of the pair i, j."""
    if consts.uniform:
        return (consts.reduced_radius, consts.reduced_mass, consts.pull_off, consts.zero_load_radius,
                consts.break_overlap, consts.max_tension_overlap)
    r_red = radii[i] * radii[j] / (radii[i] + radii[j])
    m_red = masses[i] * masses[j] / (masses[i] + masses[j])
    p_c, a0, brk, mxt = contact_constants(params.surface_energy, radii[i], radii[j], r_red,
                                          params.effective_modulus, flags)
    return r_red, m_red, p_c, a0, brk, mxt


@njit(**INLINE)
def pair_separation(i, j, positions, radii):
    """(x_j - x_i (3) [m], |x_j - x_i| [m], overlap alpha = R_i + R_j - |x_j - x_i| [m]) of the pair i, j."""
    dx = positions[j, 0] - positions[i, 0]
    dy = positions[j, 1] - positions[i, 1]
    dz = positions[j, 2] - positions[i, 2]
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    return dx, dy, dz, dist, radii[i] + radii[j] - dist


@njit(**INLINE)
def contact_velocity(i, j, nx, ny, nz, li, lj, velocities, omegas):
    """Relative velocity of i at the contact [m/s]: v_c = v_i - v_j + (l_i w_i + l_j w_j) x n (SPEC 1)."""
    wx = li * omegas[i, 0] + lj * omegas[j, 0]
    wy = li * omegas[i, 1] + lj * omegas[j, 1]
    wz = li * omegas[i, 2] + lj * omegas[j, 2]
    return (velocities[i, 0] - velocities[j, 0] + wy * nz - wz * ny,
            velocities[i, 1] - velocities[j, 1] + wz * nx - wx * nz,
            velocities[i, 2] - velocities[j, 2] + wx * ny - wy * nx)


@njit(**INLINE)
def _no_force(p, terms):
    for c in range(N_PAIR_TERMS):
        terms[p, c] = 0.0


@njit(**INLINE)
def _prepare_into(stage, k, a, p, k_n, params, flags):
    """`prepare_from_state` for contact k of a block, from its stage column into it."""
    (p, f_dn, vtx, vty, vtz, fx, fy, fz, ux, uy, uz, radicand, a_t) = prepare_from_state(
        a, p, k_n, stage[_OVERLAP, k], stage[_NX, k], stage[_NY, k], stage[_NZ, k], stage[_VCX, k],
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
def _peeling_step_into(stage, k, dt, params, flags):
    """`contact_finish` for contact k of a block if it is peeling and stays so through the step.

    Sets `_STEP` (peeling: this is its step; scalar: `contact_finish` must run) and
    the new spring force, force on i and tangential force. No branch: vectorises.
    """
    fx, fy, fz, k_t, peeling = _peeling_increment_at(stage, k, dt, params, flags)
    _store_step(stage, k, _STEP_PEELING if peeling else _STEP_SCALAR, fx, fy, fz, k_t, False, params)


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
def _store_step(stage, k, step, fx, fy, fz, k_t, sliding, params):
    """Store a vectorised pass's step of contact k: `_STEP`, the spring F_t and the damped forces."""
    fix, fiy, fiz, ftx, fty, ftz = damped_contact_force(
        stage[_NX, k], stage[_NY, k], stage[_NZ, k], stage[_P, k], stage[_F_DN, k], fx, fy, fz,
        stage[_VT_X, k], stage[_VT_Y, k], stage[_VT_Z, k], k_t, sliding, stage[_M_RED, k], params.damping)
    stage[_STEP, k] = step
    stage[_FS_X, k] = fx
    stage[_FS_Y, k] = fy
    stage[_FS_Z, k] = fz
    stage[_FI_X, k] = fix
    stage[_FI_Y, k] = fiy
    stage[_FI_Z, k] = fiz
    stage[_FTI_X, k] = ftx
    stage[_FTI_Y, k] = fty
    stage[_FTI_Z, k] = ftz


@njit(**INLINE)
def _tangential_step_into(stage, k, dt, params, flags):
    """`contact_finish` for contact k of a block wherever no branch is needed, for blocks of peeled bonds.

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


@njit(**PJIT)
def pair_forces(positions, velocities, omegas, radii, masses, active, pair_i, pair_j, hf, hi,
                terms, dt, params, flags, consts):
    """Every listed pair writes its row of `terms`: force on i, torques on i and j [N, N m] (SPEC 1, 3-5).

    Pairs are taken in blocks (prange over blocks), and each block in five
    passes: geometry, bond bookkeeping and the history into the block's stage
    data; the JKR inversion; normal state, dashpot and `tangential_prepare`; the
    tangential step where it needs no branch; `contact_finish` for the rest, and
    the write-back. The third and fourth passes have no branch and read and write
    the stage data contiguously, so LLVM vectorises them (4 contacts per
    instruction); the others are short loop bodies whose square roots, divisions
    and Newton steps the CPU overlaps across contacts. Every contact sees the same
    operations in the same order as in `apply_contact`: results are bit for bit
    those of one call per contact. Updates the history rows; zeros for pairs out
    of contact.
    """
    n_pairs = pair_i.shape[0]
    e_star = params.effective_modulus
    for b in prange((n_pairs + PAIR_BLOCK - 1) // PAIR_BLOCK):
        stage = np.empty((_N_STAGE, PAIR_BLOCK))
        rows = np.empty(PAIR_BLOCK, dtype=np.int64)
        m = 0
        adhesive = True  # every contact of the block: the vectorised JKR pass
        for p in range(b * PAIR_BLOCK, min((b + 1) * PAIR_BLOCK, n_pairs)):
            i = pair_i[p]
            j = pair_j[p]
            if not (active[i] and active[j]):
                # A particle that left the domain exerts no force; its bonds are frozen, not
                # broken (only physics breaks a bond), so a body leaving whole stays one fragment.
                _no_force(p, terms)
                continue
            dx, dy, dz, dist, overlap = pair_separation(i, j, positions, radii)
            if hi[p, BONDED] == 0 and overlap < 0.0:
                _no_force(p, terms)  # no contact, no history
                continue
            r_red, m_red, p_c, a0, brk, mxt = pair_constants(i, j, radii, masses, params, flags, consts)
            in_contact, formed = begin_contact(hf, hi, p, overlap, p_c, brk)
            if not in_contact:
                _no_force(p, terms)
                continue
            inv = 1.0 / dist
            nx, ny, nz = dx * inv, dy * inv, dz * inv
            li = lever_arm(radii[i], overlap, flags.torque_arm)
            lj = lever_arm(radii[j], overlap, flags.torque_arm)
            stage[_OVERLAP, m] = overlap
            stage[_NX, m] = nx
            stage[_NY, m] = ny
            stage[_NZ, m] = nz
            stage[_VCX, m], stage[_VCY, m], stage[_VCZ, m] = contact_velocity(i, j, nx, ny, nz, li, lj,
                                                                              velocities, omegas)
            stage[_ARM_I, m] = li
            stage[_ARM_J, m] = lj
            stage[_FORMED, m] = 1.0 if formed else 0.0
            stage[_R_RED, m] = r_red
            stage[_M_RED, m] = m_red
            stage[_P_C, m] = p_c
            stage[_A0, m] = a0
            stage[_MAX_TENSION, m] = mxt
            stage[_FT_X, m] = hf[p, FT_X]
            stage[_FT_Y, m] = hf[p, FT_Y]
            stage[_FT_Z, m] = hf[p, FT_Z]
            stage[_U_X, m] = hf[p, U_X]
            stage[_U_Y, m] = hf[p, U_Y]
            stage[_U_Z, m] = hf[p, U_Z]
            stage[_PEELED, m] = 1.0 if hi[p, PEELED] != 0 else 0.0
            adhesive = adhesive and p_c > 0.0
            rows[m] = p
            m += 1
        for k in range(m):
            if stage[_P_C, k] > 0.0:
                invert_jkr(hf, rows[k], stage[_OVERLAP, k], stage[_R_RED, k], stage[_A0, k])
                stage[_ROOT, k] = hf[rows[k], JKR_ROOT]
        if adhesive:
            for k in range(m):  # vectorised: no branch, contiguous columns
                a, p_el, k_n = jkr_state(stage[_ROOT, k], stage[_P_C, k], stage[_A0, k], e_star)
                _prepare_into(stage, k, a, p_el, k_n, params, flags)
        else:
            for k in range(m):  # some non-adhesive contact (Hertz): scalar
                a, p_el, k_n = normal_state(stage[_ROOT, k], stage[_OVERLAP, k], stage[_R_RED, k],
                                            stage[_P_C, k], stage[_A0, k], e_star)
                _prepare_into(stage, k, a, p_el, k_n, params, flags)
        # The tangential step, vectorised: where most bonds of the block peel, for those that keep
        # peeling; where most are past peeling (a broken-up agglomerate), also for the
        # Mindlin-Deresiewicz step. `contact_finish` takes the rest.
        n_peeled = 0
        for k in range(m):
            n_peeled += 1 if stage[_PEELED, k] != 0.0 else 0
        if 2 * n_peeled < m:
            for k in range(m):
                _peeling_step_into(stage, k, dt, params, flags)
        else:
            for k in range(m):
                p = rows[k]
                stage[_T_STAR, k] = hf[p, T_STAR]
                stage[_T_2STAR, k] = hf[p, T_2STAR]
                stage[_BRANCH, k] = hi[p, BRANCH]
                stage[_P_PREV, k] = hf[p, P_PREV]
            for k in range(m):
                _tangential_step_into(stage, k, dt, params, flags)
        for k in range(m):
            p = rows[k]
            if stage[_FORMED, k] != 0.0:
                hf[p, P_PREV] = stage[_P, k]  # Delta P = 0 at formation
            nx, ny, nz = stage[_NX, k], stage[_NY, k], stage[_NZ, k]
            step = stage[_STEP, k]
            if step != _STEP_SCALAR:
                # what contact_finish writes for it (while peeling, u, T*, T** and the branch do not change)
                hf[p, FT_X] = stage[_FS_X, k]
                hf[p, FT_Y] = stage[_FS_Y, k]
                hf[p, FT_Z] = stage[_FS_Z, k]
                hf[p, P_PREV] = stage[_P, k]
                hi[p, SLIDING] = 0
                if step == _STEP_MINDLIN:
                    hf[p, U_X] = stage[_NEW_U_X, k]
                    hf[p, U_Y] = stage[_NEW_U_Y, k]
                    hf[p, U_Z] = stage[_NEW_U_Z, k]
                    hf[p, T_STAR] = stage[_NEW_T_STAR, k]
                    hf[p, T_2STAR] = stage[_NEW_T_2STAR, k]
                    hi[p, BRANCH] = np.int64(stage[_NEW_BRANCH, k])
                    hi[p, PEELED] = 1
                    hi[p, SLIDING] = 1 if stage[_NEW_SLIDING, k] != 0.0 else 0
                fx, fy, fz = stage[_FI_X, k], stage[_FI_Y, k], stage[_FI_Z, k]
                tx, ty, tz = stage[_FTI_X, k], stage[_FTI_Y, k], stage[_FTI_Z, k]
            else:
                fx, fy, fz, tx, ty, tz, p_el = contact_finish(
                    hf, hi, p, nx, ny, nz, stage[_P, k], stage[_F_DN, k], stage[_VT_X, k], stage[_VT_Y, k],
                    stage[_VT_Z, k], stage[_FR_X, k], stage[_FR_Y, k], stage[_FR_Z, k], stage[_UR_X, k],
                    stage[_UR_Y, k], stage[_UR_Z, k], stage[_RADICAND, k], stage[_A_T, k],
                    stage[_M_RED, k], stage[_P_C, k], dt, params, flags)
            # M_i = l_i n x F_t,i and M_j = l_j n x F_t,i (SPEC 1)
            cx = ny * tz - nz * ty
            cy = nz * tx - nx * tz
            cz = nx * ty - ny * tx
            li, lj = stage[_ARM_I, k], stage[_ARM_J, k]
            terms[p, FORCE] = fx
            terms[p, FORCE + 1] = fy
            terms[p, FORCE + 2] = fz
            terms[p, TORQUE_I] = li * cx
            terms[p, TORQUE_I + 1] = li * cy
            terms[p, TORQUE_I + 2] = li * cz
            terms[p, TORQUE_J] = lj * cx
            terms[p, TORQUE_J + 1] = lj * cy
            terms[p, TORQUE_J + 2] = lj * cz


@njit(**PJIT)
def gather_kick(positions, velocities, omegas, acc, ang_acc, radii, masses, inertias, active,
                csr_start, csr_entries, terms,
                wall_hf, wall_hi, wall_force, dt, wall_params, flags, wall_on, body, consts, second_kick):
    """Sum forces per particle, add wall and body forces, second half kick.

    The pair terms are summed in the fixed order of the CSR index.
    Returns the number of particles whose state became non-finite.
    `second_kick` False evaluates accelerations only (start of a stage).
    """
    n = positions.shape[0]
    h = 0.5 * dt
    bad = 0
    for i in prange(n):
        wall_force[i, 0] = 0.0
        wall_force[i, 1] = 0.0
        wall_force[i, 2] = 0.0
        if not active[i]:
            continue
        fx = 0.0
        fy = 0.0
        fz = 0.0
        mx = 0.0
        my = 0.0
        mz = 0.0
        for k in range(csr_start[i], csr_start[i + 1]):
            e = csr_entries[k]
            first = e >= 0
            p = e if first else -e - 1
            sign = 1.0 if first else -1.0
            t = TORQUE_I if first else TORQUE_J
            fx += sign * terms[p, FORCE]
            fy += sign * terms[p, FORCE + 1]
            fz += sign * terms[p, FORCE + 2]
            mx += terms[p, t]
            my += terms[p, t + 1]
            mz += terms[p, t + 2]
        if wall_on:
            overlap = radii[i] - positions[i, 2]
            if overlap >= 0.0 or wall_hi[i, BONDED] != 0:
                li = lever_arm(radii[i], overlap, flags.torque_arm)
                # n = (0, 0, -1): v_c = v_i + l_i w_i x n
                vcx = velocities[i, 0] - li * omegas[i, 1]
                vcy = velocities[i, 1] + li * omegas[i, 0]
                vcz = velocities[i, 2]
                if consts.uniform:
                    p_c, a0, brk, mxt = (consts.wall_pull_off, consts.wall_zero_load_radius,
                                         consts.wall_break_overlap, consts.wall_max_tension_overlap)
                else:
                    p_c, a0, brk, mxt = contact_constants(wall_params.surface_energy, radii[i], 0.0, radii[i],
                                                          wall_params.effective_modulus, flags)
                wx, wy, wz, tx, ty, tz, p_el = apply_contact(
                    wall_hf, wall_hi, i, overlap, 0.0, 0.0, -1.0, vcx, vcy, vcz,
                    radii[i], masses[i], p_c, a0, brk, mxt, dt, wall_params, flags,
                )
                fx += wx
                fy += wy
                fz += wz
                wall_force[i, 0] = -wx
                wall_force[i, 1] = -wy
                wall_force[i, 2] = -wz
                # M = l_i n x F_t with n = (0, 0, -1)
                mx += li * ty
                my -= li * tx
        m = masses[i]
        ax = fx / m + body.gx
        ay = fy / m + body.gy
        az = fz / m + body.gz
        if body.centripetal != 0.0:
            rx = positions[i, 0] - body.cx
            ry = positions[i, 1] - body.cy
            rz = positions[i, 2] - body.cz
            r = math.sqrt(rx * rx + ry * ry + rz * rz)
            if r > 0.0:
                ax -= body.centripetal * rx / r
                ay -= body.centripetal * ry / r
                az -= body.centripetal * rz / r
        if body.drag_rate != 0.0:
            ax -= body.drag_rate * velocities[i, 0]
            ay -= body.drag_rate * velocities[i, 1]
            az -= body.drag_rate * velocities[i, 2]
        inv_i = 1.0 / inertias[i]
        acc[i, 0] = ax
        acc[i, 1] = ay
        acc[i, 2] = az
        ang_acc[i, 0] = mx * inv_i
        ang_acc[i, 1] = my * inv_i
        ang_acc[i, 2] = mz * inv_i
        if second_kick:
            for d in range(3):
                velocities[i, d] += h * acc[i, d]
                omegas[i, d] += h * ang_acc[i, d]
        total = 0.0
        for d in range(3):
            total += positions[i, d] + velocities[i, d] + omegas[i, d] + acc[i, d] + ang_acc[i, d]
        if not math.isfinite(total):
            bad += 1
    return bad


@njit(**JIT_UNCACHED)
def rebuild(positions, radii, active, ref_positions, skin, pair_i, pair_j, hf, hi):
    """New neighbour list with carried history, and its CSR index."""
    new_i, new_j = candidate_pairs(positions, radii, active, skin)
    pair_i, pair_j, hf, hi, dropped = merge_history(positions.shape[0], new_i, new_j, pair_i, pair_j, hf, hi)
    start, entries = particle_pair_index(positions.shape[0], pair_i, pair_j)
    ref_positions[:, :] = positions
    return pair_i, pair_j, hf, hi, start, entries, dropped


@njit(**INLINE)
def _term_table(n_pairs):
    """A zeroed pair-term table for a list of n_pairs, with 25 % headroom.

    The pair loop writes rows 0..n_pairs-1 and the gather reads no other, so the
    table may be longer than the list: it is reallocated only when a rebuild
    outgrows it, not at every rebuild that changes the list length.
    """
    return np.zeros((n_pairs + n_pairs // 4, N_PAIR_TERMS))


@njit(**JIT_UNCACHED)
def advance(n_steps, step, dt, positions, velocities, omegas, acc, ang_acc, radii, masses, inertias,
            active, ref_positions, skin, pair_i, pair_j, hf, hi, csr_start, csr_entries,
            wall_hf, wall_hi, wall_force, exit_step, exit_velocity,
            pair_params, wall_params, flags, wall_on, body, domain, consts):
    """Run up to n_steps velocity-Verlet steps from step number `step`.

    The same code runs on any number of threads (prange pair loop, then the CSR
    gather in a fixed order): results are bit-identical whatever the thread count.

    Returns (status, steps_done, n_bad, pair_i, pair_j, hf, hi, csr_start, csr_entries,
    n_rebuilds, dropped_breaks); the list arrays are new objects after a rebuild.
    """
    terms = _term_table(pair_i.shape[0])
    n_rebuilds = 0
    dropped = 0
    for k in range(n_steps):
        stale = kick_drift(positions, velocities, omegas, acc, ang_acc, active, ref_positions, dt, 0.5 * skin,
                           domain, step + k + 1, exit_step, exit_velocity)
        if stale:
            pair_i, pair_j, hf, hi, csr_start, csr_entries, d = rebuild(
                positions, radii, active, ref_positions, skin, pair_i, pair_j, hf, hi
            )
            dropped += d
            n_rebuilds += 1
            if pair_i.shape[0] > terms.shape[0]:
                terms = _term_table(pair_i.shape[0])
        pair_forces(positions, velocities, omegas, radii, masses, active, pair_i, pair_j, hf, hi,
                    terms, dt, pair_params, flags, consts)
        bad = gather_kick(positions, velocities, omegas, acc, ang_acc, radii, masses, inertias, active,
                          csr_start, csr_entries, terms,
                          wall_hf, wall_hi, wall_force, dt, wall_params, flags, wall_on, body, consts, True)
        if bad > 0:
            return (STATUS_NON_FINITE, k + 1, bad, pair_i, pair_j, hf, hi, csr_start, csr_entries,
                    n_rebuilds, dropped)
    return (STATUS_DONE, n_steps, 0, pair_i, pair_j, hf, hi, csr_start, csr_entries, n_rebuilds, dropped)


def evaluate_forces(positions, velocities, omegas, acc, ang_acc, radii, masses, inertias, active,
                    pair_i, pair_j, hf, hi, csr_start, csr_entries, wall_hf, wall_hi, wall_force,
                    pair_params, wall_params, flags, wall_on, body, consts):
    """Accelerations at the start of a stage, with zero slip (dt = 0: no history increment).

    Bonds form where alpha >= 0; damping acts on the current velocities.
    Returns (number of non-finite particles, per-pair force on i (n_pairs, 3)).
    Plain Python around the two kernels: it runs once a stage, and compiled it
    could not be cached (a serial caller of prange kernels, `_jit.JIT_UNCACHED`).
    """
    n_pairs = pair_i.shape[0]
    terms = np.zeros((n_pairs, N_PAIR_TERMS))
    pair_forces(positions, velocities, omegas, radii, masses, active, pair_i, pair_j, hf, hi,
                terms, 0.0, pair_params, flags, consts)
    bad = gather_kick(positions, velocities, omegas, acc, ang_acc, radii, masses, inertias, active,
                      csr_start, csr_entries, terms,
                      wall_hf, wall_hi, wall_force, 0.0, wall_params, flags, wall_on, body, consts, False)
    return bad, terms[:, FORCE:FORCE + 3].copy()
