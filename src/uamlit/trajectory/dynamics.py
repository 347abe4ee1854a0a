"""The eVTOL flight model of the paper (Section II, Eqs. 1-10), written once.

Every function here is *generic*: it accepts numpy arrays / floats **or** CasADi symbols (``SX``,
``MX``, ``DM``) and picks the matching maths namespace, so the optimal-control transcription
(:mod:`uamlit.trajectory.ocp`) and the independent verification (:mod:`uamlit.trajectory.verify`) evaluate exactly the same
physics. The only function that is numpy-only is :func:`induced_velocity`, the 1-D root find of
Eq. 2; in the NLP the induced velocity is a decision variable tied to the residual
:func:`induced_velocity_residual` by an equality constraint.

Notation (paper's): horizontal airspeed ``V_l``, vertical airspeed ``V_v``, thrust ``T``, rotor
pitch ``theta``, roll ``phi``, heading ``psi`` (from north, clockwise), wind ``W = (W_E, W_N)``.

Derived quantities (Eq. 1), written without divisions so that they stay smooth at hover:

* airspeed ``V = sqrt(V_l^2 + V_v^2)``,
* flight-path angle ``gamma = atan2(V_v, V_l)``, so ``V cos(gamma) = V_l`` and ``V sin(gamma) = V_v``,
* drag ``D = 1/2 rho V^2 S C_D``; its components are ``D cos(gamma) = k V V_l`` and
  ``D sin(gamma) = k V V_v`` with ``k = 1/2 rho S C_D``,
* rotor angle of attack ``alpha = theta + gamma``; the two flow components through the disc are
  ``V sin(alpha) = V_l sin(theta) + V_v cos(theta)`` and ``V cos(alpha) = V_l cos(theta) - V_v sin(theta)``,
* induced velocity ``v_i``: positive root of ``v_i = v_h^2 / sqrt((V cos a)^2 + (V sin a + v_i)^2)``
  (Eq. 2) with hover value ``v_h = sqrt(T / (2 n_r rho pi R^2))`` (Eq. 3), used here in the squared
  form ``v_i^2 ((V cos a)^2 + (V sin a + v_i)^2) - v_h^4 = 0``,
* profile power factor ``F_p = 1 + 4.6 (V cos(alpha) / (Omega R))^2`` (Eq. 4),
* battery power ``P = (kappa T v_i + 1/8 rho pi Omega^3 R^5 sigma C_dr F_p + max(T V sin(alpha), 0)) / eta``.
  The profile term is the paper's as printed (no factor ``n_r``).

Dynamics (Eqs. 7-8): vertical phases ``h' = V_v``, ``V_v' = (T cos(theta) - D sin(gamma))/m - g``;
cruise ``V_l' = (T cos(phi) sin(theta) - D cos(gamma))/m``, ``psi' = T sin(phi)/(m V_l)``, and the
position either in planar EPSG:32118 metres (``east' = V_l sin(psi) + W_E``,
``north' = V_l cos(psi) + W_N``, used by the OCP) or in the paper's latitude/longitude
(``lambda' = (V_l cos(psi) + W_N)/(R_e + h)``, ``tau' = (V_l sin(psi) + W_E)/((R_e + h) cos(lambda))``,
used by verification).

Path constraints (Section II-C): hover in wind in the vertical phases (``V_l = |W|``, ``phi = 0``,
``psi = atan2(-W_E, -W_N)``, ``T sin(theta) = D cos(gamma)``) and level flight in cruise
(``V_v = 0``, ``T cos(phi) cos(theta) = m g``).
"""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from uamlit.params import EARTH_RADIUS_M, G_MS2, RHO_KGM3, Vehicle, Wind

#: Coefficient of the profile-power factor F_p (Eq. 4).
PROFILE_FACTOR_COEFF = 4.6
#: A tiny squared speed (m^2/s^2) added under the square root of the airspeed, so that ``V`` is smooth
#: at ``V_l = V_v = 0`` (possible only without wind). It changes ``V`` by < 1e-7 m/s at 5 m/s.
AIRSPEED_EPS2 = 1e-12

_NP = SimpleNamespace(sin=np.sin, cos=np.cos, tan=np.tan, sqrt=np.sqrt, atan2=np.arctan2, fmax=np.maximum)
_CA = SimpleNamespace(sin=ca.sin, cos=ca.cos, tan=ca.tan, sqrt=ca.sqrt, atan2=ca.atan2, fmax=ca.fmax)

