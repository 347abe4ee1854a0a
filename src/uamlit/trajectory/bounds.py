"""A lower bound on the flight time: no trajectory satisfying the model of Section II can be faster.

The three phases follow each other (vertical ascent, level cruise, vertical descent), so
``t_F >= t_up + t_h + t_down`` and each term is bounded on its own. Every inequality below holds for
every trajectory that satisfies the model's dynamics and constraints in continuous time; everything the
bound leaves out (power, the roll limits, the heading dynamics, the exact geometry of the turns) can only
make the true optimum slower.

**Vertical phases.** ``h' = V_v`` with ``|V_v| <= V_v,max`` (Eq. 9) and ``|dV_v/dt| <= a_max`` (the
acceleration bound, imposed on the vertical acceleration), and ``V_v = 0`` at both ends (the boundary
conditions and the level cruise). A point that moves ``d`` from rest to rest with ``|v| <= v_max`` and
``|v'| <= a`` needs at least (bang-bang: full acceleration, coast, full deceleration)

    t*(d, v_max, a) = d / v_max + v_max / a        if d >= v_max^2 / a,
                    = 2 sqrt(d / a)                  otherwise,

so ``t_up >= t*(|h_c - h_0|, V_v,max, a_max)`` and likewise for the descent. The thrust, pitch, drag
and hover-in-wind conditions only slow the vertical phases further; with ``a_max = g / sqrt 2`` the
ramps take 0.2 s, and the solved phases come within 0.1 % of this bound, so nothing is gained by
modelling them (measured on Table III: ascent and descent within 0.06 s of it).

**Cruise speed envelope.** In level cruise (``T cos(phi) cos(theta) = m g``, ``V_v = 0``) Eq. 8 reads

    dV_l/dt = g tan(theta) - k V_l^2 / m,      k = 1/2 rho S C_D,

and ``|theta| <= theta_max``, ``|dtheta/dt| <= r`` (the pitch-rate limit; the pitch is continuous across
the phase changes). The cruise starts hovering in the wind: ``V_l(0) = |W|``, ``phi = 0`` and, from the
hover balance ``T sin(theta) = D cos(gamma)`` with the level-flight condition, ``tan(theta(0)) = theta_w
:= k |W|^2 / (m g)``; the same holds at the end ``T``. Hence ``theta(t) <= min(theta_max, theta_0 + r t)``
and, going backwards from the end, ``-theta(T - s) <= min(theta_max, -theta_0 + r s)``. By the comparison
theorem for ODEs (the right-hand side is increasing in the pitch bound and Lipschitz in ``V_l``),

    V_l(t) <= v_acc(t),      v_acc' = min(a_max, g tan(min(theta_max, theta_0 + r t)) - k v_acc^2 / m),
    V_l(t) <= v_dec(T - t),  v_dec' = min(a_max, g tan(min(theta_max, -theta_0 + r s)) + k v_dec^2 / m),

both from ``|W|``, and ``V_l <= V_l,max``. So ``V_l(t) <= e_T(t) := min(V_l,max, v_acc(t), v_dec(T - t))``
(drag slows the acceleration and helps the deceleration). The reach ``R(T) = int_0^T e_T dt`` is
non-decreasing in ``T`` with ``R'(T) >= e_T(T) = |W|``. (In numbers: at most 1.73 m/s^2 of speed-up at
hover, 1.09 m/s^2 at 50.4 m/s, instead of the 2.94 m/s^2 of a point-mass bound.) The envelopes are
integrated once with RK4 on a 0.01 s step, and ``R`` is taken as an upper Riemann sum (``e_T`` rises then
falls, so the larger end value of each step bounds the step's integral), so the computed reach is never
below the true one.

**Cruise bound 1, the wind and the displacement.** Let ``u = v_ground - W`` be the air velocity,
``|u| = V_l``. Over the cruise the air displacement is ``int u dt = Delta - W T`` (``Delta`` the ground
displacement, goal minus start, whatever the path), so ``|Delta - W T| <= int |u| dt <= R(T)``. Since
``d/dT |Delta - W T| <= |W| <= R'(T)``, the function ``R(T) - |Delta - W T|`` is non-decreasing and its
first zero, found by bisection, bounds the cruise time from below.

**The turn out of the hover.** ``u.e`` starts and ends at ``c = -W.e`` (negative with a tail wind: the
vehicle hovers facing the wind), not at ``|W|``. In level cruise ``|du/dt|^2 = (dV_l/dt)^2 + (V_l
dpsi/dt)^2 <= A(t)^2 = (g tan(theta_b) + k V_l^2 / m)^2 + (g tan(phi_b) / cos(theta_b))^2`` with the
rate-limited attitude bounds ``theta_b = min(theta_max, theta_0 + r t)`` and ``phi_b = min(phi_max,
r_phi t)`` (the roll is zero in the hover), so ``u.e <= c + Lambda(t)`` and ``<= c + Lambda(T - t)``
with ``Lambda = int A``. Bound 1 is then applied with ``u.e <= min(e_T(t), c + Lambda(t), c + Lambda(T -
t))`` (:func:`wind_cruise_time_s` says how the dependence of ``c`` on ``T`` is handled soundly). It adds
about 0.5 s with a cross wind and 2-4 s with a tail wind on short routes.

**Cruise bound 2, the obstacles.** With the wind, the least time to fly a path at airspeed ``V`` is its
length in the gauge ``F(x) = min{lambda > 0 : x / lambda in W + V B}`` (``B`` the unit disc; along a
straight piece ``F`` gives the travel time of Eq. 18). ``F`` is convex and positively homogeneous, so the
least ``F``-length ``tau_W`` among the obstacles is attained by a polyline bending at obstacle vertices,
the shortest path of a visibility graph weighted by the straight pieces' times
(:mod:`uamlit.decomposition.visibility`; the buffered planforms used there have their vertices on the exact buffer, so
they lie inside the true obstacles and the path can only be shorter). A ground velocity ``x = u + W``
with ``|u| = s`` has ``F(x) <= (s + |W|) / (V + |W|)`` (the worst case is ``u`` along ``W``), hence

    tau_W <= int_0^T F(v_ground) dt <= int_0^T (e_T(t) + |W|) dt / (V + |W|) = (R(T) + |W| T) / (V + |W|),

and the least ``T`` with ``R(T) + |W| T >= tau_W (V + |W|)`` is a second bound. The cruise term is the
larger of the two. (Without a visibility path, ``tau_W >= L / (V + |W|)`` for any lower bound ``L`` on
the path length, e.g. the straight line.)

The bound of the paper-era point-mass model (``|a_ground| <= a_h`` with ``a_h = hypot(2.36, 1.75) m/s^2``)
stays as :func:`max_horizontal_accel_ms2` and :func:`rest_to_rest_time_s` for comparison; it is valid but
2-5 % below the optimum on every Table III row, where the bound above is within 0.5 %.

**Where it is loose.** With a tail wind on a short route the vehicle must turn the air velocity from
``-W`` (hovering nose into the wind) to the route's direction; ``A`` allows the pitch and the roll to
act together in any direction, which a heading that turns at a finite rate cannot, so the bound stays
1.8-2.4 % below the solved flights there (600 m to 5 km, 5 m/s tail wind; measured in chapter 4).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from uamlit.trajectory import dynamics as dyn
from uamlit.params import G_MS2, Limits, Vehicle, Wind

#: Step of the envelope integration and of the reach's Riemann sum, s.
ENVELOPE_STEP_S = 0.01


def rest_to_rest_time_s(distance_m: float, v_max_ms: float, a_max_ms2: float) -> float:
    """``t*(d, v, a)``: least time to move ``d`` from rest to rest with ``|v| <= v_max``, ``|a| <= a_max``."""
    if distance_m < 0 or v_max_ms <= 0 or a_max_ms2 <= 0:
        raise ValueError("distance must be >= 0 and the speed and acceleration limits > 0")
    if distance_m >= v_max_ms**2 / a_max_ms2:
        return distance_m / v_max_ms + v_max_ms / a_max_ms2
    return 2.0 * math.sqrt(distance_m / a_max_ms2)


def max_horizontal_accel_ms2(vehicle: Vehicle, limits: Limits) -> float:
    """``a_h``: the point-mass bound on the horizontal ground acceleration in cruise, m/s^2 (valid but
    loose; the speed envelope below replaces it in the bound)."""
    th, ph = math.radians(limits.max_pitch_deg), math.radians(limits.max_roll_deg)
    d_max = float(dyn.drag(limits.max_horizontal_speed_ms, 0.0, vehicle))
    along = min(limits.max_accel_ms2, G_MS2 * math.tan(th) + d_max / vehicle.mass_kg)
    normal = G_MS2 * math.tan(ph) / math.cos(th)
    return math.hypot(along, normal)


# --------------------------------------------------------------------------------------------------
# The cruise speed envelope
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SpeedEnvelope:
    """Upper envelopes of the cruise's air velocity (see the module docstring), sampled every
    ``step_s``: ``accel_ms[i]`` bounds ``V_l(i dt)`` after the start and ``decel_ms[i]`` bounds
    ``V_l(T - i dt)`` before the end (each until it reaches ``v_max_ms``, its last entry);
    ``turn_start_ms[i]`` and ``turn_end_ms[i]`` bound how much the air velocity can have changed by
    ``i dt`` after the start and before the end (the integral of the acceleration bound ``A``)."""

    step_s: float
    v_max_ms: float
    hover_ms: float
    accel_ms: NDArray[np.float64]
    decel_ms: NDArray[np.float64]
    turn_start_ms: NDArray[np.float64]
    turn_end_ms: NDArray[np.float64]

    @property
    def accel_time_s(self) -> float:
        """Least time from hover to ``V_l,max``, s."""
        return self.step_s * (len(self.accel_ms) - 1)

    @property
    def decel_time_s(self) -> float:
        """Least time from ``V_l,max`` to hover, s."""
        return self.step_s * (len(self.decel_ms) - 1)

    def _ramps(self, c: float | None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The start and end ramps of the bound on ``u.e`` (``V_l`` alone when ``c`` is None), each
        rising until ``v_max_ms``."""
        if c is None:
            return self.accel_ms, self.decel_ms
        out = []
        for v, turn in ((self.accel_ms, self.turn_start_ms), (self.decel_ms, self.turn_end_ms)):
            n = max(len(v), len(turn))
            r = np.minimum(_pad(v, n), c + _pad(turn, n))
            top = np.flatnonzero(r >= self.v_max_ms)
            out.append(np.minimum(r[: top[0] + 1] if top.size else r, self.v_max_ms))
        return out[0], out[1]

    def reach_m(self, duration_s: float, c_ms: float | None = None) -> float:
        """An upper bound on ``int_0^T V_l dt`` over a cruise of duration ``T`` (hover to hover), m; with
        ``c_ms`` (``u.e`` at both ends, at most ``c_ms``), on ``int_0^T u.e dt``."""
        t = float(duration_s)
        if t <= 0.0:
            return 0.0
        up, down = self._ramps(c_ms)
        step = self.step_s
        if t >= step * (len(up) + len(down) - 2):
            # the ramps rise: the right end of each step bounds its integral from above
            return self.v_max_ms * t - float(step * (np.sum(self.v_max_ms - up[1:]) + np.sum(self.v_max_ms - down[1:])))
        n = max(int(math.ceil(t / step)), 1)
        grid = np.linspace(0.0, t, n + 1)
        e = np.minimum(_lookup(up, grid, step), _lookup(down, t - grid, step))
        # e rises then falls: the larger end value of each step bounds the step's integral
        return float((t / n) * np.sum(np.maximum(e[1:], e[:-1])))


