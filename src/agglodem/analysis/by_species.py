"""Fragment and damage measures per species of a two-material agglomerate (docs/mixtures.md).

For each species s: how many primaries it has, the share of them in the largest fragment, the
share that are free primaries (fragments of one) and the share broken off (outside the largest
fragment). For each pair type (0-0, 0-1, 1-1): the bonds at impact and the damage ratio among
them, the fraction no longer bonded (as `measures.damage_ratio`, restricted to that type).
"""

from __future__ import annotations

import numpy as np

from .measures import damage_ratio


def fragment_species_share(labels, species, species_index=1) -> np.ndarray:
    """Per fragment (label order), the fraction of its primaries of species `species_index`."""
    labels = np.asarray(labels, dtype=np.int64)
    sizes = np.bincount(labels)
    mine = np.bincount(labels, weights=(np.asarray(species) == species_index).astype(np.float64),
                       minlength=sizes.size)
    return mine / np.maximum(sizes, 1)


def species_measures(labels, species, bonds_at_impact, bonds_now, n_species=2) -> dict:
    """{"species_S": {...} for each species, "pairs_AB": {...} for each pair type} (module docstring).

    labels (N,): fragment label per primary; species (N,) ints; bonds_at_impact, bonds_now:
    (bond_i, bond_j) index arrays. A damage ratio is None where the type had no bond at impact.
    """
    labels = np.asarray(labels, dtype=np.int64)
    species = np.asarray(species, dtype=np.int64)
    sizes = np.bincount(labels)
    largest = int(np.argmax(sizes))
    single = sizes[labels] == 1
    out = {}
    for s in range(n_species):
        mine = species == s
        n = int(mine.sum())
        in_largest = int(np.count_nonzero(mine & (labels == largest)))
        out[f"species_{s}"] = {
            "n_primaries": n,
            "largest_fragment_share": in_largest / n if n else None,
            "primary_fraction": int(np.count_nonzero(mine & single)) / n if n else None,
            "broken_off_fraction": (n - in_largest) / n if n else None,
        }
    impact_i, impact_j = (np.asarray(a, dtype=np.int64) for a in bonds_at_impact)
    lo = np.minimum(species[impact_i], species[impact_j])
    hi = np.maximum(species[impact_i], species[impact_j])
    for a in range(n_species):
        for b in range(a, n_species):
            of_type = (lo == a) & (hi == b)
            count = int(of_type.sum())
            out[f"pairs_{a}{b}"] = {
                "bonds_at_impact": count,
                "damage_ratio": damage_ratio((impact_i[of_type], impact_j[of_type]), bonds_now) if count else None,
            }
    return out
