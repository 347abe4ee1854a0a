"""Dense routes: tower-side origins in the districts where air taxis would actually fly.

Table III's origins lie in open neighbourhoods; the vertiports that matter are beside Manhattan's
towers. :func:`tower_side_points` picks, deterministically, free points at a cruise altitude that lie
close to the buffered footprints of a district (within ``max_clearance_m`` of a buffer, so that the
first metres of every flight already thread between obstacles), spread over the district by
farthest-point sampling from the point nearest its centre. :func:`dense_scenarios` turns the first
of them that the planner accepts (not enclosed by buildings, not cut off from the route) into flights to
JFK (the destination of Table III), the routes of ``benchmarks/bench_dense.py``.

The districts are circles around a named centre (:data:`DENSE_DISTRICTS`); the points are on a
``spacing_m`` grid of EPSG:32118 metres, so the same building file gives the same origins on any
machine. A point is *free* when its exact clearance to every raw footprint that is an obstacle at the
altitude (:func:`uamlit.data.obstacles.footprints_at_altitude`) exceeds the lateral buffer. Whether it
is joined to the destination through the free space is the planner's check (an enclosed origin is a
planning error with its reason; at 136 m about half of Midtown's tower-side points are enclosed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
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
