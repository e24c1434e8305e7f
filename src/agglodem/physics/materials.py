"""Materials and effective contact properties (docs/model.md#material-and-defaults, paper Table 1).

`Material` is what a user sets (SI units, defaults from paper Table 2).
`ContactParameters` is the NamedTuple of floats the kernels receive, one for
particle-particle and one for particle-wall contacts; per-pair values that
depend on the radii (R*, m*, P_c) are formed in the kernels from these.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import NamedTuple

from ..config import check_known_keys
from ..settings.schema import validate

@dataclass(frozen=True, kw_only=True)
class Material:
    """Primary-particle and wall material, SI units (defaults: paper Table 2).

    density : rho [kg/m^3]; youngs_modulus : E [Pa]; poisson_ratio : nu [-];
    friction : mu particle-particle [-]; restitution : e particle-particle [-];
    surface_energy : gamma particle-particle [J/m^2], pull-off P_c = 3 pi gamma R* (docs/model.md#normal-contact).
    wall_* : the wall's own E [Pa], nu, mu, e and gamma [J/m^2]; E and nu default to the
    particle values (a deformable wall of the same material, docs/model.md#material-and-defaults), gamma to 0 (Hertz wall).
    """

    density: float = 1490.0
    youngs_modulus: float = 1.0e8
    poisson_ratio: float = 0.29
    friction: float = 0.3
    restitution: float = 0.95
    surface_energy: float = 0.0
    wall_youngs_modulus: float | None = None
    wall_poisson_ratio: float | None = None
    wall_friction: float = 0.3
    wall_restitution: float = 0.90
    wall_surface_energy: float = 0.0

    def __post_init__(self):
        validate(self)  # ranges and units: agglodem.settings (docs/options.md)

    # -- derived wall moduli -------------------------------------------------
    @property
    def wall_modulus(self) -> float:
        """Wall Young's modulus [Pa] (the particle's unless configured)."""
        return self.youngs_modulus if self.wall_youngs_modulus is None else self.wall_youngs_modulus

    @property
    def wall_poisson(self) -> float:
        """Wall Poisson's ratio [-] (the particle's unless configured)."""
        return self.poisson_ratio if self.wall_poisson_ratio is None else self.wall_poisson_ratio

    @property
    def shear_modulus(self) -> float:
        """G = E / (2 (1 + nu)) [Pa] (Table 1)."""
        return shear_modulus(self.youngs_modulus, self.poisson_ratio)

    def with_surface_energy(self, surface_energy: float) -> "Material":
        """A copy with another particle-particle surface energy gamma [J/m^2]."""
        return Material(**{**asdict(self), "surface_energy": float(surface_energy)})

    def to_dict(self) -> dict:
        """Plain dict with resolved wall values, for result files."""
        d = asdict(self)
        d["wall_youngs_modulus"] = self.wall_modulus
        d["wall_poisson_ratio"] = self.wall_poisson
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Material":
        check_known_keys(cls, d, "material keys")
        return cls(**d)


# -- effective properties (Table 1) ------------------------------------------

def shear_modulus(youngs_modulus, poisson_ratio):
    """G = E / (2 (1 + nu)) [Pa]."""
    return youngs_modulus / (2.0 * (1.0 + poisson_ratio))


def effective_modulus(e1, nu1, e2, nu2):
    """E* [Pa]: 1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2."""
    return 1.0 / ((1.0 - nu1 * nu1) / e1 + (1.0 - nu2 * nu2) / e2)


def effective_shear_modulus(e1, nu1, e2, nu2):
    """G* [Pa]: 1/G* = (2 - nu1)/G1 + (2 - nu2)/G2."""
    g1 = shear_modulus(e1, nu1)
    g2 = shear_modulus(e2, nu2)
    return 1.0 / ((2.0 - nu1) / g1 + (2.0 - nu2) / g2)


def damping_coefficient(restitution):
    """beta = -ln e / sqrt(pi^2 + ln^2 e) (Eqs. 9-10); 0 for e = 1 (the default damping law's ratio)."""
    from .contact.damping import restitution_damping_ratio

    return restitution_damping_ratio(restitution)


def particle_mass(radius, density):
    """m = 4/3 pi R^3 rho [kg]."""
    return 4.0 / 3.0 * math.pi * radius**3 * density


def rayleigh_time(radius, density, youngs_modulus, poisson_ratio):
    """T_R = pi R sqrt(rho/G) / (0.1631 nu + 0.8766) [s] (docs/model.md#motion-and-time-step)."""
    g = shear_modulus(youngs_modulus, poisson_ratio)
    return math.pi * radius * math.sqrt(density / g) / (0.1631 * poisson_ratio + 0.8766)


class ContactParameters(NamedTuple):
    """Floats a contact kernel needs, for one kind of contact (pair, or one wall).

    effective_modulus E* [Pa], effective_shear_modulus G* [Pa], friction mu [-],
    damping: the damping law's coefficient [-] (beta from e for "restitution", Tsuji's
    alpha(e) for "tsuji"), surface_energy gamma [J/m^2] (0: no adhesion),
    tangential_damping_ratio: the linear spring's tangential over normal dashpot [-].
    The pull-off force P_c = 3 pi gamma R_ref is formed per contact, with R_ref
    chosen by the model's `pull_off_radius` option (docs/model.md).
    """

    effective_modulus: float
    effective_shear_modulus: float
    friction: float
    damping: float
    surface_energy: float
    tangential_damping_ratio: float


def contact_parameters(e1, nu1, e2, nu2, friction, restitution, surface_energy, model=None) -> ContactParameters:
    """`ContactParameters` of bodies (E1, nu1) and (E2, nu2) under `model` (default: the paper's)."""
    from .contact.damping import damping_law_coefficient

    e_star = effective_modulus(e1, nu1, e2, nu2)
    g_star = effective_shear_modulus(e1, nu1, e2, nu2)
    ratio = None if model is None else model.tangential_damping_ratio
    return ContactParameters(
        effective_modulus=e_star,
        effective_shear_modulus=g_star,
        friction=float(friction),
        damping=damping_law_coefficient(restitution, "restitution" if model is None else model.damping),
        surface_energy=float(surface_energy),
        # sqrt(4 G*/E*): the linear spring's dashpot is then the paper's in the Hertz limit
        tangential_damping_ratio=math.sqrt(4.0 * g_star / e_star) if ratio is None else float(ratio),
    )


def pair_parameters(material: Material, surface_energy: float | None = None, model=None) -> ContactParameters:
    """Particle-particle contact parameters (identical materials) under `model`."""
    m = material
    gamma = m.surface_energy if surface_energy is None else surface_energy
    return contact_parameters(m.youngs_modulus, m.poisson_ratio, m.youngs_modulus, m.poisson_ratio, m.friction,
                              m.restitution, gamma, model)


def wall_parameters(material: Material, model=None) -> ContactParameters:
    """Particle-wall contact parameters of the material's own wall (R* = R, m* = m in the kernels)."""
    m = material
    return contact_parameters(m.youngs_modulus, m.poisson_ratio, m.wall_modulus, m.wall_poisson, m.wall_friction,
                              m.wall_restitution, m.wall_surface_energy, model)


RAYLEIGH_TIME_DEFAULT_S = rayleigh_time(2.5e-6, 1490.0, 1.0e8, 0.29)

#: Table 2 time steps [s] for the default material, by impact speed V [m/s].
TABLE2_TIME_STEPS = ((0.02, 1.3e-8), (0.5, 5.3e-9), (math.inf, 1.1e-9))


def default_time_step(impact_speed, radius, material: Material):
    """Default dt [s] for an impact at V [m/s] (docs/model.md#motion-and-time-step, paper Table 2).

    1.3e-8 s for V <= 0.02, 5.3e-9 s for V <= 0.5, 1.1e-9 s above, for the default
    material; another material gets the same fractions of its Rayleigh time.
    """
    scale = rayleigh_time(radius, material.density, material.youngs_modulus, material.poisson_ratio)
    scale /= RAYLEIGH_TIME_DEFAULT_S
    for v_max, dt in TABLE2_TIME_STEPS:
        if impact_speed <= v_max:
            return dt if scale == 1.0 else dt * scale
    raise AssertionError("unreachable")
