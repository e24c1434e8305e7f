"""The blocked, partly vectorised pair loop against one `apply_contact` call per contact, bit for bit."""

import numpy as np
import pytest
from numba import njit

from agglodem.integrate import stepper
from agglodem.physics.contact.compose import apply_contact, lever_arm
from agglodem.physics.contact.model import ContactOptions
from agglodem.physics.materials import Material, effective_modulus
from agglodem.simulation import Simulation
from agglodem.physics.contact.history import (BONDED, BRANCH, FT_X, JKR_ROOT, N_FLOAT, N_INT, P_PREV, PEELED, T_2STAR,
                                     T_STAR, U_X)


@njit(cache=True)  # Python's error model: the laws must not divide by zero even in unused selects
def _one_call_per_contact(positions, velocities, omegas, radii, masses, active, pair_i, pair_j, hf, hi, dt,
                          params, flags, consts):
    """The pair terms as `apply_contact` gives them, one contact at a time (as the wall contact is done)."""
    terms = np.zeros((pair_i.shape[0], 9))
    for p in range(pair_i.shape[0]):
        i, j = pair_i[p], pair_j[p]
        if not (active[i] and active[j]):
            continue
        dx, dy, dz, dist, overlap = stepper.pair_separation(i, j, positions, radii)
        if hi[p, BONDED] == 0 and overlap < 0.0:
            continue
        r_red, m_red, p_c, a0, brk, mxt = stepper.pair_constants(i, j, radii, masses, params, flags, consts)
        inv = 1.0 / dist
        nx, ny, nz = dx * inv, dy * inv, dz * inv
        li = lever_arm(radii[i], overlap, flags.torque_arm)
        lj = lever_arm(radii[j], overlap, flags.torque_arm)
        vcx, vcy, vcz = stepper.contact_velocity(i, j, nx, ny, nz, li, lj, velocities, omegas)
        fx, fy, fz, tx, ty, tz, _ = apply_contact(hf, hi, p, overlap, nx, ny, nz, vcx, vcy, vcz, r_red, m_red,
                                                  p_c, a0, brk, mxt, dt, params, flags)
        cx, cy, cz = ny * tz - nz * ty, nz * tx - nx * tz, nx * ty - ny * tx
        terms[p, 0], terms[p, 1], terms[p, 2] = fx, fy, fz
        terms[p, 3], terms[p, 4], terms[p, 5] = li * cx, li * cy, li * cz
        terms[p, 6], terms[p, 7], terms[p, 8] = lj * cx, lj * cy, lj * cz
    return terms


