"""Impact bookkeeping from sampled states: COR, first flight, wall impacts, steady state
(docs/model.md#impact-runs to #regimes).

The run loop calls `ImpactTracker.update` every sample interval with the current
state; the tracker never integrates. Sampling is discrete, so every event is seen at
the first sample after it happens:

- first wall contact: the first sample at which an active particle touches the wall;
- lift-off: the first later sample at which no active particle touches the wall and the
  centre of mass moves away from it. If the agglomerate is intact there (broken-off
  fraction 0), COR = v_z,com/V_c, V_c the normal speed at first contact (gravity has
  sped the body up over the gap: V_c = V_n + g t_contact), and the apex of its first
  flight, z_low + v_z,com^2/(2g), are taken at that sample (docs/model.md#impact-runs).
  A loss of contact with the centre of mass moving towards the wall (particles bouncing
  off it mid-impact), or one back on the wall within min(half its ballistic time
  2 v_z/g, W), is a bounce or a hop, not a lift-off: the next loss of contact is looked
  at afresh, and the COR stays null if none is a lift-off; a flight that leaves the
  domain is a lift-off however short. Gravity has slowed the body by at most
  g * (sample interval) since the true lift-off, so the COR is low by up to
  g*dt_sample/V_c (5e-6 m/s for 100 steps of 5.3e-9 s); the apex is a flight invariant
  and not affected. A contact shorter than the sample interval can
  be missed altogether.

Steady state (docs/model.md#impact-runs): `decided` says whether the outcome is settled, i.e. whether
the regime (docs/model.md#regimes) and the fragment partition can no longer change. No rule can be proved
from sampled kinematics alone, because the tracker cannot see the elastic energy stored
in the bonds; the rules are therefore conservative, and each needs its state to have
held at every sample, with the fragment partition unchanged, for the settling window
`settle_time_s` (W, below):

1. Every particle has left the domain: nothing can change. Or the intact agglomerate
   has started to leave it (a particle left while it was intact at this or the previous
   sample): rebound (docs/model.md#regimes), and particles outside no longer interact. Bonds cut
   across the domain boundary as it leaves do not count as breakage: the regime and
   `result` use f_b = 0 from then on. Neither case needs the window.
2. Each body (fragment with a particle in the domain) is either *leaving* or *staying*.
   A leaving body touches no wall and its ballistic path leaves the domain before it
   comes back to the wall: moving up with apex >= H (docs/model.md#regimes), or, with
   `domain_half_width_m`, crossing a side first. Every other body stays.
3. The staying bodies are at rest: their kinetic energy (translation, plus rotation when
   angular velocities are given) plus the potential energy M g z_low of the staying
   bodies in flight (what landing releases) is at most sum_i f max(m_i V^2/2, m_i g R_i)
   over their particles, f = `energy_fraction` (3a); and the largest fragment, if it stays,
   has too little energy of its centre of mass to rise above `pancake_apex_m`:
   v_com^2/2 + g z_low <= g pancake_apex_m, and, on the wall (more than two particles),
   its centre of mass lies above the polygon of its wall contacts, so that it cannot tip
   over (a slow motion, time scale sqrt(D/g) ~ ms, that would pass any window of wall
   periods while it balances).
   The floor is per particle and has two scales: the impact's m V^2/2, and gravity's
   m g R, which is the larger below V = sqrt(2 g R) (7 mm/s for R = 2.5 um; at
   0.002 m/s m g R is 12 times m V^2/2, so a floor relative to M V^2/2 alone would ask
   the agglomerate to come to rest below the energy its own weight keeps moving).
   f = 1e-3 is an r.m.s. speed of 3 % of V above 7 mm/s and of 0.22 mm/s (2.5 nm of
   lift per primary) below. No staying body (every body leaving) satisfies 3 trivially:
   that is the escape rule, and the rule for the intact rebound (apex >= H in its first
   flight) and for fragments all flying off through the top.
   Or (3b, with `bond_energy_j`): a single body stays, and its energy (as above, plus the
   M g (z_com - z_low) a fall or a tipping over of its centre of mass could release) is
   below the work W_b to break one bond, and, if it is the largest fragment, it cannot
   rise above `pancake_apex_m`. Then no bond can break and there is nothing to merge
   with: the partition and the regime are fixed though the body still moves (a
   60-primary agglomerate rocking on the non-adhesive wall after 0.002 m/s keeps ~1e-17 J
   for more than 10 ms, a quarter of one bond at gamma = 0.02 J/m^2 with its fall
   included). At low gamma W_b is tiny and 3a decides.
4. Rules 2-3 hold at every sample for W and the partition has not changed for W. The
   window spans several oscillations of the agglomerate on the wall (the impact run
   sets it from the agglomerate, `ImpactRun.settle_window`), and excludes the instant of
   maximum compression, where the kinetic energy passes through a minimum while the
   energy sits in the bonds.

A staying body in flight (a fragment thrown up that will fall back) counts with its
potential energy, so at low V it blocks settling until it has landed; slowly drifting
fragments may still merge or a weak bond break after the window, which the window makes
unlikely. `decided` says which condition is failing (a run that reaches its cap reports it).
"""

