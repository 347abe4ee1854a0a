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

**Energy.** :func:`phase_energy_bound` bounds ``E(t_F)`` the same way, phase by phase (its docstring,
:func:`phase_energy_bound_terms`, has the proof): at each speed the power is at least the steady
flight's (a multiplier on the acceleration that integrates to zero, hover to hover and rest to rest),
the vertical phases last at least their time bounds, the cruise covers at least the air displacement
and the gauge path, and it must speed up from and slow down to the hover (the least cost of crossing
every speed level both ways). The simple floor :class:`EnergyBound` stays for comparison.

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
from uamlit.params import G_MS2, RHO_KGM3, Limits, Vehicle, Wind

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
    the drag, so it is loose (chapter 7 gives its ratio to the flights); :func:`phase_energy_bound`, the
    certificate, replaces it in the pipeline and in Algorithm 1.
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


# --------------------------------------------------------------------------------------------------
# The energy certificate: a per-phase lower bound on E(t_F) in the spirit of the time bound
# --------------------------------------------------------------------------------------------------
#: Airspeed step of the cruise power floor's grid, m/s (0 to ``V_l,max``).
ENERGY_CRUISE_STEP_MS = 0.1
#: Vertical-speed step of the vertical power floor's grid, m/s (``-V_v,max`` to ``V_v,max``).
ENERGY_VERTICAL_STEP_MS = 0.025
#: Points of the grid over the pitch (cruise) or the vertical force (vertical phases) on which the
#: tangent inequality of :func:`phase_energy_bound` is checked at every speed of the grid.
ENERGY_CHECK_POINTS = 241
#: Relative width of the last bracket of the least-energy search over the phase duration.
ENERGY_SEARCH_RTOL = 1e-9
#: Hover airspeeds sampled in a wind profile's range (vertical phases), including its ends.
PROFILE_SPEED_SAMPLES = 9


