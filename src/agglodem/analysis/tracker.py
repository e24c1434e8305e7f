"""Impact bookkeeping from sampled states: COR, first flight, wall impacts, early stop (SPEC 8-10).

The run loop calls `ImpactTracker.update` every sample interval with the current
state; the tracker never integrates. Sampling is discrete, so every event is seen at
the first sample after it happens:

- first wall contact: the first sample at which an active particle touches the wall;
- lift-off: the first later sample at which no active particle touches the wall. If the
  agglomerate is intact there (broken-off fraction 0), COR = v_z,com/V and the apex of
  its first flight, z_low + v_z,com^2/(2g), are taken at that sample (SPEC 9, 10). Gravity
  has slowed the body by at most g * (sample interval) since the true lift-off, so the
  COR is low by up to g*dt_sample/V (5e-6 m/s for 100 steps of 5.3e-9 s); the apex is
  a flight invariant and not affected. A contact shorter than the sample interval can
  be missed altogether.

Early stop (SPEC 8): `decided` says whether the regime of SPEC 10 can no longer change.
No rule can be proved from sampled kinematics alone, because the tracker cannot see the
elastic energy stored in the bonds; the rules are therefore conservative, and rules
2-5 need the fragment partition to have stayed unchanged for `settle_time_s`:

1. Every particle has left the domain: nothing can change. Or the intact agglomerate
   has started to leave it (a particle left while it was intact at this or the previous
   sample): rebound by SPEC 10, and particles outside no longer interact. Bonds cut
   across the domain boundary as it leaves do not count as breakage: the regime and
   `result` use f_b = 0 from then on. Neither case needs settling.
2. Rebound: the agglomerate is intact, in its first flight with apex >= H, and has been
   in flight for `settle_time_s`. It will reach H unless internal vibration breaks a
   bond in flight, which the settling time guards against.
3. Fragmentation: 0 < f_b < 0.5 and the largest fragment has been in flight for
   `settle_time_s`, moving up with apex >= H. It leaves through the top, so N_largest and
   f_b are fixed; since it holds more than half of the particles, no merging of the
   others can overtake it.
4. Every fragment still in the domain has been in flight for `settle_time_s`, moving up
   with apex >= H (f_b > 0): none returns to the wall, so f_b and the largest fragment
   are fixed up to collisions between diverging fragments in flight.
5. Settled: the largest fragment touches the wall and, at every sample for
   `settle_time_s`, the kinetic energy (translation, plus rotation when angular
   velocities are given) plus the potential energy m g (z_i - R_i) of particles in
   fragments in flight was at most `energy_fraction` of the impact energy M V^2/2 and
   at most M_largest g pancake_apex_m. The second bound means that, but for the elastic
   energy the tracker cannot see, the largest fragment cannot rise one diameter off the
   wall. Requiring both over a time excludes the instant of maximum compression, where
   the kinetic energy passes through a minimum while the energy sits in the bonds.
   Slowly drifting fragments may still merge or a weak bond break, which the settling
   time makes unlikely.

Fragments that would leave through the sides, and intact agglomerates in later flights,
are not used for early stopping: those runs go to their end time.
"""

import numpy as np

from agglodem.analysis.fragments import GRAVITY, fragment_labels, fragment_properties
from agglodem.analysis.measures import kinetic_energies
from agglodem.analysis.regimes import classify_regime
from agglodem.errors import InputError