import math

import numpy as np

from agglodem.analysis.fragments import GRAVITY, fragment_labels, fragment_properties
from agglodem.analysis.measures import kinetic_energies, rigid_body_spin
from agglodem.analysis.regimes import classify_regime
from agglodem.errors import InputError


class ImpactTracker:
    """Follows one impact through sampled states (docs/model.md#impact-runs to #regimes).

    impact_speed: V [m/s] at release; normal_speed: its component V_n [m/s] towards the wall
    (None: V, a normal impact); contact_speed: V_c [m/s], the centre of mass's normal speed when
    it reaches the wall, V_n plus what gravity added over the gap (None: V_n); the COR is
    v_z/V_c; tangent: the unit vector of the incoming tangential
    velocity V_t = V sin(angle) (None: a normal impact; the tangential COR is v_com . t / V_t at
    lift-off); domain_height_m: H [m]; domain_half_width_m: half width [m] of
    the domain around x = y = 0 (None: bodies leaving through a side are not foreseen);
    domain_xy_m: (x_lo, x_hi, y_lo, y_hi) [m] of the domain's sides instead (an oblique
    impact's box is longer on the side the agglomerate slides to);
    gravity: g [m/s^2]; pancake_apex_m: one primary diameter [m]; shatter_fraction: the 0.9
    of the shattering rule (docs/model.md#regimes); energy_fraction: f of the settling floor
    f max(m V^2/2, m g R) per particle;
    settle_time_s: the settling window W [s]; bond_energy_j: the work W_b [J] to break one
    bond (None: rule 3b off). See the module docstring for the rules.
    """

    def __init__(
        self,
        impact_speed,
        *,
        normal_speed=None,
        contact_speed=None,
        tangent=None,
        domain_height_m=1e-3,
        domain_half_width_m=None,
        domain_xy_m=None,
        gravity=GRAVITY,
        pancake_apex_m=5e-6,
        shatter_fraction=0.9,
        energy_fraction=1e-3,
        settle_time_s=50e-6,
        bond_energy_j=None,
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
        if domain_half_width_m is not None and not domain_half_width_m > 0:
            raise InputError(f"domain_half_width_m must be > 0, got {domain_half_width_m}")
        if not settle_time_s >= 0:
            raise InputError(f"settle_time_s must be >= 0 s, got {settle_time_s}")
        normal_speed = impact_speed if normal_speed is None else normal_speed
        if not 0 < normal_speed <= impact_speed:
            raise InputError(f"normal_speed must be in (0, impact_speed = {impact_speed}], got {normal_speed}")
        contact_speed = normal_speed if contact_speed is None else contact_speed
        if not contact_speed >= normal_speed:
            raise InputError(f"contact_speed must be >= normal_speed = {normal_speed} (gravity speeds the approach "
                             f"up), got {contact_speed}")
        self.impact_speed = impact_speed
        self.normal_speed = normal_speed
        self.contact_speed = contact_speed
        self.tangent = None if tangent is None else np.asarray(tangent, dtype=np.float64)
        self.domain_height_m = domain_height_m
        self.domain_half_width_m = domain_half_width_m
        if domain_xy_m is None and domain_half_width_m is not None:
            domain_xy_m = (-domain_half_width_m, domain_half_width_m, -domain_half_width_m, domain_half_width_m)
        self.domain_xy_m = None if domain_xy_m is None else tuple(float(c) for c in domain_xy_m)
        self.gravity = gravity
        self.pancake_apex_m = pancake_apex_m
        self.shatter_fraction = shatter_fraction
        self.energy_fraction = energy_fraction
        self.settle_time_s = settle_time_s
        self.bond_energy_j = bond_energy_j
        self._time = None
        self._labels = None
        self._partition_since = None
        self._first_contact_time = None
        self._lift_off_time = None
        self._cor = None
        self._first_flight_apex = None
        self._lift_off_velocity = None  # centre-of-mass velocity [m/s] of the intact agglomerate at lift-off
        self._lift_off_spin = None  # its angular velocity [rad/s] about its centre of mass
        self._first_flight_end_time = None
        self._in_first_flight = False
        self._rejected_lift_off = None  # why the first loss of contact was not a lift-off
        self._n_wall_impacts = 0
        self._largest_was_touching = False
        self._left_domain = False
        self._was_intact = False
        self._rest_since = None
        self._sample = None

    def __setstate__(self, state):
        """A tracker pickled in a checkpoint before oblique impacts: a normal impact's defaults; one
        from before V_c divided its COR by V_n, so V_c = V_n until the run rebases it on V_c."""
        self.__dict__.update(state)
        defaults = {"normal_speed": self.impact_speed, "tangent": None, "_lift_off_velocity": None,
                    "_lift_off_spin": None}
        for name, value in defaults.items():
            self.__dict__.setdefault(name, value)
        if "contact_speed" not in self.__dict__:  # see `rebase_contact_speed`
            self.contact_speed = self.normal_speed
        if "domain_xy_m" not in self.__dict__:
            hw = self.domain_half_width_m
            self.domain_xy_m = None if hw is None else (-hw, hw, -hw, hw)

    def rebase_contact_speed(self, contact_speed):
        """Divide the COR by `contact_speed` [m/s] from now on, and a COR already taken too (a tracker
        from a checkpoint written before V_c divided by V_n)."""
        if self._cor is not None:
            self._cor *= self.contact_speed / contact_speed
        self.contact_speed = contact_speed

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
        lifted = self._track_contacts(props, touching, active)
        if lifted:
            self._lift_off_spin = rigid_body_spin(positions, velocities, angular_velocities, masses, radii)
        self._sample = _summarise(props, labels, active, self.domain_height_m)
        self._sample.update(self._rest_state(props, labels, positions, velocities, angular_velocities, radii,
                                             masses, active, touching))
        if self._first_contact_time is not None and self._sample["at_rest"]:
            if self._rest_since is None:
                self._rest_since = self._time
        else:
            self._rest_since = None

    def decided(self):
        """(decided, reason): whether the outcome is settled, by the rules of the module doc.

        The reason starts with the regime when decided; otherwise it says what is missing.
        """
        s = self._sample
        if s is None:
            return False, "no sample yet"
        if s["n_active"] == 0:
            return True, f"{self.regime()}: every particle has left the domain"
        if self._left_domain:
            return True, f"{self.regime()}: the intact agglomerate is leaving the domain"
        if self._first_contact_time is None:
            return False, "the agglomerate has not touched the wall yet"
        if not s["at_rest"]:
            return False, s["why_not"]
        return settling_verdict(self._time, self._partition_since, self._rest_since, self.settle_time_s, s["what"],
                                self.regime)

    @property
    def partition_last_changed_s(self):
        """Time [s] of the sample at which the fragment partition last changed (None before a sample)."""
        return self._partition_since

    def regime(self):
        """The regime (docs/model.md#regimes) of the latest sample taken as the end state."""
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
        """Impact record (docs/model.md#measurements, #regimes); None marks a quantity not (yet) observed.

        cor: v_z,com/V_c of the intact agglomerate at lift-off; first_flight_apex_m [m];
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

    def restitution(self):
        """(cor, note): the COR (docs/model.md#impact-runs) where the intact agglomerate lifted off, else (None, why).

        Losing contact with the wall is not lifting off: during the impact, and on the wall at
        low V, particles bounce off the wall while the agglomerate stays (a literal "first
        instant at which no particle touches" then falls mid-impact). A loss of contact is a
        lift-off when the centre of mass moves away from the wall (v_z > 0) and the flight
        lasts at least half of its ballistic time 2 v_z/g or the settling window, whichever
        is shorter (a hop on the wall lasts less than a wall period); the COR is that of the
        first lift-off, and the note says why the first loss of contact was not one.
        """
        if self._first_contact_time is None:
            return None, "the agglomerate never touched the wall"
        if self._lift_off_time is None:
            if self._rejected_lift_off is not None:
                return None, self._rejected_lift_off
            return None, "never lifted off: a particle touched the wall at every sample after the first contact"
        if self._cor is None:
            return None, "the agglomerate had broken when it first lost contact with the wall"
        vz = self._cor * self.contact_speed
        needed = min(0.5 * 2.0 * vz / self.gravity, self.settle_time_s)
        # a body that left the domain in its first flight cannot come back: a flight, however short
        if (self._first_flight_end_time is None and not self._left_domain
                and self._time - self._lift_off_time < needed):
            return None, (f"the run ended {self._time - self._lift_off_time:.3g} s into the first flight ({self._ratio} = "
                          f"{self._cor:.3g}), too soon to tell a lift-off from a hop on the wall ({needed:.3g} s)")
        return self._cor, ""

    #: How messages name the COR: v_z over V_c, the normal speed at first contact.
    _ratio = "v_z/V_c"

    def rebound(self):
        """The intact agglomerate's rebound (docs/oblique.md), where `restitution` gives a COR, else Nones
        and why: {tangential_restitution: v_com . t / V_t at lift-off (None at normal incidence),
        rebound_angle_deg: the angle of v_com from the wall normal, spin_rad_s: its angular velocity
        [rad/s] about its centre of mass, a 3-vector, note}."""
        cor, note = self.restitution()
        empty = {"tangential_restitution": None, "rebound_angle_deg": None, "spin_rad_s": None}
        if cor is None:
            return {**empty, "note": note}
        v = self._lift_off_velocity
        if v is None:  # lifted off in a run resumed from a checkpoint older than these fields
            return {**empty, "note": "not recorded: the lift-off came before a resume from an older checkpoint"}
        tangential = v.copy()
        tangential[2] = 0.0
        out = {"tangential_restitution": None,
               "rebound_angle_deg": float(np.degrees(np.arctan2(np.linalg.norm(tangential), v[2]))),
               "spin_rad_s": [float(c) for c in self._lift_off_spin], "note": ""}
        v_t = math.sqrt(max(self.impact_speed**2 - self.normal_speed**2, 0.0))
        if self.tangent is None or v_t == 0.0:
            out["note"] = "a normal impact: no tangential COR"
        else:
            out["tangential_restitution"] = float(v @ self.tangent) / v_t
        return out

    def _broken_off_fraction(self):
        """f_b of the latest sample; 0 once the intact agglomerate has left the domain (rule 1)."""
        return 0.0 if self._left_domain else self._sample["broken_off_fraction"]

    def _track_partition(self, labels):
        """Restart the settling clock whenever the fragment partition changes."""
        if self._labels is None or not np.array_equal(labels, self._labels):
            self._partition_since = self._time
        self._labels = labels

    def _track_contacts(self, props, touching, active):
        """First contact, lift-off with COR and first-flight apex, wall impacts, leaving the domain.
        True when the intact agglomerate lifted off at this sample."""
        lifted = False
        any_touching = bool(touching.any())
        largest_touching = bool(props.touches_wall[0])
        intact = props.size[0] == touching.size
        if largest_touching and not self._largest_was_touching:
            self._n_wall_impacts += 1
        self._largest_was_touching = largest_touching
        if any_touching and self._first_contact_time is None:
            self._first_contact_time = self._time
        elif self._first_contact_time is not None and not any_touching and self._lift_off_time is None:
            vz = float(props.velocity[0, 2])
            if intact and vz <= 0.0:
                # particles bounced off the wall while the centre of mass still moves towards it:
                # not a lift-off; the next loss of contact is looked at afresh
                if self._rejected_lift_off is None:
                    self._rejected_lift_off = (
                        f"never lifted off: when it first lost contact with the wall (t = {self._time:.4g} s) its "
                        f"centre of mass moved towards the wall ({self._ratio} = {vz / self.contact_speed:.3g}): a bounce "
                        f"of particles, not a flight")
            else:
                self._lift_off_time = self._time
                if intact:
                    self._cor = vz / self.contact_speed
                    self._first_flight_apex = float(props.apex[0])
                    self._lift_off_velocity = props.velocity[0].copy()
                    self._in_first_flight = True
                    lifted = True
        if largest_touching:
            if self._in_first_flight:
                lasted = self._time - self._lift_off_time
                vz = self._cor * self.contact_speed
                flight = 2.0 * vz / self.gravity
                if lasted < min(0.5 * flight, self.settle_time_s):
                    # back on the wall within a fraction of its ballistic time: a hop, not a flight
                    if self._rejected_lift_off is None:
                        self._rejected_lift_off = (
                            f"never lifted off: it lost contact with the wall for {lasted:.3g} s, where a flight at "
                            f"v_z = {vz:.3g} m/s ({self._ratio} = {self._cor:.3g}) lasts {flight:.3g} s: a vibration on "
                            f"the wall, not a flight")
                    self._lift_off_time = None
                    self._cor = None
                    self._first_flight_apex = None
                    self._lift_off_velocity = self._lift_off_spin = None
                else:
                    self._first_flight_end_time = self._time
            self._in_first_flight = False
        if not active.all() and (intact or self._was_intact):
            self._left_domain = True
        self._was_intact = intact
        return lifted

    def _leaving(self, props):
        """(F,) bool: in flight on a ballistic path that leaves the domain before it meets the wall again."""
        up = ~props.touches_wall & (props.velocity[:, 2] > 0) & (props.apex >= self.domain_height_m)
        if self.domain_xy_m is None:
            return up
        vz = props.velocity[:, 2]
        z_low = np.maximum(props.z_low, 0.0)
        landing = (vz + np.sqrt(vz * vz + 2.0 * self.gravity * z_low)) / self.gravity
        x = props.centre[:, :2] + props.velocity[:, :2] * landing[:, None]
        x_lo, x_hi, y_lo, y_hi = self.domain_xy_m
        outside = (x[:, 0] < x_lo) | (x[:, 0] > x_hi) | (x[:, 1] < y_lo) | (x[:, 1] > y_hi)
        side = ~props.touches_wall & outside
        return up | side

    def _rest_state(self, props, labels, positions, velocities, angular_velocities, radii, masses, active,
                    touching):
        """Rules 2 and 3 of the module doc for this sample: at_rest, what holds, why not."""
        in_domain = np.bincount(labels, weights=active, minlength=props.size.size) > 0
        leaving = in_domain & self._leaving(props)
        staying = in_domain & ~leaving
        members = active & staying[labels]
        if angular_velocities is None:
            angular_velocities = np.zeros_like(np.asarray(velocities, dtype=np.float64))
        translational, rotational = (kinetic_energies(velocities, angular_velocities, masses, radii, members=members)
                                     if members.any() else (0.0, 0.0))
        radii = np.asarray(radii, dtype=np.float64)
        # what a staying body in flight releases when it lands: M g z_low (its lowest surface)
        airborne = staying & ~props.touches_wall
        potential = self.gravity * float(np.dot(props.mass[airborne], np.maximum(props.z_low[airborne], 0.0)))
        per_mass = np.maximum(0.5 * self.impact_speed**2, self.gravity * radii[members])
        floor = self.energy_fraction * float(np.dot(masses[members], per_mass))
        energy = translational + rotational + potential
        n_leaving, n_staying = int(np.count_nonzero(leaving)), int(np.count_nonzero(staying))
        if n_staying == 1 and self.bond_energy_j is not None:
            # rule 3b: one body stays, with too little energy to break a bond or to rise
            b = int(np.flatnonzero(staying)[0])
            fall = self.gravity * props.mass[b] * max(props.centre[b, 2] - max(props.z_low[b], 0.0), 0.0)
            lift = 0.5 * float(props.velocity[b] @ props.velocity[b]) / self.gravity + max(props.z_low[b], 0.0)
            locked = energy + fall
            if locked < self.bond_energy_j and (b != 0 or lift <= self.pancake_apex_m):
                what = (f"the one body that stays cannot break a bond (its energy, a fall of its centre of mass "
                        f"included, is {locked / self.bond_energy_j:.3g} of one bond's)")
                if n_leaving:
                    what = f"{n_leaving} bodies leave the domain in flight; {what}"
                return {"at_rest": True, "why_not": "", "what": what,
                        "energy_over_floor": energy / floor if floor > 0 else 0.0,
                        "n_leaving": n_leaving, "n_staying": n_staying}
        why_not = ""
        if energy > floor:  # (floor > 0: a staying body has a particle in the domain)
            why_not = (f"the energy of the bodies that stay, {energy:.3g} J, is {energy / floor:.3g} times the "
                       f"floor {floor:.3g} J")
        if staying[0]:
            lift = 0.5 * float(props.velocity[0] @ props.velocity[0]) / self.gravity + max(props.z_low[0], 0.0)
            if lift > self.pancake_apex_m:
                why_not = why_not or (f"the largest fragment could still rise to {lift:.3g} m, above "
                                      f"pancake_apex_m {self.pancake_apex_m:.3g} m")
            elif props.touches_wall[0] and props.size[0] > 2:
                feet = np.asarray(positions, dtype=np.float64)[(labels == 0) & touching, :2]
                if not _above_support(props.centre[0, :2], feet):
                    why_not = why_not or (f"the largest fragment is not supported: its centre of mass is not "
                                          f"above the polygon of its {len(feet)} wall contacts (it may tip over)")
        if n_staying == 0:
            what = ("the intact agglomerate leaves the domain in flight" if props.size[0] == labels.size
                    else f"every body in the domain ({n_leaving}) leaves it in flight")
        elif n_leaving == 0:
            what = f"the bodies on the wall are at rest (energy {energy / floor:.3g} of the floor)"
        else:
            what = (f"{n_leaving} bodies leave the domain in flight and {n_staying} stay, at rest "
                    f"(energy {energy / floor:.3g} of the floor)")
        return {"at_rest": not why_not, "why_not": why_not, "what": what,
                "energy_over_floor": energy / floor if floor > 0 else 0.0,
                "n_leaving": n_leaving, "n_staying": n_staying}


def settling_verdict(time_s, partition_since_s, holding_since_s, window_s, what, outcome):
    """(decided, reason) once a state `what` has held since `holding_since_s` [s] and the fragment
    partition has not changed since `partition_since_s`, both for the window `window_s`, at `time_s`;
    the reason starts with `outcome()` when decided. (The wall's rules and a collision's share it.)"""
    unchanged = time_s - partition_since_s
    if unchanged < window_s:
        return False, f"the fragments changed {unchanged:.3g} s ago, within the settling window {window_s:.3g} s"
    held = time_s - holding_since_s
    if held < window_s:
        return False, f"{what} for {held:.3g} s of the settling window {window_s:.3g} s"
    return True, f"{outcome()}: {what}, fragments unchanged for {unchanged:.3g} s"


def _above_support(point, feet):
    """True when `point` (x, y) lies inside the convex hull of `feet` ((K, 2), K >= 3; on its edge counts).

    A rigid body on a plane is at rest only with its centre of mass above the polygon of its
    contacts; one balanced on one or two contacts tips over, slowly (time scale sqrt(D/g),
    2-3 ms), which a settling window of wall periods would not see.
    """
    if len(feet) < 3:
        return False
    pts = sorted(map(tuple, np.asarray(feet, dtype=np.float64)))
    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    lower, upper = [], []
    for q in pts:  # Andrew's monotone chain
        while len(lower) >= 2 and cross(lower[-2], lower[-1], q) <= 0:
            lower.pop()
        lower.append(q)
    for q in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], q) <= 0:
            upper.pop()
        upper.append(q)
    hull = lower[:-1] + upper[:-1]  # counter-clockwise
    if len(hull) < 3:
        return False  # collinear contacts: a line, not a polygon
    x = (float(point[0]), float(point[1]))
    return all(cross(hull[k], hull[(k + 1) % len(hull)], x) >= 0 for k in range(len(hull)))


def _summarise(props, labels, active, domain_height_m):
    """Scalars of one sample that the rules and the regime read."""
    n_particles = labels.size
    return {
        "n_active": int(np.count_nonzero(active)),
        "broken_off_fraction": 1.0 - props.size[0] / n_particles,
        "largest_touches_wall": bool(props.touches_wall[0]),
        "largest_apex": float(props.apex[0]),
    }
