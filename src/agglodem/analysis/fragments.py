"""Fragments: connected components of the bond graph and their properties (docs/model.md#measurements, #regimes).

A fragment is a connected component of the graph whose edges are the bonded pairs,
stretched bonds (-alpha_F <= alpha < 0) included; a primary particle is a fragment of
size 1 and the largest fragment is the parent (docs/model.md#measurements). Labels are canonical: 0 is
the largest fragment, then sizes decrease, and fragments of equal size are ordered by
their smallest member index, so the same partition always gets the same labels.

Everything here reads state arrays: vectorised numpy, and a compiled union-find for the
components (scipy's graph routines cost most of a sample at 5000 particles).
"""

from typing import NamedTuple

import numpy as np
import pandas as pd
from numba import njit

from agglodem._jit import JIT
from agglodem.errors import InputError

GRAVITY = 9.81
"""Magnitude of the gravitational acceleration g [m/s^2] (docs/model.md#conventions)."""


def fragment_labels(n_particles, bond_i, bond_j):
    """Canonical fragment label of each particle (docs/model.md#measurements).

    n_particles: N; bond_i, bond_j: (B,) int indices of the bonded pairs.
    Returns (N,) int64 labels: 0 for the largest fragment, then by decreasing size,
    ties broken by the smallest member index.
    """
    bond_i, bond_j = _bond_arrays(n_particles, bond_i, bond_j)
    n_fragments, raw = _components_by_first_member(n_particles, bond_i, bond_j)
    sizes = np.bincount(raw, minlength=n_fragments)
    # raw ids are numbered in order of each fragment's smallest member: a stable sort by
    # decreasing size leaves equal sizes in that order
    order = np.argsort(-sizes, kind="stable")
    rank = np.empty(n_fragments, dtype=np.int64)
    rank[order] = np.arange(n_fragments, dtype=np.int64)
    return rank[raw]


@njit(**JIT)
def _components_by_first_member(n_particles, bond_i, bond_j):
    """Connected components by union-find: (count, (N,) ids numbered by smallest member)."""
    parent = np.arange(n_particles)
    for b in range(bond_i.shape[0]):
        ri = bond_i[b]
        while parent[ri] != ri:
            parent[ri] = parent[parent[ri]]  # path halving
            ri = parent[ri]
        rj = bond_j[b]
        while parent[rj] != rj:
            parent[rj] = parent[parent[rj]]
            rj = parent[rj]
        if ri != rj:
            parent[max(ri, rj)] = min(ri, rj)  # the root is the smallest member
    ids = np.empty(n_particles, dtype=np.int64)
    count = 0
    for k in range(n_particles):  # ascending k: a root is met before its other members
        root = k
        while parent[root] != root:
            root = parent[root]
        if root == k:
            ids[k] = count
            count += 1
        else:
            ids[k] = ids[root]
    return count, ids


def fragment_sizes(labels):
    """Number of particles in each fragment, indexed by label (labels from `fragment_labels`)."""
    return np.bincount(np.asarray(labels, dtype=np.int64))


class FragmentProperties(NamedTuple):
    """Per-fragment arrays, indexed by fragment label (docs/model.md#measurements, #regimes)."""

    size: np.ndarray
    """Number of member particles."""
    mass: np.ndarray
    """Total mass [kg]."""
    centre: np.ndarray
    """(F, 3) mass-weighted centre [m]."""
    velocity: np.ndarray
    """(F, 3) centre-of-mass velocity [m/s]."""
    touches_wall: np.ndarray
    """True when any member touches the wall."""
    z_low: np.ndarray
    """Height of the lowest member surface, min(z_i - R_i) [m]."""
    apex: np.ndarray
    """z_low + v_z,com^2/(2g) [m] for a fragment in flight; NaN when it touches the wall."""


