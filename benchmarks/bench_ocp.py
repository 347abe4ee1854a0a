"""Benchmark of the OCP transcription choices (run: ``python benchmarks/bench_ocp.py [--quick]``).

Prints

1. per scheme (Euler = the paper's, trapezoid, Hermite-Simpson) and N_cr: flight time, IPOPT
   iterations and time, and the re-simulation error of :func:`uamlit.trajectory.verify.verify` (largest
   horizontal drift with the OCP's planar equations and with the paper's lat/lon equations, altitude
   drift), on a ~20 km straight run and on a dog-leg through two regions;
2. the cruise node allocation / duration choices (the paper's equal nodes with one shared step, equal
   nodes with free per-segment durations, nodes in proportion to the guessed time, the latter with two
   uncapped extra end intervals and no smoothing / airspeed-ratio guard, and the default: 10 extra
   end intervals of <= 3 s at each end, control smoothing 1e-3, airspeed-ratio guard 2) on the
   straight run and on two dog-legs (the guards matter on the real rows: ``--real``);
3. two further options: IPOPT's default barrier strategy ("monotone") against the default "adaptive",
   and pitch/roll rate limits imposed on the quadratic control interpolant of Hermite-Simpson;
4. D-OCP around circles;
5. the median IPOPT time per solve over every solve above (goal: <= 1 s), and the lower bound of
   :mod:`uamlit.trajectory.bounds` against every solved flight time.

Timings on a shared machine are noisy; the medians are what to quote.

With ``--dense ORIGIN:ALT`` (e.g. ``--dense 3:152``) it instead solves D-OCP on that Table III row's real
corridor (its buffered buildings as circles) with every (piece, circle) pair
(``CircleOptions(active_set=False)``) and with the active set (the default), at N_cr = 20 and 40 (``--dense-n``),
with the pipeline's budget (200 iterations, 120 s wall-time safety net), printing status, iterations,
IPOPT time, flight time, active-set solves and pairs kept of all pairs.

With ``--real ROWS`` (e.g. ``--real 0,7,15``; the embedded buildings or ``UAMLIT_BUILDINGS``) it instead runs the pipeline's
IRIS and GCS stages on those rows of Table III (:func:`uamlit.data.scenarios.table3_scenarios`, 0-based) and
then every candidate x N_cr with the default options and with ``--variant`` (keyword arguments of
:class:`uamlit.trajectory.ocp.OcpOptions`, e.g. ``--variant "transcription=TranscriptionOptions(end_refinement=0), control_smoothing=0"``), printing
each solve's flight time, drifts and verification, and per row the fastest converged and the fastest
verified solve (Algorithm 1 with ``accept`` = verification).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from dataclasses import dataclass

import numpy as np
import shapely

from uamlit.trajectory.bounds import lower_bound_s
from uamlit.data.geo import to_planar
from uamlit.trajectory.ocp import (CircleOptions, GuardOptions, OcpOptions, OcpProblem,  # noqa: F401 (--variant)
                                   OcpResult, TranscriptionOptions, circles_from_polygons, solve_d_ocp, solve_gcs_ocp)
from uamlit.params import SolverOptions
from uamlit.pipeline import PLAN_SOLVER
from uamlit.decomposition.regions import Region
from uamlit.trajectory.verify import verify

E0, N0 = (float(v) for v in to_planar(40.70, -73.95))


def box(rid: int, x0: float, x1: float, y0: float, y1: float) -> Region:
    A = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    b = np.array([x1, -x0, y1, -y0])
    v = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)
    return Region(rid, A, b, v.mean(0), np.eye(2), v.mean(0), 1, v)


@dataclass(frozen=True)
class Scenario:
    name: str
    regions: list[Region]
    path: np.ndarray
    obstacles: list[shapely.Polygon]

    @property
    def problem(self) -> OcpProblem:
        return OcpProblem(tuple(self.path[0]), tuple(self.path[-1]), 10.0, 5.0, 150.0)

    @property
    def path_length_m(self) -> float:
        return float(np.sum(np.linalg.norm(np.diff(self.path, axis=0), axis=1)))


def scenarios() -> list[Scenario]:
    g = (E0 + 16000.0, N0 + 12000.0)
    straight = Scenario("straight-20km", [box(0, E0 - 500, g[0] + 500, N0 - 500, g[1] + 500)],
                        np.array([[E0, N0], g]), [])
    dogleg = Scenario("dogleg-4+1km",
                      [box(0, E0 - 200, E0 + 4200, N0 - 200, N0 + 200), box(1, E0 + 3800, E0 + 4200, N0 - 200, N0 + 1200)],
                      np.array([[E0, N0], [E0 + 4000, N0], [E0 + 4000, N0 + 1000]]),
                      [shapely.box(E0 + 500, N0 + 300, E0 + 3700, N0 + 2000)])
    three = Scenario("three-regions-1.5+1.5+3.5km",
                     [box(0, E0 - 200, E0 + 1700, N0 - 200, N0 + 200), box(1, E0 + 1300, E0 + 1700, N0 - 200, N0 + 1700),
                      box(2, E0 + 1300, E0 + 5200, N0 + 1300, N0 + 1700)],
                     np.array([[E0, N0], [E0 + 1500, N0], [E0 + 1500, N0 + 1500], [E0 + 5000, N0 + 1500]]),
                     [shapely.box(E0 + 500, N0 + 300, E0 + 1200, N0 + 2000),
                      shapely.box(E0 + 1800, N0 - 500, E0 + 6000, N0 + 1200)])
    return [straight, dogleg, three]


ALL: list[tuple[str, OcpResult, float]] = []   # (label, result, lower bound)


def run(sc: Scenario, n: int, opt: OcpOptions) -> tuple[OcpResult, str]:
    prob = sc.problem
    r = solve_gcs_ocp(prob, sc.regions, sc.path, n, opt)
    ALL.append((sc.name, r, lower_bound_s(prob, prob.distance_m)))
    rec = r.records[0]
    line = f"{rec.status[:18]:18s} it={rec.iterations:4d} ipopt={rec.ipopt_time_s:6.3f}s nx={rec.n_variables:5d} ng={rec.n_constraints:5d}"
    if not r.ok:
        return r, line + "  DNC"
    v = verify(r.trajectory, sc.obstacles, prob.vehicle, prob.limits, prob.wind)
    line += (f" tF={r.flight_time_s:8.2f}s drift_planar={v.max_drift_planar_m:8.1f}m drift_latlon={v.max_drift_m:8.1f}m"
             f" alt={v.max_alt_drift_m:5.2f}m verified={v.passed}")
    return r, line


def real_rows(rows: list[int], n_set: tuple[int, ...], variants: dict[str, OcpOptions]) -> None:
    """Every candidate x N_cr on real Table III rows, per option set (see the module docstring)."""
    import os

    from uamlit.data.buildings import load_buildings
    from uamlit.trajectory.ocp import run_gcs_ocp
    from uamlit.pipeline import PlanConfig, decompose_regions, ocp_problem, plan_candidates, prepare
    from uamlit.data.scenarios import table3_scenarios

    data = load_buildings(None)   # $UAMLIT_BUILDINGS, else the embedded default
    table = table3_scenarios()
    for ri in rows:
        s = table[ri]
        prep = prepare(s, data)
        dec = decompose_regions(prep)
        g = plan_candidates(prep, dec, PlanConfig())
        prob, p = ocp_problem(prep), prep.params
        for name, opt in variants.items():
            checks: list = []       # verifications, in the order of the converged records

            def accept(tr, checks=checks) -> bool:
                v = verify(tr, prep.obstacles.polygons, p.vehicle, p.limits, p.wind)
                checks.append(v)
                return v.passed

            t0 = time.perf_counter()
            best = run_gcs_ocp(prob, dec.regions, g.candidates, n_set, opt, accept=accept)
            it = iter(checks)
            for rec in best.records:
                line = (f"row {ri:2d} origin {s.origin_id} {s.altitude_m:5.0f} m {name:8s} {rec.label:11s} "
                        f"{rec.status[:18]:18s} it={rec.iterations:4d} ipopt={rec.ipopt_time_s:6.3f}s")
                if rec.converged:
                    v = next(it)
                    line += (f" tF={rec.flight_time_s:8.2f}s drift_latlon={v.max_drift_m:7.1f}m "
                             f"drift_planar={v.max_drift_planar_m:7.1f}m allowed={v.allowed_drift_m:6.1f}m "
                             f"verified={v.passed}")
                print(line, flush=True)
            conv = [r for r in best.records if r.converged]
            fastest = min(conv, key=lambda r: r.flight_time_s) if conv else None
            print(f"row {ri:2d} {name}: fastest converged "
                  f"{'-' if fastest is None else f'{fastest.flight_time_s:.2f} s ({fastest.label})'}, "
                  f"fastest verified: {best.status} {best.flight_time_s:.2f} s ({best.best_label}), "
                  f"{best.n_rejected}/{best.n_converged} rejected, {time.perf_counter() - t0:.0f} s", flush=True)


def dense_d_ocp(origin: str, altitude_m: float, n_set: tuple[int, ...] = (20, 40)) -> None:
    """D-OCP on a dense real corridor: every (piece, circle) pair against the active set (see the module
    docstring). Prints the figures; asserts nothing."""
    from uamlit.data.buildings import load_buildings
    from uamlit.pipeline import ocp_problem, prepare
    from uamlit.data.scenarios import table3_scenarios

    sc = [s for s in table3_scenarios() if str(s.origin_id) == origin and s.altitude_m == altitude_m][0]
    prep = prepare(sc, load_buildings())
    prob = ocp_problem(prep)
    circles = circles_from_polygons(list(prep.obstacles.gdf.geometry.values))
    print(f"== D-OCP, origin {origin} at {altitude_m:g} m: {len(circles)} circles, "
          f"{prob.distance_m / 1000:.1f} km ==", flush=True)
    budget = dict(solver=PLAN_SOLVER)
    for n in n_set:
        for name, opt in (("all circles", OcpOptions(**budget, circles=CircleOptions(active_set=False))),
                          ("active set", OcpOptions(**budget))):
            t0 = time.perf_counter()
            r = solve_d_ocp(prob, circles, n, opt)
            rec = r.records[0]
            print(f"N={n:3d} {name:11s} {r.status:7s} {rec.status[:26]:26s} it={rec.iterations:4d} "
                  f"ipopt={rec.ipopt_time_s:7.2f}s tF={r.flight_time_s:8.2f}s solves={rec.circle_rounds} "
                  f"pairs={rec.circle_pairs}/{rec.circle_pairs_all} nx={rec.n_variables} ng={rec.n_constraints} "
                  f"wall={time.perf_counter() - t0:6.1f}s", flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="N_cr in (20, 60) only")
    ap.add_argument("--real", default="", help="comma-separated Table III rows (0-based): real-data mode")
    ap.add_argument("--variant", default="", help='OcpOptions keyword arguments compared in real-data mode')
    ap.add_argument("--dense", default="", help="ORIGIN:ALT of a Table III row: D-OCP all circles vs active set")
    ap.add_argument("--dense-n", default="20,40", help="N_cr values of --dense")
    args = ap.parse_args(argv)
    if args.dense:
        origin, alt = args.dense.split(":")
        dense_d_ocp(origin, float(alt), tuple(int(x) for x in args.dense_n.split(",")))
        return 0
    n_set = (20, 60) if args.quick else (20, 40, 60, 80, 100)
    if args.real:
        variants = {"default": OcpOptions()}
        if args.variant:
            variants["variant"] = eval(f"OcpOptions({args.variant})")  # noqa: S307 - a benchmark's CLI
        real_rows([int(x) for x in args.real.split(",")], n_set, variants)
        return 0
    straight, dogleg, three = scenarios()
    t0 = time.perf_counter()

    print("== 1. schemes: re-simulation error and speed (default node allocation) ==")
    for sc in (straight, dogleg):
        for scheme in ("euler", "trapezoid", "hermite-simpson"):
            for n in n_set:
                _, line = run(sc, n, OcpOptions(transcription=TranscriptionOptions(scheme=scheme)))
                print(f"{sc.name:14s} {scheme:15s} N={n:3d} {line}", flush=True)

    print("\n== 2. cruise node allocation and segment durations (Hermite-Simpson) ==")
    variants = {
        "paper: equal nodes, one step": OcpOptions(transcription=TranscriptionOptions(node_allocation="equal", segment_durations="shared", end_refinement=0)),
        "equal nodes, free durations": OcpOptions(transcription=TranscriptionOptions(node_allocation="equal", segment_durations="free", end_refinement=0)),
        "time-proportional, free": OcpOptions(transcription=TranscriptionOptions(node_allocation="time", segment_durations="free", end_refinement=0)),
        "time-prop., free, 2 uncapped end intervals, no guards": OcpOptions(control_smoothing=0.0, transcription=TranscriptionOptions(end_refinement=2, end_step_max_s=float("inf")), guards=GuardOptions(max_airspeed_ratio=float("inf"))),
        "time-prop., free, end blocks (default)": OcpOptions(),
    }
    for sc in (straight, dogleg, three):
        for name, opt in variants.items():
            if sc is straight and name.startswith(("equal", "paper")):
                continue   # one region: identical to the time-proportional variant
            for n in n_set:
                _, line = run(sc, n, opt)
                print(f"{sc.name:28s} {name:40s} N={n:3d} {line}", flush=True)

    print("\n== 3. solver and rate-limit options (Hermite-Simpson, default allocation) ==")
    extra = {
        "IPOPT mu_strategy=monotone (IPOPT default)": OcpOptions(solver=SolverOptions(mu_strategy="monotone")),
        "rate limits on quadratic interpolant": OcpOptions(transcription=TranscriptionOptions(quadratic_rate_limits=True)),
    }
    for sc in (straight, dogleg, three):
        for name, opt in extra.items():
            for n in n_set:
                _, line = run(sc, n, opt)
                print(f"{sc.name:28s} {name:44s} N={n:3d} {line}", flush=True)

    print("\n== 4. D-OCP around circles (straight-line guess) ==")
    prob = OcpProblem((E0, N0), (E0 + 5000, N0 + 1000), 10.0, 5.0, 150.0)
    polys = [shapely.Point(E0 + 1500, N0 + 300).buffer(150), shapely.box(E0 + 2800, N0 + 400, E0 + 3200, N0 + 900),
             shapely.Point(E0 + 3800, N0 + 900).buffer(100)]
    circles = circles_from_polygons(polys)
    for n in n_set:
        r = solve_d_ocp(prob, circles, n)
        ALL.append(("d-ocp", r, lower_bound_s(prob, prob.distance_m)))
        rec = r.records[0]
        extra = ""
        if r.ok:
            v = verify(r.trajectory, polys, prob.vehicle, prob.limits, prob.wind)
            extra = f" tF={r.flight_time_s:8.2f}s clearance={v.min_clearance_m:6.2f}m verified={v.passed}"
        print(f"d-ocp 3 circles N={n:3d} {rec.status[:18]:18s} it={rec.iterations:4d} ipopt={rec.ipopt_time_s:6.3f}s"
              f" nx={rec.n_variables:5d} ng={rec.n_constraints:5d}{extra}", flush=True)

    print("\n== 5. summary ==")
    times = [rec.ipopt_time_s for _, r, _ in ALL for rec in r.records]
    default_times = [rec.ipopt_time_s for _, r, _ in ALL for rec in r.records if rec.scheme == "hermite-simpson"]
    print(f"solves: {len(times)}, converged: {sum(r.ok for _, r, _ in ALL)}")
    print(f"median IPOPT time per solve: all {statistics.median(times):.3f} s, "
          f"Hermite-Simpson {statistics.median(default_times):.3f} s (goal <= 1 s); max {max(times):.3f} s")
    below = all(lb < r.flight_time_s for _, r, lb in ALL if r.ok)
    gap = [r.flight_time_s / lb - 1 for _, r, lb in ALL if r.ok]
    print(f"lower bound below every solved flight time: {below} (flight time above bound by "
          f"{100 * min(gap):.1f}-{100 * max(gap):.1f} %)")
    print(f"wall time {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
