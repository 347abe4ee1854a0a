"""Benchmark of IRIS (:mod:`uamlit.decomposition`) on the hardest corridor of the paper (origin 3 at 136 m cruise).

Run from the repository root::

    python benchmarks/bench_iris.py [--buildings PATH] [--origin 3] [--altitude 136] [--repeat 1]

Goal: the corridor decomposed in at most 5 s with at least 95 % coverage of its free area. The script
prints the obstacle and region counts, coverage, stage timings and the per-region median time. A
second, denser corridor (Columbus Circle -> JFK, about 550 obstacles at 136 m) is run as a stress test.

If ``pydrake`` is importable (``pip install -e '.[bench]'``), each corridor also compares Drake's
``Iris`` with ``uamlit.decomposition.growth.grow_region`` on identical inputs: the convex obstacle pieces ``decompose``
used, the corridor rectangle as the domain and the seeds of the first ``DRAKE_MAX_SEEDS`` (30) kept
regions, with matched options; Drake works in a local frame (km from the corridor's start) and its
regions are mapped back to metres. It prints both times and their ratio, the median region areas and
their ratio, and checks that every Drake region holds its seed and how deep it reaches into an obstacle
piece (an LP per nearby piece). Drake is stopped after ``DRAKE_BUDGET_S`` of its own time per corridor.
A seed on the corridor's edge makes Drake return its whole domain (its seed-containment test has no
tolerance); such seeds are reported and re-run 1 um inside. Without pydrake the comparison is skipped.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
import shapely

REPO = Path(__file__).resolve().parents[1]
from uamlit.data.buildings import resolve_buildings_path

DEFAULT_BUILDINGS = resolve_buildings_path(None)   # $UAMLIT_BUILDINGS, else the embedded default
#: Fallback corridor (used only when data/scenarios.csv lacks the origin): Columbus Circle to JFK.
FALLBACK = (40.7680, -73.9819, 40.6397, -73.7789)
TIME_GOAL_S = 5.0
COVERAGE_GOAL = 0.95


def corridor_and_obstacles(buildings, origin: str | None, altitude_m: float):
    """The scenario corridor of ``origin`` (``None``: the Columbus Circle fallback) and its obstacles."""
    from uamlit.data.geo import CorridorGeometry, to_planar
    from uamlit.data.obstacles import obstacles_at_altitude

    label = None
    if origin is not None:
        try:
            from uamlit.data.scenarios import load_scenarios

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
    from uamlit.decomposition.decompose import decompose
    from uamlit.decomposition.growth import IrisOptions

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


#: Drake's Iris is compared on at most this many seeds per corridor (the first kept regions' seeds, in
#: growth order: the corridor's centre line first) ...
DRAKE_MAX_SEEDS = 30
#: ... and is stopped after this many seconds of Drake time per corridor.
DRAKE_BUDGET_S = 180.0
#: Drake works in a local frame: metres relative to the corridor's start, divided by this (km).
DRAKE_UNIT_M = 1000.0


def shared_pieces(polygons, corridor):
    """The convex obstacle pieces exactly as :func:`uamlit.decomposition.decompose.decompose` builds them: local frame at
    the corridor's start, pieces entirely outside the corridor dropped; and the corridor half-spaces."""
    from uamlit.decomposition.pieces import ConvexPieces

    polys = [p for g in polygons for p in shapely.get_parts(g) if not p.is_empty]
    CA, Cb = corridor.halfspaces
    origin = np.asarray(corridor.start, float)
    pieces = ConvexPieces.from_polygons(polys, origin=origin)
    if pieces.n:
        vals = np.minimum.reduceat(pieces.vertices @ CA.T, pieces.start[:-1], axis=0)
        pieces = pieces.subset(~(vals >= Cb - CA @ origin).any(axis=1))
    return pieces, CA, Cb


def _unit_rows(A, b):
    n = np.linalg.norm(A, axis=1)
    return A / n[:, None], b / n


def max_intrusion_m(A, b, piece_verts, piece_polys, tree) -> float:
    """Deepest point of the polygon ``A x <= b`` (local metres) inside any obstacle piece, m: for every
    piece whose polygon meets the region, the LP ``max s : A x <= b, n_k x + s <= c_k`` over the piece's
    edge lines (unit outward normals ``n_k``), i.e. the largest distance from a region point to the piece
    boundary among region points inside the piece. <= 0 means interiors disjoint (0: touching)."""
    from scipy.optimize import linprog

    A, b = _unit_rows(np.asarray(A, float), np.asarray(b, float))
    verts = halfspace_vertices(A, b)
    if verts is None:
        return math.nan
    region = shapely.Polygon(verts)
    worst = -math.inf
    for k in tree.query(region, predicate="intersects"):
        V = piece_verts[k]
        E = np.roll(V, -1, axis=0) - V
        N = np.stack([E[:, 1], -E[:, 0]], axis=1)
        N /= np.linalg.norm(N, axis=1)[:, None]
        c = np.einsum("ij,ij->i", N, V)
        A_ub = np.vstack([np.hstack([A, np.zeros((len(A), 1))]), np.hstack([N, np.ones((len(N), 1))])])
        res = linprog([0.0, 0.0, -1.0], A_ub=A_ub, b_ub=np.concatenate([b, c]),
                      bounds=[(None, None), (None, None), (None, None)], method="highs")
        if res.status == 0:
            worst = max(worst, -res.fun)
    return worst if worst > -math.inf else 0.0


