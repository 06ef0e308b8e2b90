"""The lumped-mass run-out on flat ground (breakage_plugin.runout), against hand values."""
import math

import pytest

from breakage_plugin.runout import lumped_runout

G = 9.81


def test_a_piece_sliding_on_the_ground_stops_after_v2_over_2_mu_g():
    r = lumped_runout((0.0, 0.0, 0.05), (3.0, 4.0, 0.0), 0.05, 0.0, 0.5, 0.4, G, 0.01)
    assert math.hypot(*r.rest_xyz_m[:2]) == pytest.approx(25.0 / (2 * 0.4 * G), rel=1e-12)
    assert r.time_s == pytest.approx(5.0 / (0.4 * G), rel=1e-12) and r.flight_length_m == 0.0


def test_a_dropped_piece_rebounds_with_the_restitution_and_comes_to_rest_where_it_fell():
    """Dropped from 1 m: it rebounds to e^2 of its drop height each time; no horizontal motion."""
    r = lumped_runout((2.0, 1.0, 1.05), (0.0, 0.0, 0.0), 0.05, 0.0, 0.5, 0.4, G, 0.05)
    assert r.rest_xyz_m[:2] == pytest.approx((2.0, 1.0), abs=1e-12)
    # total flight time: t0 + 2 t0 (e + e^2 + ...) until e^k v0 < rest speed; t0 = sqrt(2 h / g)
    t0, v0 = math.sqrt(2.0 / G), math.sqrt(2 * G)
    k = math.ceil(math.log(0.05 / v0) / math.log(0.5))
    hand = t0 + sum(2 * t0 * 0.5 ** j for j in range(1, k))
    assert r.time_s == pytest.approx(hand, rel=1e-9) and r.bounces == k


def test_the_friction_impulse_takes_at_most_the_tangential_speed():
    """A steep, slow landing: mu (1 + e) |v_n| exceeds |v_t|: no horizontal speed is left (no reversal)."""
    r = lumped_runout((0.0, 0.0, 2.05), (0.1, 0.0, 0.0), 0.05, 0.0, 0.5, 0.4, G, 0.01)
    t_fall = math.sqrt(2 * 2.0 / G)
    assert r.rest_xyz_m[0] == pytest.approx(0.1 * t_fall, rel=1e-9) and r.slide_length_m == 0.0


def test_bad_coefficients_are_refused():
    with pytest.raises(ValueError, match="restitution"):
        lumped_runout((0, 0, 1), (1, 0, 0), 0.05, 0.0, 1.0, 0.4, G, 0.01)
