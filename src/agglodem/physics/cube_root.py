"""The cube root used by the contact laws, compiled into the force loop.

`cube_root` is glibc's double-precision `cbrt` (sysdeps/ieee754/dbl-64/s_cbrt.c,
unchanged since 1997: a degree-6 polynomial for the mantissa, one Halley step, the
exponent split by 3) written out so that numba inlines it. `np.cbrt` in numba calls
the C library and costs ~14 ns a call in throughput, ~27 ns in latency; this costs
~6 ns and lets the CPU overlap it with the rest of a contact. It returns the same
bits as glibc's `cbrt` for every float (tests compare them on millions of inputs
where the C library is glibc, and against 50-digit references everywhere). Where
the C library is not glibc, agglodem's results therefore do not depend on that
library's cube root.

It has no branch and no call: every case (subnormals scaled to normal as glibc's
`frexp` does; zero, infinities and NaN returned as x + x, as glibc does) is a
select, so that LLVM can vectorise loops that call it (~2 ns a value with AVX2).
"""

import numpy as np
from numba import njit

from .._jit import INLINE

_CBRT2 = 1.2599210498948731648  # 2^(1/3)
_SQR_CBRT2 = 1.5874010519681994748  # 2^(2/3)
_SMALLEST_NORMAL = 2.2250738585072014e-308
_TWO_54 = 18014398509481984.0  # 2^54: scales a subnormal to a normal float exactly
_MANTISSA_BITS = 0x000FFFFFFFFFFFFF
_HALF_EXPONENT = 0x3FE0000000000000


@njit(**INLINE)
def cube_root(x):
    """x^(1/3) for any float x (negative x gives -|x|^(1/3)), as glibc's cbrt."""
    ax = abs(x)
    subnormal = ax < _SMALLEST_NORMAL
    bits = np.float64(ax * _TWO_54 if subnormal else ax).view(np.int64)
    e = (bits >> 52) - (1022 + 54 if subnormal else 1022)  # frexp: ax = xm 2^e with xm in [0.5, 1)
    xm = np.int64((bits & _MANTISSA_BITS) | _HALF_EXPONENT).view(np.float64)
    u = (0.354895765043919860
         + ((1.50819193781584896
             + ((-2.11499494167371287
                 + ((2.44693122563534430
                     + ((-1.83469277483613086
                         + (0.784932344976639262 - 0.145263899385486377 * xm) * xm) * xm)) * xm)) * xm)) * xm))
    t2 = u * u * u
    q = e // 3 if e >= 0 else -((-e) // 3)  # C's e / 3 and e % 3 truncate towards zero
    r = e - 3 * q  # -2..2; the factor is 2^(r/3), chosen by selects rather than a table lookup
    factor = 1.0 if r == 0 else (_CBRT2 if r == 1 else (_SQR_CBRT2 if r == 2 else (
        1.0 / _CBRT2 if r == -1 else 1.0 / _SQR_CBRT2)))
    ym = u * (t2 + 2.0 * xm) / (2.0 * t2 + xm) * factor
    ym = -ym if x < 0.0 else ym
    y = ym * np.int64((q + 1023) << 52).view(np.float64)  # ldexp(ym, q), exact: q is in range
    special = not (ax < np.inf) or ax == 0.0  # zero, infinity, NaN: glibc returns x + x
    return x + x if special else y
