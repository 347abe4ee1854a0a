r"""The graph of convex sets (:func:`build_graph`, ``CreateGcs``): the regions, their overlap edges
and the edge weights, with the travel time of one straight piece in wind (:func:`segment_time`).

Everything is planar (EPSG:32118 metres, x = east, y = north), the wind ``W`` is constant and the
vehicle flies at most at the horizontal airspeed ``V = V_l,max`` (50.4 m/s).

Travel time of one straight piece in wind
-----------------------------------------
A straight piece with ground displacement :math:`\Delta` flown in a constant wind :math:`W` at airspeed
at most :math:`V` (with :math:`|W| < V`) takes at least

.. math::  T(\Delta) = \min\{t \ge 0 : \|\Delta - W t\|_2 \le V t\}
           = \frac{-\Delta\cdot W + \sqrt{(\Delta\cdot W)^2 + (V^2-|W|^2)\,|\Delta|^2}}{V^2-|W|^2},

the air displacement :math:`\Delta - W t` must be covered at airspeed :math:`\le V`. Equivalently
:math:`T(\Delta) = |\Delta| / V_g(u)` with :math:`u = \Delta/|\Delta|` and the *ground speed along u*

.. math::  V_g(u) = u\cdot W + \sqrt{(u\cdot W)^2 - |W|^2 + V^2},

the positive root of :math:`|V_g u - W| = V` (Eq. 18's :math:`V_{g,e}`). :math:`T` is convex and
positively homogeneous (its epigraph :math:`\{(\Delta, t): \|\Delta - W t\| \le V t\}` is a
second-order cone), so its perspective :math:`y\,T(\Delta/y) = T(\Delta)`: the same cone constraint is
exact for the relaxed (fractional-flow) program too.

The graph (``build_graph``)
---------------------------
Vertices are the regions :math:`P_i = \{x : A_i x \le b_i\}` plus a virtual *source* ``s`` and *sink*
``t``. Regions ``i`` and ``j`` are joined by the two edges ``i->j`` and ``j->i`` when
:math:`\mathrm{area}(P_i \cap P_j) >` ``GcsOptions.overlap_tol_m2`` (1 m² by default, so that regions
that merely touch along a boundary, or whose overlap is a numerical sliver, are not joined) and, by
default, also exceeds 5 % of the smaller region's area (``min_overlap_fraction``; see "Pruning" below).
An overlap must also hold a disc of radius ``min_overlap_radius_m`` (2.5 m): the OCP keeps 2 m inside
every region, so a thinner overlap is empty for it; when only such overlaps join the start to the goal,
:class:`NarrowPassageError` names the widest of them (its width and place).
Regions lying inside another region are dropped first (``prune_contained``). ``s->i``
for every region containing the start and ``i->t`` for every region containing the goal (within
``contain_tol_m``), so that several start (goal) regions are handled by one flow problem.

Edge weights (Eq. 18): :math:`w_e = \|c_j - c_i\| / V_{g,e}` with :math:`c_i` the centroid of
:math:`P_i` and :math:`V_{g,e} = V_g(u_e)`, :math:`u_e = (c_j - c_i)/\|c_j - c_i\|`; for a sink edge
``i->t`` the direction is from :math:`c_i` to the goal; when the two points are closer than 1 m the
start-to-goal direction is used. Source edges have weight 0.

Pruning
-------
IRIS regions overlap heavily, and the relaxation then splits the flow over many near-parallel regions:
on the real corridors below the best candidate's edges carry flows of only 0.02-0.05, nearly every
random walk gives a different sequence, and on origin 3 without wind the relaxation equals the straight
line through the obstacles. Two reductions are applied by default: regions inside another region are
dropped, and edges whose overlap is below 5 % of the smaller region's area are pruned (never when that
would disconnect start and goal). Measured with ``benchmarks/bench_gcs.py``'s corridors (origins 3 and 2
to JFK at 136 m, IRIS regions, seeds 0-5; "gap" = best candidate length without wind over the exact
obstacle-free shortest path, minus 1; "ratio" = relaxation / best time with the paper's wind):

=====================  =========  ==============  =============  ==============  =============
options                edges o3   gap o3          ratio o3       gap o2          ratio o2
=====================  =========  ==============  =============  ==============  =============
unpruned, 100 walks    734        0.29-0.67 %     0.993-0.997    0.29-0.68 %     0.994-0.998
pruned, 100 walks      632        0.42-0.53 %     0.994-0.996    0.21-0.24 %     0.998-0.999
unpruned, 500 walks    734        0.21-0.34 %     0.996-0.998    0.21-0.23 %     0.998
pruned, 500 walks      632        0.08-0.35 %     0.996-0.998    0.21 %          0.999
=====================  =========  ==============  =============  ==============  =============

(o2: 902 edges unpruned, 754 pruned.) Pruning makes the relaxation smaller and faster and the
candidates less seed-dependent; more walks (cheap, see below) matter more than pruning.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import networkx as nx
import numpy as np
import scipy.sparse as sp
import shapely
from numpy.typing import ArrayLike, NDArray

from uamlit.data.freespace import format_xy
from uamlit.params import Limits, Wind
from uamlit.decomposition.regions import Region, overlaps_joining
from uamlit.planning.options import GcsOptions

__all__ = ["GcsGraph", "build_graph", "ground_speed", "segment_time"]


# ----------------------------------------------------------------------------------------------------
# Wind kinematics
# ----------------------------------------------------------------------------------------------------


def _check_speeds(wind: NDArray[np.float64], vmax: float) -> None:
    if not (vmax > 0 and float(np.hypot(*wind)) < vmax):
        raise ValueError(f"wind speed {float(np.hypot(*wind)):g} m/s must be below the airspeed {vmax:g} m/s")


def ground_speed(direction: ArrayLike, wind: ArrayLike, max_airspeed_ms: float) -> NDArray[np.float64]:
    r"""Ground speed along unit ``direction`` (..., 2) at airspeed ``V`` in wind ``W`` (Eq. 18):
    :math:`V_g = u\cdot W + \sqrt{(u\cdot W)^2 - |W|^2 + V^2}`, the positive root of :math:`|V_g u - W| = V`."""
    u = np.asarray(direction, float)
    w = np.asarray(wind, float)
    _check_speeds(w, max_airspeed_ms)
    uw = u @ w
    return uw + np.sqrt(uw**2 - w @ w + max_airspeed_ms**2)


def segment_time(delta: ArrayLike, wind: ArrayLike, max_airspeed_ms: float) -> NDArray[np.float64]:
    r"""Least time of straight pieces with ground displacement ``delta`` (..., 2):
    :math:`T = (-\Delta\cdot W + \sqrt{(\Delta\cdot W)^2 + (V^2-|W|^2)|\Delta|^2})/(V^2-|W|^2)`."""
    d = np.asarray(delta, float)
    w = np.asarray(wind, float)
    _check_speeds(w, max_airspeed_ms)
    a = max_airspeed_ms**2 - w @ w
    dw = d @ w
    return (-dw + np.sqrt(dw**2 + a * np.sum(d * d, axis=-1))) / a


# ----------------------------------------------------------------------------------------------------
# Graph
# ----------------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class GcsGraph:
    """The bidirectional graph of convex sets with the virtual source and sink.

    Vertex indices ``0..n-1`` are ``regions[k]``; ``n`` is the source ``s`` and ``n + 1`` the sink ``t``.
    ``edges`` (m, 2) lists every directed edge as (tail, head) vertex indices: first the region-region
    edges (both directions of every overlapping pair), then the source edges, then the sink edges.
    """

    regions: tuple[Region, ...]
    start: NDArray[np.float64]
    goal: NDArray[np.float64]
    edges: NDArray[np.int64]
    #: Intersection area of the two regions of a region-region edge (0 for source/sink edges), m².
    overlap_m2: NDArray[np.float64]
    #: Unit direction used for V_g,e (Eq. 18).
    direction: NDArray[np.float64]
    #: Ground speed along ``direction`` at maximum airspeed in the wind, m/s.
    ground_speed_ms: NDArray[np.float64]
    #: Edge weight w_e of Eq. 18 (centroid distance / V_g,e), s.
    weight_s: NDArray[np.float64]
    #: Region centroids (n, 2).
    centroids: NDArray[np.float64]
    #: Indices of the regions containing the start / the goal.
    start_regions: tuple[int, ...]
    goal_regions: tuple[int, ...]
    wind: tuple[float, float]
    max_airspeed_ms: float
    #: Region ids dropped by ``prune_contained``.
    pruned_ids: tuple[int, ...] = ()

    @property
    def n_regions(self) -> int:
        return len(self.regions)

    @property
    def source(self) -> int:
        return self.n_regions

    @property
    def sink(self) -> int:
        return self.n_regions + 1

    @property
    def n_region_edges(self) -> int:
        """Directed region-region edges (twice the number of overlapping pairs)."""
        return int(np.sum((self.edges[:, 0] < self.n_regions) & (self.edges[:, 1] < self.n_regions)))

    def to_networkx(self) -> nx.DiGraph:
        """The graph as a ``networkx.DiGraph``; nodes are vertex indices, ``"s"`` and ``"t"`` are the
        source and sink; edges carry ``index``, ``weight`` (w_e) and ``overlap_m2``."""
        g = nx.DiGraph()
        names = [*range(self.n_regions), "s", "t"]
        for k, (u, v) in enumerate(self.edges):
            g.add_edge(names[u], names[v], index=k, weight=float(self.weight_s[k]),
                       overlap_m2=float(self.overlap_m2[k]))
        return g


def _wind_vector(wind: Wind | ArrayLike) -> NDArray[np.float64]:
    return np.asarray(wind.vector if isinstance(wind, Wind) else wind, float).reshape(2)


def _contained_regions(polys: NDArray, tol_m2: float) -> NDArray[np.bool_]:
    """Mask of regions whose polygon is inside another one (area outside it <= tol); of two equal
    polygons the later one is dropped."""
    n = len(polys)
    drop = np.zeros(n, bool)
    tree = shapely.STRtree(polys)
    a, b = tree.query(polys, predicate="intersects")
    keep = a != b
    a, b = a[keep], b[keep]
    if len(a) == 0:
        return drop
    outside = shapely.area(shapely.difference(polys[a], polys[b]))
    inside = outside <= tol_m2
    areas = shapely.area(polys)
    for i, j in zip(a[inside], b[inside]):
        if drop[j]:
            continue
        # i inside j; if j is also inside i (equal polygons), keep the smaller index.
        if areas[j] - areas[i] <= tol_m2 and i < j:
            continue
        drop[i] = True
    return drop


def _drop_contained(regions: list[Region], polys: NDArray, start: NDArray[np.float64], goal: NDArray[np.float64],
                    options: GcsOptions) -> tuple[list[Region], NDArray, tuple[int, ...]]:
    """``prune_contained``: the regions (and their polygons) not inside another region, and the ids of the
    regions dropped. Containment is up to ``overlap_tol_m2`` of area, so a region holding the start or
    the goal is never dropped."""
    drop = _contained_regions(polys, options.overlap_tol_m2)
    drop &= ~np.array([bool(r.contains(start, options.contain_tol_m) or r.contains(goal, options.contain_tol_m))
                       for r in regions])
    pruned = tuple(int(r.id) for r, d in zip(regions, drop) if d)
    return [r for r, d in zip(regions, drop) if not d], polys[~drop], pruned


def _edge_geometry(centroids: NDArray[np.float64], start: NDArray[np.float64], goal: NDArray[np.float64],
                   edges: NDArray[np.int64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Length and unit direction of every edge (Eq. 18): centroid to centroid, start to centroid (source
    edges), centroid to goal (sink edges); an edge shorter than 1 m takes the start-to-goal direction."""
    pts = np.vstack([centroids, start, goal])
    vec = pts[edges[:, 1]] - pts[edges[:, 0]]
    dist = np.linalg.norm(vec, axis=1)
    fallback = (goal - start) / max(float(np.linalg.norm(goal - start)), 1e-12)
    if not np.isfinite(fallback).all() or np.linalg.norm(goal - start) < 1e-9:
        fallback = np.array([1.0, 0.0])
    direction = np.where(dist[:, None] >= 1.0, vec / np.maximum(dist, 1e-12)[:, None], fallback)
    return dist, direction


