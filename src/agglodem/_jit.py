"""The one place numba options live (STYLE: `_jit.py`).

`JIT` is for serial kernels and laws, `PJIT` for kernels with `prange`.
fastmath stays off: the NaN check must fire and float64 results must be
reproducible bit for bit.
"""

JIT = dict(cache=True, nogil=True)
PJIT = dict(cache=True, nogil=True, parallel=True)
