"""Cases: the JKR normal law (docs/model.md#normal-contact, #verification): key points, inversion,
energy per bond cycle."""

from __future__ import annotations

import numpy as np

from ...physics.contact.normal import (
    CRITICAL_OVERLAP_UNIT,
    MAX_TENSION_OVERLAP_RATIO,
    TEAR_OFF_T,
    jkr_force_from_root,
    jkr_normal_force,
    jkr_overlap,
    jkr_root,
)
from ..references import _bond_cycle_energy, _jkr_exact, _jkr_root_exact, _mp
from ..results import check, check_true
from ..shared import _pair_constants


#: The key-point table of docs/model.md#normal-contact: name, a/a0 (exact), printed alpha/alpha_F, printed P/P_c.
JKR_TABLE = (
    ("tear-off", 6.0 ** (-2.0 / 3.0), -1.0, -5.0 / 9.0),
    ("maximum tension", 2.0 ** (-2.0 / 3.0), -0.480750, -1.0),
    ("bond forms", (2.0 / 3.0) ** (2.0 / 3.0), 0.0, -8.0 / 9.0),
    ("zero load", 1.0, 1.211414, 0.0),
    ("sample a=0.5a0", 0.5, -0.804637, -0.914214),
    ("sample a=1.5a0", 1.5, 5.209697, 6.151531),
    ("sample a=2a0", 2.0, 11.110569, 20.686292),
)


def case_jkr_key_points(quick=False):
    """The key-point table (docs/model.md#normal-contact), forward (a -> alpha, P) with the engine's laws
    in SI, to 1e-12."""
    r_red, _, e_star, _, p_c, a0, alpha_f = _pair_constants()
    out = []
    worst_table, worst_name = 0.0, ""
    for name, a_ratio, alpha_printed, p_printed in JKR_TABLE:
        a = a_ratio * a0
        alpha = jkr_overlap(a, a0, r_red) / alpha_f
        p = jkr_normal_force(a, a0, r_red, e_star) / p_c
        alpha_exact, p_exact = (float(v) for v in _jkr_exact(a_ratio))
        for what, exact, got in (("alpha/alpha_F", alpha_exact, alpha), ("P/P_c", p_exact, p)):
            kind = "rel" if abs(exact) > 1e-9 else "abs"  # alpha = 0 and P = 0 rows: absolute
            out.append(check(f"{name}: {what}", exact, got, 1e-12, kind, "engine law in SI vs mpmath closed form"))
        for printed, exact in ((alpha_printed, alpha_exact), (p_printed, p_exact)):
            if abs(printed - exact) > worst_table:
                worst_table, worst_name = abs(printed - exact), name
    out.append(check("quoted table, printed to 6 decimals (largest deviation)", 0.0, worst_table, 5e-7, "abs",
                     f"worst row: {worst_name or 'none'}"))
    # the engine's constants for the special points
    out.append(check("maximum tension alpha/alpha_F constant", float(_jkr_exact(2 ** (-2 / 3))[0]),
                     MAX_TENSION_OVERLAP_RATIO, 1e-12, "rel", "normal.MAX_TENSION_OVERLAP_RATIO"))
    out.append(check("tear-off root t = 6^(-1/3)", 6.0 ** (-1.0 / 3.0), TEAR_OFF_T, 1e-15, "rel"))
    return out


