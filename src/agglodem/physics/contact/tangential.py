"""Tangential contact: Savkoor-Briggs peeling, then Mindlin-Deresiewicz (docs/model.md#tangential-contact).

Vectors are passed as three floats; forces in N, displacements in m, moduli in Pa.
The tangential spring force F_t acts on particle i and opposes its slip
Delta delta (the relative tangential displacement of i over the step).
P is always the elastic normal force (never damping); P_e = P + 2 P_c.
"""

import math

from numba import njit

from ..._jit import INLINE
from .history import LOAD, RELOAD, UNLOAD
from ..cube_root import cube_root

#: Eq. 8 holds for P >= -0.3 P_c, Eq. 7 below (paper; docs/model.md#tangential-contact item 3).
SLIDING_CRITERION_SWITCH = -0.3


@njit(**INLINE)
def rotate_onto_plane(vx, vy, vz, nx, ny, nz):
    """Project v onto the plane normal to the unit vector n, keeping |v| (docs/model.md#tangential-contact).

    Selects, not branches (see `tangential_prepare`): v itself where it is already
    in the plane (v . n = 0, also v = 0), zero where v is along n.
    """
    vn = vx * nx + vy * ny + vz * nz
    px, py, pz = vx - vn * nx, vy - vn * ny, vz - vn * nz
    new_sq = px * px + py * py + pz * pz
    # the denominator is guarded so that no lane divides by zero (selected away where new_sq = 0)
    scale = math.sqrt((vx * vx + vy * vy + vz * vz) / (new_sq if new_sq != 0.0 else 1.0))
    in_plane = vn == 0.0
    along_n = new_sq == 0.0
    return (vx if in_plane else (0.0 if along_n else px * scale),
            vy if in_plane else (0.0 if along_n else py * scale),
            vz if in_plane else (0.0 if along_n else pz * scale))


@njit(**INLINE)
def peeling_radicand(normal_force, pull_off, tangential_force_sq, effective_modulus, effective_shear_modulus):
    """4 P P_c + 4 P_c^2 - |F_t|^2 E*/(4 G*) [N^2], Eq. 5; peeling ends when <= 0."""
    return (
        4.0 * pull_off * (normal_force + pull_off)
        - tangential_force_sq * effective_modulus / (4.0 * effective_shear_modulus)
    )


@njit(**INLINE)
def peeling_load(normal_force, pull_off, radicand, outer_branch):
    """P + 2P_c +- sqrt(radicand), at least 0 [N]: the load whose a^3 = 3R*/(4E*) x load is Eq. 5.

    "+" while alpha >= -0.48075 alpha_F (`outer_branch`), "-" beyond.
    """
    root = math.sqrt(max(radicand, 0.0))  # radicand <= 0 (no peeling) is computed, then not used
    return max(normal_force + 2.0 * pull_off + (root if outer_branch else -root), 0.0)


@njit(**INLINE)
def radius_from_load(load, reduced_radius, effective_modulus):
    """a = (3R*/(4E*) load)^(1/3) [m]: Eq. 5 with `peeling_load`, Eq. 6 with P_e."""
    return cube_root(0.75 * reduced_radius * load / effective_modulus)


@njit(**INLINE)
def peeling_contact_radius(normal_force, pull_off, radicand, reduced_radius, effective_modulus, outer_branch):
    """Contact radius during peeling, Eq. 5 [m]. With F_t = 0 it is the JKR radius of docs/model.md#normal-contact."""
    return radius_from_load(peeling_load(normal_force, pull_off, radicand, outer_branch), reduced_radius,
                            effective_modulus)


@njit(**INLINE)
def critical_tangential_force(normal_force, pull_off, effective_shear_modulus, effective_modulus):
    """T_c = 4 sqrt((P P_c + P_c^2) G*/E*) [N] (Table 1), the end of peeling."""
    value = (normal_force * pull_off + pull_off * pull_off) * effective_shear_modulus / effective_modulus
    return 4.0 * math.sqrt(max(value, 0.0))


@njit(**INLINE)
def sliding_limit_eq7(normal_force, pull_off, friction):
    """Eq. 7 [N]: mu (P + 2P_c + 2 sqrt(P P_c + P_c^2)) * [(3P + 4P_c + 4s)/(3P + 6P_c + 6s)]^(3/2)."""
    p, pc = normal_force, pull_off
    s = math.sqrt(max(p * pc + pc * pc, 0.0))
    ratio = (3.0 * p + 4.0 * pc + 4.0 * s) / (3.0 * p + 6.0 * pc + 6.0 * s)
    return friction * (p + 2.0 * pc + 2.0 * s) * ratio**1.5


