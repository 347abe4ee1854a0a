"""Tables that put uamlit's numbers next to the paper's (Table III)."""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from uamlit.data.buildings import BuildingData
from uamlit.params import Params
from uamlit.pipeline import prepare, run_bl1
from uamlit.data.scenarios import Scenario, load_paper_table3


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


def table3_side_by_side(results: pd.DataFrame, paper: pd.DataFrame | None = None) -> pd.DataFrame:
    """Our Table III next to the paper's: one row per (origin, altitude), the paper's columns with ours
    beside them and the differences. ``results`` is the tidy table of :func:`uamlit.batch.run_batch`."""
    paper = load_paper_table3() if paper is None else paper
    wide = results.pivot_table(index=["origin", "altitude_m"], columns="method",
                               values=["flight_time_s", "runtime_s", "ipopt_time_s", "n_obstacles"],
                               aggfunc="first")
    status = results.pivot_table(index=["origin", "altitude_m"], columns="method", values="status", aggfunc="first")
    rows = []
    for _, p in paper.iterrows():
        key = (str(int(p["origin"])), float(p["altitude_m"]))
        g = lambda col, m: _get(wide, key, col, m)  # noqa: E731
        st = lambda m: _get(status, key, None, m)  # noqa: E731
        ours_gcs, ours_d = g("flight_time_s", "gcs-ocp"), g("flight_time_s", "d-ocp")
        rows.append({
            "origin": key[0], "altitude_m": key[1],
            "obs": g("n_obstacles", "gcs-ocp"), "paper obs": int(p["n_obstacles"]),
            "BL1": g("flight_time_s", "bl1"), "paper BL1": p["bl1_flight_s"],
            "D-OCP": ours_d if st("d-ocp") == "ok" else st("d-ocp"),
            "paper D-OCP": "DNC" if p["docp_dnc"] else p["docp_flight_s"],
            "GCS-OCP": ours_gcs if st("gcs-ocp") == "ok" else st("gcs-ocp"),
            "paper GCS-OCP": p["gcsocp_flight_s"],
            "GCS-OCP vs paper %": _pct(ours_gcs, p["gcsocp_flight_s"]) if st("gcs-ocp") == "ok" else None,
            "BL1 vs GCS-OCP %": _pct(g("flight_time_s", "bl1"), ours_gcs) if st("gcs-ocp") == "ok" else None,
            "paper BL1 vs GCS-OCP %": p["diff_bl1_pct"],
            "D-OCP vs GCS-OCP %": (_pct(ours_d, ours_gcs) if st("d-ocp") == "ok" and st("gcs-ocp") == "ok" else None),
            "paper D-OCP vs GCS-OCP %": None if p["docp_dnc"] else p["diff_docp_pct"],
            "GCS-OCP run s": g("runtime_s", "gcs-ocp"), "paper GCS-OCP run s": p["gcsocp_runtime_s"],
            "GCS-OCP IPOPT s": g("ipopt_time_s", "gcs-ocp"), "paper GCS-OCP IPOPT s": p["gcsocp_ipopt_s"],
            "D-OCP run s": g("runtime_s", "d-ocp"),
            "paper D-OCP run s": None if p["docp_dnc"] else p["docp_runtime_s"],
        })
    return pd.DataFrame(rows)


def _get(df: pd.DataFrame, key, col, method):
    try:
        return df.loc[key, (col, method)] if col is not None else df.loc[key, method]
    except KeyError:
        return None


def _pct(a, b, nd: int = 1):
    """``100 (a - b) / b`` rounded to ``nd`` decimals; None if either is missing."""
    if a is None or b is None or pd.isna(a) or pd.isna(b):
        return None
    return round(100.0 * (float(a) - float(b)) / float(b), nd)


