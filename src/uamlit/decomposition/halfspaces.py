"""Half-planes: the polygon ``{A x <= b}`` they bound (:func:`halfspace_polygon`) and the separating lines
between an ellipse and the obstacle pieces (IRIS's first step).

*Separating lines.* In the ellipse's whitened frame ``y = C^{-1}(x - d)`` the ellipse is the unit disc.
For every convex obstacle piece, the point ``y*`` closest to the origin gives the line tangent to the
disc's level set through ``y*``: ``a = C^{-1} y* / |C^{-1} y*|``, ``a.x <= b``. Pieces are visited in
increasing whitened distance; a piece lying entirely in ``a.x >= b`` of an earlier line is skipped. When
``y*`` is inside an edge the line is that edge's line and its normal is computed from the edge itself; at
a vertex the normal is kept inside the vertex's normal cone. (A normal taken from ``y*`` alone would carry
the rounding of a tiny vector when the seed hugs an obstacle, tilting the line by up to ~1e-5 m over a
100 m edge.) ``b`` is the minimum of ``a.v`` over the piece's vertices, which equals the tangent value for
a convex piece and *certifies* the separation in floating point: every vertex, hence the whole piece,
lies on the far side. The lines intersected with the corridor rectangle give a convex polygon
``P = {x : A x <= b}`` that contains the ellipse and touches no obstacle.

*Ties.* Adjacent convex pieces of one building share vertices, so the piece a line was drawn from and
its neighbour are often exactly as far from the ellipse, and the neighbour touches the line exactly: in
floating point either tie would go to the last bit, which differs between processors. So equal distances
(within 1e-9 relative) go to the piece of the lowest index, and a piece that touches a separating line
within :data:`uamlit.margins.LENGTH_TIE_M` counts as beyond it, the line being moved onto that piece's
nearest vertex (by at most that millimetre) so that the separation stays certified.

*Vectorised plane step.* Pieces are stored as flat vertex arrays (:class:`~uamlit.decomposition.pieces.ConvexPieces`).
For one ellipse every piece gets a cheap lower bound ``lb`` on its whitened distance from its bounding
circle. The 48 pieces of smallest ``lb`` are admitted first: their exact whitened distances are computed at
once (closest point of every edge, ``reduceat`` per piece), and those closer than every ``lb`` outside the
chunk become lines, nearest first. All remaining pieces are then tested against those lines in one go
(bounding circle, then all vertices) -- a piece beyond a line of a closer piece is skipped, exactly as in
Deits' order -- and the few survivors join the pool, processed in order of exact distance. The visiting
order is thus exactly Deits & Tedrake's, while far pieces cost one bounding-circle test. Only the short
loop over the lines added is in Python. No spatial prefilter is needed, and correctness does not depend on
one.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uamlit.decomposition.pieces import ConvexPieces
from uamlit.margins import LENGTH_TIE_M

__all__ = ["halfspace_polygon"]

FloatArray = NDArray[np.float64]

#: First chunk of pieces admitted per plane step.
_FIRST_CHUNK = 48
#: Relative margin of equal whitened distances (pieces sharing their nearest vertex): such ties go to
#: the piece of the lowest index, not to the last bit of the distance.
_DIST_TIE = 1e-9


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
# Separating lines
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

    def ends(self) -> NDArray[np.int64]:
        """End of each piece's vertices in the flat arrays (``offs`` are the starts)."""
        return np.append(self.offs[1:], len(self.V))

    def compact(self, keep: NDArray[np.bool_]) -> None:
        """Keep only the pieces where ``keep`` is true."""
        ends = self.ends()
        cnt = (ends - self.offs)[keep]
        vkeep = np.repeat(keep, ends - self.offs)
        self.p, self.dist = self.p[keep], self.dist[keep]
        self.V, self.Q, self.q2, self.tt = self.V[vkeep], self.Q[vkeep], self.q2[vkeep], self.tt[vkeep]
        self.offs = np.cumsum(cnt) - cnt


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


