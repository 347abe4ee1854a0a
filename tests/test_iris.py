"""Tests of IRIS (uamlit.decomposition): exact obstacles, the inscribed-ellipse solver, regions and decompositions."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uamlit.margins import CONTAIN_TOL_M
from uamlit.data.geo import CorridorGeometry
from uamlit.decomposition.decompose import decompose
from uamlit.decomposition.ellipse import mvie, mvie_cvxpy, mvie_refine
from uamlit.decomposition.growth import IrisOptions, grow_region
from uamlit.decomposition.halfspaces import halfspace_polygon
from uamlit.decomposition.pieces import ConvexPieces, convex_pieces
from uamlit.decomposition.sets import Decomposition
from uamlit.params import CorridorOptions
from uamlit.decomposition.regions import Region

#: A rotated corridor at EPSG:32118-like coordinates: 1.8 km long, 600 m wide (+50 m end margins).
CORRIDOR = CorridorGeometry.from_points((300_000.0, 60_000.0), (301_500.0, 61_000.0),
                                        CorridorOptions(half_width_m=300.0, end_margin_m=50.0))
CA, CB = CORRIDOR.halfspaces
SETTINGS = dict(derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# ----------------------------------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------------------------------


def _shape(kind: int, size: float) -> shapely.Polygon:
    """A building planform centred at the origin: box, L, U, holed square (courtyard), T."""
    s = size
    if kind == 0:
        return shapely.box(-s, -0.6 * s, s, 0.6 * s)
    if kind == 1:
        return shapely.Polygon([(-s, -s), (s, -s), (s, -0.2 * s), (-0.2 * s, -0.2 * s), (-0.2 * s, s), (-s, s)])
    if kind == 2:
        return shapely.Polygon([(-s, -s), (s, -s), (s, s), (0.4 * s, s), (0.4 * s, -0.3 * s), (-0.4 * s, -0.3 * s),
                                (-0.4 * s, s), (-s, s)])
    if kind == 3:
        return shapely.box(-s, -s, s, s).difference(shapely.box(-0.6 * s, -0.6 * s, 0.6 * s, 0.6 * s))
    return shapely.Polygon([(-s, 0.4 * s), (-s, s), (s, s), (s, 0.4 * s), (0.25 * s, 0.4 * s), (0.25 * s, -s),
                            (-0.25 * s, -s), (-0.25 * s, 0.4 * s)])


def _field(seed: int, n: int, buffer_m: float = 10.0) -> list[shapely.Polygon]:
    """Random buffered non-convex planforms inside (and across the edges of) the corridor."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        st_ = rng.uniform([-50, -320], [CORRIDOR.length_m + 50, 320])
        xy = CORRIDOR.from_local(st_)
        shape = _shape(int(rng.integers(0, 5)), float(rng.uniform(15, 60)))
        shape = shapely.affinity.rotate(shape, float(rng.uniform(0, 180)), origin=(0, 0))
        shape = shapely.affinity.translate(shape, *xy)
        g = shape.buffer(buffer_m, quad_segs=4)
        out.extend(p for p in shapely.get_parts(g))
    return out


def _free_seeds(obstacles, rng, k):
    union = shapely.union_all(obstacles)
    seeds = []
    while len(seeds) < k:
        st_ = rng.uniform([-50, -300], [CORRIDOR.length_m + 50, 300])
        xy = CORRIDOR.from_local(st_)
        if not union.intersects(shapely.Point(xy)):
            seeds.append(xy)
    return seeds


def _assert_valid_region(reg: Region, obstacles, seed, corridor=CORRIDOR, tol=1e-6):
    V = reg.vertices
    assert len(V) >= 3
    # convex and counter-clockwise: every vertex on the hull's boundary (within rounding; a region can
    # have edges of ~1e-6 m between nearly parallel lines, whose direction is pure rounding)
    P = reg.polygon
    assert P.exterior.is_ccw
    hull = P.convex_hull
    assert hull.area - P.area <= 1e-9 * P.area
    assert max(hull.exterior.distance(shapely.Point(v)) for v in V) <= 1e-6
    assert reg.polygon.is_valid and reg.polygon.area > 0
    # H- and V-descriptions agree: vertices satisfy every row, and every row touches an edge
    assert np.all(V @ reg.A.T <= reg.b + 1e-6)
    np.testing.assert_allclose(np.linalg.norm(reg.A, axis=1), 1.0, atol=1e-6)   # snapped normals: unit to 2**-21
    assert len(reg.b) == len(V)
    assert reg.contains(np.asarray(seed))
    # inside the corridor
    assert reg.polygon.difference(corridor.polygon).area <= 1e-4
    assert np.all(corridor.halfspaces[0] @ V.T <= corridor.halfspaces[1][:, None] + tol)
    # no overlap with any (non-convex, original) obstacle beyond tol
    inner = reg.polygon.buffer(-tol, join_style="mitre")
    for ob in obstacles:
        assert not inner.intersects(ob), "region enters an obstacle"
    # the ellipse lies in the polygon
    reach = np.linalg.norm(reg.A @ reg.C, axis=1) + reg.A @ reg.d
    assert np.all(reach <= reg.b + CONTAIN_TOL_M)   # (the region's rows are snapped: it shrinks by < 0.4 mm)
    assert np.linalg.det(reg.C) > 0