class ImpactTracker:
    """Follows one impact through sampled states (SPEC 8-10).

    impact_speed: V [m/s]; domain_height_m: H [m]; gravity: g [m/s^2];
    pancake_apex_m: one primary diameter [m]; shatter_fraction: the 0.9 of SPEC 10;
    energy_fraction: settled-energy threshold as a fraction of M V^2/2 (rule 5);
    settle_time_s: how long [s] a state must persist before it decides the regime.
    See the module docstring for the early-stop rules.
    """

    def __init__(
        self,
        impact_speed,
        *,
        domain_height_m=1e-3,
        gravity=GRAVITY,
        pancake_apex_m=5e-6,
        shatter_fraction=0.9,
        energy_fraction=1e-3,
        settle_time_s=50e-6,
    ):
        for name, value in (
            ("impact_speed", impact_speed),
            ("domain_height_m", domain_height_m),
            ("gravity", gravity),
            ("pancake_apex_m", pancake_apex_m),
            ("energy_fraction", energy_fraction),
        ):
            if not value > 0:
                raise InputError(f"{name} must be > 0, got {value}")
        if not settle_time_s >= 0:
            raise InputError(f"settle_time_s must be >= 0 s, got {settle_time_s}")
        self.impact_speed = impact_speed
        self.domain_height_m = domain_height_m
        self.gravity = gravity
        self.pancake_apex_m = pancake_apex_m
        self.shatter_fraction = shatter_fraction
        self.energy_fraction = energy_fraction
        self.settle_time_s = settle_time_s
        self._time = None
        self._labels = None
        self._partition_since = None
        self._first_contact_time = None
        self._lift_off_time = None
        self._cor = None
        self._first_flight_apex = None
        self._in_first_flight = False
        self._n_wall_impacts = 0
        self._largest_was_touching = False
        self._left_domain = False
        self._was_intact = False
        self._any_touch_time = None
        self._largest_touch_time = None
        self._low_energy_since = None
        self._sample = None

    def update(
        self,
        time_s,
        positions,
        velocities,
        radii,
        masses,
        active,
        bond_i,
        bond_j,
        wall_contact,
        angular_velocities=None,
        labels=None,
    ):
        """Record one sampled state at time `time_s` [s] (strictly increasing).

        positions [m], velocities [m/s], angular_velocities [rad/s]: (N, 3); radii [m],
        masses [kg]: (N,); active: (N,) bool, False once a particle has left the domain;
        bond_i, bond_j: bonded pairs (stretched bonds included); wall_contact: (N,) bool;
        labels: `fragment_labels` of these bonds when the caller has them (saves recomputing).
        """
        if self._time is not None and not time_s > self._time:
            raise InputError(f"sample times must increase, got {time_s} s after {self._time} s")
        masses = np.asarray(masses, dtype=np.float64)
        active = np.asarray(active, dtype=bool)
        touching = np.asarray(wall_contact, dtype=bool) & active
        if labels is None:
            labels = fragment_labels(masses.size, bond_i, bond_j)
        props = fragment_properties(labels, positions, velocities, radii, masses, touching, self.gravity)
        self._time = time_s
        self._track_partition(labels)
        self._track_contacts(props, touching, active)
        self._track_energy(props, labels, positions, velocities, angular_velocities, radii, masses, active)
        self._sample = _summarise(props, labels, active, self.domain_height_m)

    def decided(self):
        """(decided, reason): whether the regime can no longer change, by the rules of the module doc."""
        s = self._sample
        if s is None:
            return False, "no sample yet"
        if s["n_active"] == 0:
            return True, f"{self.regime()}: every particle has left the domain"
        if self._left_domain:
            return True, f"{self.regime()}: the intact agglomerate is leaving the domain"
        if self._first_contact_time is None:
            return False, "the agglomerate has not touched the wall yet"
        unchanged = self._time - self._partition_since
        if unchanged < self.settle_time_s:
            return False, f"the fragments changed {unchanged:.3g} s ago, within settle_time_s"
        f_b = s["broken_off_fraction"]
        largest_settled = self._settled_since(self._largest_touch_time)
        if f_b == 0 and self._in_first_flight and self._first_flight_apex >= self.domain_height_m:
            if largest_settled:
                apex = self._first_flight_apex
                return True, f"{self.regime()}: intact first flight, apex {apex:.4g} m >= H"
        if 0 < f_b < 0.5 and s["largest_escapes"] and largest_settled:
            return True, f"{self.regime()}: the largest fragment (f_b = {f_b:.4g}) leaves through the top"
        if f_b > 0 and s["all_escape"] and self._settled_since(self._any_touch_time):
            return True, f"{self.regime()}: every fragment leaves through the top"
        if self._settled_since(self._low_energy_since):
            return True, f"{self.regime()}: energy below {self.energy_fraction:g} of impact, largest on wall"
        return False, "the regime may still change"

    def regime(self):
        """Regime of SPEC 10 for the latest sample taken as the end state."""
        s = self._sample
        if s is None:
            raise InputError("regime() needs at least one sample; call update() first")
        return classify_regime(
            self._broken_off_fraction(),
            self._first_flight_apex,
            self._left_domain,
            s["largest_touches_wall"],
            s["largest_apex"],
            domain_height_m=self.domain_height_m,
            pancake_apex_m=self.pancake_apex_m,
            shatter_fraction=self.shatter_fraction,
        )

    def result(self):
        """Impact record (SPEC 9, 10); None marks a quantity not (yet) observed.

        cor: v_z,com/V of the intact agglomerate at lift-off; first_flight_apex_m [m];
        n_wall_impacts: flight-to-contact transitions of the largest fragment, the first
        contact included; lift_off_time_s, first_contact_time_s [s]; left_domain; and for
        the latest sample broken_off_fraction (0 once the intact agglomerate left the
        domain) and regime (its string value).
        """
        s = self._sample
        return {
            "cor": self._cor,
            "first_flight_apex_m": self._first_flight_apex,
            "n_wall_impacts": self._n_wall_impacts,
            "lift_off_time_s": self._lift_off_time,
            "first_contact_time_s": self._first_contact_time,
            "left_domain": self._left_domain,
            "broken_off_fraction": None if s is None else self._broken_off_fraction(),
            "regime": None if s is None else self.regime().value,
        }

    def _broken_off_fraction(self):
        """f_b of the latest sample; 0 once the intact agglomerate has left the domain (rule 1)."""
        return 0.0 if self._left_domain else self._sample["broken_off_fraction"]

    def _settled_since(self, start_time):
        """True when `start_time` [s] is set and at least settle_time_s before the latest sample."""
        return start_time is not None and self._time - start_time >= self.settle_time_s

    def _track_partition(self, labels):
        """Restart the settling clock whenever the fragment partition changes."""
        if self._labels is None or not np.array_equal(labels, self._labels):
            self._partition_since = self._time
        self._labels = labels

    def _track_contacts(self, props, touching, active):
        """First contact, lift-off with COR and first-flight apex, wall impacts, leaving the domain."""
        any_touching = bool(touching.any())
        largest_touching = bool(props.touches_wall[0])
        intact = props.size[0] == touching.size
        if largest_touching and not self._largest_was_touching:
            self._n_wall_impacts += 1
        self._largest_was_touching = largest_touching
        if any_touching and self._first_contact_time is None:
            self._first_contact_time = self._time
        elif self._first_contact_time is not None and not any_touching and self._lift_off_time is None:
            self._lift_off_time = self._time
            if intact:
                self._cor = float(props.velocity[0, 2] / self.impact_speed)
                self._first_flight_apex = float(props.apex[0])
                self._in_first_flight = True
        if largest_touching:
            self._in_first_flight = False
            self._largest_touch_time = self._time
        if any_touching:
            self._any_touch_time = self._time
        if not active.all() and (intact or self._was_intact):
            self._left_domain = True
        self._was_intact = intact

    def _track_energy(self, props, labels, positions, velocities, angular_velocities, radii, masses, active):
        """Start or reset the clock of rule 5 (largest on the wall, energy below threshold)."""
        if self._first_contact_time is None or not props.touches_wall[0]:
            self._low_energy_since = None
            return
        if angular_velocities is None:
            angular_velocities = np.zeros_like(np.asarray(velocities, dtype=np.float64))
        translational, rotational = kinetic_energies(
            velocities, angular_velocities, masses, radii, members=active
        )
        airborne = active & ~props.touches_wall[labels]
        height = np.asarray(positions, dtype=np.float64)[:, 2] - np.asarray(radii, dtype=np.float64)
        potential = self.gravity * float(np.dot(masses[airborne], np.maximum(height[airborne], 0.0)))
        impact_energy = 0.5 * masses.sum() * self.impact_speed**2
        lift_energy = props.mass[0] * self.gravity * self.pancake_apex_m
        if translational + rotational + potential <= min(self.energy_fraction * impact_energy, lift_energy):
            if self._low_energy_since is None:
                self._low_energy_since = self._time
        else:
            self._low_energy_since = None


def _summarise(props, labels, active, domain_height_m):
    """Scalars of one sample that the early-stop rules read."""
    n_particles = labels.size
    escapes = ~props.touches_wall & (props.velocity[:, 2] > 0) & (props.apex >= domain_height_m)
    in_domain = np.bincount(labels, weights=active, minlength=props.size.size) > 0
    return {
        "n_active": int(np.count_nonzero(active)),
        "broken_off_fraction": 1.0 - props.size[0] / n_particles,
        "largest_touches_wall": bool(props.touches_wall[0]),
        "largest_apex": float(props.apex[0]),
        "largest_escapes": bool(escapes[0]),
        "all_escape": bool(np.all(escapes | ~in_domain)),
    }
