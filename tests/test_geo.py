import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uamlit.data.geo import (CorridorGeometry, check_in_nyc, geodesic_distance_m, parse_latlon, to_latlon,
                        to_planar)
from uamlit.params import CorridorOptions

lat_nyc = st.floats(40.5, 40.95)
lon_nyc = st.floats(-74.25, -73.65)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(lat_nyc, lon_nyc)
def test_round_trip_under_a_millimetre(lat, lon):
    e, n = to_planar(lat, lon)
    lat2, lon2 = to_latlon(e, n)
    e2, n2 = to_planar(lat2, lon2)
    assert math.hypot(e2 - e, n2 - n) < 1e-3
    assert abs(lat2 - lat) < 1e-8 and abs(lon2 - lon) < 1e-8


def test_planar_distance_matches_geodesic_near_nyc():
    # EPSG:32118 has a scale error of a few 1e-5 around NYC: planar and geodesic lengths agree closely.
    a, b = (40.7484, -73.9857), (40.6397, -73.7789)
    e1, n1 = to_planar(*a)
    e2, n2 = to_planar(*b)
    planar = math.hypot(e2 - e1, n2 - n1)
    assert planar == pytest.approx(geodesic_distance_m(*a, *b), rel=2e-4)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(st.floats(-5000, 5000), st.floats(-5000, 5000), st.floats(2000, 30000), st.floats(0, 2 * math.pi),
       st.floats(200, 1500), st.floats(20, 141))
def test_seed_grid_spacing_and_containment(x0, y0, length, angle, half_width, spacing):
    start = (x0, y0)
    goal = (x0 + length * math.cos(angle), y0 + length * math.sin(angle))
    c = CorridorGeometry.from_points(start, goal, CorridorOptions(half_width_m=half_width))
    seeds = c.seed_grid(spacing)
    local = c.to_local(seeds)
    a, b = c.halfspaces
    assert np.all(seeds @ a.T <= b + 1e-6)
    s_vals, t_vals = np.unique(local[:, 0].round(6)), np.unique(local[:, 1].round(6))
    assert np.max(np.diff(s_vals)) <= spacing + 1e-6
    assert np.max(np.diff(t_vals)) <= spacing + 1e-6
    # The grid spans the whole rectangle, edge to edge.
    assert s_vals[0] == pytest.approx(-c.end_margin_m, abs=1e-6)
    assert t_vals[-1] == pytest.approx(half_width, abs=1e-6)
    assert np.allclose(c.from_local(local), seeds)


def test_corridor_rectangle_and_halfspaces_agree():
    c = CorridorGeometry.from_points((0.0, 0.0), (3000.0, 4000.0), CorridorOptions(half_width_m=500))
    assert c.length_m == pytest.approx(5000.0)
    assert c.polygon.area == pytest.approx((5000 + 2 * c.end_margin_m) * 1000.0)
    a, b = c.halfspaces
    inside = np.array([c.start, c.goal, (1500.0, 2000.0)])
    assert np.all(inside @ a.T <= b)
    outside = np.array([0.0, 0.0]) + 600 * c.n
    assert not np.all(a @ outside <= b)


def test_parse_latlon_errors():
    assert parse_latlon(" 40.7, -73.9 ") == (40.7, -73.9)
    for bad in ("40.7", "a,b", "40.7,-73.9,1", "95,10"):
        with pytest.raises(ValueError):
            parse_latlon(bad)


def test_check_in_nyc_names_swapped_coordinates():
    check_in_nyc(40.75, -73.98)
    with pytest.raises(ValueError, match="swapped"):
        check_in_nyc(-73.98, 40.75)
    with pytest.raises(ValueError, match="outside"):
        check_in_nyc(42.0, -73.9)


def test_corridor_rejects_degenerate_input():
    with pytest.raises(ValueError):
        CorridorGeometry.from_points((0, 0), (0.5, 0))
    with pytest.raises(ValueError):
        CorridorGeometry.from_points((0, 0), (100, 0), CorridorOptions(half_width_m=0))


def test_true_wind_inverts_grid_wind():
    from uamlit.data.geo import grid_wind, true_wind
    from uamlit.params import Wind

    a, b = to_planar(40.72, -73.93), to_planar(40.64, -73.78)
    w = Wind(1.6, 4.9)
    back = true_wind(grid_wind(w, a, b), a, b)
    assert (back.east_ms, back.north_ms) == pytest.approx((1.6, 4.9), abs=1e-12)
    assert grid_wind(w, a, b).speed_ms == pytest.approx(w.speed_ms)
