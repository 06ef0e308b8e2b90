"""Pure-python pieces of the breakage callback: event segmentation, loading work, clipping helpers.

Runs under both interpreters (stdlib, numpy, scipy, pytest only; no yade).
"""
import math

import numpy as np
import pytest

from yade_scripts.breakage import clip
from breakage_plugin.events import (ContactSample, EventTracker, loading_power_w, point_velocity,
                                          stiffness_share)


def test_stiffness_share_by_hand():
    # springs in series: the softer body takes more; rock 20 GPa vs steel 200 GPa -> 200/220
    assert stiffness_share(20e9, 200e9) == pytest.approx(200 / 220, rel=1e-15)
    assert stiffness_share(20e9, 20e9) == 0.5
    assert stiffness_share(20e9, 1.0, other_fixed=True) == 1.0
    with pytest.raises(ValueError, match="young"):
        stiffness_share(0.0, 1.0)


def test_loading_power_sign_and_point_velocity():
    # a body at rest pushed from above by a body moving down: force on it is -z, other moves -z: loading
    assert loading_power_w([0, 0, -10.0], [0, 0, 0], [0, 0, -2.0]) == pytest.approx(20.0)
    # separating: negative
    assert loading_power_w([0, 0, -10.0], [0, 0, 0], [0, 0, 2.0]) == pytest.approx(-20.0)
    # v + w x r: spin about z at 2 rad/s, point 1 m along x moves at 2 m/s along y
    np.testing.assert_allclose(point_velocity([0, 0, 0], [0, 0, 2.0], [0, 0, 0], [1.0, 0, 0]), [0, 2.0, 0])


def _spring_contact_history(m, k, v0, dt):
    """Leapfrog (as YADE) of a mass m hitting a rigid wall with a linear spring k at speed v0.

    Yields per step (F(x_n), v(n+1/2)) as the callback sees them after step n.
    """
    x, v = 0.0, v0       # x = overlap (m), v = approach speed (m/s)
    out = []
    while True:
        f = k * x if x > 0 else 0.0
        v = v - f / m * dt
        x = x + v * dt
        out.append((f, v))
        if x <= 0 and len(out) > 2:
            break
    return out


@pytest.mark.parametrize("rule", ["impact", "first_drop"])
@pytest.mark.parametrize("period", [1, 3])
def test_peak_work_of_a_spring_impact_equals_kinetic_energy(period, rule):
    # hand case: a mass m at v0 on a rigid wall stores 0.5 m v0^2 at maximum compression
    m, k, v0 = 0.1, 1e6, 2.0
    omega = math.sqrt(k / m)
    dt = (math.pi / 2 / omega) / 40          # 40 steps per quarter period
    hist = _spring_contact_history(m, k, v0, dt)
    tr = EventTracker(end_drop=0.1, rule=rule)
    events = []
    t = 0.0
    for n, (f, v) in enumerate(hist, start=1):
        t += dt
        if n % period:
            continue
        contacts = [ContactSample(other_id=7, force_n=f, approach_m_per_s=v, share=1.0, point=(0, 0, 0))] if f > 0 else []
        ev = tr.update(3, contacts, interval_s=period * dt, now_s=t, dt_s=dt)
        if ev is not None:
            events.append(ev)
    assert len(events) == 1
    ev = events[0]
    tol = 0.01 if period == 1 else 0.03
    assert ev.work_j == pytest.approx(0.5 * m * v0**2, rel=tol)
    assert ev.specific_energy_j_per_kg(m) == pytest.approx(0.5 * v0**2, rel=tol)
    assert ev.t_start_s < ev.t_peak_s < ev.t_end_s
    # one contact loading once: the loading work is the peak stored work
    assert ev.loading_work_j == pytest.approx(ev.peak_work_j, rel=1e-9) and ev.rule == rule


