"""The LAMMPS side of the impact throughput benchmark (`benchmarks/impact_throughput.py`).

Not part of the installed package: benchmarks import it from this folder (a script here has it on
`sys.path`), and the tests in tests/benchmarking/ through pytest's `pythonpath` (pyproject.toml).

Writes a LAMMPS case (a data file and an input script) for an agglomerate hitting the wall z = 0,
runs it on one or more MPI ranks, and parses LAMMPS's loop time into particle-steps per second.
The input follows `shared/reference/lammps/in.impact` (Debian's LAMMPS 29 Sep 2021):

- particle-particle: ``pair_style granular`` with ``jkr``, a Mindlin tangential spring and
  ``tsuji`` damping, whose input restitution is chosen so that the dashpot is SPEC 5's
  2β√(m*·2E*a) (SPEC's ``normal_damping_stiffness = "hertz"`` option; see
  `tsuji_restitution_input`);
- particle-wall: ``fix wall/gran granular hertz/material`` on the plane z = 0 with no adhesion,
  with the 29Sep2021 modulus workaround (E_in = E/(1+ν), explicit k_t = 8G*) that makes the wall
  of the particle material (SPEC 2);
- gravity on, every particle at (0, 0, −V), no spin (SPEC 8).

LAMMPS's JKR breaks a bond at maximum tension (−0.48 α_F, not −α_F) and its tangential force
has no peeling, so these runs compare cost, not physics.

Run ``python benchmarks/lammps_runner.py AGGLOMERATE.txt`` to time the issue's three impacts.
"""

from __future__ import annotations

import argparse
import functools
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from agglodem.errors import AgglodemError, FileFormatError, InputError

__all__ = [
    "IMPACT_CASES",
    "ImpactCase",
    "LammpsCase",
    "LammpsError",
    "find_lammps",
    "lammps_version",
    "load_agglomerate_txt",
    "parse_lammps_log",
    "run_lammps",
    "run_lammps_median",
    "tangential_damping_ratio",
    "tsuji_restitution_input",
    "write_lammps_case",
]

#: Names under which LAMMPS executables are installed (Debian: ``lmp``).
LAMMPS_EXECUTABLE_NAMES = ("lmp", "lmp_serial", "lmp_mpi")
#: Environment variable that, when set, names the LAMMPS executable to use.
LAMMPS_EXECUTABLE_ENV = "AGGLODEM_LAMMPS"

DATA_FILE_NAME = "impact.data"
INPUT_FILE_NAME = "in.impact"

_LOOP_TIME = re.compile(
    r"Loop time of\s+(?P<time>\S+)\s+on\s+(?P<procs>\d+)\s+procs\s+for\s+(?P<steps>\d+)\s+steps"
    r"\s+with\s+(?P<atoms>\d+)\s+atoms"
)
_CPU_USE = re.compile(
    r"^(?P<percent>[0-9.]+)% CPU use with (?P<tasks>\d+) MPI tasks", re.MULTILINE
)
_LOG_VERSION = re.compile(r"^LAMMPS \((?P<version>[^)]+)\)", re.MULTILINE)
_HELP_VERSION = re.compile(r"Massively Parallel Simulator\s*-\s*(?P<version>.+?)\s*$", re.MULTILINE)
_BREAKDOWN_ROW = re.compile(
    r"^(?P<section>Pair|Bond|Kspace|Neigh|Comm|Output|Modify|Other)\s*\|"
    r"[^|\n]*\|\s*(?P<avg>[^|\s]+)\s*\|",
    re.MULTILINE,
)


class LammpsError(AgglodemError, RuntimeError):
    """LAMMPS could not be run, failed or wrote no loop time; the message ends with its log."""


class ImpactCase(NamedTuple):
    """One benchmark impact: surface energy γ [J/m²], impact speed V [m/s], time step dt [s]."""

    surface_energy: float
    velocity: float
    dt: float