# ----------------------------------------------------------------------------------------------------
# exact convex pieces
# ----------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", range(5))
def test_convex_pieces_are_exact_and_convex(kind):
    poly = shapely.affinity.rotate(_shape(kind, 40.0), 17, origin=(0, 0)).buffer(7.0, quad_segs=4)
    pieces = convex_pieces(poly)
    polys = [shapely.Polygon(p) for p in pieces]
    for P in polys:
        assert P.is_valid
        assert P.exterior.is_ccw
        assert P.convex_hull.area - P.area <= 1e-6
    union = shapely.union_all(polys)
    assert union.symmetric_difference(poly).area <= 1e-6 * poly.area
    assert sum(P.area for P in polys) == pytest.approx(poly.area, rel=1e-9)
    if kind in (0,):
        assert len(pieces) == 1  # a buffered box is convex: one piece, itself
    else:
        assert len(pieces) < len(shapely.get_parts(shapely.constrained_delaunay_triangles(poly)))


def test_pieces_from_polygons_flat_arrays():
    obs = _field(3, 6)
    pcs = ConvexPieces.from_polygons(obs)
    assert pcs.n == len(pcs.start) - 1 == len(pcs.center)
    assert pcs.n_polygons == len(obs)
    total = sum(shapely.Polygon(pcs.piece(k)).area for k in range(pcs.n))
    assert total == pytest.approx(sum(o.area for o in obs), rel=1e-9)
    for k in range(pcs.n):
        seg = np.arange(pcs.start[k], pcs.start[k + 1])
        assert np.array_equal(np.sort(pcs.nxt[seg]), seg)
        d = np.linalg.norm(pcs.piece(k) - (pcs.center[k] + pcs.origin), axis=1)
        assert np.all(d <= pcs.radius[k])


# ----------------------------------------------------------------------------------------------------
# the inscribed-ellipse solver
# ----------------------------------------------------------------------------------------------------


def _random_polygon(rng, m, thin=1.0, offset=(300_000.0, 60_000.0)):
    """m random lines around the origin plus a box, squashed by ``thin`` along y, then shifted."""
    ang = np.sort(rng.uniform(0, 2 * np.pi, m))
    A = np.vstack([np.stack([np.cos(ang), np.sin(ang) * thin], axis=1), [[1, 0], [-1, 0], [0, 1], [0, -1]]])
    b = np.concatenate([rng.uniform(1, 100, m), [120, 120, 120 * thin, 120 * thin]])
    norms = np.linalg.norm(A, axis=1)
    A, b = A / norms[:, None], b / norms
    return A, b + A @ np.asarray(offset)


@settings(max_examples=15, **SETTINGS)
@given(seed=st.integers(0, 10_000), m=st.integers(1, 25), thin=st.sampled_from([1.0, 0.05, 20.0]))
def test_mvie_matches_cvxpy(seed, m, thin):
    rng = np.random.default_rng(seed)
    A, b = _random_polygon(rng, m, thin)
    fast = mvie(A, b, d0=np.array([300_000.0, 60_000.0]))
    ref = mvie_cvxpy(A, b)
    assert fast.area == pytest.approx(ref.area, rel=1e-4)
    np.testing.assert_allclose(fast.d, ref.d, atol=1e-3 * math.sqrt(ref.area))
    # strictly inside
    assert np.all(np.linalg.norm(A @ fast.C, axis=1) + A @ fast.d <= b + 1e-9)
    assert np.all(np.linalg.eigvalsh(fast.C) > 0)


