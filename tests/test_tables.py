"""The tables of uamlit.report.tables: chapter 6's on a small synthetic results table (verdicts that can
fail) and on the committed Table III; chapters 2 and 3's tables of stage results on synthetic corridors
(the studies that run the stages are tested in test_stages.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import shapely

from uamlit.data.geo import CorridorGeometry
from uamlit.data.scenarios import load_paper_table3
from uamlit.decomposition.growth import grow_region, growth_steps
from uamlit.decomposition.pieces import ConvexPieces
from uamlit.decomposition.regions import Region
from uamlit.margins import TIME_TIE_S
from uamlit.params import CorridorOptions, Limits, Wind
from uamlit.planning.gcs import GcsOptions, find_candidates
from uamlit.report import tables

REPO = Path(__file__).resolve().parents[1]
FAST = GcsOptions(n_random_walks=20)


def _results(docp_5_ok: bool = True, decreasing: bool = False) -> pd.DataFrame:
    rows = []
    for origin in ("1", "2"):
        for k, alt in enumerate((136.0, 150.0)):
            t = 600.0 + (-10 if decreasing and origin == "2" else 10) * k
            base = dict(origin=origin, altitude_m=alt, n_obstacles=3, runtime_s=1.0, ipopt_time_s=0.5,
                        lower_bound_s=t / 1.004, integration_drift_m=1.0)
            rows.append({**base, "method": "bl1", "status": "ok", "flight_time_s": t - 50})
            rows.append({**base, "method": "gcs-ocp", "status": "ok", "status_reason": "converged",
                         "stop_reason": "certified", "n_solves": 1, "flight_time_s": t, "gap_pct": 0.4})
            rows.append({**base, "method": "gcs-ocp-exhaustive", "status": "ok", "status_reason": "converged",
                         "stop_reason": "all", "n_solves": 25, "flight_time_s": t - 0.1, "gap_pct": 0.38})
            bad = origin == "2" and k == 1 and not docp_5_ok
            rows.append({**base, "method": "d-ocp", "status": "timeout" if bad else "ok",
                         "status_reason": "timeout" if bad else "converged", "n_solves": 2,
                         "flight_time_s": None if bad else t + 3, "gap_pct": None if bad else 0.9})
            rows.append({**base, "method": "gcs-ocp-paper", "status": "failed_verification",
                         "flight_time_s": t * 1.05, "integration_drift_m": 6500.0})
    return pd.DataFrame(rows)


def test_findings_are_decided_per_origin() -> None:
    v = tables.findings_table(_results(docp_5_ok=False, decreasing=True)).set_index("origin")
    assert v.loc["1", "(1) BL1 < GCS-OCP"] and v.loc["2", "(1) BL1 < GCS-OCP"]
    assert v.loc["1", "(2) GCS-OCP <= D-OCP"]
    # D-OCP fails only at origin 2: finding 3 holds there, not at origin 1
    assert not v.loc["1", "(3) GCS-OCP ok, D-OCP not"] and v.loc["2", "(3) GCS-OCP ok, D-OCP not"]
    # origin 2's times decrease with altitude: finding 4 fails there
    assert v.loc["1", "(4) time non-decreasing in altitude"] and not v.loc["2", "(4) time non-decreasing in altitude"]


def test_protocol_certificate_and_ablation_tables() -> None:
    r = _results(docp_5_ok=False)
    proto = tables.protocol_table(r)
    assert len(proto) == 4
    assert proto["bound-driven vs exhaustive %"].max() > 0
    assert proto.loc[3, "D-OCP (first verified)"] == "timeout"
    assert proto["D-OCP vs GCS-OCP, first verified %"].notna().sum() == 3
    cert = tables.certificate_table(r)
    assert set(cert["method"]) == {"gcs-ocp", "d-ocp"}
    assert cert[cert["method"] == "gcs-ocp"]["gap <= tol"].all()
    assert cert[cert["method"] == "d-ocp"]["gap <= tol"].isna().sum() == 1
    paper = pd.DataFrame({"origin": [1, 1, 2, 2], "altitude_m": [136.0, 150.0, 136.0, 150.0],
                          "gcsocp_flight_s": [650.0, 660.0, 640.0, 700.0]})
    abl = tables.ablation_table(r, paper)
    assert (abl["miss km"] == 6.5).all()
    assert abl["paper's transcription vs ours %"].round(1).eq(5.0).all()


# ----------------------------------------------------------------------------------------------------
# the tables of chapters 2, 3 and 6
# ----------------------------------------------------------------------------------------------------

def test_growth_steps_and_table() -> None:
    corridor = CorridorGeometry.from_points((300_000.0, 60_000.0), (301_500.0, 61_000.0),
                                            CorridorOptions(half_width_m=300.0, end_margin_m=50.0))
    A, b = corridor.halfspaces
    c = corridor.from_local([900.0, 0.0])
    pieces = ConvexPieces.from_polygons([shapely.box(c[0] - 40, c[1] - 40, c[0] + 40, c[1] + 40),
                                         shapely.box(c[0] - 40, c[1] + 90, c[0] + 40, c[1] + 170)])
    seed = corridor.from_local([900.0, 60.0])
    steps = growth_steps(seed, pieces, A, b)
    final = grow_region(seed, pieces, A, b)
    assert len(steps) == final.iterations >= 2
    assert [r.iterations for r in steps] == list(range(1, final.iterations + 1))
    np.testing.assert_allclose(steps[-1].vertices, final.vertices, atol=1e-9)
    t = tables.growth_table(steps)
    assert list(t.columns) == ["iteration", "polygon sides", "ellipse area, m²", "polygon area, m²"]
    assert t["iteration"].tolist() == list(range(1, len(steps) + 1))
    assert t["polygon sides"].tolist() == [len(r.vertices) for r in steps]
    ellipse = t["ellipse area, m²"].to_numpy()
    assert (np.diff(ellipse) >= -1e-4 * ellipse[1:]).all()  # the ellipse grows
    assert (ellipse < t["polygon area, m²"].to_numpy()).all() and (ellipse > 0).all()


def _two_routes() -> list[Region]:
    """Five boxes: two routes around a block from (100, 100) to (1900, 900), the south-east one (regions
    10, 11, 12: about 2245 m) shorter than the north-west one (13, 14, 12: about 2331 m)."""
    return [Region.box(10, 0, 1000, 0, 200), Region.box(11, 800, 1000, 0, 1000), Region.box(12, 800, 2000, 800, 1000),
            Region.box(13, 0, 300, 0, 1000), Region.box(14, 0, 1000, 800, 1000)]


def test_candidates_table() -> None:
    regions, start, goal = _two_routes(), (100.0, 100.0), (1900.0, 900.0)
    wind, limits = Wind(0.0, 0.0), Limits()
    result = find_candidates(regions, start, goal, wind, limits, FAST)
    ct = tables.candidates_table(result)
    assert list(ct.columns) == ["rank", "regions", "time_s", "length_m", "sum of edge weights_s", "min flow"]
    assert ct["rank"].tolist() == list(range(len(result.candidates))) and len(ct) >= 2
    assert ct["regions"].tolist() == [len(c.region_ids) for c in result.candidates]
    assert result.candidates[0].region_ids == (10, 11, 12)
    assert (np.diff(ct["time_s"]) >= -TIME_TIE_S).all()   # increasing, times within a millisecond tied
    assert (ct["length_m"] >= np.hypot(1800.0, 800.0) - 1e-6).all()


def test_few_obstacles_table() -> None:
    r = _results()
    r.loc[r["method"] == "gcs-ocp", "gap_pct"] = [0.1, 0.2, 0.3, 0.4]
    side = pd.DataFrame({"origin": ["1", "1", "2", "2"], "altitude_m": [136.0, 150.0, 136.0, 150.0],
                         "paper obs": [0, 3, 1, 2]})
    few = tables.few_obstacles_table(side, r)
    assert few[["origin", "altitude_m"]].values.tolist() == [["1", 136.0], ["2", 136.0]]
    assert few["ours vs lower bound %"].tolist() == [0.1, 0.3]
    assert tables.few_obstacles_table(side, r, max_paper_obstacles=2)["ours vs lower bound %"].tolist() == [0.1, 0.3, 0.4]
    assert "ours vs lower bound %" not in side.columns  # a copy


def test_few_obstacles_table_on_the_committed_results() -> None:
    results = pd.read_csv(REPO / "data" / "results" / "table3.csv", dtype={"origin": str})
    paper = load_paper_table3()
    few = tables.few_obstacles_table(tables.table3_side_by_side(results, paper), results)
    assert len(few) == int((paper["n_obstacles"] <= 1).sum()) > 0
    g = results[results["method"] == "gcs-ocp"]
    for o, a, gap in zip(few["origin"], few["altitude_m"], few["ours vs lower bound %"]):
        assert gap == g[(g["origin"] == o) & (g["altitude_m"] == a)]["gap_pct"].item()
