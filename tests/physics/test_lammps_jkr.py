"""The `lammps-jkr` laws (docs/lammps-jkr.md) against LAMMPS 29Sep2021.

Lines cited as pair_granular.cpp:N / fix_wall_gran.cpp:N are src/GRANULAR/ of Debian's lammps
20220106.git7586adbb6a ("29 Sep 2021 - Update 2"). The `lammps_*` functions below transcribe
them in plain Python, with LAMMPS's own conventions (its n points from j to i).
"""

import math
import shutil

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from agglodem.physics.contact.lammps_jkr import (
    hertz_critical_normal_force,
    jkr_critical_normal_force,
    jkr_in_contact,
    linear_mindlin_step,
    pair_effective_modulus,
    pair_tangential_stiffness_factor,
    tsuji_damping_coefficient,
    tsuji_damping_prefactor,
    tsuji_normal_damping_force,
    tsuji_stiffness,
    wall_effective_modulus_2021,
    wall_tangential_stiffness_factor_2021,
)
from agglodem.physics.contact.normal import (
    MAX_TENSION_OVERLAP_RATIO,
    critical_overlap,
    jkr_contact_radius,
    jkr_normal_force,
    pull_off_force,
    zero_load_radius,
)
from agglodem.physics.materials import damping_coefficient, effective_modulus, effective_shear_modulus

from . import lammps_two_body as two_body

E, NU = 1.0e8, 0.29
RNG_SEED = 20211029
CASES = 2000


@pytest.fixture
def rng():
    return np.random.default_rng(RNG_SEED)


# -- transcriptions of the LAMMPS lines --------------------------------------------------------


def lammps_tsuji(cor):
    """pair_granular.cpp:986-991."""
    return (1.2728 - 4.2783 * cor + 11.087 * cor**2 - 22.348 * cor**3
            + 27.467 * cor**4 - 18.022 * cor**5 + 4.8218 * cor**6)


def lammps_mix_e(e, nu):
    """pair_granular.cpp:1780-1784 with i = j."""
    return 1 / ((1 - nu * nu) / e + (1 - nu * nu) / e)


def lammps_mix_g(e, nu):
    """pair_granular.cpp:1790-1794 with i = j."""
    return 1 / ((2 * (2 - nu) * (1 + nu) / e) + (2 * (2 - nu) * (1 + nu) / e))


def lammps_jkr(delta, reff, coh, coeff0):
    """(a, Fne, knfac) of pair_granular.cpp:264-347; coeff0 = normal_coeffs[0] = (4/3) E*."""
    pi27sq, threeroot3 = 266.47931882941264802866, 5.19615242270663202362
    sixroot6, invroot6 = 14.69693845669906728801, 0.40824829046386307274
    e = coeff0 * 0.75
    d_r = delta * reff
    r2 = reff * reff
    d_r2 = d_r * d_r
    t0 = coh * coh * r2 * r2 * e
    t1 = pi27sq * t0
    t2 = 8 * d_r * d_r2 * e * e * e
    t3 = 4 * d_r2 * e
    sqrt1 = max(0, t0 * (t1 + 2 * t2))
    t4 = np.cbrt(t1 + t2 + threeroot3 * math.pi * math.sqrt(sqrt1))
    t5 = t3 / t4 + t4 / e
    sqrt2 = max(0, 2 * d_r + t5)
    t6 = math.sqrt(sqrt2)
    sqrt3 = max(0, 4 * d_r - t5 + sixroot6 * coh * math.pi * r2 / (e * t6))
    a = invroot6 * (t6 + math.sqrt(sqrt3))
    a2 = a * a
    knfac = coeff0 * a
    fne = knfac * a2 / reff - 2 * math.pi * a2 * math.sqrt(4 * coh * e / (math.pi * a))
    return a, fne, knfac


def lammps_pulloff(reff, coh, coeff0):
    """delta_pulloff, pair_granular.cpp:268-272 (negative: the overlap at which a bond breaks)."""
    e = coeff0 * 0.75
    a = np.cbrt(9.0 * math.pi * coh * reff * reff / (4 * e))
    return a * a / reff - 2 * math.sqrt(math.pi * coh * a / e)


def lammps_touch(rsq, radsum, delta_pulloff, touched):
    """pair_granular.cpp:266-276."""
    if touched:
        dist_pulloff = radsum - delta_pulloff
        return rsq < dist_pulloff * dist_pulloff
    return rsq < radsum * radsum


