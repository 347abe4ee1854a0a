"""Benchmark: GCS-OCP among the towers (issue 21), beside Table III's figures measured in the same run.

Routes: tower-side origins (free, within 60 m of a buffered footprint) in Lower Manhattan, Midtown and
Downtown Brooklyn to JFK at 136 m that the planner accepts (not enclosed, not cut off;
:func:`uamlit.studies.dense.dense_scenarios`, 4 per district by default), each planned by GCS-OCP (bound-driven Algorithm 1, verified as flown) on a local Dask cluster.
The anchors are Table III rows planned in the same run (``--anchors``; default the book's flight 5/136
and the dense Manhattan row 3/136): the ratios are the dense routes' median and worst run times
against the anchors' median.

Targets (issue 21, 2 cores): gap to the bound <= 1 % on every dense route; per flight a median <= 10 s
and a worst <= 30 s; every route ok or a clear reason. A route the planner cannot fly is a ``failed`` row
with its one-line reason (an origin within the trajectory's 2 m margin of a buffer is rejected when the
routes are drawn; a passage too narrow for the margin is named with its width and the altitude that
avoids it); the figures are over the routes that fly.

Run: ``python benchmarks/bench_dense.py [--per-district 4] [--workers 2] [--anchors 5/136,3/136]``.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import pandas as pd

from uamlit.batch import BatchOptions, run_batch
from uamlit.data.buildings import load_buildings, resolve_buildings_path
from uamlit.data.scenarios import table3_scenarios
from uamlit.studies.dense import dense_scenarios

TARGETS = {"worst gap %": 1.0, "median run s": 10.0, "worst run s": 30.0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--buildings", default=None)
    ap.add_argument("--per-district", type=int, default=4)
    ap.add_argument("--altitude", type=float, default=136.0)
    ap.add_argument("--anchors", default="5/136,3/136", help="Table III rows planned in the same run")
    args = ap.parse_args()
    path = resolve_buildings_path(args.buildings)
    routes = dense_scenarios(load_buildings(path).buildings, args.altitude, args.per_district)
    wanted = [a for a in args.anchors.split(",") if a]
    anchors = [s for s in table3_scenarios() if f"{s.origin_id}/{s.altitude_m:g}" in wanted]
    with tempfile.TemporaryDirectory() as cache:
        t0 = time.perf_counter()
        df = run_batch(anchors + routes, path, BatchOptions(methods=("gcs-ocp",), workers=args.workers,
                                                          cache_dir=cache, force=True))
        wall = time.perf_counter() - t0
    df["route"] = df["origin"].astype(str).map({s.origin_id: s.name for s in anchors + routes})
    cols = ["origin", "route", "origin_lat", "origin_lon", "n_obstacles", "status", "status_reason", "stop_reason",
            "n_solves", "flight_time_s", "lower_bound_s", "gap_pct", "runtime_s", "error"]
    dense = df[df["origin"].astype(str).str.startswith("dense-")]
    anchor = df[~df.index.isin(dense.index)]
    print("dense routes (GCS-OCP to JFK):")
    print(dense[[c for c in cols if c in dense]].round(5).to_string(index=False))
    print("\nanchors (Table III rows, same run):")
    print(anchor[[c for c in cols if c in anchor]].round(3).to_string(index=False))
    ok = dense[dense["status"] == "ok"]
    figures = {"worst gap %": ok["gap_pct"].max() if len(ok) else float("nan"),
               "median run s": ok["runtime_s"].median(), "worst run s": ok["runtime_s"].max()}
    a_med = anchor["runtime_s"].median()
    print(f"\n{len(dense)} dense routes, {len(ok)} ok; {wall:.0f} s wall on {args.workers} workers")
    for k, v in figures.items():
        print(f"  {k}: {v:.2f} (target {TARGETS[k]:g}) {'met' if v <= TARGETS[k] else 'MISSED'}")
    print(f"  dense median / anchor median run time: {dense['runtime_s'].median() / a_med:.1f}x; "
          f"worst / anchor median: {dense['runtime_s'].max() / a_med:.1f}x (anchor median {a_med:.1f} s)")
    print("  statuses:", dense["status"].value_counts().to_dict(), " stops:",
          dense["stop_reason"].value_counts(dropna=False).to_dict())
    print(f"  routes not flown: {len(dense) - len(ok)}, each with its reason (the 'error' column); "
          f"their run times: {', '.join(f'{t:.1f}' for t in dense[dense['status'] != 'ok']['runtime_s'])} s")


if __name__ == "__main__":
    pd.set_option("display.width", 250)
    main()