_CASADI_TYPES = (ca.SX, ca.MX, ca.DM)


def _ns(*args: Any) -> SimpleNamespace:
    """The maths namespace: CasADi if any argument is a CasADi object, numpy otherwise."""
    return _CA if any(isinstance(a, _CASADI_TYPES) for a in args) else _NP


# --------------------------------------------------------------------------------------------------
# Derived variables (Eq. 1)
# --------------------------------------------------------------------------------------------------
def drag_constant(vehicle: Vehicle) -> float:
    """``k = 1/2 rho S C_D`` (kg/m), so that ``D = k V^2``."""
    return 0.5 * RHO_KGM3 * vehicle.ref_area_m2 * vehicle.drag_coeff


def airspeed(vl: Any, vv: Any) -> Any:
    """``V = sqrt(V_l^2 + V_v^2)`` (m/s)."""
    m = _ns(vl, vv)
    return m.sqrt(vl**2 + vv**2 + AIRSPEED_EPS2)


def drag(vl: Any, vv: Any, vehicle: Vehicle) -> Any:
    """``D = 1/2 rho V^2 S C_D`` (N)."""
    return drag_constant(vehicle) * (vl**2 + vv**2)


def drag_horizontal(vl: Any, vv: Any, vehicle: Vehicle) -> Any:
    """``D cos(gamma) = k V V_l`` (N), the drag component along the horizontal airspeed."""
    return drag_constant(vehicle) * airspeed(vl, vv) * vl


def drag_vertical(vl: Any, vv: Any, vehicle: Vehicle) -> Any:
    """``D sin(gamma) = k V V_v`` (N), the drag component along the vertical airspeed."""
    return drag_constant(vehicle) * airspeed(vl, vv) * vv


def flight_path_angle(vl: Any, vv: Any) -> Any:
    """``gamma = atan2(V_v, V_l)`` (rad); equals the paper's ``atan(V_v/V_l)`` for ``V_l > 0``."""
    return _ns(vl, vv).atan2(vv, vl)


def rotor_angle_of_attack(theta: Any, vl: Any, vv: Any) -> Any:
    """``alpha = theta + atan(V_v/V_l)`` (rad)."""
    return theta + flight_path_angle(vl, vv)


def disc_normal_flow(theta: Any, vl: Any, vv: Any) -> Any:
    """``V sin(alpha) = V_l sin(theta) + V_v cos(theta)`` (m/s)."""
    m = _ns(theta, vl, vv)
    return vl * m.sin(theta) + vv * m.cos(theta)


def disc_edgewise_flow(theta: Any, vl: Any, vv: Any) -> Any:
    """``V cos(alpha) = V_l cos(theta) - V_v sin(theta)`` (m/s)."""
    m = _ns(theta, vl, vv)
    return vl * m.cos(theta) - vv * m.sin(theta)


def hover_induced_velocity_sq(thrust: Any, vehicle: Vehicle) -> Any:
    """``v_h^2 = T / (2 n_r rho pi R^2)`` (m^2/s^2), Eq. 3 squared."""
    return thrust / (2.0 * vehicle.n_rotors * RHO_KGM3 * math.pi * vehicle.rotor_radius_m**2)


def hover_induced_velocity(thrust: Any, vehicle: Vehicle) -> Any:
    """``v_h = sqrt(T / (2 n_r rho pi R^2))`` (m/s), Eq. 3."""
    return _ns(thrust).sqrt(hover_induced_velocity_sq(thrust, vehicle))


def induced_velocity_residual(vi: Any, thrust: Any, theta: Any, vl: Any, vv: Any, vehicle: Vehicle) -> Any:
    """Residual of Eq. 2 in squared form, m^4/s^4:
    ``r = v_i^2 ((V cos(alpha))^2 + (V sin(alpha) + v_i)^2) - v_h^4``.

    For ``v_i > 0`` it vanishes exactly when Eq. 2 holds (multiply Eq. 2 by the square root and square;
    both sides are positive). No square root, no division: safe for the NLP.
    """
    u = disc_edgewise_flow(theta, vl, vv)
    w = disc_normal_flow(theta, vl, vv)
    return vi**2 * (u**2 + (w + vi) ** 2) - hover_induced_velocity_sq(thrust, vehicle) ** 2