def _pad(v: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    """``v`` extended to length ``n`` with its last value."""
    return np.concatenate([v, np.full(n - len(v), v[-1])]) if n > len(v) else v


def _lookup(v: NDArray[np.float64], t: NDArray[np.float64], step: float) -> NDArray[np.float64]:
    """``v`` (rising, sampled every ``step``) at times ``t``, rounded up to the next sample (an upper
    value), and its last value beyond the end."""
    i = np.minimum(np.ceil(np.maximum(t, 0.0) / step - 1e-9).astype(int), len(v) - 1)
    return v[i]


def _envelope(v0: float, theta0: float, vehicle: Vehicle, limits: Limits, drag_sign: float,
              step: float) -> NDArray[np.float64]:
    """RK4 of ``v' = min(a_max, g tan(min(theta_max, theta0 + r t)) + drag_sign k v^2 / m)`` from ``v0``
    until ``v`` reaches ``V_l,max``; the last sample is ``V_l,max``."""
    k_m = dyn.drag_constant(vehicle) / vehicle.mass_kg
    th_max, rate = math.radians(limits.max_pitch_deg), math.radians(limits.max_pitch_rate_degs)
    v_max, a_max = limits.max_horizontal_speed_ms, limits.max_accel_ms2

    def f(t: float, v: float) -> float:
        return min(a_max, G_MS2 * math.tan(min(th_max, theta0 + rate * t)) + drag_sign * k_m * v * v)

    out = [v0]
    t, v = 0.0, v0
    while v < v_max:
        k1 = f(t, v)
        k2 = f(t + step / 2, v + step * k1 / 2)
        k3 = f(t + step / 2, v + step * k2 / 2)
        k4 = f(t + step, v + step * k3)
        v_new = v + step * (k1 + 2 * k2 + 2 * k3 + k4) / 6
        if v_new <= v and t > 10.0 * th_max / rate:
            raise ValueError("the pitch limit cannot overcome the drag below V_l,max")
        t, v = t + step, v_new
        out.append(min(v, v_max))
    return np.asarray(out)


def _turn(speed: NDArray[np.float64], theta0: float, vehicle: Vehicle, limits: Limits, step: float,
          span_ms: float) -> NDArray[np.float64]:
    """``Lambda(i dt)``, an upper bound on ``|u(i dt) - u(0)|``: the upper Riemann sum of ``A(t) =
    sqrt((g tan(theta_b) + k v^2/m)^2 + (g tan(phi_b) / cos(theta_b))^2)`` (``theta_b``, ``phi_b`` the
    rate-limited attitude bounds from ``|theta0|`` and 0, ``v`` the speed envelope), until it spans
    ``span_ms``."""
    k_m = dyn.drag_constant(vehicle) / vehicle.mass_kg
    th_max, ph_max = math.radians(limits.max_pitch_deg), math.radians(limits.max_roll_deg)
    th_rate, ph_rate = math.radians(limits.max_pitch_rate_degs), math.radians(limits.max_roll_rate_degs)
    n = int(math.ceil(max(th_max / th_rate, ph_max / ph_rate) / step)) + 1
    n = max(n, int(math.ceil(span_ms / (G_MS2 * math.tan(th_max) * step))) + 2)
    t = step * np.arange(1, n + 1)          # right ends: A rises, so A(right end) bounds each step
    th = np.minimum(th_max, abs(theta0) + th_rate * t)
    ph = np.minimum(ph_max, ph_rate * t)
    v = _pad(speed, n + 1)[1:n + 1]
    a = np.minimum(np.hypot(G_MS2 * np.tan(th) + k_m * v * v, G_MS2 * np.tan(ph) / np.cos(th)),
                   math.sqrt(2.0) * limits.max_accel_ms2)
    return np.concatenate([[0.0], np.cumsum(a) * step])


@lru_cache(maxsize=64)
def speed_envelope(vehicle: Vehicle | None = None, limits: Limits | None = None, wind: Wind | None = None,
                   step_s: float = ENVELOPE_STEP_S) -> SpeedEnvelope:
    """The cruise speed envelope of the model (see the module docstring), cached per parameter set."""
    vehicle, limits, wind = vehicle or Vehicle(), limits or Limits(), wind or Wind()
    vw = dyn.hover_airspeed(wind)
    if vw >= limits.max_horizontal_speed_ms:
        raise ValueError("wind speed is not below the maximum horizontal airspeed: cannot hover")
    theta_w = math.atan(dyn.drag_constant(vehicle) * vw**2 / vehicle.weight_n)
    # 1e-9 rad and 1e-9 m/s of slack cover the RK4 error (O(step^4) on a smooth right-hand side)
    acc = _envelope(vw, theta_w + 1e-9, vehicle, limits, -1.0, step_s) + 1e-9
    dec = _envelope(vw, -theta_w + 1e-9, vehicle, limits, +1.0, step_s) + 1e-9
    v_max = limits.max_horizontal_speed_ms
    acc, dec = np.minimum(acc, v_max), np.minimum(dec, v_max)
    span = v_max + vw
    return SpeedEnvelope(step_s, v_max, vw, acc, dec, _turn(acc, theta_w, vehicle, limits, step_s, span),
                         _turn(dec, theta_w, vehicle, limits, step_s, span))


def _least_time(short, lo: float = 0.0, hi: float | None = None, tol_s: float = 1e-6) -> float:
    """The least ``T`` in ``[lo, hi]`` at which the non-increasing predicate ``short`` turns false (``hi``
    if it never does; unbounded above when ``hi`` is None)."""
    if hi is None:
        hi = max(2.0 * lo, 1.0)
        while short(hi):
            lo, hi = hi, 2.0 * hi
    elif short(hi):
        return hi
    while hi - lo > tol_s:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if short(mid) else (lo, mid)
    return lo


#: Window of the turn-aware refinement of cruise bound 1, s (see :func:`wind_cruise_time_s`).
TURN_WINDOW_S = 30.0


def wind_cruise_time_s(delta_m: tuple[float, float], wind: Wind, env: SpeedEnvelope,
                       tol_s: float = 1e-6, turn_windows: int = 20, wind_slack_ms: float = 0.0) -> float:
    """Cruise bound 1: the least ``T`` with ``R(T) >= |Delta - W T|`` (see the module docstring),
    raised by the turn out of the hover: ``u.e`` starts and ends at ``c(T) = -W.e(T)``, so it is also
    at most ``c + Lambda(t)`` and ``c + Lambda(T - t)``. ``c(T)`` rises with ``T`` (``Delta - W T`` turns
    monotonically towards ``-W``), so over a window ``[T_0, T_1]`` the value ``c(T_1)`` bounds it, and
    the condition with that ``c`` is monotone in ``T``: the least feasible ``T`` in the window, or its
    end if there is none, is a bound. Windows of ``TURN_WINDOW_S`` are tried up to ``turn_windows``.

    ``wind_slack_ms`` (epsilon): the wind may differ from ``wind`` by up to epsilon along the flight (it
    turns in grid axes, :class:`uamlit.data.geo.WindTurn`); then ``|Delta - W T| <= R(T) + epsilon T``,
    and the hover ends' ``c`` is uncertain by epsilon too, so the turn condition takes ``2 epsilon T``."""
    dx, dy = float(delta_m[0]), float(delta_m[1])
    wx, wy = wind.east_ms, wind.north_ms

    def gap(t: float) -> float:
        return math.hypot(dx - wx * t, dy - wy * t)

    def c_of(t: float) -> float:
        ax, ay = dx - wx * t, dy - wy * t
        r = math.hypot(ax, ay)
        return wind.speed_ms if r == 0.0 else -(wx * ax + wy * ay) / r

    eps = float(wind_slack_ms)
    t0 = _least_time(lambda t: env.reach_m(t) + eps * t < gap(t), tol_s=tol_s)
    for _ in range(turn_windows):
        t1 = t0 + TURN_WINDOW_S
        c = min(c_of(t1), wind.speed_ms)
        t = _least_time(lambda x: env.reach_m(x, c) + 2.0 * eps * x < gap(x), t0, t1, tol_s)
        if t < t1:
            return t
        t0 = t1
    return t0


def path_cruise_time_s(path_time_s: float, wind: Wind, env: SpeedEnvelope, tol_s: float = 1e-6,
                       wind_slack_ms: float = 0.0) -> float:
    """Cruise bound 2: least ``T`` with ``R(T) + |W| T >= tau_W (V + |W|)``, ``tau_W`` (``path_time_s``)
    the least time of the cruise path at ``V_l,max`` in the wind (see the module docstring).

    ``wind_slack_ms`` (epsilon): when the wind differs from ``wind`` by up to epsilon along the flight,
    the gauge of a ground velocity grows by at most ``epsilon / r`` (``r = V - |W|``, the inradius of
    the ground-velocity disc ``B_V + W``: ``K + epsilon B`` lies in ``(1 + epsilon / r) K``), so the
    condition takes ``epsilon T (V + |W|) / r`` more on the left."""
    w = wind.speed_ms
    need = path_time_s * (env.v_max_ms + w)
    extra = float(wind_slack_ms) * (env.v_max_ms + w) / max(env.v_max_ms - w, 1e-9)
    return _least_time(lambda t: env.reach_m(t) < need - (w + extra) * t, tol_s=tol_s)


@dataclass(frozen=True)
class LowerBound:
    """The bound and its three terms, s, with the two cruise bounds it takes the larger of."""

    ascent_s: float
    cruise_s: float
    descent_s: float
    #: Cruise bound over the obstacle-aware path (its least time at V_l,max in the wind, stretched by the
    #: speed envelope) and over the displacement in the wind.
    cruise_path_s: float = 0.0
    cruise_wind_s: float = 0.0
    #: The least time of the cruise path at V_l,max in the wind, without the envelope, s.
    path_time_s: float = 0.0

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
                      wind: Wind | None = None, displacement_m: tuple[float, float] | None = None,
                      path_time_s: float | None = None, wind_slack_ms: float = 0.0) -> LowerBound:
    """The three-term lower bound (see the module docstring) from plain numbers.

    ``path_time_s``, when given, is the least time of the cruise path at ``V_l,max`` in the wind among
    the obstacles (:func:`uamlit.decomposition.visibility.shortest_path` with travel-time weights); otherwise
    ``path_length_m``, a lower bound on the horizontal distance flown, gives ``L / (V + |W|)``.
    ``displacement_m`` (east, north), when given, adds the wind-direction bound. ``wind_slack_ms``: how
    far the wind may differ from ``wind`` along the flight (:func:`wind_slack_ms`)."""
    vehicle = vehicle or Vehicle()
    limits = limits or Limits()
    wind = wind or Wind()
    up, down = vertical_phase_bounds_s(origin_elevation_m, destination_elevation_m, cruise_altitude_m, limits)
    env = speed_envelope(vehicle, limits, wind)
    tau = (path_time_s if path_time_s is not None
           else path_length_m / (limits.max_horizontal_speed_ms + wind.speed_ms))
    by_path = path_cruise_time_s(tau, wind, env, wind_slack_ms=wind_slack_ms)
    by_wind = (wind_cruise_time_s(displacement_m, wind, env, wind_slack_ms=wind_slack_ms)
               if displacement_m is not None else 0.0)
    return LowerBound(up, max(by_path, by_wind), down, by_path, by_wind, tau)


