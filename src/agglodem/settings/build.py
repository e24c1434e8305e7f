"""The settings of `agglodem build` that no dataclass holds: the number of primaries, the seed of
the insertion and the surface energies (the diameter and the `PreparationSettings` are in
definitions.py).

They are the study file's [agglomerate] keys `n_particles` and `seed`, and, in a build config
file only, `surface_energies_j_m2` (a study takes them from its [axes]). They live here, not in
definitions.py, because definitions.py is part of the numba kernels' cache key
(`agglodem._kernel_cache`): an edit there recompiles every kernel.
"""

from __future__ import annotations

from .definitions import MAX_SURFACE_ENERGY
from .schema import Setting

#: Number of primaries N: `agglodem build --particles`, [agglomerate] n_particles.
N_PARTICLES = Setting("n_particles", "preparation", "", "number of primaries N", 5000, kind="int", range="[2, inf)",
                      table="agglomerate", toml="n_particles", flag="--particles", short="-N")
#: Seed of the random insertion: `agglodem build --seed`, [agglomerate] seed.
SEED = Setting("seed", "preparation", "", "seed of the random insertion (the same seed gives the same agglomerate, "
               "bit for bit)", 0, kind="int", range="[0, inf)", table="agglomerate", toml="seed", flag="--seed")
#: The surface energies of one build: one packing, then one agglomerate per value.
SURFACE_ENERGIES = Setting(
    "surface_energies", "preparation", "J/m^2", "gamma of each agglomerate: one packing, then one gamma ramp per value "
    "(`agglodem build --surface-energy G [G ...]`; a study: [axes] surface_energies_j_m2)", None, kind="floats",
    range=f"[0, {MAX_SURFACE_ENERGY:g}]", required=True, table="agglomerate", toml=None, flag=None)

#: The primaries' sizes (docs/polydisperse.md): `agglodem build --size-distribution`, [agglomerate] keys.
SIZE_DISTRIBUTIONS = ("mono", "lognormal", "normal", "file")
SIZE_DISTRIBUTION = Setting(
    "size_distribution", "preparation", "", "primary diameters: \"mono\" all equal to diameter (the paper's); "
    "\"lognormal\" or \"normal\" of mean diameter and relative spread size_spread; \"file\" drawn from size_file "
    "(docs/polydisperse.md)", "mono", kind="choice", choices=SIZE_DISTRIBUTIONS, table="agglomerate")
SIZE_SPREAD = Setting(
    "size_spread", "preparation", "", "standard deviation over mean: of the diameters (lognormal), or of the "
    "normal before its cut at 2 standard deviations (normal: below 0.5; the cut one's is 0.88 of it)", 0.0,
    range="[0, 1]", table="agglomerate")
SIZE_FILE = Setting(
    "size_file", "preparation", "", "text file of primary diameters [m], one per line: used as they are when "
    "there are n_particles of them, else n_particles drawn from them with the seed", None, kind="str",
    optional=True, table="agglomerate")
SIZE_SETTINGS = (SIZE_DISTRIBUTION, SIZE_SPREAD, SIZE_FILE)

#: A second material (docs/mixtures.md): `agglodem build --mix-fraction F --mix-density ...`, [agglomerate]
#: keys. The mix_* material keys default to the first material's value (omitted: the same).
MIX_ARRANGEMENTS = ("random", "core-shell")


def _mix(name, unit, doc, range, **kw):
    return Setting(name, "preparation", unit, doc, None, range=range, optional=True, table="agglomerate", **kw)


MIX_FRACTION = Setting(
    "mix_fraction", "preparation", "", "number fraction of species 1 primaries, of a second material "
    "(docs/mixtures.md); 0: one material, the paper's", 0.0, range="[0, 1]", table="agglomerate")
MIX_ARRANGEMENT = Setting(
    "mix_arrangement", "preparation", "", "where species 1 sits: \"random\" (round(f N) primaries chosen with the "
    "seed) or \"core-shell\" (the round(f N) nearest the centre)", "random", kind="choice", choices=MIX_ARRANGEMENTS,
    table="agglomerate")
