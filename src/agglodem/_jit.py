"""The one place numba options live (STYLE: `_jit.py`).

`JIT` is for serial kernels and laws, `PJIT` for kernels with `prange`.
fastmath stays off: the NaN check must fire and float64 results must be
reproducible bit for bit.

error_model "numpy": a float division by zero gives inf or NaN as IEEE 754 says
(caught by the kernels' finiteness checks) instead of raising. Python's model
puts a test and an exception exit on every division, which stops LLVM from
vectorising the contact loops; results are the same bits either way.

Importing this module (every kernel module does, before decorating) keys numba's
cache of the package's kernels to the modules they import (`_kernel_cache`).
"""

from pathlib import Path

from ._kernel_cache import key_cache_to_imports

key_cache_to_imports(Path(__file__).parent)

JIT = dict(cache=True, nogil=True, error_model="numpy")
PJIT = dict(cache=True, nogil=True, parallel=True, error_model="numpy")
#: For a serial kernel that calls a prange kernel, directly or not: compiled in each process,
#: not cached. A serial caller compiled in one process against a prange callee that numba
#: loaded from a cache another process wrote segfaults when both are next loaded from the
#: cache (numba issue #8578; it happened after an edit of the stepper). Compiling the three such
#: callers (step loop, rebuild, candidate search) costs ~6 s a process.
#: parallel=True on them avoids the crash too, but numba's parfor pass then corrupted the heap
#: in the step loop. tests/test_kernel_cache.py checks the rule on every kernel.
JIT_UNCACHED = dict(nogil=True, error_model="numpy")
#: Small laws called once per contact per step: inlined at numba IR level, which
#: removes the call and the reference counting of array arguments in the hot loop.
INLINE = dict(JIT, inline="always")
