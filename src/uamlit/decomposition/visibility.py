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


class _FreeEdges:
    """The free edges of the tangent visibility graph, kept from one lazy iteration to the next.

    Between iterations the active set only grows, so an edge blocked stays blocked, and a node that comes
    back with the same position and the same ring neighbours (most of them: the union of the active
    obstacles changes only around the obstacles added) passes or fails the tangent test as before. So each
    iteration tests only the pairs with a new node (tangent test, then every active obstacle) and the free
    edges kept against the obstacles just added; the graph is then the one a test of every pair against
    every active obstacle gives, edge for edge and in the same order (the bound of the Downtown heliport to
    Yankee Stadium at 200 m, 11 iterations over up to 3,837 nodes: 3.4-3.8 s, 20-24 s with every pair tested
    again; ``benchmarks/bench_visibility.py``).
    """

    def __init__(self, shrunk_all: NDArray) -> None:
        self.shrunk_all = shrunk_all
        self.ids: dict[bytes, int] = {}                 # a node's position and ring neighbours -> its id
        self.free = np.zeros((0, 2), np.int64)          # free edges as pairs of ids (start 0, goal 1)
        self.checked: NDArray[np.int64] = np.zeros(0, np.int64)   # the obstacles they were tested against
        self.seen_ends = False                          # the start and the goal are new on the first call only

    def _ids(self, nodes: NDArray, prev: NDArray, nxt: NDArray) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
        n_before = len(self.ids) + 2
        ids = np.empty(len(nodes), np.int64)
        ids[:2] = (0, 1)
        rows = np.ascontiguousarray(np.concatenate([nodes[2:], prev, nxt], axis=1))
        for k, row in enumerate(rows):
            ids[k + 2] = self.ids.setdefault(row.tobytes(), len(self.ids) + 2)
        new = ids >= n_before
        new[:2] = not self.seen_ends
        self.seen_ends = True
        return ids, new

    def edges(self, nodes: NDArray, prev: NDArray, nxt: NDArray, act: NDArray[np.int64]) -> tuple[NDArray, NDArray]:
        """The free edges ``(i, j)``, ``i < j``, between ``nodes`` (start, goal, then the active obstacles'
        convex vertices with their ring neighbours ``prev`` and ``nxt``) among the obstacles ``act``, in
        the order of ``numpy.triu_indices``."""
        n = len(nodes)
        ids, new = self._ids(nodes, prev, nxt)
        pos = np.full(len(self.ids) + 2, -1, np.int64)
        pos[ids] = np.arange(n)
        # the free edges kept, where both nodes are still there, tested against the obstacles just added
        kept = pos[self.free]
        kept = kept[(kept >= 0).all(axis=1)]
        kept = np.sort(kept, axis=1)
        added = np.setdiff1d(act, self.checked)
        kept = kept[self._unblocked(nodes, kept[:, 0], kept[:, 1], self.shrunk_all[added])]
        # the pairs with a new node: tangent test, then every active obstacle
        new_pos, old_pos = np.flatnonzero(new), np.flatnonzero(~new)
        a = np.repeat(new_pos, len(old_pos))
        b = np.tile(old_pos, len(new_pos))
        ii, jj = np.triu_indices(len(new_pos), k=1)
        p, q = np.r_[a, new_pos[ii]], np.r_[b, new_pos[jj]]
        i, j = np.minimum(p, q), np.maximum(p, q)
        ok = _tangent_pairs(nodes, prev, nxt, i, j)
        i, j = i[ok], j[ok]
        ok = self._unblocked(nodes, i, j, self.shrunk_all[act])
        i, j = np.r_[kept[:, 0], i[ok]], np.r_[kept[:, 1], j[ok]]
        order = np.argsort(i * n + j, kind="stable")
        i, j = i[order], j[order]
        self.free, self.checked = np.column_stack([ids[i], ids[j]]), np.asarray(act, np.int64)
        return i, j

    @staticmethod
    def _unblocked(nodes: NDArray, i: NDArray, j: NDArray, shrunk: NDArray) -> NDArray[np.bool_]:
        free = np.ones(len(i), bool)
        if len(shrunk) and len(i):
            lines = shapely.linestrings(np.stack([nodes[i], nodes[j]], axis=1))
            hit_line, _ = shapely.STRtree(shrunk).query(lines, predicate="intersects")
            free[np.unique(hit_line)] = False
        return free


def _tangent_pairs(nodes: NDArray, prev: NDArray, nxt: NDArray, i: NDArray, j: NDArray) -> NDArray[np.bool_]:
    """Whether the edge ``(i, j)`` (``i < j``) passes the tangent test at both of its obstacle vertices
    (nodes 0 and 1, the start and the goal, have none)."""
    d = nodes[j] - nodes[i]
    ok = np.ones(len(i), bool)
    k = np.flatnonzero(i >= 2)
    ok[k] = _tangent(d[k], nodes[i[k]], prev[i[k] - 2], nxt[i[k] - 2])
    k = np.flatnonzero(ok & (j >= 2))                  # the second end only where the first passed
    ok[k] = _tangent(d[k], nodes[j[k]], prev[j[k] - 2], nxt[j[k] - 2])
    return ok


def _solve(nodes: NDArray[np.float64], i: NDArray[np.int64], j: NDArray[np.int64],
           edge_cost: EdgeCost = _length) -> NDArray[np.int64] | None:
    """Dijkstra on the free edges ``(i, j)`` of the tangent visibility graph (:class:`_FreeEdges`); nodes 0
    and 1 are start and goal."""
    n = len(nodes)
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
                  max_iterations: int = 100, edge_cost: EdgeCost | None = None,
                  reuse_edges: bool = True) -> ShortestPath:
    """The shortest path from ``start`` to ``goal`` (planar metres) avoiding the interiors of ``obstacles``
    and, if ``bounds`` is given, staying inside it (its outside is one more obstacle); shortest in
    ``edge_cost`` (directed: cost of the displacement from one node to the next) if given, else in length.
    ``reuse_edges=False`` tests every pair of nodes against every active obstacle at every iteration
    (:class:`_FreeEdges` keeps them): the same path, for the benchmark and the tests."""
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
    graph = _FreeEdges(shrunk_all)
    for it in range(1, max_iterations + 1):
        act = np.asarray(sorted(active), np.int64)
        verts, prev, nxt = _vertices([polys[k] for k in act])
        nodes = np.concatenate([ends, verts])
        if not reuse_edges:
            graph = _FreeEdges(shrunk_all)
        order = _solve(nodes, *graph.edges(nodes, prev, nxt, act), cost_fn)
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
