"""ImpactTracker on synthetic trajectories of a rigid 2x2x2 cluster (SPEC 8-10)."""

import itertools

import numpy as np
import pytest

from agglodem.analysis.regimes import Regime
from agglodem.analysis.tracker import ImpactTracker
from agglodem.errors import InputError

G = 9.81
R = 2.5e-6
MASS = 9.752e-14
H = 1e-3
DT = 1e-7  # sample interval [s]
SETTLE = 1e-6  # settle_time_s [s]: ten samples

# cube of touching spheres, bottom layer resting exactly on z = R
LATTICE = np.array(list(itertools.product((0.0, 2 * R), (0.0, 2 * R), (R, 3 * R))))
EDGES = np.array([(a, b) for a, b in itertools.combinations(range(8), 2)
                  if np.isclose(np.linalg.norm(LATTICE[a] - LATTICE[b]), 2 * R)])  # fmt: skip
CORNER = 7  # (2R, 2R, 3R), top corner


def state(z_low, vz, detached=(), active=None, corner_lift=0.0, corner_vz=None, cut_across=None):
    """Keyword arguments of `update` for the cluster with its lowest surface at z_low [m], moving at vz.

    detached: particles whose bonds are cut; cut_across: (8,) bool, cut the bonds between
    the True and the False particles; corner_lift [m] and corner_vz [m/s] move the top
    corner on its own.
    """
    positions = LATTICE + np.array([0.0, 0.0, z_low])
    positions[CORNER, 2] += corner_lift
    velocities = np.zeros((8, 3))
    velocities[:, 2] = vz
    if corner_vz is not None:
        velocities[CORNER, 2] = corner_vz
    keep = ~np.isin(EDGES, detached).any(axis=1)
    if cut_across is not None:
        keep &= cut_across[EDGES[:, 0]] == cut_across[EDGES[:, 1]]
    radii = np.full(8, R)
    return dict(
        positions=positions,
        velocities=velocities,
        radii=radii,
        masses=np.full(8, MASS),
        active=np.ones(8, dtype=bool) if active is None else active,
        bond_i=EDGES[keep, 0],
        bond_j=EDGES[keep, 1],
        wall_contact=positions[:, 2] < radii,
    )


def impact(tracker, speed, cor, contact_vz_fractions=(-0.5, 0.0, 0.25, 0.4)):
    """Fall at `speed`, touch the wall for len(contact_vz_fractions) samples, lift off at cor*speed.

    Samples k = 0, 1 fall, k = 2.. touch (z_low = -1 nm), the next sample is lift-off with
    z_low = 0 (not touching) and v_z = cor*speed. Returns the lift-off sample index.
    """
    t_contact = 2 * DT
    gap = speed * t_contact + 0.5 * G * t_contact**2
    for k in range(2):
        t = k * DT
        tracker.update(k * DT, **state(gap - speed * t - 0.5 * G * t**2, -speed - G * t))
    for k, fraction in enumerate(contact_vz_fractions, start=2):
        tracker.update(k * DT, **state(-1e-9, fraction * speed))
        assert tracker.decided()[0] is False  # zero kinetic energy at k = 3 decides nothing
    k_lift = 2 + len(contact_vz_fractions)
    tracker.update(k_lift * DT, **state(0.0, cor * speed))
    return k_lift


def fly(tracker, k_lift, speed, cor, k, **kwargs):
    """Sample k of the ballistic first flight that began at sample k_lift."""
    tau = (k - k_lift) * DT
    tracker.update(k * DT, **state(cor * speed * tau - 0.5 * G * tau**2, cor * speed - G * tau, **kwargs))


def test_ballistic_rebound_gives_cor_and_apex_to_float_precision():
    tracker = ImpactTracker(1.0, settle_time_s=SETTLE)
    k_lift = impact(tracker, 1.0, 0.5)
    result = tracker.result()
    assert result["cor"] == pytest.approx(0.5, rel=1e-15, abs=0.0)
    assert result["first_flight_apex_m"] == pytest.approx(0.5**2 / (2 * G), rel=1e-15, abs=0.0)
    assert result["first_contact_time_s"] == 2 * DT
    assert result["lift_off_time_s"] == k_lift * DT
    assert result["n_wall_impacts"] == 1
    assert result["left_domain"] is False
    assert result["broken_off_fraction"] == 0.0


