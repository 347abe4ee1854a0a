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
   skipped. ``b`` is taken as the minimum of ``a.v`` over the piece's vertices, which is the tangent value
   for a convex piece and makes the line *certify* separation in floating point: every vertex, hence the
   whole piece, lies on the far side. The lines intersected with the corridor rectangle give a convex
   polygon ``P = {x : A x <= b}`` that contains ``E`` and touches no obstacle.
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
cheap lower bound on its whitened distance from its bounding circle; pieces are admitted in chunks of
increasing lower bound, tested against the lines found so far (bounding circle first, then all
vertices), and the survivors' exact whitened distances are computed at once (closest point of every edge,
``reduceat`` per piece). A piece is turned into a line only once no un-admitted piece can be closer, so
the visiting order is exactly Deits & Tedrake's order of whitened distance, while far pieces (nearly all
of them, once the polygon is closed) cost one bounding-circle test. Only the short loop over the lines
added is in Python.

**Ellipse solver** (:func:`mvie`). In 2-D the inscribed-ellipse problem has five unknowns
``z = (C11, C12, C22, d1, d2)``. It is solved by a barrier method: damped Newton on
``-t log det C - sum_i log((b_i - a_i.d)^2 - |C a_i|^2)``, the self-concordant barrier of the
second-order cones, for ``t = t0, mu t0, ...``. On the central path the objective is within ``2 m / t``
of the optimum, so stopping at ``t >= 2 m / mvie_tol`` bounds the relative area error by about
``mvie_tol``; the returned ellipse is strictly inside the polygon. :func:`mvie_cvxpy` (CVXPY + Clarabel)
is the reference the tests compare against.

**Decomposing a corridor** (:func:`decompose`). Seeds are visited in the order of
:meth:`uamlit.geo.CorridorGeometry.seed_grid` (centre line first). A seed inside or on an obstacle, or
inside a region already grown, is skipped. Afterwards a region is discarded if all its vertices lie in
another region (within ``containment_tol_m``) or if it is a near-duplicate of a region kept earlier:
``area(P xor Q) <= duplicate_tol * max(area P, area Q)``. When the coverage ``area(union of regions) /
area(corridor minus obstacles)`` is below ``target_coverage``, a gap-filling pass adds seeds at the
centres of the maximum inscribed circles of the largest uncovered free components and grows regions
from them (rounds of ``gap_seeds_per_round`` seeds, at most ``max_gap_rounds`` rounds). Everything is
deterministic.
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

from uamlit.geo import CorridorGeometry
from uamlit.params import CorridorOptions
from uamlit.regions import Region, load_regions, save_regions

