"""Analysis of impact states: fragments, measurements, regimes, impact tracking
(docs/model.md#impact-runs to #regimes).

Reads state arrays only; never integrates.
"""

from agglodem.analysis.fragments import (
    FragmentProperties,
    fragment_labels,
    fragment_properties,
    fragment_sizes,
    fragment_table,
)
from agglodem.analysis.measures import (
    ForceNetworkSlice,
    bond_overlaps,
    broken_off_fraction,
    centre_of_mass,
    centre_of_mass_velocity,
    coordination_number,
    damage_ratio,
    delta_parameter,
    force_network_slice,
    kinetic_energies,
    normalised_vertical_velocity,
    primary_fraction,
)
from agglodem.analysis.regimes import Regime, classify_regime
from agglodem.analysis.tracker import ImpactTracker

__all__ = [
    "ForceNetworkSlice",
    "FragmentProperties",
    "ImpactTracker",
    "Regime",
    "bond_overlaps",
    "broken_off_fraction",
    "centre_of_mass",
    "centre_of_mass_velocity",
    "classify_regime",
    "coordination_number",
    "damage_ratio",
    "delta_parameter",
    "force_network_slice",
    "fragment_labels",
    "fragment_properties",
    "fragment_sizes",
    "fragment_table",
    "kinetic_energies",
    "normalised_vertical_velocity",
    "primary_fraction",
]
