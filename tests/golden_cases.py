"""Golden cases: small builds and impacts whose exact results are pinned in tests/data/golden/.

They pin the default model's answers bit for bit, so that a redesign of the engine
(the contact-model slots, walls as data, the settings schema) can show it changed
nothing. `tests/test_golden.py` reruns every case and compares each array with
`np.array_equal`; the files were written by

    python tests/golden_cases.py write

at the commit named in tests/data/golden/provenance.json. Regenerate them only in a
commit that changes results on purpose, and say why in its message.

Cases (60 primaries of 5 um, seeds fixed):
  build_*       the paper's preparation at gamma = 0.02 and 1e-5 J/m^2 (SPEC 7)
  impact_*      normal impacts from those agglomerates (SPEC 8): gamma = 0.02 at 1 m/s with
                a random rotation, gamma = 1e-5 at 5 m/s (particles leave, bonds break)
  option_*      the gamma = 0.02 impact with each contact option set away from its default
  adhesive_wall the gamma = 0.02 impact on a wall of surface energy 0.02 J/m^2
  polydisperse  a loose cluster of unequal spheres dropped on the wall (per-contact constants)
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

GOLDEN_DIR = Path(__file__).parent / "data" / "golden"
N_PARTICLES = 60
BUILD_SEED = 11
BUILD_GAMMAS = (0.02, 1e-5)
#: (name, gamma, V [m/s], rotation seed, end time after release [s])
IMPACTS = (("impact_g0.02_v1", 0.02, 1.0, 1, 25e-6), ("impact_g1e-05_v5", 1e-5, 5.0, None, 15e-6))
OPTION_CASES = (
    ("option_pull_off_particle", {"pull_off_radius": "particle"}),
    ("option_break_max_tension", {"bond_break": "max_tension"}),
    ("option_slide_during_peeling", {"slide_during_peeling": True}),
    ("option_continuous_limit", {"continuous_sliding_limit": True}),
    ("option_damping_hertz", {"normal_damping_stiffness": "hertz"}),
    ("option_torque_arm_radius", {"torque_arm": "radius"}),
)
OPTION_END_TIME_S = 10e-6
#: Summary fields that are timings or versions, not results.
NOT_RESULTS = {"wall_time_s", "particle_steps_per_s", "agglodem_version"}


def agglomerate_path(gamma):
    return GOLDEN_DIR / f"build_g{gamma:g}.h5"


def build_cases():
    """{name: Agglomerate} built now, as the golden build files hold them."""
    import agglodem

    aggs = agglodem.build_agglomerate(N_PARTICLES, surface_energy=list(BUILD_GAMMAS), seed=BUILD_SEED)
    return {agglomerate_path(a.surface_energy).stem: a for a in aggs}


def _impact_arrays(agglomerate, velocity, rotation_seed, end_time):
    """(final state arrays, results) of an impact run in memory."""
    from agglodem.setups.impact import ImpactRun, ImpactSettings

    run = ImpactRun(agglomerate, ImpactSettings(velocity=velocity, rotation_seed=rotation_seed,
                                                end_time=end_time, early_stop=False))
    result = run.run()
    arrays, scalars = run.sim.checkpoint_state()
    for key, values in result.timeseries.items():
        arrays[f"series/{key}"] = values
    summary = {k: v for k, v in result.summary.items() if k not in NOT_RESULTS}
    return arrays, {"summary": summary, "scalars": scalars}


def _polydisperse():
    import agglodem

    rng = np.random.default_rng(5)
    n = 24
    radii = 2.5e-6 * rng.uniform(0.6, 1.4, n)
    # a loose column of spheres, neighbours touching, falling onto the wall with spin
    x = np.zeros((n, 3))
    x[:, 0] = rng.uniform(-1e-6, 1e-6, n)
    x[:, 1] = rng.uniform(-1e-6, 1e-6, n)
    x[0, 2] = radii[0] + 0.05e-6
    for k in range(1, n):
        x[k, 2] = x[k - 1, 2] + 0.999 * (radii[k - 1] + radii[k])
    v = np.zeros((n, 3))
    v[:, 2] = -0.5
    v[:, 0] = rng.normal(0, 0.05, n)
    w = rng.normal(0, 2e4, (n, 3))
    sim = agglodem.Simulation(x, radii, v, agglodem.Material(surface_energy=0.01), angular_velocities=w,
                              dt=2e-9)
    sim.run_steps(6000)
    arrays, scalars = sim.checkpoint_state()
    return arrays, {"scalars": scalars}


def impact_cases():
    """{name: (arrays, results)} for every impact-like case, computed now from the golden builds."""
    import agglodem

    aggs = {g: agglodem.load_agglomerate(agglomerate_path(g)) for g in BUILD_GAMMAS}
    out = {}
    for name, gamma, velocity, rotation_seed, end_time in IMPACTS:
        out[name] = _impact_arrays(aggs[gamma], velocity, rotation_seed, end_time)
    base = aggs[0.02]
    for name, change in OPTION_CASES:
        model = dataclasses.replace(base.model, options=dataclasses.replace(base.options, **change))
        agg = dataclasses.replace(base, model=model)
        out[name] = _impact_arrays(agg, 1.0, 1, OPTION_END_TIME_S)
    wall = dataclasses.replace(base, material=dataclasses.replace(base.material, wall_surface_energy=0.02))
    out["adhesive_wall"] = _impact_arrays(wall, 1.0, 1, OPTION_END_TIME_S)
    out["polydisperse"] = _polydisperse()
    return out


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def write():
    import subprocess

    import numba

    import agglodem

    GOLDEN_DIR.mkdir(parents=True, exist_ok=True)
    for name, agg in build_cases().items():
        agg.save(GOLDEN_DIR / f"{name}.h5")
    for name, (arrays, results) in impact_cases().items():
        np.savez_compressed(GOLDEN_DIR / f"{name}.npz", **arrays)
        (GOLDEN_DIR / f"{name}.json").write_text(json.dumps(_jsonable(results), indent=1, sort_keys=True) + "\n")
    root = Path(__file__).resolve().parents[1]
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True).stdout.strip()
    dirty = bool(subprocess.run(["git", "status", "--porcelain", "src"], cwd=root, capture_output=True,
                                text=True).stdout.strip())
    provenance = {"commit": commit, "src_modified": dirty, "command": "python tests/golden_cases.py write",
                  "agglodem": agglodem.__version__, "numpy": np.__version__, "numba": numba.__version__,
                  "python": sys.version.split()[0]}
    # why the files were regenerated, commit by commit: kept, and the new reason is added by hand
    old = GOLDEN_DIR / "provenance.json"
    provenance["history"] = json.loads(old.read_text()).get("history", []) if old.exists() else []
    (GOLDEN_DIR / "provenance.json").write_text(json.dumps(provenance, indent=1) + "\n")


if __name__ == "__main__":
    if sys.argv[1:] != ["write"]:
        sys.exit("usage: python tests/golden_cases.py write")
    write()
