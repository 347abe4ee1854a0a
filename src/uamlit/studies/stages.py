"""The first stages on every row of Table III (chapters 1-3): the data and BL1 (:func:`data_table`, fast,
run live by chapter 1), and the obstacles, IRIS regions and GCS graph of every corridor
(:func:`stages_table`, the committed ``data/results/stages.csv`` that chapters 2 and 3 read); and the GCS
planner on one corridor's regions under other settings (:func:`gcs_variants`, chapter 3)."""

from __future__ import annotations

from typing import Callable, Iterable, Mapping, Sequence

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from uamlit.data.buildings import BuildingData
from uamlit.data.scenarios import Scenario, load_paper_table3
from uamlit.decomposition.regions import Region
from uamlit.params import Limits, Params, Wind
from uamlit.pipeline import PlanConfig, decompose_regions, plan_candidates, prepare, run_bl1
from uamlit.planning.gcs import GcsOptions, find_candidates

__all__ = ["data_table", "gcs_variants", "stages_table"]


def data_table(scenarios: Sequence[Scenario], buildings: BuildingData, params: Params | None = None,
               paper: pd.DataFrame | None = None) -> pd.DataFrame:
    """Per Table III row: distance, obstacle count and BL1 time, uamlit's next to the paper's."""
    paper = load_paper_table3() if paper is None else paper
    rows = []
    for s, (_, p) in zip(scenarios, paper.iterrows(), strict=True):
        prepared = prepare(s, buildings, params)
        b = run_bl1(prepared)
        rows.append({
            "origin": s.origin_id,
            "altitude_m": s.altitude_m,
            "distance_km": round(s.distance_m / 1000.0, 2),
            "paper_distance_km": p["dist_to_jfk_km"],
            "n_obstacles": prepared.obstacles.count,
            "paper_n_obstacles": int(p["n_obstacles"]),
            "bl1_s": round(b.flight_time_s, 1),
            "paper_bl1_s": float(p["bl1_flight_s"]),
            "bl1_diff_pct": round(100.0 * (b.flight_time_s - p["bl1_flight_s"]) / p["bl1_flight_s"], 2),
        })
    return pd.DataFrame(rows)


def stages_table(scenarios: Iterable[Scenario], buildings: BuildingData, config: PlanConfig | None = None,
                 progress: Callable[[str], None] | None = None) -> pd.DataFrame:
    """Per scenario (a Table III row), the pipeline's stages of chapters 1-3 as ``uamlit plan`` runs them:
    obstacles, convex obstacle pieces, IRIS regions, the coverage of the free corridor area (%), the
    decomposition's time (s, and the median per region, ms), and the GCS graph's edges, its relaxation and
    best candidate (s), their ratio, the candidates kept and the planner's time (s)."""
    config = config or PlanConfig()
    rows = []
    for s in scenarios:
        p = prepare(s, buildings, config.params)
        d = decompose_regions(p)
        r = plan_candidates(p, d, config)
        rows.append({"origin": s.origin_id, "altitude_m": s.altitude_m, "obstacles": p.obstacles.count,
                     "convex pieces": d.n_pieces, "regions": len(d.regions), "coverage_pct": 100 * d.coverage,
                     "iris_s": d.total_s, "median_ms_per_region": 1000 * np.median(d.region_times_s),
                     "edges": r.n_edges, "relaxation_s": r.relaxation_value_s, "best_s": r.best_time_s,
                     "tightness": r.tightness, "candidates": len(r.candidates), "gcs_s": r.timings.total_s})
        if progress:
            progress(f"stages of origin {s.origin_id} at {s.altitude_m:g} m: {len(d.regions)} regions, "
                     f"{len(r.candidates)} candidates")
    return pd.DataFrame(rows)


def gcs_variants(regions: Sequence[Region], start: ArrayLike, goal: ArrayLike, wind: Wind | ArrayLike | None,
                 limits: Limits | None, variants: Mapping[str, GcsOptions]) -> pd.DataFrame:
    """The GCS planner on the same regions under each named :class:`GcsOptions` of ``variants``: edges,
    relaxation and best candidate (s), their ratio and the smallest flow along the best candidate."""
    rows = []
    for name, o in variants.items():
        r = find_candidates(regions, start, goal, wind, limits, o)
        rows.append({"variant": name, "edges": r.n_edges,
                     "relaxation_s": r.relaxation_value_s, "best_s": r.best_time_s,
                     "relaxation / best": r.tightness, "min flow on best": r.best_min_flow})
    return pd.DataFrame(rows)