#: The three impacts of the throughput benchmark (issue: impact_throughput).
IMPACT_CASES = (
    ImpactCase(surface_energy=1.0, velocity=0.2, dt=5.3e-9),
    ImpactCase(surface_energy=0.02, velocity=1.0, dt=1.1e-9),
    ImpactCase(surface_energy=1.0e-5, velocity=5.0, dt=1.1e-9),
)


@dataclass(frozen=True, kw_only=True)
class LammpsCase:
    """A LAMMPS case written by `write_lammps_case`."""

    directory: Path
    data_path: Path
    input_path: Path
    n_atoms: int
    n_steps: int


# --------------------------------------------------------------------------------------------
# Finding LAMMPS


def find_lammps() -> str | None:
    """Path of the LAMMPS executable, or None where none is installed.

    ``$AGGLODEM_LAMMPS`` wins when set (a name on PATH or a path); otherwise the first of
    ``lmp``, ``lmp_serial``, ``lmp_mpi`` found on PATH.
    """
    override = os.environ.get(LAMMPS_EXECUTABLE_ENV)
    if override:
        return shutil.which(override)
    for name in LAMMPS_EXECUTABLE_NAMES:
        path = shutil.which(name)
        if path is not None:
            return path
    return None


@functools.lru_cache(maxsize=8)
def lammps_version(exe: str) -> str:
    """LAMMPS's version string, e.g. ``"29 Sep 2021 - Update 2"``, from ``exe -h``."""
    try:
        result = subprocess.run(
            [exe, "-h"], capture_output=True, text=True, timeout=60, env=_lammps_environment()
        )
    except (OSError, subprocess.TimeoutExpired) as error:
        raise LammpsError(f"could not run {exe!r} -h: {error}") from error
    match = _HELP_VERSION.search(result.stdout)
    if match is None:
        tail = _tail(result.stdout + result.stderr)
        raise LammpsError(f"{exe!r} -h printed no LAMMPS version; its output ends:\n{tail}")
    return match.group("version")


# --------------------------------------------------------------------------------------------
# Agglomerate files


def load_agglomerate_txt(path) -> tuple[np.ndarray, np.ndarray]:
    """Positions (N, 3) [m] and radii (N,) [m] from a text agglomerate ``id x y z radius``.

    Lines starting with ``#`` are comments (the format of
    ``shared/data/agglomerate_5000_lammps.txt``). Rows are returned in increasing id.
    """
    path = Path(path)
    try:
        table = np.loadtxt(path, comments="#", ndmin=2, dtype=np.float64)
    except ValueError as error:
        raise FileFormatError(
            f"{path}: not a table of numbers 'id x y z radius': {error}"
        ) from error
    if table.shape[1] != 5 or table.shape[0] == 0:
        raise FileFormatError(
            f"{path}: expected rows of 5 columns 'id x y z radius', got shape {table.shape}"
        )
    ids = table[:, 0]
    if np.unique(ids).size != ids.size:
        raise FileFormatError(f"{path}: particle ids are not unique")
    order = np.argsort(ids, kind="stable")
    positions = np.ascontiguousarray(table[order, 1:4])
    radii = np.ascontiguousarray(table[order, 4])
    if not (np.all(np.isfinite(positions)) and np.all(np.isfinite(radii)) and np.all(radii > 0)):
        raise FileFormatError(f"{path}: positions must be finite and radii positive")
    return positions, radii


# --------------------------------------------------------------------------------------------
# Contact parameters in LAMMPS's conventions


def _spec_damping_ratio(restitution: float) -> float:
    """β = −ln e/√(π² + ln² e) (SPEC 5)."""
    log_e = math.log(restitution)
    return -log_e / math.sqrt(math.pi**2 + log_e**2)


def _tsuji_coefficient(e_in: float) -> float:
    """LAMMPS's tsuji damping coefficient α(e_in), the polynomial of pair_style granular."""
    c = e_in
    return (
        1.2728 - 4.2783 * c + 11.087 * c**2 - 22.348 * c**3 + 27.467 * c**4 - 18.022 * c**5
        + 4.8218 * c**6
    )


