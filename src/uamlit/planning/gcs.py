r"""Graph of convex sets: candidate region sequences (Section III-B, Eqs. 18-26, ``CreateGcs`` and
``GetCandidatePaths`` of Algorithm 1).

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
Regions lying inside another region are dropped first (``prune_contained``). ``s->i``
for every region containing the start and ``i->t`` for every region containing the goal (within
``contain_tol_m``), so that several start (goal) regions are handled by one flow problem.

Edge weights (Eq. 18): :math:`w_e = \|c_j - c_i\| / V_{g,e}` with :math:`c_i` the centroid of
:math:`P_i` and :math:`V_{g,e} = V_g(u_e)`, :math:`u_e = (c_j - c_i)/\|c_j - c_i\|`; for a sink edge
``i->t`` the direction is from :math:`c_i` to the goal; when the two points are closer than 1 m the
start-to-goal direction is used. Source edges have weight 0.

The relaxation (``solve_relaxation``)
-------------------------------------
Every edge ``e = (u, v)`` carries a flow :math:`y_e \in [0, 1]` (Eq. 26 relaxed), a time
:math:`\beta_e \ge 0` and the perspective points :math:`z_e = y_e x_e`, :math:`z'_e = y_e x'_e`
(Eq. 19). :math:`x_e` is the point where the path *enters* region ``u`` and :math:`x'_e` where it
enters region ``v``; the straight piece :math:`x_e \to x'_e` is flown inside :math:`P_u`:

.. math::
   \min \sum_e \beta_e \quad\text{(Eq. 20)}\quad\text{s.t.}\quad
   \begin{cases}
   \|z'_e - z_e - W\beta_e\| \le V\beta_e & \text{(cost, ``exact``; or Eq. 21: } V_{g,e}\beta_e \ge \|z'_e - z_e\|)\\
   \sum_{e\in\mathrm{out}(s)} y_e = 1,\ \sum_{e\in\mathrm{in}(t)} y_e = 1 & \text{(Eq. 22)}\\
   \sum_{\mathrm{out}(v)} y_e = \sum_{\mathrm{in}(v)} y_e \le 1 & \text{(Eqs. 23, 24)}\\
   \sum_{\mathrm{out}(v)} z_e = \sum_{\mathrm{in}(v)} z'_e & \text{(Eq. 25)}\\
   A_u z_e \le b_u y_e,\ A_u z'_e \le b_u y_e,\ A_v z'_e \le b_v y_e & \text{(Eq. 26, strengthened)}\\
   z_e = z'_e = p_0 y_e \text{ on } s\to i,\quad z'_e = p_J y_e \text{ on } i \to t. &
   \end{cases}

The extra membership :math:`A_u z'_e \le b_u y_e` puts the transition point in :math:`P_u \cap P_v`:
with Eq. 26 alone the piece :math:`x_e \to x'_e` joins a point of :math:`P_u` to a point of
:math:`P_v` and may cut through an obstacle between them; with it, both end points lie in :math:`P_u`
and, by convexity, the whole piece does. For a 0/1 flow this is exactly "the path visits the regions of
the sequence in order and every straight piece lies in one region".

Every family is *one* CVXPY constraint on stacked variables (``y``, ``beta`` of length ``m`` and the
flattened points of length ``2m``) with sparse coefficient matrices: the :math:`A_i` blocks of all edges
are stacked into one sparse matrix. The problem is solved with Clarabel.

``cost_model="exact"`` (default) uses the wind cone; ``"constant"`` is the paper's Eq. 21 with the
constant per-edge :math:`V_{g,e}`. The exact model is the default because (i) it is the true minimum
time of every piece, so the relaxation value is a *lower bound* on the time of every candidate (the
tightness ratio is meaningful), (ii) it does not depend on an arbitrary edge direction, and (iii) it
is no dearer (one 3-dimensional cone per edge either way; measured faster, below).

For conditioning, the conic programs work in a shifted and scaled frame: coordinates relative to the
start-goal midpoint in km, times in units of (1 km) / V, so that the airspeed is 1 (raw EPSG:32118
coordinates, ~3e5 m, made Clarabel stop at inaccurate solutions whose value exceeded the best
candidate's time).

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

Cost model, measured (wind 1.6 E, 4.9 N m/s, 100 walks): relaxation / best time 0.995 (origin 3) and
0.999 (origin 2) with the exact cone, 0.866 and 0.880 with the constant V_g,e (whose value is not a
bound); best candidates within 0.03 % of each other; relaxation solve 0.2-0.35 s exact vs 0.35-0.5 s
constant.

Candidates (``round_candidates``)
---------------------------------
The paper's rounding: ``n_random_walks`` seeded random walks from ``s`` choose an outgoing edge with
probability proportional to its flow, never revisit a vertex and backtrack at dead ends (a randomised
depth-first search over edges with :math:`y_e >` ``flow_tol``: the order of the untried outgoing edges at
each vertex is a weighted random permutation), plus the greedy walk that always takes the largest flow.
Sequences are deduplicated. When there are more than ``n_exact_ranked`` (100) of them they are first
pre-ranked by an upper bound on their time, the time through the relaxation's own transition points
:math:`x'_e = z'_e / y_e` of the walk's edges (feasible for the sequence: :math:`x'_e \in P_u \cap
P_v`); the greedy sequence is always kept. The survivors are ranked by their *exact* minimum travel time
(``sequence_times``):

.. math:: \min \sum_{k=1}^{K} t_k \ \text{ s.t. }\ \|x_k - x_{k-1} - W t_k\| \le V t_k,\
          x_0 = p_0,\ x_K = p_J,\ x_k \in P_{r_k}\cap P_{r_{k+1}}\ (0<k<K),

one convex program for all sequences at once (the blocks are independent, so the optimum of the sum is
the sum of the optima). The best ``max_candidates`` are kept.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Literal, Sequence

import cvxpy as cp
import networkx as nx
import numpy as np
import scipy.sparse as sp
import shapely
from numpy.typing import ArrayLike, NDArray

from uamlit.data.freespace import format_xy
from uamlit.params import Limits, Wind
from uamlit.decomposition.regions import Region

__all__ = [
    "Candidate", "CostModel", "GcsGraph", "GcsOptions", "GcsResult", "GcsTimings", "Relaxation", "build_graph",
    "ground_speed", "load_result", "plan", "round_candidates", "save_result", "segment_time",
    "sequence_times", "solve_relaxation",
]

CostModel = Literal["exact", "constant"]


# ----------------------------------------------------------------------------------------------------
# Options and results
# ----------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class GcsOptions:
    """Settings of the GCS planner."""

    #: Number of seeded random walks of the rounding (the greedy walk is added to them).
    n_random_walks: int = 500
    #: Seed of the random walks.
    seed: int = 0
    #: Number of candidates kept (the paper's "top few").
    max_candidates: int = 5
    #: Distinct sequences whose exact minimum time is computed; when the walks find more, they are
    #: pre-ranked by the (upper-bound) time through the relaxation's transition points.
    n_exact_ranked: int = 100
    #: ``"exact"``: wind cone cost of every piece; ``"constant"``: Eq. 21 with the per-edge V_g,e.
    cost_model: CostModel = "exact"
    #: Two regions are joined when their intersection area exceeds this, m².
    overlap_tol_m2: float = 1.0
    #: A point is in a region when ``A x <= b + contain_tol_m``, m.
    contain_tol_m: float = 1e-6
    #: Edges with relaxed flow at or below this are not followed by the walks.
    flow_tol: float = 1e-6
    #: Drop regions whose polygon lies inside another region (up to ``overlap_tol_m2`` of area) before
    #: building the graph; they add edges (and fractional flow splits) but no free space.
    prune_contained: bool = True
    #: Join two regions only when their overlap also exceeds this fraction of the smaller region's area
    #: (0 keeps every overlapping pair). Prunes the edges through thin slivers of overlap, which split the
    #: relaxed flow without adding useful routes; ignored (every overlapping pair kept) when the pruning
    #: would disconnect the start from the goal.
    min_overlap_fraction: float = 0.05
    #: CVXPY solver name.
    solver: str = "CLARABEL"

    def __post_init__(self) -> None:
        if self.n_random_walks < 0:
            raise ValueError("n_random_walks must be >= 0")
        if self.max_candidates < 1:
            raise ValueError("max_candidates must be >= 1")
        if self.n_exact_ranked < self.max_candidates:
            raise ValueError("n_exact_ranked must be >= max_candidates")
        if self.cost_model not in ("exact", "constant"):
            raise ValueError(f"unknown cost model {self.cost_model!r}: use 'exact' or 'constant'")
        if self.overlap_tol_m2 < 0 or self.contain_tol_m < 0 or self.flow_tol < 0:
            raise ValueError("tolerances must be non-negative")
        if not (0 <= self.min_overlap_fraction < 1):
            raise ValueError("min_overlap_fraction must be in [0, 1)")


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


@dataclass(frozen=True, eq=False)
class Relaxation:
    """Solution of the convex relaxation (Eqs. 19-25, y in [0, 1])."""

    value_s: float
    status: str
    #: Flow y_e per edge of ``GcsGraph.edges``.
    flow: NDArray[np.float64]
    #: Relaxed time beta_e per edge, s.
    beta_s: NDArray[np.float64]
    #: Transition points x'_e = z'_e / y_e (NaN where y_e <= flow_tol), (m, 2).
    head_points: NDArray[np.float64]
    cost_model: CostModel
    solve_time_s: float
    n_variables: int
    n_constraint_rows: int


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
    """Outcome of :func:`plan`."""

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


def save_result(result: GcsResult, path: str | Path) -> None:
    """Write a :class:`GcsResult` as JSON, atomically (region ids refer to the saved regions)."""
    from uamlit.io import atomic_write_text

    atomic_write_text(path, json.dumps(result.to_dict(), indent=1))


def load_result(path: str | Path) -> GcsResult:
    return GcsResult.from_dict(json.loads(Path(path).read_text()))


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
        drop = _contained_regions(polys, options.overlap_tol_m2)
        # Containment is up to overlap_tol_m2 of area: never drop a region holding the start or the goal.
        drop &= ~np.array([bool(r.contains(start, options.contain_tol_m) or r.contains(goal, options.contain_tol_m))
                           for r in regions])
        pruned = tuple(int(r.id) for r, d in zip(regions, drop) if d)
        regions = [r for r, d in zip(regions, drop) if not d]
        polys = polys[~drop]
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
    area = shapely.area(shapely.intersection(polys[a], polys[b])) if len(a) else np.zeros(0)
    ok = area > options.overlap_tol_m2
    s_idx = np.flatnonzero(in_start)
    g_idx = np.flatnonzero(in_goal)

    def edge_list(keep: NDArray[np.bool_]) -> NDArray[np.int64]:
        return np.concatenate([
            np.stack([a[keep], b[keep]], 1), np.stack([b[keep], a[keep]], 1),
            np.stack([np.full(len(s_idx), n), s_idx], 1),
            np.stack([g_idx, np.full(len(g_idx), n + 1)], 1),
        ]).astype(np.int64)

    if options.min_overlap_fraction > 0 and len(a):
        areas = shapely.area(polys)
        thick = ok & (area > options.min_overlap_fraction * np.minimum(areas[a], areas[b]))
        if _connected(edge_list(thick), n):
            ok = thick   # else: pruning would disconnect start and goal; keep every overlapping pair
    a, b, area = a[ok], b[ok], area[ok]
    edges = edge_list(np.ones(len(a), bool))
    overlap = np.concatenate([area, area, np.zeros(len(s_idx) + len(g_idx))])

    centroids = np.array([[c.x, c.y] for c in shapely.centroid(polys)]) if n else np.zeros((0, 2))
    pts = np.vstack([centroids, start, goal])
    vec = pts[edges[:, 1]] - pts[edges[:, 0]]
    dist = np.linalg.norm(vec, axis=1)
    fallback = (goal - start) / max(float(np.linalg.norm(goal - start)), 1e-12)
    if not np.isfinite(fallback).all() or np.linalg.norm(goal - start) < 1e-9:
        fallback = np.array([1.0, 0.0])
    direction = np.where(dist[:, None] >= 1.0, vec / np.maximum(dist, 1e-12)[:, None], fallback)
    vg = ground_speed(direction, w, vmax)
    weight = np.where(edges[:, 0] == n, 0.0, dist / vg)
    _check_connected(edges, n, start, goal, options.overlap_tol_m2)
    return GcsGraph(tuple(regions), start, goal, edges, overlap, direction, vg, weight, centroids,
                    tuple(int(i) for i in s_idx), tuple(int(i) for i in g_idx), (float(w[0]), float(w[1])),
                    float(vmax), pruned)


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


# ----------------------------------------------------------------------------------------------------
# Sparse helpers
# ----------------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Stacked:
    """All region half-spaces stacked: rows ``offset[i]:offset[i+1]`` of ``A``, ``b`` are region i."""

    A: NDArray[np.float64]
    b: NDArray[np.float64]
    offset: NDArray[np.int64]

    @classmethod
    def of(cls, regions: Sequence[Region], origin: NDArray[np.float64], unit_m: float) -> "_Stacked":
        """Half-spaces in the scaled frame ``x' = (x - origin) / unit_m``: ``A x' <= (b - A origin) / unit_m``."""
        counts = np.array([len(r.b) for r in regions], dtype=np.int64)
        offset = np.concatenate([[0], np.cumsum(counts)])
        A = np.vstack([r.A for r in regions]) if regions else np.zeros((0, 2))
        b = np.concatenate([r.b for r in regions]) if regions else np.zeros(0)
        return cls(A, (b - A @ origin) / unit_m, offset)

    def membership(self, region_of: NDArray[np.int64], n_cols: int, col_of: NDArray[np.int64]
                   ) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """Sparse ``M`` (R, 2 n_cols) and ``B`` (R, n_cols) such that ``M z <= B y`` says
        ``A_{region_of[k]} z[col_of[k]] <= b_{region_of[k]} y[col_of[k]]`` for every k; points are
        flattened as ``z[2c], z[2c + 1]``."""
        counts = self.offset[region_of + 1] - self.offset[region_of]
        rows_total = int(counts.sum())
        owner = np.repeat(np.arange(len(region_of)), counts)
        local = np.arange(rows_total) - np.repeat(np.cumsum(counts) - counts, counts)
        src_rows = self.offset[region_of][owner] + local
        cols = col_of[owner]
        r = np.arange(rows_total)
        M = sp.csr_matrix(
            (np.concatenate([self.A[src_rows, 0], self.A[src_rows, 1]]),
             (np.concatenate([r, r]), np.concatenate([2 * cols, 2 * cols + 1]))),
            shape=(rows_total, 2 * n_cols))
        B = sp.csr_matrix((self.b[src_rows], (r, cols)), shape=(rows_total, n_cols))
        return M, B


#: Length unit of the conic programs, m. Coordinates are shifted to the start-goal midpoint and divided
#: by this, and times are measured in units of ``_UNIT_M / V`` (so the airspeed is 1): EPSG:32118
#: coordinates (~3e5 m) used as they are make Clarabel's problems badly scaled.
_UNIT_M = 1000.0


def _selector(idx: NDArray[np.int64], n_cols: int) -> sp.csr_matrix:
    """Sparse (len(idx), n_cols) picking entries ``idx``."""
    k = len(idx)
    return sp.csr_matrix((np.ones(k), (np.arange(k), idx)), shape=(k, n_cols))


def _point_selector(idx: NDArray[np.int64], n_cols: int) -> sp.csr_matrix:
    """Sparse (2 len(idx), 2 n_cols) picking flattened points ``idx``."""
    return sp.kron(_selector(idx, n_cols), sp.identity(2), format="csr")


# ----------------------------------------------------------------------------------------------------
# Relaxation
# ----------------------------------------------------------------------------------------------------


def solve_relaxation(graph: GcsGraph, options: GcsOptions | None = None) -> Relaxation:
    """Solve the convex relaxation of the shortest-path program (module docstring) with Clarabel."""
    options = options or GcsOptions()
    n, m = graph.n_regions, len(graph.edges)
    tail, head = graph.edges[:, 0], graph.edges[:, 1]
    is_src = tail == n
    is_snk = head == n + 1
    inner = ~is_src & ~is_snk
    V = graph.max_airspeed_ms
    w = np.asarray(graph.wind) / V                      # scaled: airspeed 1
    origin = 0.5 * (graph.start + graph.goal)
    tau = _UNIT_M / V                                   # time unit, s
    st = _Stacked.of(graph.regions, origin, _UNIT_M)
    p0 = (graph.start - origin) / _UNIT_M
    pJ = (graph.goal - origin) / _UNIT_M
    all_e = np.arange(m)

    y = cp.Variable(m, name="y")
    beta = cp.Variable(m, name="beta")
    z = cp.Variable(2 * m, name="z")        # tail points z_e, flattened
    zp = cp.Variable(2 * m, name="zp")      # head points z'_e, flattened

    cons: list[cp.Constraint] = [y >= 0, y <= 1]
    # Membership (Eq. 26 + transition point in both regions).
    e_tail = all_e[~is_src]
    M1, B1 = st.membership(tail[e_tail], m, e_tail)
    e_in = all_e[inner]
    M2, B2 = st.membership(np.concatenate([head[e_in], tail[e_in]]), m, np.concatenate([e_in, e_in]))
    cons += [M1 @ z <= B1 @ y, M2 @ zp <= B2 @ y]
    # Fixed end points of source and sink edges.
    e_s, e_t = all_e[is_src], all_e[is_snk]
    Ps, Pt = _point_selector(e_s, m), _point_selector(e_t, m)
    Ss, St = _selector(e_s, m), _selector(e_t, m)
    cons += [Ps @ z == sp.kron(Ss, p0.reshape(2, 1), format="csr") @ y,
             Ps @ zp == sp.kron(Ss, p0.reshape(2, 1), format="csr") @ y,
             Pt @ zp == sp.kron(St, pJ.reshape(2, 1), format="csr") @ y]
    # Flow (Eqs. 22-24) and continuity (Eq. 25) on region vertices.
    out_m = sp.csr_matrix((np.ones((~is_src).sum()), (tail[~is_src], e_tail)), shape=(n, m))
    in_m = sp.csr_matrix((np.ones((~is_snk).sum()), (head[~is_snk], all_e[~is_snk])), shape=(n, m))
    cons += [cp.sum(y[e_s]) == 1, cp.sum(y[e_t]) == 1, out_m @ y == in_m @ y, out_m @ y <= 1]
    I2 = sp.identity(2, format="csr")
    cons += [sp.kron(out_m, I2, format="csr") @ z == sp.kron(in_m, I2, format="csr") @ zp]
    # Cost.
    delta = cp.reshape(zp - z, (m, 2), order="C")
    if options.cost_model == "exact":
        air = delta - cp.reshape(sp.kron(sp.identity(m, format="csr"), w.reshape(2, 1), format="csr") @ beta,
                                 (m, 2), order="C")
        cons += [cp.SOC(beta, air, axis=1)]
    else:
        cons += [cp.SOC(cp.multiply(graph.ground_speed_ms / V, beta), delta, axis=1)]
    prob = cp.Problem(cp.Minimize(cp.sum(beta)), cons)
    t0 = time.perf_counter()
    prob.solve(solver=options.solver)
    solve_time = time.perf_counter() - t0
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise RuntimeError(f"GCS relaxation failed: {prob.status}")
    yv = np.clip(np.asarray(y.value, float), 0.0, 1.0)
    zpv = np.asarray(zp.value, float).reshape(m, 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        heads = np.where((yv > options.flow_tol)[:, None], origin + _UNIT_M * zpv / yv[:, None], np.nan)
    n_rows = sum(int(np.prod(c.shape)) if c.shape else 1 for c in cons)
    return Relaxation(tau * float(prob.value), str(prob.status), yv, tau * np.asarray(beta.value, float), heads,
                      options.cost_model, solve_time, 4 * m + 2 * m, n_rows)


# ----------------------------------------------------------------------------------------------------
# Exact time through fixed sequences
# ----------------------------------------------------------------------------------------------------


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
    # Membership of each transition point in the two regions it joins.
    reg_of, col_of = [], []
    # Segment k: from point a (index, -1 = start) to point b (index, -2 = goal).
    seg_a, seg_b = [], []
    for si, s in enumerate(seqs):
        base = pt_off[si]
        for k in range(len(s) - 1):
            reg_of += [s[k], s[k + 1]]
            col_of += [base + k, base + k]
        idx = [-1] + [base + k for k in range(len(s) - 1)] + [-2]
        seg_a += idx[:-1]
        seg_b += idx[1:]
    M, B = st.membership(np.asarray(reg_of, np.int64), P, np.asarray(col_of, np.int64))
    seg_a, seg_b = np.asarray(seg_a), np.asarray(seg_b)
    K = len(seg_a)
    # delta = D x + c, flattened (2K,)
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
    D = sp.csr_matrix((vals, (rows, cols)), shape=(2 * K, 2 * P))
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
    pts_all = np.vstack([xv, goal, start])  # index -2 -> goal, -1 -> start
    deltas = pts_all[seg_b] - pts_all[seg_a]
    # Recompute the times from the points with the closed form (exact for the returned path).
    seg_t = segment_time(deltas, w, V)
    seg_off = np.concatenate([[0], np.cumsum([len(s) for s in seqs])])
    times = np.array([seg_t[seg_off[i]:seg_off[i + 1]].sum() for i in range(len(seqs))])
    paths = [np.vstack([start, xv[pt_off[i]:pt_off[i + 1]], goal]) for i in range(len(seqs))]
    return times, paths


# ----------------------------------------------------------------------------------------------------
# Rounding
# ----------------------------------------------------------------------------------------------------


def _walk(out_edges: list[NDArray[np.int64]], out_flow: list[NDArray[np.float64]], heads: NDArray[np.int64],
          source: int, sink: int, rng: np.random.Generator | None) -> list[int] | None:
    """Depth-first search from ``source`` to ``sink`` over positive-flow edges, never revisiting a
    vertex. At each vertex the outgoing edges are tried in a flow-weighted random order (``rng``) or in
    decreasing flow (``rng is None``, the greedy walk). Returns the edge indices of the path."""
    n_v = len(out_edges)
    visited = np.zeros(n_v, bool)
    visited[source] = True

    def order(v: int) -> list[int]:
        e, f = out_edges[v], out_flow[v]
        if len(e) == 0:
            return []
        if rng is None:
            key = f
        else:  # weighted random permutation (Gumbel top-k): P(first = e) proportional to y_e
            key = np.log(f) + rng.gumbel(size=len(f))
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
    rng = np.random.default_rng(options.seed)
    seen: dict[tuple[int, ...], list[int]] = {}
    for k in range(options.n_random_walks + 1):
        p = _walk(out_edges, out_flow, heads, graph.source, graph.sink, None if k == 0 else rng)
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
        keep = sorted(range(1, len(seqs)), key=lambda i: (ub[i], len(seqs[i]), seqs[i]))
        seqs = [seqs[0]] + [seqs[i] for i in keep[: options.n_exact_ranked - 1]]
    times, paths = sequence_times(graph.regions, seqs, graph.start, graph.goal, graph.wind,
                                  Limits(max_horizontal_speed_ms=graph.max_airspeed_ms), options.solver)
    # Ties (equal times to the microsecond, e.g. a sequence padded with a region the path merely
    # crosses) go to the shorter sequence, then the lexicographically smaller one (deterministic).
    order_c = sorted(range(len(seqs)), key=lambda i: (round(float(times[i]), 6), len(seqs[i]), seqs[i]))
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


# ----------------------------------------------------------------------------------------------------
# Top level
# ----------------------------------------------------------------------------------------------------


def plan(
    regions: Sequence[Region],
    start: ArrayLike,
    goal: ArrayLike,
    wind: Wind | ArrayLike | None = None,
    limits: Limits | None = None,
    options: GcsOptions | None = None,
) -> GcsResult:
    """``CreateGcs`` + ``GetCandidatePaths``: graph, relaxation, rounding and ranking."""
    options = options or GcsOptions()
    t0 = time.perf_counter()
    graph = build_graph(regions, start, goal, wind, limits, options)
    t1 = time.perf_counter()
    relax = solve_relaxation(graph, options)
    t2 = time.perf_counter()
    cands, n_unique = round_candidates(graph, relax, options)
    t3 = time.perf_counter()
    best = cands[0]
    id_to_idx = {int(r.id): k for k, r in enumerate(graph.regions)}
    e = _sequence_edges(graph, [id_to_idx[i] for i in best.region_ids])
    f = relax.flow[e]
    return GcsResult(
        n_vertices=graph.n_regions, n_edges=graph.n_region_edges, relaxation_value_s=relax.value_s,
        best_time_s=best.time_s, best_min_flow=float(f.min()), best_flow_product=float(np.prod(f)),
        candidates=tuple(cands), timings=GcsTimings(t1 - t0, t2 - t1, t3 - t2),
        start=(float(graph.start[0]), float(graph.start[1])), goal=(float(graph.goal[0]), float(graph.goal[1])),
        options=options, n_unique_sequences=n_unique, relaxation_status=relax.status,
    )
