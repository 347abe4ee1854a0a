"""IRIS: convex decomposition of the obstacle-free cruise corridor (Section III-A, ``GetConvexPolygons``).

The paper grows one obstacle-free convex polygon from every seed of the corridor grid with the IRIS
algorithm of Deits & Tedrake (2014) and keeps the polygons that are neither inside another polygon nor
near-duplicates. This module implements that step for the horizontal cruise plane (EPSG:32118 metres).

**One region** (:func:`grow_region`). An ellipse ``E = {C u + d : |u| <= 1}`` (``C`` symmetric positive
definite) starts as a small disc at the seed. IRIS then alternates two convex steps:

1. *Separating lines.* In the ellipse's whitened frame ``y = C^{-1}(x - d)`` the ellipse is the unit
   disc. For every convex obstacle piece, the point ``y*`` closest to the origin gives the line tangent
   to the disc's level set through ``y*``: ``a = C^{-1} y* / |C^{-1} y*|``, ``a.x <= b``. Pieces are
   visited in increasing whitened distance; a piece lying entirely in ``a.x >= b`` of an earlier line is
   skipped. When ``y*`` is inside an edge the line is that edge's line and its normal is computed from
   the edge itself; at a vertex the normal is kept inside the vertex's normal cone. (A normal taken from
   ``y*`` alone would carry the rounding of a tiny vector when the seed hugs an obstacle, tilting the
   line by up to ~1e-5 m over a 100 m edge.) ``b`` is the minimum of ``a.v`` over the piece's vertices,
   which equals the tangent value for a convex piece and *certifies* the separation in floating point:
   every vertex, hence the whole piece, lies on the far side. The lines intersected with the corridor
   rectangle give a convex polygon ``P = {x : A x <= b}`` that contains ``E`` and touches no obstacle.
2. *Maximum-area inscribed ellipse* (:func:`mvie`): ``max log det C`` subject to
   ``|C a_i| + a_i.d <= b_i`` for every row of ``P``.

It stops when the ellipse area grows by less than ``termination_threshold`` (2 %, relative), after
``max_iterations`` polygons, or -- because IRIS does not itself keep the seed -- as soon as a new polygon
would no longer contain the seed, in which case the previous polygon is returned (the rule recommended by
Deits & Tedrake and used by Drake's ``require_sample_point_is_contained``). Every returned region
therefore contains its seed, lies in the corridor and overlaps no obstacle.

**Exact obstacles** (:class:`ConvexPieces`). Buffered planforms are not convex and may have holes. Each
is split *exactly* into convex pieces whose union is the planform: a planform that is already convex
(convex-hull area exceeding its area by at most ``1e-6 m^2``) is one piece; otherwise GEOS's constrained
Delaunay triangulation (``shapely.constrained_delaunay_triangles``, no Steiner points, holes respected)
is computed and adjacent triangles are merged greedily, longest shared diagonal first, whenever the
union stays convex (Hertel-Mehlhorn; at most four times the minimum number of convex pieces). No hulls,
circles or simplifications are used, so no free space is lost. Because lines are certified against
vertices, correctness never depends on a piece being exactly convex in floating point.

**Vectorised plane step.** Pieces are stored as flat vertex arrays. For one ellipse every piece gets a
cheap lower bound ``lb`` on its whitened distance from its bounding circle. The 48 pieces of smallest
``lb`` are admitted first: their exact whitened distances are computed at once (closest point of every
edge, ``reduceat`` per piece), and those closer than every ``lb`` outside the chunk become lines,
nearest first. All remaining pieces are then tested against those lines in one go (bounding circle,
then all vertices) -- a piece beyond a line of a closer piece is skipped, exactly as in Deits' order --
and the few survivors join the pool, processed in order of exact distance. The visiting order is thus
exactly Deits & Tedrake's, while far pieces cost one bounding-circle test. Only the short loop over the
lines added is in Python. No spatial prefilter is needed, and correctness does not depend on one.

**Ellipse solver** (:func:`mvie`). In 2-D the inscribed-ellipse problem has five unknowns
``z = (C11, C12, C22, d1, d2)``. It is solved by a barrier method: damped Newton on
``-t log det C - sum_i log((b_i - a_i.d)^2 - |C a_i|^2)``, the self-concordant barrier of the
second-order cones, for ``t = m, 6 m, 36 m, ...`` with a predictor step along the central path between
values of ``t``. On the central path the objective is within ``2 m / t`` of the optimum, so stopping at
``t >= 2 m / tol`` bounds the relative area error by about ``tol``; the ellipse returned is strictly
inside the polygon. The start is the previous IRIS ellipse (shrunk to fit) or, for the first polygon,
the polygon's inertia ellipse ``2 sqrt(cov)`` at its centroid, which is within constant factors of the
optimum wherever the seed is (even on an edge). Intermediate IRIS iterations use a loose tolerance
(``mvie_iteration_tol``); the final ellipse continues the same barrier path to ``mvie_tol``
(:func:`mvie_refine`). :func:`mvie_cvxpy` (CVXPY + Clarabel) is the reference the tests compare against
(areas agree to 1e-4 relative).

**Decomposing a corridor** (:func:`decompose`). *Priority seeds* (the pipeline passes the start and
the goal of cruise) are grown first, then the seeds of :meth:`uamlit.data.geo.CorridorGeometry.seed_grid`
(centre line first). A seed inside or on an obstacle, or inside a region already grown, is skipped.
Because IRIS keeps its seed, every free priority seed lies in a region, however close it is to an
obstacle (the first separating lines are tangent to level sets of the initial disc centred at the seed,
so the seed is on their near side). Afterwards a region is discarded if all its vertices lie in
another region (within ``containment_tol_m``) or if it is a near-duplicate of a region kept earlier:
``area(P xor Q) <= duplicate_tol * max(area P, area Q)``; a priority seed's region is kept whenever no
other kept region holds the seed. When the coverage ``area(union of regions) / area(corridor minus
obstacles)`` is below ``target_coverage``, a gap-filling pass adds seeds at the centres of the maximum
inscribed circles of the largest uncovered free components and grows regions from them (rounds of
``gap_seeds_per_round`` seeds, at most ``max_gap_rounds`` rounds).

*Joining the start to the goal.* Grid seeds every 141 m can miss a passage between towers narrower
than the grid, and a pocket around an endpoint may touch the rest only through thin overlaps. So when
the kept regions' overlap graph (regions joined when they overlap by more than ``connect_overlap_m2``,
1 m² as in :mod:`uamlit.planning.gcs`) does not join the first and the last priority seed, a path between them
through the free space is sampled every ``connect_step_m`` (20 m) and regions are grown from every
sample no region holds and from the midpoint of every pair of consecutive samples whose regions lie in
different components. The path is :func:`uamlit.data.freespace.channel_path`: the shortest route through
the constrained Delaunay triangles of the free part holding both endpoints, via the triangles'
centroids and the midpoints of their shared edges. It lies in the free space and keeps to the middle of
narrow passages (good IRIS seeds); the exact shortest path (:func:`uamlit.decomposition.visibility.shortest_path`)
hugs obstacle corners, so its points cannot be seeds, and took 8-90 s on Manhattan corridors (a lazy
visibility graph over thousands of buffer vertices) against ~50 ms for the triangulation. This repeats with half the spacing (at most ``max_connect_rounds`` rounds) until
the graph joins them or the path's samples give nothing new. If no path exists the polygonal free space
itself is disconnected; :mod:`uamlit.data.freespace` says why. Nothing of this runs when the grid regions
already join the endpoints, so the common case costs one overlap test. Everything is deterministic.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Sequence

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from scipy.linalg.lapack import dposv

from uamlit.data.freespace import channel_path, format_xy
from uamlit.data.geo import CorridorGeometry
from uamlit.params import CorridorOptions
from uamlit.decomposition.regions import Region, load_regions, save_regions

__all__ = [
    "IrisOptions",
    "ConvexPieces",
    "MvieResult",
    "Decomposition",
    "convex_pieces",
    "mvie",
    "mvie_cvxpy",
    "mvie_refine",
    "polygon_moments",
    "halfspace_polygon",
    "grow_region",
    "decompose",
    "endpoints_joined",
]

FloatArray = NDArray[np.float64]

#: Convexity tolerance of a planform: convex-hull area minus area, m^2.
_CONVEX_AREA_TOL_M2 = 1e-6
#: Relative cross-product tolerance of the merge step's convexity test (an angle of ~1e-12 rad).
_MERGE_CROSS_TOL = 1e-12
#: Extra margin of the bounding-circle cut test, m (absorbs rounding in centre and radius).
_CIRCLE_MARGIN_M = 1e-7
#: First chunk of pieces admitted per plane step.
_FIRST_CHUNK = 48


@dataclass(frozen=True)
class IrisOptions:
    """Settings of IRIS and of the corridor decomposition.

    The defaults follow Deits & Tedrake (2014) and the paper (seed spacing 141 m); the decomposition
    extras (duplicates, gap filling) are uamlit's choices, documented in the module docstring.
    """

    #: Stop when the ellipse area grows by less than this fraction between iterations (Deits: 2 %).
    termination_threshold: float = 0.02
    #: Largest number of polygons computed per region (ellipse/polygon alternations).
    max_iterations: int = 20
    #: Radius of the initial disc at the seed, m (only the first set of separating lines uses it).
    initial_radius_m: float = 1.0
    #: Relative accuracy of the returned region's inscribed-ellipse area (barrier duality-gap bound).
    mvie_tol: float = 1e-5
    #: Relative accuracy of the ellipses of the intermediate iterations (refined to ``mvie_tol`` at the
    #: end); far below the 2 % termination threshold.
    mvie_iteration_tol: float = 1e-3
    #: Newton-step limit of one inscribed-ellipse solve.
    mvie_max_newton: int = 300
    #: Seed-grid spacing, m; ``None`` uses :attr:`uamlit.params.CorridorOptions.max_seed_spacing_m`.
    seed_spacing_m: float | None = None
    #: A region is discarded when all its vertices are within this distance of another region, m.
    containment_tol_m: float = 1e-6
    #: Near-duplicate test: ``area(P xor Q) <= duplicate_tol * max(area P, area Q)``.
    duplicate_tol: float = 0.02
    #: Gap filling runs while coverage of the free corridor is below this; ``None`` disables it.
    target_coverage: float | None = 0.95
    #: Gap-filling rounds at most.
    max_gap_rounds: int = 8
    #: Seeds added per gap-filling round (largest uncovered free components first).
    gap_seeds_per_round: int = 12
    #: Uncovered components smaller than this are not seeded, m^2.
    min_gap_area_m2: float = 50.0
    #: When ``decompose`` gets two or more ``priority_seeds``, make the regions' overlap graph join the
    #: first and the last of them (the start and the goal) by seeding along the exact shortest path.
    connect_priority_seeds: bool = True
    #: Two regions overlap (are joined) when their intersection exceeds this, m^2 (as
    #: :attr:`uamlit.planning.gcs.GcsOptions.overlap_tol_m2`).
    connect_overlap_m2: float = 1.0
    #: Rounds of seeding along the shortest path at most (the sample spacing halves every round).
    max_connect_rounds: int = 5
    #: Sample spacing along the shortest path in the first connecting round, m.
    connect_step_m: float = 20.0

    def __post_init__(self) -> None:
        if not (0 < self.termination_threshold < 1):
            raise ValueError("termination_threshold must be in (0, 1)")
        if self.max_iterations < 1:
            raise ValueError("max_iterations must be at least 1")
        if self.initial_radius_m <= 0:
            raise ValueError("initial_radius_m must be positive")
        if not (0 < self.mvie_tol < 0.1) or not (0 < self.mvie_iteration_tol < 0.1):
            raise ValueError("mvie_tol and mvie_iteration_tol must be in (0, 0.1)")
        if self.seed_spacing_m is not None and self.seed_spacing_m <= 0:
            raise ValueError("seed_spacing_m must be positive")
        if self.target_coverage is not None and not (0 < self.target_coverage <= 1):
            raise ValueError("target_coverage must be in (0, 1] or None")

    @property
    def spacing_m(self) -> float:
        """The seed spacing in use, m."""
        return float(self.seed_spacing_m if self.seed_spacing_m is not None
                     else CorridorOptions().max_seed_spacing_m)


# ----------------------------------------------------------------------------------------------------
# Exact convex decomposition of the obstacles
# ----------------------------------------------------------------------------------------------------


def _ring(coords: ArrayLike) -> FloatArray:
    """Ring coordinates without the closing point and without consecutive duplicates."""
    xy = np.asarray(coords, float)[:, :2]
    if len(xy) > 1 and np.array_equal(xy[0], xy[-1]):
        xy = xy[:-1]
    keep = np.any(xy != np.roll(xy, 1, axis=0), axis=1)
    if not keep.any():
        return xy[:1]
    return xy[keep]


def _merge_convex(pieces: list[list[int]], pts: list[tuple[float, float]]) -> list[list[int]]:
    """Hertel-Mehlhorn: merge CCW convex pieces across shared edges while the union stays convex."""
    owner: dict[tuple[int, int], int] = {}
    for k, cyc in enumerate(pieces):
        for i, u in enumerate(cyc):
            owner[(u, cyc[(i + 1) % len(cyc)])] = k
    diags = []
    for (u, v) in owner:
        if u < v and (v, u) in owner:
            (x0, y0), (x1, y1) = pts[u], pts[v]
            diags.append((-math.hypot(x1 - x0, y1 - y0), u, v))
    diags.sort()
    alive = [True] * len(pieces)
    pieces = [list(c) for c in pieces]

    def convex_at(prev: int, cur: int, nxt: int) -> bool:
        (ax, ay), (bx, by), (cx, cy) = pts[prev], pts[cur], pts[nxt]
        e1x, e1y, e2x, e2y = bx - ax, by - ay, cx - bx, cy - by
        cross = e1x * e2y - e1y * e2x
        return cross >= -_MERGE_CROSS_TOL * math.hypot(e1x, e1y) * math.hypot(e2x, e2y)

    for _, u, v in diags:
        p, q = owner.get((u, v)), owner.get((v, u))
        if p is None or q is None or p == q:
            continue
        cp_, cq = pieces[p], pieces[q]
        iu = cp_.index(u)  # P holds edge u -> v, so v follows u in P
        path_p = cp_[iu + 1:] + cp_[:iu + 1]  # v ... u
        iv = cq.index(v)  # Q holds edge v -> u
        path_q = cq[iv + 1:] + cq[:iv + 1]  # u ... v
        if path_p[0] != v or path_q[0] != u:
            continue
        # Merged cycle: v, p..., u, q..., (back to v).
        if not convex_at(path_p[-2], u, path_q[1]) or not convex_at(path_q[-2], v, path_p[1]):
            continue
        merged = path_p + path_q[1:-1]
        k = len(pieces)
        pieces.append(merged)
        alive.append(True)
        alive[p] = alive[q] = False
        del owner[(u, v)], owner[(v, u)]
        for i, a in enumerate(merged):
            owner[(a, merged[(i + 1) % len(merged)])] = k
    return [c for c, ok in zip(pieces, alive) if ok]


def convex_pieces(polygon: shapely.Polygon) -> list[FloatArray]:
    """Split a polygon (holes allowed) exactly into convex pieces, each a CCW (k, 2) vertex array.

    The union of the pieces is the polygon: a convex polygon is returned whole, otherwise its
    constrained Delaunay triangles are merged greedily while convex (see the module docstring).
    """
    if polygon.is_empty or polygon.area <= 0:
        return []
    polygon = shapely.orient_polygons(polygon)
    if not polygon.interiors and polygon.convex_hull.area - polygon.area <= _CONVEX_AREA_TOL_M2:
        ring = _ring(polygon.exterior.coords)
        if len(ring) >= 3:
            return [ring]
    tris = shapely.get_parts(shapely.constrained_delaunay_triangles(polygon))
    xy = shapely.get_coordinates(tris).reshape(-1, 4, 2)[:, :3]
    area2 = ((xy[:, 1, 0] - xy[:, 0, 0]) * (xy[:, 2, 1] - xy[:, 0, 1])
             - (xy[:, 2, 0] - xy[:, 0, 0]) * (xy[:, 1, 1] - xy[:, 0, 1]))
    xy = xy[area2 != 0]
    flip = area2[area2 != 0] < 0
    xy[flip] = xy[flip][:, ::-1]
    uniq, inv = np.unique(xy.reshape(-1, 2), axis=0, return_inverse=True)
    cycles = inv.reshape(-1, 3).tolist()
    pts = [(float(x), float(y)) for x, y in uniq]
    merged = _merge_convex(cycles, pts)
    return [uniq[c] for c in merged]


@dataclass(frozen=True, eq=False)
class ConvexPieces:
    """Convex obstacle pieces as flat arrays, in a local frame ``x_local = x - origin`` (metres).

    Piece ``k`` has the CCW vertices ``vertices[start[k]:start[k + 1]]``; ``nxt`` maps a vertex index to
    the next vertex of the same piece; ``owner[k]`` is the index of the source polygon.
    """

    origin: FloatArray
    vertices: FloatArray
    start: NDArray[np.int64]
    nxt: NDArray[np.int64]
    owner: NDArray[np.int64]
    center: FloatArray
    radius: FloatArray
    n_polygons: int

    @property
    def n(self) -> int:
        return len(self.start) - 1

    @property
    def counts(self) -> NDArray[np.int64]:
        return np.diff(self.start)

    @classmethod
    def from_polygons(cls, polygons: Sequence[shapely.Polygon], origin: ArrayLike | None = None) -> "ConvexPieces":
        """Decompose polygons (MultiPolygons are exploded) into convex pieces."""
        parts: list[FloatArray] = []
        owners: list[int] = []
        polys = [p for g in polygons for p in shapely.get_parts(g)]
        for i, poly in enumerate(polys):
            for piece in convex_pieces(poly):
                parts.append(piece)
                owners.append(i)
        if origin is None:
            origin = (np.mean(shapely.total_bounds(polys).reshape(2, 2), axis=0) if polys
                      else np.zeros(2))
        return cls._from_arrays(parts, owners, np.asarray(origin, float), len(polys))

    @classmethod
    def _from_arrays(cls, parts: list[FloatArray], owners: list[int], origin: FloatArray,
                     n_polygons: int) -> "ConvexPieces":
        counts = np.array([len(p) for p in parts], dtype=np.int64)
        start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        verts = (np.concatenate(parts) - origin) if parts else np.zeros((0, 2))
        nxt = np.arange(len(verts), dtype=np.int64) + 1
        if len(parts):
            nxt[start[1:] - 1] = start[:-1]
        center = np.zeros((len(parts), 2))
        radius = np.zeros(len(parts))
        if len(parts):
            center = np.add.reduceat(verts, start[:-1], axis=0) / counts[:, None]
            dist = np.linalg.norm(verts - np.repeat(center, counts, axis=0), axis=1)
            radius = np.maximum.reduceat(dist, start[:-1]) * (1 + 1e-12) + _CIRCLE_MARGIN_M
        return cls(origin, verts, start, nxt, np.asarray(owners, dtype=np.int64), center, radius, n_polygons)

    def subset(self, keep: NDArray[np.bool_]) -> "ConvexPieces":
        """The pieces where ``keep`` is true (same origin)."""
        idx = np.flatnonzero(keep)
        counts = self.counts[idx]
        start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        offs = start[:-1]
        vidx = np.arange(int(counts.sum()), dtype=np.int64) + np.repeat(self.start[idx] - offs, counts)
        nxt = np.arange(len(vidx), dtype=np.int64) + 1
        if len(idx):
            nxt[start[1:] - 1] = start[:-1]
        return ConvexPieces(self.origin, self.vertices[vidx], start, nxt, self.owner[idx], self.center[idx],
                            self.radius[idx], self.n_polygons)

    def piece(self, k: int) -> FloatArray:
        """Vertices of piece ``k`` in the original (global) frame."""
        return self.vertices[self.start[k]:self.start[k + 1]] + self.origin

    def polygons(self) -> list[shapely.Polygon]:
        return [shapely.Polygon(self.piece(k)) for k in range(self.n)]


def _as_pieces(pieces: "ConvexPieces | Sequence[shapely.Polygon]") -> ConvexPieces:
    return pieces if isinstance(pieces, ConvexPieces) else ConvexPieces.from_polygons(list(pieces))


# ----------------------------------------------------------------------------------------------------
# Maximum-area inscribed ellipse
# ----------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MvieResult:
    """An ellipse ``{C u + d : |u| <= 1}`` and how it was found."""

    C: FloatArray
    d: FloatArray
    newton_steps: int
    #: Barrier parameter reached (the ellipse is the central point there; 0 for the CVXPY reference).
    t: float = 0.0

    @property
    def area(self) -> float:
        return float(math.pi * np.linalg.det(self.C))


def polygon_moments(vertices: ArrayLike) -> tuple[float, FloatArray, FloatArray]:
    """Area, centroid and covariance matrix (second central moment / area) of a CCW polygon."""
    V = np.asarray(vertices, float)
    ref = V.mean(axis=0)
    P = V - ref
    Q = np.roll(P, -1, axis=0)
    cr = P[:, 0] * Q[:, 1] - P[:, 1] * Q[:, 0]
    area = 0.5 * float(cr.sum())
    if area <= 0:
        raise ValueError("polygon has no interior")
    c = ((P + Q) * cr[:, None]).sum(axis=0) / (6.0 * area)
    x0, y0, x1, y1 = P[:, 0], P[:, 1], Q[:, 0], Q[:, 1]
    ixx = float((cr * (x0 * x0 + x0 * x1 + x1 * x1)).sum()) / 12.0
    iyy = float((cr * (y0 * y0 + y0 * y1 + y1 * y1)).sum()) / 12.0
    ixy = float((cr * (x0 * y1 + 2 * x0 * y0 + 2 * x1 * y1 + x1 * y0)).sum()) / 24.0
    cov = np.array([[ixx, ixy], [ixy, iyy]]) / area - np.outer(c, c)
    return area, ref + c, cov


def _inertia_ellipse(A: FloatArray, b: FloatArray, x0: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The polygon's inertia ellipse ``C = 2 sqrt(cov)`` at its centroid (exact for an ellipse).

    For a convex polygon it is within constant factors of the maximum inscribed ellipse (the centroid is
    deep inside, the covariance has the right shape), which makes it a robust starting point even when
    the seed touches the boundary."""
    _, verts = halfspace_polygon(A, b, x0)
    _, centre, cov = polygon_moments(verts)
    ev, vec = np.linalg.eigh(cov)
    ev = np.maximum(ev, 1e-24 * max(float(ev[-1]), 1e-300))
    return (vec * (2.0 * np.sqrt(ev))) @ vec.T, centre


