"""Tests of the graph of convex sets planner (uamlit.planning.gcs)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
import shapely.affinity
import shapely.ops
from hypothesis import given, settings
from hypothesis import strategies as st

from uamlit.planning import gcs
from uamlit.planning.gcs import GcsOptions
from uamlit.params import Limits, Wind
from uamlit.decomposition.regions import Region
from uamlit.decomposition.visibility import shortest_path

V = Limits().max_horizontal_speed_ms
NO_WIND = (0.0, 0.0)


# ----------------------------------------------------------------------------------------------------
# Helpers: regions from polygons, a small IRIS-like decomposition, the exact shortest path
# ----------------------------------------------------------------------------------------------------


def region_of(poly: shapely.Polygon, rid: int) -> Region:
    """A ``Region`` for a convex polygon (unit-normal rows, CCW vertices)."""
    return Region.from_convex_polygon(rid, poly)


def greedy_regions(obstacles: list[shapely.Polygon], bounds: shapely.Polygon, seeds: np.ndarray) -> list[Region]:
    """A small IRIS-like decomposition independent of IRIS (``uamlit.decomposition``): from every seed not in an
    obstacle and not in a region grown already, cut off the (convex) obstacles in order of distance by
    the line through their point nearest the seed, normal to the seed direction (IRIS's separating step
    with a point ellipse)."""
    out: list[Region] = []
    union = shapely.union_all(obstacles)
    for s in seeds:
        p = shapely.Point(s)
        if union.intersects(p) or any(r.contains(s) for r in out):
            continue
        poly = bounds
        for ob in sorted(obstacles, key=lambda o: o.distance(p)):
            if poly.intersection(ob).area <= 1e-9:
                continue
            q = np.asarray(shapely.ops.nearest_points(ob, p)[0].coords[0])
            n = (q - s) / np.linalg.norm(q - s)
            t = np.array([-n[1], n[0]])
            big = 1e6
            poly = poly.intersection(shapely.Polygon([q + big * t, q + big * t - big * n,
                                                      q - big * t - big * n, q - big * t]))
        if poly.area > 1.0:
            out.append(region_of(poly, len(out)))
    return out


def visibility_graph_path(obstacles: list[shapely.Polygon], bounds: shapely.Polygon, a, b) -> float:
    """Brute-force reference for small instances: networkx shortest path over the full visibility graph
    of every obstacle vertex in the corridor (no tangency pruning)."""
    import networkx as nx

    free = bounds.difference(shapely.union_all(obstacles))
    verts = [np.asarray(r.coords)[:-1] for g in shapely.get_parts(free) for r in [g.exterior, *g.interiors]]
    pts = np.vstack([np.asarray(a, float), np.asarray(b, float), *verts])
    g = nx.Graph()
    for i in range(len(pts)):
        js = np.arange(i + 1, len(pts))
        lines = shapely.linestrings(np.stack([np.repeat(pts[i][None], len(js), 0), pts[js]], 1))
        for j in js[shapely.covers(free, lines)]:
            g.add_edge(i, int(j), weight=float(np.linalg.norm(pts[j] - pts[i])))
    return float(nx.shortest_path_length(g, 0, 1, weight="weight"))


def check_candidate(graph_regions: list[Region], cand: gcs.Candidate, start, goal, tol: float = 1e-5) -> None:
    """A valid sequence: consecutive regions overlap, no repeats, first contains the start, last the
    goal, and every straight piece lies in one region (both end points in it)."""
    by_id = {r.id: r for r in graph_regions}
    ids = cand.region_ids
    assert len(set(ids)) == len(ids)
    regs = [by_id[i] for i in ids]
    assert regs[0].contains(np.asarray(start), tol) and regs[-1].contains(np.asarray(goal), tol)
    for r1, r2 in zip(regs, regs[1:]):
        assert r1.polygon.intersection(r2.polygon).area > 0
    path = cand.path
    assert path.shape == (len(ids) + 1, 2)
    np.testing.assert_allclose(path[0], start)
    np.testing.assert_allclose(path[-1], goal)
    for k, r in enumerate(regs):
        assert r.contains(path[k], tol) and r.contains(path[k + 1], tol)


def l_rooms() -> list[Region]:
    """Five boxes: two routes (south-east and north-west) around a 500 x 600 m block."""
    boxes = [shapely.box(0, 0, 1000, 200), shapely.box(800, 0, 1000, 1000), shapely.box(800, 800, 2000, 1000),
             shapely.box(0, 0, 300, 1000), shapely.box(0, 800, 1000, 1000)]
    return [region_of(b, 10 + k) for k, b in enumerate(boxes)]


def random_polygon_chain(rng: np.random.Generator, n: int) -> list[Region]:
    """Random convex polygons (hulls of random points) around points of a wiggly line, overlapping."""
    regs = []
    centre = np.zeros(2)
    for k in range(n):
        centre = centre + np.array([300.0, rng.uniform(-150, 150)])
        pts = centre + rng.normal(scale=220.0, size=(8, 2))
        regs.append(region_of(shapely.MultiPoint(pts).convex_hull, k))
    # A few extra polygons joining non-consecutive ones (alternative routes).
    for k in range(n // 2):
        c = centre * rng.uniform(0.1, 0.9) + rng.normal(scale=200, size=2)
        regs.append(region_of(shapely.MultiPoint(c + rng.normal(scale=300.0, size=(8, 2))).convex_hull, n + k))
    return regs


def box_obstacles(rng: np.random.Generator, n_obs: int = 14) -> list[shapely.Polygon]:
    """Random rotated rectangles in a 4 km corridor along the x axis, away from (0, 0) and (4000, 0)."""
    obs: list[shapely.Polygon] = []
    while len(obs) < n_obs:
        c = np.array([rng.uniform(300, 3700), rng.uniform(-450, 450)])
        o = shapely.affinity.rotate(shapely.box(*(c - rng.uniform(40, 160, 2)), *(c + rng.uniform(40, 160, 2))),
                                    rng.uniform(0, 90))
        if o.distance(shapely.Point(0, 0)) > 80 and o.distance(shapely.Point(4000, 0)) > 80:
            obs.append(o)
    return obs


# ----------------------------------------------------------------------------------------------------
# Wind kinematics
# ----------------------------------------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(st.floats(0, 2 * math.pi), st.floats(0, 20), st.floats(0, 2 * math.pi), st.floats(1, 5000))
def test_ground_speed_solves_eq18_and_segment_time_matches(theta, wspeed, wdir, dist):
    u = np.array([math.cos(theta), math.sin(theta)])
    w = wspeed * np.array([math.cos(wdir), math.sin(wdir)])
    vg = float(gcs.ground_speed(u, w, V))
    assert vg > 0
    assert abs(np.linalg.norm(vg * u - w) - V) < 1e-9 * V
    t = float(gcs.segment_time(dist * u, w, V))
    assert t == pytest.approx(dist / vg, rel=1e-10)
    # The cone |delta - W t| <= V t is tight at the least time.
    assert np.linalg.norm(dist * u - w * t) == pytest.approx(V * t, rel=1e-9)


def test_segment_time_no_wind_and_tail_wind():
    assert float(gcs.segment_time([5040.0, 0.0], NO_WIND, V)) == pytest.approx(100.0)
    assert float(gcs.segment_time([5040.0, 0.0], (10.0, 0.0), V)) == pytest.approx(5040 / 60.4)
    assert float(gcs.segment_time([5040.0, 0.0], (-10.0, 0.0), V)) == pytest.approx(5040 / 40.4)
    with pytest.raises(ValueError, match="wind speed"):
        gcs.segment_time([1.0, 0.0], (60.0, 0.0), V)


# ----------------------------------------------------------------------------------------------------
# Graph
# ----------------------------------------------------------------------------------------------------


def test_graph_edges_both_ways_positive_overlap_only():
    regs = [region_of(shapely.box(0, 0, 100, 100), 1), region_of(shapely.box(100, 0, 200, 100), 2),  # touch
            region_of(shapely.box(150, 0, 300, 100), 3), region_of(shapely.box(50, 50, 160, 80), 4)]
    g = gcs.build_graph(regs, (10, 10), (290, 90), NO_WIND, options=GcsOptions(prune_contained=False))
    inner = {(int(u), int(v)) for u, v in g.edges if u < g.n_regions and v < g.n_regions}
    pairs = {(0, 3), (1, 2), (1, 3), (2, 3)}  # 0-1 only touch: no edge
    assert inner == pairs | {(b, a) for a, b in pairs}
    assert g.n_region_edges == 8
    assert g.start_regions == (0,) and g.goal_regions == (2,)
    k = [i for i, (u, v) in enumerate(g.edges) if (u, v) == (1, 2)][0]
    assert g.overlap_m2[k] == pytest.approx(50 * 100)
    # Eq. 18 weights: centroid distance / ground speed (no wind: V).
    assert g.weight_s[k] == pytest.approx(np.linalg.norm(g.centroids[2] - g.centroids[1]) / V)
    nxg = g.to_networkx()
    assert nxg.has_edge("s", 0) and nxg.has_edge(2, "t")


def test_graph_prunes_contained_and_reports_missing_start():
    regs = [region_of(shapely.box(0, 0, 100, 100), 1), region_of(shapely.box(10, 10, 50, 50), 2),
            region_of(shapely.box(90, 0, 200, 100), 3)]
    g = gcs.build_graph(regs, (70, 70), (190, 50), NO_WIND)
    assert g.pruned_ids == (2,) and [r.id for r in g.regions] == [1, 3]
    # A contained region holding the start is kept (containment is up to overlap_tol_m2 of area).
    g = gcs.build_graph(regs, (20, 20), (190, 50), NO_WIND)
    assert g.pruned_ids == () and g.start_regions == (0, 1)
    with pytest.raises(ValueError, match="no region contains the start"):
        gcs.build_graph(regs, (-5, 5), (190, 50), NO_WIND)
    with pytest.raises(ValueError, match="no region contains the goal"):
        gcs.build_graph(regs, (20, 20), (500, 50), NO_WIND)


def test_overlap_fraction_prunes_slivers_but_never_disconnects():
    big = [region_of(shapely.box(0, 0, 1000, 1000), 0), region_of(shapely.box(990, 0, 2000, 1000), 1),
           region_of(shapely.box(500, 0, 1500, 1000), 2)]
    opts = GcsOptions(min_overlap_fraction=0.05)
    g = gcs.build_graph(big, (100, 500), (1900, 500), NO_WIND, options=opts)
    assert g.n_region_edges == 4  # the 10 m sliver between regions 0 and 1 is pruned
    g0 = gcs.build_graph(big, (100, 500), (1900, 500), NO_WIND, options=GcsOptions(min_overlap_fraction=0))
    assert g0.n_region_edges == 6
    # Without region 2 the sliver is the only link: it is kept.
    g1 = gcs.build_graph(big[:2], (100, 500), (1900, 500), NO_WIND, options=opts)
    assert g1.n_region_edges == 2
    far = [big[0], region_of(shapely.box(1100, 0, 2000, 1000), 1)]
    with pytest.raises(ValueError, match="no chain of overlapping regions"):
        gcs.build_graph(far, (100, 500), (1900, 500), NO_WIND)


def test_overlaps_too_thin_for_the_ocp_are_not_edges_and_a_narrow_passage_is_named():
    # two rooms whose overlap is 4 m wide: the OCP keeps 2 m inside each region, so it holds no 2.5 m disc
    a, b = region_of(shapely.box(0, 0, 1000, 1000), 0), region_of(shapely.box(996, 0, 2000, 1000), 1)
    with pytest.raises(gcs.NarrowPassageError, match="narrower than 5 m: the widest is 4.0 m wide") as e:
        gcs.build_graph([a, b], (100, 500), (1900, 500), NO_WIND)
    assert e.value.width_m == pytest.approx(4.0, abs=1e-6) and e.value.needed_m == 5.0
    assert 996 - 1e-6 <= e.value.xy[0] <= 1000 + 1e-6 and 0 <= e.value.xy[1] <= 1000
    # a third room overlapping both widely: the thin edge is dropped, the graph joins through the room
    c = region_of(shapely.box(900, 0, 1100, 1000), 2)
    assert gcs.build_graph([a, b, c], (100, 500), (1900, 500), NO_WIND).n_region_edges == 4
    g0 = gcs.build_graph([a, b, c], (100, 500), (1900, 500), NO_WIND, options=GcsOptions(min_overlap_radius_m=0, min_overlap_fraction=0))
    assert g0.n_region_edges == 6
    # 5.2 m holds the disc: joined
    wide = region_of(shapely.box(994.8, 0, 2000, 1000), 1)
    assert gcs.build_graph([a, wide], (100, 500), (1900, 500), NO_WIND).n_region_edges == 2


def test_several_start_and_goal_regions_use_virtual_source_and_sink():
    regs = [region_of(shapely.box(0, 0, 100, 100), 1), region_of(shapely.box(0, 50, 100, 300), 2),
            region_of(shapely.box(0, 250, 100, 400), 3), region_of(shapely.box(0, 280, 100, 500), 4)]
    res = gcs.find_candidates(regs, (50, 75), (50, 290), NO_WIND)
    g = gcs.build_graph(regs, (50, 75), (50, 290), NO_WIND)
    assert g.start_regions == (0, 1) and g.goal_regions == (1, 2, 3)
    assert res.best.region_ids == (2,)  # both points in region 2: a straight flight
    assert res.best_time_s == pytest.approx(215 / V)
    assert res.relaxation_value_s == pytest.approx(215 / V, rel=1e-6)


# ----------------------------------------------------------------------------------------------------
# Relaxation and candidates
# ----------------------------------------------------------------------------------------------------


def test_transition_points_lie_in_both_regions():
    # Two boxes meeting at a corner overlap; going straight would cut the (empty) corner square.
    regs = [region_of(shapely.box(0, 0, 1000, 100), 0), region_of(shapely.box(900, 0, 1000, 1000), 1)]
    res = gcs.find_candidates(regs, (50, 50), (950, 950), NO_WIND)
    p = res.best.path
    assert res.best.region_ids == (0, 1)
    assert regs[0].contains(p[1], 1e-5) and regs[1].contains(p[1], 1e-5)
    exact = math.dist((50, 50), (900, 100)) + math.dist((900, 100), (950, 950))
    assert res.best.length_m == pytest.approx(exact, rel=1e-5)
    # The relaxation is tight on a single route and agrees with the fixed-sequence program.
    assert res.relaxation_value_s == pytest.approx(res.best_time_s, rel=1e-5)
    assert res.best_min_flow == pytest.approx(1.0, abs=1e-5)


@pytest.mark.parametrize("cost_model", ["exact", "constant"])
def test_candidates_valid_ranked_and_reproducible(cost_model):
    regs = l_rooms()
    opts = GcsOptions(cost_model=cost_model, n_random_walks=30, seed=3)
    res = gcs.find_candidates(regs, (50, 50), (1900, 900), Wind(), options=opts)
    assert res.n_vertices == 5 and res.n_edges == 2 * 6
    times = [c.time_s for c in res.candidates]
    assert all(b >= a - 1e-6 for a, b in zip(times, times[1:]))  # ties within 1 us: shorter first
    assert [c.rank for c in res.candidates] == list(range(len(times)))
    assert len({c.region_ids for c in res.candidates}) == len(times) <= opts.max_candidates
    for c in res.candidates:
        check_candidate(regs, c, (50, 50), (1900, 900))
        assert c.time_s == pytest.approx(float(np.sum(gcs.segment_time(np.diff(c.path, axis=0), Wind().vector, V))))
    assert res.best.region_ids == (10, 11, 12)
    again = gcs.find_candidates(regs, (50, 50), (1900, 900), Wind(), options=opts)
    assert [c.region_ids for c in again.candidates] == [c.region_ids for c in res.candidates]
    if cost_model == "exact":
        assert res.relaxation_value_s <= res.best_time_s * (1 + 1e-6)


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 10_000))
def test_random_chains_lower_bound_and_valid(seed):
    rng = np.random.default_rng(seed)
    regs = random_polygon_chain(rng, 7)
    start = regs[0].vertices.mean(axis=0)
    goal = regs[6].vertices.mean(axis=0)
    try:
        res = gcs.find_candidates(regs, start, goal, Wind(), options=GcsOptions(n_random_walks=20, seed=seed))
    except (ValueError, RuntimeError):
        return  # the random polygons do not connect start and goal
    assert res.relaxation_value_s <= res.best_time_s * (1 + 1e-5)
    # T is convex and positively homogeneous, hence subadditive: no path beats the straight line.
    assert res.best_time_s >= float(gcs.segment_time(goal - start, Wind().vector, V)) * (1 - 1e-9)
    assert 0 < res.best_flow_product <= res.best_min_flow <= 1
    for c in res.candidates:
        check_candidate(list(regs), c, start, goal)


def test_wind_changes_time_as_expected():
    regs = [region_of(shapely.box(0, -50, 5100, 50), 0)]
    tail = gcs.find_candidates(regs, (0, 0), (5040, 0), (10.0, 0.0)).best_time_s
    head = gcs.find_candidates(regs, (0, 0), (5040, 0), (-10.0, 0.0)).best_time_s
    assert tail == pytest.approx(5040 / 60.4) and head == pytest.approx(5040 / 40.4)


def test_sequence_times_single_and_batched():
    regs = l_rooms()
    times, paths = gcs.sequence_times(regs, [[0, 1, 2], [3, 4, 1, 2], [3, 4, 2]], (50, 50), (1900, 900), NO_WIND)
    solo = [gcs.sequence_times(regs, [s], (50, 50), (1900, 900), NO_WIND)[0][0]
            for s in ([0, 1, 2], [3, 4, 1, 2], [3, 4, 2])]
    np.testing.assert_allclose(times, solo, rtol=1e-6)
    exact = (math.dist((50, 50), (800, 200)) + math.dist((800, 200), (1000, 800))
             + math.dist((1000, 800), (1900, 900))) / V
    assert times[0] == pytest.approx(exact, rel=1e-6)
    assert times[1] == pytest.approx(times[2], rel=1e-6)


def test_save_load_roundtrip(tmp_path):
    res = gcs.find_candidates(l_rooms(), (50, 50), (1900, 900))
    path = tmp_path / "gcs.json"
    res.save(path)
    back = gcs.GcsResult.load(path)
    assert back.to_dict() == res.to_dict()
    assert back.best.region_ids == res.best.region_ids
    np.testing.assert_array_equal(back.best.path, res.best.path)
    assert back.options == res.options and back.timings == res.timings


def test_constant_cost_model_edge_weights():
    regs = l_rooms()
    g = gcs.build_graph(regs, (50, 50), (1900, 900), Wind())
    inner = (g.edges[:, 0] < g.n_regions) & (g.edges[:, 1] < g.n_regions)
    c = g.centroids
    vec = c[g.edges[inner, 1]] - c[g.edges[inner, 0]]
    np.testing.assert_allclose(g.direction[inner], vec / np.linalg.norm(vec, axis=1)[:, None])
    np.testing.assert_allclose(g.ground_speed_ms, gcs.ground_speed(g.direction, Wind().vector, V))
    np.testing.assert_allclose(g.weight_s[inner], np.linalg.norm(vec, axis=1) / g.ground_speed_ms[inner])
    # Going north (with the 4.9 m/s northward wind) is faster than going south.
    up = gcs.ground_speed([0.0, 1.0], Wind().vector, V)
    down = gcs.ground_speed([0.0, -1.0], Wind().vector, V)
    assert up > V > down


def test_options_validated():
    with pytest.raises(ValueError, match="cost model"):
        GcsOptions(cost_model="fast")  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        GcsOptions(max_candidates=0)


# ----------------------------------------------------------------------------------------------------
# Cross-check of the relaxation against gcsopt (independent implementation)
# ----------------------------------------------------------------------------------------------------


def gcsopt_relaxation(regs: list[Region], start, goal) -> float:
    """The same relaxation in gcsopt: one point per vertex (where the path enters the region), edge
    cost |x_head - x_tail| / V, edge constraint "head point in the tail region" (the transition point
    lies in both regions), virtual source and sink vertices fixed at the start and the goal."""
    import cvxpy as cp
    gcsopt = pytest.importorskip("gcsopt")

    g = gcsopt.GraphOfConvexSets()
    vs = []
    for r in regs:
        v = g.add_vertex(r.id)
        x = v.add_variable(2)
        v.add_constraint(r.A @ x <= r.b)
        vs.append((v, x, r))
    s = g.add_vertex("s")
    xs = s.add_variable(2)
    s.add_constraint(xs == np.asarray(start, float))
    t = g.add_vertex("t")
    xt = t.add_variable(2)
    t.add_constraint(xt == np.asarray(goal, float))
    for v, x, r in vs:
        if r.contains(np.asarray(start, float)):
            e = g.add_edge(s, v)
            e.add_constraint(x == xs)
        if r.contains(np.asarray(goal, float)):
            e = g.add_edge(v, t)
            e.add_cost(cp.norm2(xt - x) / V)
    for i, (v, x, r) in enumerate(vs):
        for j, (w, xw, q) in enumerate(vs):
            if i != j and r.polygon.intersection(q.polygon).area > 1.0:
                e = g.add_edge(v, w)
                e.add_cost(cp.norm2(xw - x) / V)
                e.add_constraint(r.A @ xw <= r.b)
    g.solve_shortest_path(s, t, binary=False, solver="CLARABEL")
    return float(g.value)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_relaxation_matches_gcsopt(seed):
    rng = np.random.default_rng(seed)
    regs = random_polygon_chain(rng, 6)
    start = regs[0].vertices.mean(axis=0)
    goal = regs[5].vertices.mean(axis=0)
    opts = GcsOptions(prune_contained=False)
    try:
        graph = gcs.build_graph(regs, start, goal, NO_WIND, options=opts)
        ours = gcs.solve_relaxation(graph, opts).value_s
    except (ValueError, RuntimeError):
        pytest.skip("random instance not connected")
    theirs = gcsopt_relaxation(regs, start, goal)
    assert ours == pytest.approx(theirs, rel=1e-4)


def test_relaxation_matches_gcsopt_two_routes():
    regs = l_rooms()
    ours = gcs.solve_relaxation(gcs.build_graph(regs, (50, 50), (1900, 900), NO_WIND)).value_s
    assert ours == pytest.approx(gcsopt_relaxation(regs, (50, 50), (1900, 900)), rel=1e-4)


# ----------------------------------------------------------------------------------------------------
# Validation against the exact shortest path
# ----------------------------------------------------------------------------------------------------


def test_shortest_path_with_bounds_matches_brute_force_visibility_graph():
    rng = np.random.default_rng(11)
    obs = box_obstacles(rng, 6)
    bounds = shapely.box(-100, -600, 4100, 600)
    exact = visibility_graph_path(obs, bounds, (0, 0), (4000, 0))
    sp = shortest_path(obs, (0, 0), (4000, 0), bounds=bounds)
    assert sp.length_m == pytest.approx(exact, rel=1e-9) and exact > 4000
    assert bounds.difference(shapely.union_all(obs)).buffer(1e-6).covers(shapely.LineString(sp.path))


def _check_near_shortest(regions, obstacles, bounds, start, goal) -> gcs.GcsResult:
    res = gcs.find_candidates(regions, start, goal, NO_WIND)
    exact = shortest_path(obstacles, start, goal, bounds=bounds).length_m
    union = shapely.union_all(obstacles)
    for c in res.candidates:
        check_candidate(list(regions), c, start, goal)
        assert not shapely.LineString(c.path).crosses(union.buffer(-1e-3))
    assert res.best.length_m >= exact * (1 - 1e-6)  # the regions are obstacle-free
    assert res.best.length_m <= exact * 1.02
    assert res.relaxation_value_s * V <= exact * (1 + 1e-6)  # no wind: the relaxation is a lower bound
    return res


def test_best_candidate_near_exact_shortest_path_synthetic():
    """No wind: the best candidate's length is within 2 % of the exact obstacle-free shortest path
    (greedy IRIS-like regions over random rectangles; seeds every 100 m)."""
    obs = box_obstacles(np.random.default_rng(7))
    bounds = shapely.box(-100, -600, 4100, 600)
    xs, ys = np.meshgrid(np.linspace(-100, 4100, 43), np.linspace(-600, 600, 13))
    seeds = np.vstack([[0.0, 0.0], [4000.0, 0.0], np.stack([xs.ravel(), ys.ravel()], 1)])
    regions = greedy_regions(obs, bounds, seeds)
    res = _check_near_shortest(regions, obs, bounds, np.zeros(2), np.array([4000.0, 0.0]))
    assert res.best.length_m > 4000.0


def test_best_candidate_near_exact_shortest_path_synthetic_iris():
    """The same with IRIS regions (:func:`uamlit.decomposition.decompose.decompose`) over the random rectangles."""
    from uamlit.data.geo import CorridorGeometry
    from uamlit.decomposition.decompose import decompose
    from uamlit.params import CorridorOptions

    obs = box_obstacles(np.random.default_rng(7))
    corridor = CorridorGeometry.from_points((0.0, 0.0), (4000.0, 0.0), CorridorOptions(half_width_m=600.0))
    dec = decompose(obs, corridor)
    _check_near_shortest(dec.regions, obs, corridor.polygon, np.zeros(2), np.array([4000.0, 0.0]))


@pytest.mark.realdata
def test_best_candidate_near_exact_shortest_path_real_corridor(buildings):
    """The same on a real corridor: scenario origin 3 (Upper West Side) to JFK at 136 m, IRIS regions
    over the buffered buildings, half-width 1000 m."""
    from uamlit.data.geo import CorridorGeometry, to_planar
    from uamlit.data.obstacles import obstacles_at_altitude
    from uamlit.decomposition.decompose import decompose

    s = np.array(to_planar(40.79436, -73.96227)).ravel()
    g = np.array(to_planar(40.63972, -73.77889)).ravel()
    corridor = CorridorGeometry.from_points(s, g)
    obs = obstacles_at_altitude(buildings, corridor, 136.0)
    assert obs.count > 50
    dec = decompose(obs.polygons, corridor)
    _check_near_shortest(dec.regions, obs.polygons, corridor.polygon, s, g)