def lammps_mindlin(history, n_l, vtr, k_tangential_factor, a, damp_tangential, fscrit, dt):
    """history, fs, capped of pair_granular.cpp:430-533 (tangential mindlin, historyupdate = 1)."""
    history = list(history)
    k_tangential = k_tangential_factor * a
    rsht = history[0] * n_l[0] + history[1] * n_l[1] + history[2] * n_l[2]
    frameupdate = abs(rsht) * k_tangential > 1e-10 * fscrit
    if frameupdate:
        shrmag = math.sqrt(history[0] ** 2 + history[1] ** 2 + history[2] ** 2)
        for k in range(3):
            history[k] -= rsht * n_l[k]
        prjmag = math.sqrt(history[0] ** 2 + history[1] ** 2 + history[2] ** 2)
        scalefac = shrmag / prjmag if prjmag > 0 else 0
        history = [h * scalefac for h in history]
    history = [history[k] + vtr[k] * dt for k in range(3)]
    fs = [-k_tangential * history[k] - damp_tangential * vtr[k] for k in range(3)]
    fsmag = math.sqrt(fs[0] ** 2 + fs[1] ** 2 + fs[2] ** 2)
    capped = fsmag > fscrit
    if capped:
        shrmag = math.sqrt(history[0] ** 2 + history[1] ** 2 + history[2] ** 2)
        if shrmag != 0.0:
            history = [-1.0 / k_tangential * (fscrit * fs[k] / fsmag + damp_tangential * vtr[k]) for k in range(3)]
            fs = [f * fscrit / fsmag for f in fs]
        else:
            fs = [0.0, 0.0, 0.0]
    return history, fs, capped


def lammps_vtr(v_i, v_j, w_i, w_j, rad_i, rad_j, x_i, x_j):
    """vtr of pair_granular.cpp:285-306 and 386-402."""
    d = x_i - x_j
    n = d / math.sqrt(d @ d)
    vr = v_i - v_j
    vn = (vr @ n) * n
    vt = vr - vn
    wr = rad_i * w_i + rad_j * w_j
    return np.array([vt[0] - (n[2] * wr[1] - n[1] * wr[2]),
                     vt[1] - (n[0] * wr[2] - n[2] * wr[0]),
                     vt[2] - (n[1] * wr[0] - n[0] * wr[1])])


def _unit(rng, count):
    v = rng.normal(size=(count, 3))
    return v / np.linalg.norm(v, axis=1)[:, None]


def _jkr_states(rng):
    """Random JKR contacts: (gamma, R*, overlap) from the break point to 1 % of R*."""
    for _ in range(CASES):
        gamma = 10.0 ** rng.uniform(-7, 0)
        r_star = rng.uniform(0.5e-6, 5e-6)
        e_star = lammps_mix_e(E, NU)
        p_c = pull_off_force(gamma, r_star)
        alpha_f = critical_overlap(p_c, r_star, e_star)
        lo = MAX_TENSION_OVERLAP_RATIO * alpha_f
        overlap = lo + (0.01 * r_star - lo) * rng.uniform() ** 4  # dense near the break point
        yield gamma, r_star, e_star, p_c, overlap


# -- (a) each kernel is the LAMMPS line it replaces ------------------------------------------------


def test_tsuji_coefficient_is_the_lammps_polynomial(rng):
    for e in rng.uniform(0.0, 1.0, CASES):
        # alpha(e) >= 0.0106 and the terms are <= 27: the two orders of summation agree to 1e-13 absolute
        assert tsuji_damping_coefficient(e) == pytest.approx(lammps_tsuji(e), rel=1e-12, abs=1e-13)


def test_lammps_moduli_are_the_table_1_mixing():
    # pair_granular.cpp:1008-1011 stores (4/3) E*, :267 takes 3/4 of it back for JKR
    assert pair_effective_modulus(E, NU) == pytest.approx(lammps_mix_e(E, NU), rel=1e-15)
    assert pair_effective_modulus(E, NU) == pytest.approx(effective_modulus(E, NU, E, NU), rel=1e-15)
    # mindlin NULL: 8 mix_stiffnessG (pair_granular.cpp:1021-1023) is 8 G*
    assert pair_tangential_stiffness_factor(E, NU) == pytest.approx(8 * lammps_mix_g(E, NU), rel=1e-15)
    assert pair_tangential_stiffness_factor(E, NU) == pytest.approx(8 * effective_shear_modulus(E, NU, E, NU),
                                                                    rel=1e-15)