__all__ = [
    "IrisOptions",
    "ConvexPieces",
    "MvieResult",
    "Decomposition",
    "convex_pieces",
    "mvie",
    "mvie_cvxpy",
    "chebyshev_center",
    "halfspace_polygon",
    "grow_region",
    "decompose",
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
    #: Relative accuracy of the inscribed-ellipse area (barrier duality-gap bound).
    mvie_tol: float = 1e-6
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

    def __post_init__(self) -> None:
        if not (0 < self.termination_threshold < 1):
            raise ValueError("termination_threshold must be in (0, 1)")
        if self.max_iterations < 1:
            raise ValueError("max_iterations must be at least 1")
        if self.initial_radius_m <= 0:
            raise ValueError("initial_radius_m must be positive")
        if not (0 < self.mvie_tol < 0.1):
            raise ValueError("mvie_tol must be in (0, 0.1)")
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
    index: dict[tuple[float, float], int] = {}
    pts: list[tuple[float, float]] = []
    cycles: list[list[int]] = []
    for tri in tris:
        ring = _ring(tri.exterior.coords)
        if len(ring) != 3:
            continue
        (x0, y0), (x1, y1), (x2, y2) = ring
        area2 = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
        if area2 == 0:
            continue
        if area2 < 0:
            ring = ring[::-1]
        cyc = []
        for x, y in ring:
            key = (float(x), float(y))
            if key not in index:
                index[key] = len(pts)
                pts.append(key)
            cyc.append(index[key])
        cycles.append(cyc)
    merged = _merge_convex(cycles, pts)
    arr = np.asarray(pts, float)
    return [arr[c] for c in merged]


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
        center = np.array([v.mean(axis=0) for v in (verts[start[k]:start[k + 1]] for k in range(len(parts)))])
        center = center.reshape(-1, 2)
        radius = np.zeros(len(parts))
        if len(parts):
            dist = np.linalg.norm(verts - np.repeat(center, counts, axis=0), axis=1)
            radius = np.maximum.reduceat(dist, start[:-1]) * (1 + 1e-12) + _CIRCLE_MARGIN_M
        return cls(origin, verts, start, nxt, np.asarray(owners, dtype=np.int64), center, radius, n_polygons)

    def subset(self, keep: NDArray[np.bool_]) -> "ConvexPieces":
        """The pieces where ``keep`` is true (same origin)."""
        idx = np.flatnonzero(keep)
        parts = [self.vertices[self.start[k]:self.start[k + 1]] + self.origin for k in idx]
        return ConvexPieces._from_arrays(parts, list(self.owner[idx]), self.origin, self.n_polygons)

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

    @property
    def area(self) -> float:
        return float(math.pi * np.linalg.det(self.C))


def chebyshev_center(A: ArrayLike, b: ArrayLike) -> tuple[FloatArray, float]:
    """Centre and radius of the largest disc in ``{A x <= b}`` (rows of ``A`` normalised here), by LP."""
    from scipy.optimize import linprog

    A = np.asarray(A, float)
    b = np.asarray(b, float)
    norms = np.linalg.norm(A, axis=1)
    x0 = np.zeros(2)
    # Shift to a nearby point for conditioning: the least-squares point of the active-ish rows.
    an, bn = A / norms[:, None], b / norms
    res = linprog(c=[0.0, 0.0, -1.0], A_ub=np.hstack([an, np.ones((len(bn), 1))]), b_ub=bn - an @ x0,
                  bounds=[(None, None), (None, None), (0, None)], method="highs")
    if res.status != 0:
        raise ValueError(f"polygon has no interior or is unbounded ({res.message})")
    return x0 + res.x[:2], float(res.x[2])


def _mvie_barrier(A: FloatArray, b: FloatArray, C0: FloatArray, tol: float,
                  max_newton: int) -> tuple[FloatArray, FloatArray, int]:
    """Barrier method in a normalised frame where the start is (C0, 0); returns (C, d, Newton steps)."""
    m = len(b)
    a1, a2 = A[:, 0], A[:, 1]
    zero = np.zeros(m)
    ls = np.stack([zero, zero, zero, -a1, -a2], axis=1)
    lu1 = np.stack([a1, a2, zero, zero, zero], axis=1)
    lu2 = np.stack([zero, a1, a2, zero, zero], axis=1)
    # K_i = L_i^T J L_i with J = diag(1, -1, -1): the constant part of each cone barrier's Hessian.
    K = (ls[:, :, None] * ls[:, None, :] - lu1[:, :, None] * lu1[:, None, :]
         - lu2[:, :, None] * lu2[:, None, :]).reshape(m, 25)
    hess_d = np.array([[0.0, 0, 1], [0, -2, 0], [1, 0, 0]])
    z = np.array([C0[0, 0], C0[0, 1], C0[1, 1], 0.0, 0.0])
    t = 1.0
    t_final = 2.0 * m / tol
    mu = 30.0
    steps = 0

    def feasible(z: FloatArray) -> bool:
        p, q, r, d1, d2 = z
        s = b - a1 * d1 - a2 * d2
        w = s * s - (p * a1 + q * a2) ** 2 - (q * a1 + r * a2) ** 2
        return p > 0 and p * r - q * q > 0 and bool(np.all(s > 0)) and bool(np.all(w > 0))

    while True:
        final = t >= t_final
        eps = 1e-10 if final else 1e-3
        for _ in range(60):
            p, q, r, d1, d2 = z
            s = b - a1 * d1 - a2 * d2
            u1 = p * a1 + q * a2
            u2 = q * a1 + r * a2
            w = s * s - u1 * u1 - u2 * u2
            gs, g1, g2 = s / w, -u1 / w, -u2 / w
            h = np.stack([g1 * a1, g1 * a2 + g2 * a1, g2 * a2, -gs * a1, -gs * a2], axis=1)
            grad = -2.0 * h.sum(axis=0)
            hess = (-2.0 * (1.0 / w) @ K).reshape(5, 5) + 4.0 * (h.T @ h)
            D = p * r - q * q
            dD = np.array([r, -2 * q, p])
            grad[:3] -= t * dD / D
            hess[:3, :3] += t * (np.outer(dD, dD) / (D * D) - hess_d / D)
            try:
                step = -np.linalg.solve(hess, grad)
            except np.linalg.LinAlgError:
                step = -np.linalg.lstsq(hess, grad, rcond=None)[0]
            lam2 = float(-grad @ step)
            steps += 1
            if lam2 <= 2 * eps:
                z = z + step
                if not feasible(z):
                    z = z - step
                break
            lam = math.sqrt(max(lam2, 0.0))
            alpha = 1.0 if lam < 0.25 else 1.0 / (1.0 + lam)
            znew = z + alpha * step
            while not feasible(znew):
                alpha *= 0.5
                if alpha < 1e-12:
                    znew = z
                    break
                znew = z + alpha * step
            z = znew
            if steps >= max_newton:
                break
        if final or steps >= max_newton:
            break
        t = min(t * mu, t_final)
    p, q, r, d1, d2 = z
    return np.array([[p, q], [q, r]]), np.array([d1, d2]), steps


def mvie(A: ArrayLike, b: ArrayLike, C0: ArrayLike | None = None, d0: ArrayLike | None = None,
         tol: float = 1e-6, max_newton: int = 300) -> MvieResult:
    """Maximum-area ellipse ``{C u + d : |u| <= 1}`` inscribed in the polygon ``{A x <= b}``.

    ``max log det C`` s.t. ``|C a_i| + a_i.d <= b_i``, solved by the dedicated 5-variable barrier method
    of the module docstring. ``(C0, d0)`` is an optional strictly feasible start (e.g. the previous IRIS
    ellipse); if it is missing or infeasible, the Chebyshev centre's half-radius disc is used. Rows of
    ``A`` need not be normalised. The area is accurate to about ``tol`` (relative).
    """
    A = np.asarray(A, float)
    b = np.asarray(b, float)
    norms = np.linalg.norm(A, axis=1)
    if np.any(norms == 0):
        raise ValueError("zero row in A")
    A, b = A / norms[:, None], b / norms
    start: tuple[FloatArray, FloatArray] | None = None
    if d0 is not None:
        d0 = np.asarray(d0, float)
        s = b - A @ d0
        if np.all(s > 0):
            if C0 is None:
                C0 = np.eye(2) * s.min()
            C0 = np.asarray(C0, float)
            C0 = 0.5 * (C0 + C0.T)
            ev = np.linalg.eigvalsh(C0)
            if ev[0] > 0:
                reach = np.linalg.norm(A @ C0, axis=1)
                ratio = float(np.min(s / reach))
                scale = 0.9 * min(1.0, ratio)
                if scale > 1e-9 and ev[0] * scale > 1e-12 * ev[1]:
                    start = (C0 * scale, d0)
    if start is None:
        centre, radius = chebyshev_center(A, b)
        if radius <= 0:
            raise ValueError("polygon has an empty interior")
        start = (0.5 * radius * np.eye(2), centre)
    C0, d0 = start
    L = math.sqrt(float(np.linalg.det(C0)))
    bl = (b - A @ d0) / L
    C, d, steps = _mvie_barrier(A, bl, C0 / L, tol, max_newton)
    return MvieResult(C * L, d0 + d * L, steps)


def mvie_cvxpy(A: ArrayLike, b: ArrayLike, solver: str = "CLARABEL") -> MvieResult:
    """Reference: the same inscribed-ellipse problem in CVXPY (``log_det`` + second-order cones)."""
    import cvxpy as cp

    A = np.asarray(A, float)
    b = np.asarray(b, float)
    norms = np.linalg.norm(A, axis=1)
    A, b = A / norms[:, None], b / norms
    x0, r = chebyshev_center(A, b)
    scale = max(r, 1e-9)
    bl = (b - A @ x0) / scale
    C = cp.Variable((2, 2), PSD=True)
    d = cp.Variable(2)
    cons = [cp.norm(A @ C, axis=1) + A @ d <= bl]
    prob = cp.Problem(cp.Maximize(cp.log_det(C)), cons)
    prob.solve(solver=solver)
    if C.value is None:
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


def _line_vertices(A: FloatArray, b: FloatArray, rows: list[int]) -> FloatArray:
    """Vertices between consecutive lines of a CCW cycle of rows."""
    a1, b1 = A[rows], b[rows]
    a2, b2 = np.roll(a1, -1, axis=0), np.roll(b1, -1)
    det = a1[:, 0] * a2[:, 1] - a1[:, 1] * a2[:, 0]
    x = (b1 * a2[:, 1] - b2 * a1[:, 1]) / det
    y = (a1[:, 0] * b2 - a2[:, 0] * b1) / det
    return np.stack([x, y], axis=1)


def halfspace_polygon(A: ArrayLike, b: ArrayLike, interior_point: ArrayLike,
                      edge_tol: float = 1e-9) -> tuple[list[int], FloatArray]:
    """Non-redundant rows (in CCW edge order) and CCW vertices of the bounded polygon ``{A x <= b}``.

    ``interior_point`` (any point of the polygon) fixes the working frame. A row is kept when its edge is
    longer than ``edge_tol`` (metres) -- and every row with a non-degenerate edge is kept if dropping
    the short ones would change the polygon by more than ``1e-7`` m. Vertices are intersections of
    consecutive kept lines.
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
    for tol in (edge_tol, 0.0):
        rows: list[int] = []
        for L, r in zip(edge_len, lab):
            if L > tol * scale and (not rows or rows[-1] != r):
                rows.append(r)
        while len(rows) > 1 and rows[0] == rows[-1]:
            rows.pop()
        if len(rows) < 3:
            continue
        verts = _line_vertices(A, bl, rows)
        if np.all(np.isfinite(verts)) and np.all(verts @ A.T - bl <= 1e-7 * scale):
            return rows, verts + x0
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


def _separating_planes(pieces: ConvexPieces, C: FloatArray, d: FloatArray, base_A: FloatArray,
                       base_b: FloatArray, check_inside: bool) -> tuple[FloatArray, FloatArray, bool]:
    """Deits & Tedrake's separating lines between the ellipse (C, d) and all pieces (local frame).

    ``base_A x <= base_b`` (the corridor) cuts pieces off too. Returns the new rows and whether ``d``
    was found inside a piece.
    """
    n = pieces.n
    if n == 0:
        return np.zeros((0, 2)), np.zeros(0), False
    W = np.linalg.inv(C)
    sig_max = float(np.linalg.norm(C, 2))
    w_norm = float(np.linalg.norm(W, 2))
    rel = pieces.center - d
    lb = np.maximum((np.linalg.norm(rel, axis=1) - pieces.radius) / sig_max,
                    np.linalg.norm(rel @ W.T, axis=1) - pieces.radius * w_norm)
    order = np.argsort(lb, kind="stable")
    lb_sorted = lb[order]
    planes_A = list(base_A)
    planes_b = list(base_b)
    n_base = len(planes_b)
    out_A: list[FloatArray] = []
    out_b: list[float] = []
    # The pool: admitted, uncut, not yet used pieces, with their vertices and exact whitened distances.
    pool_p = np.zeros(0, dtype=np.int64)
    pool_v = np.zeros((0, 2))
    pool_offs = np.zeros(0, dtype=np.int64)
    pool_dist = np.zeros(0)
    pool_vi = np.zeros(0, dtype=np.int64)  # flat vertex index (into pieces) of each pool vertex
    pos = 0
    chunk = _FIRST_CHUNK
    inside_found = False
    while True:
        # --- admit the next chunk of pieces by lower bound
        if pos < n:
            new = order[pos:pos + chunk]
            pos += len(new)
            chunk *= 2
            PA = np.asarray(planes_A)
            PB = np.asarray(planes_b)
            circ = pieces.center[new] @ PA.T - pieces.radius[new, None] >= PB
            new = new[~circ.any(axis=1)]
            if len(new):
                vidx, offs = _gather(pieces, new)
                V = pieces.vertices[vidx]
                vals = np.minimum.reduceat(V @ PA.T, offs, axis=0)
                keep = ~(vals >= PB).any(axis=1)
                if not keep.all():
                    new = new[keep]
                    vidx, offs = _gather(pieces, new)
                    V = pieces.vertices[vidx]
            if len(new):
                # exact whitened distance from d to each piece (closest point over its edges)
                Y0 = (V - d) @ W.T
                nx = pieces.nxt[vidx]
                Y1 = (pieces.vertices[nx] - d) @ W.T
                e = Y1 - Y0
                ee = np.einsum("ij,ij->i", e, e)
                with np.errstate(invalid="ignore", divide="ignore"):
                    tt = np.where(ee > 0, -np.einsum("ij,ij->i", Y0, e) / ee, 0.0)
                tt = np.clip(tt, 0.0, 1.0)
                Q = Y0 + tt[:, None] * e
                dist = np.sqrt(np.minimum.reduceat(np.einsum("ij,ij->i", Q, Q), offs))
                if check_inside:
                    maybe = lb[new] <= 0
                    if maybe.any():
                        cross = e[:, 0] * (-Y0[:, 1]) - e[:, 1] * (-Y0[:, 0])
                        inside = np.minimum.reduceat(cross, offs) >= 0
                        if (inside & maybe).any():
                            inside_found = True
                            return np.zeros((0, 2)), np.zeros(0), True
                pool_offs = np.concatenate([pool_offs, offs + len(pool_v)])
                pool_p = np.concatenate([pool_p, new])
                pool_v = np.concatenate([pool_v, V])
                pool_vi = np.concatenate([pool_vi, vidx])
                pool_dist = np.concatenate([pool_dist, dist])
        bound = lb_sorted[pos] if pos < n else np.inf
        # --- turn pool pieces closer than every un-admitted piece into lines, nearest first
        while len(pool_p):
            j = int(np.argmin(pool_dist))
            if pool_dist[j] > bound:
                break
            o = pool_offs[j]
            o_end = pool_offs[j + 1] if j + 1 < len(pool_offs) else len(pool_v)
            Vj = pool_v[o:o_end]
            Y0 = (Vj - d) @ W.T
            Y1 = np.roll(Y0, -1, axis=0)
            e = Y1 - Y0
            ee = np.einsum("ij,ij->i", e, e)
            with np.errstate(invalid="ignore", divide="ignore"):
                tt = np.where(ee > 0, -np.einsum("ij,ij->i", Y0, e) / ee, 0.0)
            Q = Y0 + np.clip(tt, 0.0, 1.0)[:, None] * e
            ystar = Q[int(np.argmin(np.einsum("ij,ij->i", Q, Q)))]
            a = W.T @ ystar
            na = float(np.linalg.norm(a))
            if not np.isfinite(na) or na == 0.0:
                # d on the piece's boundary: use the direction from d to the piece's centre
                a = pieces.center[pool_p[j]] - d
                na = float(np.linalg.norm(a))
                if na == 0.0:
                    return np.zeros((0, 2)), np.zeros(0), True
            a = a / na
            bj = float(np.min(Vj @ a))
            out_A.append(a)
            out_b.append(bj)
            planes_A.append(a)
            planes_b.append(bj)
            # drop every pool piece that lies entirely beyond the new line (the piece j itself included)
            vals = np.minimum.reduceat(pool_v @ a, pool_offs)
            cut = vals >= bj
            cut[j] = True
            if cut.any():
                keep = ~cut
                vkeep = np.repeat(keep, np.diff(np.append(pool_offs, len(pool_v))))
                cnt = np.diff(np.append(pool_offs, len(pool_v)))[keep]
                pool_p = pool_p[keep]
                pool_dist = pool_dist[keep]
                pool_v = pool_v[vkeep]
                pool_vi = pool_vi[vkeep]
                pool_offs = (np.cumsum(cnt) - cnt).astype(np.int64)
        if pos >= n and not len(pool_p):
            break
    del n_base, inside_found
    return (np.asarray(out_A).reshape(-1, 2), np.asarray(out_b, float), False)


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
        raise ValueError(f"seed {seed.tolist()} is outside the corridor")
    C = options.initial_radius_m * np.eye(2)
    d = s_loc.copy()
    area = math.pi * float(np.linalg.det(C))
    best: tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None = None
    iterations = 0
    for it in range(options.max_iterations):
        PA, PB, inside = _separating_planes(pcs, C, d, CA, Cb, check_inside=True)
        if inside:
            if it == 0:
                raise ValueError(f"seed {seed.tolist()} is inside or on an obstacle")
            break
        A = np.vstack([CA, PA])
        b = np.concatenate([Cb, PB])
        if np.any(A @ s_loc > b + 1e-9):
            if it == 0:
                raise ValueError(f"seed {seed.tolist()} is on an obstacle boundary")
            break  # the new polygon lost the seed: keep the previous one
        res = mvie(A, b, C0=C if it else None, d0=d, tol=options.mvie_tol, max_newton=options.mvie_max_newton)
        new_area = res.area
        best = (A, b, res.C, res.d)
        iterations = it + 1
        growth = (new_area - area) / area
        C, d, area = res.C, res.d, new_area
        if growth < options.termination_threshold:
            break
    assert best is not None
    A, b, Cf, df = best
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

    @property
    def coverage(self) -> float:
        """area(union of regions) / area(corridor minus obstacles)."""
        return self.covered_area_m2 / self.free_area_m2 if self.free_area_m2 > 0 else 1.0

    @property
    def seeds_skipped(self) -> int:
        return self.seeds_in_obstacle + self.seeds_covered

    @property
    def total_s(self) -> float:
        return self.prep_s + self.growth_s + self.gap_fill_s + self.filtering_s

    @property
    def timings(self) -> dict[str, float]:
        return {"prep": self.prep_s, "growth": self.growth_s, "gap_fill": self.gap_fill_s,
                "filtering": self.filtering_s, "total": self.total_s}

    def summary(self) -> str:
        return (f"{len(self.regions)} regions from {self.seeds_used} seeds "
                f"({self.seeds_tried} grid seeds, {self.seeds_in_obstacle} in obstacles, "
                f"{self.seeds_covered} already covered, {self.gap_seeds} gap seeds, "
                f"{self.regions_discarded} discarded); coverage {100 * self.coverage:.2f} % "
                f"in {self.total_s:.2f} s")

    def save(self, path: str | Path) -> None:
        """Write the regions and this report as JSON (atomic; :func:`uamlit.regions.save_regions`)."""
        c = self.corridor
        meta = {
            "kind": "uamlit.iris.Decomposition",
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
        if meta.get("kind") != "uamlit.iris.Decomposition":
            raise ValueError(f"{path} is not a saved uamlit.iris.Decomposition")
        c = meta["corridor"]
        corridor = CorridorGeometry(tuple(c["start"]), tuple(c["goal"]), float(c["half_width_m"]),
                                    float(c["end_margin_m"]))
        kw = {f.name: meta[f.name] for f in fields(cls)
              if f.name not in ("regions", "corridor", "options", "region_times_s")}
        return cls(tuple(regions), corridor, IrisOptions(**meta["options"]), region_times_s=tuple(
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


def decompose(
    obstacles: Sequence[shapely.Polygon],
    corridor: CorridorGeometry,
    options: IrisOptions = IrisOptions(),
    seeds: ArrayLike | None = None,
) -> Decomposition:
    """Cover the obstacle-free part of ``corridor`` with IRIS regions (paper Section III-A).

    ``obstacles`` are buffered planforms in EPSG:32118 metres (any shape; MultiPolygons are exploded).
    ``seeds`` default to ``corridor.seed_grid(options.spacing_m)``. See the module docstring.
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
    seed_xy = (corridor.seed_grid(options.spacing_m) if seeds is None
               else np.asarray(seeds, float).reshape(-1, 2))
    pts = shapely.points(seed_xy)
    in_obst = np.zeros(len(seed_xy), bool)
    if polys:
        hit = obst_tree.query(pts, predicate="intersects")
        in_obst[np.unique(hit[0])] = True
    in_obst |= ~shapely.covers(rect, pts)
    t1 = time.perf_counter()

    regions: list[Region] = []
    times: list[float] = []
    covered = np.zeros(len(seed_xy), bool)
    n_covered = 0
    for k in range(len(seed_xy)):
        if in_obst[k]:
            continue
        if covered[k]:
            n_covered += 1
            continue
        ts = time.perf_counter()
        reg = grow_region(seed_xy[k], pieces, CA, Cb, options, region_id=len(regions))
        times.append(time.perf_counter() - ts)
        regions.append(reg)
        rest = slice(k + 1, None)
        covered[rest] |= _covers(reg, seed_xy[rest])
    n_grid_used = len(regions)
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
                p = shapely.Point(xy)
                if len(obst_tree.query(p, predicate="intersects")) or not rect.covers(p):
                    continue
                if any(_covers(r, xy[None])[0] for r in regions):
                    continue
                ts = time.perf_counter()
                try:
                    reg = grow_region(xy, pieces, CA, Cb, options, region_id=len(regions))
                except ValueError:
                    continue
                times.append(time.perf_counter() - ts)
                regions.append(reg)
                new_regions.append(reg.polygon)
                n_gap += 1
            if not new_regions:
                break
            union = shapely.union_all([union, *new_regions])
    t3 = time.perf_counter()

    kept = _filter_regions(regions, options)
    final = [Region(i, r.A, r.b, r.seed, r.C, r.d, r.iterations, r.vertices)
             for i, r in enumerate(regions[k] for k in kept)]
    if len(kept) != len(regions):
        union = shapely.union_all([r.polygon for r in final]) if final else shapely.Polygon()
    covered_area = float(union.intersection(rect).area)
    t4 = time.perf_counter()
    return Decomposition(
        regions=tuple(final), corridor=corridor, options=options, n_obstacles=len(polys),
        n_pieces=pieces.n, seeds_tried=len(seed_xy), seeds_used=len(regions),
        seeds_in_obstacle=int(in_obst.sum()), seeds_covered=n_covered, gap_seeds=n_gap,
        regions_discarded=len(regions) - len(kept), free_area_m2=free_area, covered_area_m2=covered_area,
        prep_s=t1 - t0, growth_s=t2 - t1, gap_fill_s=t3 - t2, filtering_s=t4 - t3,
        region_times_s=tuple(times[k] for k in kept),
    )
