"""The one place numba options live (STYLE: `_jit.py`).

`JIT` is for serial kernels and laws, `PJIT` for kernels with `prange`.
fastmath stays off: the NaN check must fire and float64 results must be
reproducible bit for bit.

error_model "numpy": a float division by zero gives inf or NaN as IEEE 754 says
(caught by the kernels' finiteness checks) instead of raising. Python's model
puts a test and an exception exit on every division, which stops LLVM from
vectorising the contact loops; results are the same bits either way.
"""

JIT = dict(cache=True, nogil=True, error_model="numpy")
PJIT = dict(cache=True, nogil=True, parallel=True, error_model="numpy")
#: Small laws called once per contact per step: inlined at numba IR level, which
#: removes the call and the reference counting of array arguments in the hot loop.
INLINE = dict(JIT, inline="always")
