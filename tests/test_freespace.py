"""Tests of uamlit.data.freespace and of the endpoint handling of the decomposition: a free endpoint always
lies in a region, regions are joined along the free space, enclosed endpoints fail with one clear line."""

from __future__ import annotations

import re

import geopandas as gpd
import numpy as np
import pytest
import shapely

from uamlit.planning import gcs
from uamlit.data.freespace import channel_path, check_endpoints, format_latlon, format_xy, free_space
from uamlit.data.geo import CorridorGeometry, to_latlon, to_planar
from uamlit.decomposition.decompose import decompose, endpoints_joined
from uamlit.decomposition.growth import IrisOptions
from uamlit.data.obstacles import ObstacleSet
from uamlit.params import CorridorOptions, Params
from uamlit.pipeline import PlanningError, Prepared, decompose_regions, prepare
from uamlit.data.scenarios import Scenario

FAST = gcs.GcsOptions(n_random_walks=20)


def _prepared(obstacles: list[shapely.Polygon], corridor: CorridorGeometry) -> Prepared:
    gdf = gpd.GeoDataFrame({"id": [f"b{i}" for i in range(len(obstacles))], "top_amsl_m": 200.0, "source": "test"},
                           geometry=obstacles, crs="EPSG:32118")
    lat, lon = to_latlon(*corridor.start)
    glat, glon = to_latlon(*corridor.goal)
    sc = Scenario(float(lat), float(lon), 136.0, 10.0, float(glat), float(glon))
    return Prepared(sc, Params(), corridor, ObstacleSet(136.0, corridor, gdf), None)


def _pocket_field(start: np.ndarray) -> list[shapely.Polygon]:
    """A courtyard of buildings (already buffered) around ``start``: a free 90 m x 120 m rectangle with the
    start 30-60 m from its walls, placed between the grid seeds, open to the east through a 25 m gap near
    its north-east corner, so that no convex region holding the start reaches outside; blocks further on."""
    x, y = start
    ring = shapely.box(x - 130, y - 130, x + 100, y + 130).difference(shapely.box(x - 60, y - 60, x + 30, y + 60))
    ring = ring.difference(shapely.box(x + 20, y + 30, x + 110, y + 55))
    blocks = [shapely.box(x + 400 + 300 * k, y - 250, x + 550 + 300 * k, y - 60) for k in range(5)]
    return [*shapely.get_parts(ring), *blocks]


def test_free_start_between_grid_seeds_is_covered_and_planned():
    """Like Hudson Yards: the start is free, 60 m from buildings, in a pocket no grid seed falls in; the
    grid regions alone leave it out (coverage is high, so no gap seed goes there either)."""
    start = np.array([300_000.0, 65_000.0])
    corridor = CorridorGeometry.from_points(start, start + [2500.0, 0.0], CorridorOptions(half_width_m=400.0))
    obs = _pocket_field(start)
    grid = corridor.seed_grid(141.0)
    assert not shapely.box(*(start - 60), *(start + [30, 60])).contains(shapely.points(grid)).any()
    grid_only = decompose(obs, corridor, IrisOptions(seed_spacing_m=141.0))
    assert not any(r.contains(start) for r in grid_only.regions)  # the failure this guards against

    dec = decompose_regions(_prepared(obs, corridor))
    assert any(r.contains(start) for r in dec.regions)
    assert dec.endpoints_connected and dec.priority_seeds == 2
    res = gcs.find_candidates(dec.regions, corridor.start, corridor.goal, (0.0, 0.0), options=FAST)
    assert res.candidates and res.best_time_s > 0


def test_seed_hugging_an_obstacle_gets_a_region():
    corridor = CorridorGeometry.from_points((0.0, 0.0), (1000.0, 0.0), CorridorOptions(half_width_m=200.0))
    wall = shapely.box(-50, 1e-3, 1100, 500)  # the start is 1 mm below it
    dec = decompose([wall], corridor, priority_seeds=[corridor.start, corridor.goal])
    assert any(r.contains(np.array(corridor.start)) for r in dec.regions)
    assert dec.endpoints_connected


