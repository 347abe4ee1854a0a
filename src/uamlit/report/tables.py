"""Tables that put uamlit's numbers next to the paper's (Table III), and the tables of the chapters built
from stage results: IRIS growth (chapter 2), GCS candidates (chapter 3), the wind and hover-power tables
beyond the paper (chapter 7). Nothing here runs a pipeline stage or chooses among results: the studies
that do are :mod:`uamlit.studies`, with their own tables (the best altitudes,
:func:`uamlit.studies.altitude.best_altitude_table`)."""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from uamlit.decomposition.regions import Region
from uamlit.params import Vehicle, Wind
from uamlit.planning.gcs import GcsResult
from uamlit.data.scenarios import load_paper_table3
from uamlit.trajectory.algorithm1 import certified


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
            "GCS-OCP vs paper %": pct_change(ours_gcs, p["gcsocp_flight_s"]) if st("gcs-ocp") == "ok" else None,
            "BL1 vs GCS-OCP %": pct_change(g("flight_time_s", "bl1"), ours_gcs) if st("gcs-ocp") == "ok" else None,
            "paper BL1 vs GCS-OCP %": p["diff_bl1_pct"],
            "D-OCP vs GCS-OCP %": (pct_change(ours_d, ours_gcs) if st("d-ocp") == "ok" and st("gcs-ocp") == "ok" else None),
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


def pct_change(a, b, nd: int = 1):
    """``100 (a - b) / b`` rounded to ``nd`` decimals; None if either is missing (the "vs ... %" columns
    of every table, also the studies' own: :func:`uamlit.studies.altitude.best_altitude_table`)."""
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
        "BL1 vs GCS-OCP %": pct_change(ft("bl1"), ours_gcs) if gcs_ok else None,
        "paper BL1 vs GCS-OCP %": None,
        "D-OCP vs GCS-OCP %": pct_change(ours_d, ours_gcs) if d_ok and gcs_ok else None,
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
    # decided on the times, by Algorithm 1's own rule (the gap column is rounded for display)
    r["gap <= tol"] = [None if pd.isna(t) or pd.isna(lb) else certified(float(t), float(lb), tolerance_pct / 100)
                       for t, lb in zip(r["flight_time_s"], r["lower_bound_s"])]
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
            "bound-driven vs exhaustive %": pct_change(ft(b), ft(e), 3),
            "D-OCP (first verified)": ft(dd) if ok(dd) else (None if dd is None else dd["status_reason"]),
            "D-OCP solves": None if dd is None else dd["n_solves"],
            "D-OCP vs GCS-OCP, first verified %": pct_change(ft(dd), ft(b)) if ok(dd) and ok(b) else None,
            "D-OCP vs GCS-OCP exhaustive %": pct_change(ft(dd), ft(e)) if ok(dd) and ok(e) else None,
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
            "paper's transcription vs ours %": pct_change(t_a, t_o),
            "the paper vs ours %": pct_change(float(p["gcsocp_flight_s"]), t_o),
            "the paper vs paper's transcription %": pct_change(float(p["gcsocp_flight_s"]), t_a),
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


def growth_table(steps: Sequence[Region]) -> pd.DataFrame:
    """Per step of :func:`uamlit.decomposition.growth.growth_steps`: its iteration, the polygon's sides, the inscribed ellipse's
    area and the polygon's area (m²)."""
    return pd.DataFrame({"iteration": [r.iterations for r in steps],
                         "polygon sides": [len(r.b) for r in steps],
                         "ellipse area, m²": [np.pi * abs(np.linalg.det(r.C)) for r in steps],
                         "polygon area, m²": [r.area_m2 for r in steps]})


def candidates_table(result: GcsResult) -> pd.DataFrame:
    """Per candidate sequence of ``result``: its rank, regions, exact minimum time (s), path length (m),
    the sum of the paper's edge weights (s) and the smallest relaxed flow along it."""
    return pd.DataFrame([{"rank": c.rank, "regions": len(c.region_ids), "time_s": c.time_s,
                          "length_m": c.length_m, "sum of edge weights_s": c.weight_sum_s,
                          "min flow": c.min_flow} for c in result.candidates])


def few_obstacles_table(side: pd.DataFrame, results: pd.DataFrame, max_paper_obstacles: int = 1,
                        method: str = "gcs-ocp") -> pd.DataFrame:
    """The rows of :func:`table3_side_by_side` with at most ``max_paper_obstacles`` obstacles in the
    paper's data, with ``method``'s gap to the lower bound (``ours vs lower bound %``) from ``results``."""
    few = side[side["paper obs"] <= max_paper_obstacles].copy()
    gap = _method_rows(results, method)["gap_pct"]
    few["ours vs lower bound %"] = [float(gap.loc[(o, a)]) for o, a in zip(few["origin"], few["altitude_m"])]
    return few


# --------------------------------------------------------------------------------------------------
# Chapter 7: beyond the paper
# --------------------------------------------------------------------------------------------------
def wind_effect_table(wind: pd.DataFrame) -> pd.DataFrame:
    """Per origin and wind (:func:`uamlit.studies.beyond.wind_table`): status, flight time and energy, and
    their change from the paper's wind, %."""
    df = wind[["origin", "name", "wind", "status", "flight_time_s", "energy_MJ"]].copy()
    ref = df[df["wind"] == "paper"].set_index("origin")
    df["time vs paper's wind %"] = [pct_change(t, ref.loc[o, "flight_time_s"], 2)
                                    for o, t in zip(df["origin"], df["flight_time_s"])]
    df["energy vs paper's wind %"] = [pct_change(e, ref.loc[o, "energy_MJ"], 2)
                                      for o, e in zip(df["origin"], df["energy_MJ"])]
    order = {w: i for i, w in enumerate(dict.fromkeys(wind["wind"]))}
    df["_o"], df["_w"] = df["origin"].astype(int), df["wind"].map(order)
    return df.sort_values(["_o", "_w"]).drop(columns=["_o", "_w"]).reset_index(drop=True)


def hover_power_table(profiles: dict, altitudes_m: Sequence[float], vehicle: Vehicle | None = None) -> pd.DataFrame:
    """The battery power of a steady hover (Eq. 1, hovering in the wind: ``V_l = |W(h)|``) at the given
    altitudes, per named profile (None: the paper's constant wind), kW."""
    from uamlit.data.wind_profile import TabulatedWind
    from uamlit.trajectory import dynamics as dyn

    veh = vehicle or Vehicle()
    rows = []
    for name, prof in profiles.items():
        prof = prof or TabulatedWind.constant(Wind(), "paper")
        for h in altitudes_m:
            w = prof.at(float(h))
            thrust, theta = dyn.hover_thrust_n(veh, w)
            vl = dyn.hover_airspeed(w)
            vi = dyn.induced_velocity(thrust, theta, vl, 0.0, veh)
            rows.append({"wind": name, "altitude_m": float(h), "wind_ms": w.speed_ms,
                         "hover power kW": float(dyn.power_w(thrust, vi, theta, vl, 0.0, veh)) / 1e3})
    return pd.DataFrame(rows)
