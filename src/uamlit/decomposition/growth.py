"""One IRIS region (:func:`grow_region`) and the settings of IRIS and of the decomposition (:class:`IrisOptions`).

An ellipse ``E = {C u + d : |u| <= 1}`` (``C`` symmetric positive definite) starts as a small disc at the
seed. IRIS (Deits & Tedrake, 2014) then alternates two convex steps:

1. *Separating lines* (:mod:`uamlit.decomposition.halfspaces`): for every convex obstacle piece
   (:mod:`uamlit.decomposition.pieces`), nearest first in the ellipse's whitened frame, the line tangent
   to the ellipse's level set through the piece's closest point, certified against the piece's vertices;
   a piece beyond an earlier line is skipped. The lines intersected with the corridor rectangle give a
   convex polygon ``P = {x : A x <= b}`` that contains ``E`` and touches no obstacle.
2. *Maximum-area inscribed ellipse* (:func:`uamlit.decomposition.ellipse.mvie`): ``max log det C``
   subject to ``|C a_i| + a_i.d <= b_i`` for every row of ``P``.

It stops when the ellipse area grows by less than ``termination_threshold`` (2 %, relative), after
``max_iterations`` polygons, or -- because IRIS does not itself keep the seed -- as soon as a new polygon
would no longer contain the seed, in which case the previous polygon is returned (the rule recommended by
Deits & Tedrake and used by Drake's ``require_sample_point_is_contained``). Every returned region
therefore contains its seed, lies in the corridor and overlaps no obstacle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from uamlit.data.freespace import format_xy
from uamlit.params import CorridorOptions
from uamlit.decomposition.ellipse import MvieResult, mvie, mvie_refine
from uamlit.decomposition.halfspaces import _separating_planes, halfspace_polygon
from uamlit.decomposition.pieces import ConvexPieces, _as_pieces
from uamlit.decomposition.regions import Region
from uamlit.margins import LENGTH_TIE_M, OBSTACLE_MARGIN_M

__all__ = ["IrisOptions", "grow_region", "growth_steps"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class IrisOptions:
    """Settings of IRIS and of the corridor decomposition.

    The defaults follow Deits & Tedrake (2014) and the paper (seed spacing 141 m); the decomposition
    extras (duplicates, gap filling) are uamlit's choices, documented in :mod:`uamlit.decomposition.decompose`.
    """

    #: Stop when the ellipse area grows by less than this fraction between iterations (Deits: 2 %).
    termination_threshold: float = 0.02
    #: Largest number of polygons computed per region (ellipse/polygon alternations).
    max_iterations: int = 20
    #: Radius of the initial disc at the seed, m (only the first set of separating lines uses it).
    initial_radius_m: float = 1.0
    #: Relative accuracy of the returned region's inscribed-ellipse area (barrier duality-gap bound).
    mvie_tol: float = 1e-5
    #: Relative accuracy of the ellipses of the intermediate iterations (refined to ``mvie_tol`` at the
    #: end); far below the 2 % termination threshold.
    mvie_iteration_tol: float = 1e-3
    #: Newton-step limit of one inscribed-ellipse solve.
    mvie_max_newton: int = 300
    #: Seed-grid spacing, m; ``None`` uses :attr:`uamlit.params.CorridorOptions.max_seed_spacing_m`.
    seed_spacing_m: float | None = None
    #: A region is discarded when all its vertices are within this distance of another region, m.
    containment_tol_m: float = LENGTH_TIE_M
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
    #: When ``decompose`` gets two or more ``priority_seeds``, make the regions' overlap graph join the
    #: first and the last of them (the start and the goal) by seeding along the exact shortest path.
    connect_priority_seeds: bool = True
    #: Two regions overlap (are joined) when their intersection exceeds this, m^2 (as
    #: :attr:`uamlit.planning.gcs.GcsOptions.overlap_tol_m2`).
    connect_overlap_m2: float = 1.0
    #: ... and holds a disc of this radius, m (as :attr:`uamlit.planning.gcs.GcsOptions.min_overlap_radius_m`:
    #: thinner overlaps are empty for the OCP, so the planner does not join regions through them).
    connect_overlap_radius_m: float = OBSTACLE_MARGIN_M + 0.5
    #: Rounds of seeding along the shortest path at most (the sample spacing halves every round).
    max_connect_rounds: int = 5
    #: Sample spacing along the shortest path in the first connecting round, m.
    connect_step_m: float = 20.0

    def __post_init__(self) -> None:
        if not (0 < self.termination_threshold < 1):
            raise ValueError("termination_threshold must be in (0, 1)")
        if self.max_iterations < 1:
            raise ValueError("max_iterations must be at least 1")
        if self.initial_radius_m <= 0:
            raise ValueError("initial_radius_m must be positive")
        if not (0 < self.mvie_tol < 0.1) or not (0 < self.mvie_iteration_tol < 0.1):
            raise ValueError("mvie_tol and mvie_iteration_tol must be in (0, 0.1)")
        if self.seed_spacing_m is not None and self.seed_spacing_m <= 0:
            raise ValueError("seed_spacing_m must be positive")
        if self.target_coverage is not None and not (0 < self.target_coverage <= 1):
            raise ValueError("target_coverage must be in (0, 1] or None")

    @property
    def spacing_m(self) -> float:
        """The seed spacing in use, m."""
        return float(self.seed_spacing_m if self.seed_spacing_m is not None
                     else CorridorOptions().max_seed_spacing_m)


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
    if np.any(CA @ s_loc > Cb + LENGTH_TIE_M):
        raise ValueError(f"seed {format_xy(seed)} is outside the corridor")
    C = options.initial_radius_m * np.eye(2)
    d = s_loc.copy()
    area = math.pi * float(np.linalg.det(C))
    best: tuple[FloatArray, FloatArray, MvieResult] | None = None
    iterations = 0
    for it in range(options.max_iterations):
        PA, PB, inside = _separating_planes(pcs, C, d, CA, Cb)
        if inside:
            if it == 0:
                raise ValueError(f"seed {format_xy(seed)} is inside or on an obstacle")
            break
        A = np.vstack([CA, PA])
        b = np.concatenate([Cb, PB])
        if np.any(A @ s_loc > b + LENGTH_TIE_M):
            if it == 0:
                raise ValueError(f"seed {format_xy(seed)} is on an obstacle boundary")
            break  # the new polygon lost the seed: keep the previous one
        res = mvie(A, b, C0=C if it else None, d0=d, tol=max(options.mvie_iteration_tol, options.mvie_tol),
                   max_newton=options.mvie_max_newton)
        new_area = res.area
        best = (A, b, res)
        iterations = it + 1
        growth = (new_area - area) / area
        C, d, area = res.C, res.d, new_area
        if growth < options.termination_threshold:
            break
    assert best is not None
    A, b, res = best
    res = mvie_refine(A, b, res, tol=options.mvie_tol, max_newton=options.mvie_max_newton)
    Cf, df = res.C, res.d
    rows, verts = halfspace_polygon(A, b, s_loc if np.all(A @ s_loc <= b - LENGTH_TIE_M) else df)
    Ar = A[rows]
    br = b[rows] + Ar @ origin
    # the rows on a binary grid (Region.snapped: the same bits on every machine), the vertices anew
    reg = Region(int(region_id), Ar, br, seed.copy(), Cf.copy(), df + origin, iterations, verts + origin).snapped()
    rows, verts = halfspace_polygon(reg.A, reg.b, reg.d)
    return Region(reg.id, reg.A[rows], reg.b[rows], reg.seed, reg.C, reg.d, iterations, verts)


def growth_steps(seed: ArrayLike, pieces: ConvexPieces | Sequence[shapely.Polygon], corridor_A: ArrayLike,
                 corridor_b: ArrayLike, options: IrisOptions = IrisOptions()) -> list[Region]:
    """The IRIS region grown from ``seed`` stopped after 1, 2, ... iterations, up to the iterations the
    unstopped growth (with ``options``) takes: one region per iteration, the last the final region."""
    final = grow_region(seed, pieces, corridor_A, corridor_b, options)
    return [grow_region(seed, pieces, corridor_A, corridor_b, replace(options, max_iterations=k))
            for k in range(1, final.iterations + 1)]
