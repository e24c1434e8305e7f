"""agglodem and LAMMPS side by side on the same impact, with the same contact model.

Both codes run the packed 5000-primary agglomerate (``shared/data/agglomerate_5000_lammps.txt``)
into the wall z = 0 from the same positions (0.1 µm gap, every primary at (0, 0, -V), gravity
on), with the same model: LAMMPS 29Sep2021 with the coefficients of
``shared/reference/lammps/in.impact`` (``pair_style granular jkr ... tangential mindlin NULL
0.911272 0.3 damping tsuji``, Tsuji inputs e = 0.929199 / 0.862122, the wall/gran workaround
E_w = 7.751938e7 Pa, k_t = 9.066594e7 Pa), and agglodem with ``ContactModel.named("lammps-jkr")``,
x_t = 0.911272 and the same Tsuji inputs as its restitutions (docs/lammps-jkr.md). Each code
writes a snapshot (positions, velocities) every K steps; the same position-based measures are
taken from both:

- broken contacts: initial contacts (pairs with alpha >= 0 at step 0) now farther apart than
  LAMMPS's break distance R_i + R_j + |alpha_b| (alpha_b: the overlap at maximum tension);
  beside it, agglodem's own bond-break events and its initial bonds no longer bonded;
- the largest fragment: connected components of the pairs closer than R_i + R_j + |alpha_b|
  (in.impact's ``compute cluster/atom`` criterion);
- coordination: 2 x (pairs with alpha >= 0) / N (LAMMPS's ``compute contact/atom``);
- v_z/V of the centre of mass of the largest fragment: once no primary touches the wall, the
  coefficient of restitution;
- the number of primaries touching the wall (z_i <= R_i), to see when the impact is over.

``--perturb N`` also runs agglodem N more times from positions moved by up to 1e-15 m (uniform
in each coordinate, seeds 1..N): the spread that rounding alone makes in a many-body run, the
yardstick for the difference between the two codes.

    NUMBA_NUM_THREADS=1 python benchmarks/lammps_comparison.py [--cases v1 v5] [--perturb 1]
        [--output runs/lammps-comparison] [--figures docs/figures] [--analyse-only]

Each code runs on one thread / one MPI rank, one run after the other. Finished runs are cached
under --output (keyed by everything that defines them; a run asked for fewer steps reuses a
longer one), and an interrupted agglodem run resumes from its last snapshot (bit for bit:
`Simulation.checkpoint_state`). Writes ``measures.csv`` (one row per code and snapshot),
``comparison.csv`` (each agglodem run beside LAMMPS: ``<quantity>_lammps``, ``<quantity>_code``
and ``<quantity>_difference``, code minus LAMMPS) and ``runs.json`` (run times)
under --output, and ``lammps_comparison_<case>.png`` under --figures.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import hashlib
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

REPO = Path(__file__).resolve().parents[1]
SHARED_AGGLOMERATE = REPO.parent / "shared" / "data" / "agglomerate_5000_lammps.txt"

# The material (docs/lammps-jkr.md; the paper's Table 2) and in.impact's LAMMPS coefficients.
DENSITY = 1490.0
YOUNGS_MODULUS = 1.0e8
POISSON_RATIO = 0.29
FRICTION = 0.3
TSUJI_E_PAIR = 0.929199  # in.impact's epp_in: Hertz rebound 0.95 in LAMMPS's dashpot
TSUJI_E_WALL = 0.862122  # in.impact's epw_in: Hertz rebound 0.90
X_T = 0.911272  # in.impact's tangential damping ratio x_gamma,t
WALL_MODULUS_INPUT = 7.751938e7  # E/(1+nu), rounded as in in.impact
WALL_TANGENTIAL_STIFFNESS = 9.066594e7  # 8 G*, rounded as in in.impact
GAP = 1.0e-7
GRAVITY = 9.81
NEIGHBOR_SKIN = 1.0e-6
PERTURBATION = 1.0e-15  # [m], per coordinate, uniform in [-1, 1] times this


class Case(NamedTuple):
    """One impact: gamma [J/m^2], V [m/s], dt [s], steps, snapshot interval (steps)."""

    name: str
    surface_energy: float
    velocity: float
    dt: float
    n_steps: int
    every: int

    @property
    def duration(self) -> float:
        return self.n_steps * self.dt


#: 4545 steps = 5.0 µs, 2272 steps = 2.5 µs of simulated time at dt = 1.1e-9 s.
CASES = {
    "v1": Case("v1", 0.02, 1.0, 1.1e-9, 30 * 4545, 4545),  # 150 µs
    "v5": Case("v5", 0.02, 5.0, 1.1e-9, 24 * 2272, 2272),  # 60 µs
}

#: Fixed plot limits, the same for every case.
PLOT_LIMITS = {
    "broken_percent": (0.0, 100.0),
    "largest_percent": (0.0, 105.0),
    "coordination": (0.0, 5.0),
    "vz_over_V": (-1.1, 0.6),
    "broken_difference": (-150.0, 150.0),
    "vz_difference_percent": (-1.0, 1.0),
}


# --------------------------------------------------------------------------------------------
# Position-based measures (the same for both codes)


def effective_modulus(youngs_modulus=YOUNGS_MODULUS, poisson_ratio=POISSON_RATIO):
    """E* = E / (2 (1 - nu^2)) of two spheres of one material [Pa]."""
    return youngs_modulus / (2.0 * (1.0 - poisson_ratio**2))


def break_separation(radius_i, radius_j, surface_energy, youngs_modulus=YOUNGS_MODULUS,
                     poisson_ratio=POISSON_RATIO):
    """|alpha_b| [m]: how far beyond touching LAMMPS's JKR breaks a contact (maximum tension).

    a_b = (9 pi gamma R*^2 / (4 E*))^(1/3), alpha_b = a_b^2/R* - 2 sqrt(pi gamma a_b / E*) < 0
    (pair_granular.cpp, docs/lammps-jkr.md); 0 without adhesion. Broadcasts over the radii.
    """
    r_i = np.asarray(radius_i, dtype=np.float64)
    r_j = np.asarray(radius_j, dtype=np.float64)
    r_star = r_i * r_j / (r_i + r_j)
    e_star = effective_modulus(youngs_modulus, poisson_ratio)
    a_b = np.cbrt(9.0 * math.pi * surface_energy * r_star**2 / (4.0 * e_star))
    alpha_b = a_b**2 / r_star - 2.0 * np.sqrt(math.pi * surface_energy * a_b / e_star)
    return np.abs(alpha_b)


def _candidate_pairs(positions, radii, reach):
    """(i, j, distance) of pairs i < j with distance < 2 max(R) + reach (a k-d tree)."""
    from scipy.spatial import cKDTree

    positions = np.asarray(positions, dtype=np.float64)
    radii = np.asarray(radii, dtype=np.float64)
    cut = 2.0 * float(radii.max()) + float(reach)
    pairs = cKDTree(positions).query_pairs(cut * (1.0 + 1e-12), output_type="ndarray")
    if pairs.size == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0)
    i, j = np.minimum(pairs[:, 0], pairs[:, 1]), np.maximum(pairs[:, 0], pairs[:, 1])
    order = np.lexsort((j, i))
    i, j = i[order].astype(np.int64), j[order].astype(np.int64)
    distance = np.linalg.norm(positions[j] - positions[i], axis=1)
    return i, j, distance


def touching_pairs(positions, radii):
    """(i, j) of the pairs with alpha = R_i + R_j - |x_i - x_j| >= 0, i < j, sorted."""
    radii = np.asarray(radii, dtype=np.float64)
    i, j, distance = _candidate_pairs(positions, radii, 0.0)
    keep = distance <= radii[i] + radii[j]
    return i[keep], j[keep]


def coordination(positions, radii):
    """2 x (pairs with alpha >= 0) / N, as LAMMPS's compute contact/atom averages."""
    i, _ = touching_pairs(positions, radii)
    return 2.0 * i.size / len(radii)


