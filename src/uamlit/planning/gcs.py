r"""Graph of convex sets: candidate region sequences (Section III-B, Eqs. 18-26, ``CreateGcs`` and
``GetCandidatePaths`` of Algorithm 1).

Everything is planar (EPSG:32118 metres, x = east, y = north), the wind ``W`` is constant and the
vehicle flies at most at the horizontal airspeed ``V = V_l,max`` (50.4 m/s). :func:`find_candidates`
chains the stages, each in its own module (this one gathers their public names):

* :mod:`uamlit.planning.options` -- the settings, :class:`GcsOptions`;
* :mod:`uamlit.planning.graph` -- the travel time of one straight piece in wind (:func:`segment_time`,
  :func:`ground_speed`) and the graph of regions with its overlap edges and Eq. 18 weights
  (:func:`build_graph`, :class:`GcsGraph`; pruning of contained regions and thin overlaps);
* :mod:`uamlit.planning.relaxation` -- the convex relaxation of the shortest path (:func:`solve_relaxation`,
  CVXPY + Clarabel, the exact wind cone or the paper's Eq. 21), in the scaled frame of
  :mod:`uamlit.planning.sparse`;
* :mod:`uamlit.planning.rounding` -- the randomised rounding into candidate sequences
  (:func:`round_candidates`);
* :mod:`uamlit.planning.sequences` -- the candidates' exact minimum times (:func:`sequence_times`),
  :class:`Candidate`, :class:`GcsResult` and its save/load.
"""

from __future__ import annotations

import time
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike

from uamlit.params import Limits, Wind
from uamlit.decomposition.regions import Region
from uamlit.planning.graph import GcsGraph, NarrowPassageError, build_graph, ground_speed, segment_time
from uamlit.planning.options import CostModel, GcsOptions
from uamlit.planning.relaxation import Relaxation, solve_relaxation
from uamlit.planning.rounding import _sequence_edges, round_candidates
from uamlit.planning.sequences import Candidate, GcsResult, GcsTimings, sequence_times
from uamlit.planning.sparse import _UNIT_M  # noqa: F401  (used as gcs._UNIT_M by benchmarks/bench_gcs.py)

__all__ = [
    "Candidate", "CostModel", "GcsGraph", "GcsOptions", "GcsResult", "GcsTimings", "NarrowPassageError", "Relaxation",
    "build_graph",
    "find_candidates", "ground_speed", "round_candidates", "segment_time",
    "sequence_times", "solve_relaxation",
]


def find_candidates(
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