def _slot_field(x0: float) -> list[shapely.Polygon]:
    """A 30 m wall across the corridor with a 6 m slot 157 m left of the centre line."""
    return [shapely.box(x0, -1000, x0 + 30, -160), shapely.box(x0, -154, x0 + 30, 1000)]


def test_narrow_passage_joined_by_seeding_along_the_free_space():
    corridor = CorridorGeometry.from_points((0.0, 0.0), (2000.0, 0.0), CorridorOptions(half_width_m=400.0))
    obs = _slot_field(1010.0)
    grid_only = decompose(obs, corridor, IrisOptions(seed_spacing_m=141.0))
    assert not endpoints_joined(grid_only.regions, (100.0, 0.0), (1900.0, 0.0))
    dec = decompose(obs, corridor, IrisOptions(seed_spacing_m=141.0), priority_seeds=[corridor.start, corridor.goal])
    assert dec.endpoints_connected and dec.path_seeds > 0
    res = gcs.find_candidates(dec.regions, corridor.start, corridor.goal, (0.0, 0.0), options=FAST)
    assert res.candidates


def test_channel_path_stays_free_and_reports_disconnection():
    corridor = CorridorGeometry.from_points((0.0, 0.0), (2000.0, 0.0), CorridorOptions(half_width_m=400.0))
    obs = _slot_field(1010.0)
    free = free_space(obs, corridor.polygon)
    path = channel_path(free, corridor.start, corridor.goal)
    assert path is not None
    line = shapely.LineString(path)
    assert free.buffer(1e-6).covers(line)
    closed = free_space([*obs, shapely.box(1000, -170, 1050, -140)], corridor.polygon)
    assert channel_path(closed, corridor.start, corridor.goal) is None


# ----------------------------------------------------------------------------------------------------
# enclosed endpoints: one clear line from prepare()
# ----------------------------------------------------------------------------------------------------


def _buildings(origin_lat: float, origin_lon: float, dest_lat: float, dest_lon: float) -> gpd.GeoDataFrame:
    """A courtyard building (top 150 m) whose 25 m buffer encloses the origin in a free 170 m square,
    plus low buildings that make the data cover both end points."""
    x, y = (float(v) for v in to_planar(origin_lat, origin_lon))
    gx, gy = (float(v) for v in to_planar(dest_lat, dest_lon))
    court = shapely.box(x - 160, y - 160, x + 160, y + 160).difference(shapely.box(x - 110, y - 110, x + 110, y + 110))
    low = [shapely.box(px - 10, py - 10, px + 10, py + 10) for px, py in ((x - 500, y + 500), (gx + 500, gy - 500))]
    return gpd.GeoDataFrame({"id": ["court", "low0", "low1"], "top_amsl_m": [150.0, 10.0, 10.0],
                             "source": "test"}, geometry=[court, *low], crs="EPSG:32118").to_crs("EPSG:4326")


def test_enclosed_origin_gets_one_clear_line():
    sc = Scenario(40.75, -73.99, 136.0, 10.0, 40.735, -73.97)
    b = _buildings(sc.origin_lat, sc.origin_lon, sc.dest_lat, sc.dest_lon)
    with pytest.raises(PlanningError) as exc:
        prepare(sc, b)
    msg = str(exc.value)
    assert re.fullmatch(r"the origin 40\.75000,-73\.99000 is enclosed by buildings at 136 m \(a free pocket of "
                        r"28,(899|900|901) m²\); the lowest cruise altitude that frees it is 200 m", msg), msg
    assert "np." not in msg and "\n" not in msg
    prepare(Scenario(40.75, -73.99, 200.0, 10.0, 40.735, -73.97), b)  # freed there, as said