def test_lammps_jkr_radius_and_force_are_the_exact_jkr_relations(rng):
    for gamma, r_star, e_star, p_c, overlap in _jkr_states(rng):
        a_l, fne_l, knfac_l = lammps_jkr(overlap, r_star, gamma, 4.0 / 3.0 * e_star)
        a0 = zero_load_radius(p_c, r_star, e_star)
        a = jkr_contact_radius(overlap, a0, r_star)
        # the two closed forms of the same root; LAMMPS's loses digits at gamma = 1e-7 (9e-14 seen)
        assert a == pytest.approx(a_l, rel=1e-12)
        p = jkr_normal_force(a, a0, r_star, e_star)
        # P is a difference of two terms: compared on the scale of max(|P|, P_c)
        assert abs(p - fne_l) <= 1e-11 * max(abs(p), p_c)
        assert tsuji_stiffness(e_star, a) == pytest.approx(knfac_l, rel=1e-12)


def test_lammps_breaks_a_bond_at_maximum_tension(rng):
    for gamma, r_star, e_star, p_c, overlap in _jkr_states(rng):
        delta_pulloff = lammps_pulloff(r_star, gamma, 4.0 / 3.0 * e_star)
        break_overlap = MAX_TENSION_OVERLAP_RATIO * critical_overlap(p_c, r_star, e_star)
        assert break_overlap == pytest.approx(delta_pulloff, rel=1e-12)
        # the force there is -P_c
        a_l, fne_l, _ = lammps_jkr(delta_pulloff, r_star, gamma, 4.0 / 3.0 * e_star)
        assert fne_l == pytest.approx(-p_c, rel=1e-9)  # sqrt(eps)-conditioned: dP/dalpha = 0 there
        radsum = 4.0 * r_star  # two equal spheres of radius 2R*
        for trial in (overlap, -overlap, 0.5 * delta_pulloff, 1.5 * delta_pulloff):
            r = radsum - trial
            for bonded in (False, True):
                assert jkr_in_contact(trial, bonded, break_overlap) == lammps_touch(r * r, radsum, delta_pulloff,
                                                                                   bonded)


def test_tsuji_damping_force_is_lammps_fdamp(rng):
    for gamma, r_star, e_star, p_c, overlap in _jkr_states(rng):
        alpha = lammps_tsuji(rng.uniform(0.05, 1.0))
        m_star = rng.uniform(1e-15, 1e-12)
        x_i, x_j = np.zeros(3), rng.normal(size=3) * 1e-6
        v_i, v_j = rng.normal(size=3), rng.normal(size=3)
        a_l, _, knfac = lammps_jkr(overlap, r_star, gamma, 4.0 / 3.0 * e_star)
        n_l = (x_i - x_j) / np.linalg.norm(x_i - x_j)  # LAMMPS: from j to i
        vnnr = (v_i - v_j) @ n_l
        prefactor = alpha * math.sqrt(m_star * knfac)  # pair_granular.cpp:370-373
        fdamp = -prefactor * vnnr  # :374, along n_l (repulsive when positive)
        n = -n_l  # ours: from i to j; F_i = -(P + F_d) n, so F_d = fdamp
        rate = (v_i - v_j) @ n
        k = tsuji_stiffness(e_star, a_l)
        assert tsuji_damping_prefactor(alpha, m_star, k) == pytest.approx(prefactor, rel=1e-12)
        assert tsuji_normal_damping_force(alpha, m_star, k, rate) == pytest.approx(fdamp, rel=1e-12)


def test_critical_normal_forces_are_lammps_fncrit(rng):
    for p, fd, p_c in rng.normal(size=(CASES, 3)) * 1e-6:
        p_c = abs(p_c)
        assert jkr_critical_normal_force(p, p_c) == abs(p + 2 * p_c)  # pair_granular.cpp:413-414
        assert hertz_critical_normal_force(p, fd) == abs(p + fd)  # fix_wall_gran.cpp:1256: |Fntot|


def test_lammps_contact_velocity_uses_the_radii_as_arms(rng):
    for _ in range(CASES):
        x_i, x_j = rng.normal(size=3) * 1e-6, rng.normal(size=3) * 1e-6
        v_i, v_j, w_i, w_j = rng.normal(size=(4, 3)) * [[1], [1], [1e5], [1e5]]
        rad_i, rad_j = rng.uniform(1e-6, 5e-6, 2)
        n = (x_j - x_i) / np.linalg.norm(x_j - x_i)
        vr = v_i - v_j
        ours = vr - (vr @ n) * n + np.cross(rad_i * w_i + rad_j * w_j, n)
        np.testing.assert_allclose(ours, lammps_vtr(v_i, v_j, w_i, w_j, rad_i, rad_j, x_i, x_j),
                                   rtol=0, atol=1e-12 * (np.abs(vr).max() + 1e-6 * np.abs(w_i).max()))