_JS = np.array([1.0, -1.0, -1.0])


def _mvie_barrier(A: FloatArray, b: FloatArray, C0: FloatArray, tol: float, max_newton: int,
                  t_start: float | None = None) -> tuple[FloatArray, FloatArray, int, float]:
    """Barrier method in a normalised frame where the start is (C0, 0); returns (C, d, Newton steps).

    With ``z = (C11, C12, C22, d1, d2)`` each constraint is a second-order cone on the affine image
    ``v_i = (s_i, C a_i) = L_i z + (b_i, 0, 0)``, ``s_i = b_i - a_i.d``, with barrier
    ``-log(v_i^T J v_i)``, ``J = diag(1, -1, -1)``. We minimise ``t (-log det C) + sum_i -log(v^T J v)``
    for ``t = m, 6 m, 36 m, ...`` up to ``2 m / tol``. Each centring is damped Newton (step
    ``1/(1+lambda)`` while the Newton decrement ``lambda >= 1/4``: it stays in the domain of the
    self-concordant barrier; a back-tracking check guards against rounding); between values of ``t`` a
    predictor step follows the central path's tangent, extrapolated linearly in ``1/t``.
    """
    m = len(b)
    a1, a2 = A[:, 0], A[:, 1]
    L3 = np.zeros((m, 3, 5))
    L3[:, 0, 3], L3[:, 0, 4] = -a1, -a2
    L3[:, 1, 0], L3[:, 1, 1] = a1, a2
    L3[:, 2, 1], L3[:, 2, 2] = a1, a2
    Lf = L3.reshape(3 * m, 5)
    # K_i = L_i^T J L_i: the constant part of the i-th cone barrier's Hessian.
    K = np.einsum("mki,k,mkj->mij", L3, _JS, L3).reshape(m, 25)
    c = np.zeros(3 * m)
    c[::3] = b
    z = np.array([C0[0, 0], C0[0, 1], C0[1, 1], 0.0, 0.0])
    v = Lf @ z + c
    V = v.reshape(m, 3)
    w = (V * V) @ _JS
    t = float(m) if t_start is None else float(t_start)
    t_final = max(t, 2.0 * m / tol)
    mu = 6.0
    steps = 0
    g0 = np.zeros(5)
    hess = np.empty((5, 5))

    def move(step: FloatArray, alpha: float) -> bool:
        """Step by the largest of alpha, alpha/2, ... that keeps the iterate strictly feasible."""
        nonlocal z, v, V, w
        dv = Lf @ step
        while alpha > 1e-14:
            zn = z + alpha * step
            vn = v + alpha * dv
            Vn = vn.reshape(m, 3)
            wn = (Vn * Vn) @ _JS
            if zn[0] > 0 and zn[0] * zn[2] > zn[1] * zn[1] and vn[::3].min() > 0 and wn.min() > 0:
                z, v, V, w = zn, vn, Vn, wn
                return True
            alpha *= 0.5
        return False

    while True:
        final = t >= t_final
        eps = 1e-10 if final else 1e-2
        stalled = False
        while True:
            G = V * _JS / w[:, None]
            h = (G.reshape(3 * m, 1) * Lf).reshape(m, 3, 5).sum(axis=1)  # L_i^T J v_i / w_i
            hess[:] = 4.0 * (h.T @ h) - 2.0 * ((1.0 / w) @ K).reshape(5, 5)
            p, q, r = z[0], z[1], z[2]
            iD = 1.0 / (p * r - q * q)
            e0, e1, e2 = r * iD, -2.0 * q * iD, p * iD  # gradient of log det C over (p, q, r)
            g0[0], g0[1], g0[2] = -e0, -e1, -e2
            hess[:3, :3] += t * np.array([[e0 * e0, e0 * e1, e0 * e2 - iD],
                                          [e1 * e0, e1 * e1 + 2.0 * iD, e1 * e2],
                                          [e2 * e0 - iD, e2 * e1, e2 * e2]])
            gt = t * g0 - 2.0 * h.sum(axis=0)
            _, step, info = dposv(hess, -gt)
            if info != 0:
                step = np.linalg.lstsq(hess, -gt, rcond=None)[0]
            lam2 = float(-gt @ step)
            if lam2 <= 2.0 * eps or steps >= max_newton or stalled:
                break
            steps += 1
            stalled = not move(step, 1.0 if lam2 < 0.0625 else 1.0 / (1.0 + math.sqrt(lam2)))
        if final or steps >= max_newton:
            break
        t_next = min(t * mu, t_final)
        _, dz, info = dposv(hess, g0)
        if info == 0:
            move(-(1.0 - t / t_next) * t * dz, 1.0)
        t = t_next
    p, q, r, d1, d2 = z
    return np.array([[p, q], [q, r]]), np.array([d1, d2]), steps, t


