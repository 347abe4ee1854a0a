"""Benchmark of the GCS planner (uamlit.planning.gcs) on real corridors: graph + relaxation + candidates.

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

If ``pydrake`` is importable (``pip install -e '.[bench]'``), the convex relaxation is also solved with
Drake's ``GraphOfConvexSets`` on the same graph (a ~2 km corridor with a handful of regions, and Table
III's origin 3 at 136 m with the paper's wind) -- the same program: vertices are the regions, edge costs
the exact travel time in wind, transition points in both regions (see :func:`_drake_relaxation`) -- and
the times, their ratio and both relaxation values are printed; Drake runs in a child process stopped
after ``DRAKE_TIMEOUT_S``. Without pydrake the comparison is reported as skipped.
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

from uamlit import gcs  # noqa: E402
from uamlit.data.buildings import load_buildings  # noqa: E402
from uamlit.data.geo import CorridorGeometry, to_planar  # noqa: E402
from uamlit.data.obstacles import obstacles_at_altitude  # noqa: E402
from uamlit.decomposition.decompose import decompose  # noqa: E402
from uamlit.decomposition.visibility import shortest_path  # noqa: E402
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
    ap.add_argument("--no-drake", action="store_true", help="skip the comparison with Drake's GCS")
    ap.add_argument("--drake-only", action="store_true", help="run only the comparison with Drake's GCS")
    args = ap.parse_args()
    warnings.simplefilter("ignore", UserWarning)
    b = load_buildings(args.buildings).buildings
    if not args.drake_only:
        corridors(b, args)
    if not args.no_drake:
        drake_section(b, args.repeat)


def corridors(b, args) -> None:
    """Our planner on the corridors of :data:`CORRIDORS`."""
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
        dec = decompose(obs.polygons, corridor)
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
                r = gcs.find_candidates(dec.regions, s, g, Wind(), Limits(), opts)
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
            r = gcs.find_candidates(dec.regions, s, g, (0.0, 0.0), Limits(), replace(base, seed=seed))
            gaps.append(r.best.length_m / exact_len - 1)
        print(f"   no wind, seeds 0-4: best length / exact - 1 = "
              + ", ".join(f"{100 * x:.2f} %" for x in gaps))


# ----------------------------------------------------------------------------------------------------
# Comparison with Drake's GraphOfConvexSets (optional: pip install -e '.[bench]')
# ----------------------------------------------------------------------------------------------------

#: Drake's relaxation runs in a child process and is stopped after this many seconds.
DRAKE_TIMEOUT_S = 240.0
#: A short corridor for the small graph: Table III's origin 1 (Greenpoint) to the point a fifth of the
#: way to JFK, 3.2 km; at 136 m: 4 obstacles, 12 IRIS regions.
SMALL = ((40.72531, -73.93393), (40.70819, -73.90292))


def drake_available() -> bool:
    try:
        import pydrake.geometry.optimization  # noqa: F401
    except ImportError:
        return False
    return True


def _drake_relaxation(data: dict, conn) -> None:
    """Child process: Drake's GCS convex relaxation of exactly the program of
    :func:`uamlit.planning.gcs.solve_relaxation` (same scaled frame: km from the start-goal midpoint, time unit
    1 km / V). One vertex per region (its polytope, a 2-D point = where the path enters it), the source
    and the sink are Points; edge ``u -> v`` has the constraint ``x_v in P_u`` (the transition point lies
    in both regions) and the cost ``T(x_v - x_u)``, the travel time in wind written as a linear cost plus
    an L2-norm cost (``T(D) = (-w.D + |M D|) / (1 - |w|^2)``, ``M^T M = w w^T + (1 - |w|^2) I``), whose sum
    is exact and whose perspective is Drake's relaxation cost; source edges ``s -> i`` have ``x_i = x_s``.
    Sends back the timings, the value (s), the status and the flows in ``data['edges']`` order."""
    try:
        t0 = time.perf_counter()
        from pydrake.geometry.optimization import (GraphOfConvexSets, GraphOfConvexSetsOptions,
                                                   HPolyhedron, Point)
        from pydrake.solvers import (Binding, ClarabelSolver, L2NormCost, LinearConstraint,
                                     LinearCost, LinearEqualityConstraint)
        t_import = time.perf_counter() - t0
        import logging

        logging.getLogger("drake").setLevel(logging.WARNING)  # no "Solved GCS shortest path" lines

        t0 = time.perf_counter()
        A, b, n = data["A"], data["b"], len(data["A"])
        w = data["w"]
        k = 1.0 - float(w @ w)
        M = np.linalg.cholesky(np.outer(w, w) + k * np.eye(2)).T
        D = np.hstack([-np.eye(2), np.eye(2)])                # x_v - x_u from [x_u; x_v]
        l2 = L2NormCost(M @ D / k, np.zeros(2))
        lin = LinearCost(-(w @ D) / k, 0.0)
        same = LinearEqualityConstraint(D, np.zeros(2))
        g = GraphOfConvexSets()
        verts = [g.AddVertex(HPolyhedron(A[i], b[i]), f"r{i}") for i in range(n)]
        verts.append(g.AddVertex(Point(data["p0"]), "s"))
        verts.append(g.AddVertex(Point(data["pJ"]), "t"))
        in_tail = [LinearConstraint(A[i], np.full(len(b[i]), -np.inf), b[i]) for i in range(n)]
        edges = []
        for u, v in data["edges"]:
            e = g.AddEdge(verts[u], verts[v])
            x = np.concatenate([e.xu(), e.xv()])
            if u == n:                                        # source edge: enter region v at the start
                e.AddConstraint(Binding[LinearEqualityConstraint](same, x))
            else:
                e.AddCost(Binding[L2NormCost](l2, x))
                e.AddCost(Binding[LinearCost](lin, x))
                if v < n:                                     # transition point also in the tail region
                    e.AddConstraint(Binding[LinearConstraint](in_tail[u], e.xv()))
            edges.append(e)
        t_build = time.perf_counter() - t0

        opts = GraphOfConvexSetsOptions()
        opts.convex_relaxation = True
        opts.preprocessing = False
        opts.max_rounded_paths = 0
        opts.solver = ClarabelSolver()
        t_solve = np.inf
        for k in range(data["repeat"]):                      # best of `repeat` (one more only if quick)
            if k and t_solve > 30.0:
                break
            t0 = time.perf_counter()
            res = g.SolveShortestPath(verts[n], verts[n + 1], opts)
            t_solve = min(t_solve, time.perf_counter() - t0)
        flows = np.array([res.GetSolution(e.phi()) for e in edges], float)
        try:
            det = res.get_solver_details()
            clarabel = (float(det.solve_time), int(det.iterations))
        except (AttributeError, RuntimeError, TypeError):
            clarabel = (float("nan"), -1)
        conn.send(dict(ok=True, import_s=t_import, build_s=t_build, solve_s=t_solve, clarabel=clarabel,
                       value_s=data["tau"] * float(res.get_optimal_cost()),
                       status=str(res.get_solution_result()), success=bool(res.is_success()),
                       flows=flows))
    except Exception as exc:  # report anything to the parent
        conn.send(dict(ok=False, error=f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()


def drake_compare(label: str, dec, start, goal, wind, limits, repeat: int = 3) -> None:
    """Our relaxation (:func:`uamlit.planning.gcs.solve_relaxation`) against Drake's on the same graph."""
    import multiprocessing as mp

    opts = gcs.GcsOptions()
    t0 = time.perf_counter()
    graph = gcs.build_graph(dec.regions, start, goal, wind, limits, opts)
    t_graph = time.perf_counter() - t0
    t_ours = np.inf
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        relax = gcs.solve_relaxation(graph, opts)
        t_ours = min(t_ours, time.perf_counter() - t0)
    n, m = graph.n_regions, len(graph.edges)
    V = graph.max_airspeed_ms
    origin = 0.5 * (graph.start + graph.goal)
    U = gcs._UNIT_M
    data = dict(A=[r.A for r in graph.regions], b=[(r.b - r.A @ origin) / U for r in graph.regions],
                edges=graph.edges.tolist(), p0=(graph.start - origin) / U, pJ=(graph.goal - origin) / U,
                w=np.asarray(graph.wind, float) / V, tau=U / V, repeat=max(1, repeat))
    print(f"\n== Drake GCS comparison, {label}: {len(dec.regions)} IRIS regions -> {n} vertices "
          f"(+ s, t), {m} directed edges ({graph.n_region_edges} region-region); wind {graph.wind[0]:.2f}, "
          f"{graph.wind[1]:.2f} m/s (grid axes), V = {V:g} m/s")
    print(f"   ours : graph {t_graph:.3f} s, relaxation {t_ours:.3f} s (CVXPY + Clarabel, best of "
          f"{max(1, repeat)}), value {relax.value_s:.4f} s [{relax.status}]")
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_drake_relaxation, args=(data, child), daemon=True)
    t0 = time.perf_counter()
    proc.start()
    child.close()
    out = parent.recv() if parent.poll(DRAKE_TIMEOUT_S) else None
    wall = time.perf_counter() - t0
    if out is None:
        proc.terminate()
        proc.join(5)
        print(f"   Drake: did not finish in {DRAKE_TIMEOUT_S:g} s (stopped)")
        return
    proc.join(10)
    if not out["ok"]:
        print(f"   Drake: failed: {out['error'][:300]}")
        return
    t_drake = out["build_s"] + out["solve_s"]
    dy = np.abs(out["flows"] - relax.flow)
    print(f"   Drake: build {out['build_s']:.3f} s (Python API) + SolveShortestPath {out['solve_s']:.3f} s "
          f"(transcription + Clarabel, best of up to {max(1, repeat)}; Clarabel itself {out['clarabel'][0]:.3f} s, "
          f"{out['clarabel'][1]} iterations, last solve) = {t_drake:.3f} s, value {out['value_s']:.4f} s "
          f"[{out['status']}]; child process {wall:.1f} s incl. import {out['import_s']:.1f} s")
    print(f"   ratio Drake/ours: time {t_drake / t_ours:.2f} (solve only {out['solve_s'] / t_ours:.2f}); "
          f"relaxation value Drake/ours {out['value_s'] / relax.value_s:.8f} (difference "
          f"{out['value_s'] - relax.value_s:+.2e} s); max |flow difference| {dy.max():.2e} (the optimal "
          f"flows are not unique)")