def induced_velocity(thrust: Any, theta: Any, vl: Any, vv: Any, vehicle: Vehicle,
                     iterations: int = 80) -> NDArray[np.float64]:
    """The induced velocity ``v_i`` (m/s) of Eq. 2, by a vectorised safeguarded root find (numpy only).

    ``f(v) = v^2 (u^2 + (w + v)^2) - v_h^4`` with ``u = V cos(alpha)``, ``w = V sin(alpha)``. ``f(0) =
    -v_h^4 <= 0`` and ``f(v_h + |w|) >= v_h^2 v_h^2 - v_h^4 = 0`` (because ``w + v >= v_h``), so a root
    lies in ``[0, v_h + |w|]``. Bisection (``iterations`` halvings, more than enough for float64) is
    followed by two Newton polishing steps kept inside the bracket. For ``w >= 0`` (climb, forward
    flight with forward tilt) ``f`` is strictly increasing on ``v > 0`` and the root is unique; for the
    paper's mild descent rates (``|V_v| <= 1.5 m/s`` against ``v_h ~ 7.6 m/s``) it is unique too.
    """
    T = np.asarray(thrust, float)
    th, l, v = np.broadcast_arrays(np.asarray(theta, float), np.asarray(vl, float), np.asarray(vv, float))
    T = np.broadcast_to(T, th.shape)
    u = disc_edgewise_flow(th, l, v)
    w = disc_normal_flow(th, l, v)
    vh2 = hover_induced_velocity_sq(np.maximum(T, 0.0), vehicle)
    vh4 = vh2**2
    lo = np.zeros_like(vh2)
    hi = np.sqrt(vh2) + np.abs(w) + 1e-12

    def f(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return x**2 * (u**2 + (w + x) ** 2) - vh4

    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        neg = f(mid) < 0
        lo = np.where(neg, mid, lo)
        hi = np.where(neg, hi, mid)
    x = 0.5 * (lo + hi)
    for _ in range(2):
        df = 2 * x * (u**2 + (w + x) ** 2) + 2 * x**2 * (w + x)
        step = np.where(np.abs(df) > 0, f(x) / np.where(df == 0, 1.0, df), 0.0)
        x_new = x - step
        x = np.where((x_new >= lo) & (x_new <= hi), x_new, x)
    return x


def profile_power_factor(theta: Any, vl: Any, vv: Any, vehicle: Vehicle) -> Any:
    """``F_p = 1 + 4.6 (V cos(alpha) / (Omega R))^2`` (Eq. 4)."""
    tip = vehicle.rotor_speed_rads * vehicle.rotor_radius_m
    return 1.0 + PROFILE_FACTOR_COEFF * (disc_edgewise_flow(theta, vl, vv) / tip) ** 2


def profile_power_w(theta: Any, vl: Any, vv: Any, vehicle: Vehicle) -> Any:
    """Profile power ``1/8 rho pi Omega^3 R^5 sigma C_dr F_p`` (W), as printed in the paper."""
    base = (0.125 * RHO_KGM3 * math.pi * vehicle.rotor_speed_rads**3 * vehicle.rotor_radius_m**5
            * vehicle.solidity * vehicle.blade_drag_coeff)
    return base * profile_power_factor(theta, vl, vv, vehicle)


def climb_power_w(thrust: Any, theta: Any, vl: Any, vv: Any) -> Any:
    """``T V sin(alpha)`` (W), before the ``max(., 0)`` of Eq. 1."""
    return thrust * disc_normal_flow(theta, vl, vv)


def power_from_parts_w(thrust: Any, vi: Any, theta: Any, vl: Any, vv: Any, climb_w: Any,
                       vehicle: Vehicle) -> Any:
    """``(kappa T v_i + profile + climb) / eta`` (W) with the climb term supplied by the caller.

    With ``climb = max(T V sin(alpha), 0)`` this is the paper's ``P``; the NLP passes an epigraph
    variable ``c >= max(T V sin(alpha), 0)`` instead (see :mod:`uamlit.trajectory.ocp`).
    """
    return (vehicle.induced_power_factor * thrust * vi + profile_power_w(theta, vl, vv, vehicle)
            + climb_w) / vehicle.efficiency


def power_w(thrust: Any, vi: Any, theta: Any, vl: Any, vv: Any, vehicle: Vehicle) -> Any:
    """Battery power ``P`` (W), Eq. 1."""
    m = _ns(thrust, vi, theta, vl, vv)
    return power_from_parts_w(thrust, vi, theta, vl, vv, m.fmax(climb_power_w(thrust, theta, vl, vv), 0.0),
                              vehicle)


# --------------------------------------------------------------------------------------------------
# Dynamics (Eqs. 7-8)
# --------------------------------------------------------------------------------------------------
def vertical_acceleration(thrust: Any, theta: Any, vl: Any, vv: Any, vehicle: Vehicle) -> Any:
    """``dV_v/dt = (T cos(theta) - D sin(gamma)) / m - g`` (m/s^2), Eq. 7."""
    m = _ns(thrust, theta, vl, vv)
    return (thrust * m.cos(theta) - drag_vertical(vl, vv, vehicle)) / vehicle.mass_kg - G_MS2


def horizontal_acceleration(thrust: Any, theta: Any, phi: Any, vl: Any, vehicle: Vehicle, vv: Any = 0.0) -> Any:
    """``dV_l/dt = (T cos(phi) sin(theta) - D cos(gamma)) / m`` (m/s^2), Eq. 8."""
    m = _ns(thrust, theta, phi, vl, vv)
    return (thrust * m.cos(phi) * m.sin(theta) - drag_horizontal(vl, vv, vehicle)) / vehicle.mass_kg


def lateral_force_per_mass(thrust: Any, phi: Any, vehicle: Vehicle) -> Any:
    """``T sin(phi) / m`` (m/s^2) = ``V_l dpsi/dt``, the centripetal acceleration of a turn."""
    return thrust * _ns(thrust, phi).sin(phi) / vehicle.mass_kg


def turn_rate(thrust: Any, phi: Any, vl: Any, vehicle: Vehicle) -> Any:
    """``dpsi/dt = T sin(phi) / (m V_l)`` (rad/s), Eq. 8."""
    return lateral_force_per_mass(thrust, phi, vehicle) / vl


def planar_velocity(vl: Any, psi: Any, wind: Wind) -> tuple[Any, Any]:
    """Ground velocity (east, north) in m/s: ``(V_l sin(psi) + W_E, V_l cos(psi) + W_N)``."""
    m = _ns(vl, psi)
    return vl * m.sin(psi) + wind.east_ms, vl * m.cos(psi) + wind.north_ms


def planar_velocity_turned(vl: Any, psi: Any, wind: Wind, turn: Any, east: Any, north: Any) -> tuple[Any, Any]:
    """:func:`planar_velocity` with the grid wind turned by ``turn.angle(east, north)`` rad
    (:class:`uamlit.data.geo.WindTurn`: a wind of constant true direction seen in grid axes); the plain
    grid wind when ``turn`` is None or zero."""
    if turn is None or turn.is_zero:
        return planar_velocity(vl, psi, wind)
    m = _ns(vl, psi, east, north)
    d = turn.angle(east, north)
    we = wind.east_ms * m.cos(d) - wind.north_ms * m.sin(d)
    wn = wind.east_ms * m.sin(d) + wind.north_ms * m.cos(d)
    return vl * m.sin(psi) + we, vl * m.cos(psi) + wn


def latlon_rates(lat_rad: Any, vl: Any, psi: Any, alt_m: Any, wind: Wind) -> tuple[Any, Any]:
    """The paper's ``(dlambda/dt, dtau/dt)`` in rad/s (Eq. 8, sphere of radius ``R_e + h``)."""
    m = _ns(lat_rad, vl, psi, alt_m)
    ve, vn = planar_velocity(vl, psi, wind)
    r = EARTH_RADIUS_M + alt_m
    return vn / r, ve / (r * m.cos(lat_rad))


# --------------------------------------------------------------------------------------------------
# Path constraints (Section II-C)
# --------------------------------------------------------------------------------------------------
#: Winds below this speed, m/s, are calm: no hover heading, and a hover airspeed of exactly 0 (a
#: residual 5e-51 m/s made the turn rate's ``1 / V_l`` blow up in the transcription).
CALM_WIND_MS = 1e-9


def is_calm(wind: Wind) -> bool:
    """Whether ``wind`` is calm (:data:`CALM_WIND_MS`)."""
    return wind.speed_ms < CALM_WIND_MS


def hover_airspeed(wind: Wind) -> float:
    """Horizontal airspeed that cancels the wind: ``V_l = |W|`` (m/s), 0 in calm air."""
    return 0.0 if is_calm(wind) else wind.speed_ms


def hover_heading(wind: Wind) -> float:
    """Heading into the wind, ``psi = atan2(-W_E, -W_N)`` (rad, from north, clockwise)."""
    return math.atan2(-wind.east_ms, -wind.north_ms)


def hover_balance_residual(thrust: Any, theta: Any, vl: Any, vv: Any, vehicle: Vehicle) -> Any:
    """``T sin(theta) - D cos(gamma)`` (N): zero when the horizontal forces balance in the vertical phases."""
    return thrust * _ns(thrust, theta).sin(theta) - drag_horizontal(vl, vv, vehicle)


def level_thrust(theta: Any, phi: Any, vehicle: Vehicle) -> Any:
    """``T = m g / (cos(theta) cos(phi))`` (N): the thrust of level flight at a pitch and roll, which
    the cruise flies between its points (it holds the altitude, as an altitude-hold loop does)."""
    m = _ns(theta, phi)
    return vehicle.weight_n / (m.cos(theta) * m.cos(phi))


def level_flight_residual(thrust: Any, theta: Any, phi: Any, vehicle: Vehicle) -> Any:
    """``T cos(phi) cos(theta) - m g`` (N): zero in level cruise."""
    m = _ns(thrust, theta, phi)
    return thrust * m.cos(phi) * m.cos(theta) - vehicle.weight_n


def hover_thrust_n(vehicle: Vehicle, wind: Wind, vv: float = 0.0) -> tuple[float, float]:
    """Thrust and pitch of steady hover in the wind (``dV_v/dt = 0`` and the horizontal balance).

    Solves ``T cos(theta) = m g + D sin(gamma)``, ``T sin(theta) = D cos(gamma)`` in closed form.
    Returns ``(T [N], theta [rad])``.
    """
    vl = hover_airspeed(wind)
    fz = vehicle.weight_n + float(drag_vertical(vl, vv, vehicle))
    fx = float(drag_horizontal(vl, vv, vehicle))
    return math.hypot(fx, fz), math.atan2(fx, fz)


# --------------------------------------------------------------------------------------------------
# Latitude/longitude on the ellipsoid (verification)
# --------------------------------------------------------------------------------------------------
#: GRS80 (NAD83, the datum of EPSG:32118; WGS84 differs in the 10th digit of f): semi-major axis (m) and
#: first eccentricity squared.
GRS80_A_M = 6378137.0
GRS80_E2 = (lambda f: f * (2.0 - f))(1.0 / 298.257222101)


def radii_of_curvature(lat_rad: Any, a_m: float = GRS80_A_M, e2: float = GRS80_E2) -> tuple[Any, Any]:
    """Meridional ``M = a (1 - e^2) / (1 - e^2 sin^2 lat)^(3/2)`` and prime-vertical
    ``N = a / (1 - e^2 sin^2 lat)^(1/2)`` radii of curvature of the ellipsoid, m."""
    m = _ns(lat_rad)
    w2 = 1.0 - e2 * m.sin(lat_rad) ** 2
    n = a_m / m.sqrt(w2)
    return n * (1.0 - e2) / w2, n


def latlon_rates_ellipsoid(lat_rad: Any, east_ms: Any, north_ms: Any, alt_m: Any,
                           a_m: float = GRS80_A_M, e2: float = GRS80_E2) -> tuple[Any, Any]:
    """``(dlat/dt, dlon/dt)`` in rad/s of a ground velocity given in *true* east/north components (m/s)
    at ellipsoidal height ``alt_m``: ``north / (M + h)`` and ``east / ((N + h) cos(lat))``. This is the
    paper's Eq. 8 with the ellipsoid's radii of curvature in place of the sphere's ``R_e``."""
    m_r, n_r = radii_of_curvature(lat_rad, a_m, e2)
    return north_ms / (m_r + alt_m), east_ms / ((n_r + alt_m) * _ns(lat_rad).cos(lat_rad))


def planar_scale(lat_deg: float, lon_deg: float, altitude_m: float) -> float:
    """Grid metres of EPSG:32118 per metre flown at ``altitude_m`` (level, over (lat, lon)): the
    projection's point scale factor ``k`` times ``R / (R + h)`` with the Gaussian radius ``R = sqrt(M N)``
    (a flight at height ``h`` sweeps a smaller angle per metre than the ground does). At 136 m it is
    ``1 - 2e-5``, at 1225 m ``1 - 1.9e-4``: 0.6 m and 5.8 m over a 30 km cruise, which a planar
    transcription without it leaves between the planned flight and the one flown over the ellipsoid."""
    from uamlit.data.geo import scale_factor

    m_r, n_r = radii_of_curvature(math.radians(lat_deg))
    r = math.sqrt(m_r * n_r)
    return float(scale_factor(lat_deg, lon_deg)) * r / (r + altitude_m)