@njit(**INLINE)
def sliding_limit_needs_eq7(normal_force, pull_off, continuous):
    """Whether `sliding_limit` takes Eq. 7: adhesive, and P < -0.3 P_c or `continuous`."""
    return pull_off != 0.0 and (continuous or not normal_force >= SLIDING_CRITERION_SWITCH * pull_off)


@njit(**INLINE)
def sliding_limit_eq8(normal_force, pull_off, friction):
    """`sliding_limit` where Eq. 7 is not needed [N]: mu P without adhesion, Eq. 8 with. No branch."""
    return friction * max(normal_force, 0.0) if pull_off == 0.0 else friction * (normal_force + 2.0 * pull_off)


@njit(**INLINE)
def sliding_limit(normal_force, pull_off, friction, continuous):
    """Sliding limit T_s [N] (docs/model.md#tangential-contact item 3).

    Non-adhesive contact (P_c = 0): mu P. Adhesive: Eq. 8, mu (P + 2P_c), for
    P >= -0.3 P_c and Eq. 7 below; with `continuous`, min(Eq. 7, Eq. 8).
    """
    if sliding_limit_needs_eq7(normal_force, pull_off, continuous):
        eq7 = sliding_limit_eq7(normal_force, pull_off, friction)
        return min(sliding_limit_eq8(normal_force, pull_off, friction), eq7) if continuous else eq7
    return sliding_limit_eq8(normal_force, pull_off, friction)


@njit(**INLINE)
def cap_at_sliding_limit(fx, fy, fz, limit):
    """F_t scaled down to |F_t| = T_s where it exceeds T_s [N]: (fx, fy, fz, sliding). No branch."""
    fmag = math.sqrt(fx * fx + fy * fy + fz * fz)
    sliding = fmag > limit
    scale = limit / (fmag if fmag > 0.0 else 1.0)  # guarded: used only where sliding (fmag > 0)
    return (fx * scale if sliding else fx, fy * scale if sliding else fy, fz * scale if sliding else fz, sliding)


@njit(**INLINE)
def mindlin_theta(branch, tau, t_star, t_2star, mu_dp, mu_pe):
    """theta = cbrt(clip(theta^3, 0, 1)) of the current branch (docs/model.md#tangential-contact item 2); 0 where mu P_e <= 0.

    One division whatever the branch (numerator and denominator selected), no branch.
    """
    numerator = (tau + mu_dp if branch == LOAD
                 else (t_star - tau + 2.0 * mu_dp if branch == UNLOAD else tau - t_2star + 2.0 * mu_dp))
    denominator = mu_pe if branch == LOAD else 2.0 * mu_pe
    theta3 = 1.0 - numerator / (denominator if mu_pe > 0.0 else 1.0)  # guarded: dropped where mu_pe <= 0
    theta = cube_root(min(max(theta3, 0.0), 1.0))
    return theta if mu_pe > 0.0 else 0.0


@njit(**INLINE)
def tangential_prepare(fx, fy, fz, ux, uy, uz, peeled, nx, ny, nz, normal_force, pull_off,
                       reduced_radius, effective_modulus, effective_shear_modulus, outer_branch):
    """The part of a step that needs only the last state and this step's P and n.

    Rotates F_t (and u after peeling) onto the new tangent plane; before peeling,
    the radicand of Eq. 5 and, while it is positive, the peeling contact radius;
    otherwise the Mindlin radius of Eq. 6 (where P_e > 0). Split from
    `tangential_advance` so that the force loop can run this for a block of
    contacts in one loop, which LLVM vectorises: every case is computed with the
    same operations as a branch would, and the right one selected (one cube root).

    Returns (fx, fy, fz, ux, uy, uz, radicand [N^2], a [m]); radicand 0 after
    peeling, a 0 where no radius is needed.
    """
    fx, fy, fz = rotate_onto_plane(fx, fy, fz, nx, ny, nz)
    rux, ruy, ruz = rotate_onto_plane(ux, uy, uz, nx, ny, nz)
    if peeled:  # u is used only after peeling
        ux, uy, uz = rux, ruy, ruz
    p = normal_force
    radicand = 0.0 if peeled else peeling_radicand(p, pull_off, fx * fx + fy * fy + fz * fz,
                                                   effective_modulus, effective_shear_modulus)
    peeling = radicand > 0.0
    # after peeling, or if peeling completes before this step's increment (radicand <= 0): Eq. 6
    p_e = p + 2.0 * pull_off
    a = radius_from_load(peeling_load(p, pull_off, radicand, outer_branch) if peeling else p_e,
                         reduced_radius, effective_modulus)
    return fx, fy, fz, ux, uy, uz, radicand, (a if peeling or p_e > 0.0 else 0.0)