def build_graph(
    regions: Sequence[Region],
    start: ArrayLike,
    goal: ArrayLike,
    wind: Wind | ArrayLike | None = None,
    limits: Limits | None = None,
    options: GcsOptions | None = None,
) -> GcsGraph:
    """Build the graph of convex sets (``CreateGcs``). Raises ``ValueError`` when no region contains
    the start or the goal."""
    options = options or GcsOptions()
    w = _wind_vector(wind if wind is not None else Wind())
    vmax = (limits or Limits()).max_horizontal_speed_ms
    _check_speeds(w, vmax)
    start = np.asarray(start, float).reshape(2)
    goal = np.asarray(goal, float).reshape(2)
    regions = list(regions)
    if not regions:
        raise ValueError("no regions: nothing to plan through")
    polys = np.array([r.polygon for r in regions], dtype=object)
    pruned: tuple[int, ...] = ()
    if options.prune_contained and len(regions) > 1:
        regions, polys, pruned = _drop_contained(regions, polys, start, goal, options)
    n = len(regions)
    in_start = np.array([bool(r.contains(start, options.contain_tol_m)) for r in regions])
    in_goal = np.array([bool(r.contains(goal, options.contain_tol_m)) for r in regions])
    if not in_start.any():
        raise ValueError(f"no region contains the start {format_xy(start)} (EPSG:32118 m)")
    if not in_goal.any():
        raise ValueError(f"no region contains the goal {format_xy(goal)} (EPSG:32118 m)")

    tree = shapely.STRtree(polys)
    a, b = tree.query(polys, predicate="intersects")
    upper = a < b
    a, b = a[upper], b[upper]
    inter = shapely.intersection(polys[a], polys[b]) if len(a) else np.zeros(0, dtype=object)
    area = shapely.area(inter) if len(a) else np.zeros(0)
    ok = area > options.overlap_tol_m2
    s_idx = np.flatnonzero(in_start)
    g_idx = np.flatnonzero(in_goal)

    def edge_list(keep: NDArray[np.bool_]) -> NDArray[np.int64]:
        return np.concatenate([
            np.stack([a[keep], b[keep]], 1), np.stack([b[keep], a[keep]], 1),
            np.stack([np.full(len(s_idx), n), s_idx], 1),
            np.stack([g_idx, np.full(len(g_idx), n + 1)], 1),
        ]).astype(np.int64)

    if options.min_overlap_radius_m > 0 and ok.any():
        r = options.min_overlap_radius_m
        wide = overlaps_joining(inter, options.overlap_tol_m2, r)
        if not _connected(edge_list(wide), n) and _connected(edge_list(ok), n):
            raise _narrow_passage(regions, a[ok & ~wide], b[ok & ~wide], n, edge_list(wide), r)
        ok = wide
    if options.min_overlap_fraction > 0 and len(a):
        areas = shapely.area(polys)
        thick = ok & (area > options.min_overlap_fraction * np.minimum(areas[a], areas[b]))
        if _connected(edge_list(thick), n):
            ok = thick   # else: pruning would disconnect start and goal; keep every overlapping pair
    a, b, area = a[ok], b[ok], area[ok]
    edges = edge_list(np.ones(len(a), bool))
    overlap = np.concatenate([area, area, np.zeros(len(s_idx) + len(g_idx))])

    centroids = np.array([[c.x, c.y] for c in shapely.centroid(polys)]) if n else np.zeros((0, 2))
    dist, direction = _edge_geometry(centroids, start, goal, edges)
    vg = ground_speed(direction, w, vmax)
    weight = np.where(edges[:, 0] == n, 0.0, dist / vg)
    _check_connected(edges, n, start, goal, options.overlap_tol_m2)
    return GcsGraph(tuple(regions), start, goal, edges, overlap, direction, vg, weight, centroids,
                    tuple(int(i) for i in s_idx), tuple(int(i) for i in g_idx), (float(w[0]), float(w[1])),
                    float(vmax), pruned)