def test_no_freeing_altitude_and_narrow_passage_messages():
    sc = Scenario(40.75, -73.99, 1100.0, 10.0, 40.735, -73.97)
    b = _buildings(sc.origin_lat, sc.origin_lon, sc.dest_lat, sc.dest_lon)
    b.loc[b["id"] == "court", "top_amsl_m"] = 1200.0
    with pytest.raises(PlanningError, match=r"no cruise altitude up to 1225 m frees it$"):
        prepare(sc, b)
    # a 0.6 m slot in the exact free space that the polygonal buffers (25.49 m at their corners) close
    x, y = (float(v) for v in to_planar(sc.origin_lat, sc.origin_lon))
    cut = shapely.box(x + 100, y - 25.3, x + 170, y + 25.3)
    b2 = b.to_crs("EPSG:32118")
    b2.loc[b2["id"] == "court", "geometry"] = b2.loc[b2["id"] == "court", "geometry"].difference(cut)
    b2.loc[b2["id"] == "court", "top_amsl_m"] = 150.0
    with pytest.raises(PlanningError) as exc:
        prepare(Scenario(40.75, -73.99, 136.0, 10.0, 40.735, -73.97), b2.to_crs("EPSG:4326"))
    assert re.search(r"joined at 136 m only through a passage 0\.\d\d m wide", str(exc.value)), str(exc.value)


def test_formatting():
    assert format_xy(np.array([299814.2156851711, 65176.57828773252])) == "(299814 E, 65177 N)"
    x, y = to_planar(40.7536, -74.0022)
    assert format_latlon((float(x), float(y))) == "40.75360,-74.00220"


def test_check_endpoints_ok_on_open_corridor():
    corridor = CorridorGeometry.from_points((0.0, 0.0), (2000.0, 0.0), CorridorOptions(half_width_m=400.0))
    rep = check_endpoints(_prepared(_slot_field(1010.0), corridor).obstacles)
    assert rep.ok and rep.message is None


# ----------------------------------------------------------------------------------------------------
# real data
# ----------------------------------------------------------------------------------------------------


@pytest.mark.realdata
def test_hudson_yards_to_jfk_at_136(buildings):
    """IRIS's regions join Hudson Yards to the route only through a sliver about 3 m wide, which the OCP
    (2 m inside every region) cannot pass; the bridge rectangles along the free space's wide path join it."""
    pr = prepare(Scenario(40.7536, -74.0022, 136.0, 10.0), buildings)
    dec = decompose_regions(pr)
    assert any(r.contains(pr.start_xy) for r in dec.regions) and dec.endpoints_connected
    res = gcs.find_candidates(dec.regions, pr.start_xy, pr.goal_xy, pr.wind_grid, pr.params.limits, FAST)
    assert res.candidates


@pytest.mark.realdata
def test_columbus_circle_at_136_is_cut_off_with_a_freeing_altitude(buildings):
    """Closed at 136 m by buildings and the 1 km corridor's edge (a corridor 2 km wider joins it)."""
    with pytest.raises(PlanningError) as exc:
        prepare(Scenario(40.7681, -73.9819, 136.0, 10.0), buildings)
    msg = str(exc.value)
    assert "np." not in msg and "\n" not in msg
    assert re.match(r"the origin 40\.76810,-73\.98190 is (enclosed by buildings|cut off from the destination) at "
                    r"136 m", msg), msg
    h = int(re.search(r"the lowest cruise altitude that frees it is (\d+) m$", msg).group(1))
    assert h > 136
    prepare(Scenario(40.7681, -73.9819, float(h), 10.0), buildings)


def test_endpoints_joined_counts_only_overlaps_holding_the_disc() -> None:
    """Two rooms overlapping in a 4 m strip are joined by area, not when the overlap must hold a 2.5 m
    disc (the planner's rule: the OCP keeps 2 m inside every region)."""
    from uamlit.decomposition.regions import Region

    rooms = [Region.box(0, 0, 1000, 0, 1000), Region.box(1, 996, 2000, 0, 1000)]
    assert endpoints_joined(rooms, (100.0, 500.0), (1900.0, 500.0))
    assert not endpoints_joined(rooms, (100.0, 500.0), (1900.0, 500.0), radius_m=2.5)
    assert endpoints_joined(rooms, (100.0, 500.0), (1900.0, 500.0), radius_m=1.9)
