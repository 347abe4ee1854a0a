"""Benchmark: the whole Table III on a local Dask cluster from an empty cache, against the targets and
the paper's anchors.

Targets (issue 12, 2 cores): GCS-OCP median row <= 5 s, worst row <= 15 s, every row verified; the whole
Table III (BL1, D-OCP, GCS-OCP) <= 3 minutes. The paper's run times (its Table III) are the anchors: the
ratios are per row, ours against the paper's on the same row. The profile splits each method's run time
into its stages (obstacles, IRIS, GCS, OCP) and the OCP's into building the NLP, CasADi's evaluations
and IPOPT's own work (mostly the KKT factorisation).

Run: ``python benchmarks/bench_table3.py [--workers 2] [--methods bl1,d-ocp,gcs-ocp]``.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import pandas as pd

from uamlit.batch import BatchOptions, run_batch
from uamlit.data.buildings import resolve_buildings_path
from uamlit.data.scenarios import load_paper_table3, table3_scenarios

TARGETS = {"gcs-ocp median row s": 5.0, "gcs-ocp worst row s": 15.0, "table3 wall s": 180.0}


def profile(df: pd.DataFrame) -> pd.DataFrame:
    """Per method: median row time and the share of each stage (sums over the rows)."""
    rows = []
    for m, r in df.groupby("method"):
        tot = r["runtime_s"].sum()
        row = {"method": m, "rows": len(r), "median row s": r["runtime_s"].median(), "total s": tot}
        for c in ("obstacles_s", "iris_s", "gcs_s", "ocp_s"):
            if c in r:
                row[c.replace("_s", " %")] = 100 * r[c].fillna(0).sum() / tot
        if "ipopt_time_s" in r and r["ipopt_time_s"].notna().any():
            ocp = r["ocp_s"].fillna(0).sum() if "ocp_s" in r else tot
            row["  build %"] = 100 * r["build_time_s"].fillna(0).sum() / ocp
            row["  evaluations %"] = 100 * r["eval_time_s"].fillna(0).sum() / ocp
            row["  IPOPT own %"] = 100 * (r["ipopt_time_s"].fillna(0).sum() - r["eval_time_s"].fillna(0).sum()) / ocp
            row["solves"] = int(r["n_solves"].fillna(0).sum())
        rows.append(row)
    return pd.DataFrame(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--buildings", default=None)
    ap.add_argument("--methods", default="bl1,d-ocp,gcs-ocp")
    args = ap.parse_args()
    methods = tuple(m for m in args.methods.split(",") if m)
    with tempfile.TemporaryDirectory() as cache:
        t0 = time.perf_counter()
        df = run_batch(table3_scenarios(), resolve_buildings_path(args.buildings),
                       BatchOptions(methods=methods, workers=args.workers, cache_dir=cache, force=True))
        wall = time.perf_counter() - t0
    cols = ["origin", "altitude_m", "method", "status", "stop_reason", "n_obstacles", "flight_time_s",
            "runtime_s", "ipopt_time_s", "n_solves", "gap_pct"]
    print(df[[c for c in cols if c in df]].to_string(index=False))
    print("\nprofile (shares of the run time; the OCP's split in build, evaluations and IPOPT's own work):")
    print(profile(df).round(1).to_string(index=False))
    paper = load_paper_table3()
    g = df[df["method"] == "gcs-ocp"].copy()
    g["key"] = list(zip(g["origin"].astype(str), g["altitude_m"].astype(float)))
    anchor = {(str(int(o)), float(a)): t for o, a, t in zip(paper["origin"], paper["altitude_m"],
                                                             paper["gcsocp_runtime_s"])}
    g["paper s"] = g["key"].map(anchor)
    g["paper / ours"] = g["paper s"] / g["runtime_s"]
    print("\nGCS-OCP against the paper's run times (same rows):")
    print(g[["origin", "altitude_m", "runtime_s", "paper s", "paper / ours"]].round(1).to_string(index=False))
    figures = {"gcs-ocp median row s": g["runtime_s"].median(), "gcs-ocp worst row s": g["runtime_s"].max(),
               "table3 wall s": wall}
    print(f"\nwhole table ({', '.join(methods)}): {wall:.1f} s wall time on {args.workers} workers")
    for k, v in figures.items():
        print(f"  {k}: {v:.1f} (target {TARGETS[k]:g}) {'met' if v <= TARGETS[k] else 'MISSED'}")
    print(f"  GCS-OCP rows verified: {int((g['status'] == 'ok').sum())} of {len(g)}; "
          f"median speed-up over the paper: {g['paper / ours'].median():.0f}x")
    print("status counts:", df.groupby("method")["status"].value_counts().to_dict())


if __name__ == "__main__":
    main()
