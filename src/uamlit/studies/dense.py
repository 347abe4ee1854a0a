"""Dense routes: tower-side origins in the districts where air taxis would actually fly.

Table III's origins lie in open neighbourhoods; the vertiports that matter are beside Manhattan's
towers. :func:`tower_side_points` picks, deterministically, free points at a cruise altitude that lie
close to the buffered footprints of a district (within ``max_clearance_m`` of a buffer, so that the
first metres of every flight already thread between obstacles), spread over the district by
farthest-point sampling from the point nearest its centre. :func:`dense_scenarios` turns the first
of them that the planner accepts (not enclosed by buildings, not cut off from the route) into flights to
JFK (the destination of Table III), the routes of ``benchmarks/bench_dense.py`` and of
:func:`dense_table` (the committed ``data/results/dense.csv`` that chapters 4 and 5 read).

:func:`dense_table` plans every route by GCS-OCP as ``uamlit plan`` does and asks which side of each
gap is loose: the global bound's gap is split at the chosen candidate's own bound (the regions' least
time, :func:`uamlit.trajectory.algorithm1.candidate_bounds_s`, or the global bound where that is higher:
on open routes the displacement in the wind binds, which the candidate bound leaves out) into the part between the global bound and
the candidate bound (the homotopy and the regions: what the best path through the candidate's regions
gives up against the visibility-graph path in the exact free space) and the part between the candidate
bound and the flight (what the candidate bound leaves out: the turns, which the bank and roll-rate limits
make 1.4 km wide at V_l,max); and the flight is re-solved on the same candidate at twice the N_cr and from
another initial guess (70 % instead of 90 % of V_l,max), so that a flight that a finer or other start
beats by more than the tolerance would show.

The districts are circles around a named centre (:data:`DENSE_DISTRICTS`); the points are on a
``spacing_m`` grid of EPSG:32118 metres, so the same building file gives the same origins on any
machine. A point is *free* when its exact clearance to every raw footprint that is an obstacle at the
altitude (:func:`uamlit.data.obstacles.footprints_at_altitude`) exceeds the lateral buffer. Whether it
is joined to the destination through the free space is the planner's check (an enclosed origin is a
planning error with its reason; at 136 m about half of Midtown's tower-side points are enclosed).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Callable, Sequence

import numpy as np
import pandas as pd
import shapely
from numpy.typing import NDArray

from uamlit.data.geo import to_latlon, to_planar
from uamlit.data.obstacles import FootprintSet, footprints_at_altitude
from uamlit.data.scenarios import Scenario


@dataclass(frozen=True)
class District:
    """A circle of the city: its name, centre (degrees) and radius (m)."""

    name: str
    lat: float
    lon: float
    radius_m: float


#: The dense districts of the benchmark: Lower Manhattan (the Financial District, around Wall Street),
#: Midtown (around Bryant Park, between the Empire State and the Rockefeller Center towers) and
#: Downtown Brooklyn (around Borough Hall).
DENSE_DISTRICTS: tuple[District, ...] = (
    District("Lower Manhattan", 40.7074, -74.0104, 600.0),
    District("Midtown", 40.7536, -73.9832, 900.0),
    District("Downtown Brooklyn", 40.6928, -73.9903, 600.0),
)


def clearances_m(points_xy: NDArray[np.float64], footprints: FootprintSet) -> NDArray[np.float64]:
    """The exact clearance of every point (EPSG:32118, shape (n, 2)) to the buffered footprints: the
    distance to the nearest raw footprint minus the lateral buffer, m (< 0 inside a buffer; ``inf``
    without footprints)."""
    pts = np.asarray(points_xy, float).reshape(-1, 2)
    if len(footprints) == 0:
        return np.full(len(pts), np.inf)
    geoms = shapely.points(pts)
    idx = footprints.tree.query_nearest(geoms, return_distance=False, all_matches=False)
    d = shapely.distance(geoms[idx[0]], footprints.geometries[idx[1]])
    out = np.full(len(pts), np.inf)
    np.minimum.at(out, idx[0], d)
    return out - footprints.lateral_buffer_m


def _spread(points: NDArray[np.float64], centre: NDArray[np.float64], n: int) -> list[int]:
    """Farthest-point sampling: the point nearest ``centre`` first, then each time the point farthest
    from those chosen (ties by index), ``n`` in all (or every point)."""
    if len(points) == 0:
        return []
    chosen = [int(np.argmin(np.linalg.norm(points - centre, axis=1)))]
    dist = np.linalg.norm(points - points[chosen[0]], axis=1)
    while len(chosen) < min(n, len(points)):
        k = int(np.argmax(dist))
        chosen.append(k)
        dist = np.minimum(dist, np.linalg.norm(points - points[k], axis=1))
    return chosen


def tower_side_points(footprints: FootprintSet, district: District, n: int | None = 4, max_clearance_m: float = 60.0,
                      spacing_m: float = 25.0) -> list[tuple[float, float, float]]:
    """``n`` (None: all) free points of ``district`` within ``max_clearance_m`` of a buffered footprint
    (clearance in ``(0, max_clearance_m]``), spread over it, in the order of the farthest-point sampling:
    ``(lat, lon, clearance_m)`` each. Fewer when the district has fewer."""
    cx, cy = (float(v) for v in to_planar(district.lat, district.lon))
    r = district.radius_m
    ticks = np.arange(-r, r + spacing_m / 2, spacing_m)
    gx, gy = np.meshgrid(cx + ticks, cy + ticks)
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    pts = pts[np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) <= r]
    c = clearances_m(pts, footprints)
    keep = (c > 0.0) & (c <= max_clearance_m)
    pts, c = pts[keep], c[keep]
    out = []
    for k in _spread(pts, np.array([cx, cy]), len(pts) if n is None else n):
        lat, lon = to_latlon(pts[k, 0], pts[k, 1])
        out.append((float(lat), float(lon), float(c[k])))
    return out


def dense_scenarios(buildings, altitude_m: float = 136.0, per_district: int = 4,
                    districts: tuple[District, ...] = DENSE_DISTRICTS, max_clearance_m: float = 60.0,
                    flyable_only: bool = True, max_tries: int = 40) -> list[Scenario]:
    """Flights to JFK at ``altitude_m`` from ``per_district`` tower-side origins of every district
    (:func:`tower_side_points`, in their sampling order), named ``"<district> (a)"``, ``"(b)"``, ... and
    with ids ``dense-<k>``. With ``flyable_only`` an origin is kept only when the planner's first stage
    accepts the flight (:func:`uamlit.pipeline.prepare`: not enclosed by buildings at the altitude, not cut
    off from the destination within the corridor), trying at most ``max_tries`` points per district.
    The origins' ground elevation is 0 m (no terrain model is embedded; it moves only the vertical
    phases, which both the flights and their bounds climb alike)."""
    from uamlit.pipeline import PlanningError, prepare

    fp = footprints_at_altitude(buildings, altitude_m)
    out: list[Scenario] = []
    for d in districts:
        kept = 0
        for lat, lon, _ in tower_side_points(fp, d, max_tries if flyable_only else per_district, max_clearance_m):
            if kept == per_district:
                break
            s = Scenario(lat, lon, altitude_m, origin_id=f"dense-{len(out) + 1}",
                         name=f"{d.name} ({chr(ord('a') + kept)})")
            if flyable_only:
                try:
                    prepare(s, buildings)
                except PlanningError:
                    continue
            out.append(s)
            kept += 1
    return out


def _flight_checks(result, config) -> dict:
    """The flight side of a dense route: the chosen candidate re-solved at twice its N_cr and from the
    slower guess, each verified as flown; the fastest verified of them and how much it beats the flight."""
    from uamlit.pipeline import ocp_problem
    from uamlit.trajectory.ocp import solve_gcs_ocp

    cand, regions, n_cruise = result.chosen_candidate, result.chosen_regions, result.chosen_n_cruise
    problem = ocp_problem(result.prepared)
    base = config.ocp_options()
    out, best = {}, result.flight_time_s
    for name, n, opts in (("finer", 2 * n_cruise, base),
                          ("other_guess", n_cruise, replace(base, guess=replace(base.guess, speed_fraction=0.7)))):
        r = solve_gcs_ocp(problem, regions, cand.path, n, opts)
        ok = r.trajectory is not None and result.prepared.verify(r.trajectory).passed
        out[f"{name}_s"] = float(r.flight_time_s) if ok else None
        if ok:
            best = min(best, float(r.flight_time_s))
    out["flight_slack_pct"] = 100.0 * (result.flight_time_s - best) / result.flight_time_s
    return out


def dense_table(buildings, scenarios: Sequence[Scenario] | None = None, config=None, check_flights: bool = True,
                progress: Callable[[str], None] | None = None) -> pd.DataFrame:
    """Per dense route (default :func:`dense_scenarios`): GCS-OCP's status and reason (a route the planner
    cannot fly is a row with its one-line reason), stop, solves, flight time, global bound and gap, run
    time, the most IPOPT iterations a converged solve took (``iterations_max``, against the GCS-OCP budget
    :data:`uamlit.pipeline.GCS_OCP_MAX_ITERATIONS`); the gap split at the chosen candidate's bound (``bound_side_pct``: global bound to candidate
    bound; ``flight_side_pct``: candidate bound to the flight, both in % of the global bound); and, with
    ``check_flights``, the flight side (:func:`_flight_checks`; ``flight_slack_pct``: how much the fastest
    verified re-solve beats the flight, %). See the module docstring."""
    from uamlit.pipeline import PlanConfig, PlanningError, ocp_problem, plan
    from uamlit.trajectory.algorithm1 import candidate_bounds_s

    config = config or PlanConfig()
    scenarios = dense_scenarios(buildings) if scenarios is None else scenarios
    rows = []
    for s in scenarios:
        base = {"origin": s.origin_id, "route": s.name, "origin_lat": s.origin_lat, "origin_lon": s.origin_lon,
                "altitude_m": s.altitude_m}
        t0 = time.perf_counter()
        try:
            r = plan(s, buildings, "gcs-ocp", config)
        except PlanningError as e:
            rows.append({**base, "status": "not flyable", "status_reason": str(e),
                         "runtime_s": time.perf_counter() - t0})
            if progress:
                progress(f"{s.origin_id} {s.name}: not flyable: {e}")
            continue
        row = {**base, **{k: r.row()[k] for k in ("status", "status_reason", "stop_reason", "n_solves",
                                                  "n_obstacles", "n_regions", "flight_time_s", "lower_bound_s",
                                                  "gap_pct", "runtime_s")}}
        converged = [rec.iterations for rec in (r.ocp.records if r.ocp is not None else ()) if rec.converged]
        row["iterations_max"] = max(converged) if converged else None   # of a converged solve: the budget's need
        if r.trajectory is not None:
            lb = float(r.lower_bound_s)
            # no flight through the candidate's regions beats its own bound, nor the global one
            b_c = max(candidate_bounds_s(ocp_problem(r.prepared), [r.chosen_candidate])[0], lb)
            row.update(best_solve=r.ocp.best_label, candidate_bound_s=b_c,
                       bound_side_pct=100.0 * (b_c - lb) / lb,
                       flight_side_pct=100.0 * (r.flight_time_s - b_c) / lb)
            if check_flights:
                row.update(_flight_checks(r, config))
        rows.append(row)
        if progress:
            progress(f"{s.origin_id} {s.name}: {row['status']} {row.get('gap_pct')} % in {row['runtime_s']:.0f} s")
    return pd.DataFrame(rows)