def mvie(A: ArrayLike, b: ArrayLike, C0: ArrayLike | None = None, d0: ArrayLike | None = None,
         tol: float = 1e-6, max_newton: int = 300) -> MvieResult:
    """Maximum-area ellipse ``{C u + d : |u| <= 1}`` inscribed in the bounded polygon ``{A x <= b}``.

    ``max log det C`` s.t. ``|C a_i| + a_i.d <= b_i``, solved by the dedicated 5-variable barrier method
    of the module docstring. ``(C0, d0)`` is an optional start (e.g. the previous IRIS ellipse, shrunk
    here to fit strictly); without ``C0``, or when ``C0`` barely fits, the polygon's inertia ellipse is
    used, so a start touching the boundary costs nothing extra. ``d0`` alone only fixes the working
    frame. Rows of ``A`` need not be normalised. The area is within about ``tol`` (relative) of the
    optimum and the ellipse is strictly inside the polygon.
    """
    A = np.asarray(A, float)
    b = np.asarray(b, float)
    norms = np.linalg.norm(A, axis=1)
    if np.any(norms == 0):
        raise ValueError("zero row in A")
    A, b = A / norms[:, None], b / norms
    frame = np.zeros(2) if d0 is None else np.asarray(d0, float)
    start: tuple[FloatArray, FloatArray] | None = None
    if C0 is not None and d0 is not None:
        Cs = 0.5 * (np.asarray(C0, float) + np.asarray(C0, float).T)
        s = b - A @ frame
        ev = np.linalg.eigvalsh(Cs)
        if np.all(s > 0) and ev[0] > 0:
            ratio = float(np.min(s / np.linalg.norm(A @ Cs, axis=1)))
            if ratio > 0.1:
                start = (Cs * (0.9 * min(1.0, ratio)), frame)
    if start is None:
        Cs, centre = _inertia_ellipse(A, b, frame)
        s = b - A @ centre
        if not np.all(s > 0):
            raise ValueError("polygon has an empty interior")
        ratio = float(np.min(s / np.linalg.norm(A @ Cs, axis=1)))
        start = (Cs * (0.9 * min(1.0, ratio)), centre)
    Cst, dst = start
    L = math.sqrt(float(np.linalg.det(Cst)))
    if not (L > 0 and math.isfinite(L)):
        raise ValueError("polygon has an empty interior")
    C, d, steps, t = _mvie_barrier(A, (b - A @ dst) / L, Cst / L, tol, max_newton)
    return MvieResult(C * L, dst + d * L, steps, t)


