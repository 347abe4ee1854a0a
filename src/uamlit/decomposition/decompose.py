"""The corridor's decomposition (:func:`decompose`, paper Section III-A, ``GetConvexPolygons``): seeds, priority
seeds, filtering, gap filling and joining the start to the goal.

*Priority seeds* (the pipeline passes the start and the goal of cruise) are grown first, then the seeds of
:meth:`uamlit.data.geo.CorridorGeometry.seed_grid` (centre line first), each into one IRIS region
(:func:`uamlit.decomposition.growth.grow_region`). A seed inside or on an obstacle, or inside a region already
grown, is skipped. Because IRIS keeps its seed, every free priority seed lies in a region, however close it is
to an obstacle (the first separating lines are tangent to level sets of the initial disc centred at the seed,
so the seed is on their near side). Afterwards a region is discarded if all its vertices lie in another region
(within ``containment_tol_m``) or if it is a near-duplicate of a region kept earlier:
``area(P xor Q) <= duplicate_tol * max(area P, area Q)``; a priority seed's region is kept whenever no other
kept region holds the seed. When the coverage ``area(union of regions) / area(corridor minus obstacles)`` is below
``target_coverage``, a gap-filling pass adds seeds at the centres of the maximum inscribed circles of the
largest uncovered free components and grows regions from them (rounds of ``gap_seeds_per_round`` seeds, at
most ``max_gap_rounds`` rounds).

*Joining the start to the goal.* Grid seeds every 141 m can miss a passage between towers narrower than the
grid, and a pocket around an endpoint may touch the rest only through thin overlaps. So when the kept regions'
overlap graph (regions joined when they overlap by more than ``connect_overlap_m2``, 1 m², in an overlap
holding a disc of radius ``connect_overlap_radius_m``, 2.5 m, as in :mod:`uamlit.planning.gcs`: the OCP
keeps 2 m inside every region) does not join the first and the last priority seed, a path between them
through the free space is sampled every ``connect_step_m`` (20 m) and regions are grown from every sample no region
holds and from the midpoint of every pair of consecutive samples whose regions lie in different components.
The path is :func:`uamlit.data.freespace.channel_path`: the shortest route through the constrained Delaunay
triangles of the free part holding both endpoints, via the triangles' centroids and the midpoints of their
shared edges. It lies in the free space and keeps to the middle of narrow passages (good IRIS seeds); the
exact shortest path (:func:`uamlit.decomposition.visibility.shortest_path`) hugs obstacle corners, so its
points cannot be seeds, and took 8-90 s on Manhattan corridors (a lazy visibility graph over thousands of
buffer vertices) against ~50 ms for the triangulation. This repeats with half the spacing (at most
``max_connect_rounds`` rounds) until the graph joins them or the path's samples give nothing new. If no path
exists the polygonal free space itself is disconnected; :mod:`uamlit.data.freespace` says why. Nothing of this
runs when the grid regions already join the endpoints, so the common case costs one overlap test. Everything
is deterministic.

IRIS grows towards the largest ellipse, so a seed in a passage between two open areas gives one of the
open areas' regions again, joined to the other only through a sliver. When the seeding rounds leave the
endpoints apart, :func:`_bridge` lays free rectangles along a path through the free space eroded by
``1.2 r`` across every such passage (the synthetic courtyard of ``tests/test_freespace.py``, a 25 m gap
that IRIS's regions met in a 4.8 m sliver; at 136 m Hudson Yards, 3.1 m, and four tower-side origins in
Lower Manhattan and Midtown). A passage too narrow even for them (the free space's widest way below
``2.4 r`` = 6 m) is named by :func:`uamlit.pipeline.decompose_regions` in one line.
"""

from __future__ import annotations

import math
import time
from typing import Callable, Sequence

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from uamlit.data.freespace import channel_path
from uamlit.data.geo import CorridorGeometry
from uamlit.decomposition.growth import IrisOptions, grow_region
from uamlit.decomposition.pieces import ConvexPieces
from uamlit.decomposition.regions import Region, overlaps_joining
from uamlit.decomposition.sets import Decomposition
from uamlit.margins import CONTAIN_TOL_M, LENGTH_TIE_M

__all__ = ["decompose", "endpoints_joined"]

