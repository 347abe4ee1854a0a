import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import dijkstra

from uamlit.decomposition.visibility import shortest_path


def _brute_force(polys, start, goal):
    """Full visibility graph over every vertex, no pruning: the reference."""
    nodes = [start, goal] + [v for p in polys for v in np.asarray(p.exterior.coords)[:-1]]
    nodes = np.asarray(nodes, float)
    shrunk = shapely.union_all([p.buffer(-1e-6) for p in polys])
    n = len(nodes)
    w = np.full((n, n), np.inf)
    for i in range(n):
        for j in range(i + 1, n):
            seg = shapely.LineString([nodes[i], nodes[j]])
            if not seg.intersects(shrunk):
                w[i, j] = w[j, i] = np.hypot(*(nodes[j] - nodes[i]))
    w[~np.isfinite(w)] = 0
    return dijkstra(w, indices=0)[1]


@st.composite
def fields(draw):
    rng = np.random.default_rng(draw(st.integers(0, 10_000)))
    polys = []
    for _ in range(draw(st.integers(1, 6))):
        cx, cy = rng.uniform(100, 900), rng.uniform(-200, 200)
        kind = rng.integers(3)
        w, h = rng.uniform(20, 120), rng.uniform(20, 160)
        if kind == 0:
            p = shapely.box(cx - w, cy - h, cx + w, cy + h)
        elif kind == 1:  # an L shape (not convex)
            p = shapely.box(cx - w, cy - h, cx + w, cy + h).difference(shapely.box(cx, cy, cx + w + 1, cy + h + 1))
        else:
            p = shapely.Point(cx, cy).buffer(w, quad_segs=3)
        polys.append(p)
    union = shapely.union_all(polys)
    polys = list(getattr(union, "geoms", [union]))
    return [p for p in polys if p.geom_type == "Polygon" and not p.interiors]


@settings(max_examples=30, deadline=None, derandomize=True)
@given(fields())
def test_matches_brute_force_visibility_graph(polys):
    start, goal = np.array([0.0, 1.0]), np.array([1000.0, -1.0])
    if any(p.buffer(-1e-6).contains(shapely.Point(x)) for p in polys for x in (start, goal)):
        return
    sp = shortest_path(polys, start, goal)
    assert sp.length_m == pytest.approx(_brute_force(polys, start, goal), rel=1e-9)
    assert sp.length_m >= np.hypot(*(goal - start)) - 1e-9
    line = shapely.LineString(sp.path)
    assert not line.intersects(shapely.union_all([p.buffer(-1e-5) for p in polys]))


def test_straight_line_when_free_and_detour_when_blocked():
    assert shortest_path([], (0, 0), (10, 0)).length_m == pytest.approx(10)
    wall = shapely.box(4, -3, 6, 3)
    sp = shortest_path([wall], (0, 0), (10, 0))
    assert sp.length_m == pytest.approx(2 * np.hypot(4, 3) + 2)
    with pytest.raises(ValueError, match="inside obstacle"):
        shortest_path([wall], (5, 0), (10, 0))


def _brute_force_cost(polys, start, goal, cost):
    """Full directed visibility graph over every vertex with edge weights ``cost(displacement)``."""
    nodes = np.asarray([start, goal] + [v for p in polys for v in np.asarray(p.exterior.coords)[:-1]], float)
    shrunk = shapely.union_all([p.buffer(-1e-6) for p in polys])
    n = len(nodes)
    w = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            if i != j and not shapely.LineString([nodes[i], nodes[j]]).intersects(shrunk):
                w[i, j] = cost((nodes[j] - nodes[i])[None])[0]
    return dijkstra(w, indices=0)[1]


@settings(max_examples=15, deadline=None, derandomize=True)
@given(fields(), st.floats(-20.0, 20.0), st.floats(-20.0, 20.0))
def test_travel_time_in_wind_matches_brute_force(polys, we, wn):
    """With travel-time weights (a gauge, directed: up- and down-wind differ) the lazy tangent graph
    still finds the least-time path among the obstacles."""
    from uamlit.planning.gcs import segment_time

    start, goal = np.array([0.0, 1.0]), np.array([1000.0, -1.0])
    if any(p.buffer(-1e-6).contains(shapely.Point(x)) for p in polys for x in (start, goal)):
        return
    wind = np.array([we, wn])
    cost = lambda d: segment_time(d, wind, 50.4)  # noqa: E731
    sp = shortest_path(polys, start, goal, edge_cost=cost)
    assert sp.cost == pytest.approx(_brute_force_cost(polys, start, goal, cost), rel=1e-9)
    assert sp.cost >= float(segment_time(goal - start, wind, 50.4)) - 1e-9
    assert shortest_path(polys, start, goal).cost == pytest.approx(shortest_path(polys, start, goal).length_m)


@st.composite
def crowds(draw):
    """Up to 14 overlapping obstacles, not merged: the union of the active ones, and so the ring
    neighbours of its vertices, changes from one lazy iteration to the next."""
    rng = np.random.default_rng(draw(st.integers(0, 10_000)))
    polys = []
    for _ in range(draw(st.integers(2, 14))):
        cx, cy = rng.uniform(50, 950), rng.uniform(-250, 250)
        w, h = rng.uniform(10, 90), rng.uniform(10, 120)
        if rng.integers(2):
            polys.append(shapely.box(cx - w, cy - h, cx + w, cy + h))
        else:
            polys.append(shapely.Point(cx, cy).buffer(w, quad_segs=2))
    return polys


@settings(max_examples=40, deadline=None, derandomize=True)
@given(crowds(), st.floats(-20.0, 20.0), st.floats(-20.0, 20.0))
def test_the_free_edges_kept_between_iterations_give_the_same_path(polys, we, wn):
    """Keeping the free edges from one lazy iteration to the next (the default) finds the path that testing
    every pair against every active obstacle at every iteration finds: the same polyline, bit for bit."""
    from uamlit.planning.gcs import segment_time

    start, goal = np.array([0.0, 1.0]), np.array([1000.0, -1.0])
    if any(p.buffer(-1e-6).contains(shapely.Point(x)) for p in polys for x in (start, goal)):
        return
    cost = lambda d: segment_time(d, np.array([we, wn]), 50.4)  # noqa: E731
    try:
        full = shortest_path(polys, start, goal, edge_cost=cost, reuse_edges=False)
    except ValueError as exc:                   # start and goal not connected: both say so
        with pytest.raises(ValueError, match=str(exc)):
            shortest_path(polys, start, goal, edge_cost=cost)
        return
    kept = shortest_path(polys, start, goal, edge_cost=cost)
    assert kept.path.tobytes() == full.path.tobytes()
    assert (kept.length_m, kept.cost, kept.iterations, kept.n_active_obstacles) == \
           (full.length_m, full.cost, full.iterations, full.n_active_obstacles)