def mvie_refine(A: ArrayLike, b: ArrayLike, previous: MvieResult, tol: float = 1e-6,
                max_newton: int = 300) -> MvieResult:
    """Continue the barrier path of ``previous`` (an :func:`mvie` result for the same polygon, solved
    to a looser tolerance) until the area is accurate to about ``tol``."""
    A = np.asarray(A, float)
    b = np.asarray(b, float)
    norms = np.linalg.norm(A, axis=1)
    A, b = A / norms[:, None], b / norms
    if previous.t <= 0 or previous.t >= 2.0 * len(b) / tol:
        return previous if previous.t > 0 else mvie(A, b, tol=tol, max_newton=max_newton)
    L = math.sqrt(float(np.linalg.det(previous.C)))
    C, d, steps, t = _mvie_barrier(A, (b - A @ previous.d) / L, previous.C / L, tol, max_newton,
                                   t_start=previous.t)
    return MvieResult(C * L, previous.d + d * L, previous.newton_steps + steps, t)


def mvie_cvxpy(A: ArrayLike, b: ArrayLike, solver: str = "CLARABEL") -> MvieResult:
    """Reference: the same inscribed-ellipse problem in CVXPY (``log_det`` + second-order cones)."""
    import cvxpy as cp

    A = np.asarray(A, float)
    b = np.asarray(b, float)
    norms = np.linalg.norm(A, axis=1)
    A, b = A / norms[:, None], b / norms
    _, verts = halfspace_polygon(A, b, np.zeros(2))
    area, x0, _ = polygon_moments(verts)
    scale = math.sqrt(area)  # work in a centred, unit-area frame for the solver's tolerances
    bl = (b - A @ x0) / scale
    C = cp.Variable((2, 2), PSD=True)
    d = cp.Variable(2)
    prob = cp.Problem(cp.Maximize(cp.log_det(C)), [cp.norm(A @ C, axis=1) + A @ d <= bl])
    prob.solve(solver=solver)
    if C.value is None or prob.status not in ("optimal", "optimal_inaccurate"):
        raise RuntimeError(f"CVXPY failed: {prob.status}")
    Cv = 0.5 * (C.value + C.value.T)
    return MvieResult(Cv * scale, x0 + d.value * scale, 0)