FloatArray = NDArray[np.float64]


# ----------------------------------------------------------------------------------------------------
# Regions as point sets: containment, filtering, overlap components
# ----------------------------------------------------------------------------------------------------


def _covers(region: Region, pts: FloatArray, tol: float = LENGTH_TIE_M) -> NDArray[np.bool_]:
    """Whether points lie in the region, within ``tol`` (a point on its edge is inside)."""
    return np.all(pts @ region.A.T <= region.b + tol, axis=1)


def _filter_regions(regions: list[Region], options: IrisOptions) -> list[int]:
    """Indices of the regions kept: not inside another region and not a near-duplicate of a kept one."""
    n = len(regions)
    if n == 0:
        return []
    polys = [r.polygon for r in regions]
    areas = np.array([p.area for p in polys])
    bounds = np.array([p.bounds for p in polys])
    tree = shapely.STRtree(polys)
    tol = options.containment_tol_m
    dropped = np.zeros(n, bool)
    # contained in another region: vertex test (exact, with tolerance); of two mutually contained
    # regions (equal polygons) only the later one is dropped
    for i in range(n):
        cand = tree.query(polys[i])
        for j in cand:
            if j == i or dropped[j]:
                continue
            if np.any(bounds[i, :2] < bounds[j, :2] - tol) or np.any(bounds[i, 2:] > bounds[j, 2:] + tol):
                continue
            if np.all(_covers(regions[j], regions[i].vertices, tol)):
                mutual = np.all(_covers(regions[i], regions[j].vertices, tol))
                if not mutual or j < i:
                    dropped[i] = True
                    break
    # near-duplicates of an earlier kept region
    kept: list[int] = []
    for i in range(n):
        if dropped[i]:
            continue
        dup = False
        for j in tree.query(polys[i]):
            if j >= i or dropped[j]:
                continue
            big = max(areas[i], areas[j])
            if abs(areas[i] - areas[j]) > options.duplicate_tol * big:
                continue
            if polys[i].symmetric_difference(polys[j]).area <= options.duplicate_tol * big:
                dup = True
                break
        if dup:
            dropped[i] = True
        else:
            kept.append(i)
    return kept


