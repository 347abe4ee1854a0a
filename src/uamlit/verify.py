"""Independent verification of a solved trajectory.

Three checks, none of which trusts the NLP:

1. **Obstacles.** The *continuous* cruise path (every straight piece between consecutive nodes, not
   only the nodes) against the real buffered building planforms (shapely polygons, EPSG:32118 metres):
   the smallest clearance and whether any piece enters an obstacle (by more than
   ``VerifyOptions.obstacle_tol_m``).
2. **Bounds.** Every bound of Eq. 9 / Table II and the path constraints of Section II-C on the output
   columns, with the model quantities (accelerations, induced velocity, power, energy) recomputed from
   the states and controls by :mod:`uamlit.dynamics`; each reported with its largest violation. The
   speed, pitch, roll and rate bounds are also checked *between* the points, on the re-simulated flight
   and its control interpolant (``*_between_points``, within ``between_rel_tol``).
3. **Re-simulation.** The solved controls (held between nodes for ``scheme="euler"``, linear for
   ``"trapezoid"``, quadratic for ``"hermite-simpson"``, i.e. as the transcription assumed) are integrated with ``scipy.integrate.solve_ivp``
   (adaptive DOP853, ``rtol`` ~1e-8), interval by interval, from the initial state of each phase: the
   vertical phases with Eq. 7, the cruise with the paper's own latitude/longitude equations (Eq. 8,
   sphere of radius ``R_e + h``). The largest horizontal distance (m) between the re-simulated and the
   solved positions and the largest altitude difference are reported. The same cruise is also
   re-simulated with the planar equations the OCP used, which separates the transcription error
   (planar drift) from the frame difference (lat/lon drift minus planar drift).

A trajectory that fails any check has ``passed = False`` and its reasons in ``failures``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Sequence

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from uamlit import dynamics as dyn
from uamlit.geo import to_planar
from uamlit.ocp import Trajectory, cumulative_integral, json_safe
from uamlit.params import Limits, Vehicle, Wind


@dataclass(frozen=True)
class VerifyOptions:
    """Tolerances of :func:`verify`."""

    #: Allowed bound violation as a fraction of the bound (e.g. 1e-3 of 10 degrees).
    bound_rel_tol: float = 1e-3
    #: Allowed residual of the force-balance path constraints, N (about 1e-4 of the weight).
    force_tol_n: float = 5.0
    #: Allowed error of the hover conditions (airspeed = |W|, ground speed = 0), m/s.
    hover_speed_tol_ms: float = 1e-3
    #: A path piece "enters" an obstacle if it meets the obstacle shrunk by this much, m.
    obstacle_tol_m: float = 0.05
    #: Allowed horizontal drift of both re-simulations: the larger of ``max_drift_m`` and
    #: ``max_drift_fraction`` times the cruise path length. Open-loop re-simulation turns a small
    #: heading error into a drift that grows with distance (1.5 % ~ a 0.9 degree heading error), hence
    #: the relative part.
    max_drift_m: float = 50.0
    max_drift_fraction: float = 0.015
    #: Largest allowed altitude drift of the re-simulation, m.
    max_alt_drift_m: float = 5.0
    #: Airspeed floor in the heading equation psi' = T sin(phi) / (m V_l) of the re-simulation, m/s
    #: (only reached without wind, where the cruise starts at V_l = 0).
    min_airspeed_ms: float = 0.5
    #: Re-simulated states sampled at this many instants per interval (ends included) for the bounds
    #: between the points (the transcription imposes them only at its collocation points).
    samples_per_interval: int = 9
    #: Allowed violation of those bounds between the points, as a fraction of the bound: the
    #: re-simulation differs from the transcription's interpolant by the latter's truncation error.
    between_rel_tol: float = 0.01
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
    def ok(self) -> bool:
        return bool(self.max_violation <= self.tolerance)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe fields plus ``ok`` (non-finite floats become ``None``)."""
        return json_safe({**asdict(self), "ok": self.ok})


