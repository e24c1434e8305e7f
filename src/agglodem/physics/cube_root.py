"""The cube root used by the contact laws, compiled into the force loop.

`cube_root` is glibc's double-precision `cbrt` (sysdeps/ieee754/dbl-64/s_cbrt.c,
unchanged since 1997: a degree-6 polynomial for the mantissa, one Halley step, the
exponent split by 3) written out so that numba inlines it. `np.cbrt` in numba calls
the C library and costs ~14 ns a call in throughput, ~27 ns in latency; this costs
~6 ns and lets the CPU overlap it with the rest of a contact. It returns the same
bits as glibc's `cbrt` for every normal float (tests compare them on millions of
inputs where the C library is glibc, and against 50-digit references everywhere);
zero, subnormals, infinities and NaN go to `np.cbrt`. Where the C library is not
glibc, agglodem's results therefore do not depend on that library's cube root.
"""

import numpy as np
from numba import njit

from .._jit import INLINE

_CBRT2 = 1.2599210498948731648  # 2^(1/3)
_SQR_CBRT2 = 1.5874010519681994748  # 2^(2/3)
#: 2^(r/3) for the remainder r = e mod 3 in -2..2 (C's truncating remainder)
_FACTOR = np.array([1.0 / _SQR_CBRT2, 1.0 / _CBRT2, 1.0, _CBRT2, _SQR_CBRT2])
_SMALLEST_NORMAL = 2.2250738585072014e-308
_MANTISSA_BITS = 0x000FFFFFFFFFFFFF
_HALF_EXPONENT = 0x3FE0000000000000


@njit(**INLINE)
def cube_root(x):
    """x^(1/3) for any float x (negative x gives -|x|^(1/3)), as glibc's cbrt."""
    ax = abs(x)
    if not (_SMALLEST_NORMAL <= ax < np.inf):
        return np.cbrt(x)
    bits = np.float64(ax).view(np.int64)
    e = (bits >> 52) - 1022  # frexp: ax = xm 2^e with xm in [0.5, 1)
    xm = np.int64((bits & _MANTISSA_BITS) | _HALF_EXPONENT).view(np.float64)
    u = (0.354895765043919860
         + ((1.50819193781584896
             + ((-2.11499494167371287
                 + ((2.44693122563534430
                     + ((-1.83469277483613086
                         + (0.784932344976639262 - 0.145263899385486377 * xm) * xm) * xm)) * xm)) * xm)) * xm))
    t2 = u * u * u
    q = e // 3 if e >= 0 else -((-e) // 3)  # C's e / 3 and e % 3 truncate towards zero
    ym = u * (t2 + 2.0 * xm) / (2.0 * t2 + xm) * _FACTOR[2 + e - 3 * q]
    if x < 0.0:
        ym = -ym
    return ym * np.int64((q + 1023) << 52).view(np.float64)  # ldexp(ym, q), exact: q is in range