def test_mvie_known_answers():
    # square of side 2: the unit disc; rectangle 4 x 2: ellipse with semi-axes 2 and 1
    A = np.array([[1.0, 0], [-1, 0], [0, 1], [0, -1]])
    r = mvie(A, np.array([1.0, 1, 1, 1]))
    assert r.area == pytest.approx(math.pi, rel=1e-5)
    r = mvie(A, np.array([2.0, 2, 1, 1]) + A @ np.array([5e5, 5e4]))
    assert r.area == pytest.approx(2 * math.pi, rel=1e-5)
    np.testing.assert_allclose(np.sort(np.linalg.eigvalsh(r.C)), [1, 2], rtol=1e-4)
    np.testing.assert_allclose(r.d, [5e5, 5e4], atol=1e-4)
    # equilateral triangle with inradius 1: the incircle is the maximum-area ellipse
    ang = np.deg2rad([90, 210, 330])
    r = mvie(np.stack([np.cos(ang), np.sin(ang)], 1), np.ones(3))
    assert r.area == pytest.approx(math.pi, rel=1e-5)


def test_mvie_start_on_boundary_and_warm_start():
    A = np.array([[1.0, 0], [-1, 0], [0, 1], [0, -1], [1, 1]]) / np.array([1, 1, 1, 1, math.sqrt(2)])[:, None]
    b = np.array([10.0, 10, 1, 1, 5])
    cold = mvie(A, b, d0=np.array([10.0, 0.0]))  # the frame point is on the boundary
    warm = mvie(A, b, C0=0.5 * cold.C, d0=cold.d)
    tiny = mvie(A, b, C0=1e-9 * np.eye(2), d0=np.array([9.999999, 0.0]))
    ref = mvie_cvxpy(A, b)
    for r in (cold, warm, tiny):
        assert r.area == pytest.approx(ref.area, rel=1e-4)


def test_mvie_refine_continues_the_path():
    rng = np.random.default_rng(3)
    A, b = _random_polygon(rng, 12)
    x0 = np.array([300_000.0, 60_000.0])
    loose = mvie(A, b, d0=x0, tol=1e-2)
    fine = mvie_refine(A, b, loose, tol=1e-7)
    ref = mvie(A, b, d0=x0, tol=1e-7)
    assert fine.area == pytest.approx(ref.area, rel=1e-6)
    assert loose.area == pytest.approx(ref.area, rel=2e-2)
    assert fine.t > loose.t
    assert fine.newton_steps < ref.newton_steps + loose.newton_steps
    assert mvie_refine(A, b, fine, tol=1e-3) is fine  # already accurate enough


def test_mvie_rejects_empty_polygon():
    A = np.array([[1.0, 0], [-1, 0], [0, 1], [0, -1]])
    with pytest.raises(ValueError):
        mvie(A, np.array([1.0, -1.0, 1.0, 1.0]))


def test_halfspace_polygon_removes_redundant_rows():
    A = np.array([[1.0, 0], [0, 1], [-1, 0], [0, -1], [1, 0], [math.sqrt(0.5), math.sqrt(0.5)]])
    b = np.array([1.0, 1, 1, 1, 3, math.sqrt(2)])  # row 4 is loose, row 5 touches only the corner (1, 1)
    rows, V = halfspace_polygon(A, b, np.zeros(2))
    assert sorted(rows) == [0, 1, 2, 3]
    assert shapely.Polygon(V).area == pytest.approx(4.0)
    assert shapely.Polygon(V).exterior.is_ccw


# ----------------------------------------------------------------------------------------------------
# single regions
# ----------------------------------------------------------------------------------------------------


@settings(max_examples=15, **SETTINGS)
@given(seed=st.integers(0, 100_000), n=st.integers(0, 14))
def test_regions_on_random_fields(seed, n):
    obstacles = _field(seed, n)
    pieces = ConvexPieces.from_polygons(obstacles, origin=CORRIDOR.start)
    rng = np.random.default_rng(seed + 1)
    opts = IrisOptions()
    seeds = _free_seeds(obstacles, rng, 3)
    # plus seeds hugging obstacles: a boundary point pushed 1e-4 m outwards (kept when free)
    union = shapely.union_all(obstacles) if obstacles else None
    for ob in obstacles[:3]:
        pt = np.asarray(ob.exterior.interpolate(float(rng.uniform(0, 1)), normalized=True).coords[0])
        out = pt - np.asarray(ob.centroid.coords[0])
        xy = pt + 1e-4 * out / np.linalg.norm(out)
        if not union.intersects(shapely.Point(xy)) and CORRIDOR.polygon.contains(shapely.Point(xy)):
            seeds.append(xy)
    for xy in seeds:
        reg = grow_region(xy, pieces, CA, CB, opts)
        _assert_valid_region(reg, obstacles, xy)
        assert 1 <= reg.iterations <= opts.max_iterations


