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


def lower_bound_terms(path_length_m: float, origin_elevation_m: float, destination_elevation_m: float,
                      cruise_altitude_m: float, vehicle: Vehicle | None = None, limits: Limits | None = None,
                      wind: Wind | None = None) -> LowerBound:
    """The three-term lower bound (see the module docstring) from plain numbers. ``path_length_m`` must
    be a lower bound on the horizontal distance flown, e.g. the shortest obstacle-free path or the
    straight-line distance."""
    vehicle = vehicle or Vehicle()
    limits = limits or Limits()
    wind = wind or Wind()
    vv, a = limits.max_vertical_speed_ms, limits.max_accel_ms2
    up = rest_to_rest_time_s(abs(cruise_altitude_m - origin_elevation_m), vv, a)
    down = rest_to_rest_time_s(abs(cruise_altitude_m - destination_elevation_m), vv, a)
    a_h = max_horizontal_accel_ms2(vehicle, limits)
    v_g = limits.max_horizontal_speed_ms + wind.speed_ms
    return LowerBound(up, rest_to_rest_time_s(path_length_m, v_g, a_h), down, a_h, v_g)


def lower_bound(problem: _ProblemLike, path_length_m: float) -> LowerBound:
    """The bound for an :class:`uamlit.ocp.OcpProblem` (elevations, cruise altitude, vehicle, limits,
    wind) and a lower bound ``path_length_m`` on the cruise distance."""
    return lower_bound_terms(path_length_m, problem.origin_elevation_m, problem.destination_elevation_m,
                             problem.cruise_altitude_m, problem.vehicle, problem.limits, problem.wind)


def lower_bound_s(problem: _ProblemLike, path_length_m: float) -> float:
    """Flight time (s) that no feasible trajectory of ``problem`` can beat; see :func:`lower_bound`."""
    return lower_bound(problem, path_length_m).total_s