def flight_side_by_side(summaries: dict[str, dict], label: str = "your flight") -> pd.DataFrame:
    """One flight's ``summary.json`` of each method (``bl1``, ``d-ocp``, ``gcs-ocp``; any may be
    missing) as one row with the columns of :func:`table3_side_by_side` (the paper's left empty)."""
    def ft(m):
        return summaries.get(m, {}).get("flight_time_s")

    def st(m):
        return summaries.get(m, {}).get("status")

    any_summary = next(iter(summaries.values()), {})
    ours_gcs, ours_d = ft("gcs-ocp"), ft("d-ocp")
    gcs_ok, d_ok = st("gcs-ocp") == "ok", st("d-ocp") == "ok"
    n_obs = next((s.get("n_obstacles") for s in summaries.values() if "n_obstacles" in s), None)
    row = {
        "origin": label, "altitude_m": any_summary.get("altitude_m"),
        "obs": n_obs, "paper obs": None,
        "BL1": ft("bl1"), "paper BL1": None,
        "D-OCP": ours_d if d_ok else st("d-ocp"), "paper D-OCP": None,
        "GCS-OCP": ours_gcs if gcs_ok else st("gcs-ocp"), "paper GCS-OCP": None,
        "GCS-OCP vs paper %": None,
        "BL1 vs GCS-OCP %": _pct(ft("bl1"), ours_gcs) if gcs_ok else None,
        "paper BL1 vs GCS-OCP %": None,
        "D-OCP vs GCS-OCP %": _pct(ours_d, ours_gcs) if d_ok and gcs_ok else None,
        "paper D-OCP vs GCS-OCP %": None,
        "GCS-OCP run s": summaries.get("gcs-ocp", {}).get("runtime_s"),
        "GCS-OCP IPOPT s": summaries.get("gcs-ocp", {}).get("ipopt_time_s"),
        "D-OCP run s": summaries.get("d-ocp", {}).get("runtime_s"),
    }
    return pd.DataFrame([row])


def _method_rows(results: pd.DataFrame, method: str) -> pd.DataFrame:
    r = results[results["method"] == method].copy()
    r["origin"] = r["origin"].astype(str)
    return r.set_index(["origin", "altitude_m"])


def certificate_table(results: pd.DataFrame, methods: Sequence[str] = ("gcs-ocp", "d-ocp"),
                      tolerance_pct: float = 1.0) -> pd.DataFrame:
    """Per row and method: the status with its reason, the solves, why the search stopped, the flight
    time against the lower bound and the gap, and whether the gap meets ``tolerance_pct``."""
    cols = ["origin", "altitude_m", "method", "status_reason", "n_solves", "stop_reason", "flight_time_s",
            "lower_bound_s", "gap_pct"]
    r = results[results["method"].isin(methods)].copy()
    for c in cols:
        if c not in r.columns:
            r[c] = None
    r = r[cols].sort_values(["origin", "altitude_m", "method"]).reset_index(drop=True)
    r["gap <= tol"] = [None if pd.isna(g) else bool(g <= tolerance_pct) for g in r["gap_pct"]]
    return r


def protocol_table(results: pd.DataFrame) -> pd.DataFrame:
    """Like-for-like: per row, GCS-OCP bound-driven (each candidate from the smallest N_cr of the search
    up to its first verified solve, stopped by the certificate) and D-OCP (its first verified N_cr), both
    "first verified"; and GCS-OCP exhaustive (the fastest verified of every candidate x N_cr)."""
    bd, ex, d = (_method_rows(results, m) for m in ("gcs-ocp", "gcs-ocp-exhaustive", "d-ocp"))
    rows = []
    for key in bd.index:
        b = bd.loc[key]
        e = ex.loc[key] if key in ex.index else None
        dd = d.loc[key] if key in d.index else None
        ok = lambda x: x is not None and x["status"] == "ok"  # noqa: E731
        ft = lambda x: float(x["flight_time_s"]) if ok(x) else None  # noqa: E731
        rows.append({
            "origin": key[0], "altitude_m": key[1], "obs": b["n_obstacles"],
            "GCS-OCP (bound-driven)": ft(b), "solves": b["n_solves"], "run s": b["runtime_s"],
            "GCS-OCP (exhaustive)": ft(e), "exhaustive solves": None if e is None else e["n_solves"],
            "exhaustive run s": None if e is None else e["runtime_s"],
            "bound-driven vs exhaustive %": _pct(ft(b), ft(e), 3),
            "D-OCP (first verified)": ft(dd) if ok(dd) else (None if dd is None else dd["status_reason"]),
            "D-OCP solves": None if dd is None else dd["n_solves"],
            "D-OCP vs GCS-OCP, first verified %": _pct(ft(dd), ft(b)) if ok(dd) and ok(b) else None,
            "D-OCP vs GCS-OCP exhaustive %": _pct(ft(dd), ft(e)) if ok(dd) and ok(e) else None,
        })
    return pd.DataFrame(rows)


