"""The studies of chapter 7, "Beyond the paper", as result tables (``uamlit book`` writes them to
``data/results/``; the chapter reads them):

* :func:`pareto_table`: the time-energy front of the book's flight (origin 5, the Bronx, at 136 m) and
  of a dense Manhattan row (origin 3, the Upper West Side, at 136 m);
* :func:`wind_table`: the five origins at 136 m on a calm day, in the paper's constant wind and in a
  **synthetic** windy profile (:func:`uamlit.data.wind_profile.synthetic_windy`; not data);
* :func:`altitude_table`: every origin over a grid of cruise altitudes
  (:func:`uamlit.studies.altitude.altitude_grid`, plus the paper's altitudes) in the paper's wind and in
  the windy profile.

Every flight is planned by GCS-OCP for minimum time (the paper's objective) and verified as flown; the
energy is that flight's battery energy.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Callable, Sequence

import pandas as pd

from uamlit.data import wind_profile as wp
from uamlit.data.scenarios import Scenario, table3_scenarios

#: The wind conditions of chapter 7 (None: the paper's constant wind).
WINDS: dict[str, object] = {"calm": wp.calm(), "paper": None, "windy (synthetic)": wp.synthetic_windy()}
#: The flights of the Pareto fronts: (origin, altitude).
PARETO_FLIGHTS: tuple[tuple[str, float], ...] = (("5", 136.0), ("3", 136.0))


def origin_scenarios(altitude_m: float = 136.0) -> list[Scenario]:
    """One Table III row per origin, at ``altitude_m`` (in origin order)."""
    rows = [s for s in table3_scenarios() if s.altitude_m == altitude_m]
    return sorted(rows, key=lambda s: int(s.origin_id))


def pareto_table(buildings, flights: Sequence[tuple[str, float]] = PARETO_FLIGHTS, cost_indices=None,
                 progress: Callable[[str], None] | None = None) -> pd.DataFrame:
    """The Pareto fronts of ``flights`` (:func:`uamlit.studies.pareto.pareto_front`), one row per point."""
    from uamlit.pipeline import PlanConfig, decompose_regions, plan_candidates, prepare
    from uamlit.studies.pareto import DEFAULT_COST_INDICES_S_PER_MJ, pareto_front

    frames = []
    for origin, altitude in flights:
        sc = next(s for s in table3_scenarios() if s.origin_id == origin and s.altitude_m == altitude)
        prep = prepare(sc, buildings)
        dec = decompose_regions(prep)
        front = pareto_front(prep, dec, plan_candidates(prep, dec, PlanConfig()),
                             cost_indices or DEFAULT_COST_INDICES_S_PER_MJ)
        if progress:
            progress(f"Pareto front of origin {origin} at {altitude:g} m: {len(front.points)} points, "
                     f"{'all' if front.all_verified else 'not all'} verified")
        frames.append(front.table().assign(origin=origin, name=sc.name, altitude_m=altitude,
                                           route=front.route_label))
    return pd.concat(frames, ignore_index=True)


def wind_table(buildings_path: str | Path, options=None, progress: Callable[[str], None] | None = None
               ) -> pd.DataFrame:
    """GCS-OCP for the five origins at 136 m in each wind of :data:`WINDS` (column ``wind``)."""
    from uamlit.studies.altitude import wind_sweep

    return wind_sweep(origin_scenarios(), buildings_path, WINDS, options=options, progress=progress)


def altitude_table(buildings_path: str | Path, buildings, options=None,
                   winds: Sequence[str] = ("paper", "windy (synthetic)"),
                   progress: Callable[[str], None] | None = None) -> pd.DataFrame:
    """GCS-OCP for every origin over its altitude grid and the paper's altitudes, in each wind of
    ``winds`` (column ``wind``; column ``paper_altitude`` marks the paper's)."""
    from uamlit.studies.altitude import altitude_grid, wind_sweep

    paper = {}
    for s in table3_scenarios():
        paper.setdefault(s.origin_id, set()).add(s.altitude_m)
    scenarios = []
    for s in origin_scenarios():
        grid = sorted(set(altitude_grid(s, buildings, n_below_free=3)) | paper[s.origin_id])
        scenarios += [replace(s, altitude_m=float(h)) for h in grid]
    df = wind_sweep(scenarios, buildings_path, {w: WINDS[w] for w in winds}, options=options, progress=progress)
    df["paper_altitude"] = [h in paper[str(o)] for o, h in zip(df["origin"], df["altitude_m"])]
    return df
