"""Independent verification of a solved trajectory: "verified" means safe as flown.

Four checks, none of which trusts the NLP:

1. **Clearance of the flown path** against the *exact* buffered planforms: ``shapely.distance(path,
   raw footprint) - L_l`` (``L_l`` = 25 m) must be >= 0 -- no tolerance. Two paths are tested: (a) the
   continuous *planned* curve (the cubic Hermite interpolant of position on each Hermite-Simpson interval,
   with the node ground velocities from airspeed, grid heading and grid wind; straight pieces for Euler
   and trapezoid), (b) the *re-simulated* planar flight and (c) the re-simulated latitude/longitude
   flight of check 4, projected to EPSG:32118 (solve_ivp's dense outputs; the flight the exported files
   describe). Each curve is
   sampled densely and the bound ``max|x''| dt^2 / 8`` on its deviation from the sampled polyline is
   subtracted, so the reported clearances are lower bounds (within ``curve_tol_m``, 1 cm) of the exact
   ones. Every building whose buffered footprint lies within reach of the trajectory is tested (an
   STRtree query over the whole data set at the cruise altitude, :class:`uamlit.data.obstacles.FootprintSet`),
   not only those touching the corridor.
2. **Bounds.** Every bound of Eq. 9 / Table II and the path constraints of Section II-C on the output
   columns, with the model quantities (accelerations, induced velocity, power, energy) recomputed from
   the states and controls by :mod:`uamlit.trajectory.dynamics`; each reported as its largest violation and as the
   ``ratio`` violation / tolerance (the quantity to report across units). Every one of them is also
   checked *between* the points, with the same tolerances (``*_between_points``,
   :func:`check_between_points`): on the re-simulated states at ``samples_per_interval`` instants of
   every interval and the control interpolant the re-simulation flies there; and the re-simulated
   states must be continuous at the phase changes (:func:`check_phase_changes`), and the energy of the
   flight as flown (the power on the re-simulation, Simpson's rule on every interval's samples) may
   exceed the trajectory's by ``energy_rel_tol`` of it (:func:`check_energy_as_flown`). Values the trajectory
   assembler writes as constants (hover ground speed, cruise altitude, cruise vertical speed) are not
   "checked".
3. **Integration drift.** The solved controls (held between points for ``scheme="euler"``, linear for
   ``"trapezoid"``, quadratic for ``"hermite-simpson"``, as the transcription assumed) are integrated
   with ``scipy.integrate.solve_ivp`` (adaptive DOP853, ``rtol`` 1e-8) from the initial state of each
   phase with the OCP's own planar equations in EPSG:32118 grid axes and the *grid* wind
   (:func:`uamlit.data.geo.grid_wind` at the cruise midpoint). ``integration_drift_m``, the largest horizontal
   distance from the solved points, must stay under ``max_integration_drift_m`` (5 m: a stated few
   metres, not a fraction of the path). The vertical phases are re-simulated with Eq. 7
   (``max_alt_drift_m``).
4. **Frame error.** The same controls flown on the paper's latitude/longitude equations (Eq. 8) with the
   ellipsoid's radii of curvature (GRS80 ``M + h``, ``N + h``), the *true* wind, and the true heading
   ``psi + gamma(lat, lon)`` at every instant (the heading state stays the grid heading, rate
   ``T sin(phi) / (m V_l)``), projected to EPSG:32118: ``frame_error_m``, its largest distance from the
   planar re-simulation, measures what the OCP's planar grid model neglects (scale factor, the constant
   wind rotation) and must stay under ``max_frame_error_m`` (1 m).

A trajectory that fails any check has ``passed = False`` and its reasons in ``failures``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from typing import Any, Sequence

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy.integrate import simpson, solve_ivp

from uamlit.trajectory import dynamics as dyn
from uamlit.data.geo import grid_wind, lcc_cone, to_planar
from uamlit.data.obstacles import FootprintSet
from uamlit.io import json_safe
from uamlit.trajectory.ocp import Trajectory, cumulative_integral
from uamlit.params import Limits, Vehicle, Wind


@dataclass(frozen=True)
class VerifyOptions:
    """Tolerances of :func:`verify`."""

    #: Allowed bound violation as a fraction of the bound (e.g. 1e-3 of 10 degrees).
    bound_rel_tol: float = 1e-3
    #: Allowed residual of the force-balance path constraints, N (about 1e-4 of the weight).
    force_tol_n: float = 5.0
    #: Largest allowed horizontal distance of the planar re-simulation from the solved points, m.
    max_integration_drift_m: float = 5.0
    #: Largest allowed horizontal distance between the lat/lon (ellipsoid, true frame) and the planar
    #: (grid) re-simulations, m.
    max_frame_error_m: float = 1.0
    #: Largest allowed altitude drift of the re-simulation, m.
    max_alt_drift_m: float = 5.0
    #: Largest excess of the energy as flown over the trajectory's, as a fraction of it. Flights that
    #: weigh energy are transcribed so that their energy is exact to 0.01 % (measured; see
    #: ``GuardOptions.energy_error_tol_j``); the minimum-time ones, whose energy is only a tie-break,
    #: under-count it by up to 0.13 % (Table III, measured: a pitch-down within one long interval at the
    #: end of the cruise, where the climb power's ``max(., 0)`` has its kink) -- a tenth of the energy
    #: certificate's 5 %, and 3 times below what the unguarded least-energy cruise under-counted (1.4 %).
    energy_rel_tol: float = 5e-3
    #: Airspeed floor in the heading equation psi' = T sin(phi) / (m V_l) of the re-simulation, m/s
    #: (only reached without wind, where the cruise starts at V_l = 0).
    min_airspeed_ms: float = 0.5
    #: Re-simulated states sampled at this many instants per interval (ends included) for the bounds
    #: between the points (the transcription imposes them only at its collocation points).
    samples_per_interval: int = 9
    #: Largest deviation of a curve from its sampled polyline (the bound subtracted from the clearance), m.
    curve_tol_m: float = 0.01
    #: Cap on the samples of one interval of a curve (the bound is then larger, still subtracted).
    max_samples_per_interval: int = 2000
    #: Footprints whose buffer lies within this distance of the path are measured exactly, m; the
    #: clearance of a path farther from every building is the nearest footprint's.
    reach_margin_m: float = 100.0
    #: solve_ivp relative and absolute tolerances.
    rtol: float = 1e-8
    atol: float = 1e-9


@dataclass(frozen=True)
class BoundCheck:
    """One bound: the largest violation found (0 if none) against its tolerance."""

    name: str
    max_violation: float
    tolerance: float
    unit: str

    @property
    def ratio(self) -> float:
        """``max_violation / tolerance`` (<= 1 when the bound holds)."""
        if self.tolerance > 0:
            return float(self.max_violation / self.tolerance)
        return math.inf if self.max_violation > 0 else 0.0

    @property
    def ok(self) -> bool:
        return bool(self.max_violation <= self.tolerance)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe fields plus ``ratio`` and ``ok`` (non-finite floats become ``None``)."""
        return json_safe({**asdict(self), "ratio": self.ratio, "ok": self.ok})


