"""Chapter 6's tables (uamlit.report.tables) on a small synthetic results table: verdicts that can fail."""

from __future__ import annotations

import pandas as pd

from uamlit.report import tables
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
