"""Benchmark of the exact shortest path behind the lower bound (run: ``python benchmarks/bench_visibility.py``).

The lower bound of every flight (:func:`uamlit.pipeline.scenario_bound`) is the least-time path among the
corridor's buffered buildings, found on a visibility graph to which the obstacles the path crosses are
added lazily (:func:`uamlit.decomposition.visibility.shortest_path`). On long flights across Manhattan the
graph grows to thousands of nodes over about ten iterations, and testing every pair of nodes against every
active obstacle at every iteration took a third to a half of a plan's time. For each atlas pair given
(default: four Manhattan pairs at 200 m and an open one), this prints the obstacles, the iterations, the
active obstacles, the nodes of the last graph and the time with the free edges kept between iterations
(the default) and with every pair tested again (``reuse_edges=False``, the anchor), their ratio, and
whether the two paths agree bit for bit. The embedded buildings, or ``UAMLIT_BUILDINGS``.

    python benchmarks/bench_visibility.py [--pairs 200/downtown-heliport/yankee-stadium,...]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

DEFAULT_PAIRS = ("200/downtown-heliport/yankee-stadium", "200/downtown-heliport/harlem-river-park",
                 "200/pier-84-midtown/jfk", "200/downtown-heliport/west-30th-street-heliport",
                 "200/flushing/jamaica")


def main() -> None:
    from uamlit.data.buildings import load_buildings
    from uamlit.data.vertiports import DEFAULT_VERTIPORTS, load_vertiports
    from uamlit.decomposition.visibility import shortest_path
    from uamlit.pipeline import ocp_problem, prepare
    from uamlit.planning.gcs import segment_time
    from uamlit.studies.atlas import AtlasOptions, atlas_tasks

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", default=",".join(DEFAULT_PAIRS), help="atlas keys ALTITUDE/ORIGIN/DESTINATION, comma-separated")
    args = ap.parse_args()
    keys = [k.strip() for k in args.pairs.split(",") if k.strip()]
    altitudes = sorted({float(k.split("/")[0]) for k in keys})
    tasks = {t.key: t for t in atlas_tasks(load_vertiports(DEFAULT_VERTIPORTS), altitudes)}
    unknown = [k for k in keys if k not in tasks]
    if unknown:
        raise SystemExit(f"unknown atlas pair(s): {', '.join(unknown)}")
    params = AtlasOptions().plan_config().params
    buildings = load_buildings(None)
    print(f"{'pair':48s} {'obst':>5s} {'iter':>4s} {'active':>6s} {'kept s':>7s} {'anchor s':>8s} {'ratio':>6s} same")
    ratios = []
    for key in keys:
        prepared = prepare(tasks[key].scenario(), buildings, params)
        problem = ocp_problem(prepared)
        wind, v_max = np.asarray(problem.wind.vector, float), problem.limits.max_horizontal_speed_ms
        obstacles = prepared.footprints.inscribed_buffers(prepared.obstacles.gdf["id"].astype(str).tolist())
        runs = []
        for reuse in (True, False):
            t0 = time.perf_counter()
            sp = shortest_path(obstacles, prepared.start_xy, prepared.goal_xy,
                               edge_cost=lambda d: segment_time(d, wind, v_max), reuse_edges=reuse)
            runs.append((sp, time.perf_counter() - t0))
        (kept, t_kept), (full, t_full) = runs
        same = kept.path.tobytes() == full.path.tobytes() and (kept.length_m, kept.cost) == (full.length_m, full.cost)
        ratio = t_full / t_kept if t_kept > 0 else float("nan")
        if t_full > 0.5:
            ratios.append(ratio)
        print(f"{key:48s} {len(obstacles):5d} {kept.iterations:4d} {kept.n_active_obstacles:6d} {t_kept:7.2f} "
              f"{t_full:8.2f} {ratio:6.1f} {'yes' if same else 'NO'}")
    if ratios:
        print(f"median speed-up where the anchor takes more than 0.5 s: {statistics.median(ratios):.1f}x")


if __name__ == "__main__":
    main()