@dataclass(frozen=True)
class Verification:
    """The outcome of :func:`verify`. Floats may be non-finite (the clearances are ``inf`` without any
    building): use :meth:`to_dict` for JSON."""

    passed: bool
    failures: tuple[str, ...]
    #: ``min(planned_clearance_m, flown_clearance_m, latlon_clearance_m)``: exact clearance (distance to
    #: the raw footprint minus the lateral buffer) of the worst path, m; < 0 means inside a buffer.
    min_clearance_m: float
    #: Exact clearance of the continuous planned curve (Hermite cubic / straight pieces), m.
    planned_clearance_m: float
    #: Exact clearance of the re-simulated planar flight, m.
    flown_clearance_m: float
    #: Exact clearance of the re-simulated latitude/longitude flight (ellipsoid, true wind and heading;
    #: the flight the exported files describe), projected to EPSG:32118, m.
    latlon_clearance_m: float
    #: Id of the footprint nearest to either path ("" without buildings).
    nearest_footprint_id: str
    #: Whether either path enters a buffered footprint, and how many distinct buildings.
    enters_obstacle: bool
    n_obstacles_entered: int
    #: Buildings within reach of the trajectory that were measured exactly.
    n_footprints_checked: int
    bounds: tuple[BoundCheck, ...]
    #: Largest ``max_violation / tolerance`` over the bounds (<= 1 when all hold), and its bound.
    max_bound_violation_ratio: float
    worst_bound: str
    #: The same over the bounds checked between the points (``*_between_points``) only.
    max_between_points_ratio: float
    worst_between_points: str
    #: Largest horizontal distance of the planar re-simulation (grid axes, grid wind) from the solved
    #: points, m.
    integration_drift_m: float
    #: Largest horizontal distance between the lat/lon (ellipsoid, true wind and heading) and the planar
    #: re-simulations, m.
    frame_error_m: float
    #: Largest altitude drift of the re-simulated vertical phases, m.
    max_alt_drift_m: float
    #: The re-simulation the checks ran on (:func:`resimulate`): the flight as flown, for
    #: :func:`uamlit.trajectory.flown.flown_track`. Not part of :meth:`to_dict` or of equality.
    resimulation: Resimulation | None = field(default=None, repr=False, compare=False)

    def bound(self, name: str) -> BoundCheck:
        for b in self.bounds:
            if b.name == name:
                return b
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-safe dict: every field (``bounds`` as a list of :meth:`BoundCheck.to_dict`, ``failures``
        as a list) with non-finite floats as ``None`` (e.g. the clearances without buildings)."""
        out = {k: getattr(self, k) for k in self.__dataclass_fields__ if k not in ("bounds", "resimulation")}
        out["bounds"] = [b.to_dict() for b in self.bounds]
        return json_safe(out)


def _viol(x: NDArray[np.float64], lo: float | NDArray, hi: float | NDArray) -> float:
    if x.size == 0:
        return 0.0
    return float(np.max(np.maximum(np.maximum(x - hi, lo - x), 0.0)))


def check_bounds(traj: Trajectory, vehicle: Vehicle, limits: Limits,
                 options: VerifyOptions | None = None) -> tuple[BoundCheck, ...]:
    """Every bound and path constraint, recomputed from the trajectory's states and controls."""
    o = options or VerifyOptions()
    rt = o.bound_rel_tol
    ph = traj.phase
    asc, cru, des = ph == "ascent", ph == "cruise", ph == "descent"
    vert = asc | des
    vv, vl = traj.airspeed_v_ms, traj.airspeed_h_ms
    th, phi = np.radians(traj.pitch_deg), np.radians(traj.roll_deg)
    T = traj.thrust_N
    dt = np.diff(traj.t_s)
    vvm, vlm = limits.max_vertical_speed_ms, limits.max_horizontal_speed_ms
    a_max = limits.max_accel_ms2
    # Vertical speed: [0, V] in ascent, [-V, 0] in descent (the cruise's is written as 0: not checked).
    vv_lo = np.where(asc, 0.0, -vvm)[vert]
    vv_hi = np.where(asc, vvm, 0.0)[vert]
    a_v = np.where(vert, dyn.vertical_acceleration(T, th, vl, vv, vehicle), 0.0)
    a_l = np.where(cru, dyn.horizontal_acceleration(T, th, phi, vl, vehicle), 0.0)
    vi = dyn.induced_velocity(np.maximum(T, 0.0), th, vl, vv, vehicle)
    P = dyn.power_w(np.maximum(T, 0.0), vi, th, vl, vv, vehicle)
    energy = float(cumulative_integral(traj.t_s, P, traj.scheme)[-1])
    pos = dt > 0
    th_rate = np.abs(np.diff(th)[pos] / dt[pos])
    ph_rate = np.abs(np.diff(phi)[pos] / dt[pos])
    # Two nodes at the same instant (none in uamlit's output) must carry the same angles.
    jump = float(np.max(np.abs(np.diff(th)[~pos]), initial=0.0) + np.max(np.abs(np.diff(phi)[~pos]), initial=0.0))
    th_max, ph_max = math.radians(limits.max_pitch_deg), math.radians(limits.max_roll_deg)
    thd, phd = math.radians(limits.max_pitch_rate_degs), math.radians(limits.max_roll_rate_degs)
    checks = [
        BoundCheck("vertical_speed", _viol(vv[vert], vv_lo, vv_hi), rt * vvm, "m/s"),
        BoundCheck("horizontal_airspeed", _viol(vl, 0.0, vlm), rt * vlm, "m/s"),
        BoundCheck("pitch", math.degrees(_viol(th, -th_max, th_max)), rt * limits.max_pitch_deg, "deg"),
        BoundCheck("roll", math.degrees(_viol(phi, -ph_max, ph_max)), rt * limits.max_roll_deg, "deg"),
        BoundCheck("pitch_rate", math.degrees(_viol(th_rate, 0.0, thd) + jump), rt * limits.max_pitch_rate_degs, "deg/s"),
        BoundCheck("roll_rate", math.degrees(_viol(ph_rate, 0.0, phd) + jump), rt * limits.max_roll_rate_degs, "deg/s"),
        BoundCheck("horizontal_accel", _viol(a_l, -a_max, a_max), rt * a_max, "m/s^2"),
        BoundCheck("vertical_accel", _viol(a_v, -a_max, a_max), rt * a_max, "m/s^2"),
        BoundCheck("thrust", _viol(T, 0.0, np.inf), 1e-6, "N"),
        BoundCheck("power", _viol(P / 1e3, 0.0, vehicle.max_power_kw), rt * vehicle.max_power_kw, "kW"),
        BoundCheck("energy", _viol(np.array([energy / 1e6]), 0.0, vehicle.max_energy_mj), rt * vehicle.max_energy_mj, "MJ"),
        BoundCheck("level_flight_balance", float(np.max(np.abs(dyn.level_flight_residual(T, th, phi, vehicle))[cru],
                                                        initial=0.0)), o.force_tol_n, "N"),
        BoundCheck("hover_force_balance", float(np.max(np.abs(dyn.hover_balance_residual(T, th, vl, vv, vehicle))[vert],
                                                       initial=0.0)), o.force_tol_n, "N"),
        BoundCheck("hover_roll", math.degrees(float(np.max(np.abs(phi[vert]), initial=0.0))), rt * limits.max_roll_deg, "deg"),
        BoundCheck("time_monotone", float(np.max(np.maximum(-dt, 0.0), initial=0.0)), 0.0, "s"),
    ]
    return tuple(checks)


