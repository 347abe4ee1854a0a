"""Named places of data/places.csv: heliports, airports and the Table III origins."""

from __future__ import annotations

import pytest

from uamlit.data.places import load_places, resolve_point
from uamlit.data.scenarios import table3_scenarios


def test_heliports_and_airports_resolve_with_elevations_and_sources():
    dmh = resolve_point("downtown-heliport")
    assert (dmh.lat, dmh.lon) == pytest.approx((40.7011, -74.0089), abs=2e-4) and dmh.elev_m == pytest.approx(2.1)
    jfk = resolve_point("jfk")
    assert (jfk.lat, jfk.lon, jfk.elev_m) == (40.63972, -73.77889, 4.0)   # the destination of scenarios.csv
    assert resolve_point("KJFK") == jfk and resolve_point("Downtown Manhattan Heliport") == dmh
    for name in ("east-34th-street-heliport", "west-30th-street-heliport", "laguardia", "newark"):
        p = resolve_point(name)
        assert "FAA" in p.source and -10 <= p.elev_m <= 30 and 40.6 < p.lat < 40.8


def test_table3_origins_are_places():
    places = load_places()
    for s in table3_scenarios():
        p = places[f"origin-{s.origin_id}"]
        assert (p.lat, p.lon, p.elev_m) == (s.origin_lat, s.origin_lon, s.origin_elev_m)


def test_coordinates_and_unknown_names():
    p = resolve_point("40.75,-73.99")
    assert (p.lat, p.lon, p.elev_m, p.id) == (40.75, -73.99, None, None)
    with pytest.raises(ValueError, match="cannot parse coordinate or place 'atlantis'.*downtown-heliport"):
        resolve_point("atlantis")
