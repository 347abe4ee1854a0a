"""Tables that put uamlit's numbers next to the paper's (Table III)."""

from __future__ import annotations

from typing import Sequence

import pandas as pd

from uamlit.buildings import BuildingData
from uamlit.params import Params
from uamlit.pipeline import prepare, run_bl1
from uamlit.scenarios import Scenario, load_paper_table3


def data_stage_table(scenarios: Sequence[Scenario], buildings: BuildingData, params: Params | None = None,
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