def test_polygons_accepted_directly_and_deterministic():
    obstacles = _field(11, 8)
    xy = _free_seeds(obstacles, np.random.default_rng(0), 1)[0]
    r1 = grow_region(xy, obstacles, CA, CB)
    r2 = grow_region(xy, ConvexPieces.from_polygons(obstacles), CA, CB)
    r3 = grow_region(xy, ConvexPieces.from_polygons(obstacles), CA, CB)
    np.testing.assert_allclose(r1.vertices, r2.vertices, atol=1e-6)
    assert np.array_equal(r2.A, r3.A) and np.array_equal(r2.b, r3.b)


def test_termination_and_monotone_ellipses():
    obstacles = _field(5, 12)
    pieces = ConvexPieces.from_polygons(obstacles, origin=CORRIDOR.start)
    xy = _free_seeds(obstacles, np.random.default_rng(2), 1)[0]
    areas = []
    for k in range(1, 6):
        reg = grow_region(xy, pieces, CA, CB, IrisOptions(max_iterations=k))
        assert reg.iterations <= k
        areas.append(math.pi * np.linalg.det(reg.C))
    assert all(a2 >= a1 * (1 - 1e-4) for a1, a2 in zip(areas, areas[1:]))
    full = grow_region(xy, pieces, CA, CB, IrisOptions(max_iterations=100))
    assert full.iterations < 100  # stops on the 2 % growth rule
    loose = grow_region(xy, pieces, CA, CB, IrisOptions(termination_threshold=0.9, max_iterations=100))
    assert loose.iterations <= full.iterations


def test_empty_corridor_gives_the_corridor():
    xy = CORRIDOR.from_local([300.0, 10.0])
    reg = grow_region(xy, [], CA, CB)
    # the corridor, shrunk by the snap of its rows (< 0.4 mm)
    assert reg.polygon.symmetric_difference(CORRIDOR.polygon).area <= 4e-4 * CORRIDOR.polygon.length
    assert CORRIDOR.polygon.covers(reg.polygon) and len(reg.b) == 4


@pytest.mark.parametrize("gap", [1e-8, 1e-6, 1e-3, 0.5])
def test_seed_hugging_an_obstacle(gap):
    centre = CORRIDOR.from_local([900.0, 0.0])
    box = shapely.box(centre[0] - 40, centre[1] - 40, centre[0] + 40, centre[1] + 40)
    ob = box.buffer(12.0, quad_segs=4)  # rounded corners
    obstacles = [ob, *(_field(21, 6))]
    obstacles = [o for o in obstacles if o is ob or not o.intersects(ob.buffer(5))]
    # next to a flat side and next to a rounded corner
    flat = np.array([centre[0] + 52.0 + gap, centre[1]])
    corner_pt = np.asarray(shapely.get_coordinates(ob.exterior))
    k = int(np.argmax(corner_pt @ np.array([1.0, 1.0])))
    cdir = (corner_pt[k] - centre) / np.linalg.norm(corner_pt[k] - centre)
    corner = corner_pt[k] + gap * cdir
    assert not ob.intersects(shapely.Point(flat)) and not ob.intersects(shapely.Point(corner))
    assert ob.distance(shapely.Point(flat)) <= gap * 1.01
    for xy in (flat, corner):
        reg = grow_region(xy, obstacles, CA, CB)
        _assert_valid_region(reg, obstacles, xy)
        assert reg.area_m2 > 100.0


def test_seed_on_corridor_edge_and_corner():
    obstacles = _field(8, 6)
    for st_ in ([400.0, CORRIDOR.half_width_m], [-CORRIDOR.end_margin_m, 0.0],
                [-CORRIDOR.end_margin_m, -CORRIDOR.half_width_m], [1000.0, -CORRIDOR.half_width_m + 1e-7]):
        xy = CORRIDOR.from_local(st_)
        if any(o.intersects(shapely.Point(xy)) for o in obstacles):
            continue
        reg = grow_region(xy, obstacles, CA, CB)
        _assert_valid_region(reg, obstacles, xy)


