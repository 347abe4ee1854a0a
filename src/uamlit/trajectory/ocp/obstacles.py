"""The obstacles of the OCP (see the package docstring, :mod:`uamlit.trajectory.ocp`): GCS-OCP's convex
regions (Eq. 28, :func:`_region_constraints`) and D-OCP's circles (Eq. 27, :func:`_circle_constraints`,
:func:`circles_from_polygons`), on the cruise points and, with Hermite-Simpson, on the inner Bernstein
control points of every interval's position cubic (:func:`_curve_points`); and the helpers of D-OCP's
circle active set (:func:`_initial_circle_mask`, :func:`_hull_proximity`, :func:`_with_neighbours`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Sequence

import casadi as ca
import numpy as np
import shapely
from numpy.typing import NDArray

from uamlit.trajectory.ocp.cruise import CruiseSymbols
from uamlit.trajectory.ocp.guess import _CruiseSpec
from uamlit.trajectory.ocp.phases import CRUISE, BuildContext, PhaseSymbols
from uamlit.trajectory.ocp.problem import OcpOptions
from uamlit.trajectory.ocp.transcription import _hs_indices, _Nlp, points_per_interval

#: Names of the inner control points' variables (east and north of the first, then of the second) and
#: of the D-OCP separating angles (keys of the warm-start values of :func:`uamlit.trajectory.ocp.solve._solve`).
CURVE_NAMES = (f"{CRUISE}_b1e", f"{CRUISE}_b1n", f"{CRUISE}_b2e", f"{CRUISE}_b2n")
BETA = f"{CRUISE}_beta"

#: Half-spaces ``A x <= b`` of a region.
HalfSpaces = tuple[NDArray[np.float64], NDArray[np.float64]]


class _Curve(NamedTuple):
    """The inner Bernstein control points of every cruise interval's position cubic (one row per interval)."""

    b1e: ca.MX
    b1n: ca.MX
    b2e: ca.MX
    b2n: ca.MX


# --------------------------------------------------------------------------------------------------
# Obstacles as circles (D-OCP)
# --------------------------------------------------------------------------------------------------
def circles_from_polygons(polygons: Sequence[shapely.Polygon | shapely.MultiPolygon]) -> NDArray[np.float64]:
    """Circles ``(east, north, radius)`` (k, 3) of the paper's D-OCP: centre = centroid of the buffered
    planform, radius = largest distance from it to the planform's vertices (Section II-D)."""
    rows = []
    for poly in polygons:
        c = poly.centroid
        coords = shapely.get_coordinates(shapely.get_exterior_ring(poly) if isinstance(poly, shapely.Polygon)
                                         else poly.boundary)
        r = float(np.max(np.hypot(coords[:, 0] - c.x, coords[:, 1] - c.y)))
        rows.append((c.x, c.y, r))
    return np.asarray(rows, float).reshape(-1, 3)



@dataclass(frozen=True)
class CruiseObstacles:
    """The obstacles of ``spec`` on the cruise, as a :class:`~uamlit.trajectory.ocp.phases.Constraint`
    (:func:`obstacle_constraints`)."""

    spec: _CruiseSpec

    def apply(self, ctx: BuildContext, phases: Sequence[PhaseSymbols]) -> None:
        (cruise,) = [p for p in phases if isinstance(p, CruiseSymbols)]
        obstacle_constraints(ctx.nlp, cruise, self.spec, ctx.options, ctx.scales.L)


def obstacle_constraints(nlp: _Nlp, cruise: CruiseSymbols, spec: _CruiseSpec, options: OcpOptions, L: float) -> None:
    """The cruise's obstacles: the inner control points (Hermite-Simpson with ``continuous_obstacles``),
    then the regions of ``spec`` (GCS-OCP) or its circles (D-OCP, the pairs ``spec.circle_pairs`` or all)."""
    m = points_per_interval(options.transcription.scheme)
    east, north, xy0 = cruise.east, cruise.north, spec.guess_xy
    curve = _curve_points(nlp, east, north, cruise.ve, cruise.vn, cruise.dt, m, options.continuous_obstacles, xy0, L)
    if spec.regions is not None:
        _region_constraints(nlp, east, north, curve, spec.regions, spec.seg_nodes, m, options.obstacle_margin_m, L,
                            ends=(xy0[0], xy0[-1]))
    if spec.circles is not None and len(spec.circles):
        pairs = spec.circle_pairs if spec.circle_pairs is not None else \
            _all_pairs(_guess_pieces(xy0, m, curve is not None).shape[0], len(spec.circles))
        _circle_constraints(nlp, east, north, curve, spec.circles, pairs, xy0, m, options.obstacle_margin_m, L)