# ----------------------------------------------------------------------------------------------------
# Polygon from half-planes
# ----------------------------------------------------------------------------------------------------


def _clip_labels(A: FloatArray, b: FloatArray, half: float) -> tuple[FloatArray, list[int]]:
    """Clip the square ``[-half, half]^2`` by every row; return CCW vertices and edge labels
    (label ``k`` of edge ``V[k] -> V[k+1]`` is a row index, or ``-1`` for the square)."""
    V = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    lab = [-1, -1, -1, -1]
    for i in range(len(b)):
        sv = V @ A[i] - b[i]
        inside = sv <= 0
        if inside.all():
            continue
        if not inside.any():
            return np.zeros((0, 2)), []
        n = len(V)
        # first vertex of the inside run (inside, predecessor outside) and the exit edge
        prev_out = ~np.roll(inside, 1)
        j1 = int(np.flatnonzero(inside & prev_out)[0])
        k_run = [j1]
        k = j1
        while inside[(k + 1) % n]:
            k = (k + 1) % n
            k_run.append(k)
        jin = (j1 - 1) % n  # edge V[jin] (out) -> V[j1] (in)
        kout = k  # edge V[kout] (in) -> V[kout+1] (out)
        ta = sv[jin] / (sv[jin] - sv[j1])
        p_in = V[jin] + ta * (V[j1] - V[jin])
        k1 = (kout + 1) % n
        tb = sv[kout] / (sv[kout] - sv[k1])
        p_out = V[kout] + tb * (V[k1] - V[kout])
        newV = [p_in] + [V[q] for q in k_run] + [p_out]
        newlab = [lab[jin]] + [lab[q] for q in k_run[:-1]] + [lab[kout], i]
        V = np.asarray(newV)
        lab = newlab
    return V, lab


def halfspace_polygon(A: ArrayLike, b: ArrayLike, interior_point: ArrayLike,
                      edge_tol: float = 1e-9) -> tuple[list[int], FloatArray]:
    """Non-redundant rows (in CCW edge order) and CCW vertices of the bounded polygon ``{A x <= b}``.

    The polygon is built by clipping a square around ``interior_point`` (any point of or near the
    polygon: it fixes the working frame) with every row; each edge remembers its row, and vertices are
    computed on the edges being clipped, which stays accurate for nearly parallel lines. Rows whose edge
    is shorter than ``edge_tol`` (relative to the polygon's size) are dropped when the polygon of the
    remaining rows still satisfies every row within ``1e-9`` m (plus rounding); otherwise only rows
    without an edge are dropped. Row ``k`` of the result is the line of the edge from vertex ``k`` to ``k + 1``.
    """
    A = np.asarray(A, float)
    b = np.asarray(b, float)
    x0 = np.asarray(interior_point, float)
    bl = b - A @ x0
    half = 4.0 * float(np.max(np.abs(bl))) + 1.0
    for _ in range(6):
        V, lab = _clip_labels(A, bl, half)
        if not lab:
            raise ValueError("polygon is empty")
        if -1 not in lab:
            break
        half *= 1e3
    else:
        raise ValueError("polygon is unbounded")
    edge_len = np.linalg.norm(np.roll(V, -1, axis=0) - V, axis=1)
    scale = max(1.0, float(np.max(np.abs(V))))
    for tol in (edge_tol, -1.0):
        rows = [r for L, r in zip(edge_len, lab) if L > tol * scale]
        if len(rows) < 3:
            continue
        if tol < 0:
            V2, lab2 = V, [rows.index(r) for r in lab]
        else:
            V2, lab2 = _clip_labels(A[rows], bl[rows], half)
            if len(lab2) < 3 or -1 in lab2 or np.any(V2 @ A.T - bl > 1e-9 + 1e-13 * scale):
                continue
        keep = np.linalg.norm(np.roll(V2, -1, axis=0) - V2, axis=1) > 0
        if keep.sum() < 3:
            continue
        return [rows[lab2[k]] for k in np.flatnonzero(keep)], V2[keep] + x0
    raise ValueError("degenerate polygon")


# ----------------------------------------------------------------------------------------------------
# One IRIS region
# ----------------------------------------------------------------------------------------------------


