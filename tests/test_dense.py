"""The dense routes of issue 21 (:mod:`uamlit.studies.dense`)."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from uamlit.data.geo import to_latlon, to_planar
from uamlit.data.obstacles import FootprintSet
from uamlit.studies.dense import DENSE_DISTRICTS, District, clearances_m, dense_scenarios, tower_side_points

_E, _N = (float(v) for v in to_planar(40.70, -73.95))
BOXES = FootprintSet.from_polygons([shapely.box(_E, _N, _E + 40, _N + 40), shapely.box(_E + 200, _N, _E + 260, _N + 30)])


@settings(max_examples=60, deadline=None)
@given(st.floats(-300, 500), st.floats(-300, 300))
def test_clearance_is_the_exact_distance_to_the_nearest_buffer(dx: float, dy: float) -> None:
    p = (_E + dx, _N + dy)
    exact = min(shapely.distance(shapely.Point(p), g) for g in BOXES.geometries) - BOXES.lateral_buffer_m
    assert clearances_m(np.array([p]), BOXES)[0] == pytest.approx(exact, abs=1e-9)


def test_tower_side_points_are_free_near_a_buffer_and_spread() -> None:
    d = District("boxes", *(float(v) for v in to_latlon(_E + 120, _N + 15)), 250.0)
    pts = tower_side_points(BOXES, d, n=4, max_clearance_m=60.0, spacing_m=10.0)
    assert len(pts) == 4
    xy = np.column_stack(to_planar([p[0] for p in pts], [p[1] for p in pts]))
    c = clearances_m(xy, BOXES)
    assert np.all(c > 0) and np.all(c <= 60.0 + 1e-6)
    np.testing.assert_allclose(c, [p[2] for p in pts], atol=1e-6)
    gaps = np.linalg.norm(xy[:, None] - xy[None], axis=2)[np.triu_indices(4, 1)]
    assert gaps.min() > 50.0          # farthest-point sampling spreads them
    assert pts == tower_side_points(BOXES, d, n=4, max_clearance_m=60.0, spacing_m=10.0)


@pytest.mark.realdata
def test_dense_scenarios_are_tower_side_in_every_district(buildings) -> None:
    from uamlit.data.obstacles import footprints_at_altitude

    routes = dense_scenarios(buildings)
    assert len(routes) == 4 * len(DENSE_DISTRICTS)
    assert len({(s.origin_lat, s.origin_lon) for s in routes}) == len(routes)
    assert [s.name for s in routes[:2]] == ["Lower Manhattan (a)", "Lower Manhattan (b)"]
    fp = footprints_at_altitude(buildings, 136.0)
    c = clearances_m(np.column_stack(to_planar([s.origin_lat for s in routes], [s.origin_lon for s in routes])), fp)
    assert np.all(c > 0) and np.all(c <= 60.0)


@pytest.mark.realdata
def test_an_origin_closer_to_a_buffer_than_the_margin_is_one_line(buildings) -> None:
    """A tower-side origin 1.76 m from a buffered planform at 136 m: the trajectory keeps 2 m from the
    buffers, so the planner says so at once (it was 20 infeasible solves and 750 s before)."""
    from uamlit.data.scenarios import Scenario
    from uamlit.pipeline import PlanningError, prepare

    with pytest.raises(PlanningError, match=r"is 1\.7\d m from the buffered planform of osm:\d+ at 136 m, and the "
                                            r"trajectory keeps 2 m from the buffers: move it at least 0\.2\d m away"):
        prepare(Scenario(40.74572, -73.98083, 136.0), buildings)


@pytest.mark.realdata
def test_a_route_only_joined_through_a_narrow_passage_names_it(buildings) -> None:
    """Midtown at 136 m: the free space joins this origin to JFK only through a passage narrower than the
    5 m the planner needs (the OCP keeps 2 m inside its regions): one line naming the passage, its width,
    the free space's width and the altitude at which a building beside it stops being an obstacle."""
    import re

    from uamlit.data.scenarios import Scenario
    from uamlit.pipeline import PlanningError, decompose_regions, prepare

    p = prepare(Scenario(40.753150, -73.988529, 136.0), buildings)
    with pytest.raises(PlanningError) as e:
        decompose_regions(p)
    msg = str(e.value)
    assert "only through a passage" in msg and " m wide at 40.74" in msg and "needs passages 5 m wide" in msg, msg
    width = float(re.search(r"widest way from the origin to the destination is (\d+\.\d) m wide", msg).group(1))
    assert 0 < width < 5.0
    assert re.search(r"at \d+ m or higher one of the buildings beside it", msg)
