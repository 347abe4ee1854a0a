"""The folium maps of uamlit.report.maps: what they draw, read back from the map's elements."""

from __future__ import annotations

import folium

from uamlit.data.scenarios import Scenario, table3_scenarios
from uamlit.report import maps


def _layers(m: folium.Map, kind: type) -> list:
    return [c for c in m._children.values() if isinstance(c, kind)]


def _tooltip(element) -> str:
    return next(c.text for c in element._children.values() if isinstance(c, folium.Tooltip))


def test_routes_map_one_line_and_marker_per_origin() -> None:
    scenarios = [Scenario(40.75, -73.99, alt, 10.0, origin_id="1", name=f"first at {alt:g}") for alt in (136.0, 150.0)]
    scenarios.append(Scenario(40.80, -73.95, 136.0, 10.0, 40.70, -73.80, origin_id="2", name="second"))
    m = maps.routes_map(scenarios)
    assert m.location == [40.72, -73.87] and m.options["zoom"] == 11
    lines, markers = _layers(m, folium.PolyLine), _layers(m, folium.Marker)
    assert len(lines) == len(markers) == 2
    # in the order of the origins' first scenario, each described by its last
    assert [_tooltip(x) for x in lines] == [_tooltip(x) for x in markers] == ["origin 1: first at 150",
                                                                                "origin 2: second"]
    assert [[list(p) for p in x.locations] for x in lines] == [[[40.75, -73.99], [40.63972, -73.77889]],
                                                               [[40.80, -73.95], [40.70, -73.80]]]
    assert [list(x.location) for x in markers] == [[40.75, -73.99], [40.80, -73.95]]
    assert all(x.options["weight"] == 3 for x in lines)


def test_routes_map_of_table3_has_its_five_origins() -> None:
    m = maps.routes_map(table3_scenarios(), location=(40.7, -73.9), zoom_start=10)
    assert m.location == [40.7, -73.9] and m.options["zoom"] == 10
    assert [_tooltip(x).split(":")[0] for x in _layers(m, folium.Marker)] == [f"origin {k}" for k in "12345"]