def _gather(pieces: ConvexPieces, idx: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Flat vertex indices of pieces ``idx`` and the offset of each piece in that flat list."""
    cnt = pieces.counts[idx]
    offs = np.cumsum(cnt) - cnt
    vidx = np.arange(int(cnt.sum()), dtype=np.int64) + np.repeat(pieces.start[idx] - offs, cnt)
    return vidx, offs


class _Pool:
    """Admitted pieces: their vertices, exact whitened distances and closest edge points."""

    def __init__(self) -> None:
        self.p = np.zeros(0, dtype=np.int64)
        self.V = np.zeros((0, 2))
        self.offs = np.zeros(0, dtype=np.int64)
        self.dist = np.zeros(0)
        self.Q = np.zeros((0, 2))
        self.q2 = np.zeros(0)
        self.tt = np.zeros(0)

    def add(self, p: NDArray[np.int64], V: FloatArray, offs: NDArray[np.int64], dist: FloatArray,
            Q: FloatArray, q2: FloatArray, tt: FloatArray) -> None:
        if not len(self.p):
            self.p, self.V, self.offs, self.dist, self.Q, self.q2, self.tt = p, V, offs, dist, Q, q2, tt
            return
        self.tt = np.concatenate([self.tt, tt])
        self.offs = np.concatenate([self.offs, offs + len(self.V)])
        self.p = np.concatenate([self.p, p])
        self.V = np.concatenate([self.V, V])
        self.dist = np.concatenate([self.dist, dist])
        self.Q = np.concatenate([self.Q, Q])
        self.q2 = np.concatenate([self.q2, q2])


def _outward_normal(p0: FloatArray, p1: FloatArray) -> FloatArray:
    """Outward unit normal of the edge p0 -> p1 of a CCW polygon."""
    ex, ey = p1[0] - p0[0], p1[1] - p0[1]
    n = math.hypot(ex, ey)
    return np.array([ey / n, -ex / n])


def _line_normal(Vp: FloatArray, i: int, t: float, a0: FloatArray) -> FloatArray:
    """Unit normal ``a`` (pointing from the ellipse into the piece) of the separating line of a CCW
    convex piece ``Vp`` whose closest point in the whitened frame is at parameter ``t`` of edge
    ``i -> i+1``; ``a0`` is the whitened tangent normal mapped back to the original frame.

    Inside an edge the tangent line *is* the edge's line, so its normal is taken from the edge vector
    (accurate even when the seed is 1e-9 m away, where ``a0`` would carry the rounding of a tiny
    vector). At a vertex ``a0`` is projected into the vertex's (inward) normal cone, so the line stays a
    supporting line of the piece.
    """
    k = len(Vp)
    if 0.0 < t < 1.0:
        return -_outward_normal(Vp[i], Vp[(i + 1) % k])
    v = i if t == 0.0 else (i + 1) % k
    n_prev = _outward_normal(Vp[(v - 1) % k], Vp[v])
    n_next = _outward_normal(Vp[v], Vp[(v + 1) % k])
    na = math.hypot(a0[0], a0[1])
    if not (na > 0 and math.isfinite(na)):
        u = n_prev + n_next
        return -u / math.hypot(u[0], u[1])
    u = -a0 / na  # outward direction at the vertex
    # in the outward normal cone, spanned counter-clockwise from n_prev to n_next, iff both crosses >= 0
    if n_prev[0] * u[1] - n_prev[1] * u[0] >= 0 and u[0] * n_next[1] - u[1] * n_next[0] >= 0:
        return -u
    return -(n_prev if u @ n_prev >= u @ n_next else n_next)


def _separating_planes(pieces: ConvexPieces, C: FloatArray, d: FloatArray, base_A: FloatArray,
                       base_b: FloatArray) -> tuple[FloatArray, FloatArray, bool]:
    """Deits & Tedrake's separating lines between the ellipse (C, d) and all pieces (local frame).

    ``base_A x <= base_b`` (the corridor) cuts pieces off too. Returns the new rows ``(A, b)`` and
    whether ``d`` lies inside or on a piece (then no rows are returned).

    Visiting order: a first chunk of pieces with the smallest lower bounds ``lb`` on the whitened
    distance is admitted; its pieces closer than the smallest ``lb`` outside the chunk become lines in
    order of exact distance. All other pieces are then filtered against those lines (a piece beyond
    a line of a closer piece is skipped, as in Deits' order) and the survivors join the pool, which is
    processed in order of exact distance to the end.
    """
    n = pieces.n
    if n == 0:
        return np.zeros((0, 2)), np.zeros(0), False
    W = np.linalg.inv(C)
    sig_max = float(np.linalg.norm(C, 2))
    w_norm = float(np.linalg.norm(W, 2))
    rel = pieces.center - d
    lb = np.maximum((np.sqrt(np.einsum("ij,ij->i", rel, rel)) - pieces.radius) / sig_max,
                    np.linalg.norm(rel @ W.T, axis=1) - pieces.radius * w_norm)
    planes_A = list(base_A)
    planes_b = list(base_b)
    out_A: list[FloatArray] = []
    out_b: list[float] = []
    pool = _Pool()

    def admit(new: NDArray[np.int64]) -> bool:
        """Filter pieces ``new`` against the lines so far and add the survivors to the pool;
        true if ``d`` is inside or on one of them."""
        PA = np.asarray(planes_A)
        PB = np.asarray(planes_b)
        circ = pieces.center[new] @ PA.T - pieces.radius[new, None] >= PB
        new = new[~circ.any(axis=1)]
        if not len(new):
            return False
        vidx, offs = _gather(pieces, new)
        V = pieces.vertices[vidx]
        keep = ~(np.minimum.reduceat(V @ PA.T, offs, axis=0) >= PB).any(axis=1)
        if not keep.all():
            new = new[keep]
            if not len(new):
                return False
            vidx, offs = _gather(pieces, new)
            V = pieces.vertices[vidx]
        # exact whitened distance from d to each piece: closest point of every edge, min per piece
        Y0 = (V - d) @ W.T
        e = (pieces.vertices[pieces.nxt[vidx]] - d) @ W.T - Y0
        ee = np.einsum("ij,ij->i", e, e)
        ye = np.einsum("ij,ij->i", Y0, e)
        tt = np.clip(np.divide(-ye, ee, out=np.zeros_like(ee), where=ee > 0), 0.0, 1.0)
        Q = Y0 + tt[:, None] * e
        q2 = np.einsum("ij,ij->i", Q, Q)
        dist = np.sqrt(np.minimum.reduceat(q2, offs))
        maybe = lb[new] <= 0
        if maybe.any():
            # d inside (or on) a CCW convex piece: every edge has d on its left (cross >= 0)
            cross = e[:, 1] * Y0[:, 0] - e[:, 0] * Y0[:, 1]
            if (np.minimum.reduceat(cross, offs)[maybe] >= 0).any() or (dist[maybe] == 0).any():
                return True
        pool.add(new, V, offs, dist, Q, q2, tt)
        return False

    def drain(bound: float) -> None:
        """Turn pool pieces into lines, nearest first, while they are closer than ``bound``."""
        if not len(pool.p):
            return
        dist = pool.dist.copy()
        ends = np.append(pool.offs[1:], len(pool.V))
        while True:
            j = int(np.argmin(dist))
            if not (dist[j] <= bound and dist[j] < np.inf):
                break
            o, o_end = pool.offs[j], ends[j]
            i = int(np.argmin(pool.q2[o:o_end]))
            a = _line_normal(pool.V[o:o_end], i, float(pool.tt[o + i]), W @ pool.Q[o + i])
            bj = float(np.min(pool.V[o:o_end] @ a))  # certified: every vertex of the piece is beyond
            out_A.append(a)
            out_b.append(bj)
            planes_A.append(a)
            planes_b.append(bj)
            cut = np.minimum.reduceat(pool.V @ a, pool.offs) >= bj
            cut[j] = True
            dist[cut] = np.inf
        keep = np.isfinite(dist)
        if not keep.all():
            cnt = (ends - pool.offs)[keep]
            vkeep = np.repeat(keep, ends - pool.offs)
            pool.p, pool.dist = pool.p[keep], pool.dist[keep]
            pool.V, pool.Q, pool.q2, pool.tt = pool.V[vkeep], pool.Q[vkeep], pool.q2[vkeep], pool.tt[vkeep]
            pool.offs = np.cumsum(cnt) - cnt

    k = min(_FIRST_CHUNK, n)
    if k < n:
        part = np.argpartition(lb, k)
        first, rest = part[:k], part[k:]
        bound = float(lb[part[k]])
    else:
        first, rest, bound = np.arange(n), np.zeros(0, dtype=np.int64), np.inf
    if admit(first):
        return np.zeros((0, 2)), np.zeros(0), True
    drain(bound)
    if len(rest):
        if admit(rest):
            return np.zeros((0, 2)), np.zeros(0), True
        drain(np.inf)
    return np.asarray(out_A).reshape(-1, 2), np.asarray(out_b, float), False


def grow_region(
    seed: ArrayLike,
    pieces: ConvexPieces | Sequence[shapely.Polygon],
    corridor_A: ArrayLike,
    corridor_b: ArrayLike,
    options: IrisOptions = IrisOptions(),
    region_id: int = 0,
) -> Region:
    """Grow one IRIS region from ``seed`` (EPSG:32118 metres) inside ``corridor_A x <= corridor_b``.

    ``pieces`` are convex obstacle pieces (:class:`ConvexPieces`) or the obstacle polygons themselves
    (decomposed here). Raises ``ValueError`` if the seed is inside or on an obstacle, or outside the
    corridor. See the module docstring for the algorithm.
    """
    pcs = _as_pieces(pieces)
    origin = pcs.origin
    seed = np.asarray(seed, float).reshape(2)
    s_loc = seed - origin
    CA = np.asarray(corridor_A, float)
    norms = np.linalg.norm(CA, axis=1)
    CA = CA / norms[:, None]
    Cb = np.asarray(corridor_b, float) / norms - CA @ origin
    if np.any(CA @ s_loc > Cb + 1e-9):
        raise ValueError(f"seed {format_xy(seed)} is outside the corridor")
    C = options.initial_radius_m * np.eye(2)
    d = s_loc.copy()
    area = math.pi * float(np.linalg.det(C))
    best: tuple[FloatArray, FloatArray, MvieResult] | None = None
    iterations = 0
    for it in range(options.max_iterations):
        PA, PB, inside = _separating_planes(pcs, C, d, CA, Cb)
        if inside:
            if it == 0:
                raise ValueError(f"seed {format_xy(seed)} is inside or on an obstacle")
            break
        A = np.vstack([CA, PA])
        b = np.concatenate([Cb, PB])
        if np.any(A @ s_loc > b + 1e-9):
            if it == 0:
                raise ValueError(f"seed {format_xy(seed)} is on an obstacle boundary")
            break  # the new polygon lost the seed: keep the previous one
        res = mvie(A, b, C0=C if it else None, d0=d, tol=max(options.mvie_iteration_tol, options.mvie_tol),
                   max_newton=options.mvie_max_newton)
        new_area = res.area
        best = (A, b, res)
        iterations = it + 1
        growth = (new_area - area) / area
        C, d, area = res.C, res.d, new_area
        if growth < options.termination_threshold:
            break
    assert best is not None
    A, b, res = best
    res = mvie_refine(A, b, res, tol=options.mvie_tol, max_newton=options.mvie_max_newton)
    Cf, df = res.C, res.d
    rows, verts = halfspace_polygon(A, b, s_loc if np.all(A @ s_loc <= b) else df)
    Ar = A[rows]
    br = b[rows] + Ar @ origin
    return Region(int(region_id), Ar, br, seed.copy(), Cf.copy(), df + origin, iterations, verts + origin)


# ----------------------------------------------------------------------------------------------------
# Decomposing a corridor
# ----------------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Decomposition:
    """Convex obstacle-free regions covering a corridor, with how they were obtained."""

    regions: tuple[Region, ...]
    corridor: CorridorGeometry
    options: IrisOptions
    n_obstacles: int
    n_pieces: int
    #: Grid seeds considered (gap-filling seeds are counted separately).
    seeds_tried: int
    #: Seeds grown into a region (grid and gap seeds).
    seeds_used: int
    #: Seeds skipped because they lie inside or on an obstacle.
    seeds_in_obstacle: int
    #: Seeds skipped because they lie in an already grown region.
    seeds_covered: int
    #: Seeds added by the gap-filling pass.
    gap_seeds: int
    #: Regions discarded as contained in another region or near-duplicates.
    regions_discarded: int
    free_area_m2: float
    covered_area_m2: float
    prep_s: float
    growth_s: float
    gap_fill_s: float
    filtering_s: float
    #: Growth time of each kept region, seconds (aligned with ``regions``).
    region_times_s: tuple[float, ...] = field(repr=False)
    #: Priority seeds (start, goal, ...) grown into a region before the grid.
    priority_seeds: int = 0
    #: Seeds added along the exact shortest path to join the start to the goal.
    path_seeds: int = 0
    #: Whether the kept regions' overlap graph joins the first and last priority seed (``None``: not
    #: asked, fewer than two priority seeds or ``connect_priority_seeds`` off).
    endpoints_connected: bool | None = None
    connect_s: float = 0.0

    @property
    def coverage(self) -> float:
        """area(union of regions) / area(corridor minus obstacles)."""
        return self.covered_area_m2 / self.free_area_m2 if self.free_area_m2 > 0 else 1.0

    @property
    def seeds_skipped(self) -> int:
        return self.seeds_in_obstacle + self.seeds_covered

    @property
    def total_s(self) -> float:
        return self.prep_s + self.growth_s + self.gap_fill_s + self.filtering_s + self.connect_s

    @property
    def timings(self) -> dict[str, float]:
        return {"prep": self.prep_s, "growth": self.growth_s, "gap_fill": self.gap_fill_s,
                "filtering": self.filtering_s, "connect": self.connect_s, "total": self.total_s}

    def summary(self) -> str:
        return (f"{len(self.regions)} regions from {self.seeds_used} seeds "
                f"({self.seeds_tried} grid seeds, {self.seeds_in_obstacle} in obstacles, "
                f"{self.seeds_covered} already covered, {self.gap_seeds} gap seeds, "
                f"{self.priority_seeds} priority and {self.path_seeds} path seeds, "
                f"{self.regions_discarded} discarded); coverage {100 * self.coverage:.2f} % "
                f"in {self.total_s:.2f} s")

    def save(self, path: str | Path) -> None:
        """Write the regions and this report as JSON (atomic; :func:`uamlit.decomposition.regions.save_regions`)."""
        c = self.corridor
        meta = {
            "kind": "uamlit.decomposition.iris.Decomposition",
            "corridor": {"start": list(c.start), "goal": list(c.goal), "half_width_m": c.half_width_m,
                         "end_margin_m": c.end_margin_m},
            "options": asdict(self.options),
            "region_times_s": list(self.region_times_s),
        }
        for f in fields(self):
            if f.name not in ("regions", "corridor", "options", "region_times_s"):
                meta[f.name] = getattr(self, f.name)
        save_regions(self.regions, path, meta)

    @classmethod
    def load(cls, path: str | Path) -> "Decomposition":
        regions, meta = load_regions(path)
        if meta.get("kind") != "uamlit.decomposition.iris.Decomposition":
            raise ValueError(f"{path} is not a saved uamlit.decomposition.iris.Decomposition")
        c = meta["corridor"]
        corridor = CorridorGeometry(tuple(c["start"]), tuple(c["goal"]), float(c["half_width_m"]),
                                    float(c["end_margin_m"]))
        kw = {f.name: meta[f.name] for f in fields(cls)  # files of older versions lack the newer fields
              if f.name not in ("regions", "corridor", "options", "region_times_s") and f.name in meta}
        known = {f.name for f in fields(IrisOptions)}
        options = IrisOptions(**{k: v for k, v in meta["options"].items() if k in known})
        return cls(tuple(regions), corridor, options, region_times_s=tuple(
            meta["region_times_s"]), **kw)


def _covers(region: Region, pts: FloatArray, tol: float = 0.0) -> NDArray[np.bool_]:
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


def _overlap_labels(regions: Sequence[Region], overlap_m2: float) -> NDArray[np.int64]:
    """Connected-component label of every region in the graph joining regions that overlap by more
    than ``overlap_m2``."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = len(regions)
    if n == 0:
        return np.zeros(0, np.int64)
    polys = np.array([r.polygon for r in regions], dtype=object)
    a, b = shapely.STRtree(polys).query(polys, predicate="intersects")
    a, b = a[a < b], b[a < b]
    if len(a):
        ok = shapely.area(shapely.intersection(polys[a], polys[b])) > overlap_m2
        a, b = a[ok], b[ok]
    adj = coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n))
    return connected_components(adj, directed=False)[1].astype(np.int64)


