"""numba's threads on a shared machine (docs/performance.md, "Threads on a shared machine").

numba runs its parallel loops on an OpenMP thread pool (libgomp, where no TBB is installed).
Between parallel regions, several per step, an idle libgomp thread spins for GOMP_SPINCOUNT
turns (300 000 by default) before it sleeps. Alone on its cores that costs nothing; beside
another busy process, the spinning threads take the cores the working ones need: on 2 cores,
a 2-thread run beside another fell 14-18x below one thread. With no spinning (0) an idle thread
sleeps at once: two 2-thread runs on 2 cores then each keep about one thread's speed (3.1-3.6e6
particle-steps/s beside 3.3-3.5e6 for one thread alone; 1.2-1.5e6 with 10 000 spins, 0.8-1.2e6
with libgomp's default), and one run alone keeps its 2-thread speed within this machine's noise.
The figures and the benchmark are in docs/performance.md ("Threads on a shared machine").
"""

from __future__ import annotations

import os
import warnings

#: Spins of an idle OpenMP thread before it sleeps (set unless the user has set it).
GOMP_SPINCOUNT = "0"


def configure_openmp() -> None:
    """Set GOMP_SPINCOUNT for numba's OpenMP pool unless it is set already. Takes effect only
    before the pool starts (numba's first parallel loop), so `import agglodem` does it first."""
    os.environ.setdefault("GOMP_SPINCOUNT", GOMP_SPINCOUNT)


def warn_if_oversubscribed(processes: int, threads_each: int, what: str) -> None:
    """Warn where `processes` x `threads_each` numba threads exceed the cores of this machine."""
    from .errors import SettingWarning

    cores = os.cpu_count() or 1
    if processes * threads_each > cores:
        warnings.warn(f"{what}: {processes} processes x {threads_each} threads = {processes * threads_each} threads "
                      f"on {cores} cores; threads that wait for a core slow every process down (one thread per "
                      f"process when several run at once; docs/performance.md)", SettingWarning, stacklevel=3)
