"""The adaptive time step of an impact run (docs/model.md, "Time step").

The paper fixes dt per impact speed (Table 2): 1.1e-9 s at V > 0.5 m/s is 0.021 of the
Rayleigh time T_R, chosen for the first microseconds of a 5 m/s impact; most of a run to
steady state moves far slower. `AdaptiveStep` re-chooses dt at the start of every sample
interval from the state then, as the largest step that

- stays at most the paper's own largest step, Table 2's 1.3e-8 s at V <= 0.02 m/s (0.247 T_R;
  for another material the same fraction of its T_R);
- resolves the shortest bonded-contact period 2 pi sqrt(m*/k_max) (k_max the stiffest bonded
  pair now) with `STEPS_PER_BOND_PERIOD` steps (14: the paper's 1.3e-8 s resolves a gamma = 1
  bond with 13.7);
- resolves the Hertz collision at the fastest approach any contact can have,
  2 max|v_i| between primaries (listed now or not) and max|v_i| against a (resting) wall, with
  `STEPS_PER_COLLISION` steps (20; Table 2 gives 22-600 at the paper's speeds, Hertz being
  the shortest contact: adhesion lengthens it);
- closes or opens no gap faster per step than the paper's first step does: u dt <= V dt_T2(V),
  u the fastest relative speed of a listed pair (all pairs within the skin, every bond among
  them) or approach to a wall; at release the agglomerate nears the wall by V dt_T2(V) a step.
  While the primaries move at the impact speed the step is the paper's; it grows as the motion
  slows. A bond then nears tear-off (alpha_F, nanometres) no faster per step than at the paper's
  step, so sticking and breakage stay as finely resolved as with the fixed step (with the Hertz
  rule alone a pair at the sticking speed moved twice as far a step, and its sticking velocity
  came out 0.5 % high instead of 0.2 % low). Relative speeds, not the particles' own: a body
  flying off whole needs no finer step;
- lets no pair close by more than `SKIN_FRACTION_PER_STEP` of the Verlet skin in one step,
  2 max|v_i| dt <= f skin, so that no pair the list has not seen can pass into contact unseen,

never below the Table 2 step of the run's V (the floor: the paper's step is never refined)
and growing by at most `GROWTH_PER_INTERVAL` from one interval to the next (shrinking at
once). An interval is round(Ts / dt) steps of that dt (Ts the sample interval), so samples
fall about Ts apart, as with the fixed step; where the floor wins throughout, the run steps
exactly as the fixed Table 2 run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..physics.materials import effective_modulus
from ..physics.species import check_materials, species_wall_materials

STEPS_PER_BOND_PERIOD = 14.0
STEPS_PER_COLLISION = 20.0
SKIN_FRACTION_PER_STEP = 0.25
GROWTH_PER_INTERVAL = 1.25

#: A Hertz impact lasts HERTZ_DURATION alpha_max / v (Johnson, Contact Mechanics, eq. 11.24: 2.94).
HERTZ_DURATION = 2.9432


def hertz_collision_time(speed, effective_mass, effective_radius, modulus):
    """Duration [s] of an elastic Hertz impact at approach speed `speed` [m/s] (m* [kg], R* [m], E* [Pa]):
    2.94 alpha_max / v with alpha_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5)."""
    if speed <= 0.0:
        return math.inf
    alpha_max = (15.0 * effective_mass * speed * speed / (16.0 * modulus * math.sqrt(effective_radius))) ** 0.4
    return HERTZ_DURATION * alpha_max / speed


def relative_speed(sim) -> float:
    """The fastest relative speed [m/s] of a listed pair of active particles, or approach to a wall."""
    v, active = sim.velocities, sim.active
    i, j = sim.pair_i, sim.pair_j
    both = active[i] & active[j]
    dv = v[j[both]] - v[i[both]]
    u = float(np.sqrt(np.einsum("ij,ij->i", dv, dv).max())) if dv.size else 0.0
    for wall in sim.walls:
        approach = -(v[active] @ np.asarray(wall.normal, dtype=np.float64))
        if approach.size:
            u = max(u, float(approach.max()))
    return u


@dataclass
class StepRecord:
    """What the adaptive step is doing (kept in the run's checkpoint): the current interval, the extremes."""

    dt_s: float
    #: the step that ends the current interval, a sample (0: none started yet)
    interval_end_step: int = 0
    dt_min_s: float = math.inf
    dt_max_s: float = 0.0
    #: the rule that set the current step: "floor", "cap", "bond", "collision",
    #: "displacement", "skin" or "growth"
    limited_by: str = "floor"


class AdaptiveStep:
    """Chooses dt per sample interval for one simulation (see the module docstring).

    dt_floor [s]: the Table 2 step of the run's V; dt_cap [s]: the largest step (Table 2's at
    V <= 0.02 m/s); sample_interval [s]; impact_speed: the run's V [m/s]; material: the particles'
    and the wall's properties (a `Material`, or one per species); radii [m], masses [kg] of the
    primaries; skin [m]: the Verlet skin.
    """

    def __init__(self, dt_floor, dt_cap, sample_interval, material, radii, masses, skin, impact_speed):
        self.dt_floor = float(dt_floor)
        self.impact_speed = float(impact_speed)
        self.sample_interval = float(sample_interval)
        self.dt_cap = float(dt_cap)
        m, r = float(np.min(masses)), float(np.min(radii))
        # with several materials, the stiffest pair and wall contacts (docs/mixtures.md)
        materials = species_wall_materials(check_materials(material))
        pair_modulus = max(effective_modulus(a.youngs_modulus, a.poisson_ratio, b.youngs_modulus, b.poisson_ratio)
                           for a in materials for b in materials)
        wall_modulus = max(effective_modulus(a.youngs_modulus, a.poisson_ratio, a.wall_modulus, a.wall_poisson)
                           for a in materials)
        self._pair = (0.5 * m, 0.5 * r, pair_modulus)
        self._wall = (m, r, wall_modulus)
        self._bond_mass = 0.5 * m
        self.skin = float(skin)

    def first_record(self) -> StepRecord:
        """The record before the first interval: the step grows from the floor."""
        return StepRecord(dt_s=self.dt_floor)

    def wanted(self, sim):
        """(dt [s], the rule that sets it): the largest step the rules allow in the state of `sim`."""
        v, active = sim.velocities, sim.active
        speeds = np.sqrt(np.einsum("ij,ij->i", v, v))[active]
        v_max = float(speeds.max()) if speeds.size else 0.0
        limits = {"cap": self.dt_cap}
        k_max = sim._max_contact_stiffness()
        if k_max > 0.0:
            limits["bond"] = 2.0 * math.pi * math.sqrt(self._bond_mass / k_max) / STEPS_PER_BOND_PERIOD
        if v_max > 0.0:
            limits["collision"] = min(hertz_collision_time(2.0 * v_max, *self._pair),
                                      hertz_collision_time(v_max, *self._wall)) / STEPS_PER_COLLISION
            limits["skin"] = SKIN_FRACTION_PER_STEP * self.skin / (2.0 * v_max)
        u = relative_speed(sim)
        if u > 0.0:
            limits["displacement"] = self.dt_floor * self.impact_speed / u
        rule = min(limits, key=limits.get)
        return limits[rule], rule

    def ensure_interval(self, sim, record: StepRecord) -> StepRecord:
        """The record of the interval `sim` is in: `record` itself while it lasts, at its end (a
        sample) the next interval's (`start_interval`)."""
        return self.start_interval(sim, record) if record.interval_end_step <= sim.step else record

    def start_interval(self, sim, record: StepRecord) -> StepRecord:
        """At a sample: choose the step of the interval that starts now, set it on `sim` (only if it
        changes, so a run whose floor always wins steps exactly as the fixed Table 2 run), and return
        the new record. The interval is round(sample_interval / dt) steps."""
        dt, rule = self.wanted(sim)
        if GROWTH_PER_INTERVAL * record.dt_s < dt:
            dt, rule = GROWTH_PER_INTERVAL * record.dt_s, "growth"
        if dt <= self.dt_floor:
            dt, rule = self.dt_floor, "floor"
        if dt != sim.dt:
            sim.dt = dt
        n = max(1, round(self.sample_interval / dt))
        return StepRecord(dt_s=dt, interval_end_step=sim.step + n, dt_min_s=min(record.dt_min_s, dt),
                          dt_max_s=max(record.dt_max_s, dt), limited_by=rule)


def run_adaptive(sim, stepper: AdaptiveStep, duration, *, record: StepRecord | None = None, chunk=None,
                 until=None) -> StepRecord:
    """Advance `sim` by `duration` [s] of simulated time, interval by interval, each step chosen by
    `stepper` (an impact run does the same in its own loop, with samples at the interval ends).

    record: where a previous call left off (None: start from the floor). chunk: steps between
    calls of until(sim), which may return True to stop (None: once per interval). Returns the record.
    """
    record = stepper.first_record() if record is None else record
    end = sim.time + float(duration)
    while sim.time < end:
        record = stepper.ensure_interval(sim, record)
        todo = record.interval_end_step - sim.step
        sim.run_steps(todo if chunk is None else min(chunk, todo))
        if until is not None and until(sim):
            break
    return record