def broken_contacts(positions, radii, pair_i, pair_j, separation):
    """How many of the pairs (pair_i, pair_j) are farther apart than R_i + R_j + separation.

    separation [m]: |alpha_b|, a scalar or one per pair.
    """
    positions = np.asarray(positions, dtype=np.float64)
    radii = np.asarray(radii, dtype=np.float64)
    pair_i, pair_j = np.asarray(pair_i, dtype=np.int64), np.asarray(pair_j, dtype=np.int64)
    distance = np.linalg.norm(positions[pair_j] - positions[pair_i], axis=1)
    return int(np.count_nonzero(distance > radii[pair_i] + radii[pair_j] + separation))


def fragment_labels(positions, radii, surface_energy, **moduli):
    """Fragments: labels (N,) of the connected components of pairs closer than R_i + R_j + |alpha_b|.

    Label 0 is the largest fragment (ties: the one with the smallest member), then by decreasing
    size. Returns (labels, sizes) with sizes[label] the number of primaries.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    radii = np.asarray(radii, dtype=np.float64)
    n = len(radii)
    reach = float(np.max(break_separation(radii.max(), radii.max(), surface_energy, **moduli)))
    i, j, distance = _candidate_pairs(positions, radii, reach)
    keep = distance < radii[i] + radii[j] + break_separation(radii[i], radii[j], surface_energy, **moduli)
    i, j = i[keep], j[keep]
    graph = coo_matrix((np.ones(i.size), (i, j)), shape=(n, n))
    n_components, raw = connected_components(graph, directed=False)
    sizes = np.bincount(raw, minlength=n_components)
    first = np.full(n_components, n, dtype=np.int64)
    np.minimum.at(first, raw, np.arange(n))
    order = np.lexsort((first, -sizes))
    rank = np.empty(n_components, dtype=np.int64)
    rank[order] = np.arange(n_components)
    return rank[raw], sizes[order]


def centre_of_mass_velocity(velocities, masses, members=None):
    """Mass-weighted mean velocity (3,) [m/s] of the primaries in `members` (a mask; default all)."""
    velocities = np.asarray(velocities, dtype=np.float64)
    masses = np.asarray(masses, dtype=np.float64)
    if members is None:
        members = np.ones(len(masses), dtype=bool)
    w = masses[members]
    return (w[:, None] * velocities[members]).sum(axis=0) / w.sum()


def wall_touching(positions, radii, wall_z=0.0):
    """How many primaries touch the wall z = wall_z (z_i - R_i <= wall_z, LAMMPS's inclusive test)."""
    positions = np.asarray(positions, dtype=np.float64)
    return int(np.count_nonzero(positions[:, 2] - np.asarray(radii) <= wall_z))


def snapshot_measures(positions, velocities, radii, initial_i, initial_j, surface_energy, velocity):
    """The measures of one snapshot (a dict); masses proportional to R^3 (one density)."""
    radii = np.asarray(radii, dtype=np.float64)
    separation = break_separation(radii[initial_i], radii[initial_j], surface_energy)
    labels, sizes = fragment_labels(positions, radii, surface_energy)
    largest = labels == 0
    vz = centre_of_mass_velocity(velocities, radii**3, largest)[2]
    n_initial = len(initial_i)
    broken = broken_contacts(positions, radii, initial_i, initial_j, separation)
    return {
        "broken_contacts": broken,
        "broken_percent": 100.0 * broken / n_initial if n_initial else math.nan,
        "largest_fragment": int(sizes[0]),
        "largest_percent": 100.0 * sizes[0] / len(radii),
        "fragments": int(len(sizes)),
        "coordination": coordination(positions, radii),
        "vz_over_V": vz / velocity if velocity else math.nan,
        "wall_touching": wall_touching(positions, radii),
    }


# --------------------------------------------------------------------------------------------
# Files


def read_lammps_dump(path):
    """Snapshots of a ``dump custom ... id x y z vx vy vz`` text file, sorted by id.

    Returns a list of (step, positions (N, 3), velocities (N, 3)).
    """
    lines = Path(path).read_text().splitlines()
    snapshots = []
    k = 0
    while k < len(lines):
        if not lines[k].startswith("ITEM: TIMESTEP"):
            k += 1
            continue
        step = int(lines[k + 1])
        n = int(lines[k + 3])
        header = lines[k + 8].split()[2:]
        if lines[k + 8].startswith("ITEM: ATOMS") is False:
            raise ValueError(f"{path}: no 'ITEM: ATOMS' line where expected (line {k + 9})")
        rows = lines[k + 9:k + 9 + n]
        if len(rows) < n:
            break  # a snapshot cut short (the run was stopped while writing it)
        table = np.array(" ".join(rows).split(), dtype=np.float64).reshape(n, len(header))
        col = {name: c for c, name in enumerate(header)}
        table = table[np.argsort(table[:, col["id"]], kind="stable")]
        positions = table[:, [col["x"], col["y"], col["z"]]]
        velocities = table[:, [col["vx"], col["vy"], col["vz"]]]
        snapshots.append((step, np.ascontiguousarray(positions), np.ascontiguousarray(velocities)))
        k += 9 + n
    return snapshots


def read_lammps_data_atoms(path):
    """Positions (N, 3) and radii (N,) of the ``Atoms # sphere`` section of a data file, by id."""
    lines = Path(path).read_text().splitlines()
    start = next(k for k, line in enumerate(lines) if line.startswith("Atoms")) + 1
    rows = []
    for line in lines[start:]:
        words = line.split()
        if not words:
            if rows:
                break
            continue
        rows.append([float(w) for w in words[:7]])
    table = np.array(rows)
    table = table[np.argsort(table[:, 0], kind="stable")]
    return np.ascontiguousarray(table[:, 4:7]), 0.5 * table[:, 2]


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _atomic_savez(path: Path, **arrays) -> None:
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, **arrays)
    os.replace(tmp, path)


