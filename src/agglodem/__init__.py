"""agglodem: DEM of adhesive (JKR, Thornton-Yin) agglomerates impacting a wall.

Public API (SI units throughout):
  Material, ContactOptions        - material (paper Table 2 defaults) and model options
  Simulation, DomainBox           - a DEM simulation of JKR spheres and a wall at z = 0
  build_agglomerate, build_family, load_agglomerate, Agglomerate
                                  - the paper's preparation procedure (docs/preparation.md)
  impact, ImpactSettings, load_result
                                  - an impact on the wall, normal or oblique, measured and classified
                                    (docs/model.md#impact-runs to #regimes, docs/oblique.md)
  collide, CollisionSettings      - two agglomerates colliding, no wall (docs/collisions.md)
  Mixture, CrossPair              - two-material agglomerates (docs/mixtures.md)
"""

__version__ = "0.1.0"

from .threads import configure_openmp

configure_openmp()  # before numba starts its OpenMP threads: a shared machine (docs/performance.md)

from .physics.contact.model import ContactModel, ContactOptions
from .physics.walls import PlaneWall
from .physics.materials import Material
from .physics.species import CrossPair
from .simulation import DomainBox, Simulation

_LAZY = {
    "build_agglomerate": ".setups.agglomerate",
    "build_family": ".setups.agglomerate",
    "load_agglomerate": ".setups.agglomerate",
    "Agglomerate": ".setups.agglomerate",
    "impact": ".setups.impact",
    "ImpactSettings": ".setups.impact",
    "load_result": ".setups.impact",
    "collide": ".setups.collision",
    "CollisionSettings": ".setups.collision",
    "Mixture": ".setups.mixture",
}


def __getattr__(name):
    # setups import the analysis and io layers; load them on first use
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module 'agglodem' has no attribute {name!r}")


__all__ = ["Material", "ContactOptions", "CrossPair", "Simulation", "DomainBox", *_LAZY]