def _mindlin_states(rng):
    """Random tangential states: stick, slip, tiny limits, zero history, history already in plane."""
    normals = _unit(rng, CASES)
    g_star = effective_shear_modulus(E, NU, E, NU)
    for k in range(CASES):
        n_l = normals[k]
        a = 10.0 ** rng.uniform(-8, -6.5)
        k_t = 8 * g_star * a
        dt = 1e-9
        vtr = rng.normal(size=3) * 10.0 ** rng.uniform(-3, 0)
        vtr -= (vtr @ n_l) * n_l
        history = rng.normal(size=3) * 10.0 ** rng.uniform(-12, -8)
        kind = k % 5
        if kind == 1:
            history[:] = 0.0
        elif kind == 2:
            history -= (history @ n_l) * n_l  # in the plane: no frame update
        damp_t = rng.uniform(0, 1) * 10.0 ** rng.uniform(-9, -7)
        elastic = k_t * np.linalg.norm(history) + 1e-30
        fscrit = elastic * 10.0 ** rng.uniform(-2, 1) if kind != 3 else 0.0
        yield n_l, a, g_star, k_t, dt, vtr, history, damp_t, fscrit


def test_linear_mindlin_step_is_the_lammps_tangential_block(rng):
    slid = stuck = 0
    for n_l, a, g_star, k_t, dt, vtr, history, damp_t, fscrit in _mindlin_states(rng):
        ref_h, ref_f, capped = lammps_mindlin(history, n_l, vtr, 8 * g_star, a, damp_t, fscrit, dt)
        mu = 0.3
        # ours: n from i to j (either sign projects alike), slip = vtr dt, F_ncrit = Fscrit / mu
        out = linear_mindlin_step(*history, *(-n_l), *(vtr * dt), a, g_star, damp_t, *vtr, mu, fscrit / mu)
        h, f, sliding = np.array(out[:3]), np.array(out[3:6]), out[6]
        assert sliding == capped
        # vectors compared on the scale of their largest part (the spring and damping terms)
        scale_h = max(np.linalg.norm(ref_h), np.linalg.norm(history), 1e-300)
        scale_f = max(np.linalg.norm(ref_f), k_t * scale_h, damp_t * np.linalg.norm(vtr), 1e-300)
        np.testing.assert_allclose(h, ref_h, rtol=0, atol=1e-12 * scale_h)
        np.testing.assert_allclose(f, ref_f, rtol=0, atol=1e-12 * scale_f)
        slid += sliding
        stuck += not sliding
    assert slid > CASES // 10 and stuck > CASES // 10  # both regimes were exercised


def test_wall_mixing_of_2021_and_the_inputs_that_undo_it():
    # fix_wall_gran.cpp:160: E* = E/(2(1 - nu)), not E/(2(1 - nu^2))
    assert wall_effective_modulus_2021(E, NU) == pytest.approx(E / (2 * (1 - NU)), rel=1e-15)
    assert wall_effective_modulus_2021(E, NU) / pair_effective_modulus(E, NU) == pytest.approx(1 + NU, rel=1e-15)
    # in.impact passes E_in = E/(1 + nu) = 7.751938e7, which restores the pair's E*
    assert wall_effective_modulus_2021(E / (1 + NU), NU) == pytest.approx(pair_effective_modulus(E, NU), rel=1e-15)
    assert wall_effective_modulus_2021(7.751938e7, NU) == pytest.approx(pair_effective_modulus(E, NU), rel=1e-7)
    # fix_wall_gran.cpp:248: mindlin NULL gives E (2 - nu)(1 + nu)/4 per metre of a, not 8 G*
    null_kt = wall_tangential_stiffness_factor_2021(E / (1 + NU), NU)
    assert null_kt / pair_tangential_stiffness_factor(E, NU) == pytest.approx(
        ((2 - NU) * (1 + NU)) ** 2 / 8 / (1 + NU), rel=1e-14)
    # so in.impact passes 8 G* = 9.066594e7 explicitly
    assert pair_tangential_stiffness_factor(E, NU) == pytest.approx(9.066594e7, rel=1e-7)


# -- (b) physics ---------------------------------------------------------------------------------