def halfspace_vertices(A, b):
    """Vertices (CCW) of the bounded polygon ``A x <= b`` via scipy's half-space intersection."""
    from scipy.optimize import linprog
    from scipy.spatial import ConvexHull, HalfspaceIntersection

    A, b = _unit_rows(np.asarray(A, float), np.asarray(b, float))
    # Chebyshev centre as the interior point
    res = linprog([0, 0, -1], A_ub=np.hstack([A, np.ones((len(A), 1))]), b_ub=b,
                  bounds=[(None, None), (None, None), (0, None)], method="highs")
    if res.status != 0 or res.x[2] <= 0:
        return None
    hs = HalfspaceIntersection(np.hstack([A, -b[:, None]]), res.x[:2])
    pts = hs.intersections
    return pts[ConvexHull(pts).vertices]


def _drake_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("drake")
    except PackageNotFoundError:
        return "(version unknown)"


def drake_comparison(dec, polygons) -> None:
    """Drake's ``Iris`` against :func:`uamlit.decomposition.growth.grow_region` on identical inputs.

    Both get the same convex obstacle pieces (:func:`shared_pieces`, i.e. what ``decompose`` used), the
    same domain (the corridor rectangle) and the same seeds (those of the first kept regions). Ours runs
    in EPSG:32118 metres as in ``decompose``; Drake gets everything shifted to the corridor's start and
    scaled to km (raw ~3e5 m coordinates make its Clarabel sub-problems fail), and its regions are mapped
    back to metres. Options are matched: at most ``max_iterations`` polygons, stop when the ellipse area
    grows by less than ``termination_threshold`` (Drake's relative threshold; its absolute one is
    disabled), keep the seed (``require_sample_point_is_contained``), first separating lines from a disc
    of ``initial_radius_m`` at the seed (``starting_ellipse``).
    """
    try:
        from pydrake.geometry.optimization import HPolyhedron, Hyperellipsoid, Iris, IrisOptions, VPolytope
    except ImportError:
        print("Drake comparison: skipped (pydrake is not installed; pip install -e '.[bench]')")
        return
    from uamlit.decomposition.growth import grow_region

    corridor, o = dec.corridor, dec.options
    U = DRAKE_UNIT_M
    pieces, CA, Cb = shared_pieces(polygons, corridor)
    origin = pieces.origin
    if pieces.n != dec.n_pieces:
        print(f"warning: {pieces.n} shared pieces but decompose used {dec.n_pieces}")
    piece_local = [pieces.vertices[pieces.start[k]:pieces.start[k + 1]] for k in range(pieces.n)]
    piece_polys = [shapely.Polygon(v) for v in piece_local]
    tree = shapely.STRtree(piece_polys)
    obstacles = [VPolytope(v.T / U) for v in piece_local]
    Cbl = Cb - CA @ origin                                   # corridor in local metres
    domain = HPolyhedron(CA, Cbl / U)
    opts = IrisOptions()
    opts.require_sample_point_is_contained = True
    opts.iteration_limit = o.max_iterations
    opts.termination_threshold = -1.0                        # Drake's absolute volume threshold: off
    opts.relative_termination_threshold = o.termination_threshold
    seeds = [r.seed for r in dec.regions[:DRAKE_MAX_SEEDS]]
    print(f"Drake {_drake_version()} Iris vs uamlit grow_region: {pieces.n} convex pieces, "
          f"corridor domain, seeds of the first {len(seeds)} of {len(dec.regions)} kept regions "
          f"(cap {DRAKE_MAX_SEEDS}, Drake budget {DRAKE_BUDGET_S:g} s); Drake frame: local km")
    dom_area = float(shapely.Polygon(halfspace_vertices(CA, Cbl)).area)

    def drake_region(s_loc):
        """Drake's region from the local-metre seed ``s_loc``: (A, b) in local metres, area, time."""
        s_km = s_loc / U
        opts.starting_ellipse = Hyperellipsoid.MakeHypersphere(o.initial_radius_m / U, s_km)
        t0 = time.perf_counter()
        hp = Iris(obstacles, s_km, domain, opts)
        t = time.perf_counter() - t0
        area = shapely.MultiPoint(VPolytope(hp).vertices().T * U).convex_hull.area
        return hp.A(), U * hp.b(), area, t

    rows, drake_total, failures = [], 0.0, 0
    for i, seed in enumerate(seeds):
        if drake_total > DRAKE_BUDGET_S:
            print(f"  Drake budget of {DRAKE_BUDGET_S:g} s used up after {i} seeds: the rest is skipped")
            break
        t0 = time.perf_counter()
        ours = grow_region(seed, pieces, CA, Cb, o)
        t_ours = time.perf_counter() - t0
        s_loc = np.asarray(seed, float) - origin
        t0 = time.perf_counter()
        try:
            dA, db, d_area, t_drake = drake_region(s_loc)
        except RuntimeError as exc:
            drake_total += time.perf_counter() - t0
            failures += 1
            print(f"  seed {i}: Drake failed: {str(exc).splitlines()[0][:120]}")
            continue
        drake_total += t_drake
        nA, nb = _unit_rows(dA, db)
        oA, ob = ours.A, ours.b - ours.A @ origin
        row = dict(t_ours=t_ours, t_drake=t_drake, a_ours=ours.area_m2, a_drake=d_area,
                   seed_d=float(np.max(nA @ s_loc - nb)), seed_o=float(np.max(oA @ s_loc - ob)),
                   intr_d=max_intrusion_m(dA, db, piece_local, piece_polys, tree),
                   intr_o=max_intrusion_m(oA, ob, piece_local, piece_polys, tree),
                   faces_d=len(db), faces_o=len(ob), whole_domain=False)
        # Drake returns its whole domain when its first polygon already misses the seed (the containment
        # test has no tolerance): this happens for grid seeds lying on the corridor's edge (A s = b up
        # to ~1e-11 m). Re-run those with the seed moved 1 um into the corridor.
        if len(db) == len(CA) and abs(d_area - dom_area) <= 1e-9 * dom_area:
            row["whole_domain"] = True
            slack = CA @ s_loc - Cbl
            inward = -CA[slack > -1e-6].sum(axis=0)
            s2 = s_loc + 1e-6 * inward / np.linalg.norm(inward)
            dA2, db2, d_area2, t2 = drake_region(s2)
            drake_total += t2
            nA2, nb2 = _unit_rows(dA2, db2)
            row.update(a_drake_fix=d_area2, t_drake_fix=t2, seed_d_fix=float(np.max(nA2 @ s_loc - nb2)),
                       intr_d_fix=max_intrusion_m(dA2, db2, piece_local, piece_polys, tree),
                       faces_d_fix=len(db2), edge_slack=float(slack.max()))
            print(f"  seed {i}: Drake returned the whole corridor ({d_area / 1e6:.2f} km^2, intrusion "
                  f"{row['intr_d']:.0f} m): the seed lies on the corridor edge (A s - b = {slack.max():.1e} m); "
                  f"moved 1 um inside: {d_area2 / 1e6:.4f} km^2 vs ours {ours.area_m2 / 1e6:.4f} km^2, "
                  f"intrusion {row['intr_d_fix']:.1e} m")
        rows.append(row)
    if not rows:
        print(f"  no comparison ({failures} Drake failures)")
        return
    col = lambda k, fix=False: np.array([r.get(k + "_fix", r[k]) if fix else r[k] for r in rows])  # noqa: E731
    to, ao = col("t_ours"), col("a_ours")
    n_dom = int(sum(r["whole_domain"] for r in rows))
    print(f"  seeds compared: {len(rows)} (Drake failures: {failures}; Drake returned the whole corridor: {n_dom})")
    for fix in ((False, True) if n_dom else (False,)):
        td, ad = col("t_drake", fix), col("a_drake", fix)
        tag = (f"   [with the {n_dom} edge seed(s) moved 1 um inside for Drake]" if fix
               else "   [seeds as given]" if n_dom else "")
        if tag:
            print(tag)
        print(f"  time: ours {to.sum():.3f} s total (median {1e3 * np.median(to):.1f} ms/region), "
              f"Drake {td.sum():.3f} s total (median {1e3 * np.median(td):.1f} ms/region); "
              f"ratio Drake/ours {td.sum() / to.sum():.1f} (total), {np.median(td / to):.1f} (median per seed)")
        print(f"  region area: median ours {np.median(ao) / 1e6:.4f} km^2, Drake {np.median(ad) / 1e6:.4f} km^2, "
              f"ratio Drake/ours of medians {np.median(ad) / np.median(ao):.4f}; per seed median "
              f"{np.median(ad / ao):.4f} (min {np.min(ad / ao):.4f}, max {np.max(ad / ao):.4f}); "
              f"faces median ours {np.median(col('faces_o')):.0f}, Drake {np.median(col('faces_d', fix)):.0f}")
        sd, idr = col("seed_d", fix), col("intr_d", fix)
        print(f"  sanity, Drake: every region holds its seed: {bool(np.all(sd <= 1e-6))} "
              f"(max A s - b {sd.max():.2e} m); max intrusion into an obstacle piece {idr.max():.2e} m "
              f"(regions intruding > 1 mm: {int((idr > 1e-3).sum())}, > 1 m: {int((idr > 1.0).sum())})")
    print(f"  sanity, ours:  every region holds its seed: {bool(np.all(col('seed_o') <= 1e-6))} "
          f"(max A s - b {col('seed_o').max():.2e} m); max intrusion into an obstacle piece "
          f"{col('intr_o').max():.2e} m")


def main(argv: list[str] | None = None) -> int:
    from uamlit.data.buildings import load_buildings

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