def _containing(regions: Sequence[Region], pts: FloatArray, tol: float = 1e-6) -> NDArray[np.bool_]:
    """``(n_points, n_regions)``: whether each point lies in each region (``A x <= b + tol``)."""
    if not regions:
        return np.zeros((len(pts), 0), bool)
    return np.stack([_covers(r, pts, tol) for r in regions], axis=1)


def endpoints_joined(regions: Sequence[Region], a: ArrayLike, b: ArrayLike, overlap_m2: float = 1.0,
                     contain_tol_m: float = 1e-6) -> bool:
    """Whether a chain of regions, consecutive ones overlapping by more than ``overlap_m2``, leads from a
    region holding ``a`` to one holding ``b`` (the connectivity :func:`uamlit.planning.gcs.build_graph` needs)."""
    ends = np.asarray([a, b], float).reshape(2, 2)
    inside = _containing(regions, ends, contain_tol_m)
    labels = _overlap_labels(regions, overlap_m2)
    return bool(set(labels[inside[0]]) & set(labels[inside[1]]))


def _polyline_samples(path: FloatArray, step: float) -> FloatArray:
    """Points along a polyline, its vertices included, consecutive ones at most ``step`` apart."""
    out = [path[:1]]
    for p, q in zip(path[:-1], path[1:]):
        k = max(1, math.ceil(float(np.hypot(*(q - p))) / step))
        out.append(p + np.linspace(0.0, 1.0, k + 1)[1:, None] * (q - p))
    return np.concatenate(out)