def hertz_tsuji_restitution(alpha, mass_factor=1.0):
    """Rebound e of a 1-D Hertz impact with the dashpot alpha sqrt(mass_factor m* k_H) alpha^(1/4) dalpha/dt.

    k_H = (4/3) E* sqrt(R*), so sqrt(m* k_H) alpha^(1/4) = sqrt(m* tsuji_stiffness(E*, a)). In units
    m* = k_H = v0 = 1 the rebound e does not depend on m*, E*, R* or the speed. Ends at alpha = 0
    (no limit_damping: the net force may pull for a moment before that).
    """
    c = alpha * math.sqrt(mass_factor)

    def rhs(_, y):
        d = max(y[0], 0.0)
        return [y[1], -(d**1.5 + c * d**0.25 * y[1])]

    def separated(_, y):
        return y[0]

    separated.terminal, separated.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 100.0), [0.0, 1.0], events=separated, method="DOP853", rtol=1e-12, atol=1e-14)
    return -sol.y_events[0][0][1]


@pytest.mark.parametrize("restitution", [0.1, 0.3, 0.5, 0.7, 0.8, 0.9, 0.95, 0.99])
def test_tsuji_fit_gives_its_restitution_with_the_sphere_mass(restitution):
    # Tsuji's alpha(e) holds for alpha sqrt(m k) with m = 2 m*, the mass of one of two equal
    # spheres; to |de| <= 1.5e-3 over 0.1 <= e <= 0.99 (measured 1.0e-3 at most; the polynomial's own fit)
    e = hertz_tsuji_restitution(tsuji_damping_coefficient(restitution), mass_factor=2.0)
    assert e == pytest.approx(restitution, abs=1.5e-3)


def test_lammps_tsuji_dashpot_with_the_reduced_mass_rebounds_higher():
    # LAMMPS uses m* (also at the wall, m* = m): e = 0.95 in gives 0.965 out, 0.90 gives 0.928
    assert hertz_tsuji_restitution(tsuji_damping_coefficient(0.95)) == pytest.approx(0.9652, abs=2e-4)
    assert hertz_tsuji_restitution(tsuji_damping_coefficient(0.90)) == pytest.approx(0.9284, abs=2e-4)
    # the inputs of in.impact for the coeff_restitution dashpot: e = 0.95 and 0.90 out
    assert hertz_tsuji_restitution(tsuji_damping_coefficient(0.929199)) == pytest.approx(0.95, abs=1e-5)
    assert hertz_tsuji_restitution(tsuji_damping_coefficient(0.862122)) == pytest.approx(0.90, abs=1e-5)


def test_in_impact_inputs_give_the_default_dashpot_in_the_hertz_limit():
    # alpha sqrt(m* (4/3) E* a) = 2 beta sqrt(m* 2 E* a)  <=>  alpha = 2 beta sqrt(3/2)
    for e_in, e in ((0.922900, 0.95), (0.850104, 0.90)):
        assert tsuji_damping_coefficient(e_in) == pytest.approx(2 * damping_coefficient(e) * math.sqrt(1.5),
                                                                rel=5e-6)


def test_linear_spring_is_8_g_star_a_below_the_limit_and_caps_at_mu_fncrit(rng):
    g_star = effective_shear_modulus(E, NU, E, NU)
    n = np.array([0.0, 0.0, 1.0])
    a, mu, fncrit = 1e-7, 0.3, 1e-6
    k_t = 8 * g_star * a
    for slip in rng.uniform(-1, 1, (CASES, 3)) * np.array([1, 1, 0]) * 1e-9:
        h = linear_mindlin_step(0, 0, 0, *n, *slip, a, g_star, 0.0, 0, 0, 0, mu, fncrit)
        f = np.array(h[3:6])
        if k_t * np.linalg.norm(slip) < mu * fncrit:
            np.testing.assert_allclose(f, -k_t * slip, rtol=1e-14, atol=0)
            assert not h[6]
        else:
            assert np.linalg.norm(f) == pytest.approx(mu * fncrit, rel=1e-14)
            assert h[6]
            # the history is cut back to the elastic part of the capped force, along the slip
            np.testing.assert_allclose(np.array(h[:3]), -f / k_t, rtol=1e-14, atol=0)
            np.testing.assert_allclose(f / np.linalg.norm(f), -slip / np.linalg.norm(slip), rtol=1e-12)


