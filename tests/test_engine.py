"""Engine mechanics: neighbour list, history carry-over, input checks, failure reports."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from agglodem.errors import InputError, NumericalInstabilityError
from agglodem.neighbours.verlet import candidate_pairs, merge_history, particle_pair_index
from agglodem.physics.materials import Material
from agglodem.simulation import DomainBox, Simulation
from agglodem.physics.contact.history import BONDED, BREAKS, FT_X, N_FLOAT, N_INT
from support import touching_chain


def test_neighbour_list_matches_brute_force_for_polydisperse_spheres():
    rng = np.random.default_rng(3)
    n = 700
    x = rng.uniform(0.0, 40e-6, (n, 3))
    r = rng.uniform(1.5e-6, 3e-6, n)
    active = rng.random(n) > 0.05
    skin = 0.3e-6
    pi, pj = candidate_pairs(x, r, active, skin)
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
    cut = r[:, None] + r[None, :] + skin
    ii, jj = np.nonzero(np.triu(d < cut, k=1) & active[:, None] & active[None, :])
    assert np.array_equal(pi, ii) and np.array_equal(pj, jj)  # same pairs, same (i, j) order


def test_neighbour_list_matches_brute_force_with_many_small_spheres_per_cell():
    # cells are sized by the largest sphere: small ones crowd a cell (room for each cell's checks)
    rng = np.random.default_rng(5)
    n = 900
    x = rng.uniform(0.0, 25e-6, (n, 3))
    r = np.where(rng.random(n) < 0.03, 3e-6, rng.uniform(0.2e-6, 0.6e-6, n))
    skin = 0.1e-6
    pi, pj = candidate_pairs(x, r, np.ones(n, bool), skin)
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
    ii, jj = np.nonzero(np.triu(d < r[:, None] + r[None, :] + skin, k=1))
    assert pi.size > 0
    assert np.array_equal(pi, ii) and np.array_equal(pj, jj)


def test_neighbour_list_handles_particles_spread_over_a_millimetre():
    # fragments fly far apart: a dense cell grid would need ~1e7 cells
    rng = np.random.default_rng(4)
    x = np.concatenate([rng.uniform(0, 30e-6, (300, 3)), rng.uniform(0, 1e-3, (50, 3))])
    r = np.full(len(x), 2.5e-6)
    pi, pj = candidate_pairs(x, r, np.ones(len(x), bool), 0.25e-6)
    ref = np.array(sorted(cKDTree(x).query_pairs(5.25e-6)))
    assert np.array_equal(np.stack([pi, pj], axis=1), ref)


def test_merge_keeps_a_bonded_pair_beyond_the_skin_and_drops_stale_pairs():
    n = 4
    old_i, old_j = np.array([0, 1, 2]), np.array([1, 2, 3])
    hf = np.zeros((3, N_FLOAT))
    hi = np.zeros((3, N_INT), dtype=np.int64)
    hi[0, BONDED] = 1
    hf[0, FT_X] = 1.5e-7
    hi[2, BREAKS] = 2  # an unbonded pair that broke twice and is now far away
    new_i, new_j = np.array([1]), np.array([2])
    pi, pj, hf2, hi2, dropped = merge_history(n, new_i, new_j, old_i, old_j, hf, hi)
    assert list(zip(pi, pj)) == [(0, 1), (1, 2)]
    assert hi2[0, BONDED] == 1 and hf2[0, FT_X] == 1.5e-7
    assert dropped == 2  # break events of the dropped row are handed back for the total


def test_merge_counts_the_breaks_of_every_dropped_row_and_starts_new_pairs_without_history():
    n = 5
    # old rows: kept (bonded), dropped before a kept key, carried as a candidate, dropped at the end
    old_i, old_j = np.array([0, 0, 1, 3]), np.array([1, 2, 2, 4])
    hf = np.full((4, N_FLOAT), 7.0)
    hi = np.zeros((4, N_INT), dtype=np.int64)
    hi[0, BONDED] = 1
    hi[1, BREAKS] = 1
    hi[2, BREAKS] = 5
    hi[3, BREAKS] = 3
    new_i, new_j = np.array([1, 1, 2]), np.array([2, 3, 4])
    pi, pj, hf2, hi2, dropped = merge_history(n, new_i, new_j, old_i, old_j, hf, hi)
    assert list(zip(pi, pj)) == [(0, 1), (1, 2), (1, 3), (2, 4)]
    assert np.all(hf2[:2] == 7.0) and hi2[0, BONDED] == 1 and hi2[1, BREAKS] == 5
    assert np.all(hf2[2:] == 0.0) and np.all(hi2[2:] == 0)  # new pairs: no history
    assert dropped == 1 + 3


def test_pair_index_lists_each_particles_pairs_in_ascending_order():
    pi, pj = np.array([0, 0, 1, 2]), np.array([1, 3, 3, 3])
    start, entries = particle_pair_index(4, pi, pj)
    assert list(entries[start[3]:start[4]]) == [-2, -3, -4]  # particle 3 is j in pairs 1, 2, 3
    assert list(entries[start[0]:start[1]]) == [0, 1]


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        ({"youngs_modulus": -1.0}, "youngs_modulus"),
        ({"density": 0.0}, "density"),
        ({"poisson_ratio": 0.5}, "poisson_ratio"),
        ({"surface_energy": -1e-3}, "surface_energy"),
        ({"restitution": 0.0}, "restitution"),
        ({"restitution": 1.2}, "restitution"),
        ({"friction": -0.1}, "friction"),
        ({"wall_poisson_ratio": -0.1}, "wall_poisson_ratio"),
    ],
)
def test_material_rejects_unphysical_values_naming_the_field(kwargs, fragment):
    with pytest.raises(InputError, match=fragment):
        Material(**kwargs)


def test_time_step_above_rayleigh_time_is_refused_with_the_limit(material):
    x, r = touching_chain(2)
    with pytest.raises(InputError, match="Rayleigh time"):
        Simulation(x, r, np.zeros((2, 3)), material, dt=1e-7)


@pytest.mark.parametrize("bad", ["shape", "nan", "radius"])
def test_bad_arrays_are_refused(material, bad):
    x, r = touching_chain(3)
    v = np.zeros((3, 3))
    if bad == "shape":
        v = np.zeros((2, 3))
    elif bad == "nan":
        x[1, 2] = np.nan
    else:
        r[0] = -1.0
    with pytest.raises(InputError):
        Simulation(x, r, v, material)


def test_non_finite_state_stops_the_run_naming_step_and_particle(material):
    x, r = touching_chain(3, squeeze=1e-8)
    sim = Simulation(x, r, np.zeros((3, 3)), material.with_surface_energy(0.02), gravity=False, dt=1e-9)
    sim.run_steps(5)
    sim.velocities[1, 0] = np.inf
    with pytest.raises(NumericalInstabilityError, match=r"step 6 .*particle") as info:
        sim.run_steps(10)
    assert info.value.step == 6


def test_particles_leaving_the_domain_are_recorded_and_stop_interacting(material):
    x = np.array([[0.0, 0.0, 10e-6], [0.0, 0.0, 30e-6]])
    v = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 5.0]])
    sim = Simulation(x, np.full(2, 2.5e-6), v, material, gravity=False, wall=False, dt=5e-9,
                     domain=DomainBox.around((0.0, 0.0), half_width=50e-6, height=40e-6))
    sim.run(4e-6)  # 20 um at 5 m/s: the second sphere crosses z = 40 um
    assert not sim.active[1] and sim.active[0]
    assert sim.exit_velocity[1, 2] == pytest.approx(5.0, rel=1e-12)  # no force acted on it
    frozen = sim.positions[1].copy()
    sim.run(1e-6)
    assert np.array_equal(sim.positions[1], frozen)
    # the exit is taken at the step it happens (checked every step, not at list rebuilds)
    z, steps = 30e-6, 0
    while z <= 40e-6:
        z += 5e-9 * 5.0
        steps += 1
    assert sim.exit_step[1] == steps


def _loose_cluster(n=60, seed=5, spacing=4.99e-6):
    """Spheres of 2.5 um on a jittered cubic lattice (default spacing: all neighbours touch)."""
    rng = np.random.default_rng(seed)
    side = int(np.ceil(n ** (1 / 3)))
    grid = np.stack(np.meshgrid(*[np.arange(side)] * 3, indexing="ij"), -1).reshape(-1, 3)[:n]
    x = grid * spacing + rng.uniform(-5e-9, 5e-9, (n, 3))
    v = rng.normal(0.0, 0.05, (n, 3))
    return x, np.full(n, 2.5e-6), v


def test_results_do_not_depend_on_the_verlet_skin():
    # listed pairs out of contact add exact zeros, and history is kept for every contact:
    # the skin changes the cost, never the trajectory
    x, r, v = _loose_cluster()
    runs = []
    for skin in (0.05e-6, 0.25e-6, 1.5e-6):
        sim = Simulation(x, r, v, Material(surface_energy=0.02), wall=False, gravity=False, dt=1e-9, skin=skin)
        sim.run_steps(3000)
        runs.append(sim)
    assert runs[0].n_rebuilds > runs[2].n_rebuilds > 0
    for other in runs[1:]:
        assert np.array_equal(runs[0].positions, other.positions)
        assert np.array_equal(runs[0].angular_velocities, other.angular_velocities)


def test_a_cluster_flying_as_a_whole_needs_no_list_rebuild():
    # the rebuild test is on displacements relative to a common vector: ~2 m/s for 3 us
    # moves every sphere about 12 skins (0.2 R), but no pair closes
    x, r, _ = _loose_cluster(spacing=5.3e-6)  # no contacts: no relative motion
    v = np.tile([1.2, -0.4, 1.5], (len(r), 1))
    sim = Simulation(x, r, v, Material(surface_energy=0.0), wall=False, gravity=False, dt=1e-9)
    builds = sim.n_rebuilds
    sim.run_steps(3000)
    assert sim.n_rebuilds == builds
    assert np.allclose(sim.positions - x, v * 3e-6, rtol=0, atol=1e-15)


def test_wall_force_is_the_reaction_of_the_wall_contacts(material):
    # a sphere resting on the wall under gravity: after the bounce has damped, F_wall = m g
    r = 2.5e-6
    sim = Simulation([[0.0, 0.0, r]], [r], [[0.0, 0.0, 0.0]], material, dt=5e-9)
    sim.run(2e-5)
    assert sim.wall_force()[2] == pytest.approx(-sim.masses[0] * 9.81, rel=1e-3)


@pytest.mark.parametrize("cached", [False, True, None])
def test_a_run_with_a_progress_bar_says_once_when_it_compiles_the_engine(material, monkeypatch, capsys, cached):
    import agglodem.simulation as simulation

    monkeypatch.setattr(simulation, "engine_cached", lambda: cached)
    monkeypatch.setattr(simulation, "_compile_notice_given", False)
    x, r = touching_chain(3)
    sim = Simulation(x, r, np.zeros((3, 3)), material.with_surface_energy(0.02), gravity=False, dt=1e-9)
    sim.run_steps(2, progress=True)
    sim.run_steps(2, progress=True)
    said = capsys.readouterr().err.count("compiling the engine (first run only")
    assert said == (1 if cached is False else 0)


def test_engine_cached_reads_numbas_cache_index():
    from agglodem.simulation import engine_cached

    assert engine_cached() in (True, False)  # the numba release the project pins has these internals