def test_seed_in_obstacle_or_outside_corridor_is_rejected():
    centre = CORRIDOR.from_local([900.0, 0.0])
    ob = shapely.box(centre[0] - 40, centre[1] - 40, centre[0] + 40, centre[1] + 40)
    with pytest.raises(ValueError, match="obstacle"):
        grow_region(centre, [ob], CA, CB)
    with pytest.raises(ValueError, match="obstacle"):
        grow_region(np.array([centre[0] + 40, centre[1] + 3]), [ob], CA, CB)  # on its boundary
    with pytest.raises(ValueError, match="corridor"):
        grow_region(CORRIDOR.from_local([100.0, 400.0]), [ob], CA, CB)


def test_non_convex_obstacles_are_used_exactly():
    c = CORRIDOR.from_local([900.0, 0.0])
    # a courtyard building: the courtyard (hole) is free space, a seed in it grows inside it
    ring = shapely.affinity.translate(_shape(3, 100.0), *c)  # hole is 120 m x 120 m
    reg = grow_region(c, [ring], CA, CB)
    _assert_valid_region(reg, [ring], c)
    hole = shapely.Polygon(ring.interiors[0])
    assert reg.polygon.difference(hole).area <= 1e-6
    assert reg.area_m2 >= 0.95 * hole.area  # the hole is a square: IRIS fills it
    # U-shape: a seed inside the notch stays in the notch and fills most of it
    u = shapely.affinity.translate(_shape(2, 100.0), *c)  # notch x in [-40, 40], y in [-30, 100]
    seed = c + np.array([0.0, 20.0])
    reg = grow_region(seed, [u], CA, CB)
    _assert_valid_region(reg, [u], seed)
    assert reg.area_m2 >= 0.5 * 80 * 130
    # L-shape: a seed in the inner corner
    L = shapely.affinity.translate(_shape(1, 100.0), *c)
    seed = c + np.array([10.0, 10.0])
    reg = grow_region(seed, [L], CA, CB)
    _assert_valid_region(reg, [L], seed)
    assert reg.area_m2 > 5000.0
    # a hull approximation would have swallowed every seed above
    for ob, s in ((ring, c), (u, c + np.array([0.0, 20.0])), (L, c + np.array([10.0, 10.0]))):
        assert ob.convex_hull.contains(shapely.Point(s))


# ----------------------------------------------------------------------------------------------------
# decompositions
# ----------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def small_decomposition():
    obstacles = _field(42, 18)
    return obstacles, decompose(obstacles, CORRIDOR, IrisOptions(seed_spacing_m=90.0))


def test_decomposition_report(small_decomposition):
    obstacles, dec = small_decomposition
    n = len(dec.regions)
    assert n > 0
    assert [r.id for r in dec.regions] == list(range(n))
    assert len(dec.region_times_s) == n
    grid = CORRIDOR.seed_grid(90.0)
    assert dec.seeds_tried == len(grid)
    grid_used = dec.seeds_used - dec.gap_seeds
    assert dec.seeds_in_obstacle + dec.seeds_covered + grid_used == dec.seeds_tried
    assert dec.seeds_used == n + dec.regions_discarded
    free = CORRIDOR.polygon.difference(shapely.union_all(obstacles)).area
    assert dec.free_area_m2 == pytest.approx(free, rel=1e-9)
    union = shapely.union_all([r.polygon for r in dec.regions])
    assert dec.coverage == pytest.approx(union.area / free, rel=1e-6)
    assert 0.95 <= dec.coverage <= 1.0 + 1e-9
    assert all(v >= 0 for v in dec.timings.values())
    assert dec.timings["total"] == pytest.approx(dec.prep_s + dec.growth_s + dec.gap_fill_s + dec.filtering_s)
    assert "regions" in dec.summary()


def test_decomposition_regions_valid_and_not_redundant(small_decomposition):
    obstacles, dec = small_decomposition
    for r in dec.regions:
        _assert_valid_region(r, obstacles, r.seed)
    polys = [r.polygon for r in dec.regions]
    for i, ri in enumerate(dec.regions):
        for j, rj in enumerate(dec.regions):
            if i != j:
                assert not np.all(rj.contains(ri.vertices)), f"region {i} inside region {j}"
                if polys[i].intersects(polys[j]):
                    sym = polys[i].symmetric_difference(polys[j]).area
                    assert sym > dec.options.duplicate_tol * max(polys[i].area, polys[j].area)