def lower_bound(problem: _ProblemLike, path_length_m: float, path_time_s: float | None = None) -> LowerBound:
    """The bound for an :class:`uamlit.trajectory.ocp.OcpProblem` (elevations, cruise altitude, vehicle, limits,
    wind), a lower bound ``path_length_m`` on the cruise distance and, optionally, the least time
    ``path_time_s`` of the cruise path at ``V_l,max`` in the wind, both in planar metres (turned into
    metres flown by the problem's ``planar_scale``)."""
    delta = getattr(problem, "destination_xy", None), getattr(problem, "origin_xy", None)
    s = float(getattr(problem, "planar_scale", 1.0))   # planar metres per metre flown
    disp = None if None in delta else ((delta[0][0] - delta[1][0]) / s, (delta[0][1] - delta[1][1]) / s)
    return lower_bound_terms(path_length_m / s, problem.origin_elevation_m, problem.destination_elevation_m,
                             problem.cruise_altitude_m, problem.vehicle, problem.limits, problem.wind, disp,
                             None if path_time_s is None else path_time_s / s, wind_slack_ms(problem))


def wind_slack_ms(problem: _ProblemLike, margin_m: float = 5000.0) -> float:
    """How far the cruise wind may differ from ``problem.wind`` along a flight that stays within
    ``margin_m`` (5 km, beyond the corridors' 1 km half-width) of the straight origin-destination
    segment: ``|W| 2 sin(delta_max / 2)`` with ``delta_max`` the largest turn of
    ``problem.wind_turn`` (linear in position: at the ends of that reach) plus the linear model's error
    bound :data:`uamlit.data.geo.TURN_MODEL_ERROR_RAD`; 0 without a turn."""
    from uamlit.data.geo import TURN_MODEL_ERROR_RAD

    turn = getattr(problem, "wind_turn", None)
    if turn is None or turn.is_zero:
        return 0.0
    (x0, y0), (x1, y1) = problem.origin_xy, problem.destination_xy
    grad = math.hypot(turn.de_rad_per_m, turn.dn_rad_per_m)
    far = max(math.hypot(x - turn.e0, y - turn.n0) for x, y in ((x0, y0), (x1, y1))) + margin_m
    return problem.wind.speed_ms * 2.0 * math.sin(min(grad * far + TURN_MODEL_ERROR_RAD, math.pi) / 2.0)