#: The second material's own values: (setting, the `Material` field it sets).
MIX_MATERIAL_SETTINGS = (
    (_mix("mix_density", "kg/m^3", "rho of species 1; omitted: the first material's", "(0, inf)"), "density"),
    (_mix("mix_youngs_modulus", "Pa", "E of species 1; omitted: the first material's", "(0, inf)"),
     "youngs_modulus"),
    (_mix("mix_poisson_ratio", "", "nu of species 1; omitted: the first material's", "[0, 0.5)"), "poisson_ratio"),
    (_mix("mix_friction", "", "mu of species 1 pairs; omitted: the first material's", "[0, inf)"), "friction"),
    (_mix("mix_restitution", "", "e of species 1 pairs; omitted: the first material's", "(0, 1]"), "restitution"),
    (_mix("mix_wall_friction", "", "species 1 - wall mu; omitted: the first material's", "[0, inf)"),
     "wall_friction"),
    (_mix("mix_wall_restitution", "", "species 1 - wall e; omitted: the first material's", "(0, 1]"),
     "wall_restitution"),
    (_mix("mix_wall_surface_energy", "J/m^2", "species 1 - wall gamma; omitted: the first material's", "[0, inf)"),
     "wall_surface_energy"),
)
MIX_SURFACE_ENERGY = _mix("mix_surface_energy", "J/m^2", "gamma_11 of species 1 pairs; omitted: the build's gamma "
                          "(each member's, in a family)", f"[0, {MAX_SURFACE_ENERGY:g}]")
#: The unlike pair's own values (`CrossPair`): (setting, the `CrossPair` field).
CROSS_SETTINGS = (
    (_mix("cross_surface_energy", "J/m^2", "gamma_01 of unlike pairs; omitted: sqrt(gamma_00 gamma_11)",
          f"[0, {MAX_SURFACE_ENERGY:g}]"), "surface_energy"),
    (_mix("cross_friction", "", "mu_01 of unlike pairs; omitted: the mean of the two", "[0, 10]"), "friction"),
    (_mix("cross_restitution", "", "e_01 of unlike pairs; omitted: the mean of the two", "(0, 1]"), "restitution"),
)
MIX_SETTINGS = (MIX_FRACTION, MIX_ARRANGEMENT, *(s for s, _ in MIX_MATERIAL_SETTINGS), MIX_SURFACE_ENERGY,
                *(s for s, _ in CROSS_SETTINGS))

#: In the order docs/options.md and `agglodem config defaults` list them, before the diameter.
BUILD_SETTINGS = (N_PARTICLES, SEED, SURFACE_ENERGIES, *SIZE_SETTINGS, *MIX_SETTINGS)


def mixture_of(values: dict, material):
    """The `Mixture` (or None: one material) of build settings {name: value} given, the mix_* and
    cross_* ones, with `material` the first species'; the others are left in `values`."""
    fraction = values.pop(MIX_FRACTION.name, 0.0)
    arrangement = values.pop(MIX_ARRANGEMENT.name, MIX_ARRANGEMENT.default)
    own = {field: values.pop(s.name) for s, field in MIX_MATERIAL_SETTINGS if s.name in values}
    gamma = values.pop(MIX_SURFACE_ENERGY.name, None)
    cross = {field: values.pop(s.name) for s, field in CROSS_SETTINGS if s.name in values}
    if not fraction:
        named = sorted([*(f"mix_{k}" for k in own), *(["mix_surface_energy"] if gamma is not None else []),
                        *(f"cross_{k}" for k in cross)]) + (["mix_arrangement"]
                                                              if arrangement != MIX_ARRANGEMENT.default else [])
        if named:
            from ..errors import InputError

            raise InputError(f"{', '.join(named)} describe a second material, but mix_fraction is 0: give "
                             f"--mix-fraction F (the number fraction of species 1, in (0, 1]) or leave them out")
        return None
    from dataclasses import replace

    from ..physics.species import CrossPair
    from ..setups.mixture import Mixture

    second = replace(material, **own) if own else None
    return Mixture(fraction=fraction, arrangement=arrangement, material=second, surface_energy=gamma,
                   cross=CrossPair(**cross))


def mixture_values(mixture) -> dict:
    """{name: value} of the mix_* and cross_* settings that make `mixture` again (with the first
    material given apart); {} for None."""
    if mixture is None:
        return {}
    out = {MIX_FRACTION.name: mixture.fraction, MIX_ARRANGEMENT.name: mixture.arrangement}
    if mixture.material is not None:
        out.update({s.name: getattr(mixture.material, field) for s, field in MIX_MATERIAL_SETTINGS})
    if mixture.surface_energy is not None:
        out[MIX_SURFACE_ENERGY.name] = mixture.surface_energy
    out.update({s.name: getattr(mixture.cross, field) for s, field in CROSS_SETTINGS
                if getattr(mixture.cross, field) is not None})
    return out


__all__ = ["BUILD_SETTINGS", "CROSS_SETTINGS", "MIX_ARRANGEMENT", "MIX_ARRANGEMENTS", "MIX_FRACTION",
           "MIX_MATERIAL_SETTINGS", "MIX_SETTINGS", "MIX_SURFACE_ENERGY", "N_PARTICLES", "SEED",
           "SIZE_DISTRIBUTION", "SIZE_DISTRIBUTIONS", "SIZE_FILE", "SIZE_SETTINGS", "SIZE_SPREAD", "SURFACE_ENERGIES",
           "mixture_of", "mixture_values"]
