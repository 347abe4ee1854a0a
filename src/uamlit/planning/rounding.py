r"""Randomised rounding of the relaxation into candidate sequences (:func:`round_candidates`,
``GetCandidatePaths``).

The paper's rounding: ``n_random_walks`` seeded random walks from ``s`` choose an outgoing edge with
probability proportional to its flow, never revisit a vertex and backtrack at dead ends (a randomised
depth-first search over edges with :math:`y_e >` ``flow_tol``: the order of the untried outgoing edges at
each vertex is a weighted random permutation), plus the greedy walk that always takes the largest flow.
Sequences are deduplicated. When there are more than ``n_exact_ranked`` (100) of them they are first
pre-ranked by an upper bound on their time, the time through the relaxation's own transition points
:math:`x'_e = z'_e / y_e` of the walk's edges (feasible for the sequence: :math:`x'_e \in P_u \cap
P_v`); the greedy sequence is always kept. The survivors are ranked by their *exact* minimum travel time
(:func:`uamlit.planning.sequences.sequence_times`, one convex program for all sequences at once). The best
``max_candidates`` are kept.

*Same result on any machine.* Where routes are equivalent the relaxation's optimum is not unique and its
flows are only defined to about 1e-3 (they differed by up to 6e-4 between two BLAS kernels of one machine).
So every walk draws from its own random stream, one Gumbel value per edge of the graph (a choice that
such noise flips changes that walk only, not the draws of the others); the greedy walk ties flows within
:data:`uamlit.margins.FLOW_TIE` and takes the lower edge index; and times within
:data:`uamlit.margins.TIME_TIE_S` rank the shorter sequence first, then the lexicographically smaller.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from uamlit.margins import FLOW_TIE, TIME_TIE_S, ranked
from uamlit.params import Limits
from uamlit.planning.graph import GcsGraph, segment_time
from uamlit.planning.options import GcsOptions
from uamlit.planning.relaxation import Relaxation
from uamlit.planning.sequences import Candidate, sequence_times

__all__ = ["round_candidates"]


def _walk(out_edges: list[NDArray[np.int64]], out_flow: list[NDArray[np.float64]], heads: NDArray[np.int64],
          source: int, sink: int, gumbel: NDArray[np.float64] | None) -> list[int] | None:
    """Depth-first search from ``source`` to ``sink`` over positive-flow edges, never revisiting a
    vertex. At each vertex the outgoing edges are tried in a flow-weighted random order (``gumbel``: one
    Gumbel draw per edge of the graph) or in decreasing flow (``gumbel is None``, the greedy walk).
    Returns the edge indices of the path."""
    n_v = len(out_edges)
    visited = np.zeros(n_v, bool)
    visited[source] = True

    def order(v: int) -> list[int]:
        e, f = out_edges[v], out_flow[v]
        if len(e) == 0:
            return []
        if gumbel is None:   # the largest flow first; flows within FLOW_TIE (an even split) by edge index
            return [int(e[i]) for i in ranked(-f, FLOW_TIE)]
        # weighted random permutation (Gumbel top-k): P(first = e) proportional to y_e
        key = np.log(f) + gumbel[e]
        return [int(k) for k in e[np.argsort(-key, kind="stable")]]

    stack: list[tuple[int, list[int]]] = [(source, order(source))]
    path: list[int] = []
    while stack:
        v, todo = stack[-1]
        advanced = False
        while todo:
            e = todo.pop(0)
            u = int(heads[e])
            if visited[u]:
                continue
            visited[u] = True
            path.append(e)
            if u == sink:
                return path
            stack.append((u, order(u)))
            advanced = True
            break
        if not advanced:
            stack.pop()
            if path:
                path.pop()
    return None


def round_candidates(
    graph: GcsGraph, relaxation: Relaxation, options: GcsOptions | None = None
) -> tuple[list[Candidate], int]:
    """The paper's randomised rounding plus the greedy walk; candidates ranked by exact time.
    Returns (the best ``max_candidates`` candidates, number of distinct sequences found)."""
    options = options or GcsOptions()
    n = graph.n_regions
    n_v = n + 2
    flow = relaxation.flow
    good = flow > options.flow_tol
    tails = graph.edges[:, 0]
    heads = graph.edges[:, 1]
    out_edges: list[NDArray[np.int64]] = []
    out_flow: list[NDArray[np.float64]] = []
    idx = np.flatnonzero(good)
    order = idx[np.argsort(tails[idx], kind="stable")]
    bounds = np.searchsorted(tails[order], np.arange(n_v + 1))
    for v in range(n_v):
        e = order[bounds[v]:bounds[v + 1]]
        out_edges.append(e)
        out_flow.append(flow[e])
    seen: dict[tuple[int, ...], list[int]] = {}
    for k in range(options.n_random_walks + 1):
        # every walk draws from its own stream, one value per edge: a choice that rounding of the flows
        # changes in one walk changes neither the draws of the other walks nor those of its other choices
        gumbel = None if k == 0 else np.random.default_rng([options.seed, k]).gumbel(size=len(flow))
        p = _walk(out_edges, out_flow, heads, graph.source, graph.sink, gumbel)
        if p is None:
            continue
        seq = tuple(int(heads[e]) for e in p[:-1])
        seen.setdefault(seq, p)
    if not seen:
        # The flow support always contains a path for an optimal relaxation; fall back to all edges.
        all_flow = [np.ones(len(e)) for e in out_edges]
        p = _walk(out_edges, all_flow, heads, graph.source, graph.sink, None)
        if p is None:
            raise RuntimeError("no region sequence joins the start to the goal")
        seen[tuple(int(heads[e]) for e in p[:-1])] = p
    seqs = list(seen)
    n_unique = len(seqs)
    if len(seqs) > options.n_exact_ranked:
        # Pre-rank by an upper bound: the time through the relaxation's own transition points
        # x'_e = z'_e / y_e of the walk's edges, which are feasible for the sequence (x'_e lies in
        # P_u and P_v). The greedy walk's sequence (the first one) is always kept.
        w = np.asarray(graph.wind)
        ub = np.empty(len(seqs))
        for i, sq in enumerate(seqs):
            pts = np.vstack([graph.start, relaxation.head_points[seen[sq][1:-1]], graph.goal])
            ub[i] = float(np.sum(segment_time(np.diff(pts, axis=0), w, graph.max_airspeed_ms)))
        ub = np.nan_to_num(ub, nan=np.inf)
        keep = [i + 1 for i in ranked(ub[1:], TIME_TIE_S, key=lambda i: (len(seqs[i + 1]), seqs[i + 1]))]
        seqs = [seqs[0]] + [seqs[i] for i in keep[: options.n_exact_ranked - 1]]
    times, paths = sequence_times(graph.regions, seqs, graph.start, graph.goal, graph.wind,
                                  Limits(max_horizontal_speed_ms=graph.max_airspeed_ms), options.solver)
    # Ties (times within a millisecond, uamlit.margins.TIME_TIE_S, e.g. a sequence padded with a region
    # the path merely crosses) go to the shorter sequence, then the lexicographically smaller one.
    order_c = ranked(times, TIME_TIE_S, key=lambda i: (len(seqs[i]), seqs[i]))
    order_c = order_c[: options.max_candidates]
    cands = []
    for rank, i in enumerate(order_c):
        e = seen[seqs[i]]
        cands.append(Candidate(
            tuple(int(graph.regions[r].id) for r in seqs[i]), float(times[i]), paths[i], rank,
            float(graph.weight_s[e].sum()), float(flow[e].min())))
    return cands, n_unique


def _sequence_edges(graph: GcsGraph, seq: Sequence[int]) -> NDArray[np.int64]:
    """Edge indices of s -> seq[0] -> ... -> seq[-1] -> t."""
    lookup = {(int(u), int(v)): k for k, (u, v) in enumerate(graph.edges)}
    verts = [graph.source, *seq, graph.sink]
    return np.array([lookup[(verts[i], verts[i + 1])] for i in range(len(verts) - 1)], dtype=np.int64)