def _whitened_distances(pieces: ConvexPieces, vidx: NDArray[np.int64], offs: NDArray[np.int64],
                        d: FloatArray, W: FloatArray
                        ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Exact whitened distance from ``d`` to each piece of the flat vertex list ``vidx`` (pieces starting
    at ``offs``): the closest point of every edge, minimum per piece. Returns the whitened vertices
    ``Y0``, edge vectors ``e``, per-piece distances, and per edge the closest point ``Q``, its squared
    norm and its edge parameter ``tt``."""
    Y0 = (pieces.vertices[vidx] - d) @ W.T
    e = (pieces.vertices[pieces.nxt[vidx]] - d) @ W.T - Y0
    ee = np.einsum("ij,ij->i", e, e)
    ye = np.einsum("ij,ij->i", Y0, e)
    tt = np.clip(np.divide(-ye, ee, out=np.zeros_like(ee), where=ee > 0), 0.0, 1.0)
    Q = Y0 + tt[:, None] * e
    q2 = np.einsum("ij,ij->i", Q, Q)
    dist = np.sqrt(np.minimum.reduceat(q2, offs))
    return Y0, e, dist, Q, q2, tt


class _Separation:
    """One plane step between the ellipse ``(C, d)`` and the pieces: the whitening ``W = C^{-1}``, the
    lower bounds ``lb`` of the pieces' whitened distances, the lines so far (the base rows first) and
    the pool of admitted pieces."""

    def __init__(self, pieces: ConvexPieces, C: FloatArray, d: FloatArray, base_A: FloatArray,
                 base_b: FloatArray) -> None:
        self.pieces = pieces
        self.d = d
        self.W = np.linalg.inv(C)
        sig_max = float(np.linalg.norm(C, 2))
        w_norm = float(np.linalg.norm(self.W, 2))
        rel = pieces.center - d
        self.lb = np.maximum((np.sqrt(np.einsum("ij,ij->i", rel, rel)) - pieces.radius) / sig_max,
                             np.linalg.norm(rel @ self.W.T, axis=1) - pieces.radius * w_norm)
        #: The lines so far: the base rows (the corridor), then the separating lines found; ``planes_b0``
        #: are their offsets as drawn (touching pieces are decided against them, so that a line moves by
        #: at most LENGTH_TIE_M in all), ``planes_b`` as moved onto the pieces that touch them.
        self.planes_A: list[FloatArray] = list(base_A)
        self.planes_b: list[float] = list(base_b)
        self.planes_b0: list[float] = list(base_b)
        self.n_base = len(self.planes_b)
        self.pool = _Pool()

    def rows(self) -> tuple[FloatArray, FloatArray]:
        """The separating lines found, ``(A, b)``."""
        return (np.asarray(self.planes_A[self.n_base:]).reshape(-1, 2),
                np.asarray(self.planes_b[self.n_base:], float))

    def _lower(self, line: int, values: FloatArray) -> None:
        """Move separating line ``line`` onto the nearest of ``values`` (the least ``a.v`` of pieces that
        touch it within :data:`~uamlit.margins.LENGTH_TIE_M`), so that it still certifies them."""
        self.planes_b[line] = min(self.planes_b[line], float(np.min(values)))

    def admit(self, new: NDArray[np.int64]) -> bool:
        """Filter pieces ``new`` against the lines so far and add the survivors to the pool;
        true if ``d`` is inside or on one of them."""
        pieces = self.pieces
        PA = np.asarray(self.planes_A)
        PB = np.asarray(self.planes_b)
        PB0 = np.asarray(self.planes_b0)
        circ = pieces.center[new] @ PA.T - pieces.radius[new, None] >= PB
        new = new[~circ.any(axis=1)]
        if not len(new):
            return False
        vidx, offs = _gather(pieces, new)
        V = pieces.vertices[vidx]
        vals = np.minimum.reduceat(V @ PA.T, offs, axis=0)
        # beyond a line: every vertex on its far side; a separating line counts the pieces that touch
        # it within LENGTH_TIE_M (adjacent pieces of one building share the vertex it touches: a tie
        # rounding would decide) and is moved onto them; the corridor's own lines stay exact
        beyond = vals >= PB0 - LENGTH_TIE_M
        beyond[:, :self.n_base] = vals[:, :self.n_base] >= PB[:self.n_base]
        touch = beyond & (vals < PB)
        for line in np.flatnonzero(touch.any(axis=0)):
            self._lower(int(line), vals[touch[:, line], line])
        keep = ~beyond.any(axis=1)
        if not keep.all():
            new = new[keep]
            if not len(new):
                return False
            vidx, offs = _gather(pieces, new)
            V = pieces.vertices[vidx]
        Y0, e, dist, Q, q2, tt = _whitened_distances(pieces, vidx, offs, self.d, self.W)
        maybe = self.lb[new] <= 0
        if maybe.any():
            # d inside (or on) a CCW convex piece: every edge has d on its left (cross >= 0)
            cross = e[:, 1] * Y0[:, 0] - e[:, 0] * Y0[:, 1]
            if (np.minimum.reduceat(cross, offs)[maybe] >= 0).any() or (dist[maybe] == 0).any():
                return True
        self.pool.add(new, V, offs, dist, Q, q2, tt)
        return False

    def drain(self, bound: float) -> None:
        """Turn pool pieces into lines, nearest first, while they are closer than ``bound``."""
        pool = self.pool
        if not len(pool.p):
            return
        dist = pool.dist.copy()
        ends = pool.ends()
        while True:
            d_min = float(np.min(dist))
            if not (d_min <= bound and d_min < np.inf):
                break
            # the nearest piece; of pieces at the same distance (sharing the nearest vertex) the first
            tied = np.flatnonzero(dist <= d_min * (1.0 + _DIST_TIE))
            j = int(tied[np.argmin(pool.p[tied])])
            o, o_end = pool.offs[j], ends[j]
            i = int(np.argmin(pool.q2[o:o_end]))
            a = _line_normal(pool.V[o:o_end], i, float(pool.tt[o + i]), self.W @ pool.Q[o + i])
            vals = np.minimum.reduceat(pool.V @ a, pool.offs)
            # certified: every vertex of the piece, and of every piece cut with it, is beyond the line
            cut = np.isfinite(dist) & (vals >= vals[j] - LENGTH_TIE_M)
            self.planes_A.append(a)
            self.planes_b0.append(float(vals[j]))
            self.planes_b.append(float(np.min(vals[cut])))
            dist[cut] = np.inf
        keep = np.isfinite(dist)
        if not keep.all():
            pool.compact(keep)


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
    sep = _Separation(pieces, C, d, base_A, base_b)
    k = min(_FIRST_CHUNK, n)
    if k < n:
        part = np.argpartition(sep.lb, k)
        first, rest = part[:k], part[k:]
        bound = float(sep.lb[part[k]])
    else:
        first, rest, bound = np.arange(n), np.zeros(0, dtype=np.int64), np.inf
    if sep.admit(first):
        return np.zeros((0, 2)), np.zeros(0), True
    sep.drain(bound)
    if len(rest):
        if sep.admit(rest):
            return np.zeros((0, 2)), np.zeros(0), True
        sep.drain(np.inf)
    A, b = sep.rows()
    return A, b, False