class NarrowPassageError(ValueError):
    """Only overlaps too narrow for the OCP join the start to the goal: ``width_m`` is the width of the
    widest of them (the diameter of its largest disc), ``xy`` that disc's centre (EPSG:32118 m),
    ``needed_m`` the width the planner asks for (``2 * GcsOptions.min_overlap_radius_m``)."""

    def __init__(self, width_m: float, xy: NDArray[np.float64], needed_m: float):
        self.width_m, self.xy, self.needed_m = float(width_m), np.asarray(xy, float), float(needed_m)
        super().__init__(f"the regions join the start to the goal only through overlaps narrower than "
                         f"{needed_m:g} m: the widest is {width_m:.1f} m wide at {format_xy(xy)} (EPSG:32118 m)")


def _largest_disc(p: Region, q: Region) -> tuple[float, NDArray[np.float64]]:
    """Radius and centre of the largest disc in ``p`` and ``q`` (the Chebyshev centre, one LP)."""
    from scipy.optimize import linprog

    A = np.vstack([np.asarray(p.A, float), np.asarray(q.A, float)])
    b = np.concatenate([np.asarray(p.b, float), np.asarray(q.b, float)])
    res = linprog([0.0, 0.0, -1.0], A_ub=np.column_stack([A, np.linalg.norm(A, axis=1)]), b_ub=b,
                  bounds=[(None, None), (None, None), (0.0, None)], method="highs")
    return (float(res.x[2]), res.x[:2]) if res.status == 0 else (0.0, np.mean(p.vertices, axis=0))


