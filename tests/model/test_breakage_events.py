"""Pure-python pieces of the breakage callback: event segmentation, loading work, clipping helpers.

Runs under both interpreters (stdlib, numpy, scipy, pytest only; no yade).
"""
import math

import numpy as np
import pytest

from yade_scripts.breakage import clip
from yade_scripts.breakage.events import (ContactSample, EventTracker, loading_power_w, point_velocity,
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


@pytest.mark.parametrize("period", [1, 3])
def test_peak_work_of_a_spring_impact_equals_kinetic_energy(period):
    # hand case: a mass m at v0 on a rigid wall stores 0.5 m v0^2 at maximum compression
    m, k, v0 = 0.1, 1e6, 2.0
    omega = math.sqrt(k / m)
    dt = (math.pi / 2 / omega) / 40          # 40 steps per quarter period
    hist = _spring_contact_history(m, k, v0, dt)
    tr = EventTracker(end_drop=0.1)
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


def test_share_halves_the_work_and_no_contact_no_event():
    tr = EventTracker()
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
