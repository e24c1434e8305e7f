"""Helpers shared by tests (importable: tests/ is on pytest's pythonpath)."""

import numpy as np


def touching_chain(n, radius=2.5e-6, squeeze=1e-9):
    """n spheres on the x axis, each pair overlapping by `squeeze` [m]."""
    x = np.zeros((n, 3))
    x[:, 0] = np.arange(n) * (2 * radius - squeeze)
    return x, np.full(n, radius)
