import math

import geopandas as gpd
import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from uamlit.data.geo import LONLAT_CRS, PLANAR_CRS, CorridorGeometry, to_planar
from uamlit.data.obstacles import ObstacleOptions, ObstacleSet, footprints_at_altitude, obstacles_at_altitude
from uamlit.params import CorridorOptions, Limits
from uamlit.pipeline import PlanningError, prepare
from uamlit.data.scenarios import Scenario, table3_scenarios

CORRIDOR = CorridorGeometry.from_points((300_000.0, 60_000.0), (305_000.0, 60_000.0), CorridorOptions(half_width_m=500))


def _buildings(boxes_tops):
    geoms = [shapely.box(*b) for b, _ in boxes_tops]
    gdf = gpd.GeoDataFrame({"id": [f"b{i}" for i in range(len(geoms))],
                            "top_amsl_m": [t for _, t in boxes_tops], "source": "test"},
                           geometry=geoms, crs=PLANAR_CRS)
    return gdf.to_crs(LONLAT_CRS)


def test_height_rule_top_plus_vertical_buffer():
    b = _buildings([((301_000, 59_900, 301_050, 59_950), 100.0)])
    assert obstacles_at_altitude(b, CORRIDOR, 136).count == 1     # 100 + 50 > 136
    assert obstacles_at_altitude(b, CORRIDOR, 150).count == 0     # 150 is not < 150


def test_corridor_touch_rule_counts_the_lateral_buffer():
    # 520 m from the line: outside the 500 m rectangle, but its 25 m buffer reaches it.
    near = ((302_000, 60_520, 302_050, 60_570), 300.0)
    far = ((302_000, 60_530, 302_050, 60_580), 300.0)
    obs = obstacles_at_altitude(_buildings([near, far]), CORRIDOR, 200)
    assert list(obs.gdf["id"]) == ["b0"]


@settings(max_examples=25, deadline=None, derandomize=True)
@given(st.floats(5, 80), st.floats(5, 80), st.integers(1, 8))
def test_buffer_contains_the_exact_lateral_buffer(w, h, q):
    b = _buildings([((301_000, 60_000, 301_000 + w, 60_000 + h), 400.0)])
    obs = obstacles_at_altitude(b, CORRIDOR, 200, options=ObstacleOptions(buffer_quad_segs=q))
    poly = obs.polygons[0]
    footprint = b.to_crs(PLANAR_CRS).geometry.iloc[0]
    # Every point of the polygon boundary is at least L_l from the footprint (never smaller than the paper's).
    ring = np.asarray(poly.exterior.coords)
    d = shapely.distance(shapely.points(ring), footprint)
    assert d.min() >= Limits().lateral_buffer_m - 1e-6
    # ... and not much larger: the vertices lie on the circumscribed distance.
    assert d.max() <= Limits().lateral_buffer_m / math.cos(math.pi / (4 * q)) + 1e-3


def test_unknown_heights_default_to_the_tallest_known_neighbour():
    unknown = ((301_000, 59_900, 301_050, 59_950), float("nan"))
    lone = _buildings([unknown])
    # no known building within 100 m: an obstacle at every altitude (the conservative default)
    for alt in (136, 1200):
        obs = obstacles_at_altitude(lone, CORRIDOR, alt)
        assert (obs.n_unknown_height, obs.n_unknown_obstacles, obs.count) == (1, 1, 1)
    # 80 m away from a known 100 m top: as tall as it, so an obstacle at 136 m but not at 150 m
    paired = _buildings([unknown, ((301_130, 59_900, 301_180, 59_950), 100.0)])
    assert set(obstacles_at_altitude(paired, CORRIDOR, 136).gdf["id"]) == {"b0", "b1"}
    obs = obstacles_at_altitude(paired, CORRIDOR, 150)
    assert obs.count == 0 and obs.n_unknown_height == 1 and obs.n_unknown_obstacles == 0
    # a known building 120 m away does not count: back to every altitude
    far = _buildings([unknown, ((301_170, 59_900, 301_220, 59_950), 100.0)])
    assert list(obstacles_at_altitude(far, CORRIDOR, 150).gdf["id"]) == ["b0"]
    # the other rules stay selectable
    assert obstacles_at_altitude(lone, CORRIDOR, 136, options=ObstacleOptions(unknown_height="exclude")).count == 0
    assert obstacles_at_altitude(paired, CORRIDOR, 150, options=ObstacleOptions(unknown_height="obstacle")).count == 1
    with pytest.raises(ValueError, match="unknown_height rule"):
        obstacles_at_altitude(lone, CORRIDOR, 136, options=ObstacleOptions(unknown_height="guess"))


