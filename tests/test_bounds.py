"""The flight-time lower bound (uamlit.trajectory.bounds): hand cases, properties, and below every solved flight."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st
from scipy.integrate import solve_ivp

from uamlit.trajectory import dynamics as dyn
from uamlit.trajectory.bounds import (lower_bound, lower_bound_s, lower_bound_terms, max_horizontal_accel_ms2,
                           rest_to_rest_time_s, speed_envelope)
from uamlit.trajectory.ocp import OcpOptions, OcpProblem, solve_gcs_ocp
from uamlit.params import G_MS2, RHO_KGM3, Limits, SolverOptions, Vehicle, Wind
from uamlit.decomposition.regions import Region

CALM = Wind(0.0, 0.0)


def test_rest_to_rest_trapezoid_and_triangle() -> None:
    # trapezoidal profile: 1000 m at 10 m/s, 1 m/s^2: 100 s coasting-equivalent + 10 s
    assert rest_to_rest_time_s(1000.0, 10.0, 1.0) == pytest.approx(110.0)
    # triangular profile: 50 m < v^2/a = 100 m: 2 sqrt(50)
    assert rest_to_rest_time_s(50.0, 10.0, 1.0) == pytest.approx(2 * math.sqrt(50.0))
    assert rest_to_rest_time_s(100.0, 10.0, 1.0) == pytest.approx(20.0)
    assert rest_to_rest_time_s(0.0, 10.0, 1.0) == 0.0
    with pytest.raises(ValueError):
        rest_to_rest_time_s(10.0, 0.0, 1.0)


def test_point_mass_accel_bound_by_hand() -> None:
    veh, lim = Vehicle(), Limits()
    th, ph = math.radians(lim.max_pitch_deg), math.radians(lim.max_roll_deg)
    d_max = 0.5 * RHO_KGM3 * lim.max_horizontal_speed_ms**2 * veh.ref_area_m2 * veh.drag_coeff
    along = min(lim.max_accel_ms2, G_MS2 * math.tan(th) + d_max / veh.mass_kg)
    assert max_horizontal_accel_ms2(veh, lim) == pytest.approx(math.hypot(along, G_MS2 * math.tan(ph) / math.cos(th)))
    assert max_horizontal_accel_ms2(veh, lim) == pytest.approx(2.94, abs=0.01)


def _hand_envelope(v0: float, theta0: float, sign: float) -> tuple[float, float]:
    """Time to reach V_l,max and the area under V_l,max - v, by scipy's adaptive integrator."""
    veh, lim = Vehicle(), Limits()
    k_m = 0.5 * RHO_KGM3 * veh.ref_area_m2 * veh.drag_coeff / veh.mass_kg
    th_max, r, vmax = math.radians(lim.max_pitch_deg), math.radians(lim.max_pitch_rate_degs), lim.max_horizontal_speed_ms

    def f(t, y):
        return [G_MS2 * math.tan(min(th_max, theta0 + r * t)) + sign * k_m * y[0] ** 2, vmax - y[0]]

    hit = lambda t, y: y[0] - vmax  # noqa: E731
    hit.terminal = True
    sol = solve_ivp(f, (0, 200), [v0, 0.0], events=hit, rtol=1e-11, atol=1e-11, max_step=0.05)
    return float(sol.t_events[0][0]), float(sol.y_events[0][0][1])


def test_envelope_against_hand_integration() -> None:
    env = speed_envelope(wind=CALM)
    t_acc, area_acc = _hand_envelope(0.0, 0.0, -1.0)
    t_dec, area_dec = _hand_envelope(0.0, 0.0, +1.0)
    # drag slows the speed-up (about 32 s from hover) and helps the slow-down (about 24 s)
    assert env.accel_time_s == pytest.approx(t_acc, abs=0.011) and 30 < t_acc < 35
    assert env.decel_time_s == pytest.approx(t_dec, abs=0.011) and t_dec < t_acc
    # at rest the speed-up is at most g tan(10 deg) = 1.73 m/s^2, at 50.4 m/s about 1.09 m/s^2
    slope = np.diff(env.accel_ms) / env.step_s
    assert slope.max() == pytest.approx(G_MS2 * math.tan(math.radians(10.0)), rel=1e-3)
    assert slope[-2] == pytest.approx(1.09, abs=0.01)
    # the straight, obstacle-free, windless flight: cruise = (d + both deficits) / V_l,max
    d, v = 20000.0, Limits().max_horizontal_speed_ms
    lb = lower_bound_terms(d, 30.0, 4.0, 136.0, wind=CALM, displacement_m=(d, 0.0))
    # (the upper Riemann sum of the reach keeps the computed bound at most one step's area below it)
    exact = (d + area_acc + area_dec) / v
    assert exact - 0.02 <= lb.cruise_s <= exact
    assert lb.cruise_wind_s == pytest.approx(lb.cruise_path_s, abs=1e-4)   # same thing without wind