def _two_contacts(tr):
    """Contact A (id 2) loads and unloads, contact B (id 3) loads as A unloads (1 s samples, share 1).

    Leapfrog convention: the displacement between samples j-1 and j is the approach at j-1.
      j1: A F=10 a=+1 (new: dW = 0.5*10*1 = 5)            W = 5   L = 5
      j2: A F=20 a=-1 (dW = 0.5*(10+20)*(+1) = 15)         W = 20  L = 20 (peak 20)
      j3: A F=10 a=-1 (dW = 0.5*(20+10)*(-1) = -15); B F=10 a=+1 (new: +5)   W = 10  L = 25
      j4: A gone (dW = 0.5*10*(-1) = -5); B F=20 a=-1 (dW = 0.5*(10+20)*(+1) = 15)   W = 20  L = 40
      j5: B F=10 a=-1 (dW = -15)                           W = 5
      j6: B gone (dW = 0.5*10*(-1) = -5), no contacts      W = 0: the impact ends, E = L = 40
    "first_drop" ends at j3 (W = 10 <= 0.9 * 20) with E = peak W = 20; the restarted event at j4
    never stores positive work (B's force is falling), so it gives no event.
    """
    A, B = 2, 3
    seq = [[(A, 10, 1)], [(A, 20, -1)], [(A, 10, -1), (B, 10, 1)], [(B, 20, -1)], [(B, 10, -1)], []]
    evs = []
    for j, cs in enumerate(seq, start=1):
        c = [ContactSample(other_id=o, force_n=float(f), approach_m_per_s=float(a), share=1.0, point=(0, 0, j))
             for o, f, a in cs]
        ev = tr.update(9, c, interval_s=1.0, now_s=float(j), dt_s=1.0)
        if ev:
            evs.append(ev)
    return evs


def test_impact_rule_takes_the_whole_loading_first_drop_cuts_it():
    evs = _two_contacts(EventTracker(rule="impact"))
    assert len(evs) == 1
    assert evs[0].work_j == pytest.approx(40.0) and evs[0].loading_work_j == pytest.approx(40.0)
    assert evs[0].peak_work_j == pytest.approx(20.0) and evs[0].n_contacts_max == 2
    assert evs[0].t_end_s == 6.0
    evs = _two_contacts(EventTracker(rule="first_drop"))
    assert len(evs) == 1 and evs[0].work_j == pytest.approx(20.0) and evs[0].t_end_s == 3.0
    # an open event is closed at the end of the run: the loading so far
    tr = EventTracker(rule="impact")
    tr.update(4, [ContactSample(other_id=1, force_n=10.0, approach_m_per_s=1.0, share=1.0, point=(0, 0, 0))],
              interval_s=1.0, now_s=1.0, dt_s=1.0)
    assert tr.open_ids() == [4]
    assert tr.open_energy_j(4) == pytest.approx(5.0) and tr.open_energy_j(5) == 0.0   # what it would close with
    ev = tr.close(4, 1.5)
    assert ev.work_j == pytest.approx(5.0) and ev.t_end_s == 1.5 and tr.open_ids() == []
    assert tr.close(4, 2.0) is None
    with pytest.raises(ValueError, match="event rule"):
        EventTracker(rule="contact")


def test_share_halves_the_work_and_no_contact_no_event():
    tr = EventTracker(rule="first_drop")
    assert tr.update(1, [], 1e-3, 0.0) is None
    assert not tr.is_open(1)
    # load then unload one contact with share 0.5: work is half the force-displacement integral
    f_of = [0, 10, 20, 30, 20, 10]
    evs = []
    for j, f in enumerate(f_of[1:], start=1):
        a = 1.0 if f > f_of[j - 1] else -1.0
        c = [ContactSample(other_id=2, force_n=float(f), approach_m_per_s=a, share=0.5, point=(1, 2, 3))]
        ev = tr.update(1, c, interval_s=1.0, now_s=float(j), dt_s=1.0)
        if ev:
            evs.append(ev)
    assert len(evs) == 1
    # leapfrog convention, 1 s steps: the displacement between two samples is the PREVIOUS sample's
    # approach speed; shared forces 5, 10, 15, 10, 5 at approach +1, +1, +1, -1, -1:
    # dW = 0.5*(0+5)*1, 0.5*(5+10)*1, 0.5*(10+15)*1, 0.5*(15+10)*(+1), 0.5*(10+5)*(-1)
    #    = 2.5, 7.5, 12.5, 12.5, -7.5 -> W peaks at 35, then 27.5 <= 0.9 * 35 ends the event
    assert evs[0].work_j == pytest.approx(35.0)
    assert evs[0].contact_point == (1.0, 2.0, 3.0)
    with pytest.raises(ValueError, match="end_drop"):
        EventTracker(end_drop=1.5)


def _cube(lo=0.0, hi=1.0):
    return np.array([[x, y, z] for x in (lo, hi) for y in (lo, hi) for z in (lo, hi)], dtype=float)