def ablation_table(results: pd.DataFrame, paper: pd.DataFrame | None = None) -> pd.DataFrame:
    """The paper's transcription (forward Euler, one shared step, equal node split; the paper's
    selection, verification only reported) against ours and the paper's numbers, per row: flight times,
    the re-simulation's miss (km), IPOPT time, and how far each is from ours."""
    paper = load_paper_table3() if paper is None else paper
    ours, abl = _method_rows(results, "gcs-ocp"), _method_rows(results, "gcs-ocp-paper")
    rows = []
    for _, p in paper.iterrows():
        key = (str(int(p["origin"])), float(p["altitude_m"]))
        o = ours.loc[key] if key in ours.index else None
        a = abl.loc[key] if key in abl.index else None
        t_o = float(o["flight_time_s"]) if o is not None and o["status"] == "ok" else None
        t_a = float(a["flight_time_s"]) if a is not None and pd.notna(a["flight_time_s"]) else None
        rows.append({
            "origin": key[0], "altitude_m": key[1],
            "ours": t_o, "paper's transcription": t_a, "the paper": float(p["gcsocp_flight_s"]),
            "miss km": None if a is None or pd.isna(a.get("integration_drift_m")) else
            round(float(a["integration_drift_m"]) / 1000.0, 2),
            "paper's transcription IPOPT s": None if a is None else a["ipopt_time_s"],
            "ours IPOPT s": None if o is None else o["ipopt_time_s"],
            "paper's transcription vs ours %": _pct(t_a, t_o),
            "the paper vs ours %": _pct(float(p["gcsocp_flight_s"]), t_o),
            "the paper vs paper's transcription %": _pct(float(p["gcsocp_flight_s"]), t_a),
        })
    return pd.DataFrame(rows)


def findings_table(results: pd.DataFrame) -> pd.DataFrame:
    """The paper's four findings, each with the test that decides it, per origin, on our results:
    (1) BL1 is below GCS-OCP on every row of the origin; (2) GCS-OCP is not longer than D-OCP (by more
    than 0.1 %) on every row where both are ok; (3) GCS-OCP is ok on every row of the origin, and D-OCP
    is not ok on at least one (D-OCP fails with many obstacles while GCS-OCP does not); (4) the GCS-OCP
    flight time is non-decreasing in the cruise altitude."""
    bl1, g, d = (_method_rows(results, m) for m in ("bl1", "gcs-ocp", "d-ocp"))
    rows = []
    for origin in sorted(g.index.get_level_values(0).unique()):
        gg, bb, dd = g.loc[origin], bl1.loc[origin], d.loc[origin]
        ok_g = gg[gg["status"] == "ok"]
        both = ok_g.index.intersection(dd[dd["status"] == "ok"].index)
        times = ok_g.sort_index()["flight_time_s"].to_numpy(float)
        rows.append({
            "origin": origin, "rows": len(gg),
            "(1) BL1 < GCS-OCP": bool((bb.loc[ok_g.index, "flight_time_s"] < ok_g["flight_time_s"]).all()),
            "(2) GCS-OCP <= D-OCP": (bool((ok_g.loc[both, "flight_time_s"]
                                           <= 1.001 * dd.loc[both, "flight_time_s"]).all()) if len(both) else None),
            "(3) GCS-OCP ok, D-OCP not": bool(len(ok_g) == len(gg) and (dd["status"] != "ok").any()),
            "(4) time non-decreasing in altitude": bool(len(times) == len(gg) and (np.diff(times) >= 0).all()),
        })
    return pd.DataFrame(rows)