# --------------------------------------------------------------------------------------------------
# Curves and their exact clearance
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SampledCurve:
    """A curve as a dense polyline and a bound on its distance from it (m)."""

    xy: NDArray[np.float64]
    deviation_m: float

    @property
    def geometry(self) -> shapely.Geometry:
        keep = np.concatenate([[True], np.any(np.diff(self.xy, axis=0) != 0, axis=1)])
        xy = self.xy[keep]
        return shapely.LineString(xy) if len(xy) > 1 else shapely.Point(xy[0])


def _n_samples(second_derivative_bound: float, o: VerifyOptions) -> tuple[int, float]:
    """Sub-intervals of a unit-parameter piece with ``max|x''| <= A`` (parameter units) so that the chord
    error ``A / (8 S^2)`` is at most ``curve_tol_m``; returns ``(S, A / (8 S^2))``."""
    a = max(float(second_derivative_bound), 0.0)
    s = min(max(1, math.ceil(math.sqrt(a / (8.0 * o.curve_tol_m)))), o.max_samples_per_interval)
    return s, a / (8.0 * s * s)


def _cruise_range(traj: Trajectory) -> tuple[int, int]:
    s = traj.cruise_slice()
    return s.start, s.stop - 1          # first cruise point, first descent point


def cruise_planar_scale(traj: Trajectory) -> float:
    """Grid metres per metre flown in the trajectory's cruise (its midpoint and altitude;
    :func:`uamlit.trajectory.dynamics.planar_scale`), from the trajectory itself."""
    from uamlit.data.geo import reference_point

    i0, i1 = _cruise_range(traj)
    lat, lon = reference_point((traj.east_m[i0], traj.north_m[i0]), (traj.east_m[i1], traj.north_m[i1]))
    return dyn.planar_scale(lat, lon, float(traj.alt_m[i0]))


def cruise_wind_turn(traj: Trajectory):
    """How the grid wind turns across the trajectory's cruise (:func:`uamlit.data.geo.wind_turn` between
    its first and last cruise points), from the trajectory itself."""
    from uamlit.data.geo import wind_turn

    i0, i1 = _cruise_range(traj)
    return wind_turn((traj.east_m[i0], traj.north_m[i0]), (traj.east_m[i1], traj.north_m[i1]))


