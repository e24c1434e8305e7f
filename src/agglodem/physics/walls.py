"""Walls as data: a plane wall is a point, a unit normal and a material (docs/model.md, "Walls").

`PlaneWall` is what a user sets; `wall_table` turns a list of them into the
arrays the wall loop reads (`WallTable`), one row per wall. The loop itself
(integrate/stepper.py, `contact_forces`) knows nothing of a wall's orientation, so
an oblique impact, a tilted wall or several walls need no change there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from .._jit import INLINE
from ..errors import InputError
from .materials import ContactParameters, Material, wall_parameters


@dataclass(frozen=True, kw_only=True)
class PlaneWall:
    """A plane wall: the half-space behind it is solid, the side its normal points to is free.

    point : a point of the plane [m] (default the origin).
    normal : its normal (any length; normalised), pointing into the free half-space
      (default (0, 0, 1): the wall z = 0 of the paper, free above).
    youngs_modulus [Pa], poisson_ratio [-], friction [-] (particle-wall), restitution [-]
      (particle-wall), surface_energy [J/m^2] (particle-wall): None takes the simulation
      material's wall_* value (itself the particle's E and nu unless set, mu 0.3, e 0.90, gamma 0).
    """

    point: tuple[float, float, float] = (0.0, 0.0, 0.0)
    normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    youngs_modulus: float | None = None
    poisson_ratio: float | None = None
    friction: float | None = None
    restitution: float | None = None
    surface_energy: float | None = None

    def __post_init__(self):
        for name in ("point", "normal"):
            value = np.asarray(getattr(self, name), dtype=np.float64)
            if value.shape != (3,) or not np.all(np.isfinite(value)):
                raise InputError(f"wall {name} must be three finite numbers, got {getattr(self, name)!r}")
            object.__setattr__(self, name, tuple(float(c) for c in value))
        length = math.sqrt(sum(c * c for c in self.normal))
        if not length > 0.0:
            raise InputError("wall normal must not be zero: give the direction of the free side, e.g. (0, 0, 1)")
        if length != 1.0:
            object.__setattr__(self, "normal", tuple(c / length for c in self.normal))

    def material_of(self, material: Material) -> Material:
        """`material` with this wall's own properties in its wall_* fields."""
        changes = {f"wall_{name}": value for name, value in (
            ("youngs_modulus", self.youngs_modulus), ("poisson_ratio", self.poisson_ratio),
            ("friction", self.friction), ("restitution", self.restitution),
            ("surface_energy", self.surface_energy)) if value is not None}
        return Material(**{**material.to_dict(), **changes}) if changes else material

    def parameters(self, material: Material, model=None) -> ContactParameters:
        """Particle-wall `ContactParameters` of this wall under `model`."""
        return wall_parameters(self.material_of(material), model)

    def signed_distance(self, positions):
        """(x - p) . n [m] of each position (N, 3): the height above the plane."""
        return (np.asarray(positions) - np.asarray(self.point)) @ np.asarray(self.normal)

    def to_dict(self) -> dict:
        return {"point": list(self.point), "normal": list(self.normal), "youngs_modulus": self.youngs_modulus,
                "poisson_ratio": self.poisson_ratio, "friction": self.friction, "restitution": self.restitution,
                "surface_energy": self.surface_energy}

    @classmethod
    def from_dict(cls, d: dict) -> "PlaneWall":
        from ..config import check_known_keys

        check_known_keys(cls, d, "wall")
        return cls(**d)


class WallTable(NamedTuple):
    """The walls as the wall loop reads them: row w is wall w.

    point (n_walls, 3) [m]; normal (n_walls, 3), unit, into the free side;
    params (n_walls n_species, len(ContactParameters)): row w n_species + s the
    `ContactParameters` of species s against wall w (one species: row w).
    """

    point: np.ndarray
    normal: np.ndarray
    params: np.ndarray


def wall_table(walls, material, model=None) -> WallTable:
    """`WallTable` of a sequence of `PlaneWall` (empty: no wall); `material` a `Material`, or one
    per species (physics/species.py: the wall's E and nu are the first material's)."""
    from .species import check_materials, species_wall_materials

    materials = species_wall_materials(check_materials(material))
    n, k = len(walls), len(materials)
    point = np.zeros((n, 3))
    normal = np.zeros((n, 3))
    params = np.zeros((n * k, len(ContactParameters._fields)))
    for w, wall in enumerate(walls):
        point[w] = wall.point
        normal[w] = wall.normal
        for s, m in enumerate(materials):
            params[w * k + s] = wall.parameters(m, model)
    return WallTable(point, normal, params)


@njit(**INLINE)
def wall_parameters_of(walls, w):
    """The `ContactParameters` of row w of a `WallTable` (wall w, or with species row w n_species + s)."""
    p = walls.params
    return ContactParameters(p[w, 0], p[w, 1], p[w, 2], p[w, 3], p[w, 4], p[w, 5])