def lower_bound_s(problem: _ProblemLike, path_length_m: float, path_time_s: float | None = None) -> float:
    """Flight time (s) that no feasible trajectory of ``problem`` can beat; see :func:`lower_bound`."""
    return lower_bound(problem, path_length_m, path_time_s).total_s


# --------------------------------------------------------------------------------------------------
# A simple lower bound on the battery energy
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class EnergyBound:
    """A lower bound on E(t_F), MJ, as the sum of three terms that hold pointwise in the model (Eq. 1):

    * **profile**: ``F_p >= 1``, so the profile power is at least ``P_0 = 1/8 rho pi Omega^3 R^5 sigma
      C_dr`` at every instant, over at least the flight-time bound ``T_LB``;
    * **climb**: in a vertical phase ``T V sin(alpha) = k V^3 + d/dt(m V_v^2 / 2) + m g V_v`` (the
      horizontal force balance and Eq. 7), so over the ascent, rest to rest, the climb power
      integrates to at least ``m g (h_c - h_0)``; it is never negative (the ``max(., 0)``);
    * **cruise induced**: level flight needs ``T >= m g``; ``u^2 + (w + v_i)^2 <= (V + v_i)^2`` with
      ``u^2 + w^2 = V^2`` turns Eq. 2 into ``v_i (V + v_i) >= v_h^2(m g)``, so at ``V <= V_l,max``
      ``v_i >= (sqrt(V_max^2 + 4 v_h^2) - V_max) / 2``, over at least the cruise bound.

    Each term is divided by the efficiency eta. It ignores the induced power of the vertical phases and
    the drag, so it is loose (chapter 7 gives its ratio to the flights).
    """

    profile_mj: float
    climb_mj: float
    cruise_induced_mj: float

    @property
    def total_mj(self) -> float:
        return self.profile_mj + self.climb_mj + self.cruise_induced_mj


def energy_lower_bound(problem: _ProblemLike, time_bound: LowerBound) -> EnergyBound:
    """The :class:`EnergyBound` of ``problem`` from its flight-time bound's terms."""
    from uamlit.params import G_MS2
    from uamlit.trajectory import dynamics as dyn

    veh, lim = problem.vehicle, problem.limits
    eta = veh.efficiency
    p0 = float(dyn.profile_power_w(0.0, 0.0, 0.0, veh))   # F_p = 1 without flow through the disc
    climb = veh.mass_kg * G_MS2 * max(problem.cruise_altitude_m - problem.origin_elevation_m, 0.0)
    vh2 = float(dyn.hover_induced_velocity_sq(veh.weight_n, veh))
    v_max = lim.max_horizontal_speed_ms
    vi_min = (math.sqrt(v_max**2 + 4.0 * vh2) - v_max) / 2.0
    induced = veh.induced_power_factor * veh.weight_n * vi_min * time_bound.cruise_s
    return EnergyBound(p0 * time_bound.total_s / eta / 1e6, climb / eta / 1e6, induced / eta / 1e6)
