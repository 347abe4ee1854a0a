"""The studies of uamlit.studies.stages: the pipeline's first stages on every row (chapters 1-3) and the
GCS planner under other settings, on synthetic corridors."""

from __future__ import annotations

from dataclasses import replace

import geopandas as gpd
import numpy as np
import pandas as pd
import pytest
import shapely

from uamlit.data.geo import to_planar
from uamlit.data.scenarios import Scenario
from uamlit.params import Limits, Params, Wind
from uamlit.pipeline import PlanConfig
from uamlit.planning.gcs import GcsOptions, find_candidates
from uamlit.studies import stages

from test_tables import _two_routes

FAST = GcsOptions(n_random_walks=20)


def _scenarios_and_buildings() -> tuple[list[Scenario], gpd.GeoDataFrame]:
    """A 2 km flight at 136 m (two obstacles, tops 150 and 200 m) and at 210 m (with the 50 m vertical
    buffer, only the 200 m one) over synthetic buildings; two low ones make the data cover both ends."""
    lat0, lon0, lat1, lon1 = 40.75, -73.99, 40.735, -73.97
    (x, y), (gx, gy) = ((float(v) for v in to_planar(la, lo)) for la, lo in ((lat0, lon0), (lat1, lon1)))
    tall = [shapely.box(px - 40, py - 40, px + 40, py + 40)
            for px, py in ((x + (gx - x) / 3, y + (gy - y) / 3 + 150), (x + 2 * (gx - x) / 3, y + 2 * (gy - y) / 3))]
    low = [shapely.box(px - 10, py - 10, px + 10, py + 10) for px, py in ((x - 500, y + 500), (gx + 500, gy - 500))]
    gdf = gpd.GeoDataFrame({"id": ["t150", "t200", "low0", "low1"], "top_amsl_m": [150.0, 200.0, 10.0, 10.0],
                            "source": "test"}, geometry=[*tall, *low], crs="EPSG:32118").to_crs("EPSG:4326")
    return [Scenario(lat0, lon0, alt, 10.0, lat1, lon1, origin_id="7") for alt in (136.0, 210.0)], gdf


def test_stages_table_per_scenario() -> None:
    scenarios, gdf = _scenarios_and_buildings()
    t = stages.stages_table(scenarios, gdf, replace(PlanConfig(), n_candidates=3))
    assert list(t.columns) == ["origin", "altitude_m", "obstacles", "convex pieces", "regions", "coverage_pct",
                               "iris_s", "median_ms_per_region", "edges", "relaxation_s", "best_s", "tightness",
                               "candidates", "gcs_s"]
    assert t["altitude_m"].tolist() == [136.0, 210.0] and (t["origin"] == "7").all()
    assert t["obstacles"].tolist() == [2, 1]
    assert (t["convex pieces"] >= t["obstacles"]).all() and (t["regions"] > 0).all()
    assert t["coverage_pct"].between(90.0, 100.0 + 1e-9).all()
    assert (t["iris_s"] > 0).all() and (t["median_ms_per_region"] > 0).all() and (t["gcs_s"] > 0).all()
    assert (t["relaxation_s"] <= t["best_s"] * (1 + 1e-6)).all()  # the relaxation is a lower bound
    np.testing.assert_allclose(t["tightness"], t["relaxation_s"] / t["best_s"])
    # no flight beats the straight line at the maximum airspeed with the whole wind behind it
    p = Params()
    fastest = p.limits.max_horizontal_speed_ms + float(np.hypot(p.wind.east_ms, p.wind.north_ms))
    assert (t["relaxation_s"] > 0.999 * scenarios[0].distance_m / fastest).all()
    assert t["candidates"].between(1, 3).all() and (t["edges"] > 0).all()


def test_data_table_against_the_paper() -> None:
    scenarios, gdf = _scenarios_and_buildings()
    paper = pd.DataFrame({"dist_to_jfk_km": [2.2, 2.2], "n_obstacles": [2, 1],
                                            "bl1_flight_s": [200.0, 300.0]})
    t = stages.data_table(scenarios, gdf, paper=paper)
    assert t["n_obstacles"].tolist() == [2, 1] and t["paper_n_obstacles"].tolist() == [2, 1]
    np.testing.assert_allclose(t["bl1_diff_pct"], [100 * (b - p) / p for b, p in zip(t["bl1_s"], [200.0, 300.0])],
                               atol=0.05)   # BL1 s shown to 0.1 s
    with pytest.raises(ValueError):   # one paper row per scenario
        stages.data_table(scenarios, gdf, paper=paper.iloc[:1])


def test_gcs_variants() -> None:
    regions, start, goal = _two_routes(), (100.0, 100.0), (1900.0, 900.0)
    wind, limits = Wind(0.0, 0.0), Limits()
    result = find_candidates(regions, start, goal, wind, limits, FAST)
    variants = {"default": FAST, "constant": replace(FAST, cost_model="constant")}
    vt = stages.gcs_variants(regions, start, goal, wind, limits, variants)
    assert vt["variant"].tolist() == ["default", "constant"]
    assert vt.loc[0, "best_s"] == pytest.approx(result.best_time_s)
    assert vt.loc[0, "relaxation_s"] == pytest.approx(result.relaxation_value_s)
    assert (vt["relaxation / best"] <= 1 + 1e-6).all() and (vt["min flow on best"] > 0).all()
    # both edge costs find the south-east route, whose exact time does not depend on the edge cost
    assert vt.loc[1, "best_s"] == pytest.approx(vt.loc[0, "best_s"], rel=1e-6)