@njit(**INLINE)
def peeling_increment(fx, fy, fz, a, dx, dy, dz, normal_force, pull_off, effective_modulus,
                      effective_shear_modulus):
    """One step of the spring while peeling: (F_t [N] (3), the new radicand of Eq. 5 [N^2], k_t [N/m]).

    k_t = 8 G* a (Eq. 4 with theta = 1); F_t -= k_t Delta delta. No branch: the force
    loop runs it for a whole block at once (integrate/stepper.py).
    """
    k_t = 8.0 * effective_shear_modulus * a
    fx -= k_t * dx
    fy -= k_t * dy
    fz -= k_t * dz
    return fx, fy, fz, peeling_radicand(normal_force, pull_off, fx * fx + fy * fy + fz * fz, effective_modulus,
                                        effective_shear_modulus), k_t


@njit(**INLINE)
def tangential_advance(
    fx, fy, fz, ux, uy, uz, radicand, a, t_star, t_2star, branch, peeled,
    dx, dy, dz, normal_force, previous_normal_force, pull_off,
    effective_modulus, effective_shear_modulus, friction, slide_during_peeling, continuous_limit,
):
    """The rest of the step, from the output of `tangential_prepare` (see `tangential_update`)."""
    p = normal_force
    k_t = 0.0
    apply_limit = True
    mindlin = peeled

    if not peeled:
        if radicand > 0.0:
            fx, fy, fz, radicand, k_t = peeling_increment(fx, fy, fz, a, dx, dy, dz, p, pull_off,
                                                          effective_modulus, effective_shear_modulus)
            if radicand <= 0.0:
                peeled = True  # the limit below applies at the step peeling completes
                branch = LOAD
            else:
                apply_limit = slide_during_peeling
        else:
            # T_c fell below |F_t| (P fell): peeling is complete before this step's
            # increment, which follows Mindlin-Deresiewicz from here on.
            peeled = True
            branch = LOAD
            mindlin = True

    if mindlin:
        fx, fy, fz, ux, uy, uz, t_star, t_2star, branch, k_t, released = mindlin_increment(
            fx, fy, fz, ux, uy, uz, t_star, t_2star, branch, dx, dy, dz, p, previous_normal_force, pull_off, a,
            effective_shear_modulus, friction)
        if released:
            return 0.0, 0.0, 0.0, ux, uy, uz, t_star, t_2star, LOAD, peeled, False, 0.0

    sliding = False
    if apply_limit:
        fx, fy, fz, sliding = cap_at_sliding_limit(fx, fy, fz, sliding_limit(p, pull_off, friction, continuous_limit))
        if sliding:
            branch = LOAD
    return fx, fy, fz, ux, uy, uz, t_star, t_2star, branch, peeled, sliding, k_t