def _connect_seeds(regions: Sequence[Region], samples: FloatArray, overlap_m2: float) -> FloatArray:
    """Seeds that may join the regions along a path sampled by ``samples``: every sample no region holds,
    and the midpoint of every pair of consecutive samples whose regions lie in different components."""
    inside = _containing(regions, samples)
    labels = _overlap_labels(regions, overlap_m2)
    comps = [set(labels[row]) for row in inside]
    seeds = [samples[i] for i in range(len(samples)) if not comps[i]]
    seeds += [0.5 * (samples[i] + samples[i + 1]) for i in range(len(samples) - 1)
              if comps[i] and comps[i + 1] and not comps[i] & comps[i + 1]]
    return np.asarray(seeds, float).reshape(-1, 2)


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
    polys = [p for g in obstacles for p in shapely.get_parts(g) if not p.is_empty]
    rect = corridor.polygon
    CA, Cb = corridor.halfspaces
    origin = np.asarray(corridor.start, float)
    pieces = ConvexPieces.from_polygons(polys, origin=origin)
    if pieces.n:
        # pieces entirely outside the corridor can never matter (the corridor lines cut them off)
        cbl = Cb - CA @ origin
        vals = np.minimum.reduceat(pieces.vertices @ CA.T, pieces.start[:-1], axis=0)
        pieces = pieces.subset(~(vals >= cbl).any(axis=1))
    obst_tree = shapely.STRtree(polys)
    obst_union = shapely.union_all(polys) if polys else shapely.Polygon()
    free = rect.difference(obst_union)
    free_area = float(free.area)
    prio_xy = (np.zeros((0, 2)) if priority_seeds is None else np.asarray(priority_seeds, float).reshape(-1, 2))
    grid_xy = (corridor.seed_grid(options.spacing_m) if seeds is None
               else np.asarray(seeds, float).reshape(-1, 2))
    seed_xy = np.concatenate([prio_xy, grid_xy])
    n_prio = len(prio_xy)

    def usable(xy: FloatArray) -> NDArray[np.bool_]:
        """Whether seeds are in the corridor and touch no obstacle (shapely's test)."""
        pts = shapely.points(xy)
        ok = shapely.covers(rect, pts)
        if polys:
            ok[np.unique(obst_tree.query(pts, predicate="intersects")[0])] = False
        return ok

    in_obst = ~usable(seed_xy)
    t1 = time.perf_counter()

    regions: list[Region] = []
    times: list[float] = []

    def grow(xy: FloatArray) -> Region | None:
        ts = time.perf_counter()
        try:
            reg = grow_region(xy, pieces, CA, Cb, options, region_id=len(regions))
        except ValueError:  # touches an obstacle within rounding (shapely saw it just outside)
            return None
        times.append(time.perf_counter() - ts)
        regions.append(reg)
        return reg

    covered = np.zeros(len(seed_xy), bool)
    n_covered = 0
    prio_region: dict[int, int] = {}  # priority seed -> index of the region grown from it
    for k in range(len(seed_xy)):
        if in_obst[k]:
            continue
        if covered[k]:
            n_covered += k >= n_prio
            continue
        reg = grow(seed_xy[k])
        if reg is None:
            in_obst[k] = True
            continue
        if k < n_prio:
            prio_region[k] = len(regions) - 1
        rest = slice(k + 1, None)
        covered[rest] |= _covers(reg, seed_xy[rest])
    t2 = time.perf_counter()

    # gap filling: seed the largest uncovered free components until the coverage target is reached
    union = shapely.union_all([r.polygon for r in regions]) if regions else shapely.Polygon()
    n_gap = 0
    if options.target_coverage is not None and free_area > 0:
        for _ in range(options.max_gap_rounds):
            if union.area / free_area >= options.target_coverage:
                break
            gaps = shapely.get_parts(free.difference(union))
            gaps = [g for g in gaps if g.area >= options.min_gap_area_m2]
            if not gaps:
                break
            gaps.sort(key=lambda g: (-g.area, g.bounds))
            new_regions = []
            for g in gaps[: options.gap_seeds_per_round]:
                tol_c = max(0.01, 1e-3 * math.sqrt(g.area))
                circle = shapely.maximum_inscribed_circle(g, tol_c)
                xy = np.asarray(circle.coords[0], float)
                if not g.contains(shapely.Point(xy)):
                    xy = np.asarray(g.representative_point().coords[0], float)
                if not usable(xy[None])[0] or any(_covers(r, xy[None])[0] for r in regions):
                    continue
                reg = grow(xy)
                if reg is None:
                    continue
                new_regions.append(reg.polygon)
                n_gap += 1
            if not new_regions:
                break
            union = shapely.union_all([union, *new_regions])
    t3 = time.perf_counter()

    def kept_regions() -> list[int]:
        """The filtered regions, plus any priority seed's own region when no kept region holds the
        seed (a near-duplicate may be dropped in favour of one that misses it)."""
        kept = _filter_regions(regions, options)
        for k, j in prio_region.items():
            if not any(_covers(regions[i], seed_xy[k:k + 1])[0] for i in kept):
                kept.append(j)
        return sorted(kept)

    kept = kept_regions()
    t4 = time.perf_counter()

    # joining the start to the goal: seed along the exact shortest path through the free space
    joined: bool | None = None
    n_path = 0
    if options.connect_priority_seeds and n_prio >= 2:
        a, b = prio_xy[0], prio_xy[-1]
        joined = endpoints_joined([regions[i] for i in kept], a, b, options.connect_overlap_m2)
        path = None
        if not joined and not in_obst[0] and not in_obst[n_prio - 1]:
            path = channel_path(free, a, b)  # None: the polygonal free space does not join them
        step = options.connect_step_m
        for _ in range(options.max_connect_rounds if path is not None else 0):
            if joined:
                break
            cand = _connect_seeds([regions[i] for i in kept], _polyline_samples(path, step),
                                  options.connect_overlap_m2)
            cand = cand[usable(cand)] if len(cand) else cand
            grown_now = 0
            for xy in cand:
                if any(_covers(regions[i], xy[None])[0] for i in range(len(regions) - grown_now, len(regions))):
                    continue  # held by a region grown in this round
                grown_now += grow(xy) is not None
            n_path += grown_now
            step /= 2
            if grown_now == 0:
                continue
            kept = kept_regions()
            joined = endpoints_joined([regions[i] for i in kept], a, b, options.connect_overlap_m2)
    t5 = time.perf_counter() if joined is not None else t4

    final = [Region(i, r.A, r.b, r.seed, r.C, r.d, r.iterations, r.vertices)
             for i, r in enumerate(regions[k] for k in kept)]
    union = shapely.union_all([r.polygon for r in final]) if final else shapely.Polygon()
    covered_area = float(union.intersection(rect).area)
    t6 = time.perf_counter()
    return Decomposition(
        regions=tuple(final), corridor=corridor, options=options, n_obstacles=len(polys),
        n_pieces=pieces.n, seeds_tried=len(grid_xy), seeds_used=len(regions),
        seeds_in_obstacle=int(in_obst[n_prio:].sum()), seeds_covered=n_covered, gap_seeds=n_gap,
        regions_discarded=len(regions) - len(kept), free_area_m2=free_area, covered_area_m2=covered_area,
        prep_s=t1 - t0, growth_s=t2 - t1, gap_fill_s=t3 - t2, filtering_s=(t4 - t3) + (t6 - t5),
        region_times_s=tuple(times[k] for k in kept), priority_seeds=len(prio_region), path_seeds=n_path,
        endpoints_connected=joined, connect_s=t5 - t4,
    )