def _unit_rows(A: NDArray[np.float64], b: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``A x <= b`` with unit-length rows (so that ``b - margin`` shrinks by ``margin`` metres)."""
    norm = np.linalg.norm(A, axis=1)
    return A / norm[:, None], b / norm


def _curve_points(nlp: _Nlp, east: ca.MX, north: ca.MX, ve: ca.MX, vn: ca.MX, dt: ca.MX, m: int, continuous: bool,
                  guess_xy: NDArray[np.float64], L: float) -> _Curve | None:
    """The inner Bernstein control points of every cruise interval's Hermite cubic of position,
    ``x_k + h v_k / 3`` and ``x_{k+1} - h v_{k+1} / 3`` (east and north of each, one row per interval),
    or None (not Hermite-Simpson, or ``continuous`` off). With the interval's end nodes they span a convex
    hull that contains the whole curve, so constraining them keeps the continuous curve in a convex set.

    They are decision variables tied to those expressions by equalities, so that the obstacle rows stay
    linear (regions) or bilinear (circles) in them: written directly in the states, every D-OCP
    separating angle would couple with its block's duration, airspeeds and headings, and CasADi's
    Hessian grew past 4 GB on a 72-circle corridor."""
    if m != 2 or not continuous:
        return None
    i0, _, i1 = _hs_indices(east.shape[0])
    g0, g1 = guess_xy[i0], guess_xy[i1]
    out = []
    for name, col, x, v, sign, frac in zip(CURVE_NAMES, (0, 1, 0, 1), (east[i0], north[i0], east[i1], north[i1]),
                                           (ve[i0], vn[i0], ve[i1], vn[i1]), (1.0, 1.0, -1.0, -1.0),
                                           ((2 * g0 + g1) / 3, (2 * g0 + g1) / 3, (g0 + 2 * g1) / 3,
                                            (g0 + 2 * g1) / 3)):
        b = nlp.var(name, len(i0), L, frac[:, col])
        nlp.eq(b - x - sign * dt * v / 3, L)
        out.append(b)
    return _Curve(*out)


#: How far inside a region row the fixed start (goal) stays when that row's margin is eased for it, m.
END_ROW_SLACK_M = 0.05


def _end_margins(A: NDArray[np.float64], b: NDArray[np.float64], point: NDArray[np.float64],
                 margin_m: float) -> NDArray[np.float64]:
    """The margin of every row of the unit-row region ``A x <= b``: ``margin_m``, except for a row that the
    fixed ``point`` (the start in the first region, the goal in the last) satisfies with less slack, which
    gets that slack less ``END_ROW_SLACK_M`` (at least 0). The margin is the flown flight's allowance for
    drift, which is zero where the flight is pinned; a region grown around a tower-side origin can hold it
    only 1 m from an edge while the origin is 3.5 m from every buffer, and the full margin made the NLP
    infeasible on every candidate."""
    slack = b - A @ np.asarray(point, float)
    return np.where(slack >= margin_m, margin_m, np.maximum(slack - END_ROW_SLACK_M, 0.0))


def _region_constraints(nlp: _Nlp, east: ca.MX, north: ca.MX, curve: _Curve | None, regions: Sequence[HalfSpaces],
                        seg_nodes: Sequence[int], m: int,
                        margin_m: float, L: float, ends: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
                        ) -> None:
    """GCS-OCP (Eq. 28): segment ``j``'s points (both ends included) and, with ``curve``, its intervals'
    inner control points lie in region ``j`` shrunk by ``margin_m`` (by less on the rows of the first and
    the last region that the fixed start and goal, ``ends``, hold with less: :func:`_end_margins`). A
    transition point gets the rows of both regions, without duplicates (IRIS regions share the corridor's
    sides; a repeated active row would make the constraint Jacobian rank-deficient)."""
    k0 = 0
    q0 = 0
    prev: HalfSpaces | None = None
    n_seg = len(seg_nodes)
    for j, ((Aj, bj), nj) in enumerate(zip(regions, seg_nodes)):
        Aj, bj = _unit_rows(np.asarray(Aj, float), np.asarray(bj, float))
        margin = margin_m
        if ends is not None and j == 0:
            margin = _end_margins(Aj, bj, ends[0], margin_m)
        if ends is not None and j == n_seg - 1:
            margin = np.minimum(margin, _end_margins(Aj, bj, ends[1], margin_m))
        bj = bj - margin
        first, last = k0, k0 + m * nj
        if prev is not None:
            keep = _rows_not_in(Aj, bj, *prev)
            _inside(nlp, east[k0], north[k0], Aj[keep], bj[keep], L)
            first = k0 + 1
        _inside(nlp, east[first:last + 1], north[first:last + 1], Aj, bj, L)
        if curve is not None:
            for ce, cn in ((curve.b1e, curve.b1n), (curve.b2e, curve.b2n)):
                _inside(nlp, ce[q0:q0 + nj], cn[q0:q0 + nj], Aj, bj, L)
        prev = (Aj, bj)
        k0, q0 = last, q0 + nj


def _inside(nlp: _Nlp, e: ca.MX, n: ca.MX, A: NDArray[np.float64], b: NDArray[np.float64], L: float) -> None:
    """Rows ``[e n] A^T <= b^T`` for every point."""
    if A.shape[0] == 0 or e.shape[0] == 0:
        return
    nlp.constrain(ca.mtimes(ca.horzcat(e, n), ca.DM(A.T)) - ca.repmat(ca.DM(b).T, e.shape[0], 1), -np.inf, 0.0, L)


def _circle_constraints(nlp: _Nlp, east: ca.MX, north: ca.MX, curve: _Curve | None, circles: NDArray[np.float64],
                        pairs: NDArray[np.int64], xy0: NDArray[np.float64], m: int, margin_m: float,
                        L: float) -> None:
    """D-OCP (Eq. 27): cruise piece ``q`` clears circle ``j`` grown by ``margin_m`` for every pair
    ``(q, j)`` of ``pairs`` (all of them, or the active set of :func:`solve_d_ocp`). A piece is the
    Hermite cubic of one interval (its four Bernstein control points, with ``curve``) or the straight
    segment between consecutive points. Each pair has a separating direction
    ``n = (cos beta, sin beta)``, a decision variable, and every control point ``p`` of the piece has
    ``n.(p - c) >= r``: the hull, hence the piece, lies in that half-plane, so the piece is at least ``r``
    from ``c``; conversely the direction from ``c`` to the closest point of a convex piece is such an ``n``
    (exact for segments, conservative by the hull for cubics). Smooth, unlike the clipped projection.
    The initial ``beta`` points from the centre to the closest point of the guessed piece."""
    if len(pairs) == 0:
        return
    circ = np.asarray(circles, float)
    q, j = pairs[:, 0], pairs[:, 1]
    points = _piece_points(east, north, curve)
    _, beta0 = _hull_proximity(_guess_pieces(xy0, m, curve is not None)[q], circ[j, :2])
    beta = nlp.var(BETA, len(q), 1.0, beta0)
    cb, sb = ca.cos(beta), ca.sin(beta)
    cx, cy, r = (ca.DM(v) for v in (circ[j, 0], circ[j, 1], circ[j, 2] + margin_m))
    rows = q.tolist()
    for ee, nn in points:
        nlp.constrain(cb * (ee[rows] - cx) + sb * (nn[rows] - cy) - r, 0.0, np.inf, L)


def _piece_points(east: ca.MX, north: ca.MX, curve: _Curve | None) -> list[tuple[ca.MX, ca.MX]]:
    """(east, north) of the control points of every cruise piece, one pair of vectors per control point:
    node, inner, inner, node of each interval (with ``curve``) or the two ends of each point-to-point
    segment."""
    if curve is None:
        return [(east[:-1], north[:-1]), (east[1:], north[1:])]
    i0, _, i1 = _hs_indices(east.shape[0])
    return [(east[i0], north[i0]), (curve.b1e, curve.b1n), (curve.b2e, curve.b2n), (east[i1], north[i1])]


def _guess_pieces(xy0: NDArray[np.float64], m: int, curved: bool) -> NDArray[np.float64]:
    """The guess's cruise pieces as straight segments (pieces, 2, 2): node to node of every interval
    (``curved``: one piece per interval) or point to point."""
    p = xy0[::m] if curved else xy0
    return np.stack([p[:-1], p[1:]], axis=1)


def _solution_pieces(values: dict[str, NDArray[np.float64]], m: int, curved: bool) -> NDArray[np.float64]:
    """The solved cruise pieces' control points (pieces, 4 or 2, 2), as in :func:`_piece_points`."""
    e, n = values[f"{CRUISE}_east"], values[f"{CRUISE}_north"]
    if not curved:
        return _guess_pieces(np.column_stack([e, n]), 1, False)
    b1e, b1n, b2e, b2n = (values[k] for k in CURVE_NAMES)
    return np.stack([np.column_stack([e[:-1:m], n[:-1:m]]), np.column_stack([b1e, b1n]),
                     np.column_stack([b2e, b2n]), np.column_stack([e[m::m], n[m::m]])], axis=1)


def _all_pairs(n_pieces: int, n_circles: int) -> NDArray[np.int64]:
    """Every (piece, circle) index pair, circle-major (the column-major order of a pieces x circles
    matrix)."""
    return _pairs_of(np.ones((n_pieces, n_circles), bool))


def _pairs_of(mask: NDArray[np.bool_]) -> NDArray[np.int64]:
    """The (piece, circle) pairs of a pieces x circles mask, circle-major."""
    return np.argwhere(mask.T)[:, ::-1].astype(np.int64).reshape(-1, 2)


def _hull_proximity(points: NDArray[np.float64], centres: NDArray[np.float64]
                    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Distance from each centre to the convex hull of its piece's control points (0 if inside), and
    the angle of the direction from the centre to the closest point of the hull's boundary
    (perpendicular to the closest edge if the centre is on it). ``points`` (..., K, 2) and ``centres``
    (..., 2) broadcast against each other. For a point outside, the closest point of the hull lies on
    an edge, and every edge is a segment between two of the control points, so the minimum over those
    ``K (K - 1) / 2`` segments is exact; the centre is inside iff it is in one of the triangles of three
    control points (Caratheodory)."""
    pts = np.asarray(points, float)
    c = np.asarray(centres, float)[..., None, :]
    k = pts.shape[-2]
    ia, ib = np.triu_indices(k, 1)
    a, d = pts[..., ia, :], pts[..., ib, :] - pts[..., ia, :]            # (..., S, 2) segments
    dd = np.maximum(np.sum(d * d, axis=-1), 1e-12)
    s = np.clip(np.sum((c - a) * d, axis=-1) / dd, 0.0, 1.0)
    v = a + s[..., None] * d - c                                         # centre to closest point
    dist = np.hypot(v[..., 0], v[..., 1])
    best = np.argmin(dist, axis=-1)[..., None]
    dist = np.take_along_axis(dist, best, axis=-1)[..., 0]
    v = np.take_along_axis(v, best[..., None], axis=-2)[..., 0, :]
    d = np.take_along_axis(np.broadcast_to(d, v.shape[:-1] + d.shape[-2:]), best[..., None], axis=-2)[..., 0, :]
    perp = np.stack([-d[..., 1], d[..., 0]], axis=-1)
    v = np.where((dist < 1e-6)[..., None], perp, v)
    inside = np.zeros(dist.shape, bool)
    for i, j, l in ((0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)) if k == 4 else ((0, 1, 2),) if k == 3 else ():
        p0, p1, p2 = pts[..., i, :] - c[..., 0, :], pts[..., j, :] - c[..., 0, :], pts[..., l, :] - c[..., 0, :]
        s0 = p0[..., 0] * p1[..., 1] - p0[..., 1] * p1[..., 0]
        s1 = p1[..., 0] * p2[..., 1] - p1[..., 1] * p2[..., 0]
        s2 = p2[..., 0] * p0[..., 1] - p2[..., 1] * p0[..., 0]
        same_side = ((s0 >= 0) & (s1 >= 0) & (s2 >= 0)) | ((s0 <= 0) & (s1 <= 0) & (s2 <= 0))
        inside |= same_side & (s0 + s1 + s2 != 0)       # a collinear triple: its segments decide
    return np.where(inside, 0.0, dist), np.arctan2(v[..., 1], v[..., 0])


def _rows_not_in(A: NDArray[np.float64], b: NDArray[np.float64], A_prev: NDArray[np.float64],
                 b_prev: NDArray[np.float64], tol: float = 1e-6) -> NDArray[np.bool_]:
    """Mask of the rows of ``(A, b)`` that are not (numerically) rows of ``(A_prev, b_prev)``."""
    if len(A_prev) == 0:
        return np.ones(len(A), bool)
    da = np.abs(A[:, None, :] - A_prev[None, :, :]).max(axis=-1)
    db = np.abs(b[:, None] - b_prev[None, :]) / np.maximum(1.0, np.abs(b[:, None]))
    return ~np.any((da < tol) & (db < tol), axis=1)


def _initial_circle_mask(spec: _CruiseSpec, circles: NDArray[np.float64], options: OcpOptions
                         ) -> NDArray[np.bool_]:
    """The first solve's pieces x circles mask: the grown circle within ``CircleOptions.reach_m`` of the
    piece's guess (every pair with ``CircleOptions.active_set`` off)."""
    m = points_per_interval(options.transcription.scheme)
    pieces = _guess_pieces(spec.guess_xy, m, m == 2 and options.continuous_obstacles)
    if not options.circles.active_set:
        return np.ones((len(pieces), len(circles)), bool)
    clear, _ = _hull_proximity(pieces[:, None], circles[None, :, :2])
    return clear - (circles[:, 2] + options.obstacle_margin_m)[None, :] <= options.circles.reach_m


def _with_neighbours(mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """A pieces x circles mask with each marked pair's circle marked on the neighbouring pieces too."""
    out = mask.copy()
    out[1:] |= mask[:-1]
    out[:-1] |= mask[1:]
    return out