def _dimers(n_pairs, gamma, polydisperse, options, seed, peeled_fraction=0.4):
    """Separate dimers whose contacts span every state of SPEC 3-4: compressed and stretched
    bonds (some past breaking), new contacts, peeling and post-peeling on each branch, tangential
    forces from small to beyond the sliding limit, random slips and spins."""
    rng = np.random.default_rng(seed)
    radius = 2.5e-6
    r = radius * (rng.uniform(0.6, 1.4, 2 * n_pairs) if polydisperse else np.ones(2 * n_pairs))
    x = np.zeros((2 * n_pairs, 3))
    x[0::2, 0] = np.arange(n_pairs) * 40e-6  # dimers far apart
    x[:, 2] = 20e-6
    material = Material(surface_energy=gamma)
    ri, rj = r[0::2], r[1::2]
    r_red = ri * rj / (ri + rj)
    p_c = 3 * np.pi * max(gamma, 1e-3) * r_red  # overlap scales; the real P_c comes from the kernels
    e_star = effective_modulus(material.youngs_modulus, material.poisson_ratio, material.youngs_modulus,
                               material.poisson_ratio)
    alpha_f = (3 * p_c**2 / (16 * r_red * e_star**2)) ** (1 / 3)
    overlap = alpha_f * rng.uniform(-1.3, 4.0, n_pairs)
    direction = rng.normal(size=(n_pairs, 3))
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    x[1::2] = x[0::2] + direction * (ri + rj - overlap)[:, None]
    sim = Simulation(x, r, np.zeros_like(x), material, dt=1e-9, options=options, wall=False)
    params, flags = sim._pair_params(), sim._flags
    v = rng.normal(scale=0.05, size=x.shape)
    w = rng.normal(scale=2e4, size=x.shape)
    hf = np.zeros((n_pairs, N_FLOAT))
    hi = np.zeros((n_pairs, N_INT), dtype=np.int64)
    hi[:, BONDED] = rng.random(n_pairs) < 0.85
    hi[:, PEELED] = rng.random(n_pairs) < peeled_fraction
    hi[:, BRANCH] = rng.integers(0, 3, n_pairs)
    ft = rng.normal(size=(n_pairs, 3)) * (p_c * rng.uniform(0.0, 1.5, n_pairs))[:, None]
    ft[rng.random(n_pairs) < 0.05] = 0.0
    hf[:, FT_X:FT_X + 3] = ft
    u = rng.normal(size=(n_pairs, 3))
    hf[:, U_X:U_X + 3] = u / np.linalg.norm(u, axis=1)[:, None]
    hf[:, T_STAR] = rng.uniform(-1, 1, n_pairs) * p_c
    hf[:, T_2STAR] = rng.uniform(-1, 1, n_pairs) * p_c
    hf[:, P_PREV] = rng.uniform(-1, 2, n_pairs) * p_c
    hf[:, JKR_ROOT] = rng.uniform(0.6, 1.4, n_pairs)
    active = np.ones(2 * n_pairs, bool)
    active[rng.integers(0, 2 * n_pairs, 3)] = False
    pair_i = np.arange(0, 2 * n_pairs, 2)
    pair_j = pair_i + 1
    masses = sim.masses
    return (x, v, w, r, masses, active, pair_i, pair_j, hf, hi), params, flags, sim._constants()


@pytest.mark.parametrize("gamma, polydisperse, options, peeled_fraction", [
    (0.02, False, ContactOptions(), 0.4),
    (1e-5, True, ContactOptions(), 0.4),
    (1.0, False, ContactOptions(continuous_sliding_limit=True, normal_damping_stiffness="hertz"), 0.4),
    (0.02, True, ContactOptions(slide_during_peeling=True, bond_break="max_tension", torque_arm="radius",
                                pull_off_radius="particle"), 0.4),
    (0.0, False, ContactOptions(), 0.4),  # Hertz: no adhesion, the pair loop's scalar path
    # most bonds past peeling: blocks take the vectorised Mindlin-Deresiewicz step
    (0.02, False, ContactOptions(), 0.9),
    (1e-5, True, ContactOptions(continuous_sliding_limit=True), 0.9),
    (1.0, True, ContactOptions(slide_during_peeling=True, normal_damping_stiffness="hertz"), 0.9),
])
def test_pair_loop_equals_one_apply_contact_per_contact_bit_for_bit(gamma, polydisperse, options, peeled_fraction):
    # 1000 contacts: several blocks, every pass and both of its paths; the loop must give the
    # same bits as the unsplit contact law (summation and operation order are the same).
    state, params, flags, consts = _dimers(1000, gamma, polydisperse, options, seed=11,
                                           peeled_fraction=peeled_fraction)
    x, v, w, r, m, active, pi, pj, hf, hi = state
    hf_ref, hi_ref = hf.copy(), hi.copy()
    dt = 1e-9
    expected = _one_call_per_contact(x, v, w, r, m, active, pi, pj, hf_ref, hi_ref, dt, params, flags, consts)
    terms = np.full((pi.size, 9), np.nan)
    stepper.pair_forces(x, v, w, r, m, active, pi, pj, hf, hi, terms, dt, params, flags, consts)
    assert np.array_equal(terms, expected)
    assert np.array_equal(hf, hf_ref) and np.array_equal(hi, hi_ref)
    # the sample really covers the states: contacts in and out, peeling and post-peeling
    in_contact = np.any(expected != 0.0, axis=1)
    assert 300 < in_contact.sum() < 1000
    peeled = hi[in_contact, PEELED].sum()
    assert peeled == in_contact.sum() if gamma == 0.0 else 0 < peeled < in_contact.sum()
