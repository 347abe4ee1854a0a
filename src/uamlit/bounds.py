"""A lower bound on the flight time: no trajectory satisfying the model of Section II can be faster.

The three phases follow each other (vertical ascent, level cruise, vertical descent), so
``t_F >= t_up + t_h + t_down`` and each term can be bounded on its own.

**Rest-to-rest with bounded speed and acceleration.** A point that moves a distance ``d`` along any
path, starting and ending at rest, with speed ``|v| <= v_max`` and ``|d|v|/dt| <= |dv/dt| <= a``,
needs at least (bang-bang: full acceleration, coast at ``v_max``, full deceleration)

    t*(d, v_max, a) = d / v_max + v_max / a        if d >= v_max^2 / a,
                    = 2 sqrt(d / a)                  otherwise.

**Vertical phases.** ``|V_v| <= V_v,max`` and ``|dV_v/dt| <= a_max`` (Eq. 9), ``V_v = 0`` at both ends
(the boundary conditions and the level cruise), distance ``|h_c - h_0|`` (resp. ``|h_c - h_F|``):
``t_up >= t*(|h_c - h_0|, V_v,max, a_max)``.

**Horizontal phase.** The cruise starts and ends hovering in the wind (ground velocity 0). The ground
velocity is ``V_l e(psi) + W``, so its magnitude is at most ``V_l,max + |W|``; since ``W`` is constant
the ground acceleration equals the air-velocity acceleration, whose along-track and normal components
are (Eq. 8 with ``T cos(phi) cos(theta) = m g``)

    dV_l/dt      = g tan(theta) - D/m,              |.| <= min(a_max, g tan(theta_max) + D_max/m),
    V_l dpsi/dt  = T sin(phi)/m = g tan(phi)/cos(theta),   |.| <= g tan(phi_max)/cos(theta_max),

with ``D_max = 1/2 rho S C_D V_l,max^2`` (``D >= 0``, so drag helps only when decelerating, which the
bound allows for). Hence ``|a_ground| <= a_h = sqrt(min(a_max, g tan(theta_max) + D_max/m)^2 +
(g tan(phi_max)/cos(theta_max))^2)`` and, with ``d`` at least the shortest obstacle-free path length,
``t_h >= t*(d, V_l,max + |W|, a_h)``. Everything ignored (power, rates, the exact wind direction,
heading changes) can only make the true optimum slower.

**Horizontal phase, with the wind's direction.** The bound above gives the wind every direction at once.
A second bound uses the actual wind. Let ``u = v_ground - W`` be the air velocity (``|u| = V_l <=
V_l,max = V``); the cruise starts and ends hovering, ``u(0) = u(T) = -W``, and ``|du/dt| <= a_h``. Over a
cruise of duration ``T`` the air displacement is ``int u dt = Delta - W T`` (``Delta`` the ground
displacement, goal minus start, whatever the path). Project on ``e = (Delta - W T)/|Delta - W T|``: the
scalar ``u.e`` starts and ends at ``c = -W.e``, never exceeds ``V`` and changes at most at rate ``a_h``,
so its integral is at most ``V T - (V - c)^2 / a_h`` (ramp up, coast, ramp down; ``c T + a_h T^2 / 4``
if ``T < 2 (V - c) / a_h``). Feasibility needs ``f(T) = max int u.e - |Delta - W T| >= 0``. ``f`` is
increasing wherever ``|Delta - W T|`` exceeds a few tens of metres (``f' >= V - |W| - O(|W|^2 V /
(a_h |Delta - W T|))``), so the least feasible ``T``, found by bisection, bounds the cruise time from
below. The cruise term is the larger of the two bounds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from uamlit import dynamics as dyn
from uamlit.params import G_MS2, Limits, Vehicle, Wind


def rest_to_rest_time_s(distance_m: float, v_max_ms: float, a_max_ms2: float) -> float:
    """``t*(d, v, a)``: least time to move ``d`` from rest to rest with ``|v| <= v_max``, ``|a| <= a_max``."""
    if distance_m < 0 or v_max_ms <= 0 or a_max_ms2 <= 0:
        raise ValueError("distance must be >= 0 and the speed and acceleration limits > 0")
    if distance_m >= v_max_ms**2 / a_max_ms2:
        return distance_m / v_max_ms + v_max_ms / a_max_ms2
    return 2.0 * math.sqrt(distance_m / a_max_ms2)


def wind_cruise_time_s(delta_m: tuple[float, float], wind: Wind, v_max_ms: float, a_max_ms2: float,
                       tol_s: float = 1e-6) -> float:
    """Least cruise time for ground displacement ``delta_m`` in a constant wind, hover to hover, with
    ``|air velocity| <= v_max`` and ``|acceleration| <= a_max`` (see the module docstring)."""
    dx, dy = float(delta_m[0]), float(delta_m[1])
    wx, wy = wind.east_ms, wind.north_ms
    if math.hypot(wx, wy) >= v_max_ms:
        raise ValueError("wind speed is not below the maximum airspeed")

    def f(t: float) -> float:
        ax, ay = dx - wx * t, dy - wy * t
        r = math.hypot(ax, ay)
        if r == 0.0:
            return 0.0
        c = -(wx * ax + wy * ay) / r
        t_ramp = 2.0 * (v_max_ms - c) / a_max_ms2
        reach = v_max_ms * t - (v_max_ms - c) ** 2 / a_max_ms2 if t >= t_ramp else c * t + a_max_ms2 * t * t / 4
        return reach - r

    lo, hi = 0.0, 1.0
    while f(hi) < 0.0:
        lo, hi = hi, 2.0 * hi
    while hi - lo > tol_s:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) < 0.0 else (lo, mid)
    return lo


def max_horizontal_accel_ms2(vehicle: Vehicle, limits: Limits) -> float:
    """``a_h``: an upper bound on the magnitude of the horizontal ground acceleration in cruise, m/s^2."""
    th, ph = math.radians(limits.max_pitch_deg), math.radians(limits.max_roll_deg)
    d_max = float(dyn.drag(limits.max_horizontal_speed_ms, 0.0, vehicle))
    along = min(limits.max_accel_ms2, G_MS2 * math.tan(th) + d_max / vehicle.mass_kg)
    normal = G_MS2 * math.tan(ph) / math.cos(th)
    return math.hypot(along, normal)


@dataclass(frozen=True)
class LowerBound:
    """The bound and its three terms, s; the horizontal acceleration and ground-speed limits used."""

    ascent_s: float
    cruise_s: float
    descent_s: float
    accel_h_ms2: float
    ground_speed_ms: float
    #: The two cruise bounds: over the path length at V_l,max + |W|, and over the displacement in the wind.
    cruise_path_s: float = 0.0
    cruise_wind_s: float = 0.0

    @property
    def total_s(self) -> float:
        return self.ascent_s + self.cruise_s + self.descent_s


class _ProblemLike(Protocol):
    origin_elevation_m: float
    destination_elevation_m: float
    cruise_altitude_m: float
    vehicle: Vehicle
    limits: Limits
    wind: Wind


def vertical_phase_bounds_s(origin_elevation_m: float, destination_elevation_m: float, cruise_altitude_m: float,
                            limits: Limits | None = None) -> tuple[float, float]:
    """Least ascent and descent times, s: rest to rest over the height difference with ``V_v,max`` and
    ``a_max`` (see the module docstring)."""
    limits = limits or Limits()
    vv, a = limits.max_vertical_speed_ms, limits.max_accel_ms2
    return (rest_to_rest_time_s(abs(cruise_altitude_m - origin_elevation_m), vv, a),
            rest_to_rest_time_s(abs(cruise_altitude_m - destination_elevation_m), vv, a))


def lower_bound_terms(path_length_m: float, origin_elevation_m: float, destination_elevation_m: float,
                      cruise_altitude_m: float, vehicle: Vehicle | None = None, limits: Limits | None = None,
                      wind: Wind | None = None, displacement_m: tuple[float, float] | None = None) -> LowerBound:
    """The three-term lower bound (see the module docstring) from plain numbers. ``path_length_m`` must
    be a lower bound on the horizontal distance flown, e.g. the shortest obstacle-free path or the
    straight-line distance; ``displacement_m`` (east, north), when given, adds the wind-direction bound."""
    vehicle = vehicle or Vehicle()
    limits = limits or Limits()
    wind = wind or Wind()
    up, down = vertical_phase_bounds_s(origin_elevation_m, destination_elevation_m, cruise_altitude_m, limits)
    a_h = max_horizontal_accel_ms2(vehicle, limits)
    v_g = limits.max_horizontal_speed_ms + wind.speed_ms
    by_path = rest_to_rest_time_s(path_length_m, v_g, a_h)
    by_wind = (wind_cruise_time_s(displacement_m, wind, limits.max_horizontal_speed_ms, a_h)
               if displacement_m is not None else 0.0)
    return LowerBound(up, max(by_path, by_wind), down, a_h, v_g, by_path, by_wind)


def lower_bound(problem: _ProblemLike, path_length_m: float) -> LowerBound:
    """The bound for an :class:`uamlit.ocp.OcpProblem` (elevations, cruise altitude, vehicle, limits,
    wind) and a lower bound ``path_length_m`` on the cruise distance."""
    delta = getattr(problem, "destination_xy", None), getattr(problem, "origin_xy", None)
    disp = None if None in delta else (delta[0][0] - delta[1][0], delta[0][1] - delta[1][1])
    return lower_bound_terms(path_length_m, problem.origin_elevation_m, problem.destination_elevation_m,
                             problem.cruise_altitude_m, problem.vehicle, problem.limits, problem.wind, disp)


def lower_bound_s(problem: _ProblemLike, path_length_m: float) -> float:
    """Flight time (s) that no feasible trajectory of ``problem`` can beat; see :func:`lower_bound`."""
    return lower_bound(problem, path_length_m).total_s
