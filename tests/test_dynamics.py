"""The flight model (uamlit.trajectory.dynamics) against hand-computed values."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from uamlit.trajectory import dynamics as dyn
from uamlit.params import G_MS2, RHO_KGM3, Limits, Vehicle, Wind

VEH = Vehicle()
LIM = Limits()


def test_hover_power_matches_momentum_theory() -> None:
    # Still air, hover: T = m g = 2940 * 9.8 = 28812 N,
    # v_h = sqrt(T / (2 n_r rho pi R^2)) = sqrt(28812 / (2*4*1.225*pi*16)) = 7.648 m/s,
    # profile = 1/8 rho pi Omega^3 R^5 sigma C_dr (F_p = 1 at zero airspeed) = 11.886 kW,
    # P = (kappa T v_h + profile) / eta = (1.15*28812*7.648 + 11886) / 0.9 = 288.88 kW.
    T = VEH.mass_kg * G_MS2
    v_h = math.sqrt(T / (2 * VEH.n_rotors * RHO_KGM3 * math.pi * VEH.rotor_radius_m**2))
    profile = (0.125 * RHO_KGM3 * math.pi * VEH.rotor_speed_rads**3 * VEH.rotor_radius_m**5 * VEH.solidity
               * VEH.blade_drag_coeff)
    expected = (VEH.induced_power_factor * T * v_h + profile) / VEH.efficiency
    assert v_h == pytest.approx(7.648, abs=1e-3)
    assert expected == pytest.approx(288.88e3, rel=1e-4)
    vi = dyn.induced_velocity(T, 0.0, 0.0, 0.0, VEH)
    assert float(vi) == pytest.approx(v_h, rel=1e-12)
    assert float(dyn.power_w(T, vi, 0.0, 0.0, 0.0, VEH)) == pytest.approx(expected, rel=1e-9)


def test_drag_at_max_speed() -> None:
    # D = 1/2 rho V^2 S C_D = 0.5 * 1.225 * 50.4^2 * 1.1984 * 1 = 1864.53 N
    d = dyn.drag(LIM.max_horizontal_speed_ms, 0.0, VEH)
    assert float(d) == pytest.approx(1864.53, abs=0.01)
    assert float(dyn.drag_horizontal(LIM.max_horizontal_speed_ms, 0.0, VEH)) == pytest.approx(float(d), rel=1e-9)
    # components of drag along the airspeed: D cos(gamma), D sin(gamma)
    vl, vv = 30.0, -1.5
    D = float(dyn.drag(vl, vv, VEH))
    g = math.atan2(vv, vl)
    assert float(dyn.drag_horizontal(vl, vv, VEH)) == pytest.approx(D * math.cos(g), rel=1e-9)
    assert float(dyn.drag_vertical(vl, vv, VEH)) == pytest.approx(D * math.sin(g), rel=1e-9)


@pytest.mark.parametrize("T,theta,vl,vv", [
    (28812.0, 0.0, 5.15, 1.5),        # climb in the paper's wind
    (28812.0, 0.0, 5.15, -1.5),       # descent
    (29300.0, math.radians(3.7), 50.4, 0.0),   # fast cruise
    (29300.0, math.radians(-9.0), 20.0, 0.0),  # decelerating
    (40000.0, math.radians(1.0), 0.0, 0.0),    # still-air hover, heavy thrust
])
def test_induced_velocity_solves_eq2(T: float, theta: float, vl: float, vv: float) -> None:
    vi = float(dyn.induced_velocity(T, theta, vl, vv, VEH))
    assert vi > 0
    V = math.hypot(vl, vv)
    a = theta + math.atan2(vv, vl)
    vh2 = T / (2 * VEH.n_rotors * RHO_KGM3 * math.pi * VEH.rotor_radius_m**2)
    # Eq. 2 itself, unsquared
    assert vi == pytest.approx(vh2 / math.sqrt((V * math.cos(a)) ** 2 + (V * math.sin(a) + vi) ** 2), rel=1e-10)
    assert abs(float(dyn.induced_velocity_residual(vi, T, theta, vl, vv, VEH))) < 1e-8 * vh2**2


def test_forward_flight_reduces_induced_velocity() -> None:
    T = VEH.weight_n
    vh = float(dyn.hover_induced_velocity(T, VEH))
    vi = dyn.induced_velocity(T, 0.05, np.array([0.0, 10.0, 30.0, 50.0]), 0.0, VEH)
    assert vi[0] == pytest.approx(vh)
    assert np.all(np.diff(vi) < 0)
    # at high speed v_i ~ v_h^2 / V (Glauert)
    assert vi[-1] == pytest.approx(vh**2 / 50.0, rel=0.05)


def test_numpy_and_casadi_agree() -> None:
    xs = [ca.SX.sym(n) for n in ("T", "vi", "th", "vl", "vv", "ph")]
    T, vi, th, vl, vv, ph = xs
    outs = [dyn.power_w(T, vi, th, vl, vv, VEH), dyn.vertical_acceleration(T, th, vl, vv, VEH),
            dyn.horizontal_acceleration(T, th, ph, vl, VEH, vv), dyn.induced_velocity_residual(vi, T, th, vl, vv, VEH),
            dyn.profile_power_factor(th, vl, vv, VEH), dyn.rotor_angle_of_attack(th, vl, vv)]
    f = ca.Function("f", xs, outs)
    vals = (29000.0, 2.3, 0.06, 35.0, 0.4, -0.1)
    got = [float(o) for o in f(*vals)]
    want = [dyn.power_w(*vals[:5], VEH), dyn.vertical_acceleration(vals[0], vals[2], vals[3], vals[4], VEH),
            dyn.horizontal_acceleration(vals[0], vals[2], vals[5], vals[3], VEH, vals[4]),
            dyn.induced_velocity_residual(vals[1], vals[0], vals[2], vals[3], vals[4], VEH),
            dyn.profile_power_factor(vals[2], vals[3], vals[4], VEH), dyn.rotor_angle_of_attack(*vals[2:5])]
    np.testing.assert_allclose(got, [float(w) for w in want], rtol=1e-12)


def test_power_max_term_and_climb() -> None:
    T = VEH.weight_n
    # descending: T V sin(alpha) < 0 is clipped to 0 by max(., 0)
    assert float(dyn.climb_power_w(T, 0.0, 5.0, -1.5)) < 0
    vi = float(dyn.induced_velocity(T, 0.0, 5.0, -1.5, VEH))
    p = float(dyn.power_w(T, vi, 0.0, 5.0, -1.5, VEH))
    base = (VEH.induced_power_factor * T * vi + float(dyn.profile_power_w(0.0, 5.0, -1.5, VEH))) / VEH.efficiency
    assert p == pytest.approx(base)
    # climbing at 1.5 m/s adds T V sin(alpha) = T * 1.5 / eta
    vi = float(dyn.induced_velocity(T, 0.0, 0.0, 1.5, VEH))
    p = float(dyn.power_w(T, vi, 0.0, 0.0, 1.5, VEH))
    base = (VEH.induced_power_factor * T * vi + float(dyn.profile_power_w(0.0, 0.0, 1.5, VEH))) / VEH.efficiency
    assert p - base == pytest.approx(T * 1.5 / VEH.efficiency)


def test_hover_in_wind_path_constraints() -> None:
    wind = Wind()
    vl, psi = dyn.hover_airspeed(wind), dyn.hover_heading(wind)
    ve, vn = dyn.planar_velocity(vl, psi, wind)
    assert abs(ve) < 1e-12 and abs(vn) < 1e-12
    T, th = dyn.hover_thrust_n(VEH, wind)
    assert abs(float(dyn.hover_balance_residual(T, th, vl, 0.0, VEH))) < 1e-9
    assert abs(float(dyn.vertical_acceleration(T, th, vl, 0.0, VEH))) < 1e-12
    # the hover pitch is tiny: D(|W|) / m g
    assert th == pytest.approx(float(dyn.drag(vl, 0.0, VEH)) / VEH.weight_n, rel=1e-3)


def test_level_turn_and_latlon_rates() -> None:
    T = VEH.weight_n / (math.cos(0.1) * math.cos(0.05))
    assert abs(float(dyn.level_flight_residual(T, 0.05, 0.1, VEH))) < 1e-9
    # coordinated turn: V dpsi/dt = g tan(phi) / cos(theta)
    assert float(dyn.turn_rate(T, 0.1, 40.0, VEH)) * 40.0 == pytest.approx(G_MS2 * math.tan(0.1) / math.cos(0.05))
    # lat/lon rates: a northward ground speed of 10 m/s at the equator, h = 0
    dlat, dlon = dyn.latlon_rates(0.0, 10.0, 0.0, 0.0, Wind(0.0, 0.0))
    assert float(dlat) == pytest.approx(10.0 / 6_371_000.0)
    assert float(dlon) == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize("lat", [40.5, 40.7, 40.9])
def test_ellipsoid_rates_match_pyproj_geodesics(lat: float) -> None:
    from pyproj import Geod

    geod = Geod(ellps="GRS80")
    phi = math.radians(lat)
    # 1 m/s north and east at 150 m: the rates times 1 s match 1 m steps on the GRS80 ellipsoid scaled
    # to the height (M + h, (N + h) cos(lat))
    m_r, n_r = dyn.radii_of_curvature(phi)
    dlat, dlon = dyn.latlon_rates_ellipsoid(phi, 0.0, 1.0, 150.0)
    lon2, lat2, _ = geod.fwd(-73.9, lat, 0.0, 1.0)
    assert dlat * (m_r + 150.0) == pytest.approx(1.0, rel=1e-12)
    assert math.radians(lat2 - lat) * m_r == pytest.approx(1.0, rel=1e-6)
    dlat, dlon = dyn.latlon_rates_ellipsoid(phi, 1.0, 0.0, 0.0)
    lon2, lat2, _ = geod.fwd(-73.9, lat, 90.0, 1.0)
    assert dlon == pytest.approx(math.radians(lon2 + 73.9), rel=1e-6) and dlat == 0.0