def test_footprints_at_altitude_agree_with_obstacles():
    paired = _buildings([((301_000, 59_900, 301_050, 59_950), float("nan")), ((301_130, 59_900, 301_180, 59_950), 100.0),
                         ((309_000, 70_000, 309_050, 70_050), 400.0), ((302_000, 60_000, 302_050, 60_050), 50.0)])
    fp = footprints_at_altitude(paired, 136)
    # the whole data set, not only the corridor: b2 is far from it; b3 (50 + 50 < 136) is no obstacle
    assert fp.ids == ("b0", "b1", "b2") and len(fp) == 3
    assert (fp.n_unknown_height, fp.n_unknown_obstacles, fp.lateral_buffer_m) == (1, 1, 25.0)
    assert fp.top_amsl_m[0] == 100.0                       # the unknown one, as tall as its neighbour
    raw = paired.to_crs(PLANAR_CRS).geometry.iloc[2]
    assert fp.geometries[2].equals_exact(raw, 1e-6)        # raw footprints, not buffered
    assert set(obstacles_at_altitude(paired, CORRIDOR, 136).gdf["id"]) <= set(fp.ids)
    assert footprints_at_altitude(paired, 150).ids == ("b2",)
    # near(): buffered footprint within reach of a geometry
    assert list(fp.near(shapely.Point(309_025, 70_075), 1.0)) == [2]
    assert list(fp.near(shapely.Point(309_025, 70_080), 1.0)) == []


def test_altitude_is_checked():
    with pytest.raises(ValueError, match="outside the permitted"):
        obstacles_at_altitude(_buildings([]), CORRIDOR, 100)


def test_save_and_load_round_trip(tmp_path):
    b = _buildings([((301_000, 59_900, 301_050, 59_950), 100.0), ((303_000, 60_100, 303_080, 60_130), 200.0)])
    obs = obstacles_at_altitude(b, CORRIDOR, 136)
    obs.save(tmp_path / "o.json")
    back = ObstacleSet.load(tmp_path / "o.json")
    assert back.count == 2 and back.altitude_m == 136 and back.corridor == obs.corridor
    assert all(a.equals_exact(b, 1e-9) for a, b in zip(back.polygons, obs.polygons))


@pytest.mark.realdata
def test_empire_state_building(buildings):
    esb = (40.74844, -73.98566)
    # The shared file's ESB top (antenna tip) is 458.7 m AMSL, so it is an obstacle up to 508.7 m.
    start = to_planar(esb[0], esb[1] - 0.03)
    goal = to_planar(esb[0], esb[1] + 0.03)
    corridor = CorridorGeometry.from_points(start, goal, CorridorOptions(half_width_m=300))
    ids = lambda alt: set(obstacles_at_altitude(buildings, corridor, alt).gdf["id"])  # noqa: E731
    assert "osm:34633854" in ids(136)
    assert "osm:34633854" in ids(500)
    assert "osm:34633854" not in ids(510)


@pytest.mark.realdata
def test_fig3_example_has_the_paper_count(buildings):
    s = next(s for s in table3_scenarios() if s.origin_id == "5" and s.altitude_m == 136)
    assert prepare(s, buildings).obstacles.count == 13


@pytest.mark.realdata
def test_origin_inside_an_obstacle_is_rejected(buildings):
    with pytest.raises(PlanningError, match="inside obstacle osm:34633854"):
        prepare(Scenario(40.74844, -73.98566, 136.0, 15.0), buildings)


@pytest.mark.realdata
def test_point_outside_coverage_is_rejected(buildings):
    with pytest.raises(PlanningError, match="outside the building data's coverage"):
        prepare(Scenario(40.50, -74.20, 136.0, 15.0), buildings)


@pytest.mark.realdata
def test_real_file_heights_are_all_known(buildings):
    # the development file has no building of unknown height: the default rule changes nothing there
    fp = footprints_at_altitude(buildings, 136)
    assert fp.n_unknown_height == 0 and fp.n_unknown_obstacles == 0
    assert len(fp) == int((buildings["top_amsl_m"] + 50 > 136).sum())


@settings(max_examples=25, deadline=None, derandomize=True)
@given(st.floats(5, 80), st.floats(5, 80), st.integers(1, 8))
def test_inscribed_buffers_lie_inside_the_exact_buffer(w, h, q):
    """What the lower bound avoids is never larger than the true obstacle: every point of the inscribed
    buffer's boundary (densely sampled, not only its vertices) is within L_l of the footprint."""
    from uamlit.data.obstacles import FootprintSet

    fp = shapely.box(301_000, 60_000, 301_000 + w, 60_000 + h)
    poly = FootprintSet.from_polygons([fp]).inscribed_buffers(quad_segs=q)[0]
    ring = np.asarray(shapely.segmentize(poly.exterior, 0.05).coords)
    d = shapely.distance(shapely.points(ring), fp)
    assert d.max() <= Limits().lateral_buffer_m + 1e-6
    assert d.min() >= Limits().lateral_buffer_m * math.cos(math.pi / (4 * q)) - 1e-6