def test_reach_is_an_upper_bound_and_monotone() -> None:
    env = speed_envelope()
    ts = np.linspace(0.0, 120.0, 241)
    reach = np.array([env.reach_m(t) for t in ts])
    assert np.all(np.diff(reach) >= -1e-9)
    assert np.all(reach <= env.v_max_ms * ts + 1e-9)
    # the hover speed is the least the envelope allows: reach >= |W| T
    assert np.all(reach >= env.hover_ms * ts - 1e-9)


def test_lower_bound_terms_and_problem_form() -> None:
    lim = Limits()
    lb = lower_bound_terms(20000.0, 30.0, 4.0, 136.0)
    vv, a = lim.max_vertical_speed_ms, lim.max_accel_ms2
    assert lb.ascent_s == pytest.approx(106.0 / vv + vv / a)
    assert lb.descent_s == pytest.approx(132.0 / vv + vv / a)
    prob = OcpProblem((0.0, 0.0), (20000.0, 0.0), 30.0, 4.0, 136.0)
    with_wind = lower_bound_terms(20000.0, 30.0, 4.0, 136.0, displacement_m=(20000.0, 0.0))
    assert with_wind.cruise_wind_s > lb.cruise_s      # the cross wind's direction is known: tighter
    assert lower_bound(prob, 20000.0) == with_wind
    assert lower_bound_s(prob, 20000.0) == pytest.approx(with_wind.total_s)
    # tighter than the point-mass bound it replaces, by the drag-aware, rate-limited speed-up
    old = rest_to_rest_time_s(20000.0, lim.max_horizontal_speed_ms + Wind().speed_ms,
                              max_horizontal_accel_ms2(Vehicle(), lim))
    assert lb.cruise_s > old + 4.0


@settings(max_examples=60, deadline=None, derandomize=True)
@given(d=st.floats(0.0, 40000.0), extra=st.floats(0.0, 5000.0), h=st.floats(136.0, 1225.0),
       we=st.floats(-15.0, 15.0), wn=st.floats(-15.0, 15.0), ang=st.floats(0.0, 2 * math.pi))
def test_bound_properties(d: float, extra: float, h: float, we: float, wn: float, ang: float) -> None:
    wind = Wind(we, wn)
    disp = (d * math.cos(ang), d * math.sin(ang))
    lb = lower_bound_terms(d, 10.0, 5.0, h, wind=wind, displacement_m=disp)
    # a longer path or a higher cruise can only increase the bound
    assert lower_bound_terms(d + extra, 10.0, 5.0, h, wind=wind, displacement_m=disp).total_s >= lb.total_s - 1e-5
    assert lower_bound_terms(d, 10.0, 5.0, min(h + extra / 10, 1225.0), wind=wind,
                             displacement_m=disp).total_s >= lb.total_s - 1e-5
    # never below the trivial bounds: the displacement at the best ground speed, the climb at 1.5 m/s
    vg = Limits().max_horizontal_speed_ms + wind.speed_ms
    assert lb.cruise_s >= d / vg - 1e-5
    assert lb.ascent_s >= (h - 10.0) / Limits().max_vertical_speed_ms - 1e-9


_box = Region.box