def _narrow_passage(regions: Sequence[Region], a: NDArray[np.int64], b: NDArray[np.int64], n: int,
                    wide_edges: NDArray[np.int64], radius_m: float) -> NarrowPassageError:
    """The bottleneck of the thin overlaps ``(a, b)``: adding them to ``wide_edges`` widest first, the one
    that joins the start to the goal (the widest chain's narrowest overlap)."""
    discs = [_largest_disc(regions[i], regions[j]) for i, j in zip(a, b)]
    order = sorted(range(len(discs)), key=lambda k: (-discs[k][0], int(a[k]), int(b[k])))
    edges = wide_edges
    for k in order:
        pair = np.array([[a[k], b[k]], [b[k], a[k]]], dtype=np.int64)
        edges = np.concatenate([edges, pair])
        if _connected(edges, n):
            return NarrowPassageError(2 * discs[k][0], discs[k][1], 2 * radius_m)
    raise AssertionError("the thin overlaps were found to join the start to the goal")  # pragma: no cover


def _connected(edges: NDArray[np.int64], n: int) -> bool:
    """Whether the sink ``n + 1`` is reachable from the source ``n``."""
    import scipy.sparse.csgraph as csg

    adj = sp.csr_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n + 2, n + 2))
    reach = csg.breadth_first_order(adj, n, directed=True, return_predecessors=False)
    return bool(np.any(reach == n + 1))


def _check_connected(edges: NDArray[np.int64], n: int, start: NDArray[np.float64], goal: NDArray[np.float64],
                     overlap_m2: float) -> None:
    """Raise ``ValueError`` when no chain of overlapping regions joins the start to the goal (then the
    relaxation is infeasible). Says nothing about the free space itself: the regions may miss a passage
    (:func:`uamlit.pipeline.decompose_regions` seeds along the free space and diagnoses it)."""
    if not _connected(edges, n):
        raise ValueError(f"no chain of overlapping regions (overlaps above {overlap_m2:g} m²) joins the start "
                         f"{format_xy(start)} to the goal {format_xy(goal)} (EPSG:32118 m)")