def fragment_properties(labels, positions, velocities, radii, masses, wall_contact, gravity=GRAVITY):
    """Size, mass, centre, velocity, wall contact, lowest surface and apex of each fragment.

    labels: (N,) from `fragment_labels`; positions [m], velocities [m/s]: (N, 3);
    radii [m], masses [kg]: (N,); wall_contact: (N,) bool; gravity: g [m/s^2].
    The apex is the height of the lowest surface at the top of the flight (docs/model.md#regimes):
    constant during a ballistic flight, so it may be evaluated at any instant of it.
    """
    labels = np.asarray(labels, dtype=np.int64)
    positions = np.asarray(positions, dtype=np.float64)
    velocities = np.asarray(velocities, dtype=np.float64)
    radii = np.asarray(radii, dtype=np.float64)
    masses = np.asarray(masses, dtype=np.float64)
    wall_contact = np.asarray(wall_contact, dtype=bool)
    n_fragments = int(labels.max()) + 1
    size = np.bincount(labels, minlength=n_fragments)
    mass = np.bincount(labels, weights=masses, minlength=n_fragments)
    centre = _mass_weighted_per_fragment(labels, positions, masses, mass)
    velocity = _mass_weighted_per_fragment(labels, velocities, masses, mass)
    touches_wall = np.bincount(labels, weights=wall_contact, minlength=n_fragments) > 0
    z_low = np.full(n_fragments, np.inf)
    np.minimum.at(z_low, labels, positions[:, 2] - radii)
    apex = np.where(touches_wall, np.nan, z_low + velocity[:, 2] ** 2 / (2.0 * gravity))
    return FragmentProperties(size, mass, centre, velocity, touches_wall, z_low, apex)


def fragment_table(
    labels, positions, velocities, radii, masses, wall_contact, impact_speed, gravity=GRAVITY, active=None
):
    """Final fragment table, one row per fragment in label order (docs/model.md#measurements).

    Inputs as for `fragment_properties`; impact_speed: V [m/s]. Columns: fragment,
    size, fragment_fraction (size/N), centre_{x,y,z}_m (mass-weighted),
    velocity_{x,y,z}_m_s (centre of mass), speed_over_v (|v_com|/V), vz_over_v,
    touches_wall, z_low_m, apex_m (NaN while touching the wall). With `active`
    ((N,) bool, False once a particle has left the domain) a column left_domain
    says whether every member has left.
    """
    if not impact_speed > 0:
        raise InputError(f"impact_speed must be > 0 m/s, got {impact_speed}")
    props = fragment_properties(labels, positions, velocities, radii, masses, wall_contact, gravity)
    columns = {
        "fragment": np.arange(props.size.size, dtype=np.int64),
        "size": props.size,
        "fragment_fraction": props.size / np.size(labels),
        "centre_x_m": props.centre[:, 0],
        "centre_y_m": props.centre[:, 1],
        "centre_z_m": props.centre[:, 2],
        "velocity_x_m_s": props.velocity[:, 0],
        "velocity_y_m_s": props.velocity[:, 1],
        "velocity_z_m_s": props.velocity[:, 2],
        "speed_over_v": np.linalg.norm(props.velocity, axis=1) / impact_speed,
        "vz_over_v": props.velocity[:, 2] / impact_speed,
        "touches_wall": props.touches_wall,
        "z_low_m": props.z_low,
        "apex_m": props.apex,
    }
    if active is not None:
        still_in = np.bincount(labels, weights=np.asarray(active, dtype=bool), minlength=props.size.size)
        columns["left_domain"] = still_in == 0
    return pd.DataFrame(columns)


def _mass_weighted_per_fragment(labels, vectors, masses, fragment_mass):
    """(F, 3) mass-weighted mean of (N, 3) `vectors` over each fragment."""
    n_fragments = fragment_mass.size
    sums = np.stack(
        [np.bincount(labels, weights=masses * vectors[:, k], minlength=n_fragments) for k in range(3)],
        axis=1,
    )
    return sums / fragment_mass[:, None]


def _bond_arrays(n_particles, bond_i, bond_j):
    """Bond index arrays as int64, checked against the number of particles."""
    bond_i = np.asarray(bond_i, dtype=np.int64)
    bond_j = np.asarray(bond_j, dtype=np.int64)
    if bond_i.shape != bond_j.shape or bond_i.ndim != 1:
        raise InputError(f"bond_i and bond_j must be 1-D of equal length, got {bond_i.shape}, {bond_j.shape}")
    if bond_i.size and (min(bond_i.min(), bond_j.min()) < 0 or max(bond_i.max(), bond_j.max()) >= n_particles):
        raise InputError(f"bond indices must lie in [0, {n_particles}), the number of particles")
    return bond_i, bond_j
