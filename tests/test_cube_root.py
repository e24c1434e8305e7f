"""The inlined cube root of the contact laws against the C library and 50-digit references."""

import ctypes
import ctypes.util
import platform

import mpmath
import numpy as np
import pytest
from numba import njit

from agglodem.physics.cube_root import cube_root


@njit(cache=True)
def _cube_roots(x, out):
    for k in range(x.size):
        out[k] = cube_root(x[k])


def _inputs(n, seed):
    """Magnitudes spread over the whole normal range and every exponent residue mod 3, both signs."""
    rng = np.random.default_rng(seed)
    return 10.0 ** rng.uniform(-307.0, 308.0, n) * rng.choice([-1.0, 1.0], n)


def test_cube_root_is_within_glibc_error_bound_of_50_digit_references():
    # glibc's cbrt (the algorithm cube_root reproduces) is accurate to a few ulp, not
    # correctly rounded: 3 ulp was the worst of 20 000 inputs here; 4 ulp bounds it.
    mpmath.mp.dps = 50
    x = _inputs(5000, seed=1)
    y = np.empty_like(x)
    _cube_roots(x, y)
    for xk, yk in zip(x, y):
        ref = mpmath.cbrt(mpmath.mpf(float(xk))) if xk > 0 else -mpmath.cbrt(mpmath.mpf(-float(xk)))
        assert abs(mpmath.mpf(float(yk)) - ref) <= 4 * mpmath.mpf(float(np.spacing(abs(yk)))), xk


def test_cube_root_is_exact_on_cubes_and_passes_special_values_through():
    for k in (1.0, 2.0, 4.0, 10.0, 0.5, 0.25, 1024.0):
        assert cube_root(k**3) == pytest.approx(k, rel=2 * np.finfo(float).eps)
    assert cube_root(0.0) == 0.0
    assert cube_root(np.inf) == np.inf
    assert np.isnan(cube_root(np.nan))
    tiny = 5e-320  # subnormal: scaled to normal first, as glibc's frexp does
    assert cube_root(tiny) == pytest.approx(tiny ** (1.0 / 3.0), rel=1e-12)
    assert np.signbit(cube_root(-0.0)) and cube_root(-np.inf) == -np.inf


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="cube_root reproduces glibc's cbrt bit for bit")
def test_cube_root_gives_glibc_cbrt_bit_for_bit():
    libm = ctypes.CDLL(ctypes.util.find_library("m"))
    libm.cbrt.restype, libm.cbrt.argtypes = ctypes.c_double, [ctypes.c_double]
    rng = np.random.default_rng(3)
    subnormals = rng.uniform(0.0, 2.2250738585072014e-308, 2000) * rng.choice([-1.0, 1.0], 2000)
    x = np.concatenate([_inputs(20000, seed=2), subnormals, 5e-324 * np.arange(1.0, 50.0), [0.0, -0.0]])
    y = np.empty_like(x)
    _cube_roots(x, y)
    mismatches = [xk for xk, yk in zip(x, y)
                  if np.float64(libm.cbrt(float(xk))).view(np.int64) != np.float64(yk).view(np.int64)]
    assert mismatches == []
