"""Two-material agglomerates: a second species, its share and where it sits (docs/mixtures.md).

`Mixture` says what species 1 is made of, how many primaries are species 1 (a number fraction)
and how they are placed: "random" (each primary species 1 with the same chance, exactly
round(f N) of them, chosen by the build's seed) or "core-shell" (the round(f N) primaries nearest
the centre of the inserted cloud are species 1: a core of species 1 in a shell of species 0).
Species are given after the insertion and before the packing, so the packing and every later
stage run with each primary's own material. The choice uses its own random stream, spawned from
the build's seed (`SeedSequence(seed, spawn_key=(2,))`), so a one-material agglomerate is what it
was, bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import InputError
from ..physics.materials import Material
from ..physics.species import CrossPair, pair_surface_energies, type_pairs

ARRANGEMENTS = ("random", "core-shell")
#: The stream of the species draw: SeedSequence(seed, spawn_key=SPECIES_SPAWN_KEY).
SPECIES_SPAWN_KEY = (2,)
#: The species' names in result files and docs.
SPECIES_NAMES = ("species_0", "species_1")


@dataclass(frozen=True, kw_only=True)
class Mixture:
    """A second material in an agglomerate (docs/mixtures.md).

    fraction : number fraction of species 1 primaries, in [0, 1] (round(f N) of them).
    arrangement : "random" or "core-shell" (species 1 in the core).
    material : species 1's `Material` (its surface_energy is not used: see surface_energy);
      None: the first material's (then only surface_energy can differ).
    surface_energy : gamma_11 [J/m^2] of species 1 pairs; None: the agglomerate's gamma (species 0's),
      for every member of a family.
    cross : `CrossPair`, the unlike pair's own gamma_01, mu_01, e_01 (default: the mixing rules,
      gamma_01 = sqrt(gamma_00 gamma_11), mu and e the means).
    """

    fraction: float
    arrangement: str = "random"
    material: Material | None = None
    surface_energy: float | None = None
    cross: CrossPair = field(default_factory=CrossPair)

    def __post_init__(self):
        f = self.fraction
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not (math.isfinite(f) and 0.0 <= f <= 1.0):
            raise InputError(f"the species fraction (mix_fraction) must be a number in [0, 1], got {f!r}")
        object.__setattr__(self, "fraction", float(f))
        if self.arrangement not in ARRANGEMENTS:
            raise InputError(f"mix_arrangement must be one of {', '.join(ARRANGEMENTS)}, got {self.arrangement!r}")
        if self.material is not None and not isinstance(self.material, Material):
            raise InputError("the mixture's material must be an agglodem Material (or None: the first material's)")
        g = self.surface_energy
        if g is not None:
            if isinstance(g, bool) or not isinstance(g, (int, float)) or not (math.isfinite(g) and 0.0 <= g <= 10.0):
                raise InputError(f"the mixture's surface_energy (gamma_11) must be in [0, 10] J/m^2, got {g!r}")
            object.__setattr__(self, "surface_energy", float(g))
        if not isinstance(self.cross, CrossPair):
            raise InputError("cross must be an agglodem CrossPair")

    def materials(self, first: Material) -> tuple[Material, Material]:
        """(species 0, species 1) materials: `first` as it is (its gamma the agglomerate's), and
        species 1's with its gamma resolved. The wall's E and nu are the first's."""
        second = first if self.material is None else self.material
        gamma = first.surface_energy if self.surface_energy is None else self.surface_energy
        second = replace(second, surface_energy=gamma, wall_youngs_modulus=first.wall_youngs_modulus,
                         wall_poisson_ratio=first.wall_poisson_ratio)
        return first, second

    def pair_surface_energies(self, first: Material) -> np.ndarray:
        """gamma [J/m^2] of the pair types (0-0, 0-1, 1-1) with `first` the species 0 material."""
        return pair_surface_energies(self.materials(first), self.cross)

    def to_dict(self) -> dict:
        from dataclasses import asdict

        return {"fraction": self.fraction, "arrangement": self.arrangement,
                "material": None if self.material is None else asdict(self.material),
                "surface_energy": self.surface_energy, "cross": self.cross.to_dict()}

    @classmethod
    def from_dict(cls, d: dict) -> "Mixture":
        from ..config import check_known_keys

        check_known_keys(cls, d, "mixture keys")
        d = dict(d)
        if d.get("material") is not None:
            d["material"] = Material.from_dict(d["material"])
        d["cross"] = CrossPair.from_dict(d.get("cross"))
        return cls(**d)


def assign_species(positions, radii, mixture: Mixture, seed) -> np.ndarray:
    """Species (N,) int64 of the inserted primaries at `positions` [m]: round(f N) of them species 1,
    at random (the build's seed, its own stream) or the nearest the volume-weighted centre."""
    n = positions.shape[0]
    k = int(round(mixture.fraction * n))
    species = np.zeros(n, dtype=np.int64)
    if k == 0:
        return species
    if mixture.arrangement == "random":
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=SPECIES_SPAWN_KEY))
        species[rng.choice(n, size=k, replace=False)] = 1
        return species
    w = np.asarray(radii, dtype=np.float64) ** 3
    centre = (positions * w[:, None]).sum(axis=0) / w.sum()
    distance = np.linalg.norm(positions - centre, axis=1)
    species[np.argsort(distance, kind="stable")[:k]] = 1
    return species


def pair_type_names(n_species=2):
    """"00", "01", "11": the pair types' names, in type order."""
    return [f"{a}{b}" for a, b in type_pairs(n_species)]