def drake_section(buildings, repeat: int = 3, small_only: bool = False) -> None:
    """The Drake comparison on a small graph (short corridor) and on Table III's origin 3 at 136 m."""
    if not drake_available():
        print("\nDrake GCS comparison: skipped (pydrake is not installed; pip install -e '.[bench]')")
        return
    from uamlit.pipeline import decompose_regions, prepare
    from uamlit.data.scenarios import Scenario, table3_scenarios

    (la0, lo0), (la1, lo1) = SMALL
    cases = [("small graph, Greenpoint -> 1/5 of the way to JFK at 136 m",
              Scenario(la0, lo0, 136.0, origin_elev_m=10.0, dest_lat=la1, dest_lon=lo1, dest_elev_m=10.0,
                       origin_id="small"))]
    if not small_only:
        sc = next(s for s in table3_scenarios() if str(s.origin_id) == "3" and float(s.altitude_m) == 136.0)
        cases.append((f"Table III origin 3 ({sc.name}) at 136 m", sc))
    for label, sc in cases:
        prep = prepare(sc, buildings)
        t0 = time.perf_counter()
        dec = decompose_regions(prep)
        print(f"\n(IRIS for {label}: {len(dec.regions)} regions in {time.perf_counter() - t0:.2f} s)")
        drake_compare(label, dec, prep.start_xy, prep.goal_xy, prep.wind_grid, prep.params.limits, repeat)


if __name__ == "__main__":
    main()
