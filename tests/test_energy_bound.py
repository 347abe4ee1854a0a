"""The energy certificate (uamlit.trajectory.bounds.phase_energy_bound): its pieces by hand, its
properties, and below every solved minimum-energy flight."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from uamlit.decomposition.regions import Region
from uamlit.params import Limits, Vehicle, Wind
from uamlit.trajectory import bounds as B
from uamlit.trajectory import dynamics as dyn
from uamlit.trajectory.ocp import OcpOptions, OcpProblem, solve_gcs_ocp

CALM = Wind(0.0, 0.0)
ENERGY = OcpOptions(objective="energy")


def test_lower_hull_and_floor() -> None:
    x = np.linspace(-1.0, 1.0, 201)
    hx, hy = B._lower_hull(x, np.abs(x) + 0.1 * np.sin(20 * x))
    # the hull is convex and below the points
    assert np.all(np.diff(np.diff(hy) / np.diff(hx)) >= -1e-12)
    assert np.all(np.interp(x, hx, hy) <= np.abs(x) + 0.1 * np.sin(20 * x) + 1e-12)
    f = B._floor_from_samples(x, x**2)
    fine = np.linspace(-1.0, 1.0, 20001)
    assert np.all(f.values(fine) <= fine**2)                 # the margin covers the chords
    assert f(0.0) == pytest.approx(0.0, abs=1e-3)
    assert f.rising()(-0.5) == pytest.approx(f(0.0)) and f.rising()(0.5) == pytest.approx(f(0.5))
    assert f(2.0) < 4.0 and f(2.0) > f(1.0)                  # extended by its end slope: below +inf, convex


def test_cruise_floor_is_the_steady_power() -> None:
    veh = Vehicle()
    cf = B.cruise_floor()
    v = np.array([20.0, 30.0, 45.0])
    steady = B._steady_cruise_power_w(v, veh)
    # the tangent inequality holds on the pitch grid (no shortfall): the floor is the steady power where
    # that is convex (above ~13 m/s), and its convex envelope below
    assert np.all(cf.gap_w >= -1e-6)
    assert np.all(cf.floor.values(v) <= steady) and np.all(cf.floor.values(v) >= steady - 1.0 - cf.floor.margin_w)
    low = np.linspace(0.0, 13.0, 131)
    assert np.all(cf.floor.values(low) <= B._steady_cruise_power_w(low, veh))
    # by hand at 40 m/s: drag power k V^3 + kappa m g v_i (Glauert) + profile, over eta
    k, V = dyn.drag_constant(veh), 40.0
    th = math.atan(k * V * V / veh.weight_n)
    vi = float(dyn.induced_velocity(veh.weight_n / math.cos(th), th, V, 0.0, veh))
    hand = (veh.induced_power_factor * veh.weight_n / math.cos(th) * vi + float(dyn.profile_power_w(th, V, 0.0, veh))
            + veh.weight_n * math.tan(th) * V) / veh.efficiency
    assert float(B._steady_cruise_power_w(np.array([V]), veh)[0]) == pytest.approx(hand, rel=1e-9)
    # the least power per metre in calm air is near 40 m/s, about 2.93 kJ/m
    per_m = B._steady_cruise_power_w(np.linspace(20, 50, 301), veh) / np.linspace(20, 50, 301)
    assert 38.0 < 20 + 0.1 * int(np.argmin(per_m)) < 43.0 and per_m.min() == pytest.approx(2926.0, rel=0.01)


def test_vertical_floor_is_the_steady_power() -> None:
    veh, w = Vehicle(), Wind()
    f = B.vertical_power_floor((w.speed_ms,))
    for vv in (-1.5, -0.5, 0.5, 1.5):
        fz = veh.weight_n + dyn.drag_constant(veh) * math.hypot(w.speed_ms, vv) * vv
        steady = float(B._vertical_power_w(np.array([fz]), vv, w.speed_ms, veh)[0])
        assert steady - 1e3 < f(vv) <= steady
    # climbing costs less than the climb power m g V_v / eta more than hovering (the axial flow lowers the
    # induced velocity), and descending costs more than hovering too (v_i grows, the climb term is 0)
    assert 0.4 < (f(1.5) - f(0.0)) / (veh.weight_n * 1.5 / veh.efficiency) < 1.0
    assert f(-1.5) > f(0.0)
    with pytest.raises(ValueError, match="unique"):
        B.vertical_power_floor((0.0,), veh, Limits(max_vertical_speed_ms=40.0, max_accel_ms2=9.7))


def test_convex_min_certifies_from_below() -> None:
    for c in (0.3, 2.0, 7.9):
        low, at = B._convex_min(lambda t, c=c: (t - c) ** 2 + abs(t - c) + 1.0, 0.0, 10.0)
        assert low <= 1.0 and low == pytest.approx(1.0, abs=1e-6) and at == pytest.approx(c, abs=1e-4)
    low, at = B._convex_min(lambda t: 3.0 * t, 1.0, 5.0)   # at the left end
    assert low <= 3.0 and low == pytest.approx(3.0, abs=1e-6)
    assert B._least_affine(lambda t: -t, 1.0) == (-math.inf, math.inf)


def _straight(d: float, ang: float, h: float, wind: Wind) -> OcpProblem:
    return OcpProblem((0.0, 0.0), (d * math.cos(ang), d * math.sin(ang)), 10.0, 5.0, h, wind=wind)


def test_bound_terms_and_properties() -> None:
    prob = _straight(20000.0, 0.0, 150.0, CALM)
    tb = B.lower_bound(prob, 20000.0)
    eb = B.phase_energy_bound(prob, tb)
    # the vertical phases: at least their time bound at the full-speed climb's (descent's) power
    f = B.vertical_power_floor((0.0,))
    assert eb.ascent_mj == pytest.approx(tb.ascent_s * f(140.0 / tb.ascent_s) / 1e6, rel=1e-6)
    assert eb.descent_mj == pytest.approx(tb.descent_s * f(-145.0 / tb.descent_s) / 1e6, rel=1e-6)
    # the cruise: at least the distance at the best energy per metre, plus the speed-up and slow-down
    per_m = float(np.min(B._steady_cruise_power_w(np.linspace(20, 50, 3001), Vehicle()) / np.linspace(20, 50, 3001)))
    assert 20000.0 * per_m / 1e6 * 0.999 < eb.cruise_mj < 20000.0 * per_m / 1e6 + 10.0
    assert eb.cruise_time_s >= tb.cruise_s
    # far above the simple floor it replaces
    assert eb.total_mj > 3.0 * B.energy_lower_bound(prob, tb).total_mj
    # a longer route, a higher cruise: more energy; a tail wind: less
    longer = B.phase_energy_bound(_straight(25000.0, 0.0, 150.0, CALM), B.lower_bound(_straight(25000.0, 0.0, 150.0, CALM), 25000.0))
    higher = _straight(20000.0, 0.0, 200.0, CALM)
    assert longer.total_mj > eb.total_mj and B.phase_energy_bound(higher, B.lower_bound(higher, 20000.0)).total_mj > eb.total_mj
    tail, head = _straight(20000.0, 0.0, 150.0, Wind(8.0, 0.0)), _straight(20000.0, 0.0, 150.0, Wind(-8.0, 0.0))
    e_tail = B.phase_energy_bound(tail, B.lower_bound(tail, 20000.0)).cruise_mj
    e_head = B.phase_energy_bound(head, B.lower_bound(head, 20000.0)).cruise_mj
    assert e_tail < eb.cruise_mj < e_head


@settings(max_examples=10, deadline=None, derandomize=True)
@given(d=st.floats(500.0, 40000.0), h=st.floats(136.0, 1225.0), we=st.floats(-12.0, 12.0),
       wn=st.floats(-12.0, 12.0), ang=st.floats(0.0, 2 * math.pi), extra=st.floats(0.0, 3000.0))
def test_bound_monotone_in_the_path(d: float, h: float, we: float, wn: float, ang: float, extra: float) -> None:
    """A longer obstacle-aware path can only raise the bound; every term is positive."""
    wind = Wind(we, wn)
    prob = _straight(d, ang, h, wind)
    short = B.phase_energy_bound(prob, B.lower_bound(prob, d))
    long_ = B.phase_energy_bound(prob, B.lower_bound(prob, d + extra))
    assert long_.total_mj >= short.total_mj - 1e-6
    assert short.ascent_mj > 0 and short.cruise_mj > 0 and short.descent_mj > 0


def _solve_energy(prob: OcpProblem, n_cruise: int = 20):
    goal = prob.destination_xy
    lo = np.minimum((0.0, 0.0), goal) - 300.0
    hi = np.maximum((0.0, 0.0), goal) + 300.0
    return solve_gcs_ocp(prob, [Region.box(1, lo[0], hi[0], lo[1], hi[1])], np.array([(0.0, 0.0), goal]),
                         n_cruise, ENERGY)


@pytest.mark.parametrize("wind", [CALM, Wind(0.0, 6.0), Wind(6.0, 0.0), Wind(-6.0, 0.0)],
                         ids=["calm", "cross", "tail", "head"])
def test_bound_below_minimum_energy_flights(wind: Wind) -> None:
    """A 5 km straight route in calm air and in cross, tail and head winds: the bound is below the
    minimum-energy flight and within 6 % of it (measured: 1.5 % calm, 4-5 % in the winds)."""
    prob = _straight(5000.0, 0.0, 150.0, wind)
    r = _solve_energy(prob)
    assert r.ok, r.records[-1].status
    energy = float(r.trajectory.energy_MJ[-1])
    eb = B.phase_energy_bound(prob, B.lower_bound(prob, 5000.0))
    assert eb.total_mj <= energy <= 1.06 * eb.total_mj


@pytest.mark.slow
@settings(max_examples=6, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(d=st.floats(600.0, 12000.0), ang=st.floats(0.0, 2 * math.pi), h=st.floats(136.0, 400.0),
       w=st.floats(0.0, 12.0), wdir=st.floats(0.0, 2 * math.pi))
def test_bound_below_solved_minimum_energy_flights(d: float, ang: float, h: float, w: float, wdir: float) -> None:
    """Over random straight routes, altitudes and winds the energy bound never exceeds the solved
    minimum-energy flight's energy (one straight region: the solve is the minimum up to discretisation),
    nor the minimum-time flight's."""
    prob = _straight(d, ang, h, Wind(w * math.sin(wdir), w * math.cos(wdir)))
    r = _solve_energy(prob)
    assert r.ok, r.records[-1].status
    eb = B.phase_energy_bound(prob, B.lower_bound(prob, d))
    assert eb.total_mj <= float(r.trajectory.energy_MJ[-1])
    goal = prob.destination_xy
    lo, hi = np.minimum((0.0, 0.0), goal) - 300.0, np.maximum((0.0, 0.0), goal) + 300.0
    t = solve_gcs_ocp(prob, [Region.box(1, lo[0], hi[0], lo[1], hi[1])], np.array([(0.0, 0.0), goal]), 20)
    assert t.ok and eb.total_mj <= float(t.trajectory.energy_MJ[-1])
