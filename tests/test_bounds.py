"""The flight-time lower bound (uamlit.bounds)."""

from __future__ import annotations

import math

import numpy as np

import pytest

from uamlit.bounds import lower_bound, lower_bound_s, lower_bound_terms, max_horizontal_accel_ms2, rest_to_rest_time_s
from uamlit.ocp import OcpProblem
from uamlit.params import G_MS2, RHO_KGM3, Limits, Vehicle, Wind


def test_rest_to_rest_trapezoid_and_triangle() -> None:
    # trapezoidal profile: 1000 m at 10 m/s, 1 m/s^2: 100 s coasting-equivalent + 10 s
    assert rest_to_rest_time_s(1000.0, 10.0, 1.0) == pytest.approx(110.0)
    # triangular profile: 50 m < v^2/a = 100 m: 2 sqrt(50)
    assert rest_to_rest_time_s(50.0, 10.0, 1.0) == pytest.approx(2 * math.sqrt(50.0))
    # continuous at the switch d = v^2/a
    assert rest_to_rest_time_s(100.0, 10.0, 1.0) == pytest.approx(20.0)
    assert rest_to_rest_time_s(0.0, 10.0, 1.0) == 0.0
    with pytest.raises(ValueError):
        rest_to_rest_time_s(10.0, 0.0, 1.0)


def test_horizontal_accel_bound_by_hand() -> None:
    veh, lim = Vehicle(), Limits()
    th, ph = math.radians(lim.max_pitch_deg), math.radians(lim.max_roll_deg)
    d_max = 0.5 * RHO_KGM3 * lim.max_horizontal_speed_ms**2 * veh.ref_area_m2 * veh.drag_coeff
    along = min(lim.max_accel_ms2, G_MS2 * math.tan(th) + d_max / veh.mass_kg)
    normal = G_MS2 * math.tan(ph) / math.cos(th)
    assert max_horizontal_accel_ms2(veh, lim) == pytest.approx(math.hypot(along, normal))
    # ~ sqrt(2.36^2 + 1.75^2) ~ 2.94 m/s^2, well below a_max = g / sqrt(2)
    assert max_horizontal_accel_ms2(veh, lim) == pytest.approx(2.94, abs=0.01)
    assert max_horizontal_accel_ms2(veh, lim) < lim.max_accel_ms2


def test_lower_bound_terms() -> None:
    lim, wind = Limits(), Wind()
    lb = lower_bound_terms(20000.0, 30.0, 4.0, 136.0)
    vv, a = lim.max_vertical_speed_ms, lim.max_accel_ms2
    assert lb.ascent_s == pytest.approx(106.0 / vv + vv / a)
    assert lb.descent_s == pytest.approx(132.0 / vv + vv / a)
    assert lb.ground_speed_ms == pytest.approx(lim.max_horizontal_speed_ms + wind.speed_ms)
    assert lb.cruise_s == pytest.approx(20000.0 / lb.ground_speed_ms + lb.ground_speed_ms / lb.accel_h_ms2)
    prob = OcpProblem((0.0, 0.0), (20000.0, 0.0), 30.0, 4.0, 136.0)
    # With the displacement known, the wind-direction bound (a cross wind here) is the tighter one.
    with_wind = lower_bound_terms(20000.0, 30.0, 4.0, 136.0, displacement_m=(20000.0, 0.0))
    assert with_wind.cruise_wind_s > lb.cruise_s
    assert lower_bound_s(prob, 20000.0) == pytest.approx(with_wind.total_s)
    assert lower_bound(prob, 20000.0) == with_wind
    # longer paths and higher cruise altitudes can only increase the bound; stronger wind lowers it
    assert lower_bound_terms(21000.0, 30.0, 4.0, 136.0).total_s > lb.total_s
    assert lower_bound_terms(20000.0, 30.0, 4.0, 200.0).total_s > lb.total_s
    assert lower_bound_terms(20000.0, 30.0, 4.0, 136.0, wind=Wind(0.0, 10.0)).total_s < lb.total_s


def test_bound_below_paper_bl1_style_estimate() -> None:
    # BL1 (constant speeds, no wind, no acceleration) is not a bound, but with zero wind the bound must
    # be at least BL1's time (accelerations only add time)
    lim = Limits()
    d, h0, hf, hc = 16000.0, 30.0, 4.0, 136.0
    bl1 = (hc - h0) / lim.max_vertical_speed_ms + d / lim.max_horizontal_speed_ms + (hc - hf) / lim.max_vertical_speed_ms
    assert lower_bound_terms(d, h0, hf, hc, wind=Wind(0.0, 0.0)).total_s > bl1


def test_wind_cruise_bound_hand_cases() -> None:
    from uamlit.bounds import rest_to_rest_time_s, wind_cruise_time_s

    # No wind: the same as rest to rest along the straight line.
    assert wind_cruise_time_s((30000.0, 0.0), Wind(0.0, 0.0), 50.0, 2.0) == pytest.approx(
        rest_to_rest_time_s(30000.0, 50.0, 2.0), abs=1e-5)
    # A tail wind of 5 m/s: hover at air speed 5 backwards (u = -W); ramp 10 -> ... ground speed 55 at most.
    tail = wind_cruise_time_s((30000.0, 0.0), Wind(5.0, 0.0), 50.0, 2.0)
    head = wind_cruise_time_s((30000.0, 0.0), Wind(-5.0, 0.0), 50.0, 2.0)
    assert 30000.0 / 55.0 < tail < 30000.0 / 50.0 < 30000.0 / 45.0 < head
    # Brute force over T: the bound is the first T at which the reachable air distance covers |Delta - W T|.
    t = np.linspace(0, 1000, 200001)
    v, a, w = 50.0, 2.0, np.array([5.0, 0.0])
    r = np.hypot(30000.0 - w[0] * t, -w[1] * t)
    c = -(w[0] * (30000.0 - w[0] * t)) / r
    reach = np.where(t >= 2 * (v - c) / a, v * t - (v - c) ** 2 / a, c * t + a * t * t / 4)
    assert tail == pytest.approx(t[np.argmax(reach >= r)], abs=0.01)