def test_clip_keep_above_volume_by_hand():
    v = clip.clip_keep_above(_cube(), [0, 0, 1.0], 0.3)
    assert clip.volume_m3(v) == pytest.approx(0.7, rel=1e-12)
    assert clip.clip_keep_above(_cube(), [0, 0, 1.0], 1.5) is None
    np.testing.assert_allclose(clip.clip_keep_above(_cube(), [0, 0, 1.0], -1.0), _cube())
    # a tilted cut through the cube's centre halves it
    v2 = clip.clip_keep_above(_cube(), [1.0, 1.0, 1.0], math.sqrt(3) * 0.5 / math.sqrt(3) * 3 / math.sqrt(3))
    assert clip.volume_m3(v2) == pytest.approx(0.5, rel=1e-9)


def test_max_projection_overlap_and_distance():
    a = _cube()
    b = _cube() + np.array([0.0, 0.0, 0.9])      # overlaps a by 0.1 in z
    # deepest reach of b into a along -z (normal from b towards a is -z): max of -z over a∩b is -0.9
    assert clip.max_projection_in_intersection(a, b, [0, 0, -1.0]) == pytest.approx(-0.9, abs=1e-9)
    touching = _cube() + np.array([0.0, 0.0, 1.0])
    assert clip.max_projection_in_intersection(a, touching, [0, 0, -1.0]) is None
    assert clip.distance_point_polytope([0.5, 0.5, 3.0], a) == pytest.approx(2.0, rel=1e-6)
    assert clip.distance_point_polytope([0.5, 0.5, 0.5], a) == 0.0
    assert clip.inscribed_radius_at([0.5, 0.5, 0.5], a) == pytest.approx(0.5)
    np.testing.assert_allclose(clip.centroid(a), [0.5, 0.5, 0.5], atol=1e-12)


def test_chebyshev_ball_of_a_box():
    box = np.array([[x, y, z] for x in (0, 4.0) for y in (0, 2.0) for z in (0, 1.0)])
    c, r = clip.chebyshev_ball(box)
    assert r == pytest.approx(0.5, rel=1e-9)
    assert c[2] == pytest.approx(0.5, rel=1e-9)


def test_impact_stays_open_while_the_body_still_moves_into_the_ground():
    """Contact A loads and unloads, two samples without contacts, contact B loads and unloads.

    The body moves down at 10 m/s at first contact and still at 8 m/s between the contacts:
    one impact, E = L = 20 (A) + 20 (B). Once it has slowed to 0.5 m/s (< 10 % of 10 m/s)
    the event closes when its contacts are released. Without velocities the gap ends it.
    """
    A, B = 2, 3
    seq = [([(A, 10, 1)], (0, 0, -10.0)), ([(A, 20, -1)], (0, 0, -9.0)), ([(A, 10, -1)], (0, 0, -8.5)),
           ([], (0, 0, -8.0)), ([], (0, 0, -8.0)),
           ([(B, 10, 1)], (0, 0, -7.0)), ([(B, 20, -1)], (0, 0, -3.0)), ([(B, 10, -1)], (0, 0, -0.5)),
           ([], (0, 0, 0.2))]

    def run(with_velocity):
        tr, evs = EventTracker(rule="impact"), []
        for j, (cs, v) in enumerate(seq, start=1):
            c = [ContactSample(other_id=o, force_n=float(f), approach_m_per_s=float(a), share=1.0, point=(0, 0, 0))
                 for o, f, a in cs]
            ev = tr.update(9, c, interval_s=1.0, now_s=float(j), dt_s=1.0, velocity=v if with_velocity else None)
            if ev:
                evs.append(ev)
        return evs

    one = run(True)
    assert len(one) == 1 and one[0].work_j == pytest.approx(40.0) and one[0].t_end_s == 9.0
    two = run(False)
    assert len(two) == 2 and [e.work_j for e in two] == pytest.approx([20.0, 20.0])


def test_open_energy_is_the_rule_energy_so_far():
    # after j4 of the two-contact sequence: W = 20 (peak 20), L = 40 ("impact") against peak W ("first_drop")
    A, B = 2, 3
    seq = [[(A, 10, 1)], [(A, 20, -1)], [(A, 10, -1), (B, 10, 1)], [(B, 20, -1)]]
    tr = EventTracker(rule="impact")
    for j, cs in enumerate(seq, start=1):
        tr.update(9, [ContactSample(other_id=o, force_n=float(f), approach_m_per_s=float(a), share=1.0, point=(0, 0, j))
                      for o, f, a in cs], interval_s=1.0, now_s=float(j), dt_s=1.0)
    assert tr.open_energy_j(9) == pytest.approx(40.0) and tr.open_peak_j(9) == pytest.approx(20.0)
