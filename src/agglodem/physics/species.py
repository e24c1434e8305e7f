"""Species: particles of more than one material in one simulation (docs/mixtures.md).

Every particle has a species s = 0 .. n_species - 1, each with its own `Material`
(rho, E, nu, mu, e, gamma and its particle-wall mu, e, gamma). A pair of species
(a, b), a <= b, is a pair type t = `pair_type(a, b, n_species)`; the kernels read
row t of `ContactTable.pair` (the `ContactParameters` of that type) and row
w n_species + s of the wall table for species s against wall w.

A pair of unlike species a != b has
- E* and G* from the two materials (Hertz's 1/E* = (1 - nu_a^2)/E_a + (1 - nu_b^2)/E_b);
- gamma_ab = sqrt(gamma_a gamma_b) (the geometric-mean rule: the work of adhesion of
  unlike surfaces from their dispersive components, Girifalco & Good 1957; 0 if either is 0);
- mu_ab = (mu_a + mu_b) / 2 and e_ab = (e_a + e_b) / 2;
each of the last three overridable with `CrossPair`.
One species is today's single-material simulation, bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import NamedTuple

import numpy as np
from numba import njit

from .._jit import INLINE
from ..errors import InputError
from .materials import ContactParameters, Material, contact_parameters

#: At most this many species (one pair type per pair of species; the study and CLI offer two).
MAX_SPECIES = 4


@dataclass(frozen=True, kw_only=True)
class CrossPair:
    """Values of the unlike pair (species 0 with 1); None takes the mixing rule (docs/mixtures.md).

    surface_energy : gamma_01 [J/m^2] (rule: sqrt(gamma_0 gamma_1));
    friction : mu_01 [-] (rule: the mean); restitution : e_01 [-] (rule: the mean).
    """

    surface_energy: float | None = None
    friction: float | None = None
    restitution: float | None = None

    def __post_init__(self):
        limits = {"surface_energy": (0.0, 10.0), "friction": (0.0, 10.0), "restitution": (0.0, 1.0)}
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None:
                continue
            lo, hi = limits[f.name]
            if not (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
                    and lo <= value <= hi):
                raise InputError(f"cross-pair {f.name} must be a number in [{lo:g}, {hi:g}], got {value!r}")
            if f.name == "restitution" and value == 0.0:
                raise InputError("cross-pair restitution must be > 0 (e = 0 has no finite damping ratio)")
            object.__setattr__(self, f.name, float(value))

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_dict(cls, d: dict | None) -> "CrossPair":
        from ..config import check_known_keys

        d = {} if d is None else dict(d)
        check_known_keys(cls, d, "cross-pair keys")
        return cls(**d)


class ContactTable(NamedTuple):
    """The pair contact parameters as the kernels read them.

    species (N,) int64: each particle's species; n_species: how many;
    pair (n_types, len(ContactParameters)): row t the `ContactParameters` of pair type t.
    """

    species: np.ndarray
    n_species: int
    pair: np.ndarray


def n_pair_types(n_species: int) -> int:
    """Pair types of n species: n (n + 1) / 2."""
    return n_species * (n_species + 1) // 2


@njit(**INLINE)
def pair_type(a, b, n_species):
    """The pair type of species a and b (symmetric): a' n - a'(a' - 1)/2 + b' - a', a' = min, b' = max."""
    lo, hi = (a, b) if a <= b else (b, a)
    return lo * n_species - lo * (lo - 1) // 2 + hi - lo


@njit(**INLINE)
def pair_parameters_of(table, t):
    """The `ContactParameters` of pair type t of a `ContactTable`."""
    p = table.pair
    return ContactParameters(p[t, 0], p[t, 1], p[t, 2], p[t, 3], p[t, 4], p[t, 5])


def type_pairs(n_species: int):
    """(a, b) of each pair type, in type order."""
    out = [None] * n_pair_types(n_species)
    for a in range(n_species):
        for b in range(a, n_species):
            out[pair_type(a, b, n_species)] = (a, b)
    return out


def cross_surface_energy(gamma_a: float, gamma_b: float) -> float:
    """gamma_ab = sqrt(gamma_a gamma_b) [J/m^2] (the geometric-mean rule)."""
    return math.sqrt(gamma_a * gamma_b)


def pair_values(materials, cross: CrossPair | None = None):
    """Per pair type, (material a, material b, mu, e, gamma [J/m^2]) by the mixing rules and `cross`."""
    cross = CrossPair() if cross is None else cross
    n = len(materials)
    out = []
    for a, b in type_pairs(n):
        ma, mb = materials[a], materials[b]
        if a == b:
            out.append((ma, mb, ma.friction, ma.restitution, ma.surface_energy))
            continue
        first_cross = (a, b) == (0, 1)
        mu = cross.friction if first_cross and cross.friction is not None else 0.5 * (ma.friction + mb.friction)
        e = (cross.restitution if first_cross and cross.restitution is not None
             else 0.5 * (ma.restitution + mb.restitution))
        gamma = (cross.surface_energy if first_cross and cross.surface_energy is not None
                 else cross_surface_energy(ma.surface_energy, mb.surface_energy))
        out.append((ma, mb, mu, e, gamma))
    return out


def pair_surface_energies(materials, cross: CrossPair | None = None) -> np.ndarray:
    """gamma [J/m^2] of each pair type by the mixing rules and `cross`."""
    return np.array([v[4] for v in pair_values(materials, cross)], dtype=np.float64)


def contact_table(species, materials, surface_energies, cross: CrossPair | None = None, model=None) -> ContactTable:
    """`ContactTable` of particles of `species` (N,) made of `materials`, with the pair types'
    surface energies `surface_energies` [J/m^2] (the values now in force, e.g. during a ramp)."""
    rows = []
    for (ma, mb, mu, e, _), gamma in zip(pair_values(materials, cross), surface_energies):
        rows.append(contact_parameters(ma.youngs_modulus, ma.poisson_ratio, mb.youngs_modulus, mb.poisson_ratio,
                                       mu, e, float(gamma), model))
    return ContactTable(species, len(materials), np.array(rows, dtype=np.float64).reshape(len(rows), -1))


def species_wall_materials(materials):
    """Each species' material against the wall: its own particle-wall mu, e, gamma, and the wall's
    E and nu, which are those of the first material (the wall is one body)."""
    first = materials[0]
    return [replace(m, wall_youngs_modulus=first.wall_modulus, wall_poisson_ratio=first.wall_poisson)
            for m in materials]


def check_species(species, n_particles, n_materials) -> np.ndarray:
    """The species array (N,) as int64, or InputError saying what is wrong."""
    if species is None:
        if n_materials != 1:
            raise InputError(f"{n_materials} materials need a species array: give species=(one index per particle)")
        return np.zeros(n_particles, dtype=np.int64)
    s = np.asarray(species)
    if s.shape != (n_particles,):
        raise InputError(f"species must have one entry per particle, shape ({n_particles},), got {s.shape}")
    if s.size and not np.issubdtype(s.dtype, np.integer):
        if not np.all(np.isfinite(s)) or not np.all(s == np.round(s)):
            raise InputError("species must be whole numbers (0 for the first material, 1 for the second)")
    s = s.astype(np.int64)
    if s.size and (s.min() < 0 or s.max() >= n_materials):
        raise InputError(f"species must be in 0 .. {n_materials - 1} (one per material given), "
                         f"got values {int(s.min())} .. {int(s.max())}")
    return s


def check_materials(material):
    """A tuple of `Material` from one Material or a sequence of them (at most MAX_SPECIES)."""
    materials = (material,) if isinstance(material, Material) else tuple(material)
    if not materials or not all(isinstance(m, Material) for m in materials):
        raise InputError("material must be an agglodem.Material or a sequence of them (one per species)")
    if len(materials) > MAX_SPECIES:
        raise InputError(f"at most {MAX_SPECIES} materials (species), got {len(materials)}")
    first = materials[0]
    for k, m in enumerate(materials[1:], start=1):
        for name in ("wall_youngs_modulus", "wall_poisson_ratio"):
            if getattr(m, name) is not None and getattr(m, name) != getattr(first, name):
                raise InputError(f"material {k} sets {name}, but the wall is one body: set it on the first "
                                 "material (the others give only their own particle-wall friction, "
                                 "restitution and surface energy)")
    return materials
