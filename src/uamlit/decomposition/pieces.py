"""The obstacles in exact convex pieces (:class:`ConvexPieces`), the form IRIS separates the ellipse from.

Buffered planforms are not convex and may have holes. Each is split *exactly* into convex pieces whose
union is the planform: a planform that is already convex (convex-hull area exceeding its area by at most
``1e-6 m^2``) is one piece; otherwise GEOS's constrained Delaunay triangulation
(``shapely.constrained_delaunay_triangles``, no Steiner points, holes respected) is computed and adjacent
triangles are merged greedily, longest shared diagonal first, whenever the union stays convex
(Hertel-Mehlhorn; at most four times the minimum number of convex pieces). No hulls, circles or
simplifications are used, so no free space is lost. Because the separating lines are certified against
vertices (:mod:`uamlit.decomposition.halfspaces`), correctness never depends on a piece being exactly
convex in floating point.

Pieces are stored as flat vertex arrays in a local frame, each with a bounding circle, so that the plane
step can treat all of them at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

__all__ = ["ConvexPieces", "convex_pieces"]

FloatArray = NDArray[np.float64]

#: Convexity tolerance of a planform: convex-hull area minus area, m^2.
_CONVEX_AREA_TOL_M2 = 1e-6
#: Relative cross-product tolerance of the merge step's convexity test (an angle of ~1e-12 rad).
_MERGE_CROSS_TOL = 1e-12
#: Extra margin of the bounding-circle cut test, m (absorbs rounding in centre and radius).
_CIRCLE_MARGIN_M = 1e-7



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
