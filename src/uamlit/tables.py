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


def _pct(a, b):
    if a is None or b is None or pd.isna(a) or pd.isna(b):
        return None
    return round(100.0 * (float(a) - float(b)) / float(b), 1)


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