@njit(**INLINE)
def mindlin_increment(fx, fy, fz, ux, uy, uz, t_star, t_2star, branch, dx, dy, dz, normal_force,
                      previous_normal_force, pull_off, a, effective_shear_modulus, friction):
    """One Mindlin-Deresiewicz step after peeling (docs/model.md#tangential-contact item 2), before the sliding limit.

    A new loading (LOAD) takes u along F_t, or against the slip where F_t = 0;
    a slip against u reverses the branch (T* or T** = tau); Delta P shifts T*
    and T** by mu Delta P; theta follows the branch; F_t += -k_t Delta delta
    + sigma (1 - theta) mu Delta P u; a Masing curve that meets the virgin curve
    rejoins it. Written with selects only, so that the force loop can run it for
    a block of contacts at once (integrate/stepper.py); every value is computed
    by the same operations as a branch would.

    Returns (fx, fy, fz, ux, uy, uz, t_star, t_2star, branch, k_t, released);
    `released` where P_e = P + 2P_c <= 0: the caller then drops F_t, and u, T*,
    T** and the branch are the inputs.
    """
    p = normal_force
    p_e = p + 2.0 * pull_off
    ux0, uy0, uz0, t_star0, t_2star0, branch0 = ux, uy, uz, t_star, t_2star, branch
    load = branch == LOAD
    fmag = math.sqrt(fx * fx + fy * fy + fz * fz)
    dmag = math.sqrt(dx * dx + dy * dy + dz * dz)
    along_f = load and fmag > 0.0
    against_slip = load and not fmag > 0.0 and dmag > 0.0
    # guarded denominators: each quotient is used only where its denominator is positive
    f_div = fmag if along_f else 1.0
    d_div = dmag if against_slip else 1.0
    ux = fx / f_div if along_f else (-dx / d_div if against_slip else ux)
    uy = fy / f_div if along_f else (-dy / d_div if against_slip else uy)
    uz = fz / f_div if along_f else (-dz / d_div if against_slip else uz)
    tau = fx * ux + fy * uy + fz * uz
    s = -(dx * ux + dy * uy + dz * uz)
    to_unload = (branch == LOAD or branch == RELOAD) and s < 0.0
    to_reload = branch == UNLOAD and s > 0.0
    t_star = tau if to_unload else t_star
    t_2star = tau if to_reload else t_2star
    branch = UNLOAD if to_unload else (RELOAD if to_reload else branch)
    mu_dp = friction * (p - previous_normal_force)
    reversed_ = branch != LOAD
    t_star = t_star + mu_dp if reversed_ else t_star
    t_2star = t_2star - mu_dp if reversed_ else t_2star
    sigma = -1.0 if branch == UNLOAD else 1.0
    theta = mindlin_theta(branch, tau, t_star, t_2star, mu_dp, friction * p_e)
    k_t = 8.0 * effective_shear_modulus * a * theta
    shift = sigma * (1.0 - theta) * mu_dp
    fx += -k_t * dx + shift * ux
    fy += -k_t * dy + shift * uy
    fz += -k_t * dz + shift * uz
    tau = fx * ux + fy * uy + fz * uz
    # the Masing curve has rejoined the virgin curve
    rejoined = (branch == UNLOAD and tau <= -t_star) or (branch == RELOAD and tau >= t_star)
    branch = LOAD if rejoined else branch
    released = p_e <= 0.0
    return (fx, fy, fz, ux0 if released else ux, uy0 if released else uy, uz0 if released else uz,
            t_star0 if released else t_star, t_2star0 if released else t_2star, branch0 if released else branch,
            k_t, released)


@njit(**INLINE)
def tangential_update(
    fx, fy, fz, ux, uy, uz, t_star, t_2star, branch, peeled,
    dx, dy, dz, nx, ny, nz,
    normal_force, previous_normal_force, pull_off,
    reduced_radius, effective_modulus, effective_shear_modulus, friction,
    outer_branch, slide_during_peeling, continuous_limit,
):
    """One step of the tangential state machine of docs/model.md#tangential-contact.

    Inputs: spring force F_t (fx, fy, fz) [N] and unit tangent u of the last step,
    reversal values T*, T** [N], branch, peeled flag; the slip of i over the step
    Delta delta (dx, dy, dz) [m] (already in the tangent plane); the unit normal n;
    the elastic normal force P at the end of the step and at the previous step [N];
    P_c [N]; R* [m]; E*, G* [Pa]; mu; `outer_branch` (alpha >= -0.48075 alpha_F).

    Returns (fx, fy, fz, ux, uy, uz, t_star, t_2star, branch, peeled, sliding, k_t)
    with k_t = 8 G* a theta [N/m], the spring stiffness used for damping (docs/model.md#damping).
    """
    fx, fy, fz, ux, uy, uz, radicand, a = tangential_prepare(
        fx, fy, fz, ux, uy, uz, peeled, nx, ny, nz, normal_force, pull_off,
        reduced_radius, effective_modulus, effective_shear_modulus, outer_branch)
    return tangential_advance(fx, fy, fz, ux, uy, uz, radicand, a, t_star, t_2star, branch, peeled,
                              dx, dy, dz, normal_force, previous_normal_force, pull_off,
                              effective_modulus, effective_shear_modulus, friction, slide_during_peeling,
                              continuous_limit)