def test_rebound_is_decided_after_settling_in_a_first_flight_that_reaches_the_top():
    tracker = ImpactTracker(1.0, settle_time_s=SETTLE, domain_height_m=H)
    k_lift = impact(tracker, 1.0, 0.5)  # apex 12.7 mm > H
    last_touch = k_lift - 1
    for k in range(k_lift + 1, last_touch + 6):  # in flight < SETTLE
        fly(tracker, k_lift, 1.0, 0.5, k)
        assert tracker.decided()[0] is False
    for k in range(last_touch + 11, last_touch + 13):  # in flight > SETTLE
        fly(tracker, k_lift, 1.0, 0.5, k)
    decided, reason = tracker.decided()
    assert decided and reason.startswith("rebound")
    assert tracker.regime() is Regime.REBOUND


def vibration_until_landing(tracker):
    """V = 0.2 m/s, COR 0.5: apex 0.51 mm < H; samples through the flight and the second impact."""
    speed, cor = 0.2, 0.5
    k_lift = impact(tracker, speed, cor)
    flight_samples = round(2 * cor * speed / G / DT)
    for k in (k_lift + 1, k_lift + 100, k_lift + flight_samples // 2, k_lift + flight_samples - 1):
        fly(tracker, k_lift, speed, cor, k)
        assert tracker.decided()[0] is False
    return k_lift + flight_samples


def test_vibration_is_decided_once_at_rest_on_the_wall_and_counts_two_impacts():
    tracker = ImpactTracker(0.2, settle_time_s=SETTLE)
    k_land = vibration_until_landing(tracker)
    for k in range(k_land, k_land + 10):  # at rest on the wall for < SETTLE
        tracker.update(k * DT, **state(-1e-9, 0.0))
        assert tracker.decided()[0] is False
    tracker.update((k_land + 11) * DT, **state(-1e-9, 0.0))
    decided, reason = tracker.decided()
    assert decided and reason.startswith("vibration")
    result = tracker.result()
    assert result["n_wall_impacts"] == 2
    assert result["first_flight_apex_m"] == pytest.approx(0.1**2 / (2 * G), rel=1e-15, abs=0.0)
    assert result["first_flight_apex_m"] < H
    assert result["regime"] == "vibration"


def test_energy_rule_waits_while_the_agglomerate_still_moves_on_the_wall():
    tracker = ImpactTracker(0.2, settle_time_s=SETTLE, energy_fraction=1e-3)
    k_land = vibration_until_landing(tracker)
    # kinetic energy 4e-3 of the impact energy (v = 0.2 * sqrt(4e-3)) never decides
    for k in range(k_land, k_land + 30):
        tracker.update(k * DT, **state(-1e-9, 0.2 * np.sqrt(4e-3) * (-1) ** k))
    assert tracker.decided()[0] is False


def test_break_up_in_flight_restarts_the_settling_clock_and_gives_fragmentation():
    tracker = ImpactTracker(1.0, settle_time_s=SETTLE)
    k_lift = impact(tracker, 1.0, 0.5)
    k_break = k_lift + 5
    for k in range(k_lift + 1, k_break):
        fly(tracker, k_lift, 1.0, 0.5, k)
    for k in range(k_break, k_break + 8):  # corner detached 0-0.7 us ago
        fly(tracker, k_lift, 1.0, 0.5, k, detached=[CORNER], corner_lift=1e-7)
        assert tracker.decided()[0] is False
    fly(tracker, k_lift, 1.0, 0.5, k_break + 11, detached=[CORNER], corner_lift=1e-7)
    decided, reason = tracker.decided()
    assert decided and "every body in the domain (2) leaves it" in reason
    assert tracker.regime() is Regime.FRAGMENTATION
    assert tracker.result()["cor"] == pytest.approx(0.5, rel=1e-15, abs=0.0)  # measured while intact


def test_break_up_before_lift_off_leaves_the_cor_unmeasured():
    tracker = ImpactTracker(1.0, settle_time_s=SETTLE)
    tracker.update(0.0, **state(1e-7, -1.0))
    tracker.update(DT, **state(-1e-9, 0.0))
    tracker.update(2 * DT, **state(1e-9, 0.3, detached=[CORNER]))
    result = tracker.result()
    assert result["lift_off_time_s"] == 2 * DT
    assert result["cor"] is None and result["first_flight_apex_m"] is None
    assert result["broken_off_fraction"] == pytest.approx(1 / 8, rel=1e-15, abs=0.0)


def test_pancaking_waits_for_a_primary_at_its_apex_to_come_down():
    speed = 0.2
    tracker = ImpactTracker(speed, settle_time_s=SETTLE)
    tracker.update(0.0, **state(1e-7, -speed))
    tracker.update(DT, **state(-1e-9, 0.0))
    # the corner primary hangs 100 um up with v = 0: m g h = 1.2e-4 J/kg * M exceeds
    # 1e-3 of M V^2 / 2 = 2e-5 J/kg * M, so the energy rule must not fire
    for k in range(2, 30):
        tracker.update(k * DT, **state(-1e-9, 0.0, detached=[CORNER], corner_lift=100e-6))
        assert tracker.decided()[0] is False
    for k in range(30, 42):  # now it lies on the wall beside the parent
        tracker.update(k * DT, **state(-1e-9, 0.0, detached=[CORNER], corner_lift=-2 * R))
    decided, reason = tracker.decided()
    assert decided and reason.startswith("pancaking")


def test_settling_needs_too_little_energy_to_lift_the_largest_fragment_one_diameter():
    # V = 5 m/s: 1e-3 of M V^2/2 is 1.25e-2 J/kg, but lifting the largest fragment (7/8 M)
    # by 2R takes only 4.3e-5 J/kg of M; KE of 1e-3 J/kg of M must not decide
    speed = 5.0
    tracker = ImpactTracker(speed, settle_time_s=SETTLE)
    tracker.update(0.0, **state(1e-7, -speed))
    for k in range(1, 20):
        vz = np.sqrt(2e-3) * (-1) ** k
        tracker.update(k * DT, **state(-1e-9, vz, detached=[CORNER], corner_lift=-2 * R))
        assert tracker.decided()[0] is False
    for k in range(20, 32):
        tracker.update(k * DT, **state(-1e-9, 0.0, detached=[CORNER], corner_lift=-2 * R))
    decided, reason = tracker.decided()
    assert decided and reason.startswith("pancaking")


def test_every_fragment_escaping_through_the_top_decides_the_regime():
    speed = 5.0
    tracker = ImpactTracker(speed, settle_time_s=SETTLE)
    tracker.update(0.0, **state(1e-7, -speed))
    tracker.update(DT, **state(-1e-9, 0.0))
    everything = list(range(8))
    for k in range(2, 14):  # all primaries fly up at 1 m/s: apex 51 mm
        tracker.update(k * DT, **state(1e-9 + (k - 2) * DT, 1.0, detached=everything))
    decided, reason = tracker.decided()
    assert decided and "every body in the domain (8) leaves it" in reason
    # eight lone primaries: f_b = 1 - 1/8 = 0.875 <= 0.9, so not shattering
    assert tracker.result()["broken_off_fraction"] == pytest.approx(7 / 8, rel=1e-15, abs=0.0)
    assert tracker.regime() is Regime.FRAGMENTATION


def test_primary_falling_back_prevents_the_every_fragment_rule():
    # the corner falls at 1 m/s: its apex (51 mm) is above H, but it is coming down
    speed = 5.0
    tracker = ImpactTracker(speed, settle_time_s=SETTLE)
    tracker.update(0.0, **state(1e-7, -speed))
    tracker.update(DT, **state(-1e-9, 0.0))
    everything = list(range(8))
    for k in range(2, 20):
        tracker.update(k * DT, **state(50e-6, 1.0, detached=everything, corner_vz=-1.0))
    assert tracker.decided()[0] is False


@pytest.mark.parametrize("cut_bonds", [False, True])
def test_intact_agglomerate_leaving_the_domain_is_a_decided_rebound(cut_bonds):
    # the bottom layer (particles with z = R) is still inside; cut_bonds: the engine cuts the
    # bonds between particles outside and inside the domain
    tracker = ImpactTracker(1.0, settle_time_s=SETTLE)
    k_lift = impact(tracker, 1.0, 0.5)
    inside = LATTICE[:, 2] == R
    fly(tracker, k_lift, 1.0, 0.5, k_lift + 1, active=inside, cut_across=inside if cut_bonds else None)
    decided, reason = tracker.decided()
    assert decided and "leaving the domain" in reason
    assert tracker.result()["left_domain"] is True
    assert tracker.result()["broken_off_fraction"] == 0.0
    fly(tracker, k_lift, 1.0, 0.5, k_lift + 2, active=np.zeros(8, dtype=bool), detached=range(8))
    decided, reason = tracker.decided()
    assert decided and "every particle has left" in reason
    assert tracker.regime() is Regime.REBOUND


def test_a_fragment_leaving_after_break_up_is_not_the_agglomerate_leaving():
    tracker = ImpactTracker(1.0, settle_time_s=SETTLE)
    k_lift = impact(tracker, 1.0, 0.5)
    fly(tracker, k_lift, 1.0, 0.5, k_lift + 1, detached=[CORNER])
    corner_gone = np.arange(8) != CORNER
    fly(tracker, k_lift, 1.0, 0.5, k_lift + 2, detached=[CORNER], active=corner_gone)
    assert tracker.result()["left_domain"] is False


def test_nothing_is_decided_before_the_first_contact():
    tracker = ImpactTracker(1.0, settle_time_s=0.0)
    tracker.update(0.0, **state(1e-5, -1.0))
    tracker.update(DT, **state(1e-5 - 1e-7, -1.0))
    assert tracker.decided() == (False, "the agglomerate has not touched the wall yet")
    assert tracker.result()["first_contact_time_s"] is None


def test_sample_times_must_increase():
    tracker = ImpactTracker(1.0)
    tracker.update(1e-6, **state(1e-5, -1.0))
    with pytest.raises(InputError, match="increase"):
        tracker.update(1e-6, **state(1e-5, -1.0))


@pytest.mark.parametrize("energy_per_kg, settles", [(1e-8, True), (5e-8, False)])
def test_at_low_speed_gravity_sets_the_settling_floor(energy_per_kg, settles):
    # V = 0.002 m/s: 1e-3 of V^2/2 is 2e-9 J/kg, 1e-3 of g R is 2.45e-8 J/kg; a cluster on the
    # wall jiggling with 1e-8 J/kg is at rest by the gravity floor, with 5e-8 J/kg it is not
    speed = 0.002
    tracker = ImpactTracker(speed, settle_time_s=SETTLE)
    tracker.update(0.0, **state(1e-7, -speed))
    vz = np.sqrt(2 * energy_per_kg)
    for k in range(1, 14):
        tracker.update(k * DT, **state(-1e-9, vz * (-1) ** k))
    decided, reason = tracker.decided()
    assert decided is settles
    if settles:
        assert reason.startswith("vibration: the bodies on the wall are at rest")
    else:
        assert "times the floor" in reason


def test_a_primary_flying_out_through_a_side_counts_as_leaving():
    # V = 5 m/s: the corner flies off sideways at 3 m/s with a low apex (0.15 mm); with the
    # domain's half width it leaves before it lands, so the cluster at rest decides
    speed = 5.0
    kwargs = dict(detached=[CORNER], corner_lift=20e-6, corner_vz=0.05)
    for half_width, settles in ((0.5e-3, True), (None, False)):
        tracker = ImpactTracker(speed, settle_time_s=SETTLE, domain_half_width_m=half_width)
        tracker.update(0.0, **state(1e-7, -speed))
        for k in range(1, 14):
            st = state(-1e-9, 0.0, **kwargs)
            st["velocities"][CORNER, 0] = 3.0
            tracker.update(k * DT, **st)
        decided, reason = tracker.decided()
        assert decided is settles, reason
        if settles:
            assert "1 bodies leave the domain in flight and 1 stay, at rest" in reason


def test_the_partition_last_changed_at_the_break():
    tracker = ImpactTracker(1.0, settle_time_s=SETTLE)
    tracker.update(0.0, **state(1e-7, -1.0))
    tracker.update(DT, **state(-1e-9, 0.0))
    tracker.update(2 * DT, **state(-1e-9, 0.0, detached=[CORNER]))
    tracker.update(3 * DT, **state(-1e-9, 0.0, detached=[CORNER]))
    assert tracker.partition_last_changed_s == 2 * DT


def test_a_cluster_at_rest_on_one_contact_is_not_settled_until_it_stands_on_its_contacts():
    tracker = ImpactTracker(0.002, settle_time_s=SETTLE)
    tracker.update(0.0, **state(1e-7, -0.002))
    for k in range(1, 14):  # balanced on particle 0 alone, at rest: it may still tip over
        balanced = state(1e-9, 0.0)
        balanced["wall_contact"] = np.arange(8) == 0
        tracker.update(k * DT, **balanced)
    decided, reason = tracker.decided()
    assert not decided and "not supported" in reason
    for k in range(14, 26):  # its four bottom particles on the wall
        tracker.update(k * DT, **state(-1e-9, 0.0))
    assert tracker.decided()[0]


def test_a_bounce_of_particles_during_the_impact_is_not_a_lift_off():
    # no particle touches the wall at one sample while the cluster still moves down at 0.7 V
    tracker = ImpactTracker(1.0, settle_time_s=SETTLE)
    tracker.update(0.0, **state(1e-7, -1.0))
    tracker.update(DT, **state(-1e-9, -0.8))
    tracker.update(2 * DT, **state(1e-9, -0.7))
    tracker.update(3 * DT, **state(-1e-9, -0.5))
    cor, note = tracker.restitution()
    assert cor is None and "moved towards the wall (v_z/V_c = -0.7)" in note
    # z_low + v_z^2/(2g) of that sample is 25 mm, above H: taken as a first-flight apex it made
    # the intact agglomerate on the wall a rebound
    result = tracker.result()
    assert result["cor"] is None and result["first_flight_apex_m"] is None and result["lift_off_time_s"] is None
    assert tracker.regime() is Regime.VIBRATION


def test_after_a_bounce_of_particles_the_first_true_lift_off_gives_the_cor_and_apex():
    tracker = ImpactTracker(1.0, settle_time_s=SETTLE, domain_height_m=H)
    tracker.update(0.0, **state(1e-7, -1.0))
    tracker.update(DT, **state(-1e-9, -0.8))
    tracker.update(2 * DT, **state(1e-9, -0.7))  # particles bounce off; the body still moves down
    for k in (3, 4):
        tracker.update(k * DT, **state(-1e-9, 0.1))
    k_lift = 5
    tracker.update(k_lift * DT, **state(0.0, 0.5))
    for k in range(k_lift + 1, k_lift + 15):
        fly(tracker, k_lift, 1.0, 0.5, k)
    assert tracker.restitution() == (pytest.approx(0.5, rel=1e-15), "")
    result = tracker.result()
    assert result["lift_off_time_s"] == k_lift * DT
    assert result["first_flight_apex_m"] == pytest.approx(0.5**2 / (2 * G), rel=1e-15, abs=0.0)
    assert tracker.regime() is Regime.REBOUND  # apex 12.7 mm > H


def test_after_a_hop_the_next_loss_of_contact_is_looked_at_afresh():
    tracker = ImpactTracker(0.002, settle_time_s=SETTLE)
    tracker.update(0.0, **state(1e-7, -0.002))
    tracker.update(DT, **state(-1e-9, 0.0))
    tracker.update(2 * DT, **state(1e-9, 0.001))  # a hop of one sample: a flight at 1 mm/s lasts 0.2 ms
    tracker.update(3 * DT, **state(-1e-9, 0.0))
    assert tracker.result()["lift_off_time_s"] is None
    tracker.update(4 * DT, **state(1e-9, 0.001))  # a second hop, still in the air at the end
    assert tracker.result()["lift_off_time_s"] == 4 * DT
    cor, note = tracker.restitution()
    assert cor is None and "too soon to tell" in note


def test_a_hop_much_shorter_than_its_ballistic_flight_is_not_a_lift_off():
    # V = 2 mm/s: the cluster loses contact moving up at 1 mm/s (a flight of 0.2 ms) for one sample
    tracker = ImpactTracker(0.002, settle_time_s=SETTLE)
    tracker.update(0.0, **state(1e-7, -0.002))
    tracker.update(DT, **state(-1e-9, 0.0))
    tracker.update(2 * DT, **state(1e-9, 0.001))
    tracker.update(3 * DT, **state(-1e-9, 0.0))
    cor, note = tracker.restitution()
    assert cor is None and "a vibration on the wall, not a flight" in note


def test_a_ballistic_first_flight_gives_the_cor():
    tracker = ImpactTracker(1.0, settle_time_s=SETTLE)
    k_lift = impact(tracker, 1.0, 0.5)
    fly(tracker, k_lift, 1.0, 0.5, k_lift + 3)
    assert tracker.restitution()[0] is None  # in flight for 0.3 us: too soon to tell
    fly(tracker, k_lift, 1.0, 0.5, k_lift + 12)  # in flight for longer than the window
    assert tracker.restitution() == (pytest.approx(0.5, rel=1e-15), "")


def test_an_agglomerate_that_never_loses_contact_has_no_cor():
    tracker = ImpactTracker(0.002, settle_time_s=SETTLE)
    tracker.update(0.0, **state(1e-7, -0.002))
    tracker.update(DT, **state(-1e-9, 0.0))
    assert tracker.restitution() == (None, "never lifted off: a particle touched the wall at every sample after the "
                                           "first contact")


def test_the_cor_is_over_the_speed_at_the_wall_not_the_speed_at_release():
    # at 2 mm/s gravity adds 22 % over a 0.1 um gap; a body leaving at 0.8 of the speed it hit the
    # wall with has a COR of 0.8, where dividing by V would give 0.98, above the wall's restitution
    speed = 0.002
    contact = np.sqrt(speed**2 + 2 * G * 1e-7)
    tracker = ImpactTracker(speed, contact_speed=contact, settle_time_s=SETTLE)
    k_lift = impact(tracker, speed, 0.8 * contact / speed)
    fly(tracker, k_lift, speed, 0.8 * contact / speed, k_lift + 12)
    assert tracker.restitution() == (pytest.approx(0.8, rel=1e-14), "")


def test_a_contact_speed_below_the_normal_speed_is_refused():
    with pytest.raises(InputError, match="contact_speed must be >= normal_speed"):
        ImpactTracker(1.0, contact_speed=0.9)


def test_an_agglomerate_that_leaves_the_domain_in_its_first_flight_has_its_cor():
    # at gamma = 1, V = 5 m/s the agglomerate flies out through the top 0.25 ms after lift-off, before
    # the settling window that tells a flight from a hop (0.28 ms) is over: it cannot come back, so
    # the lift-off is a flight and its COR stands
    tracker = ImpactTracker(1.0, settle_time_s=SETTLE)
    k_lift = impact(tracker, 1.0, 0.5)
    assert tracker.restitution()[0] is None  # 0 s into the flight: too soon
    inside = LATTICE[:, 2] == R
    fly(tracker, k_lift, 1.0, 0.5, k_lift + 1, active=inside)
    assert tracker.restitution() == (pytest.approx(0.5, rel=1e-15), "")


def test_a_tracker_from_an_older_checkpoint_rebases_its_cor_on_the_contact_speed():
    import pickle

    tracker = ImpactTracker(0.002, settle_time_s=SETTLE)
    k_lift = impact(tracker, 0.002, 0.9)  # the older code's COR: v_z/V_n
    del tracker.__dict__["contact_speed"]
    old = pickle.loads(pickle.dumps(tracker))
    assert old.contact_speed == 0.002 and old.result()["cor"] == pytest.approx(0.9, rel=1e-15)
    contact = np.sqrt(0.002**2 + 2 * G * 1e-7)
    old.rebase_contact_speed(contact)
    assert old.result()["cor"] == pytest.approx(0.9 * 0.002 / contact, rel=1e-14)
    fly(old, k_lift, 0.002, 0.9, k_lift + 12)
    assert old.restitution() == (pytest.approx(0.9 * 0.002 / contact, rel=1e-14), "")
