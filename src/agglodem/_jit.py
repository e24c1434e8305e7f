"""The one place numba options live (STYLE: `_jit.py`).

`JIT` is for serial kernels and laws, `PJIT` for kernels with `prange`.
fastmath stays off: the NaN check must fire and float64 results must be
reproducible bit for bit.
"""

JIT = dict(cache=True, nogil=True)
PJIT = dict(cache=True, nogil=True, parallel=True)
#: Small laws called once per contact per step: inlined at numba IR level, which
#: removes the call and the reference counting of array arguments in the hot loop.
INLINE = dict(JIT, inline="always")