@dataclass(frozen=True)
class Verification:
    """The outcome of :func:`verify`. Floats may be non-finite (``min_clearance_m`` is ``inf`` without
    obstacles, ``final_drift_m`` NaN if the cruise was not re-simulated): use :meth:`to_dict` for JSON."""

    passed: bool
    failures: tuple[str, ...]
    #: Smallest distance from the cruise path to an obstacle, m (``inf`` without obstacles).
    min_clearance_m: float
    enters_obstacle: bool
    n_obstacles_entered: int
    bounds: tuple[BoundCheck, ...]
    #: Largest horizontal drift of the lat/lon (paper's Eq. 8) re-simulation from the solved nodes, m.
    max_drift_m: float
    #: Largest horizontal drift of the planar re-simulation (the OCP's own equations), m.
    max_drift_planar_m: float
    #: Largest altitude drift of the re-simulated vertical phases, m.
    max_alt_drift_m: float
    #: Horizontal drift at the end of cruise (lat/lon re-simulation), m.
    final_drift_m: float
    #: The drift allowed for this trajectory, m.
    allowed_drift_m: float

    def bound(self, name: str) -> BoundCheck:
        for b in self.bounds:
            if b.name == name:
                return b
        raise KeyError(name)

    @property
    def max_bound_violation_ratio(self) -> float:
        """Largest ``max_violation / tolerance`` over the bounds (<= 1 when all hold; 0 if none)."""
        return max((b.max_violation / b.tolerance if b.tolerance > 0 else (math.inf if b.max_violation > 0 else 0.0)
                    for b in self.bounds), default=0.0)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-safe dict: every field (``bounds`` as a list of :meth:`BoundCheck.to_dict`, ``failures``
        as a list) with non-finite floats as ``None`` (e.g. ``min_clearance_m`` without obstacles)."""
        out = {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "bounds"}
        out["bounds"] = [b.to_dict() for b in self.bounds]
        return json_safe(out)


def _viol(x: NDArray[np.float64], lo: float | NDArray, hi: float | NDArray) -> float:
    if x.size == 0:
        return 0.0
    return float(np.max(np.maximum(np.maximum(x - hi, lo - x), 0.0)))


def check_bounds(traj: Trajectory, vehicle: Vehicle, limits: Limits, wind: Wind,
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
    psi = np.radians(traj.heading_deg)
    dt = np.diff(traj.t_s)
    vvm, vlm = limits.max_vertical_speed_ms, limits.max_horizontal_speed_ms
    a_max = limits.max_accel_ms2
    # Vertical speed: [0, V] in ascent, [-V, 0] in descent, 0 in (level) cruise.
    vv_lo = np.where(asc, 0.0, np.where(des, -vvm, 0.0))
    vv_hi = np.where(asc, vvm, np.where(des, 0.0, 0.0))
    a_v = np.where(vert, dyn.vertical_acceleration(T, th, vl, vv, vehicle), 0.0)
    a_l = np.where(cru, dyn.horizontal_acceleration(T, th, phi, vl, vehicle), 0.0)
    vi = dyn.induced_velocity(np.maximum(T, 0.0), th, vl, vv, vehicle)
    P = dyn.power_w(np.maximum(T, 0.0), vi, th, vl, vv, vehicle)
    energy = float(cumulative_integral(traj.t_s, P, traj.scheme)[-1])
    ge, gn = dyn.planar_velocity(vl, psi, wind)
    ground = np.hypot(ge, gn)
    pos = dt > 0
    th_rate = np.abs(np.diff(th)[pos] / dt[pos])
    ph_rate = np.abs(np.diff(phi)[pos] / dt[pos])
    # Two nodes at the same instant (none in uamlit's output) must carry the same angles.
    jump = float(np.max(np.abs(np.diff(th)[~pos]), initial=0.0) + np.max(np.abs(np.diff(phi)[~pos]), initial=0.0))
    th_max, ph_max = math.radians(limits.max_pitch_deg), math.radians(limits.max_roll_deg)
    thd, phd = math.radians(limits.max_pitch_rate_degs), math.radians(limits.max_roll_rate_degs)
    cruise_alt = traj.alt_m[cru]
    checks = [
        BoundCheck("vertical_speed", _viol(vv, vv_lo, vv_hi), rt * vvm, "m/s"),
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
        BoundCheck("cruise_altitude", _viol(cruise_alt, limits.min_altitude_m, limits.max_altitude_m),
                   rt * limits.min_altitude_m, "m"),
        BoundCheck("level_flight_balance", float(np.max(np.abs(dyn.level_flight_residual(T, th, phi, vehicle))[cru],
                                                        initial=0.0)), o.force_tol_n, "N"),
        BoundCheck("hover_force_balance", float(np.max(np.abs(dyn.hover_balance_residual(T, th, vl, vv, vehicle))[vert],
                                                       initial=0.0)), o.force_tol_n, "N"),
        BoundCheck("hover_roll", math.degrees(float(np.max(np.abs(phi[vert]), initial=0.0))), rt * limits.max_roll_deg, "deg"),
        BoundCheck("hover_ground_speed", float(np.max(ground[vert], initial=0.0)), o.hover_speed_tol_ms, "m/s"),
        BoundCheck("time_monotone", float(np.max(np.maximum(-dt, 0.0), initial=0.0)), 0.0, "s"),
    ]
    return tuple(checks)


def check_obstacles(traj: Trajectory, obstacle_polygons: Sequence[shapely.Geometry],
                    tol_m: float = 0.05) -> tuple[float, int]:
    """(min clearance m, number of obstacles entered) of the continuous cruise polyline."""
    xy = traj.cruise_xy()
    keep = np.concatenate([[True], np.any(np.diff(xy, axis=0) != 0, axis=1)])
    xy = xy[keep]
    geom = shapely.LineString(xy) if len(xy) > 1 else shapely.Point(xy[0])
    polys = np.asarray(list(obstacle_polygons), dtype=object)
    if polys.size == 0:
        return math.inf, 0
    dist = shapely.distance(geom, polys)
    shrunk = shapely.buffer(polys, -tol_m)
    entered = shapely.intersects(geom, shrunk) & ~shapely.is_empty(shrunk)
    return float(np.min(dist)), int(np.sum(entered))


def _control_fn(t_nodes: NDArray, values: Sequence[NDArray], k: int, scheme: str):
    """Controls on point interval ``k`` as the transcription assumed them: held (Euler), linear
    (trapezoid) or the quadratic through node, midpoint, node (Hermite-Simpson)."""
    if scheme == "hermite-simpson":
        i = k - (k % 2)
        ta, tm, tb = t_nodes[i], t_nodes[i + 1], t_nodes[i + 2]

        def uq(t: float) -> list[float]:
            la = (t - tm) * (t - tb) / ((ta - tm) * (ta - tb))
            lm = (t - ta) * (t - tb) / ((tm - ta) * (tm - tb))
            lb = (t - ta) * (t - tm) / ((tb - ta) * (tb - tm))
            return [la * v[i] + lm * v[i + 1] + lb * v[i + 2] for v in values]

        return uq
    t0, t1 = t_nodes[k], t_nodes[k + 1]
    hold = scheme == "euler"

    def u(t: float) -> list[float]:
        if hold:
            return [v[k] for v in values]
        s = min(max((t - t0) / (t1 - t0), 0.0), 1.0)
        return [v[k] + s * (v[k + 1] - v[k]) for v in values]

    return u


def check_between_points(traj: Trajectory, sim: dict[str, NDArray[np.float64]], limits: Limits,
                         options: VerifyOptions | None = None) -> tuple[BoundCheck, ...]:
    """The speed, pitch, roll and rate bounds *between* the points: the speeds on the re-simulated
    flight (``sim`` from :func:`resimulate`), the angles and their rates on the control interpolant the
    re-simulation flies, each sampled ``samples_per_interval`` times per interval."""
    o = options or VerifyOptions()
    rt = o.between_rel_tol
    phase = np.asarray(traj.phase)[:-1]          # interval j: phase of its first point; sim at j + 1
    asc, des, cru = phase == "ascent", phase == "descent", phase == "cruise"
    vvm, vlm = limits.max_vertical_speed_ms, limits.max_horizontal_speed_ms
    lo, hi, vl = sim["vv_min"][1:], sim["vv_max"][1:], sim["vl_max"][1:]

    def worst(*parts: NDArray[np.float64]) -> float:
        vals = np.concatenate([np.ravel(p) for p in parts])
        vals = vals[np.isfinite(vals)]
        return float(max(np.max(vals, initial=0.0), 0.0))

    vv_viol = worst(hi[asc] - vvm, -lo[asc], hi[des], -lo[des] - vvm)
    t = traj.t_s
    th, phi = np.radians(traj.pitch_deg), np.radians(traj.roll_deg)
    ang = np.zeros(2)
    rate = np.zeros(2)
    for j in range(t.size - 1):
        if not t[j + 1] > t[j]:
            continue
        u = _control_fn(t, [th, phi], j, traj.scheme)
        ts = np.linspace(t[j], t[j + 1], o.samples_per_interval)
        vals = np.array([u(x) for x in ts])           # (samples, 2)
        ang = np.maximum(ang, np.abs(vals).max(axis=0))
        rate = np.maximum(rate, np.abs(np.diff(vals, axis=0) / np.diff(ts)[:, None]).max(axis=0))
    th_max, ph_max = math.radians(limits.max_pitch_deg), math.radians(limits.max_roll_deg)
    thd, phd = math.radians(limits.max_pitch_rate_degs), math.radians(limits.max_roll_rate_degs)
    return (
        BoundCheck("vertical_speed_between_points", vv_viol, rt * vvm, "m/s"),
        BoundCheck("horizontal_airspeed_between_points", worst(vl[cru] - vlm), rt * vlm, "m/s"),
        BoundCheck("pitch_between_points", math.degrees(max(ang[0] - th_max, 0.0)), rt * limits.max_pitch_deg, "deg"),
        BoundCheck("roll_between_points", math.degrees(max(ang[1] - ph_max, 0.0)), rt * limits.max_roll_deg, "deg"),
        BoundCheck("pitch_rate_between_points", math.degrees(max(rate[0] - thd, 0.0)),
                   rt * limits.max_pitch_rate_degs, "deg/s"),
        BoundCheck("roll_rate_between_points", math.degrees(max(rate[1] - phd, 0.0)),
                   rt * limits.max_roll_rate_degs, "deg/s"),
    )


def resimulate(traj: Trajectory, vehicle: Vehicle, wind: Wind, options: VerifyOptions | None = None
               ) -> dict[str, NDArray[np.float64]]:
    """Re-simulate the solved controls. Returns per-node arrays ``alt`` (vertical phases re-simulated,
    cruise copied), ``east_ll, north_ll`` (cruise from the lat/lon equations, projected back to
    EPSG:32118), ``east_pl, north_pl, psi_pl [rad], vl_pl`` (cruise from the planar equations) and ``vv``;
    NaN where not simulated."""
    o = options or VerifyOptions()
    t = traj.t_s
    n = t.size
    scheme = traj.scheme
    th, phi = np.radians(traj.pitch_deg), np.radians(traj.roll_deg)
    T = traj.thrust_N
    vl_n = traj.airspeed_h_ms
    out = {k: np.full(n, np.nan) for k in ("alt", "vv", "east_ll", "north_ll", "east_pl", "north_pl", "psi_pl",
                                           "vl_pl", "vv_min", "vv_max", "vl_max")}
    samples = o.samples_per_interval
    phases = traj.phase
    k = 0
    while k < n - 1:
        p = phases[k]
        k_end = k
        while k_end < n - 1 and phases[k_end] == p:
            k_end += 1
        # intervals k..k_end-1 belong to phase p; nodes k..k_end
        if p in ("ascent", "descent"):
            y = np.array([traj.alt_m[k], traj.airspeed_v_ms[k]])
            out["alt"][k] = y[0]
            for j in range(k, k_end):
                u = _control_fn(t, [T, th], j, scheme)
                vlj = float(vl_n[j])

                def rhs(tt, yy, u=u, vlj=vlj):
                    Tj, thj = u(tt)
                    return [yy[1], dyn.vertical_acceleration(Tj, thj, vlj, yy[1], vehicle)]

                if t[j + 1] > t[j]:
                    ys = solve_ivp(rhs, (t[j], t[j + 1]), y, method="DOP853", rtol=o.rtol, atol=o.atol,
                                   t_eval=np.linspace(t[j], t[j + 1], samples)).y
                    y = ys[:, -1]
                    out["vv_min"][j + 1], out["vv_max"][j + 1] = ys[1].min(), ys[1].max()
                out["alt"][j + 1], out["vv"][j + 1] = y[0], y[1]
        else:
            h = float(traj.alt_m[k])
            lat0, lon0 = math.radians(traj.lat[k]), math.radians(traj.lon[k])
            psi0 = math.radians(traj.heading_deg[k])
            y_ll = np.array([lat0, lon0, psi0, vl_n[k]])
            y_pl = np.array([traj.east_m[k], traj.north_m[k], psi0, vl_n[k]])
            out["east_ll"][k], out["north_ll"][k] = traj.east_m[k], traj.north_m[k]
            out["east_pl"][k], out["north_pl"][k] = traj.east_m[k], traj.north_m[k]
            for j in range(k, k_end):
                u = _control_fn(t, [T, th, phi], j, scheme)

                def common(tt, psi, vl, u=u):
                    Tj, thj, phj = u(tt)
                    return dyn.lateral_force_per_mass(Tj, phj, vehicle) / max(vl, o.min_airspeed_ms), \
                        dyn.horizontal_acceleration(Tj, thj, phj, vl, vehicle)

                def rhs_ll(tt, yy):
                    dpsi, dvl = common(tt, yy[2], yy[3])
                    dlat, dlon = dyn.latlon_rates(yy[0], yy[3], yy[2], h, wind)
                    return [dlat, dlon, dpsi, dvl]

                def rhs_pl(tt, yy):
                    dpsi, dvl = common(tt, yy[2], yy[3])
                    ve, vn = dyn.planar_velocity(yy[3], yy[2], wind)
                    return [ve, vn, dpsi, dvl]

                if t[j + 1] > t[j]:
                    span = (t[j], t[j + 1])
                    y_ll = solve_ivp(rhs_ll, span, y_ll, method="DOP853", rtol=o.rtol, atol=1e-12).y[:, -1]
                    ys = solve_ivp(rhs_pl, span, y_pl, method="DOP853", rtol=o.rtol, atol=o.atol,
                                   t_eval=np.linspace(*span, samples)).y
                    y_pl = ys[:, -1]
                    out["vl_max"][j + 1] = ys[3].max()
                e, nn = to_planar(math.degrees(y_ll[0]), math.degrees(y_ll[1]))
                out["east_ll"][j + 1], out["north_ll"][j + 1] = float(e), float(nn)
                out["east_pl"][j + 1], out["north_pl"][j + 1] = y_pl[0], y_pl[1]
                out["psi_pl"][j + 1], out["vl_pl"][j + 1] = y_pl[2], y_pl[3]
                out["alt"][j + 1] = h
        k = k_end
    return out


def verify(trajectory: Trajectory, obstacle_polygons: Sequence[shapely.Geometry], vehicle: Vehicle,
           limits: Limits, wind: Wind, options: VerifyOptions | None = None) -> Verification:
    """Verify a trajectory against obstacles, bounds and a re-simulation (see the module docstring)."""
    o = options or VerifyOptions()
    bounds = check_bounds(trajectory, vehicle, limits, wind, o)
    clearance, n_in = check_obstacles(trajectory, obstacle_polygons, o.obstacle_tol_m)
    sim = resimulate(trajectory, vehicle, wind, o)
    bounds = bounds + check_between_points(trajectory, sim, limits, o)
    d_ll = np.hypot(sim["east_ll"] - trajectory.east_m, sim["north_ll"] - trajectory.north_m)
    d_pl = np.hypot(sim["east_pl"] - trajectory.east_m, sim["north_pl"] - trajectory.north_m)
    d_alt = np.abs(sim["alt"] - trajectory.alt_m)
    drift = float(np.nanmax(d_ll)) if np.any(np.isfinite(d_ll)) else 0.0
    drift_pl = float(np.nanmax(d_pl)) if np.any(np.isfinite(d_pl)) else 0.0
    drift_alt = float(np.nanmax(d_alt)) if np.any(np.isfinite(d_alt)) else 0.0
    s = trajectory.cruise_slice()
    final = float(d_ll[s.stop - 1]) if np.isfinite(d_ll[s.stop - 1]) else float("nan")
    failures = []
    if n_in:
        failures.append(f"cruise path enters {n_in} obstacle(s)")
    for b in bounds:
        if not b.ok:
            failures.append(f"{b.name} violated by {b.max_violation:.4g} {b.unit} (tolerance {b.tolerance:.3g})")
    xy = trajectory.cruise_xy()
    cruise_len = float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))
    allowed = max(o.max_drift_m, o.max_drift_fraction * cruise_len)
    if not drift <= allowed:
        failures.append(f"lat/lon re-simulation drifts {drift:.1f} m (> {allowed:.1f} m)")
    if not drift_pl <= allowed:
        failures.append(f"planar re-simulation drifts {drift_pl:.1f} m (> {allowed:.1f} m)")
    if not drift_alt <= o.max_alt_drift_m:
        failures.append(f"altitude re-simulation drifts {drift_alt:.2f} m (> {o.max_alt_drift_m:g} m)")
    return Verification(not failures, tuple(failures), clearance, n_in > 0, n_in, bounds, drift, drift_pl,
                        drift_alt, final, allowed)
