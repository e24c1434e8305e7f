"""Velocity Verlet for translation and rotation, with the force loop (docs/model.md#conventions, #damping, #motion-and-time-step).

One step:
  1. kick-drift (prange over particles): v += dt/2 a, w += dt/2 dw/dt, x += dt v;
     take particles that left the domain out;
  2. if the displacements since the last build spread by more than the skin
     (see kick_drift), rebuild the list;
  3. contact forces (one prange over blocks of pairs, then blocks of particles per
     wall): each pair or particle-wall contact writes its own force and torques and
     updates its own history row, with half-step velocities (docs/model.md#damping);
  4. gather and kick (prange over particles): sum the pair terms in the fixed order
     of the CSR index, add the wall terms and body forces, v += dt/2 a.
Within a run of steps, 4 and the next step's 1 are one parallel loop (`gather_kick_drift`):
each particle still gets the same operations in the same order.
Pair and wall contacts run the one contact-model composition, physics/contact/compose.py.
No atomics and a fixed summation order: results do not depend on the thread count.
All quantities SI.
"""

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from .._jit import INLINE, JIT, JIT_UNCACHED, PJIT
from ..neighbours.verlet import candidate_pairs, merge_history, particle_pair_index
from ..physics.contact.compose import (BLOCK, CALLER_A, CALLER_B, FORCE_X, FORCE_Y, FORCE_Z, N_STAGE, NX, NY, NZ, TANGENTIAL_X,
                                       TANGENTIAL_Y, TANGENTIAL_Z, begin_contact, contact_constants, evaluate_block,
                                       lever_arm, normal_state, stage_contact, velocity_arm, wall_lever_arm)
from ..physics.contact.normal import jkr_root
from ..physics.materials import ContactParameters
from ..physics.species import ContactTable, pair_parameters_of, pair_type
from ..physics.walls import WallTable, wall_parameters_of
from ..physics.contact.history import BONDED

STATUS_DONE = 0
STATUS_NON_FINITE = 2
STATUS_STOP_WANTED = 3