@pytest.mark.slow
@settings(max_examples=6, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(d=st.floats(600.0, 8000.0), ang=st.floats(0.0, 2 * math.pi), h=st.floats(136.0, 400.0),
       w=st.floats(0.0, 12.0), wdir=st.floats(0.0, 2 * math.pi))
def test_bound_below_solved_flights(d: float, ang: float, h: float, w: float, wdir: float) -> None:
    """Over random distances, directions, altitudes and winds the bound never exceeds a solved
    trajectory's time (one straight region, so the solve is the true minimum up to discretisation)."""
    goal = (d * math.cos(ang), d * math.sin(ang))
    wind = Wind(w * math.sin(wdir), w * math.cos(wdir))
    prob = OcpProblem((0.0, 0.0), goal, 10.0, 5.0, h, wind=wind)
    lo = np.minimum((0.0, 0.0), goal) - 300.0
    hi = np.maximum((0.0, 0.0), goal) + 300.0
    region = _box(1, lo[0], hi[0], lo[1], hi[1])
    r = solve_gcs_ocp(prob, [region], np.array([(0.0, 0.0), goal]), 20)
    assert r.ok, r.records[-1].status
    lb = lower_bound_s(prob, d)
    assert lb <= r.flight_time_s
    assert r.flight_time_s <= 1.05 * lb    # and not far below it


# --------------------------------------------------------------------------------------------------
# The bound against verified flights in strong winds (the phase links keep thrust and pitch continuous)
# --------------------------------------------------------------------------------------------------
def _flat_straight_flight(distance_m: float, wind: Wind, n_vertical: int = 10, n_cruise: int = 20,
                          elevation_m: float = 10.0, altitude_m: float = 150.0):
    """A flat-earth straight flight east over ``distance_m`` (one box region, in New York so that the
    true and grid winds are those of the city), solved and verified as flown (no buildings, planar scale
    1, no wind turn); returns (problem, result, verification or None)."""
    from uamlit.data.geo import WindTurn, to_planar, true_wind
    from uamlit.params import Transcription
    from uamlit.trajectory.verify import verify

    e, n = (float(x) for x in to_planar(40.70, -73.95))
    start, goal = (e, n), (e + distance_m, n)
    prob = OcpProblem(start, goal, elevation_m, elevation_m, altitude_m, wind=wind,
                      transcription=Transcription(n_ascent=n_vertical, n_descent=n_vertical))
    region = _box(1, e - 300.0, e + distance_m + 300.0, n - 300.0, n + 300.0)
    # (the pipeline's iteration budget: a strong wind that does not converge is skipped, not waited for)
    options = OcpOptions(solver=SolverOptions(max_iterations=300))
    r = solve_gcs_ocp(prob, [region], np.array([start, goal]), n_cruise, options)
    v = (verify(r.trajectory, [], prob.vehicle, prob.limits, true_wind(wind, start, goal), planar_scale=1.0,
                turn=WindTurn()) if r.ok else None)
    return prob, r, v


@pytest.mark.slow
def test_head_wind_counterexample_is_above_its_bound() -> None:
    """The review's counterexample: 3 km in a 20 m/s head wind, 40 intervals in each vertical phase and
    N_cr = 40 (here 20 m of climb and descent). With the thrust free to jump at the phase links a climb
    could end braking at 3.4 times the hover pitch, and the review's verified flight beat its bound by
    0.05 s; with thrust and pitch continuous the cruise starts at the hover pitch, as the bound assumes
    (measured: 146.22 s against a bound of 145.79 s)."""
    prob, r, v = _flat_straight_flight(3000.0, Wind(-20.0, 0.0), n_vertical=40, n_cruise=40, elevation_m=120.0,
                                       altitude_m=140.0)
    assert r.ok and v.passed, v.failures if v else r.status
    lb = lower_bound_s(prob, 3000.0)
    assert r.flight_time_s >= lb
    assert r.flight_time_s <= 1.01 * lb
    # the cruise starts at the hover pitch theta_w (not the braking climb's 3.4 theta_w)
    theta_w = math.degrees(math.atan(dyn.drag_horizontal(20.0, 0.0, prob.vehicle) / prob.vehicle.weight_n))
    s = r.trajectory.cruise_slice()
    assert r.trajectory.pitch_deg[s.start] == pytest.approx(theta_w, rel=1e-3)


@pytest.mark.slow
@settings(max_examples=8, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(relative=st.sampled_from((0.0, 90.0, 180.0, 270.0)), jitter=st.floats(-20.0, 20.0),
       speed=st.floats(5.0, 0.9 * Limits().max_horizontal_speed_ms), d=st.floats(1000.0, 6000.0))
def test_no_verified_flight_beats_its_bound_in_any_wind(relative: float, jitter: float, speed: float,
                                                         d: float) -> None:
    """Head (0), cross (90, 270) and tail (180) winds up to 90 % of V_l,max (the model's limit: the
    vehicle cannot hover in a wind of V_l,max): every flight that converges and passes verification as
    flown takes at least the bound."""
    to = math.radians(relative + jitter)          # the direction the wind blows from, from the route's
    wind = Wind(-speed * math.cos(to), -speed * math.sin(to))   # (east, north); the route flies east
    prob, r, v = _flat_straight_flight(d, wind)
    if v is not None and v.passed:
        assert r.flight_time_s >= lower_bound_s(prob, d), (r.flight_time_s, lower_bound_s(prob, d))