def tsuji_restitution_input(restitution: float) -> float:
    """The ``tsuji`` restitution input e_in whose dashpot is SPEC 5's for restitution e.

    LAMMPS (29Sep2021) damps with α(e_in)·√(m*·k), k = (4/3)E*·a for Hertz and JKR, and α the
    Tsuji polynomial; SPEC 5 with the Hertz stiffness option damps with 2β(e)·√(m*·2E*a). They
    agree when α(e_in) = 2β(e)·√(3/2). e = 0.95 gives 0.922900 and e = 0.90 gives 0.850104
    (Hertz restitution measured in LAMMPS: 0.945 and 0.891, as SPEC 12's 0.89098).
    """
    if not 0.0 < restitution < 1.0:
        raise InputError(f"restitution must be in (0, 1), got {restitution}")
    target = 2.0 * _spec_damping_ratio(restitution) * math.sqrt(1.5)
    # α(c) falls monotonically from α(0) = 1.27 to α(1) ≈ 3e-4 on [0, 1]: bisect.
    low, high = 0.0, 1.0
    if not _tsuji_coefficient(high) < target < _tsuji_coefficient(low):
        raise InputError(
            f"restitution {restitution} needs a Tsuji coefficient {target:.4g} outside the "
            f"polynomial's range; choose e in about [0.02, 0.9998]"
        )
    for _ in range(200):
        mid = 0.5 * (low + high)
        if _tsuji_coefficient(mid) > target:
            low = mid
        else:
            high = mid
        if high - low < 1e-15:
            break
    return 0.5 * (low + high)


def tangential_damping_ratio(poisson_ratio: float) -> float:
    """Mindlin ``x_gamma_t``: tangential over normal damping, √(8G*/(2E*)) for one material.

    SPEC 5 damps tangentially with 2β√(m*·8G*a) and normally with 2β√(m*·2E*a); LAMMPS scales
    the normal prefactor by x_gamma_t. For equal materials 4G*/E* = 2(1−ν)/(2−ν), so
    x_gamma_t = 0.911268 at ν = 0.29 (in.impact's 0.911272 came from rounded E*, G*).
    """
    nu = poisson_ratio
    return math.sqrt(2.0 * (1.0 - nu) / (2.0 - nu))


# --------------------------------------------------------------------------------------------
# Writing a case


def _f(value: float) -> str:
    """A float in the shortest form that reads back exactly."""
    return repr(float(value))