@dataclass(frozen=True, eq=False)
class PowerFloor:
    """A convex, piecewise-linear function ``f`` below a phase's instantaneous power at every admissible
    state, as a function of one speed (``V_l`` in cruise, the signed ``V_v`` in the vertical phases):
    the lower convex hull of the grid values of the pointwise floor (:func:`_cruise_check`,
    :func:`_vertical_check`), lowered by the interpolation margin ``margin_w``, and extended
    beyond its ends by its end slopes (a convex minorant of the ``+inf`` outside the speed range).
    ``nondecreasing`` makes it constant left of its minimum (``min_{y >= x} f(y)``)."""

    speeds_ms: NDArray[np.float64]
    power_w: NDArray[np.float64]
    margin_w: float
    nondecreasing: bool = False

    def __call__(self, v: float) -> float:
        return float(self.values(np.array([float(v)]))[0])

    def _vertices(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        x, y = self.speeds_ms, self.power_w - self.margin_w
        if self.nondecreasing:
            i = int(np.argmin(y))
            x, y = x[i:], y[i:]
        return x, y

    def values(self, v: NDArray[np.float64]) -> NDArray[np.float64]:
        """``f`` at the speeds ``v`` (an array)."""
        x, y = self._vertices()
        v = np.asarray(v, float)
        if len(x) == 1:
            return np.full(v.shape, y[0])
        out = np.interp(v, x, y)
        lo_slope = 0.0 if self.nondecreasing else (y[1] - y[0]) / (x[1] - x[0])
        hi_slope = (y[-1] - y[-2]) / (x[-1] - x[-2])
        out = np.where(v < x[0], y[0] + (v - x[0]) * lo_slope, out)
        return np.where(v > x[-1], y[-1] + (v - x[-1]) * hi_slope, out)

    @property
    def min_w(self) -> float:
        return float(np.min(self.power_w) - self.margin_w)

    def rising(self) -> "PowerFloor":
        """This floor made non-decreasing (``min_{y >= x} f(y)``, still convex)."""
        return PowerFloor(self.speeds_ms, self.power_w, self.margin_w, True)


def _lower_hull(x: NDArray[np.float64], y: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Vertices of the lower convex hull of the points ``(x, y)`` (``x`` increasing)."""
    keep: list[int] = []
    for i in range(len(x)):
        while len(keep) >= 2:
            a, b = keep[-2], keep[-1]
            # b is above (or on) the chord a -> i: drop it
            if (y[b] - y[a]) * (x[i] - x[a]) >= (y[i] - y[a]) * (x[b] - x[a]):
                keep.pop()
            else:
                break
        keep.append(i)
    return x[keep], y[keep]


def _floor_from_samples(x: NDArray[np.float64], y: NDArray[np.float64]) -> PowerFloor:
    """The :class:`PowerFloor` of a pointwise floor sampled on the uniform grid ``x``: its lower hull,
    lowered by ``max |second difference| / 4``. (Between two samples a function with ``|f''| <= M``
    is at least its chord minus ``M h^2 / 8``; ``Delta^2 y ~ M h^2``, and the factor 2 is the slack for
    ``f''`` varying within a step and for the convex kink of the climb term's ``max(., 0)``, whose chord
    error ``jump h / 4`` is also ``Delta^2 y / 4``.)"""
    margin = float(np.max(np.abs(np.diff(y, 2)))) / 4.0 if len(y) > 2 else 0.0
    hx, hy = _lower_hull(x, y)
    return PowerFloor(hx, hy, margin)


def _steady_cruise_power_w(v: NDArray[np.float64], vehicle: Vehicle) -> NDArray[np.float64]:
    """Battery power of steady level flight at airspeed ``v`` (no roll, ``tan(theta) = k v^2 / (m g)``), W."""
    theta = np.arctan(dyn.drag_constant(vehicle) * v * v / vehicle.weight_n)
    thrust = vehicle.weight_n / np.cos(theta)
    vi = dyn.induced_velocity(thrust, theta, v, 0.0, vehicle)
    return np.asarray(dyn.power_w(thrust, vi, theta, v, 0.0, vehicle), float)


@dataclass(frozen=True, eq=False)
class CruiseFloor:
    """The cruise's pointwise floor on the airspeed grid ``speeds_ms``: ``floor`` (the convex
    :class:`PowerFloor` below ``Q``), and per speed and pitch of the grid ``pitch_rad`` the tangent gap
    ``gap_w = P - mu m V_l' - Q >= 0`` and the acceleration ``accel_ms2 = g tan(theta) - k V_l^2 / m``
    (for the ramps of :func:`_cruise_energy_j`)."""

    floor: PowerFloor
    speeds_ms: NDArray[np.float64]
    pitch_rad: NDArray[np.float64]
    gap_w: NDArray[np.float64]
    accel_ms2: NDArray[np.float64]


def _cruise_check(v: float, vehicle: Vehicle, limits: Limits
                  ) -> tuple[float, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The cruise floor ``Q(V)`` at one airspeed: ``P_ss(V)``, lowered by the least negative value of the
    tangent gap ``P(theta) - mu (m g tan(theta) - k V^2) - P_ss`` over a grid of the admissible pitch
    (``mu = dP/d(m g tan(theta))`` at the steady pitch, by a central difference); with the pitch grid,
    the gap above ``Q`` on it and the acceleration ``g tan(theta) - k V^2 / m`` on it."""
    k, mg = dyn.drag_constant(vehicle), vehicle.weight_n
    th_max = math.radians(limits.max_pitch_deg)
    tau_ss = k * v * v / mg

    def p(tau: NDArray[np.float64]) -> NDArray[np.float64]:
        th = np.arctan(tau)
        thrust = mg * np.sqrt(1.0 + tau * tau)
        vi = dyn.induced_velocity(thrust, th, np.full_like(tau, v), 0.0, vehicle)
        return np.asarray(dyn.power_w(thrust, vi, th, v, 0.0, vehicle), float)

    d = 1e-6
    p_ss, p_hi, p_lo = p(np.array([tau_ss, tau_ss + d, tau_ss - d]))
    mu = (p_hi - p_lo) / (2.0 * d * mg)
    theta = np.linspace(-th_max, th_max, ENERGY_CHECK_POINTS)
    tau = np.tan(theta)
    gap = p(tau) - mu * (mg * tau - k * v * v) - p_ss
    q = float(p_ss + min(0.0, float(np.min(gap))))
    return q, theta, gap + p_ss - q, G_MS2 * tau - k * v * v / vehicle.mass_kg


@lru_cache(maxsize=16)
def cruise_floor(vehicle: Vehicle | None = None, limits: Limits | None = None) -> CruiseFloor:
    """The cruise's :class:`CruiseFloor` over ``V_l`` in ``[0, V_l,max]`` (see
    :func:`phase_energy_bound_terms`), cached per parameter set."""
    vehicle, limits = vehicle or Vehicle(), limits or Limits()
    v_max = limits.max_horizontal_speed_ms
    v = np.linspace(0.0, v_max, int(math.ceil(v_max / ENERGY_CRUISE_STEP_MS)) + 1)
    rows = [_cruise_check(float(x), vehicle, limits) for x in v]
    q = np.array([r[0] for r in rows])
    return CruiseFloor(_floor_from_samples(v, q), v, rows[0][1], np.array([r[2] for r in rows]),
                       np.array([r[3] for r in rows]))


def _vertical_power_w(fz: NDArray[np.float64], vv: float, vl: float, vehicle: Vehicle) -> NDArray[np.float64]:
    """Battery power in a vertical phase with vertical force ``F_z = T cos(theta)`` at vertical speed
    ``vv`` hovering at airspeed ``vl`` (``T sin(theta) = k V vl``), W."""
    airspeed = math.sqrt(vl * vl + vv * vv)
    fx = dyn.drag_constant(vehicle) * airspeed * vl
    thrust = np.hypot(fz, fx)
    theta = np.arctan2(fx, fz)
    vi = dyn.induced_velocity(thrust, theta, vl, vv, vehicle)
    return np.asarray(dyn.power_w(thrust, vi, theta, vl, vv, vehicle), float)


def _vertical_check(vv: float, vl: float, vehicle: Vehicle, limits: Limits) -> float:
    """The vertical floor ``Q(V_v)`` at one vertical speed: the steady power ``P_ss`` (``F_z = m g + k V
    V_v``), lowered by the least negative tangent gap ``P(F_z) - mu (F_z - F_ss) - P_ss`` over a grid of
    the admissible ``F_z`` (``|dV_v/dt| <= a_max``; ``mu = dP/dF_z`` at ``F_ss``)."""
    m, k, a = vehicle.mass_kg, dyn.drag_constant(vehicle), limits.max_accel_ms2
    drag_v = k * math.sqrt(vl * vl + vv * vv) * vv
    f_ss = vehicle.weight_n + drag_v
    d = 1.0   # N (P changes by ~15 W/N; its curvature is ~1e-6 W/N^2)
    p_ss, p_hi, p_lo = _vertical_power_w(np.array([f_ss, f_ss + d, f_ss - d]), vv, vl, vehicle)
    mu = (p_hi - p_lo) / (2.0 * d)
    fz = np.linspace(m * (G_MS2 - a) + drag_v, m * (G_MS2 + a) + drag_v, ENERGY_CHECK_POINTS)
    gap = _vertical_power_w(fz, vv, vl, vehicle) - mu * (fz - f_ss) - p_ss
    return float(p_ss + min(0.0, float(np.min(gap))))


@lru_cache(maxsize=64)
def vertical_power_floor(hover_speeds_ms: tuple[float, ...], vehicle: Vehicle | None = None,
                         limits: Limits | None = None) -> PowerFloor:
    """The vertical phases' :class:`PowerFloor` over the signed ``V_v`` in ``[-V_v,max, V_v,max]``, the
    least over the hover airspeeds ``hover_speeds_ms`` (one value: the constant wind's ``|W|``)."""
    vehicle, limits = vehicle or Vehicle(), limits or Limits()
    vmax = limits.max_vertical_speed_ms
    a = limits.max_accel_ms2
    c = 1.0 / (2.0 * vehicle.n_rotors * RHO_KGM3 * math.pi * vehicle.rotor_radius_m**2)
    for vl in hover_speeds_ms:   # the induced velocity's root is unique (see the module docstring)
        airspeed2 = vl * vl + vmax * vmax
        if not (vl * vl > vmax * vmax / 8.0 or (c * vehicle.mass_kg * (G_MS2 - a)) ** 2 > vmax**2 * airspeed2):
            raise ValueError("the induced velocity's root may not be unique in the vertical phases")
    n = int(math.ceil(2.0 * vmax / ENERGY_VERTICAL_STEP_MS)) + 1
    vv = np.linspace(-vmax, vmax, n + (n + 1) % 2)   # odd: V_v = 0 on the grid
    q = np.min([[_vertical_check(float(x), float(vl), vehicle, limits) for x in vv] for vl in hover_speeds_ms],
               axis=0)
    return _floor_from_samples(vv, q)


def _convex_min(fun, lo: float, hi: float) -> tuple[float, float]:
    """A lower bound on the least value of the convex ``fun`` on ``[lo, hi]`` and the point of the least
    value found: golden-section search down to a bracket of relative width :data:`ENERGY_SEARCH_RTOL`,
    the value certified from below by convexity (on each interval between the evaluated points the
    function lies above both neighbouring secants extended into it)."""
    pts: dict[float, float] = {lo: fun(lo), hi: fun(hi)}
    r = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = lo, hi
    c, d = b - r * (b - a), a + r * (b - a)
    fc, fd = fun(c), fun(d)
    pts[c], pts[d] = fc, fd
    while b - a > ENERGY_SEARCH_RTOL * max(abs(b), 1.0):
        if fc <= fd:
            b, d, fd = d, c, fc
            c = b - r * (b - a)
            fc = fun(c)
            pts[c] = fc
        else:
            a, c, fc = c, d, fd
            d = a + r * (b - a)
            fd = fun(d)
            pts[d] = fd
    ts = sorted(pts)
    vs = [pts[t] for t in ts]
    low = min(vs)
    for i in range(len(ts) - 1):
        lines = []
        if i >= 1:   # the left secant, extended to the right of ts[i]
            lines.append((ts[i], vs[i], (vs[i] - vs[i - 1]) / (ts[i] - ts[i - 1])))
        if i + 2 < len(ts):   # the right secant, extended to the left of ts[i + 1]
            lines.append((ts[i + 1], vs[i + 1], (vs[i + 2] - vs[i + 1]) / (ts[i + 2] - ts[i + 1])))
        if not lines:   # two points only: a convex function lies above neither's chord... take the lower
            low = min(low, min(vs[i], vs[i + 1]) - abs(vs[i + 1] - vs[i]))
            continue
        xs = [ts[i], ts[i + 1]]
        if len(lines) == 2:
            (x1, y1, s1), (x2, y2, s2) = lines
            if s2 != s1:
                xs.append(min(max((y2 - y1 + s1 * x1 - s2 * x2) / (s1 - s2), ts[i]), ts[i + 1]))
        low = min(low, min(max(y + s * (x - x0) for x0, y, s in lines) for x in xs))
    return low, ts[int(np.argmin(vs))]


def _least_energy_j(power: PowerFloor, need_m, t_lo_s: float) -> tuple[float, float]:
    """A lower bound on ``min_{T >= t_lo} Psi(T)``, ``Psi(T) = T f(need(T) / T)`` (J), and the ``T`` (s)
    that attains it. ``Psi`` is convex: ``(S, T) -> T f(S / T)`` is the perspective of the convex ``f``,
    non-decreasing in ``S`` when ``f`` is, and ``need`` is convex (or constant). Beyond ``t_hi = Psi(t_lo)
    / min f`` it exceeds ``Psi(t_lo)`` (``Psi(T) >= T min f``), so :func:`_convex_min` on ``[t_lo,
    t_hi]``."""
    fmin = power.min_w
    if fmin <= 0:
        raise ValueError("the power floor is not positive")

    def psi(t: float) -> float:
        return t * power(need_m(t) / t)

    t_lo = max(float(t_lo_s), 1e-6)
    return _convex_min(psi, t_lo, max(psi(t_lo) / fmin, t_lo * (1.0 + 1e-6)))


def _least_affine(phi, t_lo_s: float, t_cap_s: float = 1e7) -> tuple[float, float]:
    """:func:`_convex_min` of the convex ``phi`` on ``[t_lo, inf)``: the bracket's end doubles until
    ``phi`` rises over it; ``(-inf, inf)`` if it still falls at ``t_cap_s``."""
    lo = max(float(t_lo_s), 1e-6)
    hi = 2.0 * lo
    while phi(2.0 * hi) < phi(hi):
        hi *= 2.0
        if hi > t_cap_s:
            return -math.inf, math.inf
    return _convex_min(phi, lo, 2.0 * hi)


@dataclass(frozen=True)
class PhaseEnergyBound:
    """The energy certificate (:func:`phase_energy_bound`): a lower bound on ``E(t_F)`` per phase, MJ,
    and the cruise duration at which the cruise term is attained (its mean airspeed is the bound's
    best cruise speed), s."""

    ascent_mj: float
    cruise_mj: float
    descent_mj: float
    cruise_time_s: float = 0.0

    @property
    def total_mj(self) -> float:
        return self.ascent_mj + self.cruise_mj + self.descent_mj


def _hover_speeds(problem: _ProblemLike, lo_m: float, hi_m: float) -> tuple[float, ...]:
    """The hover airspeeds of a vertical phase between ``lo_m`` and ``hi_m``: ``|W|``, or the range of a
    wind profile's speed over those heights (sampled on 200 heights, then :data:`PROFILE_SPEED_SAMPLES`
    values across it)."""
    profile = getattr(problem, "wind_profile", None)
    if profile is None:
        return (float(dyn.hover_airspeed(problem.wind)),)
    s = np.asarray(profile.speed(np.linspace(lo_m, hi_m, 200)), float)
    return tuple(float(x) for x in np.linspace(float(np.min(s)), float(np.max(s)), PROFILE_SPEED_SAMPLES))


def phase_energy_bound(problem: _ProblemLike, time_bound: LowerBound) -> PhaseEnergyBound:
    """The energy that no feasible trajectory of ``problem`` can beat (see :func:`phase_energy_bound_terms`
    for the proof), from the problem and its flight-time bound's terms (:func:`lower_bound`: the phase
    durations' bounds and the cruise path's least time ``path_time_s`` at ``V_l,max`` in the wind)."""
    s = float(getattr(problem, "planar_scale", 1.0))
    o, g = getattr(problem, "origin_xy", None), getattr(problem, "destination_xy", None)
    disp = None if o is None or g is None else ((g[0] - o[0]) / s, (g[1] - o[1]) / s)
    h0, h1, hc = problem.origin_elevation_m, problem.destination_elevation_m, problem.cruise_altitude_m
    return phase_energy_bound_terms(time_bound, h0, h1, hc, problem.vehicle, problem.limits, problem.wind,
                                    disp, wind_slack_ms(problem), _hover_speeds(problem, min(h0, hc), max(h0, hc)),
                                    _hover_speeds(problem, min(h1, hc), max(h1, hc)))


def phase_energy_bound_terms(time_bound: LowerBound, origin_elevation_m: float, destination_elevation_m: float,
                             cruise_altitude_m: float, vehicle: Vehicle | None = None,
                             limits: Limits | None = None, wind: Wind | None = None,
                             displacement_m: tuple[float, float] | None = None, wind_slack_ms: float = 0.0,
                             ascent_hover_ms: tuple[float, ...] | None = None,
                             descent_hover_ms: tuple[float, ...] | None = None) -> PhaseEnergyBound:
    """The energy certificate from plain numbers: ``E(t_F) >= E_up + E_cruise + E_down``, each phase's
    energy bounded on its own (the phases follow each other and ``P >= 0``).

    Notation: ``P = (kappa T v_i + P_0 F_p + c) / eta`` with ``c >= max(T V sin(alpha), 0)`` (the
    epigraph; ``c = max(.)`` in Eq. 1), ``k = 1/2 rho S C_D``, ``m``, ``g``.

    **The multiplier lemma.** Along a phase the speed ``s(t)`` (``V_v`` in a vertical phase, ``V_l`` in
    cruise) is absolutely continuous and has the same value at both ends (``V_v = 0`` rest to rest;
    ``V_l = |W|``, hover to hover). For any bounded measurable ``mu`` with primitive ``M``,
    ``int mu(s) s' dt = M(s(end)) - M(s(0)) = 0``. So ``E >= int [P - mu(s) m s'] dt`` and, writing
    ``m s'`` through the dynamics, the integrand is a function of the speed and of the control; its
    least value over the admissible controls at each speed, ``Q(s)``, gives ``E >= int Q(s(t)) dt``.
    With ``mu(s) = dP/d(m s')`` at the steady state (``s' = 0``) and ``P`` convex in ``m s'``, the
    least value is the steady power, ``Q(s) = P_ss(s)`` (the tangent inequality: accelerating and
    decelerating back costs at least the steady flight; deceleration by pitching back recovers nothing,
    since the climb term is clipped at 0).

    **Vertical phases.** ``V_l = |W|`` (hover), so ``T sin(theta) = F_x := k V |W|`` and, with ``F_z :=
    T cos(theta) = m (g + V_v') + k V V_v`` (Eq. 7), ``T = hypot(F_z, F_x)``, ``theta = atan2(F_x, F_z)``
    and ``T V sin(alpha) = |W| F_x + V_v F_z`` (linear in ``F_z``): ``P`` is a function of ``(F_z, V_v)``
    with ``F_z`` in ``[m (g - a_max), m (g + a_max)] + k V V_v`` (``|V_v'| <= a_max``). ``mu`` is
    ``dP/dF_z`` at ``F_ss = m g + k V V_v``, and the tangent inequality ``P(F_z) >= P_ss + mu (F_z -
    F_ss)`` is checked on a grid of that range at every grid speed (any shortfall is subtracted: ``Q =
    P_ss + min(0, least gap)``; it is 0 to 1e-10 W, ``P`` being convex in ``F_z``). With ``int V_v dt =
    h_end - h_start =: Delta h`` and ``f`` a convex function below ``Q`` on ``[-V_v,max, V_v,max]``,
    Jensen gives ``E >= T f(Delta h / T)``, and the duration ``T`` is at least the time bound's term:
    ``E_up >= min_{T >= t_up} T f(Delta h / T)`` (the least power per metre climbed is at full vertical
    speed, so this is about ``t_up P_ss(V_v,max)``); likewise the descent with ``Delta h < 0`` (the
    model has no regeneration: descending costs more than hovering, ``v_i`` grows). With a wind profile
    ``V_l = |W(h)|`` varies, and ``Q`` is the least over the profile's speeds along the phase.

    **Cruise.** Level flight: ``T cos(phi) cos(theta) = m g``, so ``m V_l' = m g tan(theta) - k V_l^2``
    (Eq. 8), ``u = V_l cos(theta)``, ``w = V_l sin(theta)`` and ``T V sin(alpha) = m g V_l tan(theta) /
    cos(phi)``. The roll only adds: ``T = m g / (cos(theta) cos(phi)) >= m g / cos(theta)``, ``T v_i``
    grows with ``T`` at fixed ``(u, w)`` (below), the climb term's ``max(., 0)`` is at least ``max(m g
    V_l tan(theta), 0)``, and neither the profile term nor ``m V_l'`` depends on ``phi``. So ``phi = 0``
    and ``Q(V_l) = min_theta [P(theta, V_l) - mu (m g tan(theta) - k V_l^2)]`` over ``|theta| <=
    theta_max`` with ``mu = dP/d(m g tan(theta))`` at the steady pitch ``tan(theta) = k V_l^2 / (m g)``,
    checked on a pitch grid as above (the steady pitch is the least: measured 0 W of shortfall from 0
    to 50.4 m/s). Then ``E_cruise >= int f(V_l) dt`` with ``f`` a convex, non-decreasing function below
    ``Q`` on ``[0, V_l,max]`` (the mean airspeed only needs to be *at least* something). The ground
    track bounds that mean from below, as in the time bound: the air displacement is ``Delta - W T``, so
    ``int V_l dt >= |Delta - W T| - epsilon T`` (``epsilon`` the wind slack of a turning wind), and for
    the obstacle-aware path ``tau_W (V + |W|) <= int (V_l + |W|) dt`` (module docstring, cruise bound 2)
    gives ``int V_l dt >= tau_W (V + |W|) - (|W| + extra) T``. With ``S(T)`` the larger (convex in
    ``T``), ``E_cruise >= min_{T >= t_h} T f(S(T) / T)``.

    **The induced velocity is increasing in the thrust.** ``v_i`` is a positive root of ``f(v) = v^2 (u^2
    + (w + v)^2) - v_h^4``, ``v_h^4 = (c T)^2``; ``f'(v) = 2 v (u^2 + (w + v)(w + 2 v))`` and ``(w + v)(w
    + 2v) >= -w^2 / 8``, so ``f`` increases on ``v > 0`` when ``u^2 > w^2 / 8`` (cruise: ``tan^2(theta) <
    8``; vertical phases with ``|W|^2 > V_v,max^2 / 8``). Otherwise (a calm vertical phase): for ``v <=
    |w|``, ``f(v) <= w^2 V^2 - v_h^4 < 0`` when ``v_h^4 > V_v,max^2 V^2`` (thrust at least ``m (g -
    a_max)``), and ``f`` increases where ``w + v > 0``. Either way the root is unique (the NLP's ``v_i``
    is the computed one) and grows with ``T``. (:func:`vertical_power_floor` checks the condition.)

    **Numerics.** ``f`` is the lower convex hull of ``Q`` on a grid (:data:`ENERGY_CRUISE_STEP_MS`,
    :data:`ENERGY_VERTICAL_STEP_MS`), lowered by the interpolation margin ``max |Delta^2 Q| / 4``
    (:func:`_floor_from_samples`); the minimum over ``T`` is a golden-section search certified from
    below by convexity (:func:`_least_energy_j`).

    **What it leaves out** (so it can only be below): the speed envelope's ramps in cruise (the bound
    may cruise at its best speed from the first instant), the turns, the rate limits, the heading.
    ``ascent_hover_ms`` / ``descent_hover_ms``: the hover airspeeds of the vertical phases (default the
    constant wind's ``|W|``)."""
    vehicle, limits, wind = vehicle or Vehicle(), limits or Limits(), wind or Wind()
    hover = (float(dyn.hover_airspeed(wind)),)
    e_up = _vertical_energy_j(cruise_altitude_m - origin_elevation_m, time_bound.ascent_s,
                              vertical_power_floor(ascent_hover_ms or hover, vehicle, limits))
    e_down = _vertical_energy_j(destination_elevation_m - cruise_altitude_m, time_bound.descent_s,
                                vertical_power_floor(descent_hover_ms or hover, vehicle, limits))
    w, eps, v_max = wind.speed_ms, float(wind_slack_ms), limits.max_horizontal_speed_ms
    need_path = time_bound.path_time_s * (v_max + w)
    extra = eps * (v_max + w) / max(v_max - w, 1e-9)

    def need(t: float) -> float:
        s = need_path - (w + extra) * t
        if displacement_m is not None:
            s = max(s, math.hypot(displacement_m[0] - wind.east_ms * t, displacement_m[1] - wind.north_ms * t)
                    - eps * t)
        return s

    e_cruise, t_cruise = _cruise_energy_j(cruise_floor(vehicle, limits), need, time_bound.cruise_s, hover[0])
    return PhaseEnergyBound(e_up / 1e6, e_cruise / 1e6, e_down / 1e6, t_cruise)


#: Tangent lines of the cruise floor tried by the ramp-aware cruise bound: at the hull vertices on the
#: multiples of this many m/s (a fixed set, so the bound grows with the path) within
#: :data:`RAMP_LINE_SPAN_MS` of the instantaneous bound's mean airspeed.
RAMP_LINE_STEP_MS = 0.5
RAMP_LINE_SPAN_MS = 6.0
#: Derating of the ramp cost ``K`` (its integrand is minimised over a pitch grid and integrated by the
#: smaller end value of each speed step; measured, both err by less than 0.5 %).
RAMP_DERATING = 0.98


def _ramp_costs(cf: CruiseFloor, xk: float, yk: float, lam: float, hover_ms: float
                ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``K(V)`` on the speed grid from ``|W|``: the least cost ``int (P - l(V_l)) dt`` of climbing from
    ``|W|`` to ``V`` and back (see :func:`_cruise_energy_j`), J; with the grid's speeds."""
    v = cf.speeds_ms
    r = np.maximum(cf.floor.values(np.minimum(v, xk)) - (yk + lam * (np.minimum(v, xk) - xk)), 0.0)
    r = np.where(v >= xk, 0.0, r)
    excess = cf.gap_w + r[:, None]              # P - l - mu m V_l' >= 0 on the pitch grid
    a = cf.accel_ms2
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.min(np.where(a > 0, excess / np.where(a > 0, a, 1.0), np.inf), axis=1)
        down = np.min(np.where(a < 0, excess / np.where(a < 0, -a, 1.0), np.inf), axis=1)
    c = np.where(v >= xk, 0.0, up + down)      # J per (m/s) of speed
    # lower Riemann sum over the cells above |W|: the smaller end value of each cell
    cell = np.minimum(c[:-1], c[1:]) * np.diff(v)
    above = np.clip((v[1:] - hover_ms) / np.diff(v), 0.0, 1.0)   # the part of each cell above |W|
    cum = np.concatenate([[0.0], np.cumsum(cell * above)])
    return RAMP_DERATING * cum, v


def _cruise_energy_j(cf: CruiseFloor, need_m, t_lo_s: float, hover_ms: float) -> tuple[float, float]:
    """The cruise term of :func:`phase_energy_bound_terms`, J, and the duration attaining it, s: the
    larger of the instantaneous bound ``min_T T f(S(T) / T)`` (``f`` made non-decreasing) and the
    ramp-aware bound over tangent lines ``l(v) = a + lambda v <= f`` (``lambda >= 0``, touching ``f``
    from ``v_t``):

        E_cruise = int l(V_l) dt + int (P - l(V_l)) dt >= a T + lambda max(S(T), 0) + K(V_peak),

    ``V_peak`` the cruise's highest airspeed. The second integral equals ``int L dt`` with ``L = P -
    l(V_l) - mu(V_l) m V_l'`` (the multiplier lemma), and ``L = gap + (Q - l) >= 0`` pointwise. The cruise
    goes from ``|W|`` to ``V_peak`` and back, so every speed level ``v`` in ``(|W|, V_peak)`` is crossed
    upwards and downwards; on an upward crossing ``dt = dV / V_l'``, so with ``L >= 0`` elsewhere
    ``int L dt >= int_{|W|}^{V_peak} [c_up(v) + c_down(v)] dv =: K(V_peak)``, ``c_up(v) = min_theta L /
    V_l'`` over the pitches that accelerate, ``c_down`` over those that decelerate (``L / |V_l'|``). (The
    ``mu`` terms cancel between the two: this is the least cost of a speed-up and a slow-down, the
    slow-down by drag being slow where ``k V^2 / m`` is small and fast only by pitching back, which
    the clipped climb term does not refund.) ``K`` is non-decreasing, and above ``v_t`` its integrand
    vanishes (``r = f - l = 0`` there; taken so). A cruise whose peak lies in the speed cell ``[V_j,
    V_j+1]`` has ``S(T) <= V_j+1 T``, so its energy is at least ``min {phi(T) : T >= t_lo, S(T) <= V_j+1
    T} + K(V_j)`` with the convex ``phi(T) = a T + lambda max(S(T), 0)``; the bound is the least of these
    over the cells (and ``min phi + K(v_t)`` above ``v_t``)."""
    floor = cf.floor
    base, t_base = _least_energy_j(floor.rising(), need_m, t_lo_s)
    best, t_best = base, t_base
    x, y = floor._vertices()
    slopes = np.diff(y) / np.diff(x)
    v0 = max(need_m(t_base), 0.0) / t_base
    for k in range(len(slopes)):
        q = x[k] / RAMP_LINE_STEP_MS
        if slopes[k] < 0 or abs(x[k] - v0) > RAMP_LINE_SPAN_MS or abs(q - round(q)) > 1e-6:
            continue
        xk, yk, lam = float(x[k]), float(y[k]), float(slopes[k])
        a = yk - lam * xk

        def phi(t: float, a: float = a, lam: float = lam) -> float:
            return a * t + lam * max(need_m(t), 0.0)

        phi_min, t_phi = _least_affine(phi, t_lo_s)   # phi is convex: its least value on [t_lo, inf)
        if not math.isfinite(phi_min):
            continue
        cost, v = _ramp_costs(cf, xk, yk, lam, hover_ms)
        val, t_at = phi_min + (float(np.interp(xk, v, cost)) if xk >= hover_ms else 0.0), t_phi
        for j in range(len(v) - 1):
            if v[j + 1] <= hover_ms or v[j] >= xk:
                continue
            lo_t = _least_feasible_time(need_m, float(v[j + 1]), t_lo_s)
            if lo_t is None:
                continue
            cand = (phi(max(lo_t, t_phi)) if t_phi < lo_t else phi_min) + float(cost[j])
            if cand < val:
                val, t_at = cand, max(lo_t, t_phi)
        if val > best:
            best, t_best = val, t_at
    return best, t_best


def _least_feasible_time(need_m, v_peak: float, t_lo_s: float, t_cap_s: float = 1e7) -> float | None:
    """A lower bound on the least ``T >= t_lo`` with ``S(T) <= v_peak T`` (a cruise never faster than
    ``v_peak``), None if there is none below ``t_cap_s``. ``S(T) - v T`` is convex: the set is an
    interval; its left end by bisection (rounded down)."""
    def g(t: float) -> float:
        return need_m(t) - v_peak * t

    if g(t_lo_s) <= 0.0:
        return float(t_lo_s)
    lo, hi = float(t_lo_s), 2.0 * max(float(t_lo_s), 1.0)
    while g(hi) > 0.0:   # convex and positive at lo: it falls below 0 further on, or never
        if hi > t_cap_s or g(hi) >= g(lo):   # convex: it never falls again
            return None
        lo, hi = hi, 2.0 * hi
    while hi - lo > 1e-9 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if g(mid) > 0.0 else (lo, mid)
    return lo


def _vertical_energy_j(delta_h_m: float, t_lo_s: float, power: PowerFloor) -> float:
    """``min_{T >= t_lo} T f(Delta h / T)``, J (the vertical phase of :func:`phase_energy_bound_terms`)."""
    if t_lo_s <= 0.0:
        return 0.0
    return _least_energy_j(power, lambda _t: delta_h_m, t_lo_s)[0]
