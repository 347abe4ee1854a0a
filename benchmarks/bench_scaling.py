"""Benchmark: how each stage's time grows with the obstacle count, up to the densest Midtown corridors.

Extends the paper's Fig. 4 (chapter 5) beyond Table III's at most ~200 obstacles: GCS-OCP (obstacles,
IRIS, GCS, OCP stages) and D-OCP on corridors from Columbus Circle and Times Square to JFK at several
cruise altitudes (about 100-600 obstacles), beside the Table III rows' own figures. Prints one row per
corridor and method; ``--out CSV`` also writes them (chapter 5 plots ``data/results/scaling.csv``).

Run: ``python benchmarks/bench_scaling.py [--out data/results/scaling.csv] [--no-d-ocp]``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import pandas as pd

from uamlit.data.buildings import load_buildings
from uamlit.pipeline import plan
from uamlit.data.scenarios import Scenario

#: Dense corridors: (label, origin lat, lon, elevation m) to JFK, at these altitudes.
ORIGINS = (("Columbus Circle", 40.7680, -73.9819, 20.0), ("Times Square", 40.7580, -73.9855, 15.0))
ALTITUDES = (136.0, 160.0, 200.0, 260.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--no-d-ocp", action="store_true")
    args = ap.parse_args()
    data = load_buildings()
    rows = []
    methods = ("gcs-ocp",) if args.no_d_ocp else ("gcs-ocp", "d-ocp")
    for label, lat, lon, elev in ORIGINS:
        for alt in ALTITUDES:
            sc = Scenario(lat, lon, alt, elev, origin_id=label, name=label)
            for m in methods:
                t0 = time.perf_counter()
                try:
                    r = plan(sc, data, m)
                except ValueError as exc:       # e.g. the origin lies inside a buffered planform
                    print(f"{label} at {alt:g} m, {m}: skipped ({exc})")
                    break
                st = r.stage_times_s
                row = {"corridor": label, "altitude_m": alt, "method": m, "status": r.status,
                       "n_obstacles": r.prepared.obstacles.count,
                       "n_regions": len(r.decomposition.regions) if r.decomposition is not None else None,
                       "flight_time_s": r.flight_time_s, "gap_pct": r.summary().get("gap_pct"),
                       "n_solves": len(r.ocp.records) if r.ocp is not None else None,
                       "obstacles_s": st.get("obstacles"), "iris_s": st.get("iris"), "gcs_s": st.get("gcs"),
                       "ocp_s": st.get("ocp"), "total_s": time.perf_counter() - t0}
                rows.append(row)
                print({k: (round(v, 2) if isinstance(v, float) else v) for k, v in row.items()}, flush=True)
    df = pd.DataFrame(rows)
    print(df.round(2).to_string(index=False))
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        df.round(3).to_csv(args.out, index=False)
        print(f"written {args.out}")


if __name__ == "__main__":
    main()
