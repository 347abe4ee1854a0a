"""Benchmark of the GCS planner (uamlit.gcs) on real corridors: graph + relaxation + candidates.

Run from the repository root: ``python benchmarks/bench_gcs.py [--buildings PATH] [--repeat N]``.

Prints, per corridor (scenario origins at 136 m, half-width 1000 m, IRIS regions over the buffered
buildings): the graph size, the relaxation value, the best candidate's time, the tightness figures and
the stage timings, for both cost models and a few options; and, without wind, the best candidate's
length against the exact obstacle-free shortest path (visibility graph). Target: graph + relaxation +
candidates in at most 3 s for the hardest corridor.

The first corridor, (40.7680, -73.9819) to JFK at 136 m, has no plan: with the 25 m lateral buffers its
start lies in a pocket of free space enclosed by buildings taller than 86 m (the benchmark reports this
from the exact shortest-path search, independently of the regions). The hardest feasible corridors are
the scenario origins 2-4 (75, 76 and 67 IRIS regions; 632-886 directed edges after pruning).
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from uamlit import gcs, iris  # noqa: E402
from uamlit.buildings import load_buildings  # noqa: E402
from uamlit.geo import CorridorGeometry, to_planar  # noqa: E402
from uamlit.obstacles import obstacles_at_altitude  # noqa: E402
from uamlit.visibility import shortest_path  # noqa: E402
from uamlit.params import Limits, Wind  # noqa: E402

JFK = (40.63972, -73.77889)
CORRIDORS = {
    # The brief's "hardest" corridor: at 136 m its start is enclosed by buffered buildings (see output).
    "midtown (40.7680,-73.9819)": (40.7680, -73.9819),
    # data/scenarios.csv origins (Table III), all at 136 m.
    "origin 1 Greenpoint": (40.72531, -73.93393),
    "origin 2 Chelsea": (40.74383, -73.99838),
    "origin 3 Upper West Side": (40.79436, -73.96227),
    "origin 4 Morningside Heights": (40.80197, -73.9582),
    "origin 5 Concourse": (40.8254, -73.92008),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--buildings", default=None,
                    help="building file (default: $UAMLIT_BUILDINGS, else the embedded data/buildings file)")
    ap.add_argument("--repeat", type=int, default=3, help="timing repetitions (the best is reported)")
    ap.add_argument("--altitude", type=float, default=136.0)
    args = ap.parse_args()
    warnings.simplefilter("ignore", UserWarning)
    b = load_buildings(args.buildings).buildings
    base = gcs.GcsOptions()
    variants = {
        "default (exact cost)": base,
        "constant V_g,e cost": replace(base, cost_model="constant"),
        "no overlap pruning": replace(base, min_overlap_fraction=0.0),
        "100 walks": replace(base, n_random_walks=100),
    }
    for name, origin in CORRIDORS.items():
        s = np.array(to_planar(*origin)).ravel()
        g = np.array(to_planar(*JFK)).ravel()
        corridor = CorridorGeometry.from_points(s, g)
        obs = obstacles_at_altitude(b, corridor, args.altitude)
        t0 = time.perf_counter()
        dec = iris.decompose(obs.polygons, corridor)
        t_iris = time.perf_counter() - t0
        print(f"\n== {name} -> JFK at {args.altitude:g} m: {corridor.length_m / 1000:.2f} km, "
              f"{obs.count} obstacles, {len(dec.regions)} IRIS regions ({t_iris:.1f} s)")
        try:
            exact_len = shortest_path(obs.polygons, s, g, bounds=corridor.polygon).length_m
        except ValueError as exc:
            print(f"   no plan possible: {exc}")
            continue
        print(f"   exact free shortest path {exact_len:.1f} m (straight {corridor.length_m:.1f} m)")
        for vname, opts in variants.items():
            best = None
            for _ in range(args.repeat):
                r = gcs.plan(dec.regions, s, g, Wind(), Limits(), opts)
                if best is None or r.timings.total_s < best.timings.total_s:
                    best = r
            r = best
            t = r.timings
            print(f"   {vname:22s} V={r.n_vertices} E={r.n_edges} relax={r.relaxation_value_s:.2f} s "
                  f"best={r.best_time_s:.2f} s ratio={r.tightness:.4f} minflow={r.best_min_flow:.3f} "
                  f"uniq={r.n_unique_sequences} | graph {t.graph_s:.2f} + relax {t.relaxation_s:.2f} + "
                  f"round {t.rounding_s:.2f} = {t.total_s:.2f} s [{r.relaxation_status}]")
        gaps = []
        for seed in range(5):
            r = gcs.plan(dec.regions, s, g, (0.0, 0.0), Limits(), replace(base, seed=seed))
            gaps.append(r.best.length_m / exact_len - 1)
        print(f"   no wind, seeds 0-4: best length / exact - 1 = "
              + ", ".join(f"{100 * x:.2f} %" for x in gaps))


if __name__ == "__main__":
    main()
