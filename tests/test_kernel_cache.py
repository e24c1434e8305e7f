"""The on-disk kernel cache follows edits of the modules a kernel imports (agglodem._kernel_cache)."""

import importlib
import subprocess
import sys
import textwrap
from pathlib import Path

from numba.core.caching import NullCache
from numba.core.registry import CPUDispatcher as Dispatcher

import agglodem
from agglodem._kernel_cache import _closure

_LAW = "from numba import njit\n\n\n@njit(cache=True)\ndef law(x):\n    return x + {increment}\n"
_KERNEL = textwrap.dedent("""\
    from numba import njit

    from .laws import law


    @njit(cache=True)
    def kernel(x):
        return 2.0 * law(x)
    """)
_RUN = textwrap.dedent("""\
    import sys
    from pathlib import Path
    sys.path.insert(0, sys.argv[1])
    if sys.argv[2] == "keyed":
        from agglodem._kernel_cache import key_cache_to_imports
        key_cache_to_imports(Path(sys.argv[1]) / "toypkg")
    from toypkg.kernel import kernel
    print(kernel(1.0), sum(kernel.stats.cache_hits.values()))
    """)


def _write_toy_package(root: Path, modules: dict[str, str]) -> Path:
    """root/toypkg with an empty __init__.py and `modules` ({file name: source})."""
    pkg = root / "toypkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    for name, source in modules.items():
        (pkg / name).write_text(source)
    return pkg


def _toy_package(root: Path) -> Path:
    return _write_toy_package(root, {"kernel.py": _KERNEL, "laws.py": _LAW.format(increment=1.0)})


def _run(root: Path, mode: str) -> tuple[float, int]:
    """(kernel(1.0), cache hits) from a fresh process."""
    value, hits = subprocess.run([sys.executable, "-c", _RUN, str(root), mode], capture_output=True, text=True,
                                 check=True).stdout.split()
    return float(value), int(hits)


def test_editing_a_called_module_recompiles_the_caller(tmp_path):
    """2 law(1) with law(x) = x + 1, then x + 2 after an edit of laws.py alone: 4, then 6."""
    root = tmp_path / "keyed"
    root.mkdir()
    pkg = _toy_package(root)
    assert _run(root, "keyed")[0] == 4.0
    assert _run(root, "keyed") == (4.0, 1)  # unchanged sources: served from the cache
    (pkg / "laws.py").write_text(_LAW.format(increment=2.0))
    assert _run(root, "keyed")[0] == 6.0


def test_numba_alone_serves_the_stale_caller(tmp_path):
    """The premise of _kernel_cache: without it the caller keeps the old law (4, not 6).

    If this starts failing, numba tracks callees itself and _kernel_cache can go.
    """
    root = tmp_path / "plain"
    root.mkdir()
    pkg = _toy_package(root)
    assert _run(root, "plain")[0] == 4.0
    (pkg / "laws.py").write_text(_LAW.format(increment=2.0))
    assert _run(root, "plain")[0] == 4.0


def test_the_stepper_is_keyed_to_the_neighbour_list_and_the_contact_laws():
    package = Path(agglodem.__file__).resolve().parent
    names = {str(p.relative_to(package)) for p in _closure(package / "integrate" / "stepper.py", package)}
    assert {"neighbours/verlet.py", "physics/contact/compose.py", "physics/contact/tangential.py",
            "physics/contact/normal.py", "physics/contact/lammps_jkr.py", "physics/cube_root.py",
            "physics/contact/history.py", "physics/walls.py", "_jit.py"} <= names
    assert not any(name.startswith(("cli/", "plotting/", "sweeps/")) for name in names)


# --- serial callers of a prange kernel, compiled in another process than it (numba #8578) ---

_SCAN = textwrap.dedent("""\
    import numpy as np
    from numba import njit, prange


    @njit(cache=True, parallel=True)
    def scan(x, out):
        for i in prange(x.shape[0]):
            out[i] = 2.0 * x[i]


    @njit({options})
    def candidates(x):
        out = np.empty_like(x)
        scan(x, out)
        return out[out > 1.0]
    """)
_CALLER = "import numpy as np\nfrom numba import njit\n\nfrom .scan import candidates\n\n\n" \
          "@njit({options})\ndef rebuild(x):\n    return candidates(x).sum()\n"
_CALL = textwrap.dedent("""\
    import sys
    import numpy as np
    sys.path.insert(0, sys.argv[1])
    from toypkg.caller import rebuild
    print(rebuild(np.linspace(0.0, 2.0, 1000)))
    """)


def _edit_then_reload(root: Path, caller_options: str) -> list[int]:
    """Exit codes of three fresh processes: compile all; after an edit of the caller's module
    (recompiled against the cached prange kernel); and a third that loads what is cached.

    The toy is the stepper's rebuild -> candidate_pairs -> _scan_cells, the two serial
    callers with `caller_options`.
    """
    pkg = _write_toy_package(root, {"scan.py": _SCAN.format(options=caller_options),
                                    "caller.py": _CALLER.format(options=caller_options)})
    codes = []
    for run in range(3):
        if run == 1:
            (pkg / "caller.py").write_text(_CALLER.format(options=caller_options) + "# edited\n")
        codes.append(subprocess.run([sys.executable, "-c", _CALL, str(root)], capture_output=True).returncode)
    return codes


def test_an_uncached_serial_caller_of_a_cached_prange_kernel_survives_an_edit(tmp_path):
    assert _edit_then_reload(tmp_path, "") == [0, 0, 0]


def test_a_cached_serial_caller_of_a_cached_prange_kernel_crashes_after_an_edit(tmp_path):
    """The premise of JIT_UNCACHED in _jit.py. If this starts passing, numba fixed #8578."""
    assert _edit_then_reload(tmp_path, "cache=True")[2] != 0


def _reached_dispatchers(dispatcher, seen=None):
    """Numba dispatchers a kernel's code names, directly or through the ones it names."""
    seen = set() if seen is None else seen
    for name in dispatcher.py_func.__code__.co_names:
        target = dispatcher.py_func.__globals__.get(name)
        if isinstance(target, Dispatcher) and target not in seen:
            seen.add(target)
            _reached_dispatchers(target, seen)
    return seen


def test_no_cached_serial_kernel_reaches_a_prange_kernel():
    package = Path(agglodem.__file__).resolve().parent
    kernels = []
    for file in sorted(package.rglob("*.py")):
        if "njit" not in file.read_text():
            continue
        module = importlib.import_module("agglodem." + ".".join(file.relative_to(package).with_suffix("").parts))
        kernels += [v for v in vars(module).values()
                    if isinstance(v, Dispatcher) and v.py_func.__module__ == module.__name__]
    assert len(kernels) > 20
    offenders = [k.py_func.__qualname__ for k in kernels
                 if not isinstance(k._cache, NullCache) and not k.targetoptions.get("parallel")
                 and any(d.targetoptions.get("parallel") for d in _reached_dispatchers(k))]
    assert offenders == []


def test_the_sweeps_do_not_import_plotting():
    """Layering: the study runner gets a drawing function from its caller (the CLI)."""
    package = Path(agglodem.__file__).resolve().parent
    for module in (package / "sweeps").glob("*.py"):
        names = {str(p.relative_to(package)) for p in _closure(module, package)}
        assert not any(name.startswith("plotting/") for name in names), module.name