class BodyForces(NamedTuple):
    """Accelerations on every particle [m/s^2], and a preparation drag rate [1/s].

    gravity (gx, gy, gz); a centripetal pull of magnitude `centripetal` towards
    (cx, cy, cz) (docs/preparation.md); drag -drag_rate * v (0 outside preparation).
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
    """Per-pair constants shared by every pair when all spheres are alike.

    `uniform` False: the pair loop forms them per pair from the radii and masses.
    R* [m], m* [kg], P_c [N], a0 [m], break and maximum-tension overlaps [m].
    """

    uniform: bool
    reduced_radius: float
    reduced_mass: float
    pull_off: float
    zero_load_radius: float
    break_overlap: float
    max_tension_overlap: float


def uniform_constants(radii, masses, table, flags):
    """`UniformConstants` for these spheres of a `ContactTable` (uniform only if all radii and masses
    are equal and there is one species)."""
    uniform = (radii.size > 0 and table.pair.shape[0] == 1
               and bool(np.all(radii == radii[0]) and np.all(masses == masses[0])))
    if not uniform:
        return UniformConstants(False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    pair_params = pair_parameters_of(table, 0)
    r, m = float(radii[0]), float(masses[0])
    r_red, m_red = r * r / (r + r), m * m / (m + m)
    pc = contact_constants(pair_params.surface_energy, r, r, r_red, pair_params.effective_modulus, flags)
    return UniformConstants(True, r_red, m_red, *pc)


class Domain(NamedTuple):
    """Axis-aligned box [m]; particles that leave it stop interacting (docs/model.md#impact-runs)."""

    enabled: bool
    lo_x: float
    lo_y: float
    lo_z: float
    hi_x: float
    hi_y: float
    hi_z: float


@njit(**INLINE)
def _kick_drift_particle(i, positions, velocities, omegas, acc, ang_acc, active, ref_positions, dt, domain,
                         step, exit_step, exit_velocity):
    """First half kick and drift of active particle i, and its exit from the domain.

    Returns its displacement since the last build [m] (x, y, z).
    """
    h = 0.5 * dt
    for d in range(3):
        velocities[i, d] += h * acc[i, d]
        omegas[i, d] += h * ang_acc[i, d]
        positions[i, d] += dt * velocities[i, d]
    x, y, z = positions[i, 0], positions[i, 1], positions[i, 2]
    if domain.enabled and (x < domain.lo_x or x > domain.hi_x or y < domain.lo_y or y > domain.hi_y
                           or z < domain.lo_z or z > domain.hi_z):
        active[i] = False
        exit_step[i] = step
        for d in range(3):
            exit_velocity[i, d] = velocities[i, d]
    return x - ref_positions[i, 0], y - ref_positions[i, 1], z - ref_positions[i, 2]


@njit(**PJIT)  # parallel like its callers: it calls the prange `_farthest_from` (see `_jit.JIT_UNCACHED`)
def _list_is_stale(positions, ref_positions, active, half_skin, lo_x, lo_y, lo_z, hi_x, hi_y, hi_z):
    """True when the displacements, whose bounding box is lo..hi [m], may have closed a pair by more than the skin.

    Pair distances change only by relative motion: if every displacement d_i since
    the build lies within skin/2 of one common vector c, no pair has closed by more
    than the skin (|d_i - d_j| <= |d_i - c| + |c - d_j|). c is the centre of the
    displacements' bounding box, so an agglomerate flying or bouncing as a whole
    does not trigger rebuilds. The box's half-diagonal bounds max |d_i - c| from
    above; only when that bound exceeds skin/2 is max |d_i - c| itself measured
    (at most sqrt(3) x smaller: ~25 % fewer rebuilds in the benchmark impacts).
    """
    if hi_x < lo_x:
        return False  # no active particle
    ex, ey, ez = hi_x - lo_x, hi_y - lo_y, hi_z - lo_z
    if 0.25 * (ex * ex + ey * ey + ez * ez) <= half_skin * half_skin:
        return False
    # the bound failed: measure max |d_i - c| itself
    return _farthest_from(positions, ref_positions, active, 0.5 * (lo_x + hi_x), 0.5 * (lo_y + hi_y),
                          0.5 * (lo_z + hi_z)) > half_skin * half_skin


@njit(**PJIT)
def kick_drift(positions, velocities, omegas, acc, ang_acc, active, ref_positions, dt, half_skin,
               domain, step, exit_step, exit_velocity):
    """First half kick and drift, and exits from the domain; True when the neighbour list must be rebuilt.

    A particle outside the domain after its drift is taken out of the force loop
    and its exit (step number `step`, velocity) recorded (docs/model.md#impact-runs): every step, so
    that an exit is recorded at its step whatever the skin. The rebuild test: `_list_is_stale`.
    """
    lo_x = lo_y = lo_z = np.inf
    hi_x = hi_y = hi_z = -np.inf
    for i in prange(positions.shape[0]):
        if not active[i]:
            continue
        sx, sy, sz = _kick_drift_particle(i, positions, velocities, omegas, acc, ang_acc, active, ref_positions,
                                          dt, domain, step, exit_step, exit_velocity)
        lo_x = min(lo_x, sx)
        lo_y = min(lo_y, sy)
        lo_z = min(lo_z, sz)
        hi_x = max(hi_x, sx)
        hi_y = max(hi_y, sy)
        hi_z = max(hi_z, sz)
    return _list_is_stale(positions, ref_positions, active, half_skin, lo_x, lo_y, lo_z, hi_x, hi_y, hi_z)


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
#: Columns of the per-contact terms of the wall loop, one row per (wall, particle): force on the
#: particle [N], torque on it [N m], and 1 where the contact was evaluated this step.
WALL_FORCE, WALL_TORQUE, WALL_TOUCHED = 0, 3, 6
N_WALL_TERMS = 7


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
    """Relative velocity of i at the contact [m/s]: v_c = v_i - v_j + (l_i w_i + l_j w_j) x n (docs/model.md#conventions)."""
    wx = li * omegas[i, 0] + lj * omegas[j, 0]
    wy = li * omegas[i, 1] + lj * omegas[j, 1]
    wz = li * omegas[i, 2] + lj * omegas[j, 2]
    return (velocities[i, 0] - velocities[j, 0] + wy * nz - wz * ny,
            velocities[i, 1] - velocities[j, 1] + wz * nx - wx * nz,
            velocities[i, 2] - velocities[j, 2] + wx * ny - wy * nx)


@njit(**JIT)
def max_normal_stiffness(positions, radii, masses, pair_i, pair_j, hi, table, flags):
    """Largest k_n = dP/dalpha [N/m] of the bonded pairs, by the model's normal law (a set-up check);
    table: the `ContactTable`."""
    k_max = 0.0
    for p in range(pair_i.shape[0]):
        if hi[p, BONDED] == 0:
            continue
        i, j = pair_i[p], pair_j[p]
        params = pair_parameters_of(table, pair_type(table.species[i], table.species[j], table.n_species))
        dx, dy, dz, dist, overlap = pair_separation(i, j, positions, radii)
        r_red = radii[i] * radii[j] / (radii[i] + radii[j])
        p_c, a0, brk, mxt = contact_constants(params.surface_energy, radii[i], radii[j], r_red,
                                              params.effective_modulus, flags)
        t = jkr_root(overlap * r_red / (a0 * a0)) if p_c > 0.0 else 0.0
        a, p_el, k_n = normal_state(t, overlap, r_red, p_c, a0, params.effective_modulus)
        k_max = max(k_max, k_n)
    return k_max


@njit(**INLINE)
def _no_force(p, terms):
    for c in range(N_PAIR_TERMS):
        terms[p, c] = 0.0


@njit(**INLINE)
def _stage_pairs(b, stage, rows, positions, velocities, omegas, radii, masses, active, pair_i, pair_j, hf, hi,
                 terms, params, flags, consts, table, t):
    """Stage the pairs of type t in contact of block b (pairs b BLOCK .. (b + 1) BLOCK - 1): (m staged,
    all adhesive).

    Geometry, bond bookkeeping and history of each pair in contact go to `stage`
    (physics/contact/compose.py); pairs out of contact get zero terms here. With more
    than one species, each block is taken once per pair type (`table`, a `ContactTable`)
    and stages only its pairs of type t, so every pair is evaluated (and its row
    written) once, with its type's parameters `params`.
    """
    n_pairs = pair_i.shape[0]
    mixed = table.n_species > 1
    m = 0
    adhesive = True  # every contact of the block: the vectorised JKR pass
    for p in range(b * BLOCK, min((b + 1) * BLOCK, n_pairs)):
        i = pair_i[p]
        j = pair_j[p]
        if mixed and pair_type(table.species[i], table.species[j], table.n_species) != t:
            continue  # another pair type's pass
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
        in_contact, formed = begin_contact(hf, hi, p, overlap, p_c, brk, flags)
        if not in_contact:
            _no_force(p, terms)
            continue
        inv = 1.0 / dist
        nx, ny, nz = dx * inv, dy * inv, dz * inv
        li = lever_arm(radii[i], overlap, flags.torque_arm)
        lj = lever_arm(radii[j], overlap, flags.torque_arm)
        vcx, vcy, vcz = contact_velocity(i, j, nx, ny, nz, velocity_arm(radii[i], overlap, flags.torque_arm),
                                         velocity_arm(radii[j], overlap, flags.torque_arm), velocities, omegas)
        stage[CALLER_A, m] = li
        stage[CALLER_B, m] = lj
        adhesive = adhesive and p_c > 0.0
        m = stage_contact(stage, rows, m, p, overlap, nx, ny, nz, vcx, vcy, vcz, formed, r_red, m_red, p_c,
                          a0, mxt, hf, hi)
    return m, adhesive


@njit(**INLINE)
def _pair_terms(stage, rows, m, terms):
    """The evaluated block's forces become its pairs' terms: force on i, torques on i and j."""
    for k in range(m):
        p = rows[k]
        nx, ny, nz = stage[NX, k], stage[NY, k], stage[NZ, k]
        tx, ty, tz = stage[TANGENTIAL_X, k], stage[TANGENTIAL_Y, k], stage[TANGENTIAL_Z, k]
        # M_i = l_i n x F_t,i and M_j = l_j n x F_t,i (docs/model.md#conventions)
        cx = ny * tz - nz * ty
        cy = nz * tx - nx * tz
        cz = nx * ty - ny * tx
        li, lj = stage[CALLER_A, k], stage[CALLER_B, k]
        terms[p, FORCE] = stage[FORCE_X, k]
        terms[p, FORCE + 1] = stage[FORCE_Y, k]
        terms[p, FORCE + 2] = stage[FORCE_Z, k]
        terms[p, TORQUE_I] = li * cx
        terms[p, TORQUE_I + 1] = li * cy
        terms[p, TORQUE_I + 2] = li * cz
        terms[p, TORQUE_J] = lj * cx
        terms[p, TORQUE_J + 1] = lj * cy
        terms[p, TORQUE_J + 2] = lj * cz


@njit(**INLINE)
def _stage_wall(b, stage, rows, positions, velocities, omegas, radii, masses, active, walls, wall_hf, wall_hi,
                wall_terms, params, flags, table):
    """Stage the contacts of wall block b (wall w and species s of row ws = b // n_blocks = w n_species + s,
    a block of particles): (m staged, all adhesive).

    A wall is a plane: a point p_w on it, its unit normal n_w (into the free
    half-space) and its contact parameters with species s, `params` (`walls`, a
    `WallTable`). A particle touches it where alpha = R_i - (x_i - p_w) . n_w >= 0,
    or while bonded to it; the contact normal from the particle to the wall is -n_w,
    R* = R_i, m* = m_i. Contact (wall w, particle i) owns row w n + i of `wall_terms`
    and of the wall history; only the pass of the particle's species writes it.
    """
    n = positions.shape[0]
    n_blocks = (n + BLOCK - 1) // BLOCK
    ws = b // n_blocks
    w = ws // table.n_species
    s = ws - w * table.n_species
    mixed = table.n_species > 1
    px, py, pz = walls.point[w, 0], walls.point[w, 1], walls.point[w, 2]
    nx, ny, nz = -walls.normal[w, 0], -walls.normal[w, 1], -walls.normal[w, 2]
    m = 0
    adhesive = True
    start = (b - ws * n_blocks) * BLOCK
    for i in range(start, min(start + BLOCK, n)):
        if mixed and table.species[i] != s:
            continue
        row = w * n + i
        wall_terms[row, WALL_TOUCHED] = 0.0
        if not active[i]:
            continue
        # alpha = R - d, d the distance of the centre from the plane (along n_w = -n)
        overlap = radii[i] + ((positions[i, 0] - px) * nx + (positions[i, 1] - py) * ny
                              + (positions[i, 2] - pz) * nz)
        if not (overlap >= 0.0 or wall_hi[row, BONDED] != 0):
            continue
        wall_terms[row, WALL_TOUCHED] = 1.0
        p_c, a0, brk, mxt = contact_constants(params.surface_energy, radii[i], 0.0, radii[i],
                                              params.effective_modulus, flags)
        in_contact, formed = begin_contact(wall_hf, wall_hi, row, overlap, p_c, brk, flags)
        if not in_contact:
            for c in range(WALL_TOUCHED):
                wall_terms[row, c] = 0.0
            continue
        li = wall_lever_arm(radii[i], overlap, flags.torque_arm)
        lv = velocity_arm(radii[i], overlap, flags.torque_arm)
        # v_c = v_i + l_i w_i x n: the wall is at rest
        wx, wy, wz = lv * omegas[i, 0], lv * omegas[i, 1], lv * omegas[i, 2]
        vcx = velocities[i, 0] + (wy * nz - wz * ny)
        vcy = velocities[i, 1] + (wz * nx - wx * nz)
        vcz = velocities[i, 2] + (wx * ny - wy * nx)
        stage[CALLER_A, m] = li
        adhesive = adhesive and p_c > 0.0
        m = stage_contact(stage, rows, m, row, overlap, nx, ny, nz, vcx, vcy, vcz, formed, radii[i], masses[i],
                          p_c, a0, mxt, wall_hf, wall_hi)
    return m, adhesive


@njit(**INLINE)
def _wall_terms(stage, rows, m, wall_terms):
    """The evaluated block's forces become its wall contacts' terms: force on the particle, torque on it."""
    for k in range(m):
        row = rows[k]
        nx, ny, nz = stage[NX, k], stage[NY, k], stage[NZ, k]
        tx, ty, tz = stage[TANGENTIAL_X, k], stage[TANGENTIAL_Y, k], stage[TANGENTIAL_Z, k]
        li = stage[CALLER_A, k]
        wall_terms[row, WALL_FORCE] = stage[FORCE_X, k]
        wall_terms[row, WALL_FORCE + 1] = stage[FORCE_Y, k]
        wall_terms[row, WALL_FORCE + 2] = stage[FORCE_Z, k]
        # M = l_i n x F_t
        wall_terms[row, WALL_TORQUE] = li * (ny * tz - nz * ty)
        wall_terms[row, WALL_TORQUE + 1] = li * (nz * tx - nx * tz)
        wall_terms[row, WALL_TORQUE + 2] = li * (nx * ty - ny * tx)


@njit(**PJIT)
def contact_forces(positions, velocities, omegas, radii, masses, active, pair_i, pair_j, hf, hi, terms,
                   walls, wall_hf, wall_hi, wall_terms, dt, table, flags, consts):
    """Every contact writes its terms: each listed pair its row of `terms` (force on i, torques on
    i and j [N, N m]), each (wall w, particle i) its row w n + i of `wall_terms` (docs/model.md#conventions, #normal-contact-5).

    One prange over the blocks of BLOCK pairs, each iteration also running the blocks of
    BLOCK particles of each wall that fall on it (spread evenly): a block is staged
    (`_stage_pairs`, `_stage_wall`), the contact model runs on it (`evaluate_block`,
    physics/contact/compose.py: the one composition, compiled once for both kinds), and
    its forces become terms. Updates the history
    rows. Every block writes only its own rows, so the split between threads changes
    no bit; one parallel region for pairs and walls is one fork-join a step fewer than
    two (docs/performance.md, round 10). `table` (a `ContactTable`) gives each pair type's
    parameters; with several species the pair blocks run once per pair type and the wall
    blocks once per species (docs/mixtures.md), each pass with its own parameters.
    """
    n_types = table.pair.shape[0]
    n_pair = (pair_i.shape[0] + BLOCK - 1) // BLOCK
    n_blocks = (positions.shape[0] + BLOCK - 1) // BLOCK
    n_wall = walls.point.shape[0] * table.n_species * n_blocks
    n_pair_all = n_types * n_pair
    # Iteration b runs pair block b and the wall blocks that fall on it, spread evenly over the
    # iterations: prange splits the iterations into equal runs, one per thread, and the wall blocks
    # (cheap: few particles touch a wall) at the end would give one thread the larger share of the
    # pair blocks (docs/performance.md, session 15).
    n_iter = max(n_pair_all, n_wall)
    for b in prange(n_iter):
        stage = np.empty((N_STAGE, BLOCK))
        rows = np.empty(BLOCK, dtype=np.int64)
        first_wall = (b * n_wall + n_iter - 1) // n_iter  # wall blocks first_wall..end_wall - 1
        end_wall = ((b + 1) * n_wall + n_iter - 1) // n_iter
        # job 0: pair block b (if there is one); job 1, 2, ...: the wall blocks of this iteration
        for job in range(0 if b < n_pair_all else 1, 1 + end_wall - first_wall):
            if job == 0:
                t = b // n_pair
                block_params = pair_parameters_of(table, t)
                m, adhesive = _stage_pairs(b - t * n_pair, stage, rows, positions, velocities, omegas, radii,
                                           masses, active, pair_i, pair_j, hf, hi, terms, block_params, flags,
                                           consts, table, t)
                block_hf, block_hi = hf, hi
            else:
                k = first_wall + job - 1
                block_params = wall_parameters_of(walls, k // n_blocks)
                m, adhesive = _stage_wall(k, stage, rows, positions, velocities, omegas, radii, masses,
                                          active, walls, wall_hf, wall_hi, wall_terms, block_params, flags, table)
                block_hf, block_hi = wall_hf, wall_hi
            # one call site: the composition is compiled once, for pairs and walls alike
            evaluate_block(stage, rows, m, adhesive, block_hf, block_hi, dt, block_params, flags)
            if job == 0:
                _pair_terms(stage, rows, m, terms)
            else:
                _wall_terms(stage, rows, m, wall_terms)


@njit(**INLINE)
def _gather_particle(i, positions, velocities, omegas, acc, ang_acc, masses, inertias, active, csr_start,
                     csr_entries, terms, wall_terms, wall_force, h, body, second_kick):
    """Particle i's force and torque summed, its accelerations and, with `second_kick`, its second half kick.

    Returns 1 when its state is not finite, else 0.
    """
    n = positions.shape[0]
    wall_force[i, 0] = 0.0
    wall_force[i, 1] = 0.0
    wall_force[i, 2] = 0.0
    if not active[i]:
        return 0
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
    n_walls = wall_terms.shape[0] // n
    for w in range(n_walls):
        row = w * n + i
        if wall_terms[row, WALL_TOUCHED] != 0.0:
            wx, wy, wz = wall_terms[row, WALL_FORCE], wall_terms[row, WALL_FORCE + 1], wall_terms[row, WALL_FORCE + 2]
            fx += wx
            fy += wy
            fz += wz
            wall_force[i, 0] -= wx
            wall_force[i, 1] -= wy
            wall_force[i, 2] -= wz
            mx += wall_terms[row, WALL_TORQUE]
            my += wall_terms[row, WALL_TORQUE + 1]
            mz += wall_terms[row, WALL_TORQUE + 2]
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
    return 0 if math.isfinite(total) else 1


@njit(**PJIT)
def gather_kick(positions, velocities, omegas, acc, ang_acc, masses, inertias, active,
                csr_start, csr_entries, terms, wall_terms, wall_force, dt, body, second_kick):
    """Sum forces per particle, add the wall contacts and body forces, second half kick.

    The pair terms are summed in the fixed order of the CSR index, then the wall
    terms in the order of the walls. wall_force: the force on the walls [N], per particle.
    Returns the number of particles whose state became non-finite.
    `second_kick` False evaluates accelerations only (start of a stage).
    """
    h = 0.5 * dt
    bad = 0
    for i in prange(positions.shape[0]):
        bad += _gather_particle(i, positions, velocities, omegas, acc, ang_acc, masses, inertias, active,
                                csr_start, csr_entries, terms, wall_terms, wall_force, h, body, second_kick)
    return bad


@njit(**PJIT)
def gather_kick_drift(positions, velocities, omegas, acc, ang_acc, masses, inertias, active,
                      csr_start, csr_entries, terms, wall_terms, wall_force, dt, body,
                      ref_positions, half_skin, domain, next_step, exit_step, exit_velocity):
    """`gather_kick` of one step and `kick_drift` of the next (step number `next_step`) in one pass.

    One parallel region a step fewer: on two threads `kick_drift` alone took 2-3x its one-thread
    time, the cost of starting a region (docs/performance.md, "Session 14"). Each particle gets the same operations in the same order as
    in the two kernels, so results are the same bits. Returns (number of particles whose
    state became non-finite, whether the neighbour list must be rebuilt); when that number is
    not 0 the finite particles have already made the next step's first half kick and drift.
    """
    h = 0.5 * dt
    bad = 0
    lo_x = lo_y = lo_z = np.inf
    hi_x = hi_y = hi_z = -np.inf
    for i in prange(positions.shape[0]):
        bad += _gather_particle(i, positions, velocities, omegas, acc, ang_acc, masses, inertias, active,
                                csr_start, csr_entries, terms, wall_terms, wall_force, h, body, True)
        if not active[i]:
            continue
        sx, sy, sz = _kick_drift_particle(i, positions, velocities, omegas, acc, ang_acc, active, ref_positions,
                                          dt, domain, next_step, exit_step, exit_velocity)
        lo_x = min(lo_x, sx)
        lo_y = min(lo_y, sy)
        lo_z = min(lo_z, sz)
        hi_x = max(hi_x, sx)
        hi_y = max(hi_y, sy)
        hi_z = max(hi_z, sz)
    return bad, _list_is_stale(positions, ref_positions, active, half_skin, lo_x, lo_y, lo_z, hi_x, hi_y, hi_z)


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
            walls, wall_hf, wall_hi, wall_force, exit_step, exit_velocity,
            table, flags, body, domain, consts):
    """Run up to n_steps velocity-Verlet steps from step number `step`.

    The same code runs on any number of threads (prange pair and wall loops, then
    the CSR gather in a fixed order): results are bit-identical whatever the thread count.
    walls: a `WallTable` (no rows: no wall); wall_hf, wall_hi: one history row per
    (wall, particle), row w n + i.

    Returns (status, steps_done, n_bad, pair_i, pair_j, hf, hi, csr_start, csr_entries,
    n_rebuilds, dropped_breaks); the list arrays are new objects after a rebuild.
    """
    terms = _term_table(pair_i.shape[0])
    wall_terms = np.zeros((walls.point.shape[0] * positions.shape[0], N_WALL_TERMS))
    n_rebuilds = 0
    dropped = 0
    if n_steps <= 0:
        return (STATUS_DONE, 0, 0, pair_i, pair_j, hf, hi, csr_start, csr_entries, n_rebuilds, dropped)
    stale = kick_drift(positions, velocities, omegas, acc, ang_acc, active, ref_positions, dt, 0.5 * skin,
                       domain, step + 1, exit_step, exit_velocity)
    for k in range(n_steps):
        if stale:
            pair_i, pair_j, hf, hi, csr_start, csr_entries, d = rebuild(
                positions, radii, active, ref_positions, skin, pair_i, pair_j, hf, hi
            )
            dropped += d
            n_rebuilds += 1
            if pair_i.shape[0] > terms.shape[0]:
                terms = _term_table(pair_i.shape[0])
        contact_forces(positions, velocities, omegas, radii, masses, active, pair_i, pair_j, hf, hi, terms,
                       walls, wall_hf, wall_hi, wall_terms, dt, table, flags, consts)
        if k == n_steps - 1:
            bad = gather_kick(positions, velocities, omegas, acc, ang_acc, masses, inertias, active,
                              csr_start, csr_entries, terms, wall_terms, wall_force, dt, body, True)
        else:  # this step's second kick and the next step's first kick and drift
            bad, stale = gather_kick_drift(positions, velocities, omegas, acc, ang_acc, masses, inertias, active,
                                           csr_start, csr_entries, terms, wall_terms, wall_force, dt, body,
                                           ref_positions, 0.5 * skin, domain, step + k + 2, exit_step,
                                           exit_velocity)
        if bad > 0:
            return (STATUS_NON_FINITE, k + 1, bad, pair_i, pair_j, hf, hi, csr_start, csr_entries,
                    n_rebuilds, dropped)
    return (STATUS_DONE, n_steps, 0, pair_i, pair_j, hf, hi, csr_start, csr_entries, n_rebuilds, dropped)


def pair_forces(positions, velocities, omegas, radii, masses, active, pair_i, pair_j, hf, hi,
                terms, dt, params, flags, consts):
    """The pair contacts alone (`contact_forces` with no wall) of one material, `params` its
    `ContactParameters`: for tests and benchmarks of the pair loop."""
    walls = WallTable(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, len(ContactParameters._fields))))
    table = ContactTable(np.zeros(radii.shape[0], dtype=np.int64), 1, np.array([tuple(params)], dtype=np.float64))
    contact_forces(positions, velocities, omegas, radii, masses, active, pair_i, pair_j, hf, hi, terms,
                   walls, np.zeros((0, hf.shape[1])), np.zeros((0, hi.shape[1]), dtype=hi.dtype),
                   np.zeros((0, N_WALL_TERMS)), dt, table, flags, consts)