def test_damping_is_inside_the_coulomb_cap():
    g_star = effective_shear_modulus(E, NU, E, NU)
    a, mu, fncrit = 1e-7, 0.3, 1e-6
    k_t = 8 * g_star * a
    hx = -0.8 * mu * fncrit / k_t  # spring alone at 80 % of the limit, along +x
    c_t, vx = 1e-7, -0.5 * mu * fncrit / 1e-7  # damping alone at 50 %, also along +x
    out = linear_mindlin_step(hx, 0, 0, 0, 0, 1, 0, 0, 0, a, g_star, c_t, vx, 0, 0, mu, fncrit)
    assert out[6]
    assert out[3] == pytest.approx(mu * fncrit, rel=1e-14)
    assert out[0] * -k_t == pytest.approx(mu * fncrit + c_t * vx, rel=1e-12)  # spring = cap - damping


def test_history_keeps_its_magnitude_when_rotated_onto_the_new_plane(rng):
    g_star = effective_shear_modulus(E, NU, E, NU)
    for h, n in zip(rng.normal(size=(CASES, 3)) * 1e-9, _unit(rng, CASES)):
        # |F_t| <= 5e-8 N under the cap 3e-7 N; rotated where |h . n| k_t > 1e-10 x 3e-7 N (3e-18 m here)
        out = linear_mindlin_step(*h, *n, 0, 0, 0, 1e-7, g_star, 0.0, 0, 0, 0, 0.3, 1e-6)
        new = np.array(out[:3])
        assert np.linalg.norm(new) == pytest.approx(np.linalg.norm(h), rel=1e-14)
        # in the plane to rounding, which the rescaling by |h|/|projection| amplifies
        projection = np.linalg.norm(h - (h @ n) * n)
        assert abs(new @ n) <= 1e-14 * np.linalg.norm(h) ** 2 / projection


def test_zero_history_with_damping_over_the_cap_gives_no_force():
    # pair_granular.cpp:532: fs = 0 where the capped history would be 0 (LAMMPS's setup step)
    out = linear_mindlin_step(0, 0, 0, 0, 0, 1, 0, 0, 0, 1e-7, 1e7, 1.0, 1.0, 0, 0, 0.3, 1e-9)
    assert out[3:6] == (0.0, 0.0, 0.0) and out[6]


# -- (c) against LAMMPS runs -----------------------------------------------------------------------

#: The kernels compute LAMMPS's equations in other float forms (Ferrari's root against LAMMPS's
#: closed form, Horner, a select for the cap): over 800 steps the runs agree to 4e-14 of each
#: quantity's largest value. 1e-11 leaves 250x for compilers and libm; a modelling difference
#: (radii vs contact arms, damping outside the cap, 2E*a in the dashpot) is 1e-6 or more.
RUN_TOLERANCE = 1e-11
QUANTITIES = {"x": slice(1, 4), "v": slice(4, 7), "omega": slice(7, 10), "f": slice(10, 13), "torque": slice(13, 16)}


def _assert_runs_agree(ours, ref):
    for name, columns in QUANTITIES.items():
        scale = np.abs(ref[:, :, columns]).max()
        error = np.abs(ours[:, :, columns] - ref[:, :, columns]).max()
        assert error <= RUN_TOLERANCE * scale, f"{name}: {error / scale:.2e} of its largest value"


@pytest.fixture(scope="module")
def ours():
    return {case: two_body.simulate(case) for case in (1, 2)}


def test_two_body_cases_stick_slide_and_break_in_tension(ours):
    for case in (1, 2):
        _, states, sliding = ours[case]
        assert 0 < sliding.sum() < len(sliding)
    _, states, sliding = ours[1]
    touching = np.nonzero(np.abs(states[:, 0, 10:13]).sum(axis=1))[0]
    last = states[touching[-1]]
    # the last step in contact is stretched, and the spheres fly apart afterwards
    assert 2 * two_body.RADIUS - np.linalg.norm(last[1, 1:4] - last[0, 1:4]) < 0
    assert touching[-1] < len(states) - 100


def test_kernels_reproduce_the_recorded_lammps_runs(ours):
    for case, (steps, ref) in two_body.read_golden().items():
        _assert_runs_agree(ours[case][1][steps], ref)


@pytest.mark.skipif(shutil.which("lmp") is None, reason="LAMMPS (lmp) is not on PATH")
def test_kernels_reproduce_lammps_run_now(ours, tmp_path):
    for case in (1, 2):
        steps, ref = two_body.run_lammps(case, tmp_path)
        assert np.array_equal(steps, ours[case][0])
        _assert_runs_agree(ours[case][1], ref)