def planned_curve(traj: Trajectory, wind_grid: Wind, options: VerifyOptions | None = None,
                  planar_scale: float = 1.0, turn: Any = None) -> SampledCurve:
    """The continuous cruise curve the transcription planned: on each Hermite-Simpson interval (nodes at
    the even points) the cubic Hermite interpolant of position with the node ground velocities
    ``(V_l sin psi + W_E, V_l cos psi + W_N)`` (grid heading, grid wind), i.e. the Bezier curve with
    control points ``x_k, x_k + h v_k / 3, x_{k+1} - h v_{k+1} / 3, x_{k+1}``; straight pieces between
    consecutive points for Euler and trapezoid. Sampled so that the curve lies within the returned
    ``deviation_m`` of the polyline (``max|x''| h^2 / 8`` per sub-interval, exact for a cubic: ``x''`` is
    linear, so its largest norm is at an end)."""
    o = options or VerifyOptions()
    i0, i1 = _cruise_range(traj)
    xy = np.column_stack([traj.east_m, traj.north_m])
    if traj.scheme != "hermite-simpson":
        return SampledCurve(xy[i0:i1 + 1].copy(), 0.0)
    ve, vn = dyn.planar_velocity_turned(traj.airspeed_h_ms, np.radians(traj.heading_deg), wind_grid, turn,
                                        traj.east_m, traj.north_m)
    vel = planar_scale * np.column_stack([ve, vn])
    t = traj.t_s
    parts = [xy[i0:i0 + 1]]
    dev = 0.0
    for k in range(i0, i1, 2):
        kb = min(k + 2, i1)
        h = t[kb] - t[k]
        p0, p3 = xy[k], xy[kb]
        p1, p2 = p0 + h * vel[k] / 3.0, p3 - h * vel[kb] / 3.0
        acc = 6.0 * max(np.linalg.norm(p2 - 2 * p1 + p0), np.linalg.norm(p3 - 2 * p2 + p1))
        n, d = _n_samples(acc, o)
        n += n % 2                       # an even count puts a sample at the interval's midpoint
        dev = max(dev, d)
        s = np.linspace(0.0, 1.0, n + 1)[1:, None]
        r = 1.0 - s
        pts = r**3 * p0 + 3 * r**2 * s * p1 + 3 * r * s**2 * p2 + s**3 * p3
        if kb == k + 2:
            # the solved midpoint itself (on the cubic when the solution is consistent; a corrupted or
            # inconsistent midpoint is measured where it is)
            pts[n // 2 - 1] = xy[k + 1]
        parts.append(pts)
    return SampledCurve(np.vstack(parts), dev)


@dataclass(frozen=True)
class Clearance:
    """Exact clearance of one curve: ``min distance(curve, footprint) - L_l`` (a lower bound within the
    curve's ``deviation_m``), the nearest footprint, and the buildings whose buffer the curve enters."""

    clearance_m: float
    nearest_id: str
    entered: frozenset[str]
    checked: frozenset[int]


def curve_clearance(curve: SampledCurve, footprints: FootprintSet, options: VerifyOptions | None = None) -> Clearance:
    """:class:`Clearance` of ``curve`` against every footprint within reach (STRtree query with the
    curve's geometry at ``L_l + reach_margin_m``); the nearest footprint if none is within reach."""
    o = options or VerifyOptions()
    if len(footprints) == 0:
        return Clearance(math.inf, "", frozenset(), frozenset())
    geom = curve.geometry
    idx = footprints.near(geom, o.reach_margin_m)
    if idx.size == 0:
        idx = np.atleast_1d(footprints.tree.query_nearest(geom, all_matches=False))
    c = shapely.distance(geom, footprints.geometries[idx]) - footprints.lateral_buffer_m - curve.deviation_m
    j = int(np.argmin(c))
    entered = frozenset(footprints.ids[i] for i in idx[c < 0])
    return Clearance(float(c[j]), footprints.ids[idx[j]], entered, frozenset(int(i) for i in idx))


def exact_clearance_m(geom: shapely.Geometry, footprint: shapely.Geometry,
                      lateral_buffer_m: float = Limits().lateral_buffer_m) -> float:
    """Clearance of a point or line from a raw footprint's exact lateral buffer, m (< 0 inside)."""
    return float(shapely.distance(geom, footprint) - lateral_buffer_m)


# --------------------------------------------------------------------------------------------------
# Re-simulation
# --------------------------------------------------------------------------------------------------
def _control_fn(t_nodes: NDArray, values: Sequence[NDArray], k: int, scheme: str, derivative: bool = False):
    """Controls on point interval ``k`` as the transcription assumed them: held (Euler), linear
    (trapezoid) or the quadratic through node, midpoint, node (Hermite-Simpson); with ``derivative``
    their time derivatives instead (0 for Euler: its jumps are at the points, checked there). The
    returned function takes a time or an array of times inside the interval."""
    if scheme == "hermite-simpson":
        i = k - (k % 2)
        ta, tm, tb = t_nodes[i], t_nodes[i + 1], t_nodes[i + 2]
        da, dm, db = (ta - tm) * (ta - tb), (tm - ta) * (tm - tb), (tb - ta) * (tb - tm)

        def uq(t):
            if derivative:
                la, lm, lb = (2 * t - tm - tb) / da, (2 * t - ta - tb) / dm, (2 * t - ta - tm) / db
            else:
                la, lm, lb = (t - tm) * (t - tb) / da, (t - ta) * (t - tb) / dm, (t - ta) * (t - tm) / db
            return [la * v[i] + lm * v[i + 1] + lb * v[i + 2] for v in values]

        return uq
    t0, t1 = t_nodes[k], t_nodes[k + 1]
    hold = scheme == "euler"

    def u(t):
        if derivative:
            return [(0.0 if hold else (v[k + 1] - v[k]) / (t1 - t0)) + 0.0 * t for v in values]
        if hold:
            return [v[k] + 0.0 * t for v in values]
        s = (t - t0) / (t1 - t0)
        return [v[k] + s * (v[k + 1] - v[k]) for v in values]

    return u


@dataclass(frozen=True, eq=False)
class FlownSamples:
    """The re-simulated flight between the points (:attr:`Resimulation.samples`): ``samples_per_interval``
    instants of every interval of non-zero duration, ends included, in time order. One entry per sample."""

    #: The point interval ``j`` (from point ``j`` to ``j + 1``) each sample lies in (whole numbers, as
    #: floats), and its time, s.
    interval: NDArray[np.float64]
    t_s: NDArray[np.float64]
    #: The re-simulated states: altitude, m (the cruise's own in cruise), vertical airspeed, m/s (0 in
    #: cruise), and horizontal airspeed, m/s (the hover's ``|W(h)|`` in the vertical phases).
    alt_m: NDArray[np.float64]
    airspeed_v_ms: NDArray[np.float64]
    airspeed_h_ms: NDArray[np.float64]
    #: The controls the flight flies there: the transcription's interpolants (in cruise the thrust that
    #: holds the flight level at the flown pitch and roll), N and rad.
    thrust_N: NDArray[np.float64]
    pitch_rad: NDArray[np.float64]
    roll_rad: NDArray[np.float64]
    #: The time derivatives of the pitch and roll interpolants, rad/s.
    pitch_rate_rads: NDArray[np.float64]
    roll_rate_rads: NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Resimulation:
    """The solved controls flown again (:func:`resimulate`). The per-point arrays have one entry per point
    of the trajectory, NaN where their equations were not flown."""

    #: Per point, the vertical phases re-simulated (Eq. 7; the cruise's points keep the cruise altitude):
    #: altitude, m, and vertical airspeed, m/s.
    alt_m: NDArray[np.float64]
    airspeed_v_ms: NDArray[np.float64]
    #: Per point, the cruise on the OCP's planar grid equations (grid wind, turned across the route, and
    #: the grid's scale): EPSG:32118 east and north, m, grid heading, rad, and horizontal airspeed, m/s.
    planar_east_m: NDArray[np.float64]
    planar_north_m: NDArray[np.float64]
    planar_heading_rad: NDArray[np.float64]
    planar_airspeed_h_ms: NDArray[np.float64]
    #: Per point, the cruise on the latitude/longitude equations of the ellipsoid (true wind and heading),
    #: projected to EPSG:32118 east and north, m.
    latlon_east_m: NDArray[np.float64]
    latlon_north_m: NDArray[np.float64]
    #: The flown cruise as dense polylines, (k, 2) EPSG:32118 points, m: the planar flight and the lat/lon
    #: flight (projected) at the same instants, and a bound on either flight's distance from its polyline,
    #: m (``1.5 max|x''| dt^2 / 8`` with ``|x''|`` sampled on the re-simulation).
    flown_xy_m: NDArray[np.float64]
    flown_latlon_xy_m: NDArray[np.float64]
    flown_deviation_m: float
    #: The instants of the rows of ``flown_xy_m`` and ``flown_latlon_xy_m``, s.
    flown_t_s: NDArray[np.float64]
    #: The flight between the points.
    samples: FlownSamples


def flown_power_w(sim: Resimulation, vehicle: Vehicle) -> NDArray[np.float64]:
    """The battery power (W) of the re-simulated flight at its samples between the points (``sim`` from
    :func:`resimulate`): Eq. 1 on the re-simulated states and the controls flown there."""
    d = sim.samples
    T, th, vl, vv = d.thrust_N, d.pitch_rad, d.airspeed_h_ms, d.airspeed_v_ms
    Tp = np.maximum(T, 0.0)
    return dyn.power_w(Tp, dyn.induced_velocity(Tp, th, vl, vv, vehicle), th, vl, vv, vehicle)


def check_between_points(traj: Trajectory, sim: Resimulation, vehicle: Vehicle, limits: Limits,
                         options: VerifyOptions | None = None, power_w: NDArray[np.float64] | None = None
                         ) -> tuple[BoundCheck, ...]:
    """Every bound and path constraint of :func:`check_bounds` *between* the points, with the same
    tolerances: on the re-simulated flight (``sim`` from :func:`resimulate`: its states at
    ``samples_per_interval`` instants of every interval, ends included) and the control interpolant it
    flies (the rates from the interpolant's derivative). The model quantities (accelerations, induced
    velocity, power, the force balances) are recomputed there from those states and controls
    (``power_w``: :func:`flown_power_w`, if already computed)."""
    o = options or VerifyOptions()
    rt = o.bound_rel_tol
    d = sim.samples
    phase = np.asarray(traj.phase)[d.interval.astype(int)]     # interval j: the phase of its first point
    asc, des, cru = phase == "ascent", phase == "descent", phase == "cruise"
    vert = asc | des
    T, th, ph, vv, vl = d.thrust_N, d.pitch_rad, d.roll_rad, d.airspeed_v_ms, d.airspeed_h_ms
    vvm, vlm, a_max = limits.max_vertical_speed_ms, limits.max_horizontal_speed_ms, limits.max_accel_ms2
    P = flown_power_w(sim, vehicle) if power_w is None else power_w
    a_v = dyn.vertical_acceleration(T, th, vl, vv, vehicle)
    a_l = dyn.horizontal_acceleration(T, th, ph, vl, vehicle)
    th_max, ph_max = math.radians(limits.max_pitch_deg), math.radians(limits.max_roll_deg)
    thd, phd = math.radians(limits.max_pitch_rate_degs), math.radians(limits.max_roll_rate_degs)
    vv_lo, vv_hi = np.where(asc, 0.0, -vvm), np.where(asc, vvm, 0.0)
    level = np.abs(dyn.level_flight_residual(T, th, ph, vehicle))
    hover = np.abs(dyn.hover_balance_residual(T, th, vl, vv, vehicle))
    checks = (
        ("vertical_speed", _viol(vv[vert], vv_lo[vert], vv_hi[vert]), rt * vvm, "m/s"),
        ("horizontal_airspeed", _viol(vl[cru], 0.0, vlm), rt * vlm, "m/s"),
        ("pitch", math.degrees(_viol(th, -th_max, th_max)), rt * limits.max_pitch_deg, "deg"),
        ("roll", math.degrees(_viol(ph, -ph_max, ph_max)), rt * limits.max_roll_deg, "deg"),
        ("pitch_rate", math.degrees(_viol(d.pitch_rate_rads, -thd, thd)), rt * limits.max_pitch_rate_degs, "deg/s"),
        ("roll_rate", math.degrees(_viol(d.roll_rate_rads, -phd, phd)), rt * limits.max_roll_rate_degs, "deg/s"),
        ("horizontal_accel", _viol(a_l[cru], -a_max, a_max), rt * a_max, "m/s^2"),
        ("vertical_accel", _viol(a_v[vert], -a_max, a_max), rt * a_max, "m/s^2"),
        ("thrust", _viol(T, 0.0, np.inf), 1e-6, "N"),
        ("power", _viol(P / 1e3, 0.0, vehicle.max_power_kw), rt * vehicle.max_power_kw, "kW"),
        ("level_flight_balance", float(np.max(level[cru], initial=0.0)), o.force_tol_n, "N"),
        ("hover_force_balance", float(np.max(hover[vert], initial=0.0)), o.force_tol_n, "N"),
        ("hover_roll", math.degrees(float(np.max(np.abs(ph[vert]), initial=0.0))), rt * limits.max_roll_deg, "deg"),
    )
    return tuple(BoundCheck(f"{name}_between_points", float(v), tol, unit) for name, v, tol, unit in checks)


def check_energy_as_flown(traj: Trajectory, sim: Resimulation, vehicle: Vehicle,
                          options: VerifyOptions | None = None, power_w: NDArray[np.float64] | None = None
                          ) -> BoundCheck:
    """The battery energy of the flight as flown against the trajectory's: the power of the
    re-simulated states and flown controls (``power_w``: :func:`flown_power_w`, if already computed),
    integrated over every interval by Simpson's rule on its ``samples_per_interval`` instants. Only an
    excess counts (a trajectory that over-counts its energy is conservative); the tolerance is
    ``energy_rel_tol`` of the trajectory's energy."""
    o = options or VerifyOptions()
    P = flown_power_w(sim, vehicle) if power_w is None else power_w
    cuts = np.flatnonzero(np.diff(sim.samples.interval)) + 1
    flown_j = sum(float(simpson(p, x=t)) for p, t in zip(np.split(P, cuts), np.split(sim.samples.t_s, cuts))
                  if t.size > 1)
    e_mj = float(traj.energy_MJ[-1])
    return BoundCheck("energy_as_flown", max(flown_j / 1e6 - e_mj, 0.0), o.energy_rel_tol * e_mj, "MJ")


def check_phase_changes(traj: Trajectory, sim: Resimulation, limits: Limits,
                        options: VerifyOptions | None = None) -> tuple[BoundCheck, ...]:
    """The states' continuity at the phase changes, on the re-simulated flight: the re-simulated climb
    must reach the cruise with the cruise's vertical speed (0) and the cruise must end with the
    descent's hover air velocity (airspeed and heading into the wind); same tolerances as the speed bounds. (The controls
    are single-valued at each instant of the trajectory: the OCP keeps the thrust and the pitch
    continuous across the phase links, :func:`uamlit.trajectory.ocp.phases.link_phases`.)"""
    o = options or VerifyOptions()
    rt = o.bound_rel_tol
    i0, i1 = _cruise_range(traj)
    # the vertical speed of the re-simulated ascent at its end (the cruise's first point) and of the
    # descent at its start (0 by its initial state): the second is exact, the first is what is tested
    vv_jump = abs(float(sim.airspeed_v_ms[i0])) if i0 > 0 else 0.0      # (a hand-built cruise has no ascent)
    # the air velocity (speed and heading) the re-simulated cruise ends with against the descent's hover:
    # the magnitude of the vector jump, so that a heading error counts by the velocity it makes (at the
    # hover's low airspeed a tenth of a degree is 0.01 m/s, while the open-loop heading is most sensitive)
    v_end, v_hover = float(sim.planar_airspeed_h_ms[i1]), float(traj.airspeed_h_ms[i1])
    dpsi = float(sim.planar_heading_rad[i1]) - math.radians(float(traj.heading_deg[i1]))
    v_jump = math.sqrt(max((v_end - v_hover) ** 2 + 4 * v_end * v_hover * math.sin(dpsi / 2) ** 2, 0.0))
    return (BoundCheck("vertical_speed_at_phase_change", vv_jump, rt * limits.max_vertical_speed_ms, "m/s"),
            BoundCheck("air_velocity_at_phase_change", v_jump, rt * limits.max_horizontal_speed_ms, "m/s"))


def latlon_rates_true(lat_rad: float, lon_rad: float, psi_grid_rad: float, vl_ms: float, alt_m: float,
                      wind: Wind) -> tuple[float, float]:
    """``(dlat/dt, dlon/dt)`` (rad/s) of the vehicle flying grid heading ``psi`` at horizontal airspeed
    ``V_l`` in the *true* wind: the true heading is ``psi + gamma(lat, lon)`` (meridian convergence of
    EPSG:32118 at the current position), the ground velocity ``V_l (sin, cos)(psi + gamma) + W``, and the
    rates those of the ellipsoid at height ``alt_m`` (:func:`uamlit.trajectory.dynamics.latlon_rates_ellipsoid`)."""
    n, lon0 = lcc_cone()          # the meridian convergence n (lon - lon_0), on one point at every step
    gam = n * (lon_rad - math.radians(lon0))
    chi = psi_grid_rad + gam
    ve = vl_ms * math.sin(chi) + wind.east_ms
    vn = vl_ms * math.cos(chi) + wind.north_ms
    dlat, dlon = dyn.latlon_rates_ellipsoid(lat_rad, ve, vn, alt_m)
    return float(dlat), float(dlon)


def resimulate(traj: Trajectory, vehicle: Vehicle, wind: Wind, options: VerifyOptions | None = None,
               wind_grid: Wind | None = None, wind_profile: Any = None,
               planar_scale: float | None = None, turn: Any = None) -> Resimulation:
    """Re-simulate the solved controls. ``wind`` is the true wind of the cruise; ``wind_grid`` its grid
    components (default :func:`uamlit.data.geo.grid_wind` between the first and last cruise points);
    ``wind_profile`` (:mod:`uamlit.data.wind_profile`), if given, the wind of the vertical phases, which
    hover in ``|W(h)|`` at the *re-simulated* altitude ``h``; ``planar_scale`` the grid metres per metre
    flown of the planar equations (default :func:`cruise_planar_scale`); ``turn`` how the grid wind turns
    across the route (default :func:`cruise_wind_turn`).

    Returns a :class:`Resimulation`: per point the vertical phases re-simulated (cruise copied), the
    cruise on the planar grid equations and on the lat/lon ellipsoid equations in the true frame
    (projected to EPSG:32118), NaN where not simulated; the flown cruise as dense polylines with a bound
    on the flight's distance from them; and the flight between the points (:class:`FlownSamples`)."""
    o = options or VerifyOptions()
    if wind_grid is None:
        i0, i1 = _cruise_range(traj)
        wind_grid = grid_wind(wind, (traj.east_m[i0], traj.north_m[i0]), (traj.east_m[i1], traj.north_m[i1]))
    sim = _Resim(traj, vehicle, wind, wind_grid, wind_profile, o,
                 cruise_planar_scale(traj) if planar_scale is None else planar_scale,
                 cruise_wind_turn(traj) if turn is None else turn)
    k, n = 0, traj.t_s.size
    while k < n - 1:
        k_end = k
        while k_end < n - 1 and traj.phase[k_end] == traj.phase[k]:
            k_end += 1
        # intervals k..k_end-1 belong to one phase; nodes k..k_end
        (sim.vertical if traj.phase[k] in ("ascent", "descent") else sim.cruise)(k, k_end)
        k = k_end
    return sim.result()


class _Resim:
    """The state of one re-simulation (:func:`resimulate`): the inputs, and the per-point outputs that
    each phase fills in."""

    def __init__(self, traj: Trajectory, vehicle: Vehicle, wind: Wind, wind_grid: Wind, wind_profile: Any,
                 options: VerifyOptions, scale: float, turn: Any) -> None:
        self.traj, self.vehicle, self.wind, self.wg, self.profile = traj, vehicle, wind, wind_grid, wind_profile
        self.o, self.scale, self.turn = options, scale, turn
        n = traj.t_s.size
        self.controls = (traj.thrust_N, np.radians(traj.pitch_deg), np.radians(traj.roll_deg))
        self.alt, self.vv = np.full(n, np.nan), np.full(n, np.nan)
        self.east_pl, self.north_pl, self.psi_pl, self.vl_pl = (np.full(n, np.nan) for _ in range(4))
        self.lat_ll, self.lon_ll = np.full(n, np.nan), np.full(n, np.nan)
        self.flown: list[NDArray[np.float64]] = []
        self.flown_ll: list[NDArray[np.float64]] = []
        self.flown_t: list[NDArray[np.float64]] = []
        self.flown_dev = 0.0
        #: Per sampled interval, the columns of :class:`FlownSamples` (in its field order).
        self.samples: list[tuple[NDArray[np.float64], ...]] = []

    def _flown_controls(self, j: int, level: bool):
        """The controls flown on interval ``j`` (a function of time returning thrust, pitch, roll): the
        interpolants the transcription assumed; with ``level`` (the cruise) the thrust that keeps the
        flight level at the flown pitch and roll, ``T = m g / (cos(theta) cos(phi))``, as an altitude
        hold flies it (the OCP's thrust equals it at every point, within the level balance's tolerance)."""
        u = _control_fn(self.traj.t_s, list(self.controls), j, self.traj.scheme)
        if not level:
            return u

        def hold(tt):
            _, th, ph = u(tt)
            return dyn.level_thrust(th, ph, self.vehicle), th, ph

        return hold

    def _sample(self, j: int, ts: NDArray[np.float64], alt: Any, vv: Any, vl: Any, level: bool = False
                ) -> tuple[NDArray, ...]:
        """Record the states at the instants ``ts`` of interval ``j`` and the controls the flight flies
        there (see :meth:`_flown_controls`); returns those controls (thrust, pitch, roll)."""
        t = self.traj.t_s
        T, th, ph = self._flown_controls(j, level)(ts)
        _, dth, dph = _control_fn(t, list(self.controls), j, self.traj.scheme, derivative=True)(ts)
        self.samples.append(tuple(np.broadcast_to(np.asarray(v, float), ts.shape).copy()
                                  for v in (np.full(ts.size, j), ts, alt, vv, vl, T, th, ph, dth, dph)))
        return T, th, ph

    def vertical(self, k: int, k_end: int) -> None:
        """Altitude and vertical speed over intervals ``k..k_end-1``, hovering in the wind (of each
        re-simulated altitude with a profile)."""
        traj, o, veh, t = self.traj, self.o, self.vehicle, self.traj.t_s
        T, th, _ = self.controls
        y = np.array([traj.alt_m[k], traj.airspeed_v_ms[k]])
        self.alt[k] = y[0]
        for j in range(k, k_end):
            u = _control_fn(t, [T, th], j, traj.scheme)
            vlj = float(traj.airspeed_h_ms[j])

            def speed(h, vlj=vlj):
                return vlj if self.profile is None else self.profile.speed(h)

            def rhs(tt, yy, u=u, speed=speed):
                Tj, thj = u(tt)
                return [yy[1], dyn.vertical_acceleration(Tj, thj, float(speed(yy[0])), yy[1], veh)]

            if t[j + 1] > t[j]:
                ts = np.linspace(t[j], t[j + 1], o.samples_per_interval)
                ys = solve_ivp(rhs, (t[j], t[j + 1]), y, method="DOP853", rtol=o.rtol, atol=o.atol, t_eval=ts).y
                y = ys[:, -1]
                self._sample(j, ts, ys[0], ys[1], speed(ys[0]))
            self.alt[j + 1], self.vv[j + 1] = y[0], y[1]

    def cruise(self, k: int, k_end: int) -> None:
        """The cruise over intervals ``k..k_end-1`` twice: on the ellipsoid in latitude/longitude (true
        wind and heading) and in the planar grid equations (grid wind, turned across the route, and the
        grid's scale), each flown curve as a dense polyline."""
        traj, o, veh, t = self.traj, self.o, self.vehicle, self.traj.t_s
        h = float(traj.alt_m[k])
        vmin = o.min_airspeed_ms
        psi0 = math.radians(traj.heading_deg[k])
        vl0 = traj.airspeed_h_ms[k]
        y_ll = np.array([math.radians(traj.lat[k]), math.radians(traj.lon[k]), psi0, vl0])
        y_pl = np.array([traj.east_m[k], traj.north_m[k], psi0, vl0])
        self.lat_ll[k], self.lon_ll[k] = traj.lat[k], traj.lon[k]
        self.east_pl[k], self.north_pl[k], self.psi_pl[k], self.vl_pl[k] = y_pl
        self.flown.append(y_pl[None, :2].copy())
        self.flown_ll.append(np.degrees(y_ll[None, :2]))
        self.flown_t.append(np.array([t[k]], float))
        for j in range(k, k_end):
            u = self._flown_controls(j, level=True)

            def common(tt, vl, u=u):
                Tj, thj, phj = u(tt)
                return dyn.lateral_force_per_mass(Tj, phj, veh) / max(vl, vmin), \
                    dyn.horizontal_acceleration(Tj, thj, phj, vl, veh)

            def rhs_ll(tt, yy, common=common):
                dpsi, dvl = common(tt, yy[3])
                dlat, dlon = latlon_rates_true(yy[0], yy[1], yy[2], yy[3], h, self.wind)
                return [dlat, dlon, dpsi, dvl]

            def rhs_pl(tt, yy, common=common):
                dpsi, dvl = common(tt, yy[3])
                ve, vn = dyn.planar_velocity_turned(yy[3], yy[2], self.wg, self.turn, yy[0], yy[1])
                return [self.scale * ve, self.scale * vn, dpsi, dvl]

            if t[j + 1] > t[j]:
                span = (t[j], t[j + 1])
                sol_ll = solve_ivp(rhs_ll, span, y_ll, method="DOP853", rtol=o.rtol, atol=1e-12, dense_output=True)
                y_ll = sol_ll.y[:, -1]
                sol = solve_ivp(rhs_pl, span, y_pl, method="DOP853", rtol=o.rtol, atol=o.atol, dense_output=True)
                y_pl = sol.y[:, -1]
                self._flown_piece(sol, sol_ll, span, j)
            self.lat_ll[j + 1], self.lon_ll[j + 1] = math.degrees(y_ll[0]), math.degrees(y_ll[1])
            self.east_pl[j + 1], self.north_pl[j + 1], self.psi_pl[j + 1], self.vl_pl[j + 1] = y_pl
            self.alt[j + 1] = h

    def _flown_piece(self, sol, sol_ll, span: tuple[float, float], j: int) -> None:
        """Interval ``j`` of the flown curves (planar and lat/lon), sampled so that the flight stays
        within the recorded deviation of the polyline (``|x''| = |(dV_l, V_l dpsi)|`` on the samples,
        with a safety factor), and its states between the points."""
        o, veh = self.o, self.vehicle
        ts = np.linspace(*span, o.samples_per_interval)
        ys = sol.sol(ts)
        Tj, thj, phj = self._sample(j, ts, float(self.traj.alt_m[j]), 0.0, ys[3], level=True)
        lat_acc = dyn.lateral_force_per_mass(Tj, phj, veh) * ys[3] / np.maximum(ys[3], o.min_airspeed_ms)
        acc = np.hypot(dyn.horizontal_acceleration(Tj, thj, phj, ys[3], veh), lat_acc)
        m, d = _n_samples(1.5 * float(np.max(acc)) * (span[1] - span[0]) ** 2, o)
        self.flown_dev = max(self.flown_dev, d)
        tm = np.linspace(*span, m + 1)[1:]
        self.flown.append(sol.sol(tm)[:2].T)
        self.flown_ll.append(np.degrees(sol_ll.sol(tm)[:2].T))
        self.flown_t.append(tm)

    def result(self) -> Resimulation:
        n = self.traj.t_s.size
        east_ll, north_ll = np.full(n, np.nan), np.full(n, np.nan)
        ok = np.isfinite(self.lat_ll)
        east_ll[ok], north_ll[ok] = to_planar(self.lat_ll[ok], self.lon_ll[ok])
        ll = np.vstack(self.flown_ll) if self.flown_ll else np.zeros((0, 2))
        columns = zip(*self.samples) if self.samples else ((),) * len(fields(FlownSamples))
        samples = FlownSamples(*(np.concatenate(c) if c else np.zeros(0) for c in columns))
        return Resimulation(
            alt_m=self.alt, airspeed_v_ms=self.vv,
            planar_east_m=self.east_pl, planar_north_m=self.north_pl, planar_heading_rad=self.psi_pl,
            planar_airspeed_h_ms=self.vl_pl, latlon_east_m=east_ll, latlon_north_m=north_ll,
            flown_xy_m=np.vstack(self.flown) if self.flown else np.zeros((0, 2)),
            flown_latlon_xy_m=np.column_stack(to_planar(ll[:, 0], ll[:, 1])) if len(ll) else np.zeros((0, 2)),
            flown_deviation_m=float(self.flown_dev),
            flown_t_s=np.concatenate(self.flown_t) if self.flown_t else np.zeros(0), samples=samples)


def _footprint_set(footprints: FootprintSet | Sequence[shapely.Geometry], limits: Limits) -> FootprintSet:
    if isinstance(footprints, FootprintSet):
        return footprints
    return FootprintSet.from_polygons(footprints, limits.lateral_buffer_m)


def _nanmax(x: NDArray[np.float64]) -> float:
    return float(np.nanmax(x)) if np.any(np.isfinite(x)) else 0.0


def verify(trajectory: Trajectory, footprints: FootprintSet | Sequence[shapely.Geometry], vehicle: Vehicle,
           limits: Limits, wind: Wind, options: VerifyOptions | None = None, wind_profile: Any = None,
           planar_scale: float | None = None, turn: Any = None) -> Verification:
    """Verify a trajectory (see the module docstring).

    ``footprints``: the raw building footprints that are obstacles at the cruise altitude, as a
    :class:`uamlit.data.obstacles.FootprintSet` (:func:`uamlit.data.obstacles.footprints_at_altitude` over the whole
    building frame), or a sequence of raw planar footprint polygons (buffer ``limits.lateral_buffer_m``).
    Not buffered polygons: the exact buffer is measured here. ``wind`` is the *true* wind (east/north);
    the grid wind is derived from it (:func:`uamlit.data.geo.grid_wind` between the first and last cruise
    points, the corridor's start and goal). ``wind_profile``: the wind of the vertical phases when it varies
    with altitude; ``planar_scale`` and ``turn``: the planar equations' scale and wind turn (default: from
    the trajectory, :func:`cruise_planar_scale`, :func:`cruise_wind_turn`; pass 1 and a zero
    :class:`uamlit.data.geo.WindTurn` for a flat-earth problem) (:func:`resimulate`)."""
    o = options or VerifyOptions()
    traj = trajectory
    fp = _footprint_set(footprints, limits)
    i0, i1 = _cruise_range(traj)
    if math.isfinite(fp.altitude_m) and abs(fp.altitude_m - float(traj.alt_m[i0])) > 1e-6:
        raise ValueError(f"footprints are for {fp.altitude_m:g} m, the trajectory cruises at {traj.alt_m[i0]:g} m")
    wg = grid_wind(wind, (traj.east_m[i0], traj.north_m[i0]), (traj.east_m[i1], traj.north_m[i1]))
    scale = cruise_planar_scale(traj) if planar_scale is None else planar_scale
    turn = cruise_wind_turn(traj) if turn is None else turn
    sim = resimulate(traj, vehicle, wind, o, wind_grid=wg, wind_profile=wind_profile, planar_scale=scale, turn=turn)
    power = flown_power_w(sim, vehicle)
    bounds = (check_bounds(traj, vehicle, limits, o) + check_between_points(traj, sim, vehicle, limits, o, power)
              + check_phase_changes(traj, sim, limits, o) + (check_energy_as_flown(traj, sim, vehicle, o, power),))
    planned = curve_clearance(planned_curve(traj, wg, o, scale, turn), fp, o)
    flown = curve_clearance(SampledCurve(sim.flown_xy_m, sim.flown_deviation_m), fp, o)
    flown_ll = curve_clearance(SampledCurve(sim.flown_latlon_xy_m, sim.flown_deviation_m), fp, o)
    drift = _nanmax(np.hypot(sim.planar_east_m - traj.east_m, sim.planar_north_m - traj.north_m))
    frame = _nanmax(np.hypot(sim.latlon_east_m - sim.planar_east_m, sim.latlon_north_m - sim.planar_north_m))
    drift_alt = _nanmax(np.abs(sim.alt_m - traj.alt_m))
    buf = fp.lateral_buffer_m
    failures = []
    for what, c in (("planned path", planned), ("re-simulated flight", flown),
                    ("lat/lon re-simulated flight", flown_ll)):
        if not c.clearance_m >= 0:
            ids = ", ".join(sorted(c.entered)[:5]) + (", ..." if len(c.entered) > 5 else "")
            failures.append(f"{what} enters the {buf:g} m buffer of {len(c.entered)} building(s) ({ids}): "
                            f"clearance {c.clearance_m:.2f} m")
    for b in bounds:
        if not b.ok:
            failures.append(f"{b.name} violated by {b.max_violation:.4g} {b.unit} (tolerance {b.tolerance:.3g}, "
                            f"{b.ratio:.3g} x)")
    if not drift <= o.max_integration_drift_m:
        failures.append(f"planar re-simulation drifts {drift:.2f} m from the solved points "
                        f"(> {o.max_integration_drift_m:g} m)")
    if not frame <= o.max_frame_error_m:
        failures.append(f"lat/lon and planar re-simulations differ by {frame:.2f} m (> {o.max_frame_error_m:g} m)")
    if not drift_alt <= o.max_alt_drift_m:
        failures.append(f"altitude re-simulation drifts {drift_alt:.2f} m (> {o.max_alt_drift_m:g} m)")
    curves = (planned, flown, flown_ll)
    nearest = min(curves, key=lambda c: c.clearance_m)
    entered = planned.entered | flown.entered | flown_ll.entered
    worst = max(bounds, key=lambda b: b.ratio)
    between = [b for b in bounds if b.name.endswith("_between_points")]
    worst_between = max(between, key=lambda b: b.ratio)
    return Verification(
        passed=not failures, failures=tuple(failures),
        min_clearance_m=nearest.clearance_m,
        planned_clearance_m=planned.clearance_m, flown_clearance_m=flown.clearance_m,
        latlon_clearance_m=flown_ll.clearance_m,
        nearest_footprint_id=nearest.nearest_id, enters_obstacle=bool(entered), n_obstacles_entered=len(entered),
        n_footprints_checked=len(planned.checked | flown.checked | flown_ll.checked), bounds=bounds,
        max_between_points_ratio=worst_between.ratio, worst_between_points=worst_between.name,
        max_bound_violation_ratio=worst.ratio, worst_bound=worst.name,
        integration_drift_m=drift, frame_error_m=frame, max_alt_drift_m=drift_alt, resimulation=sim)