def evaluate_forces(positions, velocities, omegas, acc, ang_acc, radii, masses, inertias, active,
                    pair_i, pair_j, hf, hi, csr_start, csr_entries, walls, wall_hf, wall_hi, wall_force,
                    table, flags, body, consts):
    """Accelerations at the start of a stage, with zero slip (dt = 0: no history increment).

    Bonds form where alpha >= 0; damping acts on the current velocities.
    Returns (number of non-finite particles, per-pair force on i (n_pairs, 3)).
    Plain Python around the kernels: it runs once a stage, and compiled it
    could not be cached (a serial caller of prange kernels, `_jit.JIT_UNCACHED`).
    """
    n_pairs = pair_i.shape[0]
    terms = np.zeros((n_pairs, N_PAIR_TERMS))
    wall_terms = np.zeros((walls.point.shape[0] * positions.shape[0], N_WALL_TERMS))
    contact_forces(positions, velocities, omegas, radii, masses, active, pair_i, pair_j, hf, hi, terms,
                   walls, wall_hf, wall_hi, wall_terms, 0.0, table, flags, consts)
    bad = gather_kick(positions, velocities, omegas, acc, ang_acc, masses, inertias, active,
                      csr_start, csr_entries, terms, wall_terms, wall_force, 0.0, body, False)
    return bad, terms[:, FORCE:FORCE + 3].copy()