def _overlap_labels(regions: Sequence[Region], overlap_m2: float, radius_m: float = 0.0) -> NDArray[np.int64]:
    """Connected-component label of every region in the graph joining regions that overlap by more
    than ``overlap_m2`` in an overlap holding a disc of radius ``radius_m`` (:func:`overlaps_joining`)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = len(regions)
    if n == 0:
        return np.zeros(0, np.int64)
    polys = np.array([r.polygon for r in regions], dtype=object)
    a, b = shapely.STRtree(polys).query(polys, predicate="intersects")
    a, b = a[a < b], b[a < b]
    if len(a):
        ok = overlaps_joining(shapely.intersection(polys[a], polys[b]), overlap_m2, radius_m)
        a, b = a[ok], b[ok]
    adj = coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n))
    return connected_components(adj, directed=False)[1].astype(np.int64)


def _containing(regions: Sequence[Region], pts: FloatArray, tol: float = CONTAIN_TOL_M) -> NDArray[np.bool_]:
    """``(n_points, n_regions)``: whether each point lies in each region (``A x <= b + tol``)."""
    if not regions:
        return np.zeros((len(pts), 0), bool)
    return np.stack([_covers(r, pts, tol) for r in regions], axis=1)


def endpoints_joined(regions: Sequence[Region], a: ArrayLike, b: ArrayLike, overlap_m2: float = 1.0,
                     contain_tol_m: float = CONTAIN_TOL_M, radius_m: float = 0.0) -> bool:
    """Whether a chain of regions, consecutive ones overlapping by more than ``overlap_m2`` in overlaps
    holding a disc of radius ``radius_m``, leads from a region holding ``a`` to one holding ``b`` (the
    connectivity :func:`uamlit.planning.gcs.build_graph` needs)."""
    ends = np.asarray([a, b], float).reshape(2, 2)
    inside = _containing(regions, ends, contain_tol_m)
    labels = _overlap_labels(regions, overlap_m2, radius_m)
    return bool(set(labels[inside[0]]) & set(labels[inside[1]]))


def _polyline_samples(path: FloatArray, step: float) -> FloatArray:
    """Points along a polyline, its vertices included, consecutive ones at most ``step`` apart."""
    out = [path[:1]]
    for p, q in zip(path[:-1], path[1:]):
        k = max(1, math.ceil(float(np.hypot(*(q - p))) / step))
        out.append(p + np.linspace(0.0, 1.0, k + 1)[1:, None] * (q - p))
    return np.concatenate(out)


def _connect_seeds(regions: Sequence[Region], samples: FloatArray, overlap_m2: float,
                   radius_m: float = 0.0) -> FloatArray:
    """Seeds that may join the regions along a path sampled by ``samples``: every sample no region holds,
    and the midpoint of every pair of consecutive samples whose regions lie in different components."""
    inside = _containing(regions, samples)
    labels = _overlap_labels(regions, overlap_m2, radius_m)
    comps = [set(labels[row]) for row in inside]
    seeds = [samples[i] for i in range(len(samples)) if not comps[i]]
    seeds += [0.5 * (samples[i] + samples[i + 1]) for i in range(len(samples) - 1)
              if comps[i] and comps[i + 1] and not comps[i] & comps[i + 1]]
    return np.asarray(seeds, float).reshape(-1, 2)

# ----------------------------------------------------------------------------------------------------
# Growing regions over the free corridor
# ----------------------------------------------------------------------------------------------------


def _corridor_pieces(polys: Sequence[shapely.Polygon], corridor: CorridorGeometry) -> ConvexPieces:
    """The obstacles' convex pieces in the frame at the corridor's start, without the pieces entirely
    outside the corridor (they can never matter: the corridor lines cut them off)."""
    CA, Cb = corridor.halfspaces
    origin = np.asarray(corridor.start, float)
    pieces = ConvexPieces.from_polygons(polys, origin=origin)
    if pieces.n:
        cbl = Cb - CA @ origin
        vals = np.minimum.reduceat(pieces.vertices @ CA.T, pieces.start[:-1], axis=0)
        pieces = pieces.subset(~(vals >= cbl).any(axis=1))
    return pieces


class _Grower:
    """The free part of a corridor and the regions grown in it so far (in growth order, with times)."""

    def __init__(self, obstacles: Sequence[shapely.Polygon], corridor: CorridorGeometry,
                 options: IrisOptions) -> None:
        self.options = options
        self.polys = [p for g in obstacles for p in shapely.get_parts(g) if not p.is_empty]
        self.rect = corridor.polygon
        self.CA, self.Cb = corridor.halfspaces
        norms = np.linalg.norm(self.CA, axis=1)
        #: The corridor's rows with unit normals (the seeds' test is in metres).
        self.unit_rows = (self.CA / norms[:, None], self.Cb / norms)
        self.pieces = _corridor_pieces(self.polys, corridor)
        self.obst_tree = shapely.STRtree(self.polys)
        obst_union = shapely.union_all(self.polys) if self.polys else shapely.Polygon()
        self.free = self.rect.difference(obst_union)
        self.free_area = float(self.free.area)
        self.regions: list[Region] = []
        #: Growth time of each region, seconds.
        self.times: list[float] = []

    def usable(self, xy: FloatArray) -> NDArray[np.bool_]:
        """Whether seeds are in the corridor (within LENGTH_TIE_M: the grid's outer seeds lie on its edges)
        and touch no obstacle (shapely's test)."""
        pts = shapely.points(xy)
        A, b = self.unit_rows
        ok = np.all(np.asarray(xy, float) @ A.T <= b + LENGTH_TIE_M, axis=1)
        if self.polys:
            ok[np.unique(self.obst_tree.query(pts, predicate="intersects")[0])] = False
        return ok

    def grow(self, xy: FloatArray) -> Region | None:
        """Grow and keep a region from ``xy``; ``None`` when the seed touches an obstacle within rounding
        (shapely saw it just outside)."""
        ts = time.perf_counter()
        try:
            reg = grow_region(xy, self.pieces, self.CA, self.Cb, self.options, region_id=len(self.regions))
        except ValueError:
            return None
        self.times.append(time.perf_counter() - ts)
        self.regions.append(reg)
        return reg


def _grow_seeds(grower: _Grower, seed_xy: FloatArray, in_obst: NDArray[np.bool_], n_prio: int
                ) -> tuple[int, dict[int, int]]:
    """Grow a region from every seed in order, skipping the seeds in an obstacle (``in_obst``, updated
    when growing finds one) and those in a region already grown. Returns the number of grid seeds skipped
    as covered and the index of the region grown from each priority seed (the first ``n_prio``)."""
    covered = np.zeros(len(seed_xy), bool)
    n_covered = 0
    prio_region: dict[int, int] = {}
    for k in range(len(seed_xy)):
        if in_obst[k]:
            continue
        if covered[k]:
            n_covered += k >= n_prio
            continue
        reg = grower.grow(seed_xy[k])
        if reg is None:
            in_obst[k] = True
            continue
        if k < n_prio:
            prio_region[k] = len(grower.regions) - 1
        rest = slice(k + 1, None)
        covered[rest] |= _covers(reg, seed_xy[rest])
    return n_covered, prio_region


def _gap_seed(gap: shapely.Polygon) -> FloatArray:
    """The centre of the maximum inscribed circle of an uncovered free component (a point inside it when
    the centre falls outside)."""
    tol_c = max(0.01, 1e-3 * math.sqrt(gap.area))
    circle = shapely.maximum_inscribed_circle(gap, tol_c)
    xy = np.asarray(circle.coords[0], float)
    if not gap.contains(shapely.Point(xy)):
        xy = np.asarray(gap.representative_point().coords[0], float)
    return xy


def _fill_gaps(grower: _Grower) -> int:
    """Seed the largest uncovered free components until the coverage target is reached; returns the
    number of regions grown."""
    options = grower.options
    regions = grower.regions
    union = shapely.union_all([r.polygon for r in regions]) if regions else shapely.Polygon()
    n_gap = 0
    if options.target_coverage is None or grower.free_area <= 0:
        return n_gap
    for _ in range(options.max_gap_rounds):
        if union.area / grower.free_area >= options.target_coverage:
            break
        gaps = shapely.get_parts(grower.free.difference(union))
        gaps = [g for g in gaps if g.area >= options.min_gap_area_m2]
        if not gaps:
            break
        gaps.sort(key=lambda g: (-g.area, g.bounds))
        new_regions = []
        for gap in gaps[: options.gap_seeds_per_round]:
            xy = _gap_seed(gap)
            if not grower.usable(xy[None])[0] or any(_covers(r, xy[None])[0] for r in regions):
                continue
            reg = grower.grow(xy)
            if reg is None:
                continue
            new_regions.append(reg.polygon)
            n_gap += 1
        if not new_regions:
            break
        union = shapely.union_all([union, *new_regions])
    return n_gap


def _kept_regions(grower: _Grower, prio_region: dict[int, int], seed_xy: FloatArray) -> list[int]:
    """The filtered regions, plus any priority seed's own region when no kept region holds the seed (a
    near-duplicate may be dropped in favour of one that misses it). "Holds" is decided with the margin
    against the seed (inside by LENGTH_TIE_M), so that every later test, which admits CONTAIN_TOL_M, agrees."""
    regions = grower.regions
    kept = _filter_regions(regions, grower.options)
    for k, j in prio_region.items():
        if not any(_covers(regions[i], seed_xy[k:k + 1], -LENGTH_TIE_M)[0] for i in kept):
            kept.append(j)
    return sorted(kept)


def _grow_round(grower: _Grower, cand: FloatArray) -> int:
    """Grow regions from the seeds ``cand`` in order, skipping those held by a region grown in this
    round; returns the number grown."""
    regions = grower.regions
    grown_now = 0
    for xy in cand:
        if any(_covers(regions[i], xy[None])[0] for i in range(len(regions) - grown_now, len(regions))):
            continue
        grown_now += grower.grow(xy) is not None
    return grown_now


def _join_endpoints(grower: _Grower, a: FloatArray, b: FloatArray, ends_free: bool, kept: list[int],
                    refilter: Callable[[], list[int]]) -> tuple[list[int], bool, int]:
    """Join the start ``a`` to the goal ``b`` by seeding along a path through the free space (module
    docstring). ``kept`` are the regions kept so far and ``refilter`` keeps them anew; ``ends_free``
    says whether both endpoints are outside the obstacles. Returns the regions kept, whether the
    endpoints are joined and the number of path seeds grown."""
    options = grower.options
    regions = grower.regions
    ov, rad = options.connect_overlap_m2, options.connect_overlap_radius_m
    joined = endpoints_joined([regions[i] for i in kept], a, b, ov, radius_m=rad)
    path = None
    if not joined and ends_free:
        path = channel_path(grower.free, a, b)  # None: the polygonal free space does not join them
    step = options.connect_step_m
    n_path = 0
    for _ in range(options.max_connect_rounds if path is not None else 0):
        if joined:
            break
        cand = _connect_seeds([regions[i] for i in kept], _polyline_samples(path, step), ov, rad)
        cand = cand[grower.usable(cand)] if len(cand) else cand
        grown_now = _grow_round(grower, cand)
        n_path += grown_now
        step /= 2
        if grown_now == 0:
            continue
        kept = refilter()
        joined = endpoints_joined([regions[i] for i in kept], a, b, ov, radius_m=rad)
    if not joined and path is not None and rad > 0:
        added = _bridge(grower, [regions[i] for i in kept], a, b)
        if added:
            n_path += added
            kept = sorted(set(refilter()) | set(range(len(regions) - added, len(regions))))
            joined = endpoints_joined([regions[i] for i in kept], a, b, ov, radius_m=rad)
    return kept, joined, n_path


def _bridge(grower: _Grower, regions: Sequence[Region], a: FloatArray, b: FloatArray) -> int:
    """Bridge regions where the grown ones join only through overlaps too thin to hold a disc of radius
    ``r = connect_overlap_radius_m`` (IRIS grows towards the largest ellipse, so a seed in a narrow
    passage between two open areas gives one of the open areas' regions again). The path is
    :func:`uamlit.data.freespace.channel_path` through the free space eroded by ``1.2 r`` (so it keeps
    that clearance everywhere; none when the eroded space does not join ``a`` to ``b``: the passage is
    too narrow for any bridge). Along it (sampled every ``r``), every stretch between two points held with ``2 r`` to spare by regions of
    different components gets free rectangles centred on the path and aligned with it
    (:func:`_bridge_box`), a new one wherever the last one holds the next sample with less than ``2 r``
    to spare, so that consecutive ones overlap in discs of about their half-width. Returns the number of
    regions added."""
    opts = grower.options
    r = opts.connect_overlap_radius_m
    path = channel_path(grower.free.buffer(-1.2 * r), a, b)
    if path is None:
        return 0
    samples = _polyline_samples(path, r)
    labels = _overlap_labels(regions, opts.connect_overlap_m2, r)
    slack = np.stack([np.min(reg.b[None] - samples @ reg.A.T, axis=1) for reg in regions], axis=1)
    deep = [set(labels[row >= 2 * r]) for row in slack]
    stretches, last = [], None
    for i, comps in enumerate(deep):
        if not comps:
            continue
        if last is not None and not comps & deep[last]:
            stretches.append((last, i))
        last = i
    added = 0
    for i, j in stretches:
        box: Region | None = None
        for k in range(i, j + 1):
            if box is not None and np.min(box.b - box.A @ samples[k]) >= 2 * r:
                continue
            u = samples[min(k + 1, len(samples) - 1)] - samples[max(k - 1, 0)]
            box = _bridge_box(grower, samples[k], u / max(float(np.hypot(*u)), 1e-12), r)
            if box is not None:
                grower.regions.append(box)
                grower.times.append(0.0)
                added += 1
    return added


def _clearance(grower: _Grower, geom: shapely.Geometry) -> float:
    """Distance from ``geom`` to the nearest obstacle, m (inf without obstacles)."""
    if not grower.polys:
        return math.inf
    near = grower.obst_tree.query_nearest(geom)
    return float(min(shapely.distance(grower.polys[k], geom) for k in np.atleast_1d(near)))


def _bridge_box(grower: _Grower, centre: FloatArray, u: FloatArray, r: float) -> Region | None:
    """A free rectangle centred on ``centre`` along the unit direction ``u``, clipped to the corridor: half
    as wide as 0.9 times the clearance there (at most 40 m), and 4, 3, 2 or 1 times as long as wide,
    whichever is the longest free one; None where the half-width would be below ``r``."""
    w = min(0.9 * _clearance(grower, shapely.Point(*centre)), 40.0)
    if w < r:
        return None
    n = np.array([-u[1], u[0]])
    for f in (4.0, 3.0, 2.0, 1.0):
        a, b = centre - f * w * u, centre + f * w * u
        rect = shapely.Polygon([a - w * n, b - w * n, b + w * n, a + w * n]).intersection(grower.rect)
        if rect.area > 0 and (not grower.polys or not len(grower.obst_tree.query(rect, predicate="intersects"))):
            return Region.from_convex_polygon(len(grower.regions), rect).snapped()
    return None


# ----------------------------------------------------------------------------------------------------
# Decomposing a corridor
# ----------------------------------------------------------------------------------------------------


def decompose(
    obstacles: Sequence[shapely.Polygon],
    corridor: CorridorGeometry,
    options: IrisOptions = IrisOptions(),
    seeds: ArrayLike | None = None,
    priority_seeds: ArrayLike | None = None,
) -> Decomposition:
    """Cover the obstacle-free part of ``corridor`` with IRIS regions (paper Section III-A).

    ``obstacles`` are buffered planforms in EPSG:32118 metres (any shape; MultiPolygons are exploded).
    ``seeds`` default to ``corridor.seed_grid(options.spacing_m)``. ``priority_seeds`` (e.g. the start and
    the goal) are grown first, and each free one is guaranteed to lie in a kept region; with two or more
    of them and ``options.connect_priority_seeds`` the first and the last are joined through the exact
    shortest path when the free space allows. See the module docstring.
    """
    t0 = time.perf_counter()
    grower = _Grower(obstacles, corridor, options)
    prio_xy = (np.zeros((0, 2)) if priority_seeds is None else np.asarray(priority_seeds, float).reshape(-1, 2))
    grid_xy = (corridor.seed_grid(options.spacing_m) if seeds is None
               else np.asarray(seeds, float).reshape(-1, 2))
    seed_xy = np.concatenate([prio_xy, grid_xy])
    n_prio = len(prio_xy)
    in_obst = ~grower.usable(seed_xy)
    t1 = time.perf_counter()
    n_covered, prio_region = _grow_seeds(grower, seed_xy, in_obst, n_prio)
    t2 = time.perf_counter()
    n_gap = _fill_gaps(grower)
    t3 = time.perf_counter()

    def refilter() -> list[int]:
        return _kept_regions(grower, prio_region, seed_xy)

    kept = refilter()
    t4 = time.perf_counter()
    joined: bool | None = None
    n_path = 0
    if options.connect_priority_seeds and n_prio >= 2:
        ends_free = bool(not in_obst[0] and not in_obst[n_prio - 1])
        kept, joined, n_path = _join_endpoints(grower, prio_xy[0], prio_xy[-1], ends_free, kept, refilter)
    t5 = time.perf_counter() if joined is not None else t4

    regions = grower.regions
    final = [Region(i, r.A, r.b, r.seed, r.C, r.d, r.iterations, r.vertices)
             for i, r in enumerate(regions[k] for k in kept)]
    union = shapely.union_all([r.polygon for r in final]) if final else shapely.Polygon()
    covered_area = float(union.intersection(grower.rect).area)
    t6 = time.perf_counter()
    return Decomposition(
        regions=tuple(final), corridor=corridor, options=options, n_obstacles=len(grower.polys),
        n_pieces=grower.pieces.n, seeds_tried=len(grid_xy), seeds_used=len(regions),
        seeds_in_obstacle=int(in_obst[n_prio:].sum()), seeds_covered=n_covered, gap_seeds=n_gap,
        regions_discarded=len(regions) - len(kept), free_area_m2=grower.free_area, covered_area_m2=covered_area,
        prep_s=t1 - t0, growth_s=t2 - t1, gap_fill_s=t3 - t2, filtering_s=(t4 - t3) + (t6 - t5),
        region_times_s=tuple(grower.times[k] for k in kept), priority_seeds=len(prio_region), path_seeds=n_path,
        endpoints_connected=joined, connect_s=t5 - t4,
    )