def _inversion_samples(quick):
    n = 40 if quick else 150
    near = -1.0 + np.logspace(-8, -1, 15 if quick else 36)
    return np.unique(np.concatenate([
        near, np.linspace(-1.0 + 1e-8, 0.0, n), np.linspace(0.0, 20.0, n), np.logspace(1.3, 7, n // 2),
        [MAX_TENSION_OVERLAP_RATIO, 1.2114137288, 0.0]]))


def case_jkr_inversion(quick=False):
    """alpha -> P (docs/model.md#normal-contact) against a 50-digit root of t^4 - 2t/3 - A = 0.

    docs/model.md#normal-contact: |dP| <= 1e-11 P_c for alpha >= -(1-1e-8) alpha_F. Read as |dP| <= 1e-11
    max(|P|, P_c): absolute wherever |P| <= P_c (the whole stretched range), relative in
    deep compression, where float64 cannot hold P to 1e-11 P_c (P reaches 1e10 P_c here).
    Away from tear-off (alpha >= -0.9 alpha_F) the same measure to 1e-12.
    """
    from ...physics.contact import normal

    warm = getattr(normal, "jkr_root_warm", None)  # the warm-started root the force loop uses
    ratios = _inversion_samples(quick)
    worst = {"closed": [0.0, 0.0, 0.0, 0.0], "warm": [0.0, 0.0, 0.0, 0.0]}
    previous = None
    for r in ratios:
        big_a = float(r) * CRITICAL_OVERLAP_UNIT
        t_ref = _jkr_root_exact(big_a)
        p_ref = float(4 * (t_ref**6 - t_ref**3))
        scale = max(abs(p_ref), 1.0)
        tries = [("closed", jkr_root(big_a))]
        if warm is not None:
            guesses = [float(t_ref) * (1 + 1e-3), (2.0 / 3.0) ** (1.0 / 3.0)]
            if previous is not None:
                guesses.append(previous)
            tries += [("warm", warm(big_a, g)) for g in guesses]
        for key, t in tries:
            err = abs(jkr_force_from_root(t, 1.0) - p_ref) / scale
            w = worst[key]
            if err > w[0]:
                w[0], w[1] = err, r
            if r >= -0.9 and err > w[2]:
                w[2], w[3] = err, r
        previous = float(t_ref)
    out = []
    for key, label in (("closed", "jkr_root"), ("warm", "jkr_root_warm")):
        if key == "warm" and warm is None:
            continue
        w = worst[key]
        extra = "; 3 guesses per sample (near, far, bond-formation root)" if key == "warm" else ""
        out.append(check(f"{label}: |dP|/max(|P|, P_c), alpha >= -(1-1e-8) alpha_F", 0.0, w[0], 1e-11, "abs",
                         f"{ratios.size} samples up to {ratios.max():.0e} alpha_F; worst at alpha/alpha_F = "
                         f"{w[1]:.10g}{extra}"))
        out.append(check(f"{label}: |dP|/max(|P|, P_c), alpha >= -0.9 alpha_F", 0.0, w[2], 1e-12, "abs",
                         f"worst at alpha/alpha_F = {w[3]:.6g}"))
    # at tear-off the root is the double root t = 6^(-1/3): P = -5/9 P_c, sqrt(eps)-conditioned
    at = jkr_force_from_root(jkr_root(-CRITICAL_OVERLAP_UNIT), 1.0)
    out.append(check("alpha = -alpha_F: P/P_c", -5.0 / 9.0, at, 3e-8, "abs",
                     "sqrt(eps) conditioning (docs/model.md#normal-contact)"))
    beyond = [jkr_root(-(1.0 + e) * CRITICAL_OVERLAP_UNIT) for e in (1e-12, 1e-6, 0.5)]
    out.append(check_true("beyond tear-off the root stays on the branch t >= 6^(-1/3)",
                          all(t >= TEAR_OFF_T for t in beyond), "t/t_F - 1 = "
                          + ", ".join(f"{t / TEAR_OFF_T - 1:.1e}" for t in beyond)))
    return out


def case_bond_cycle_energy(quick=False):
    """W = integral of -P dalpha over -alpha_F..0 = 0.935503 P_c alpha_F (docs/model.md#verification)."""
    from scipy.integrate import quad

    w = _bond_cycle_energy()  # closed forms, no engine code
    mp = _mp()
    xt, xf = 6 ** (-mp.mpf(2) / 3), (mp.mpf(2) / 3) ** (mp.mpf(2) / 3)
    unit = mp.mpf(48) ** (-mp.mpf(1) / 3)
    w_mp = mp.quad(lambda s: -4 * (s**3 - s**1.5) * (2 * s - 1 / (3 * mp.sqrt(s))) / unit, [xt, xf])

    # the engine's inversion, integrated over alpha (the force it would apply)
    def engine_p(r):
        return jkr_force_from_root(jkr_root(r * CRITICAL_OVERLAP_UNIT), 1.0)

    w_engine = -quad(engine_p, -1.0, 0.0, points=[MAX_TENSION_OVERLAP_RATIO], epsabs=1e-13, epsrel=1e-12,
                     limit=200)[0]
    return [
        check("W/(P_c alpha_F), scipy quad of the closed forms", 0.935503, w, 5e-7, "abs",
              f"mpmath: {mp.nstr(w_mp, 12)}; quoted with 6 decimals"),
        check("W/(P_c alpha_F), quad vs mpmath", float(w_mp), w, 1e-12, "rel"),
        check("W/(P_c alpha_F) from the engine's P(alpha)", float(w_mp), w_engine, 1e-9, "rel",
              "quad over alpha of jkr_root + jkr_force_from_root (quadrature limited)"),
    ]
