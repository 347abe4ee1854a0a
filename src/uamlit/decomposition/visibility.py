"""The exact shortest obstacle-free path in the plane (a visibility graph with lazily added obstacles).

The shortest path between two points among polygonal obstacles is a polyline whose bends are obstacle
vertices, so it is the shortest path in the *visibility graph*: nodes are the two end points and the
obstacle vertices, edges join mutually visible nodes, weighted by length.

A visibility graph over every vertex of a few hundred buffered planforms is large, so obstacles are added
lazily: solve with the obstacles in an active set (initially empty: the straight line), add every
obstacle the resulting path crosses, repeat. The path avoiding a subset of the obstacles is never longer
than the true one, so each iterate is a lower bound on the true length, and the first iterate that crosses
no obstacle *is* the true shortest path. Paths may touch obstacle boundaries (they run along edges and
through vertices); "crossing" means entering the interior, tested against the polygons shrunk by ``tol_m``.

**Travel time in wind.** The same holds for any edge cost that is a convex, positively homogeneous
function of the edge's displacement (a gauge, such as the least time of a straight piece at a given
airspeed in a constant wind, Eq. 18): straight pieces are shortest in a gauge too, a taut path bends only
tangentially at convex vertices, and ignoring obstacles never lengthens the optimum. ``edge_cost`` gives
that cost; :attr:`ShortestPath.cost` is the path's total in it (the length without one).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra


@dataclass(frozen=True, eq=False)
class ShortestPath:
    """The shortest obstacle-free path: its length (m), its polyline and how it was found."""

    length_m: float
    path: NDArray[np.float64]
    iterations: int
    n_active_obstacles: int
    #: The path's total in ``edge_cost`` (its length without one).
    cost: float = 0.0

#: An edge cost: displacements (k, 2) -> costs (k,), convex and positively homogeneous.
EdgeCost = Callable[[NDArray[np.float64]], NDArray[np.float64]]


def _length(d: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.hypot(d[..., 0], d[..., 1])


def _vertices(polys: Sequence[shapely.Polygon]) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The convex vertices of the union of ``polys`` (the only places a shortest path can bend), each with
    its two ring neighbours: (vertices, previous, next), all (k, 2)."""
    empty = np.zeros((0, 2))
    if not polys:
        return empty, empty, empty
    union = shapely.union_all(polys)
    out: list[tuple[NDArray, NDArray, NDArray]] = []
    for p in getattr(union, "geoms", [union]):
        p = shapely.geometry.polygon.orient(p, 1.0)  # exterior counter-clockwise, holes clockwise
        for ring in (p.exterior, *p.interiors):
            v = np.asarray(ring.coords)[:-1]
            prev, nxt = np.roll(v, 1, axis=0), np.roll(v, -1, axis=0)
            # The obstacle lies on the left of both kinds of ring, so a left turn is a convex obstacle vertex.
            convex = _cross(v - prev, nxt - v) > 0
            out.append((v[convex], prev[convex], nxt[convex]))
    if not out:
        return empty, empty, empty
    return tuple(np.concatenate(a) for a in zip(*out))  # type: ignore[return-value]


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _tangent(d: NDArray, v: NDArray, prev: NDArray, nxt: NDArray, tol: float = 1e-9) -> NDArray[np.bool_]:
    """Whether the line through vertex ``v`` with direction ``d`` keeps both ring neighbours on one side
    (a shortest path can only pass a convex vertex tangentially)."""
    a, b = _cross(d, prev - v), _cross(d, nxt - v)
    return a * b >= -tol * np.hypot(*d.T) ** 2


def _solve(nodes: NDArray[np.float64], prev: NDArray[np.float64], nxt: NDArray[np.float64],
           shrunk: Sequence[shapely.Geometry], edge_cost: EdgeCost = _length) -> NDArray[np.int64] | None:
    """Dijkstra on the tangent visibility graph; nodes 0 and 1 are start and goal (no neighbours)."""
    n = len(nodes)
    i, j = np.triu_indices(n, k=1)
    d = nodes[j] - nodes[i]
    ok = np.ones(len(i), bool)
    vi, vj = i >= 2, j >= 2
    ok[vi] &= _tangent(d[vi], nodes[i[vi]], prev[i[vi] - 2], nxt[i[vi] - 2])
    ok[vj] &= _tangent(d[vj], nodes[j[vj]], prev[j[vj] - 2], nxt[j[vj] - 2])
    i, j = i[ok], j[ok]
    if len(shrunk):
        lines = shapely.linestrings(np.stack([nodes[i], nodes[j]], axis=1))
        hit_line, _ = shapely.STRtree(shrunk).query(lines, predicate="intersects")
        free = np.ones(len(i), bool)
        free[np.unique(hit_line)] = False
        i, j = i[free], j[free]
    d = nodes[j] - nodes[i]
    g = coo_matrix((np.r_[edge_cost(d), edge_cost(-d)], (np.r_[i, j], np.r_[j, i])), shape=(n, n)).tocsr()
    dist, pred = dijkstra(g, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        return None
    order = [1]
    while order[-1] != 0:
        order.append(int(pred[order[-1]]))
    return np.asarray(order[::-1])


def shortest_path(obstacles: Sequence[shapely.Polygon], start: ArrayLike, goal: ArrayLike,
                  bounds: shapely.Polygon | None = None, tol_m: float = 1e-6,
                  max_iterations: int = 100, edge_cost: EdgeCost | None = None) -> ShortestPath:
    """The shortest path from ``start`` to ``goal`` (planar metres) avoiding the interiors of ``obstacles``
    and, if ``bounds`` is given, staying inside it (its outside is one more obstacle); shortest in
    ``edge_cost`` (directed: cost of the displacement from one node to the next) if given, else in length."""
    cost_fn = edge_cost or _length
    polys = [p for g in obstacles for p in getattr(g, "geoms", [g])]
    if bounds is not None:
        frame = shapely.box(*bounds.buffer(max(bounds.length, 1.0)).bounds)
        polys.append(frame.difference(bounds))
    shrunk_all = shapely.buffer(np.asarray(polys, dtype=object), -tol_m) if polys else np.array([], object)
    tree_all = shapely.STRtree(shrunk_all)
    ends = np.asarray([start, goal], float)
    for hit in tree_all.query(shapely.points(ends), predicate="intersects")[1]:
        raise ValueError(f"end point lies inside obstacle {int(hit)}")
    active: set[int] = set()
    for it in range(1, max_iterations + 1):
        act = sorted(active)
        verts, prev, nxt = _vertices([polys[k] for k in act])
        nodes = np.concatenate([ends, verts])
        order = _solve(nodes, prev, nxt, shrunk_all[act], cost_fn)
        if order is None:
            raise ValueError("start and goal are not connected in the free space")
        path = nodes[order]
        crossing = set(tree_all.query(shapely.linestrings(path), predicate="intersects").tolist())
        new = crossing - active
        if not new:
            steps = np.diff(path, axis=0)
            return ShortestPath(float(np.sum(_length(steps))), path, it, len(active),
                                float(np.sum(cost_fn(steps))))
        active |= new
    raise RuntimeError(f"shortest path did not settle in {max_iterations} iterations")
