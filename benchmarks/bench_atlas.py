"""Benchmark: a small atlas (``uamlit.studies.atlas``) on a LocalCluster, and what sharing stages pays.

Runs the atlas of a few vertiports of ``data/vertiports.csv`` at one or two altitudes into a fresh folder
and prints, all measured in this one run:

* flights per CPU-minute (the flights' CPU time on the workers) and per wall-minute;
* the per-flight run time: median, p95 and the worst pair;
* the shared-stage speed-up: a sample of the same pairs planned *from scratch*, each in a fresh Python
  process (imports, building data, plan: what a loop over ``uamlit plan`` pays), against the same pairs'
  run times in the atlas, where a worker keeps the imports and the building data;
* whether sharing more would pay: the obstacles of one altitude over the whole data
  (``footprints_at_altitude``, computed by every flight's ``prepare``) and a corridor's obstacles,
  timed here, as a share of the median flight.

Run: ``python benchmarks/bench_atlas.py [--sites a,b,c] [--altitudes 136,200] [--workers 2] [--scratch 3]``.
Prints, no asserts.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

DEFAULT_SITES = "downtown-heliport,brooklyn-bridge-park,red-hook"

_SCRATCH = """
import sys, time
t0 = time.perf_counter()
from uamlit.data.buildings import load_buildings
from uamlit.data.scenarios import Scenario
from uamlit.pipeline import plan
from uamlit.studies.atlas import AtlasOptions
data = load_buildings(None)
a = [float(x) for x in sys.argv[1:]]
s = Scenario(a[0], a[1], a[6], a[2], a[3], a[4], a[5])
r = plan(s, data, "gcs-ocp", AtlasOptions().plan_config())
print(r.status, r.flight_time_s, time.perf_counter() - t0)
"""


def _scenario(one_row):
    from uamlit.data.scenarios import Scenario

    r = one_row.iloc[0]
    return Scenario(float(r["origin_lat"]), float(r["origin_lon"]), float(r["altitude_m"]), float(r["origin_elev_m"]),
                    float(r["dest_lat"]), float(r["dest_lon"]), float(r["dest_elev_m"]))


def _pct(x, q):
    return float(np.percentile(np.asarray(x, float), q))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sites", default=DEFAULT_SITES, help="comma-separated ids of data/vertiports.csv")
    ap.add_argument("--altitudes", default="136,200")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--chunk-size", type=int, default=2)
    ap.add_argument("--scratch", type=int, default=3, help="pairs re-planned from scratch (fresh processes)")
    args = ap.parse_args()

    from uamlit.data.buildings import load_buildings, resolve_buildings_path
    from uamlit.data.geo import CorridorGeometry, to_planar
    from uamlit.data.obstacles import footprints_at_altitude, obstacles_at_altitude
    from uamlit.data.vertiports import load_vertiports
    from uamlit.params import Params
    from uamlit.studies.atlas import AtlasOptions, run_atlas

    by_id = {v.id: v for v in load_vertiports()}
    sites = [by_id[s.strip()] for s in args.sites.split(",") if s.strip()]
    altitudes = tuple(float(h) for h in args.altitudes.split(","))
    opts = AtlasOptions(altitudes_m=altitudes, chunk_size=args.chunk_size, workers=args.workers)
    path = resolve_buildings_path(None)
    with tempfile.TemporaryDirectory(prefix="bench-atlas-") as tmp:
        res = run_atlas(sites, path, opts, Path(tmp) / "atlas", progress=lambda line: print(line, flush=True))
    routes, tm = res.routes, res.timings
    ok = routes["status"] == "ok"
    run_s = tm["runtime_s"].to_numpy(float)
    cpu_min = float(tm["cpu_s"].sum()) / 60.0
    n = len(routes)
    print(f"\natlas: {len(sites)} sites x {len(altitudes)} altitudes = {n} flights ({int(ok.sum())} ok; "
          f"{dict(routes.loc[~ok, 'reason'].value_counts())} not ok), {args.workers} workers, "
          f"chunks of {args.chunk_size}, wall {res.wall_s:.1f} s")
    print(f"flights per CPU-minute: {n / cpu_min:.2f} (CPU {cpu_min * 60:.1f} s); per wall-minute: "
          f"{n / (res.wall_s / 60):.2f}; per worker-wall-minute: {n / (res.wall_s * args.workers / 60):.2f}")
    worst = int(np.argmax(run_s))
    print(f"per flight: median {np.median(run_s):.2f} s, p95 {_pct(run_s, 95):.2f} s, worst {run_s[worst]:.2f} s "
          f"({routes['key'].iloc[worst]}, {int(routes['n_solves'].iloc[worst] or 0)} solves, "
          f"stop {routes['stop_reason'].iloc[worst]})")

    # from scratch (a fresh process per flight) against shared (this process, imports and building data
    # kept, warmed up by one flight), interleaved pair by pair so that both see the same machine load
    from uamlit.pipeline import plan
    from uamlit.studies.atlas import _cached_buildings

    sample = [i for i in np.flatnonzero(ok.to_numpy())][:args.scratch]
    scratch, shared = [], []
    if sample:
        plan(routes.iloc[0:1].pipe(_scenario), _cached_buildings(path), "gcs-ocp", opts.plan_config())  # warm-up
    for i in sample:
        r = routes.iloc[i]
        argv = [str(r[c]) for c in ("origin_lat", "origin_lon", "origin_elev_m", "dest_lat", "dest_lon",
                                    "dest_elev_m", "altitude_m")]
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", _SCRATCH, *argv], capture_output=True, text=True, check=True)
        wall = time.perf_counter() - t0
        status, flight, _ = out.stdout.split()[-3:]
        t0 = time.perf_counter()
        again = plan(routes.iloc[i:i + 1].pipe(_scenario), _cached_buildings(path), "gcs-ocp", opts.plan_config())
        warm = time.perf_counter() - t0
        assert status == again.status == r["status"] and abs(float(flight) - float(r["flight_time_s"])) < 1e-2
        scratch.append(wall)
        shared.append(warm)
        print(f"  {r['key']}: from scratch {wall:.2f} s, shared {warm:.2f} s (in the atlas {run_s[i]:.2f} s; "
              f"same flight time {float(flight):.3f} s)")
    if sample:
        print(f"shared-stage speed-up (imports + building data kept per worker): {np.sum(scratch) / np.sum(shared):.2f}x "
              f"on {len(sample)} pairs (from scratch {np.mean(scratch):.2f} s/flight, shared {np.mean(shared):.2f} s/flight)")

    # would sharing the obstacles of one altitude (or a corridor's) pay?
    t0 = time.perf_counter()
    data = load_buildings(path)
    load_s = time.perf_counter() - t0
    gdf, p = data.buildings, Params()
    fp = []
    for h in altitudes:
        t0 = time.perf_counter()
        footprints_at_altitude(gdf, h, p.limits)
        fp.append(time.perf_counter() - t0)
    obs = []
    for r in routes.itertuples():
        c = CorridorGeometry.from_points(to_planar(r.origin_lat, r.origin_lon), to_planar(r.dest_lat, r.dest_lon),
                                         p.corridor)
        t0 = time.perf_counter()
        try:
            obstacles_at_altitude(gdf, c, r.altitude_m, p.limits)
        except ValueError:
            continue
        obs.append(time.perf_counter() - t0)
    med = float(np.median(run_s[ok.to_numpy()])) if ok.any() else float("nan")
    print(f"building data load: {load_s:.2f} s once per worker (shared)")
    print(f"obstacles of one altitude over the data (footprints_at_altitude): {1000 * np.mean(fp):.1f} ms per flight "
          f"= {100 * np.mean(fp) / med:.2f} % of the median flight -> not shared (does not pay)")
    if obs:
        print(f"a corridor's obstacles (obstacles_at_altitude): {1000 * np.median(obs):.1f} ms per flight "
              f"= {100 * np.median(obs) / med:.2f} % of the median flight -> not shared (per pair anyway)")


if __name__ == "__main__":
    main()