def _check_positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    value = float(value)
    if not math.isfinite(value) or value < 0.0 or (value == 0.0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise InputError(f"{name} must be finite and {bound}, got {value}")
    return value


def write_lammps_case(
    directory,
    positions,
    radii,
    *,
    surface_energy: float,
    velocity: float,
    dt: float,
    n_steps: int,
    density: float = 1490.0,
    youngs_modulus: float = 1.0e8,
    poisson_ratio: float = 0.29,
    friction: float = 0.3,
    wall_friction: float = 0.3,
    restitution: float = 0.95,
    wall_restitution: float = 0.90,
    gap: float = 1.0e-7,
    gravity: float = 9.81,
    neighbor_skin: float = 1.0e-6,
    domain_half_width: float = 0.5e-3,
    domain_height: float = 1.0e-3,
    box: str = "tight",
    box_margin: float = 1.0e-5,
    thermo: int | None = None,
) -> LammpsCase:
    """Write ``impact.data`` and ``in.impact`` for an impact of the agglomerate on z = 0.

    positions (N, 3) [m] and radii (N,) [m] are the primaries; the agglomerate is moved in z only,
    so that its lowest sphere surface min(z_i − R_i) is ``gap`` [m] above the wall. Every particle
    must lie in the SPEC 2 domain (|x − x_c|, |y − y_c| ≤ ``domain_half_width``,
    0 ≤ z ≤ ``domain_height``, (x_c, y_c) the centre of mass). The box is shrink-wrapped with a
    minimum (``boundary m m m``), so no particle is lost, and split over ranks in x and y only
    (``processors * * 1``); its minimum extent is, plus ``box_margin`` on every side:

    - ``box="tight"`` (default): the agglomerate's bounding box, from z = 0 up;
    - ``box="domain"``: the whole SPEC 2 domain. LAMMPS bins the whole box (half the
      neighbour cutoff, 3 µm: 341³ bins, 170 MB a rank) and clears every bin at each
      neighbour-list build and atom sort, about 30 ms each; use it only to show that cost.

    surface_energy γ [J/m²] is LAMMPS's JKR ``gamma`` (pull-off 3πγR*, SPEC 3); velocity V [m/s]
    is the impact speed (every particle starts at (0, 0, −V)); dt [s]; n_steps steps are run.
    The wall is of the particle material, with no adhesion. ``thermo`` is the thermo interval
    (default: only the first and last step, so output costs nothing in the loop time).
    """
    positions = np.array(positions, dtype=np.float64, copy=True)
    radii = np.array(radii, dtype=np.float64, copy=True).reshape(-1)
    if positions.ndim != 2 or positions.shape[1] != 3:
        raise InputError(f"positions must have shape (N, 3), got {positions.shape}")
    if radii.shape[0] != positions.shape[0] or radii.shape[0] == 0:
        raise InputError(
            f"radii must have one entry per position ({positions.shape[0]}), got {radii.shape[0]}"
        )
    if not np.all(np.isfinite(positions)):
        raise InputError("positions must be finite")
    if not (np.all(np.isfinite(radii)) and np.all(radii > 0.0)):
        raise InputError("radii must be finite and > 0")
    surface_energy = _check_positive("surface_energy", surface_energy, allow_zero=True)
    velocity = _check_positive("velocity", velocity, allow_zero=True)
    dt = _check_positive("dt", dt)
    if int(n_steps) != n_steps or n_steps < 1:
        raise InputError(f"n_steps must be a whole number >= 1, got {n_steps}")
    n_steps = int(n_steps)
    density = _check_positive("density", density)
    youngs_modulus = _check_positive("youngs_modulus", youngs_modulus)
    if not 0.0 <= poisson_ratio < 0.5:
        raise InputError(f"poisson_ratio must be in [0, 0.5), got {poisson_ratio}")
    friction = _check_positive("friction", friction, allow_zero=True)
    wall_friction = _check_positive("wall_friction", wall_friction, allow_zero=True)
    gap = _check_positive("gap", gap, allow_zero=True)
    gravity = _check_positive("gravity", gravity, allow_zero=True)
    neighbor_skin = _check_positive("neighbor_skin", neighbor_skin)
    domain_half_width = _check_positive("domain_half_width", domain_half_width)
    domain_height = _check_positive("domain_height", domain_height)
    box_margin = _check_positive("box_margin", box_margin, allow_zero=True)
    if box not in ("tight", "domain"):
        raise InputError(f"box must be 'tight' or 'domain', got {box!r}")
    if thermo is None:
        thermo = n_steps
    if int(thermo) != thermo or thermo < 1:
        raise InputError(f"thermo must be a whole number >= 1, got {thermo}")
    e_pair = tsuji_restitution_input(restitution)
    e_wall = tsuji_restitution_input(wall_restitution)

    # SPEC 8: lowest sphere surface a gap above the wall z = 0.
    positions[:, 2] += gap - float(np.min(positions[:, 2] - radii))
    masses = radii**3
    centre = (masses[:, None] * positions).sum(axis=0) / masses.sum()
    lo = np.array([centre[0] - domain_half_width, centre[1] - domain_half_width, 0.0])
    hi = np.array([centre[0] + domain_half_width, centre[1] + domain_half_width, domain_height])
    outside = np.any(positions - radii[:, None] < lo, axis=1) | np.any(
        positions + radii[:, None] > hi, axis=1
    )
    if np.any(outside):
        raise InputError(
            f"{int(outside.sum())} particles lie outside the domain |x - x_c|, |y - y_c| <= "
            f"{domain_half_width} m, 0 <= z <= {domain_height} m; enlarge domain_half_width "
            f"or domain_height"
        )
    if box == "tight":
        lo = np.min(positions - radii[:, None], axis=0)
        hi = np.max(positions + radii[:, None], axis=0)
        lo[2] = 0.0
    lo -= box_margin
    hi += box_margin

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    data_path = directory / DATA_FILE_NAME
    input_path = directory / INPUT_FILE_NAME
    n_atoms = positions.shape[0]

    lines = [
        f"agglodem impact benchmark: {n_atoms} spheres, lowest surface {_f(gap)} m above z = 0",
        "",
        f"{n_atoms} atoms",
        "1 atom types",
        "",
        f"{_f(lo[0])} {_f(hi[0])} xlo xhi",
        f"{_f(lo[1])} {_f(hi[1])} ylo yhi",
        f"{_f(lo[2])} {_f(hi[2])} zlo zhi",
        "",
        "Atoms # sphere",
        "",
    ]
    lines.extend(
        f"{i + 1} 1 {_f(2.0 * r)} {_f(density)} {_f(x)} {_f(y)} {_f(z)}"
        for i, ((x, y, z), r) in enumerate(zip(positions.tolist(), radii.tolist()))
    )
    _write_text(data_path, "\n".join(lines) + "\n")

    nu = float(poisson_ratio)
    wall_modulus_input = youngs_modulus / (1.0 + nu)  # 29Sep2021 wall/gran mixing workaround
    shear_modulus_eff = youngs_modulus / (4.0 * (1.0 + nu) * (2.0 - nu))  # G* of SPEC 2
    wall_tangential_stiffness = 8.0 * shear_modulus_eff
    x_gamma_t = tangential_damping_ratio(nu)
    pair_model = (
        f"jkr {_f(youngs_modulus)} {_f(e_pair)} {_f(nu)} {_f(surface_energy)} "
        f"tangential mindlin NULL {_f(x_gamma_t)} {_f(friction)} damping tsuji"
    )
    wall_model = (
        f"hertz/material {_f(wall_modulus_input)} {_f(e_wall)} {_f(nu)} "
        f"tangential mindlin {_f(wall_tangential_stiffness)} {_f(x_gamma_t)} "
        f"{_f(wall_friction)} damping tsuji"
    )
    script = f"""\
# agglodem impact benchmark case, written by benchmarks/lammps_runner.py
# for LAMMPS 29Sep2021 (Debian 'lammps'). {n_atoms} spheres hit the wall z = 0.
# LAMMPS's JKR breaks bonds at maximum tension and has no peeling: compare cost, not physics.
#   surface energy gamma = {_f(surface_energy)} J/m^2 (pull-off 3 pi gamma R*)
#   impact speed V = {_f(velocity)} m/s, dt = {_f(dt)} s, {n_steps} steps
#   E = {_f(youngs_modulus)} Pa, nu = {_f(nu)}, rho = {_f(density)} kg/m^3,
#   mu = {_f(friction)} (pairs) / {_f(wall_friction)} (wall),
#   e = {_f(restitution)} (pairs) / {_f(wall_restitution)} (wall): tsuji inputs
#   {_f(e_pair)} / {_f(e_wall)} give SPEC 5's dashpot 2 beta sqrt(m* 2E* a),
#   x_gamma_t = sqrt(4G*/E*) = {_f(x_gamma_t)} its tangential dashpot 2 beta sqrt(m* 8G* a).

units       si
atom_style  sphere
atom_modify map array
boundary    m m m
processors  * * 1
comm_modify vel yes
newton      on
read_data   {DATA_FILE_NAME}

pair_style  granular
pair_coeff  * * {pair_model}

# Wall of the particle material, Hertz-Mindlin, no adhesion. 29Sep2021 fix wall/gran mixes
# E* = E_in/(2(1-nu)) and k_t = E(2-nu)(1+nu)/4; E_in = E/(1+nu) and an explicit k_t = 8G*
# restore E* = E/(2(1-nu^2)) and k_t = 8G* a, as for pairs.
fix wall all wall/gran granular {wall_model} zplane 0.0 NULL

neighbor     {_f(neighbor_skin)} bin
neigh_modify delay 0 every 1 check yes
timestep     {_f(dt)}

velocity all set 0.0 0.0 {_f(-velocity)} units box
fix integ all nve/sphere
fix grav  all gravity {_f(gravity)} vector 0.0 0.0 -1.0

compute cn   all contact/atom
compute cnav all reduce ave c_cn
compute rad  all property/atom radius
variable zb  atom z-c_rad
compute zmin all reduce min v_zb
thermo_style custom step time ke c_cnav c_zmin cpu
thermo_modify norm no
thermo       {int(thermo)}

run {n_steps}
"""
    _write_text(input_path, script)
    return LammpsCase(
        directory=directory,
        data_path=data_path,
        input_path=input_path,
        n_atoms=n_atoms,
        n_steps=n_steps,
    )


def _write_text(path: Path, text: str) -> None:
    """Write under a temporary name, then rename (STYLE: results, sweeps)."""
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_text(text)
    os.replace(temporary, path)


# --------------------------------------------------------------------------------------------
# Running


def _lammps_environment() -> dict[str, str]:
    environment = dict(os.environ)
    environment["OMP_NUM_THREADS"] = "1"
    return environment


@functools.lru_cache(maxsize=4)
def _is_open_mpi(mpirun: str) -> bool:
    try:
        result = subprocess.run([mpirun, "--version"], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return "Open MPI" in result.stdout + result.stderr or "OpenRTE" in result.stdout


def _tail(text: str, n_lines: int = 30) -> str:
    return "\n".join(text.rstrip().splitlines()[-n_lines:])


def parse_lammps_log(text: str) -> dict:
    """Loop time, steps, atoms, procs, version, CPU use and timing breakdown from a LAMMPS log.

    The last ``Loop time of X on N procs for M steps with K atoms`` line is used, and
    ``last_thermo`` holds the thermo row printed just before it ({column: value}). Raises
    LammpsError when the text has none.
    """
    matches = list(_LOOP_TIME.finditer(text))
    if not matches:
        raise LammpsError(f"no 'Loop time of' line in the LAMMPS log; it ends:\n{_tail(text)}")
    loop = matches[-1]
    loop_time = float(loop.group("time"))
    n_steps = int(loop.group("steps"))
    n_atoms = int(loop.group("atoms"))
    version = _LOG_VERSION.search(text)
    after_loop = text[loop.end():]
    breakdown = {
        row.group("section"): float(row.group("avg")) for row in _BREAKDOWN_ROW.finditer(after_loop)
    }
    cpu_use = _CPU_USE.search(after_loop)
    return {
        "last_thermo": _last_thermo_row(text[:loop.start()]),
        "loop_time_s": loop_time,
        "n_steps": n_steps,
        "n_atoms": n_atoms,
        "n_procs": int(loop.group("procs")),
        "particle_steps_per_s": n_atoms * n_steps / loop_time if loop_time > 0 else math.inf,
        "lammps_version": version.group("version") if version else None,
        "breakdown_s": breakdown,
        "cpu_use_percent": float(cpu_use.group("percent")) if cpu_use else None,
    }


def _last_thermo_row(text: str) -> dict:
    """The last thermo row of ``text`` as {column name: value}, named by its ``Step ...`` header; {} if none."""
    header, row = None, None
    for line in text.splitlines():
        words = line.split()
        if words and words[0] == "Step":
            header, row = words, None
        elif header and len(words) == len(header):
            try:
                row = [float(word) for word in words]
            except ValueError:
                continue
    return dict(zip(header, row)) if row else {}


def run_lammps(
    directory,
    n_ranks: int = 1,
    exe: str | None = None,
    *,
    timeout: float | None = 3600.0,
    mpirun: str | None = None,
    mpirun_args=(),
    input_name: str = INPUT_FILE_NAME,
) -> dict:
    """Run the case in ``directory`` (a path or `LammpsCase`) on ``n_ranks`` ranks; time its loop.

    One rank runs ``exe`` directly; more run ``mpirun -np n_ranks exe`` (with
    ``--allow-run-as-root`` for Open MPI run by root, and any ``mpirun_args``). OpenMP threads are
    pinned to one (``OMP_NUM_THREADS=1``). Returns loop_time_s (LAMMPS's "Loop time of"),
    n_steps, n_atoms, n_ranks, particle_steps_per_s (n_atoms·n_steps/loop_time_s),
    lammps_version, breakdown_s (average seconds per section: Pair, Neigh, Comm, ...),
    cpu_use_percent (LAMMPS's "% CPU use": well under 100 means the ranks were descheduled by
    other work on the machine, so the timing is not clean), wall_time_s (the whole process),
    command and log_path. Raises LammpsError, with the log tail,
    when LAMMPS is missing, fails, times out or prints no loop time.
    """
    if isinstance(directory, LammpsCase):
        directory = directory.directory
    directory = Path(directory)
    if int(n_ranks) != n_ranks or n_ranks < 1:
        raise InputError(f"n_ranks must be a whole number >= 1, got {n_ranks}")
    n_ranks = int(n_ranks)
    exe = exe or find_lammps()
    if exe is None:
        raise LammpsError(
            "no LAMMPS executable found (looked for $AGGLODEM_LAMMPS, "
            + ", ".join(LAMMPS_EXECUTABLE_NAMES)
            + "); install it, e.g. apt-get install -y lammps"
        )
    if not (directory / input_name).is_file():
        raise LammpsError(
            f"no LAMMPS input {directory / input_name}; write it with write_lammps_case"
        )
    log_path = directory / f"log.{n_ranks}ranks.lammps"
    log_path.unlink(missing_ok=True)
    command = [exe, "-in", input_name, "-log", log_path.name, "-nocite"]
    if n_ranks > 1:
        mpirun = mpirun or shutil.which("mpirun") or shutil.which("mpiexec")
        if mpirun is None:
            raise LammpsError(f"{n_ranks} ranks need mpirun or mpiexec, and neither is on PATH")
        launcher = [mpirun]
        if _is_open_mpi(mpirun) and hasattr(os, "geteuid") and os.geteuid() == 0:
            launcher.append("--allow-run-as-root")
        launcher += [*map(str, mpirun_args), "-np", str(n_ranks)]
        command = launcher + command

    start = time.perf_counter()
    try:
        result = subprocess.run(
            command,
            cwd=directory,
            capture_output=True,
            text=True,
            timeout=timeout,
            env=_lammps_environment(),
        )
    except subprocess.TimeoutExpired as error:
        output = error.stdout or ""
        if isinstance(output, bytes):
            output = output.decode(errors="replace")
        raise LammpsError(
            f"LAMMPS ({' '.join(command)}) ran past {timeout} s in {directory}; output ends:\n"
            f"{_tail(_log_or(log_path, output))}"
        ) from error
    except OSError as error:
        raise LammpsError(f"could not start LAMMPS ({' '.join(command)}): {error}") from error
    wall_time = time.perf_counter() - start

    text = _log_or(log_path, result.stdout)
    if result.returncode != 0 or ("ERROR" in text and "Loop time of" not in text):
        raise LammpsError(
            f"LAMMPS ({' '.join(command)}) failed with exit status {result.returncode} in "
            f"{directory}; log ends:\n{_tail(text + chr(10) + result.stderr)}"
        )
    parsed = parse_lammps_log(text)
    if parsed["n_procs"] != n_ranks:
        raise LammpsError(
            f"asked for {n_ranks} ranks but LAMMPS ran on {parsed['n_procs']} procs "
            f"(is {exe} built with MPI, and is {command[0]} its mpirun?)"
        )
    if parsed["lammps_version"] is None:
        parsed["lammps_version"] = lammps_version(exe)
    parsed.update(
        n_ranks=n_ranks,
        wall_time_s=wall_time,
        command=" ".join(command),
        log_path=str(log_path),
    )
    return parsed


def _log_or(log_path: Path, fallback: str) -> str:
    try:
        return log_path.read_text()
    except OSError:
        return fallback


def run_lammps_median(directory, n_ranks: int = 1, *, repeats: int = 3, **kwargs) -> dict:
    """`run_lammps` ``repeats`` times; the run with the median loop time, plus every loop time.

    Adds ``loop_times_s`` (all repeats, in order) and ``repeats`` to the median run's dict.
    """
    if int(repeats) != repeats or repeats < 1:
        raise InputError(f"repeats must be a whole number >= 1, got {repeats}")
    runs = [run_lammps(directory, n_ranks, **kwargs) for _ in range(int(repeats))]
    loop_times = [run["loop_time_s"] for run in runs]
    median = statistics.median_low(loop_times)
    chosen = dict(runs[loop_times.index(median)])
    chosen.update(loop_times_s=loop_times, repeats=int(repeats))
    return chosen


# --------------------------------------------------------------------------------------------
# Command line: time the benchmark's impacts in LAMMPS


def _load_average() -> str:
    try:
        return " ".join(f"{value:.2f}" for value in os.getloadavg())
    except OSError:  # pragma: no cover
        return "unknown"


def main(argv=None) -> int:
    """``python benchmarks/lammps_runner.py AGGLOMERATE.txt``: time IMPACT_CASES in LAMMPS."""
    parser = argparse.ArgumentParser(
        prog="python benchmarks/lammps_runner.py",
        description="Time the impact benchmark's cases in LAMMPS (cost, not physics).",
    )
    parser.add_argument("agglomerate", help="text file with columns id x y z radius (m)")
    parser.add_argument("--steps", type=int, default=2000, help="steps per run (default 2000)")
    parser.add_argument("--ranks", type=int, nargs="+", default=[1, 2], help="MPI ranks (1 2)")
    parser.add_argument("--repeats", type=int, default=3, help="runs per point; median reported")
    parser.add_argument(
        "--case", type=int, nargs="+", default=None,
        help="indices into IMPACT_CASES (0: g=1 V=0.2, 1: g=0.02 V=1, 2: g=1e-5 V=5); default all",
    )
    parser.add_argument("--workdir", default="runs/lammps_bench", help="where cases are written")
    parser.add_argument("--exe", default=None, help="LAMMPS executable (default: find_lammps())")
    args = parser.parse_args(argv)

    exe = args.exe or find_lammps()
    if exe is None:
        print("no LAMMPS executable found; nothing to time", file=sys.stderr)
        return 1
    positions, radii = load_agglomerate_txt(args.agglomerate)
    print(f"# LAMMPS {lammps_version(exe)} ({exe}); {len(radii)} spheres; {args.steps} steps; "
          f"median of {args.repeats}; load average before: {_load_average()}")
    print("# gamma_J_m2 speed_m_s dt_s ranks loop_time_s particle_steps_per_s atoms_end "
          "loop_times_s pair_s neigh_s comm_s cpu_use_percent")
    indices = args.case if args.case is not None else range(len(IMPACT_CASES))
    for index in indices:
        case = IMPACT_CASES[index]
        name = f"gamma{case.surface_energy:g}_v{case.velocity:g}_dt{case.dt:g}_n{args.steps}"
        directory = Path(args.workdir) / name
        write_lammps_case(
            directory, positions, radii,
            surface_energy=case.surface_energy, velocity=case.velocity, dt=case.dt,
            n_steps=args.steps,
        )
        for n_ranks in args.ranks:
            run = run_lammps_median(directory, n_ranks, repeats=args.repeats, exe=exe)
            breakdown = run["breakdown_s"]
            print(
                f"{case.surface_energy:g} {case.velocity:g} {case.dt:g} {n_ranks} "
                f"{run['loop_time_s']:.4g} {run['particle_steps_per_s']:.4g} {run['n_atoms']} "
                f"{','.join(f'{t:.4g}' for t in run['loop_times_s'])} "
                f"{breakdown.get('Pair', math.nan):.3g} {breakdown.get('Neigh', math.nan):.3g} "
                f"{breakdown.get('Comm', math.nan):.3g} {run['cpu_use_percent']}",
                flush=True,
            )
    print(f"# load average after: {_load_average()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
