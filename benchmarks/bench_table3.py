"""Benchmark: the whole Table III (18 rows x BL1, D-OCP, GCS-OCP) on a local Dask cluster, from scratch.

Goal (issue 5): at most 10 minutes on a 2-core machine; GCS-OCP at most 20 s per row (issue 4). Prints
per-row run times and statuses, and the totals. Run: ``python benchmarks/bench_table3.py [--workers 2]``.
"""

from __future__ import annotations

import argparse
import tempfile
import time

from uamlit.batch import BatchOptions, run_batch
from uamlit.buildings import resolve_buildings_path
from uamlit.scenarios import table3_scenarios


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--buildings", default=None)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as cache:
        t0 = time.perf_counter()
        df = run_batch(table3_scenarios(), resolve_buildings_path(args.buildings),
                       BatchOptions(workers=args.workers, cache_dir=cache, force=True))
        wall = time.perf_counter() - t0
    cols = ["origin", "altitude_m", "method", "status", "n_obstacles", "flight_time_s", "runtime_s", "ipopt_time_s",
            "n_solves", "gap_pct"]
    print(df[cols].to_string(index=False))
    g = df[df["method"] == "gcs-ocp"]
    print(f"\nwhole Table III: {wall:.1f} s wall time on {args.workers} workers (goal 600 s)")
    print(f"GCS-OCP per row: median {g['runtime_s'].median():.1f} s, max {g['runtime_s'].max():.1f} s (goal 20 s); "
          f"median IPOPT per solve {df['ipopt_s_per_solve'].median():.2f} s")
    print("status counts:", df.groupby("method")["status"].value_counts().to_dict())


if __name__ == "__main__":
    main()
