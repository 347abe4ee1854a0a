"""Flights over a grid of cruise altitudes (and of wind profiles) on Dask, and the best altitude.

The trade-off is real: higher means fewer obstacles (a straighter cruise) and, in a real profile,
usually a stronger wind, but a longer climb and descent at ``V_v,max`` = 1.5 m/s (each 100 m costs
about 67 s each way). :func:`altitude_grid` spans the permitted range from its lowest altitude (136 m)
to where the corridor's obstacles vanish (the tallest top plus the 50 m vertical buffer), plus a few
altitudes above; :func:`best_altitudes` plans every altitude of every flight in one :func:`uamlit.batch.run_batch` (in
parallel, cached); :func:`best_altitude` picks the verified altitude of least objective of one curve;
:func:`best_altitude_table` and :func:`altitude_slopes` are chapter 7's tables of the curves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import pandas as pd

#: Altitudes above the obstacle-free one added to the grid, m.
ABOVE_FREE_M: tuple[float, ...] = (100.0, 250.0)


def obstacle_free_altitude_m(scenario, buildings, params=None) -> float:
    """The lowest cruise altitude (m AMSL) without obstacles in the scenario's corridor: the tallest
    obstacle top at the lowest permitted altitude plus the vertical buffer (at least the lowest altitude).
    The end points are not checked here (an origin inside an obstacle at 136 m is the case a higher
    altitude may solve; each altitude's plan checks them)."""
    from uamlit.data.buildings import BuildingData
    from uamlit.data.geo import CorridorGeometry, to_planar
    from uamlit.data.obstacles import obstacles_at_altitude
    from uamlit.params import Params

    p = params or Params()
    lo = p.limits.min_altitude_m
    gdf = buildings.buildings if isinstance(buildings, BuildingData) else buildings
    corridor = CorridorGeometry.from_points(to_planar(scenario.origin_lat, scenario.origin_lon),
                                            to_planar(scenario.dest_lat, scenario.dest_lon), p.corridor)
    tops = obstacles_at_altitude(gdf, corridor, lo, p.limits).gdf["top_amsl_m"].to_numpy(float)
    tops = tops[np.isfinite(tops)]
    return max(lo, float(tops.max()) + p.limits.vertical_buffer_m) if tops.size else lo


def altitude_grid(scenario, buildings, params=None, n_below_free: int = 4,
                  above_free_m: Sequence[float] = ABOVE_FREE_M) -> tuple[float, ...]:
    """``n_below_free`` altitudes from the lowest permitted up to the obstacle-free altitude (rounded up
    to whole metres), plus ``above_free_m`` above it, within the permitted range."""
    from uamlit.params import Params

    p = params or Params()
    lo, hi = p.limits.min_altitude_m, p.limits.max_altitude_m
    free = math.ceil(obstacle_free_altitude_m(scenario, buildings, p))
    below = np.linspace(lo, free, max(n_below_free, 1) + 1) if free > lo else np.array([lo])
    grid = sorted({float(round(h)) for h in below} | {float(free + d) for d in above_free_m})
    return tuple(h for h in grid if lo <= h <= hi)


@dataclass(frozen=True)
class BestAltitude:
    """The best altitude of one flight and the curve it was chosen from."""

    altitude_m: float
    flight_time_s: float
    energy_mj: float
    #: The value minimised (s for time and cost index, MJ for energy).
    objective_value: float
    objective: str
    curve: pd.DataFrame


def objective_column(df: pd.DataFrame, objective: str = "time", cost_index_s_per_mj: float = 0.0) -> pd.Series:
    """The value of ``objective`` for every row of a results table
    (:func:`uamlit.trajectory.ocp.problem.objective_value`)."""
    from uamlit.trajectory.ocp.problem import objective_value

    return objective_value(objective, cost_index_s_per_mj, df["flight_time_s"].astype(float),
                           df["energy_MJ"].astype(float))


def best_altitude(curve: pd.DataFrame, objective: str = "time", cost_index_s_per_mj: float = 0.0) -> BestAltitude:
    """The verified altitude (``status == "ok"``) of least objective in ``curve`` (one row per altitude)."""
    ok = curve[curve["status"] == "ok"]
    if ok.empty:
        raise ValueError("no altitude of the grid gave a verified flight")
    value = objective_column(ok, objective, cost_index_s_per_mj)
    i = value.idxmin()
    row = ok.loc[i]
    return BestAltitude(float(row["altitude_m"]), float(row["flight_time_s"]), float(row["energy_MJ"]),
                        float(value.loc[i]), objective, curve)


def best_altitude_table(altitudes: pd.DataFrame) -> pd.DataFrame:
    """Per origin and wind (:func:`uamlit.studies.beyond.altitude_table`): the verified altitude of least
    time and that of least energy, against the best of the paper's altitudes (by time)."""
    from uamlit.report.tables import pct_change

    rows = []
    for (origin, wind), curve in altitudes.groupby(["origin", "wind"], sort=False):
        by_time, by_energy = best_altitude(curve, "time"), best_altitude(curve, "energy")
        paper_rows = curve[curve["paper_altitude"] & (curve["status"] == "ok")]
        paper = best_altitude(paper_rows, "time") if len(paper_rows) else None
        rows.append({"origin": origin, "wind": wind, "grid": ", ".join(f"{h:g}" for h in curve["altitude_m"]),
                     "verified": f"{int((curve['status'] == 'ok').sum())}/{len(curve)}",
                     "best for time, m": by_time.altitude_m, "its time s": by_time.flight_time_s,
                     "its energy MJ": by_time.energy_mj,
                     "best for energy, m": by_energy.altitude_m, "its energy, MJ": by_energy.energy_mj,
                     "its time, s": by_energy.flight_time_s,
                     "paper's best, m": paper and paper.altitude_m, "paper's time s": paper and paper.flight_time_s,
                     "paper's energy MJ": paper and paper.energy_mj,
                     "time vs paper's best %": paper and pct_change(by_time.flight_time_s, paper.flight_time_s, 2)})
    return pd.DataFrame(rows)


def altitude_slopes(altitudes: pd.DataFrame) -> pd.DataFrame:
    """Per origin and wind, the least-squares slope of the verified flights' time and energy against the
    cruise altitude, per 100 m."""
    rows = []
    for (origin, wind), curve in altitudes[altitudes["status"] == "ok"].groupby(["origin", "wind"], sort=False):
        h = curve["altitude_m"].to_numpy(float) / 100.0
        rows.append({"origin": origin, "wind": wind,
                     "s per 100 m": float(np.polyfit(h, curve["flight_time_s"].to_numpy(float), 1)[0]),
                     "MJ per 100 m": float(np.polyfit(h, curve["energy_MJ"].to_numpy(float), 1)[0])})
    return pd.DataFrame(rows)


def flights_of(scenarios: Sequence) -> list:
    """One scenario per distinct flight (origin, destination and elevations), in first-seen order."""
    seen: dict[tuple, object] = {}
    for s in scenarios:
        seen.setdefault((s.origin_lat, s.origin_lon, s.origin_elev_m, s.dest_lat, s.dest_lon, s.dest_elev_m), s)
    return list(seen.values())


def best_altitudes(scenarios: Sequence, buildings_path: str | Path, buildings, altitudes_m: Sequence[float] | None = None,
                   config=None, options=None, progress: Callable[[str], None] | None = None
                   ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The batch form: for every distinct flight of ``scenarios``, GCS-OCP over ``altitudes_m`` (default
    each flight's :func:`altitude_grid`), all in one Dask batch; returns the curves (one row per flight
    and altitude, column ``flight`` numbering the flights) and the best altitude per flight (column
    ``best_altitude_m``, or the reason in ``error`` when no altitude verified)."""
    from uamlit.batch import BatchOptions, run_batch
    from uamlit.pipeline import PlanConfig

    config = config or PlanConfig()
    flights = flights_of(scenarios)
    grid = [tuple(altitudes_m) if altitudes_m else altitude_grid(f, buildings, config.params) for f in flights]
    tasks = [(i, replace(f, altitude_m=float(h))) for i, f in enumerate(flights) for h in grid[i]]
    df = run_batch([t[1] for t in tasks], buildings_path, replace(options or BatchOptions(), methods=("gcs-ocp",)),
                   config, progress)
    df.insert(0, "flight", [t[0] for t in tasks])
    rows = []
    for i, f in enumerate(flights):
        base = {"flight": i, "origin": f.origin_id, "name": f.name, "origin_lat": f.origin_lat,
                "origin_lon": f.origin_lon, "dest_lat": f.dest_lat, "dest_lon": f.dest_lon}
        try:
            b = best_altitude(df[df["flight"] == i], config.objective, config.cost_index_s_per_mj)
            rows.append({**base, "best_altitude_m": b.altitude_m, "flight_time_s": b.flight_time_s,
                         "energy_MJ": b.energy_mj, "objective_value": b.objective_value})
        except ValueError as exc:
            rows.append({**base, "error": str(exc)})
    return df, pd.DataFrame(rows)


def wind_sweep(scenarios: Sequence, buildings_path: str | Path, profiles: dict, config=None, options=None,
               progress: Callable[[str], None] | None = None) -> pd.DataFrame:
    """GCS-OCP on every scenario under every named wind profile (None: the paper's constant wind), one
    row per (scenario, profile) with the profile's name in column ``wind``."""
    from uamlit.batch import BatchOptions, run_batch
    from uamlit.pipeline import PlanConfig

    config = config or PlanConfig()
    options = replace(options or BatchOptions(), methods=("gcs-ocp",))
    frames = []
    for name, profile in profiles.items():
        df = run_batch(list(scenarios), buildings_path, options, replace(config, wind_profile=profile), progress)
        frames.append(df.assign(wind=name))
    return pd.concat(frames, ignore_index=True)