def test_decomposition_deterministic_and_save_load(small_decomposition, tmp_path):
    obstacles, dec = small_decomposition
    again = decompose(obstacles, CORRIDOR, IrisOptions(seed_spacing_m=90.0))
    assert len(again.regions) == len(dec.regions)
    for a, b in zip(dec.regions, again.regions):
        assert np.array_equal(a.A, b.A) and np.array_equal(a.b, b.b) and np.array_equal(a.vertices, b.vertices)
    path = tmp_path / "regions.json"
    dec.save(path)
    back = Decomposition.load(path)
    assert back.options == dec.options
    assert back.corridor == dec.corridor
    assert back.coverage == pytest.approx(dec.coverage)
    assert back.region_times_s == pytest.approx(dec.region_times_s)
    assert (back.seeds_tried, back.seeds_used, back.gap_seeds) == (dec.seeds_tried, dec.seeds_used, dec.gap_seeds)
    for a, b in zip(dec.regions, back.regions):
        np.testing.assert_array_equal(a.A, b.A)
        np.testing.assert_array_equal(a.vertices, b.vertices)
        np.testing.assert_array_equal(a.C, b.C)


def test_load_rejects_other_region_files(tmp_path):
    from uamlit.decomposition.regions import save_regions

    save_regions([], tmp_path / "r.json", {"kind": "something else"})
    with pytest.raises(ValueError):
        Decomposition.load(tmp_path / "r.json")


def test_gap_filling_reaches_target():
    obstacles = _field(7, 16)
    seeds = CORRIDOR.from_local(np.array([[100.0, 0.0], [900.0, 0.0]]))
    plain = decompose(obstacles, CORRIDOR, IrisOptions(target_coverage=None), seeds=seeds)
    filled = decompose(obstacles, CORRIDOR, IrisOptions(target_coverage=0.9, max_gap_rounds=20), seeds=seeds)
    assert plain.gap_seeds == 0
    assert filled.gap_seeds > 0
    assert filled.coverage >= 0.9
    assert filled.coverage > plain.coverage
    for r in filled.regions:
        _assert_valid_region(r, obstacles, r.seed)


def test_seeds_in_obstacles_are_skipped():
    centre = CORRIDOR.from_local([900.0, 0.0])
    ob = shapely.box(centre[0] - 40, centre[1] - 40, centre[0] + 40, centre[1] + 40)
    seeds = np.array([centre, centre + [40.0, 0.0], CORRIDOR.from_local([100.0, 0.0])])
    dec = decompose([ob], CORRIDOR, IrisOptions(target_coverage=None), seeds=seeds)
    assert dec.seeds_in_obstacle == 2
    assert dec.seeds_used == 1


def test_options_validation():
    with pytest.raises(ValueError):
        IrisOptions(termination_threshold=0)
    with pytest.raises(ValueError):
        IrisOptions(max_iterations=0)
    with pytest.raises(ValueError):
        IrisOptions(seed_spacing_m=-1)
    assert IrisOptions().spacing_m == CorridorOptions().max_seed_spacing_m
    assert IrisOptions(seed_spacing_m=50).spacing_m == 50


# ----------------------------------------------------------------------------------------------------
# real data
# ----------------------------------------------------------------------------------------------------


@pytest.mark.realdata
def test_real_corridor_regression(buildings):
    obstacles_mod = pytest.importorskip("uamlit.data.obstacles", reason="uamlit.data.obstacles is not available yet")
    from uamlit.data.geo import to_planar

    # origin 2 of the paper (Chelsea, Manhattan) to JFK at 165 m: a Manhattan corridor, moderate size
    corridor = CorridorGeometry.from_points(to_planar(40.74383, -73.99838), to_planar(40.63972, -73.77889))
    obs = obstacles_mod.obstacles_at_altitude(buildings, corridor, 165.0)
    polygons = obs.polygons
    assert 40 <= len(polygons) <= 120  # 72 with the shared file of 2026
    dec = decompose(polygons, corridor)
    assert 25 <= len(dec.regions) <= 75  # 42
    assert 0.97 <= dec.coverage <= 1.0  # 0.993
    assert dec.gap_seeds == 0
    tree = shapely.STRtree(polygons)
    for r in dec.regions:
        assert r.contains(r.seed)
        inner = r.polygon.buffer(-1e-6, join_style="mitre")
        assert not any(inner.intersects(polygons[j]) for j in tree.query(inner))
        assert r.polygon.difference(corridor.polygon).area <= 1e-3