def _key(payload: dict) -> str:
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:16]


def _file_digest(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def agglodem_provenance() -> dict:
    """Where the agglodem that runs comes from: its folder and a digest of its .py sources."""
    import agglodem

    package = Path(agglodem.__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        digest.update(str(path.relative_to(package)).encode())
        digest.update(path.read_bytes())
    return {"package": str(package), "source_digest": digest.hexdigest()[:16]}


# --------------------------------------------------------------------------------------------
# The common start


def start_state(agglomerate, case: Case, directory: Path):
    """Write the LAMMPS data file for `case` and return (positions, radii) as LAMMPS reads them.

    The agglomerate is numbered along a Z-order curve (as the throughput benchmark), centred on
    its mean, and lifted so that its lowest surface is GAP above z = 0; agglodem starts from the
    positions read back from the data file, so both codes start from the same bits.
    """
    from lammps_runner import load_agglomerate_txt, write_lammps_case
    from agglodem.neighbours.ordering import spatial_order

    x, r = load_agglomerate_txt(agglomerate)
    order = spatial_order(x)
    x, r = x[order], r[order]
    x = x - x.mean(axis=0)
    x[:, 2] += GAP - (x[:, 2] - r).min()
    write_lammps_case(directory, x, r, surface_energy=case.surface_energy, velocity=case.velocity,
                      dt=case.dt, n_steps=case.n_steps, density=DENSITY, gap=GAP, gravity=GRAVITY,
                      neighbor_skin=NEIGHBOR_SKIN)
    return read_lammps_data_atoms(directory / "impact.data")


# --------------------------------------------------------------------------------------------
# LAMMPS


LAMMPS_INPUT = "in.comparison"
LAMMPS_DUMP = "snapshots.dump"


def write_lammps_input(directory: Path, case: Case) -> Path:
    """in.impact's model on the data file `impact.data`, a dump every `case.every` steps."""
    script = f"""\
# agglodem/LAMMPS comparison (benchmarks/lammps_comparison.py), case {case.name}:
# shared/reference/lammps/in.impact's coefficients, gravity on, a dump every {case.every} steps.
units       si
atom_style  sphere
atom_modify map array
boundary    m m m
processors  * * 1
comm_modify vel yes
newton      on
read_data   impact.data

pair_style  granular
pair_coeff  * * jkr {YOUNGS_MODULUS!r} {TSUJI_E_PAIR!r} {POISSON_RATIO!r} {case.surface_energy!r} tangential mindlin NULL {X_T!r} {FRICTION!r} damping tsuji
fix wall all wall/gran granular hertz/material {WALL_MODULUS_INPUT!r} {TSUJI_E_WALL!r} {POISSON_RATIO!r} tangential mindlin {WALL_TANGENTIAL_STIFFNESS!r} {X_T!r} {FRICTION!r} damping tsuji zplane 0.0 NULL

neighbor     {NEIGHBOR_SKIN!r} bin
neigh_modify delay 0 every 1 check yes
timestep     {case.dt!r}

velocity all set 0.0 0.0 {-case.velocity!r} units box
fix integ all nve/sphere
fix grav  all gravity {GRAVITY!r} vector 0.0 0.0 -1.0

compute cn   all contact/atom
compute cnav all reduce ave c_cn
thermo_style custom step time ke c_cnav cpu
thermo_modify norm no
thermo       {case.every}

dump snp all custom {case.every} {LAMMPS_DUMP} id x y z vx vy vz
dump_modify snp sort id format float %.17g
run {case.n_steps}
"""
    path = directory / LAMMPS_INPUT
    _atomic_write(path, script)
    return path


def run_lammps_case(agglomerate, case: Case, root: Path, exe=None):
    """LAMMPS's snapshots of `case` (cached): ([(step, x, v)], meta)."""
    from lammps_runner import find_lammps, lammps_version, run_lammps

    directory = root / case.name / "lammps"
    key = _key({"code": "lammps", "agglomerate": _file_digest(agglomerate), "case": case._replace(n_steps=0),
                "version": 1})
    meta_path = directory / "meta.json"
    if meta_path.is_file():
        meta = json.loads(meta_path.read_text())
        if meta.get("key") == key and meta.get("n_steps", -1) >= case.n_steps:
            print(f"# {case.name} LAMMPS: cached ({directory})", flush=True)
            return _lammps_snapshots(directory, case), meta
    exe = exe or find_lammps()
    if exe is None:
        raise SystemExit("no LAMMPS executable found (lmp); install Debian's 'lammps' or pass --exe")
    directory.mkdir(parents=True, exist_ok=True)
    meta_path.unlink(missing_ok=True)
    start_state(agglomerate, case, directory)
    write_lammps_input(directory, case)
    (directory / LAMMPS_DUMP).unlink(missing_ok=True)
    print(f"# {case.name} LAMMPS: running {case.n_steps} steps on 1 rank in {directory}", flush=True)
    result = run_lammps(directory, 1, exe=exe, input_name=LAMMPS_INPUT, timeout=6 * 3600)
    meta = {"key": key, "n_steps": case.n_steps, "loop_time_s": result["loop_time_s"],
            "wall_time_s": result["wall_time_s"], "particle_steps_per_s": result["particle_steps_per_s"],
            "lammps_version": result["lammps_version"] or lammps_version(exe), "n_atoms": result["n_atoms"]}
    _atomic_write(meta_path, json.dumps(meta, indent=1))
    print(f"# {case.name} LAMMPS: {result['loop_time_s']:.1f} s loop time", flush=True)
    return _lammps_snapshots(directory, case), meta


def _lammps_snapshots(directory: Path, case: Case):
    snaps = read_lammps_dump(directory / LAMMPS_DUMP)
    return [s for s in snaps if s[0] <= case.n_steps and s[0] % case.every == 0]


# --------------------------------------------------------------------------------------------
# agglodem


def agglodem_simulation(positions, radii, case: Case):
    """The agglodem Simulation of `case` at step 0 from the given positions (lammps-jkr, 1 thread)."""
    import agglodem
    from agglodem.simulation import DomainBox

    material = agglodem.Material(density=DENSITY, youngs_modulus=YOUNGS_MODULUS, poisson_ratio=POISSON_RATIO,
                                 friction=FRICTION, wall_friction=FRICTION, restitution=TSUJI_E_PAIR,
                                 wall_restitution=TSUJI_E_WALL, surface_energy=case.surface_energy)
    model = dataclasses.replace(agglodem.ContactModel.named("lammps-jkr"), tangential_damping_ratio=X_T)
    velocities = np.zeros_like(positions)
    velocities[:, 2] = -case.velocity
    masses = radii**3
    centre = (masses[:, None] * positions).sum(axis=0) / masses.sum()
    return agglodem.Simulation(positions, radii, velocities, material, dt=case.dt, model=model, threads=1,
                               gravity=True, domain=DomainBox.around((centre[0], centre[1])))


def perturbed(positions, seed: int):
    """positions + U(-1, 1) x PERTURBATION in each coordinate (seed > 0), or the positions (seed 0)."""
    if not seed:
        return positions
    rng = np.random.default_rng(seed)
    return positions + rng.uniform(-1.0, 1.0, positions.shape) * PERTURBATION


def run_agglodem_case(agglomerate, case: Case, root: Path, seed: int = 0):
    """agglodem's snapshots of `case` (cached, resumable): ([(step, x, v, extra)], meta).

    seed > 0 starts from positions perturbed by up to PERTURBATION (see `perturbed`).
    """
    label = "agglodem" if not seed else f"agglodem-perturbed-{seed}"
    directory = root / case.name / label
    key = _key({"code": "agglodem", "agglomerate": _file_digest(agglomerate), "case": case._replace(n_steps=0),
                "seed": seed, "perturbation": PERTURBATION, "version": 1})
    meta_path = directory / "meta.json"
    meta = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
    if meta.get("key") != key:
        meta = {}
        if directory.is_dir():
            for stale in directory.glob("*.npz"):
                stale.unlink()
    provenance = agglodem_provenance()
    if meta.get("n_steps", -1) >= case.n_steps and meta.get("finished"):
        print(f"# {case.name} {label}: cached ({directory})", flush=True)
        if meta.get("source_digest") != provenance["source_digest"]:
            print(f"# warning: cached with agglodem sources {meta.get('source_digest')}, these are "
                  f"{provenance['source_digest']} ({provenance['package']}); delete {directory} to rerun")
        return _agglodem_snapshots(directory, case), meta

    directory.mkdir(parents=True, exist_ok=True)
    start_dir = root / case.name / "start"
    positions, radii = start_state(agglomerate, case, start_dir)
    initial_i, initial_j = touching_pairs(positions, radii)
    initial_keys = initial_i * len(radii) + initial_j
    sim = agglodem_simulation(perturbed(positions, seed), radii, case)
    state_path = directory / "state.npz"
    wall_time, chunk_times = 0.0, []
    if state_path.is_file() and meta:
        with np.load(state_path, allow_pickle=False) as f:
            arrays = {k[2:]: f[k] for k in f.files if k.startswith("a_")}
            scalars = json.loads(str(f["scalars"]))
        sim.restore_state(arrays, scalars)
        wall_time = float(meta.get("wall_time_s", 0.0))
        chunk_times = list(meta.get("chunk_times_s", []))
        print(f"# {case.name} {label}: resuming at step {sim.step}", flush=True)
    else:
        _save_agglodem_snapshot(directory, sim, initial_keys)
    print(f"# {case.name} {label}: running to step {case.n_steps} on 1 thread in {directory} "
          f"(agglodem {provenance['package']}, sources {provenance['source_digest']})", flush=True)
    while sim.step < case.n_steps:
        todo = min(case.every - sim.step % case.every, case.n_steps - sim.step)
        begin = time.perf_counter()
        sim.run_steps(todo)
        chunk_times.append(time.perf_counter() - begin)
        wall_time += chunk_times[-1]
        if sim.step % case.every == 0 or sim.step == case.n_steps:
            _save_agglodem_snapshot(directory, sim, initial_keys)
        arrays, scalars = sim.checkpoint_state()
        _atomic_savez(state_path, scalars=np.array(json.dumps(scalars, default=lambda o: o.item())),
                      **{f"a_{k}": v for k, v in arrays.items()})
        meta = {"key": key, "n_steps": int(sim.step), "finished": False, "wall_time_s": wall_time,
                "chunk_times_s": chunk_times, **provenance}
        _atomic_write(meta_path, json.dumps(meta, indent=1))
        print(f"#   step {sim.step}: {wall_time:.0f} s, {sim.bond_break_events} bond breaks, "
              f"{int(sim.active.sum())} active", flush=True)
    # the first chunk of a fresh process includes numba's compilation (or cache load): the rate
    # leaves it out
    steady = chunk_times[1:]
    steady_steps = sim.step - min(case.every, sim.step)
    meta = {"key": key, "n_steps": int(sim.step), "finished": True, "wall_time_s": wall_time,
            "chunk_times_s": chunk_times,
            "particle_steps_per_s": len(radii) * steady_steps / sum(steady) if steady else math.nan,
            "n_rebuilds": int(sim.n_rebuilds), "active_at_end": int(sim.active.sum()), **provenance}
    _atomic_write(meta_path, json.dumps(meta, indent=1))
    return _agglodem_snapshots(directory, case), meta


def _save_agglodem_snapshot(directory: Path, sim, initial_keys):
    bonds = sim.bonds()
    bonded = bonds["i"] * len(sim.radii) + bonds["j"]
    unbonded = int(np.count_nonzero(~np.isin(initial_keys, bonded)))
    _atomic_savez(directory / f"snap_{sim.step:08d}.npz", step=sim.step, positions=sim.positions,
                  velocities=sim.velocities, bond_break_events=sim.bond_break_events,
                  initial_unbonded=unbonded, active=sim.active)


def _agglodem_snapshots(directory: Path, case: Case):
    snaps = []
    for path in sorted(directory.glob("snap_*.npz")):
        with np.load(path) as f:
            step = int(f["step"])
            if step > case.n_steps or step % case.every:
                continue
            snaps.append((step, f["positions"].copy(), f["velocities"].copy(),
                          {"bond_break_events": int(f["bond_break_events"]),
                           "initial_unbonded": int(f["initial_unbonded"]),
                           "active": int(f["active"].sum())}))
    return snaps


# --------------------------------------------------------------------------------------------
# Comparison


QUANTITIES = ("broken_contacts", "largest_fragment", "coordination", "vz_over_V", "wall_touching")


def measure_runs(case: Case, radii, initial_i, initial_j, runs: dict):
    """{code: [row per snapshot]} for the snapshot lists in `runs` ({code: snapshots})."""
    table = {}
    for code, snaps in runs.items():
        rows = []
        for snap in snaps:
            step, x, v = snap[:3]
            row = {"case": case.name, "code": code, "step": step, "time_us": step * case.dt * 1e6}
            row.update(snapshot_measures(x, v, radii, initial_i, initial_j, case.surface_energy, case.velocity))
            extra = snap[3] if len(snap) > 3 else {}
            row["bond_break_events"] = extra.get("bond_break_events", "")
            row["initial_bonds_unbonded"] = extra.get("initial_unbonded", "")
            rows.append(row)
        table[code] = rows
    return table


def _percent(ours, theirs):
    return 100.0 * (ours - theirs) / theirs if theirs else math.nan


def agreement(table: dict, code: str, reference: str = "lammps", n_initial: int = 1, n: int = 1):
    """Differences of `code` from `reference` at the last common snapshot and their maxima over time.

    Per cent of the reference's value for broken contacts and coordination, per cent of N for the
    largest fragment, per cent of V for v_z/V.
    """
    ref = {row["step"]: row for row in table[reference]}
    rows = [(ref[row["step"]], row) for row in table[code] if row["step"] in ref]
    if not rows:
        return {}

    def diffs(r, o):
        return {
            "broken_percent_of_value": _percent(o["broken_contacts"], r["broken_contacts"]),
            "broken_percent_of_contacts": 100.0 * (o["broken_contacts"] - r["broken_contacts"]) / n_initial,
            "largest_percent_of_N": 100.0 * (o["largest_fragment"] - r["largest_fragment"]) / n,
            "coordination_percent": _percent(o["coordination"], r["coordination"]),
            "vz_percent_of_V": 100.0 * (o["vz_over_V"] - r["vz_over_V"]),
        }

    last = diffs(*rows[-1])
    # maxima after the first 10 µs (earlier the reference values are near zero)
    later = [diffs(r, o) for r, o in rows if r["time_us"] >= 10.0] or [last]
    worst = {}
    for k in last:
        values = [abs(d[k]) for d in later if not math.isnan(d[k])]
        worst[k] = max(values) if values else math.nan
    return {"at_end": last, "max_abs_after_10us": worst, "end_step": rows[-1][0]["step"]}


def print_table(case: Case, table: dict, file=sys.stdout):
    codes = list(table)
    by_step = {code: {row["step"]: row for row in rows} for code, rows in table.items()}
    steps = sorted(set.intersection(*(set(s) for s in by_step.values())))
    short = {"lammps": "L", "agglodem": "A"}
    names = [short.get(c, "P" + c.rsplit("-", 1)[-1]) for c in codes]
    print(f"\n## {case.name}: gamma = {case.surface_energy:g} J/m^2, V = {case.velocity:g} m/s, "
          f"dt = {case.dt:g} s; codes: " + ", ".join(f"{n} = {c}" for n, c in zip(names, codes)), file=file)
    head = ["t_us"]
    for q, w in (("broken", 6), ("largest", 6), ("coord", 6), ("vz/V", 7), ("wall", 4)):
        head += [f"{q}_{n}".rjust(w + 2) for n in names]
    head += ["events_A", "unbonded_A"]
    print(" ".join(head), file=file)
    for step in steps:
        rows = [by_step[c][step] for c in codes]
        cells = [f"{rows[0]['time_us']:6.1f}"]
        cells += [f"{r['broken_contacts']:8d}" for r in rows]
        cells += [f"{r['largest_fragment']:9d}" for r in rows]
        cells += [f"{r['coordination']:9.3f}" for r in rows]
        cells += [f"{r['vz_over_V']:8.4f}" for r in rows]
        cells += [f"{r['wall_touching']:7d}" for r in rows]
        a = by_step.get("agglodem", {}).get(step, {})
        cells += [f"{a.get('bond_break_events', ''):>8}", f"{a.get('initial_bonds_unbonded', ''):>10}"]
        print(" ".join(cells), file=file)


def write_csvs(output: Path, tables: dict):
    """measures.csv (tidy) and comparison.csv (codes side by side, differences from LAMMPS)."""
    rows = [row for table in tables.values() for code_rows in table.values() for row in code_rows]
    if not rows:
        return
    fields = list(rows[0])
    with open(output / "measures.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
    wide = []
    for case_name, table in tables.items():
        lmp = {row["step"]: row for row in table.get("lammps", [])}
        for code, code_rows in table.items():
            if code == "lammps":
                continue
            for row in code_rows:
                ref = lmp.get(row["step"])
                if ref is None:
                    continue
                out = {"case": case_name, "code": code, "step": row["step"], "time_us": row["time_us"]}
                for q in QUANTITIES:
                    out[f"{q}_lammps"] = ref[q]
                    out[f"{q}_code"] = row[q]
                    out[f"{q}_difference"] = row[q] - ref[q]
                out["bond_break_events"] = row["bond_break_events"]
                out["initial_bonds_unbonded"] = row["initial_bonds_unbonded"]
                wide.append(out)
    if wide:
        names = []
        for row in wide:
            names += [k for k in row if k not in names]
        with open(output / "comparison.csv", "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=names)
            writer.writeheader()
            writer.writerows(wide)


def plot_case(case: Case, table: dict, n_initial: int, path: Path):
    """One panel per quantity, every code, fixed axes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    styles = {"lammps": dict(color="black", lw=2.0, label="LAMMPS 29Sep2021"),
              "agglodem": dict(color="tab:red", lw=1.5, ls="--", marker="o", ms=3, label="agglodem (lammps-jkr)")}
    fig, axes = plt.subplots(3, 2, figsize=(10, 10), sharex=True)
    panels = [
        ("broken_percent", "broken initial contacts [% of initial]"),
        ("largest_percent", "largest fragment [% of primaries]"),
        ("coordination", "coordination number [-]"),
        ("vz_over_V", "largest fragment $v_z/V$ [-]"),
    ]
    for ax, (q, ylabel) in zip(axes.flat, panels):
        for code, rows in table.items():
            style = styles.get(code, dict(color="tab:blue", lw=1.0, ls=":",
                                          label=f"agglodem, start moved by ≤ {PERTURBATION:g} m"))
            if code.startswith("agglodem-perturbed") and code != f"agglodem-perturbed-1":
                style = {**style, "label": None}
            t = [row["time_us"] for row in rows]
            ax.plot(t, [row[q] for row in rows], **style)
        if q == "broken_percent" and "agglodem" in table:
            rows = table["agglodem"]
            ax.plot([row["time_us"] for row in rows],
                    [100.0 * row["bond_break_events"] / n_initial for row in rows],
                    color="tab:gray", lw=1.0, label="agglodem bond-break events")
        ax.set_ylim(*PLOT_LIMITS[q])
        ax.set_xlim(0.0, case.duration * 1e6)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    # differences: agglodem - LAMMPS beside a perturbed agglodem - agglodem (the rounding yardstick)
    differences = [("broken_contacts", 1.0, "broken_difference", "Δ broken initial contacts [contacts]"),
                   ("vz_over_V", 100.0, "vz_difference_percent", "Δ $v_z/V$ of the largest fragment [% of V]")]
    for ax, (q, scale, limits, ylabel) in zip(axes[2], differences):
        pairs = [("agglodem", "lammps", dict(color="tab:red", lw=1.5, ls="--", marker="o", ms=3,
                                             label="agglodem − LAMMPS"))]
        pairs += [(code, "agglodem", dict(color="tab:blue", lw=1.0, ls=":", marker="s", ms=2,
                                          label="perturbed agglodem − agglodem" if code.endswith("-1") else None))
                  for code in table if code.startswith("agglodem-perturbed")]
        for code, reference, style in pairs:
            if code not in table or reference not in table:
                continue
            ref = {row["step"]: row for row in table[reference]}
            rows = [row for row in table[code] if row["step"] in ref]
            ax.plot([row["time_us"] for row in rows], [scale * (row[q] - ref[row["step"]][q]) for row in rows],
                    **style)
        ax.axhline(0.0, color="black", lw=0.5)
        ax.set_ylim(*PLOT_LIMITS[limits])
        ax.set_xlim(0.0, case.duration * 1e6)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8, loc="upper left")
    axes[2, 0].legend(fontsize=8, loc="lower left")
    for ax in axes[2]:
        ax.set_xlabel("time [µs]")
    fig.suptitle(f"5000-primary agglomerate on a wall, γ = {case.surface_energy:g} J/m², "
                 f"V = {case.velocity:g} m/s, dt = {case.dt * 1e9:g} ns: LAMMPS and agglodem, same model")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agglomerate", default=str(SHARED_AGGLOMERATE))
    parser.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    parser.add_argument("--perturb", type=int, default=1,
                        help="agglodem runs from perturbed starts per case (the rounding yardstick)")
    parser.add_argument("--output", default=str(REPO / "runs" / "lammps-comparison"))
    parser.add_argument("--figures", default=str(REPO / "docs" / "figures"))
    parser.add_argument("--exe", default=None, help="LAMMPS executable (default: lmp on PATH)")
    parser.add_argument("--analyse-only", action="store_true",
                        help="run nothing: compare the runs already cached (partial ones included)")
    args = parser.parse_args(argv)

    output = Path(args.output)
    output.mkdir(parents=True, exist_ok=True)
    tables, summary = {}, {}
    for name in args.cases:
        case = CASES[name]
        positions, radii = start_state(args.agglomerate, case, output / name / "start")
        initial_i, initial_j = touching_pairs(positions, radii)
        runs, metas = {}, {}
        if args.analyse_only:
            lmp_dir = output / name / "lammps"
            if (lmp_dir / LAMMPS_DUMP).is_file():
                runs["lammps"] = _lammps_snapshots(lmp_dir, case)
            for label in ["agglodem"] + [f"agglodem-perturbed-{s}" for s in range(1, args.perturb + 1)]:
                if (output / name / label).is_dir():
                    runs[label] = _agglodem_snapshots(output / name / label, case)
                    meta_path = output / name / label / "meta.json"
                    metas[label] = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
            meta_path = lmp_dir / "meta.json"
            metas["lammps"] = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
        else:
            runs["lammps"], metas["lammps"] = run_lammps_case(args.agglomerate, case, output, exe=args.exe)
            runs["agglodem"], metas["agglodem"] = run_agglodem_case(args.agglomerate, case, output)
            for seed in range(1, args.perturb + 1):
                label = f"agglodem-perturbed-{seed}"
                runs[label], metas[label] = run_agglodem_case(args.agglomerate, case, output, seed=seed)
        runs = {code: snaps for code, snaps in runs.items() if snaps}
        table = measure_runs(case, radii, initial_i, initial_j, runs)
        tables[name] = table
        print_table(case, table)
        n_initial = len(initial_i)
        case_summary = {"case": case._asdict(), "n_primaries": len(radii), "initial_contacts": n_initial,
                        "break_separation_m": float(break_separation(radii[0], radii[0], case.surface_energy)),
                        "runs": metas, "agreement": {}}
        for code in table:
            if code != "lammps" and "lammps" in table:
                case_summary["agreement"][f"{code} - lammps"] = agreement(table, code, "lammps", n_initial,
                                                                          len(radii))
            if code.startswith("agglodem-perturbed") and "agglodem" in table:
                case_summary["agreement"][f"{code} - agglodem"] = agreement(table, code, "agglodem", n_initial,
                                                                            len(radii))
        summary[name] = case_summary
        print(f"# {n_initial} initial contacts, |alpha_b| = {case_summary['break_separation_m']:.4e} m")
        for pair, a in case_summary["agreement"].items():
            if not a:
                continue
            print(f"# {pair} at step {a['end_step']}: "
                  + ", ".join(f"{k} {v:+.2f}" for k, v in a["at_end"].items())
                  + "; max |.| after 10 us: " + ", ".join(f"{v:.2f}" for v in a["max_abs_after_10us"].values()))
        for code, meta in metas.items():
            seconds = meta.get("loop_time_s", meta.get("wall_time_s"))
            if seconds is not None:
                print(f"# {code}: {seconds:.1f} s for {meta.get('n_steps')} steps")
        if table:
            plot_case(case, table, n_initial, Path(args.figures) / f"lammps_comparison_{name}.png")
    write_csvs(output, tables)
    _atomic_write(output / "runs.json", json.dumps(summary, indent=1, default=float))
    print(f"# wrote {output / 'measures.csv'}, {output / 'comparison.csv'}, {output / 'runs.json'}; "
          f"figures in {args.figures}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
