"""The free space of a cruise corridor: is the destination reachable at all, and if not, why.

The planner works in the *polygonal* free space: the corridor rectangle minus the obstacles of
:func:`uamlit.data.obstacles.obstacles_at_altitude`, whose lateral buffers are polygons with ``q`` segments
per quarter circle drawn at ``L / cos(pi / 4q)`` so that they *contain* the exact round buffer of
``L = 25 m`` (by up to ``L (1 / cos(pi / 4q) - 1)``, 0.49 m at ``q = 4``, at the buffer's vertices). The
*exact* free space is the corridor minus the footprints' exact ``L`` buffers. It is computed here with
the same function at ``q = 64`` (:data:`EXACT_QUAD_SEGS`): that polygon still contains the round buffer
and exceeds it by at most 1.9 mm, so "connected in the exact free space" below is never claimed for a
passage that does not exist, and only passages narrower than ~4 mm can be missed.

Three questions, all answered on the free space itself (one ``union`` and one ``difference`` of
shapely polygons, 15-50 ms on the densest Manhattan corridor):

1. *Connected* (:func:`connects`): the origin and the destination lie in the same part of the free
   space.
2. *Enclosed* (:class:`Pocket`): when the exact free space does not join them, the part holding the
   endpoint is a pocket; its area, the buildings bounding it, and whether it reaches the corridor's
   edge (then the corridor, not the buildings, closes it) are reported.
3. *Freed at* (:func:`lowest_freeing_altitude`): a building is an obstacle at cruise altitude ``h``
   when ``top + L_v > h`` (``L_v = 50 m``), so raising the cruise only removes obstacles and
   connectivity is monotone in ``h``. The altitudes at which the obstacle set changes are the values
   ``top + L_v`` of the corridor's obstacles; the lowest of them (rounded up to a whole metre, not
   above ``h_max = 1225 m``) at which the polygonal free space joins the endpoints is found by
   bisection, each probe a full :func:`uamlit.data.obstacles.obstacles_at_altitude` plus a connectivity test.

When the polygonal free space is disconnected but the exact one is not, the endpoints are joined only
through a passage narrower than the polygonal buffers allow. Its width is measured as the diameter of
the largest disc that can travel from one endpoint to the other (bisection on an extra buffer ``e``
of the exact obstacles: connected at ``e`` iff a disc of radius ``e`` passes), to 1 mm.

:func:`check_endpoints` runs these steps (the cheap polygonal test first; the rest only when it fails)
and returns a :class:`FreeSpaceCheck` whose :attr:`~FreeSpaceCheck.message` is one line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Sequence

import numpy as np
import shapely
from numpy.typing import ArrayLike

if TYPE_CHECKING:  # pragma: no cover
    import geopandas as gpd

    from uamlit.data.geo import CorridorGeometry
    from uamlit.data.obstacles import ObstacleOptions, ObstacleSet
    from uamlit.params import Limits

__all__ = [
    "EXACT_QUAD_SEGS", "FreeSpaceCheck", "Pocket", "check_endpoints", "component", "connects",
    "format_latlon", "format_xy", "free_space", "lowest_freeing_altitude", "obstacle_options_of", "passage_width_m",
]

#: Segments per quarter circle of the buffers of the "exact" free space (within 1.9 mm of round).
EXACT_QUAD_SEGS = 64
#: Resolution of the passage-width bisection, m.
_WIDTH_TOL_M = 1e-3
#: A pocket reaching the corridor's edge is looked at again in a corridor this much wider on every side, m.
_WIDEN_M = 2000.0


def format_xy(xy: ArrayLike) -> str:
    """A planar point as ``(299814 E, 65177 N)`` (EPSG:32118, rounded metres)."""
    x, y = (float(v) for v in np.asarray(xy, float).reshape(2))
    return f"({x:.0f} E, {y:.0f} N)"


def format_latlon(xy: ArrayLike) -> str:
    """A planar EPSG:32118 point as ``lat,lon`` with 5 decimals."""
    from uamlit.data.geo import to_latlon

    x, y = (float(v) for v in np.asarray(xy, float).reshape(2))
    lat, lon = to_latlon(x, y)
    return f"{float(lat):.5f},{float(lon):.5f}"


def free_space(obstacles: Sequence[shapely.Geometry], bounds: shapely.Polygon) -> shapely.Geometry:
    """``bounds`` minus the union of ``obstacles`` (planar)."""
    obstacles = [g for g in obstacles if g is not None and not g.is_empty]
    return bounds.difference(shapely.union_all(obstacles)) if obstacles else bounds


def component(free: shapely.Geometry, xy: ArrayLike) -> shapely.Polygon | None:
    """The part of ``free`` that holds the point (boundary included), or ``None``."""
    pt = shapely.Point(np.asarray(xy, float).reshape(2))
    parts = shapely.get_parts(free)
    hit = np.flatnonzero(shapely.covers(parts, pt))
    return parts[hit[0]] if len(hit) else None


def connects(free: shapely.Geometry, a: ArrayLike, b: ArrayLike) -> bool:
    """Whether the points ``a`` and ``b`` lie in the same part of ``free``."""
    part = component(free, a)
    return part is not None and bool(part.covers(shapely.Point(np.asarray(b, float).reshape(2))))


@dataclass(frozen=True)
class Pocket:
    """The part of the exact free space holding an endpoint that the other endpoint is not in."""

    #: ``"origin"`` or ``"destination"``.
    endpoint: str
    xy: tuple[float, float]
    area_m2: float
    #: The pocket reaches the corridor's edge: the corridor rectangle, not only buildings, closes it.
    at_corridor_edge: bool
    #: Ids of the buildings whose buffers bound the pocket.
    building_ids: tuple[str, ...]
    #: When the pocket reaches the corridor's edge: the half-width of a wider corridor (same line,
    #: end margins widened alike) that was tested, and whether it joins the endpoints (``None``: not
    #: tested). When it does not, ``area_m2`` and ``building_ids`` are those of the pocket in it.
    wider_half_width_m: float | None = None
    wider_connects: bool | None = None

    @property
    def enclosed(self) -> bool:
        """Closed by buildings alone (not merely by the corridor's edge)."""
        return not self.at_corridor_edge or self.wider_connects is False


@dataclass(frozen=True)
class FreeSpaceCheck:
    """Whether the corridor's free space joins the two endpoints at one altitude, and why not."""

    altitude_m: float
    start: tuple[float, float]
    goal: tuple[float, float]
    #: Joined in the planner's (polygonal) free space.
    polygonal_connected: bool
    #: Joined in the exact free space (``None`` when not computed: the polygonal test passed, or no
    #: building data was given).
    exact_connected: bool | None = None
    #: The widest disc that passes, m, when only the exact free space joins the endpoints.
    passage_width_m: float | None = None
    #: The endpoint's pocket when the exact free space does not join them.
    pocket: Pocket | None = None
    #: Lowest cruise altitude (whole metres) whose polygonal free space joins the endpoints, if any up
    #: to ``max_altitude_m`` (``None``: none, or not computed).
    freeing_altitude_m: float | None = None
    max_altitude_m: float = 1225.0
    half_width_m: float = 0.0

    @property
    def ok(self) -> bool:
        return self.polygonal_connected

    @property
    def message(self) -> str | None:
        """One line saying why the endpoints cannot be joined (``None`` when they can)."""
        if self.ok:
            return None
        h = f"{self.altitude_m:g} m"
        if self.freeing_altitude_m is not None:
            higher = f"the lowest cruise altitude that frees it is {self.freeing_altitude_m:.0f} m"
        else:
            higher = f"no cruise altitude up to {self.max_altitude_m:g} m frees it"
        o, d = format_latlon(self.start), format_latlon(self.goal)
        if self.pocket is not None:
            p = self.pocket
            where = f"the {p.endpoint} {format_latlon(p.xy)}"
            if p.enclosed:
                return f"{where} is enclosed by buildings at {h} (a free pocket of {p.area_m2:,.0f} m²); {higher}"
            other = "destination" if p.endpoint == "origin" else "origin"
            return (f"{where} is cut off from the {other} at {h} within the corridor of half-width "
                    f"{self.half_width_m:g} m (its free area of {p.area_m2:,.0f} m² is closed by buildings and "
                    f"the corridor's edge; the corridor {_WIDEN_M:,.0f} m wider on every side joins them): "
                    f"widen the corridor or fly higher; in this corridor {higher}")
        if self.exact_connected:
            w = "" if self.passage_width_m is None else f" {self.passage_width_m:.2f} m wide"
            return (f"the origin {o} and the destination {d} are joined at {h} only through a passage{w} "
                    f"between the buildings' exact 25 m buffers, which the planner's polygonal buffers "
                    f"close: the planner cannot use it; {higher.replace('frees it', 'joins them')}")
        return (f"the free space of the corridor does not join the origin {o} to the destination {d} at {h}; "
                f"{higher.replace('frees it', 'joins them')}")


def obstacle_options_of(obstacles: "ObstacleSet") -> "ObstacleOptions":
    """The obstacle options an :class:`ObstacleSet` was most likely built with (buildings of unknown
    height are obstacles exactly when some obstacle has no finite top)."""
    from uamlit.data.obstacles import ObstacleOptions

    tops = obstacles.gdf["top_amsl_m"].to_numpy(float)
    return ObstacleOptions(unknown_height="obstacle" if (~np.isfinite(tops)).any() else "exclude")


def _free_at(buildings: "gpd.GeoDataFrame", corridor: "CorridorGeometry", altitude_m: float,
             limits: "Limits", options: "ObstacleOptions") -> tuple["ObstacleSet", shapely.Geometry]:
    from uamlit.data.obstacles import obstacles_at_altitude

    obs = obstacles_at_altitude(buildings, corridor, altitude_m, limits, options)
    return obs, free_space(obs.polygons, corridor.polygon)


def passage_width_m(buildings: "gpd.GeoDataFrame", corridor: "CorridorGeometry", altitude_m: float,
                    limits: "Limits", options: "ObstacleOptions", upper_m: float) -> float | None:
    """Diameter of the widest disc that travels from the corridor's start to its goal in the exact
    free space, m, searched in ``[0, upper_m]`` to 1 mm; ``None`` if the exact free space does not join
    them."""
    exact = replace(options, buffer_quad_segs=EXACT_QUAD_SEGS)
    start, goal = corridor.start, corridor.goal

    def passes(extra: float) -> bool:
        lim = replace(limits, lateral_buffer_m=limits.lateral_buffer_m + extra)
        return connects(_free_at(buildings, corridor, altitude_m, lim, exact)[1], start, goal)

    if not passes(0.0):
        return None
    lo, hi = 0.0, float(upper_m)
    if passes(hi):
        return 2 * hi
    while hi - lo > _WIDTH_TOL_M / 2:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if passes(mid) else (lo, mid)
    return 2 * lo


def lowest_freeing_altitude(buildings: "gpd.GeoDataFrame", corridor: "CorridorGeometry", altitude_m: float,
                            limits: "Limits", options: "ObstacleOptions") -> float | None:
    """The lowest cruise altitude above ``altitude_m`` (whole metres, at most ``limits.max_altitude_m``)
    at which the polygonal free space joins the corridor's start and goal and neither lies in an
    obstacle; ``None`` if there is none. Bisection over the altitudes where the obstacle set changes."""
    from uamlit.data.obstacles import obstacles_at_altitude

    obs = obstacles_at_altitude(buildings, corridor, altitude_m, limits, options)
    tops = obs.gdf["top_amsl_m"].to_numpy(float)
    cand = np.unique(np.ceil(tops[np.isfinite(tops)] + limits.vertical_buffer_m))
    cand = cand[(cand > altitude_m) & (cand <= limits.max_altitude_m)]
    if not len(cand):
        return None

    def frees(h: float) -> bool:
        o, free = _free_at(buildings, corridor, h, limits, options)
        return not o.contains_point(corridor.start) and not o.contains_point(corridor.goal) and connects(
            free, corridor.start, corridor.goal)

    if not frees(float(cand[-1])):
        return None
    lo, hi = -1, len(cand) - 1  # frees(cand[hi]) holds; lo is below every candidate tried false
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if frees(float(cand[mid])):
            hi = mid
        else:
            lo = mid
    return float(cand[hi])


def _pocket(free: shapely.Geometry, obstacles: "ObstacleSet", corridor: "CorridorGeometry") -> Pocket | None:
    """The smaller of the endpoints' parts of ``free`` when they differ (``None`` when they do not)."""
    parts = []
    for name, xy, other in (("origin", corridor.start, corridor.goal), ("destination", corridor.goal, corridor.start)):
        part = component(free, xy)
        if part is not None and part.covers(shapely.Point(other)):
            return None
        parts.append((0.0 if part is None else float(part.area), name, xy, part))
    area, name, xy, part = min(parts, key=lambda t: t[0])
    xy = (float(xy[0]), float(xy[1]))
    if part is None:
        return Pocket(name, xy, 0.0, False, ())
    at_edge = bool(part.exterior.distance(corridor.polygon.exterior) <= 1e-6)
    near = shapely.dwithin(obstacles.gdf.geometry.values, part, 1e-3)
    return Pocket(name, xy, area, at_edge, tuple(str(i) for i in obstacles.gdf["id"].values[near]))


def _diagnose_pocket(buildings: "gpd.GeoDataFrame", corridor: "CorridorGeometry", altitude_m: float,
                     limits: "Limits", options: "ObstacleOptions") -> Pocket | None:
    """The endpoint's pocket in the exact free space; one reaching the corridor's edge is looked at again
    in a corridor :data:`_WIDEN_M` wider on every side."""
    from uamlit.data.geo import CorridorGeometry

    obs, free = _free_at(buildings, corridor, altitude_m, limits, options)
    pocket = _pocket(free, obs, corridor)
    if pocket is None or not pocket.at_corridor_edge:
        return pocket
    wide = CorridorGeometry(corridor.start, corridor.goal, corridor.half_width_m + _WIDEN_M,
                            corridor.end_margin_m + _WIDEN_M)
    wobs, wfree = _free_at(buildings, wide, altitude_m, limits, options)
    wpocket = _pocket(wfree, wobs, wide)
    if wpocket is None:
        return replace(pocket, wider_half_width_m=wide.half_width_m, wider_connects=True)
    return replace(wpocket, at_corridor_edge=True, wider_half_width_m=wide.half_width_m,
                   wider_connects=False) if wpocket.at_corridor_edge else wpocket


def check_endpoints(obstacles: "ObstacleSet", buildings: "gpd.GeoDataFrame | None" = None,
                    limits: "Limits | None" = None) -> FreeSpaceCheck:
    """Whether the corridor's free space joins its start and goal at the obstacles' altitude.

    ``obstacles`` are the planner's (:func:`uamlit.data.obstacles.obstacles_at_altitude`); ``buildings`` (the
    whole frame, EPSG:4326) allows the exact free space, the pocket and the freeing altitude to be
    computed when the polygonal test fails. See the module docstring.
    """
    from uamlit.params import Limits

    limits = limits or Limits()
    corridor, h = obstacles.corridor, obstacles.altitude_m
    base = FreeSpaceCheck(h, corridor.start, corridor.goal, True, max_altitude_m=limits.max_altitude_m,
                          half_width_m=corridor.half_width_m)
    if connects(free_space(obstacles.polygons, corridor.polygon), corridor.start, corridor.goal):
        return base
    if buildings is None:
        return replace(base, polygonal_connected=False)
    options = obstacle_options_of(obstacles)
    exact_options = replace(options, buffer_quad_segs=EXACT_QUAD_SEGS)
    pocket = _diagnose_pocket(buildings, corridor, h, limits, exact_options)
    width = None
    if pocket is None:
        q = options.buffer_quad_segs
        excess = limits.lateral_buffer_m * (1 / math.cos(math.pi / (4 * q)) - 1)
        width = passage_width_m(buildings, corridor, h, limits, options, excess)
    return replace(base, polygonal_connected=False, exact_connected=pocket is None, passage_width_m=width,
                   pocket=pocket, freeing_altitude_m=lowest_freeing_altitude(buildings, corridor, h, limits, options))


def channel_path(free: shapely.Geometry, a: ArrayLike, b: ArrayLike) -> np.ndarray | None:
    """A polyline from ``a`` to ``b`` that lies in ``free`` and keeps to the middle of its passages, or
    ``None`` when no part of ``free`` holds both points.

    The part holding them is split into its constrained Delaunay triangles (GEOS, no Steiner points);
    the shortest route through the triangles' adjacency graph (weights: centroid to shared-edge midpoint
    to centroid) gives the polyline ``a``, centroid, edge midpoint, centroid, ..., ``b``. Every piece of it
    joins two points of one (convex) triangle, so the polyline lies in the free space, and its interior
    points are strictly free: a usable line of IRIS seeds through the narrowest passage.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    a = np.asarray(a, float).reshape(2)
    b = np.asarray(b, float).reshape(2)
    part = component(free, a)
    if part is None or not part.covers(shapely.Point(b)):
        return None
    tris = shapely.get_parts(shapely.constrained_delaunay_triangles(part))
    xy = shapely.get_coordinates(tris).reshape(-1, 4, 2)[:, :3]
    keep = shapely.area(tris) > 0
    tris, xy = tris[keep], xy[keep]
    tree = shapely.STRtree(tris)
    ends = []
    for p in (a, b):
        hit = tree.query(shapely.Point(p), predicate="covered_by")
        if not len(hit):
            return None
        ends.append(int(np.min(hit)))
    if ends[0] == ends[1]:
        return np.stack([a, b])
    cent = xy.mean(axis=1)
    owner: dict[tuple, int] = {}
    ei, ej, mids = [], [], []
    for t in range(len(xy)):
        for k in range(3):
            u, v = tuple(xy[t, k]), tuple(xy[t, (k + 1) % 3])
            key = (u, v) if u < v else (v, u)
            if key in owner:
                ei.append(owner[key])
                ej.append(t)
                mids.append(0.5 * (np.asarray(u) + np.asarray(v)))
            else:
                owner[key] = t
    ei_a, ej_a = np.asarray(ei), np.asarray(ej)
    mid = np.asarray(mids).reshape(-1, 2)
    w = np.hypot(*(cent[ei_a] - mid).T) + np.hypot(*(mid - cent[ej_a]).T) + 1e-9
    n = len(xy)
    g = coo_matrix((np.r_[w, w], (np.r_[ei_a, ej_a], np.r_[ej_a, ei_a])), shape=(n, n)).tocsr()
    dist, pred = dijkstra(g, indices=ends[0], return_predecessors=True)
    if not np.isfinite(dist[ends[1]]):
        return None
    order = [ends[1]]
    while order[-1] != ends[0]:
        order.append(int(pred[order[-1]]))
    order.reverse()
    edge_mid = {(int(i), int(j)): m for i, j, m in zip(ei_a, ej_a, mid)}
    edge_mid.update({(j, i): m for (i, j), m in list(edge_mid.items())})
    pts = [a, cent[order[0]]]
    for t0, t1 in zip(order[:-1], order[1:]):
        pts += [edge_mid[(t0, t1)], cent[t1]]
    pts.append(b)
    return np.asarray(pts)
