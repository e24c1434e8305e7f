"""The Z-order numbering of particles, and that renumbering changes only the summation order."""

import numpy as np
import pytest

from agglodem.neighbours.ordering import spatial_order
from agglodem.physics.materials import Material
from agglodem.simulation import Simulation
from support import touching_chain


def test_spatial_order_is_a_permutation_that_brings_neighbours_together():
    rng = np.random.default_rng(0)
    x = rng.uniform(0.0, 1e-4, (4000, 3))
    order = spatial_order(x)
    assert np.array_equal(np.sort(order), np.arange(len(x)))
    step_random = np.linalg.norm(np.diff(x, axis=0), axis=1).mean()
    step_ordered = np.linalg.norm(np.diff(x[order], axis=0), axis=1).mean()
    # along a Z-order curve successive points are ~N^(-1/3) of the box apart, in random order ~0.66 box
    assert step_ordered < 0.25 * step_random


def test_spatial_order_follows_the_z_curve_on_a_grid_and_keeps_ties_in_order():
    # the 8 corners of a cube: Z-order is x fastest, then y, then z
    corners = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], dtype=float)
    shuffled = corners[::-1].copy()
    assert np.array_equal(shuffled[spatial_order(shuffled)], corners)
    same = np.zeros((5, 3))
    assert np.array_equal(spatial_order(same), np.arange(5))
    with pytest.raises(ValueError):
        spatial_order(np.zeros((4, 2)))


def test_renumbered_particles_follow_the_same_trajectory_up_to_rounding():
    # Renumbering swaps i and j in some pairs (forces mirror exactly) and reorders the
    # per-particle sums: trajectories agree to rounding, not necessarily bit for bit.
    x, r = touching_chain(12)
    rng = np.random.default_rng(1)
    v = rng.normal(0.0, 0.05, x.shape)
    perm = rng.permutation(len(r))
    material = Material(surface_energy=0.02)
    a = Simulation(x, r, v, material, wall=False, gravity=False, dt=1e-9)
    b = Simulation(x[perm], r[perm], v[perm], material, wall=False, gravity=False, dt=1e-9)
    a.run_steps(3000)
    b.run_steps(3000)
    scale = np.abs(a.velocities).max()
    assert np.allclose(a.positions[perm], b.positions, rtol=0, atol=1e-12 * np.abs(x).max() + 1e-18)
    assert np.allclose(a.velocities[perm], b.velocities, rtol=0, atol=1e-9 * scale)
    assert a.bond_break_events == b.bond_break_events
