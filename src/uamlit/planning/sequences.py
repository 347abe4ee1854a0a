r"""Candidate region sequences: their exact minimum travel time (:func:`sequence_times`), the
:class:`Candidate` and the planner's result :class:`GcsResult` with its save/load.

The exact time through a sequence of regions :math:`r_1, \dots, r_K` is

.. math:: \min \sum_{k=1}^{K} t_k \ \text{ s.t. }\ \|x_k - x_{k-1} - W t_k\| \le V t_k,\
          x_0 = p_0,\ x_K = p_J,\ x_k \in P_{r_k}\cap P_{r_{k+1}}\ (0<k<K),

one convex program for all sequences at once (the blocks are independent, so the optimum of the sum is
the sum of the optima). The best ``max_candidates`` are kept.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Sequence

import cvxpy as cp
import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from uamlit.params import Limits, Wind
from uamlit.decomposition.regions import Region
from uamlit.planning.graph import _check_speeds, _wind_vector, segment_time
from uamlit.planning.options import GcsOptions
from uamlit.planning.sparse import _UNIT_M, _Stacked

__all__ = ["Candidate", "GcsResult", "GcsTimings", "canonical_path", "sequence_times"]


@dataclass(frozen=True, eq=False)
class Candidate:
    """One candidate region sequence with its exact minimum-time straight path."""

    #: ``Region.id`` of the regions in flight order.
    region_ids: tuple[int, ...]
    #: Exact minimum travel time through the sequence at maximum airspeed in the wind, s.
    time_s: float
    #: Start, transition points (in consecutive intersections) and goal, (k + 1, 2) metres.
    path: NDArray[np.float64]
    #: 0 for the best candidate.
    rank: int
    #: Sum of the Eq. 18 edge weights w_e along the sequence (the paper's ranking key), s.
    weight_sum_s: float = float("nan")
    #: Smallest relaxed flow y_e along the sequence's edges (source and sink edges included).
    min_flow: float = float("nan")

    @property
    def length_m(self) -> float:
        return float(np.sum(np.linalg.norm(np.diff(self.path, axis=0), axis=1)))

    def to_dict(self) -> dict:
        return {"region_ids": [int(i) for i in self.region_ids], "time_s": self.time_s,
                "path": self.path.tolist(), "rank": self.rank, "weight_sum_s": self.weight_sum_s,
                "min_flow": self.min_flow}

    @classmethod
    def from_dict(cls, d: dict) -> "Candidate":
        return cls(tuple(int(i) for i in d["region_ids"]), float(d["time_s"]),
                   np.asarray(d["path"], float).reshape(-1, 2), int(d["rank"]),
                   float(d.get("weight_sum_s", float("nan"))), float(d.get("min_flow", float("nan"))))


@dataclass(frozen=True)
class GcsTimings:
    """Wall-clock seconds of the three stages."""

    graph_s: float
    relaxation_s: float
    rounding_s: float

    @property
    def total_s(self) -> float:
        return self.graph_s + self.relaxation_s + self.rounding_s


@dataclass(frozen=True, eq=False)
class GcsResult:
    """Outcome of :func:`uamlit.planning.gcs.plan`."""

    #: Regions in the graph (after pruning) and directed region-region edges.
    n_vertices: int
    n_edges: int
    relaxation_value_s: float
    best_time_s: float
    #: min and product of y_e along the best candidate's edges (1 and 1 for a tight relaxation).
    best_min_flow: float
    best_flow_product: float
    candidates: tuple[Candidate, ...]
    timings: GcsTimings
    start: tuple[float, float]
    goal: tuple[float, float]
    options: GcsOptions
    #: Distinct sequences found by the walks (before keeping the top ``max_candidates``).
    n_unique_sequences: int = 0
    relaxation_status: str = ""

    @property
    def best(self) -> Candidate:
        return self.candidates[0]

    @property
    def tightness(self) -> float:
        """relaxation value / best candidate time (<= 1 for the exact cost model; 1 = tight)."""
        return self.relaxation_value_s / self.best_time_s if self.best_time_s > 0 else 1.0

    def to_dict(self) -> dict:
        return {
            "n_vertices": self.n_vertices, "n_edges": self.n_edges,
            "relaxation_value_s": self.relaxation_value_s, "best_time_s": self.best_time_s,
            "best_min_flow": self.best_min_flow, "best_flow_product": self.best_flow_product,
            "candidates": [c.to_dict() for c in self.candidates],
            "timings": asdict(self.timings), "start": list(self.start), "goal": list(self.goal),
            "options": asdict(self.options), "n_unique_sequences": self.n_unique_sequences,
            "relaxation_status": self.relaxation_status,
        }

    @classmethod
    def from_dict(cls, d: dict) -> "GcsResult":
        return cls(
            int(d["n_vertices"]), int(d["n_edges"]), float(d["relaxation_value_s"]), float(d["best_time_s"]),
            float(d["best_min_flow"]), float(d["best_flow_product"]),
            tuple(Candidate.from_dict(c) for c in d["candidates"]), GcsTimings(**d["timings"]),
            (float(d["start"][0]), float(d["start"][1])), (float(d["goal"][0]), float(d["goal"][1])),
            GcsOptions(**d["options"]), int(d.get("n_unique_sequences", 0)), str(d.get("relaxation_status", "")),
        )

    def save(self, path: str | Path) -> None:
        """Write this result as JSON, atomically (region ids refer to the saved regions)."""
        from uamlit.io import atomic_write_text

        atomic_write_text(path, json.dumps(self.to_dict(), indent=1))

    @classmethod
    def load(cls, path: str | Path) -> "GcsResult":
        """Read a result written by :meth:`save`."""
        return cls.from_dict(json.loads(Path(path).read_text()))


def _sequence_layout(seqs: Sequence[Sequence[int]], pt_off: NDArray[np.int64]
                     ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """Index layout of the fixed-sequence program: the transition points of sequence ``si`` are
    ``pt_off[si]:pt_off[si + 1]``. Returns the membership of each transition point in the two regions it
    joins (``reg_of``, ``col_of``) and the segments, segment ``k`` from point ``seg_a[k]`` to point
    ``seg_b[k]`` (-1 = the start, -2 = the goal)."""
    reg_of, col_of = [], []
    seg_a, seg_b = [], []
    for si, s in enumerate(seqs):
        base = pt_off[si]
        for k in range(len(s) - 1):
            reg_of += [s[k], s[k + 1]]
            col_of += [base + k, base + k]
        idx = [-1] + [base + k for k in range(len(s) - 1)] + [-2]
        seg_a += idx[:-1]
        seg_b += idx[1:]
    return (np.asarray(reg_of, np.int64), np.asarray(col_of, np.int64), np.asarray(seg_a),
            np.asarray(seg_b))


def _displacements(seg_a: NDArray[np.int64], seg_b: NDArray[np.int64], s0: NDArray[np.float64],
                   sJ: NDArray[np.float64], P: int) -> tuple[sp.csr_matrix, NDArray[np.float64]]:
    """``D`` (2K, 2P) and ``c`` (2K,) with the segments' displacements ``delta = D x + c`` (flattened) for
    the flattened transition points ``x``; ``s0`` and ``sJ`` are the start and the goal."""
    K = len(seg_a)
    rows, cols, vals = [], [], []
    c = np.zeros(2 * K)
    for k, (pa, pb) in enumerate(zip(seg_a, seg_b)):
        for d in range(2):
            if pb >= 0:
                rows.append(2 * k + d); cols.append(2 * pb + d); vals.append(1.0)  # noqa: E702
            else:
                c[2 * k + d] += sJ[d]
            if pa >= 0:
                rows.append(2 * k + d); cols.append(2 * pa + d); vals.append(-1.0)  # noqa: E702
            else:
                c[2 * k + d] -= s0[d]
    return sp.csr_matrix((vals, (rows, cols)), shape=(2 * K, 2 * P)), c


def sequence_times(
    regions: Sequence[Region],
    sequences: Sequence[Sequence[int]],
    start: ArrayLike,
    goal: ArrayLike,
    wind: Wind | ArrayLike | None = None,
    limits: Limits | None = None,
    solver: str = "CLARABEL",
) -> tuple[NDArray[np.float64], list[NDArray[np.float64]]]:
    """Exact minimum travel time (s) and path (start, transition points, goal) through each sequence of
    region *indices* into ``regions`` (module docstring), all sequences in one convex program.

    Consecutive regions must overlap; infeasible sequences raise ``RuntimeError``."""
    w = _wind_vector(wind if wind is not None else Wind())
    V = (limits or Limits()).max_horizontal_speed_ms
    _check_speeds(w, V)
    start = np.asarray(start, float).reshape(2)
    goal = np.asarray(goal, float).reshape(2)
    seqs = [list(map(int, s)) for s in sequences]
    if any(len(s) == 0 for s in seqs):
        raise ValueError("empty region sequence")
    if not seqs:
        return np.zeros(0), []
    n_pts = [len(s) - 1 for s in seqs]
    P = int(sum(n_pts))
    if P == 0:
        t = float(segment_time(goal - start, w, V))
        return np.full(len(seqs), t), [np.vstack([start, goal]) for _ in seqs]
    origin = 0.5 * (start + goal)
    st = _Stacked.of(regions, origin, _UNIT_M)
    s0 = (start - origin) / _UNIT_M
    sJ = (goal - origin) / _UNIT_M
    pt_off = np.concatenate([[0], np.cumsum(n_pts)])
    reg_of, col_of, seg_a, seg_b = _sequence_layout(seqs, pt_off)
    M, B = st.membership(reg_of, P, col_of)
    K = len(seg_a)
    D, c = _displacements(seg_a, seg_b, s0, sJ, P)
    x = cp.Variable(2 * P)
    t = cp.Variable(K)
    Wk = sp.kron(sp.identity(K, format="csr"), (w / V).reshape(2, 1), format="csr")
    air = cp.reshape(D @ x + c - Wk @ t, (K, 2), order="C")
    prob = cp.Problem(cp.Minimize(cp.sum(t)),
                      [M @ x <= B @ np.ones(P), cp.SOC(t, air, axis=1)])
    prob.solve(solver=solver)
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise RuntimeError(f"fixed-sequence program failed: {prob.status}")
    xv = origin + _UNIT_M * np.asarray(x.value, float).reshape(P, 2)
    paths = [canonical_path(np.vstack([start, xv[pt_off[i]:pt_off[i + 1]], goal]), [regions[r] for r in sq], w, V)
             for i, sq in enumerate(seqs)]
    # the times from the points with the closed form (exact for the returned path)
    times = np.array([float(np.sum(segment_time(np.diff(pa, axis=0), w, V))) for pa in paths])
    return times, paths


def canonical_path(path: ArrayLike, regions: Sequence[Region], wind: ArrayLike, max_airspeed_ms: float,
                   tol_s: float = 1e-5) -> NDArray[np.float64]:
    """The same minimum-time path with its free transition points in a fixed place.

    Where the path runs straight through an overlap, its transition point may lie anywhere on the
    straight piece inside the overlap without changing the time: the optimum is not unique there, and an
    interior-point solver returns a point of it that moves by metres with the last bits of its input
    (measured: 0.75 m and 8.6 m between two BLAS kernels), off the straight line by as much as its
    tolerance allows (the time grows only with the square of the offset: about 0.1 m). So the path is
    cut into maximal straight runs, each from a bend to a bend (where the path turns about a corner:
    unique), a run being a stretch that the chord between its ends flies within ``tol_s`` of the path's
    own time, through the overlaps of its inner points (a real bend of more than about 2 mrad costs
    more); each inner point goes to the middle of the interval of the chord in its overlap after the
    point before it (in flight order). ``path`` is the start, the transition points and the goal; region ``k`` of
    ``regions`` holds the ``k``-th piece."""
    pts = np.asarray(path, float).copy()
    w = np.asarray(wind, float)
    n = len(pts)
    i = 0
    while i < n - 1:
        j, best = i + 1, None
        while j + 1 < n:
            inner = _chord_positions(pts[i], pts[j + 1], regions[i:j + 1])
            excess = (float(segment_time(pts[j + 1] - pts[i], w, max_airspeed_ms))
                      - float(np.sum(segment_time(np.diff(pts[i:j + 2], axis=0), w, max_airspeed_ms))))
            if inner is None or excess > tol_s:
                break
            j, best = j + 1, inner
        if best is not None:
            pts[i + 1:j] = best
        i = j
    return pts


def _chord_positions(a: NDArray[np.float64], b: NDArray[np.float64], regions: Sequence[Region]
                     ) -> NDArray[np.float64] | None:
    """The inner points of a straight run from ``a`` to ``b`` through ``regions`` (one per piece): each on
    the chord at the middle of the chord's interval in the overlap of the regions before and after it that
    lies after the point before (so the points stay in order and apart); None when an overlap misses the
    chord or leaves no room."""
    d = b - a
    out = []
    t_prev = 0.0
    for k in range(1, len(regions)):
        lo, hi = 0.0, 1.0
        for reg in (regions[k - 1], regions[k]):
            ad, room = reg.A @ d, reg.b - reg.A @ a
            with np.errstate(divide="ignore", invalid="ignore"):
                r = room / ad
            if np.any((np.abs(ad) <= 0) & (room < 0)):
                return None
            lo = max(lo, float(np.max(r[ad < 0], initial=-np.inf)))
            hi = min(hi, float(np.min(r[ad > 0], initial=np.inf)))
        lo = max(lo, t_prev)
        if not hi - lo > 1e-9:   # empty, or no room after the point before (the solver's points stay)
            return None
        t_prev = 0.5 * (lo + hi)
        out.append(a + t_prev * d)
    return np.asarray(out).reshape(-1, 2)
