"""Benchmark of :mod:`uamlit.iris` on the hardest corridor of the paper (origin 3 at 136 m cruise).

Run from the repository root::

    python benchmarks/bench_iris.py [--buildings PATH] [--origin 3] [--altitude 136] [--repeat 1]

Goal: the corridor decomposed in at most 5 s with at least 95 % coverage of its free area. The script
prints the obstacle and region counts, coverage, stage timings and the per-region median time. If
``pydrake`` is importable it also runs Drake's ``Iris`` from the same seeds on the same convex pieces
and prints the time and area ratios; otherwise it says that the comparison was skipped. A second,
denser corridor (Columbus Circle -> JFK, about 550 obstacles at 136 m) is run as a stress test.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import shapely

REPO = Path(__file__).resolve().parents[1]
from uamlit.buildings import resolve_buildings_path

DEFAULT_BUILDINGS = resolve_buildings_path(None)   # $UAMLIT_BUILDINGS, else the embedded default
#: Fallback corridor (used only when data/scenarios.csv lacks the origin): Columbus Circle to JFK.
FALLBACK = (40.7680, -73.9819, 40.6397, -73.7789)
TIME_GOAL_S = 5.0
COVERAGE_GOAL = 0.95


def corridor_and_obstacles(buildings, origin: str | None, altitude_m: float):
    """The scenario corridor of ``origin`` (``None``: the Columbus Circle fallback) and its obstacles."""
    from uamlit.geo import CorridorGeometry, to_planar
    from uamlit.obstacles import obstacles_at_altitude

    label = None
    if origin is not None:
        try:
            from uamlit.scenarios import load_scenarios

            for sc in load_scenarios():
                if str(sc.origin_id) == str(origin) and float(sc.altitude_m) == float(altitude_m):
                    lat0, lon0, lat1, lon1 = sc.origin_lat, sc.origin_lon, sc.dest_lat, sc.dest_lon
                    label = f"origin {origin} ({sc.name}) -> JFK at {altitude_m:g} m"
                    break
        except (ImportError, OSError, ValueError) as exc:  # scenario file not available
            print(f"(scenario file unavailable: {exc})")
    if label is None:
        lat0, lon0, lat1, lon1 = FALLBACK
        label = f"Columbus Circle -> JFK at {altitude_m:g} m"
    corridor = CorridorGeometry.from_points(to_planar(lat0, lon0), to_planar(lat1, lon1))
    return label, corridor, obstacles_at_altitude(buildings, corridor, altitude_m)


def run_case(buildings, origin: str | None, altitude_m: float, repeat: int, goal: bool):
    from uamlit.iris import IrisOptions, decompose

    label, corridor, obstacles = corridor_and_obstacles(buildings, origin, altitude_m)
    polygons = obstacles.polygons
    n_vert = sum(len(p.exterior.coords) - 1 + sum(len(r.coords) - 1 for r in p.interiors) for p in polygons)
    print(f"\n== {label}: {corridor.length_m / 1000:.1f} km x {2 * corridor.half_width_m:.0f} m; "
          f"{obstacles.count} obstacles ({len(polygons)} polygons, {n_vert} vertices)")
    best, best_cpu = None, math.inf
    for _ in range(max(1, repeat)):
        c0 = time.process_time()
        dec = decompose(polygons, corridor, IrisOptions())
        cpu = time.process_time() - c0
        if best is None or dec.total_s < best.total_s:
            best = dec
        best_cpu = min(best_cpu, cpu)
    dec = best
    t = dec.timings
    rt = np.asarray(dec.region_times_s)
    iters = [r.iterations for r in dec.regions]
    print(f"regions: {len(dec.regions)} ({dec.seeds_used} grown, {dec.regions_discarded} discarded; "
          f"{dec.seeds_tried} grid seeds, {dec.seeds_in_obstacle} in obstacles, {dec.seeds_covered} already "
          f"covered, {dec.gap_seeds} gap seeds); {dec.n_pieces} convex obstacle pieces")
    print(f"coverage: {100 * dec.coverage:.2f} % of the free corridor area "
          f"({dec.covered_area_m2 / 1e6:.3f} of {dec.free_area_m2 / 1e6:.3f} km^2)")
    print(f"time: total {t['total']:.2f} s wall, {best_cpu:.2f} s CPU (prep {t['prep']:.2f}, growth "
          f"{t['growth']:.2f}, gap fill {t['gap_fill']:.2f}, filtering {t['filtering']:.2f})")
    print(f"per region: median {1e3 * float(np.median(rt)):.1f} ms, max {1e3 * float(rt.max()):.1f} ms; "
          f"IRIS iterations mean {np.mean(iters):.2f}, max {max(iters)}")
    if goal:
        ok_t, ok_c = t["total"] <= TIME_GOAL_S, dec.coverage >= COVERAGE_GOAL
        print(f"goal (<= {TIME_GOAL_S:g} s, >= {100 * COVERAGE_GOAL:g} % coverage): "
              f"time {'met' if ok_t else 'MISSED'}, coverage {'met' if ok_c else 'MISSED'}")
    drake_comparison(dec, polygons)


def drake_comparison(dec, polygons) -> None:
    try:
        from pydrake.geometry.optimization import HPolyhedron, Iris, IrisOptions, VPolytope
    except ImportError:
        print("Drake comparison: skipped (pydrake is not installed)")
        return
    from uamlit.iris import ConvexPieces

    corridor = dec.corridor
    pieces = ConvexPieces.from_polygons(polygons, origin=np.asarray(corridor.start))
    obstacles = [VPolytope(pieces.piece(k).T) for k in range(pieces.n)]
    A, b = corridor.halfspaces
    domain = HPolyhedron(A, b)
    opts = IrisOptions()
    opts.require_sample_point_is_contained = True
    opts.termination_threshold = dec.options.termination_threshold
    opts.iteration_limit = dec.options.max_iterations
    ratios_t, ratios_a = [], []
    for reg, t_ours in zip(dec.regions, dec.region_times_s):
        t0 = time.perf_counter()
        hp = Iris(obstacles, reg.seed, domain, opts)
        t_drake = time.perf_counter() - t0
        verts = VPolytope(hp).vertices().T
        area = shapely.MultiPoint(verts).convex_hull.area
        ratios_t.append(t_drake / t_ours)
        ratios_a.append(area / reg.area_m2)
    print(f"Drake Iris on the same {len(ratios_t)} seeds: time ratio Drake/uamlit median "
          f"{statistics.median(ratios_t):.2f}, area ratio median {statistics.median(ratios_a):.3f} "
          f"(min {min(ratios_a):.3f}, max {max(ratios_a):.3f})")


def main(argv: list[str] | None = None) -> int:
    from uamlit.buildings import load_buildings

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--buildings", type=Path,
                    default=DEFAULT_BUILDINGS)
    ap.add_argument("--origin", default="3")
    ap.add_argument("--altitude", type=float, default=136.0)
    ap.add_argument("--repeat", type=int, default=1, help="decompose this many times, report the fastest")
    ap.add_argument("--no-stress", action="store_true",
                    help="skip the denser Columbus Circle -> JFK stress corridor")
    args = ap.parse_args(argv)
    if not args.buildings.exists():
        print(f"building file {args.buildings} not found", file=sys.stderr)
        return 2
    buildings = load_buildings(args.buildings).buildings
    run_case(buildings, args.origin, args.altitude, args.repeat, goal=True)
    if not args.no_stress:
        run_case(buildings, None, args.altitude, args.repeat, goal=False)
    return 0


if __name__ == "__main__":
    sys.exit(main())
