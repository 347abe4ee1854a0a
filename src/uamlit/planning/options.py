"""Settings of the GCS planner (:class:`GcsOptions`) and the cost models of one straight piece."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from uamlit.margins import CONTAIN_TOL_M, OBSTACLE_MARGIN_M

__all__ = ["CostModel", "GcsOptions"]

CostModel = Literal["exact", "constant"]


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
    #: A point is in a region when ``A x <= b + contain_tol_m``, m (the decomposition's margin).
    contain_tol_m: float = CONTAIN_TOL_M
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
    #: Join two regions only when their overlap holds a disc of this radius, m. The OCP keeps
    #: ``OBSTACLE_MARGIN_M`` (2 m) inside every region, so an overlap that does not hold a disc of that
    #: radius is empty for it and every candidate through it is infeasible (measured on tower-side origins
    #: in Lower Manhattan and Midtown: overlaps 1.2-1.4 m wide and at Hudson Yards 3.1 m, IPOPT's "local infeasibility" after 60-200
    #: iterations on every candidate); 0.5 m more leaves the position a window of 1 m. No edge of Table
    #: III's graphs is this thin (their thinnest overlaps hold discs of 5 m). When only such overlaps join the start to the goal, :func:`build_graph` raises
    #: :class:`NarrowPassageError` naming the widest of them.
    min_overlap_radius_m: float = OBSTACLE_MARGIN_M + 0.5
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
        if self.min_overlap_radius_m < 0:
            raise ValueError("min_overlap_radius_m must be non-negative")
        if not (0 <= self.min_overlap_fraction < 1):
            raise ValueError("min_overlap_fraction must be in [0, 1)")
