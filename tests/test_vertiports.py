"""The vertiports of the atlas (data/vertiports.csv, issue 23): the committed file, its computed check columns,
the loader's one-line errors, and the checks on made-up buildings."""

from __future__ import annotations

import math

import geopandas as gpd
import numpy as np
import pandas as pd
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from uamlit.data.buildings import EMBEDDED_BUILDINGS, load_buildings
from uamlit.data.geo import LONLAT_CRS, to_latlon, to_planar
from uamlit.data.places import PLACES_CSV
from uamlit.data.vertiports import (ATLAS_ALTITUDES_M, DEFAULT_VERTIPORTS, KINDS, REQUIRED_COLUMNS, Vertiport,
                                    check_columns, check_vertiport, load_vertiports, write_checks)

#: Coarse boxes (lat0, lat1, lon0, lon1) of the boroughs and of Newark: a sanity check of each site's label.
BOXES = {
    "Manhattan": (40.68, 40.88, -74.03, -73.90),
    "Brooklyn": (40.56, 40.74, -74.05, -73.83),
    "Queens": (40.54, 40.81, -73.97, -73.70),
    "Bronx": (40.78, 40.92, -73.94, -73.76),
    "Staten Island": (40.49, 40.65, -74.26, -74.05),
    "Newark (NJ)": (40.65, 40.80, -74.25, -74.10),
}


@pytest.fixture(scope="module")
def sites() -> tuple[Vertiport, ...]:
    return load_vertiports()


@pytest.fixture(scope="module")
def embedded():
    """The embedded building file, the one the committed check columns are computed from (not
    ``$UAMLIT_BUILDINGS``)."""
    return load_buildings(EMBEDDED_BUILDINGS)


# --------------------------------------------------------------------------------------------------
# The committed file
# --------------------------------------------------------------------------------------------------
def test_the_committed_file_has_twenty_sites_over_the_five_boroughs_and_newark(sites):
    assert len(sites) >= 20 and len({v.id for v in sites}) == len(sites)
    assert {v.borough for v in sites} == set(BOXES)
    for v in sites:
        lat0, lat1, lon0, lon1 = BOXES[v.borough]
        assert lat0 <= v.lat <= lat1 and lon0 <= v.lon <= lon1, f"{v.id} is not in {v.borough}'s box"
        assert v.kind in KINDS and v.pads >= 1
    assert [v.id for v in sites if v.lon < -74.10] == ["newark"]


def test_the_real_sites_are_those_of_places_csv(sites):
    places = pd.read_csv(PLACES_CSV, dtype=str, keep_default_na=False).set_index("id")
    real = [v for v in sites if v.kind != "illustrative"]
    assert {v.id for v in real} == {"downtown-heliport", "east-34th-street-heliport", "west-30th-street-heliport",
                                    "jfk", "laguardia", "newark"}
    for v in real:
        p = places.loc[v.id]
        assert (v.name, v.lat, v.lon, v.ground_elev_m, v.source) == (
            p["name"], float(p["lat"]), float(p["lon"]), float(p["elev_m"]), p["source"])
        assert v.kind == ("heliport" if "heliport" in v.id else "airport")


def test_every_illustrative_site_says_so_and_no_pad_count_claims_an_authority(sites):
    illustrative = [v for v in sites if v.kind == "illustrative"]
    assert len(illustrative) >= 14
    for v in illustrative:
        assert v.source.startswith("illustrative site:") and "no authority" in v.source, v.id
        assert "estimate" in v.source, f"{v.id}: its ground elevation is an estimate and must say so"
        assert v.id not in pd.read_csv(PLACES_CSV)["id"].values
    for v in sites:
        assert v.pads_source.startswith("assumed:") and "not from an authority" in v.pads_source, v.id


def test_the_committed_checks_are_computed_from_the_embedded_building_file(sites, embedded, tmp_path):
    """The check columns are those :func:`check_vertiport` gives today, and write_checks rewrites the file
    byte for byte."""
    cols = check_columns(ATLAS_ALTITUDES_M)
    for v in sites:
        assert [c for c, _ in v.checks] == cols
        assert v.verdicts == check_vertiport(v, embedded, ATLAS_ALTITUDES_M), v.id
    out = tmp_path / "vertiports.csv"
    write_checks(DEFAULT_VERTIPORTS, embedded, ATLAS_ALTITUDES_M, out=out)
    assert out.read_bytes() == DEFAULT_VERTIPORTS.read_bytes()


def test_every_site_in_the_data_is_free_and_those_outside_say_so(sites):
    for v in sites:
        if v.id in ("newark", "st-george"):
            assert set(v.verdicts.values()) == {"outside the building data"}, v.id
        else:
            assert set(v.verdicts.values()) == {"free"}, (v.id, v.verdicts)


def test_the_fields_the_atlas_reads(sites):
    v = next(v for v in sites if v.id == "jfk")
    assert (v.id, v.name, v.lat, v.lon, v.ground_elev_m, v.pads, v.kind) == (
        "jfk", "John F. Kennedy International Airport", 40.63972, -73.77889, 4.0, 4, "airport")
    with pytest.raises(AttributeError):
        v.pads = 5  # frozen


# --------------------------------------------------------------------------------------------------
# Bad files: one clear line each
# --------------------------------------------------------------------------------------------------
GOOD = ("id,name,lat,lon,ground_elev_m,pads,kind,source,pads_source\n"
        "a,Site A,40.75,-73.99,3,2,illustrative,illustrative site: a pier,assumed\n"
        "b,Site B,40.70,-73.95,3,1,heliport,somewhere,assumed\n")


def _edit(text: str, old: str, new: str) -> str:
    assert old in text
    return text.replace(old, new, 1)


@pytest.mark.parametrize("text, match", [
    (_edit(GOOD, ",pads,", ","), r"missing column\(s\) pads "),
    (_edit(GOOD, "b,Site B", "a,Site B"), r"row 3: id 'a' repeats row 2"),
    (_edit(GOOD, ",3,2,illustrative", ",3,0,illustrative"), r"row 2 \(id 'a'\): pads 0 is not an integer >= 1"),
    (_edit(GOOD, ",3,2,illustrative", ",3,2.5,illustrative"), r"row 2 \(id 'a'\): pads '2.5' is not an integer"),
    (_edit(GOOD, "40.75,", "north,"), r"row 2 \(id 'a'\): lat 'north' is not a number"),
    (_edit(GOOD, "40.75,", "nan,"), r"row 2 \(id 'a'\): lat 'nan' is not a finite number"),
    (_edit(GOOD, ",heliport,", ",seaport,"), r"row 3 \(id 'b'\): kind 'seaport' is not one of heliport, airport"),
    (_edit(GOOD, "b,Site B", ",Site B"), r"row 3: empty id"),
    (_edit(GOOD, "40.70,-73.95", "-73.95,40.70"), r"row 3 \(id 'b'\): .* outside the NYC area .*swapped"),
    (_edit(GOOD, "-73.95,3,1", "-73.95,450,1"), r"row 3 \(id 'b'\): ground_elev_m 450 m is outside"),
    (_edit(GOOD, "illustrative site: a pier", "a pier"), r"row 2 \(id 'a'\): kind is illustrative but"),
    (_edit(GOOD, ",somewhere,", ",,"), r"row 3 \(id 'b'\): empty source"),
    (GOOD.splitlines()[0] + "\n", r"holds no vertiport"),
])
def test_a_bad_file_raises_one_line_naming_the_file_and_the_row(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=match) as info:
        load_vertiports(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{path}: ")


def test_a_missing_file_and_a_good_file(tmp_path):
    with pytest.raises(ValueError, match="no such vertiport file"):
        load_vertiports(tmp_path / "absent.csv")
    path = tmp_path / "good.csv"
    path.write_text(GOOD)
    a, b = load_vertiports(path)
    assert (a.id, a.pads, a.kind, a.borough, a.checks) == ("a", 2, "illustrative", "", ())
    assert tuple(REQUIRED_COLUMNS) == ("id", "name", "lat", "lon", "ground_elev_m", "pads", "kind", "source",
                                       "pads_source")


# --------------------------------------------------------------------------------------------------
# The checks on made-up buildings
# --------------------------------------------------------------------------------------------------
SITE_XY = tuple(float(c) for c in to_planar(40.75, -73.99))


def _frame(squares: list[tuple[float, float, float, float]]) -> gpd.GeoDataFrame:
    """Square buildings ``(east offset, north offset, half side, top AMSL)`` around the site, m, plus two low
    far corners so that the data's box covers the site."""
    x0, y0 = SITE_XY
    geoms, tops = [], []
    for dx, dy, half, top in [*squares, (-3000, -3000, 10, 10), (3000, 3000, 10, 10)]:
        xs = x0 + dx + np.array([-half, half, half, -half])
        ys = y0 + dy + np.array([-half, -half, half, half])
        lat, lon = to_latlon(xs, ys)
        geoms.append(shapely.Polygon(np.c_[lon, lat]))
        tops.append(top)
    n = len(geoms)
    return gpd.GeoDataFrame({"id": [f"b{i}" for i in range(n)], "top_amsl_m": tops, "height_known": [True] * n,
                             "source": ["test"] * n, "name": ["Tower"] + [None] * (n - 1)},
                            geometry=geoms, crs=LONLAT_CRS)


def _site(lat: float = 40.75, lon: float = -73.99, elev: float = 3.0) -> Vertiport:
    return Vertiport("s", "Site", lat, lon, elev, 1, "illustrative", "illustrative site", "assumed")


def test_the_verdicts():
    tower = _frame([(0, 0, 20, 300)])      # the site stands in a 300 m tower
    assert check_vertiport(_site(), tower, (136, 200)) == {
        "check_ground": "inside b0 'Tower' (footprint)", "check_136": "inside b0 (buffered)",
        "check_200": "inside b0 (buffered)"}
    low = _frame([(40, 0, 20, 100)])       # 20 m east of a 100 m building: inside its buffer at 136 m only
    assert check_vertiport(_site(), low, (136, 150, 200)) == {
        "check_ground": "free", "check_136": "inside b0 (buffered)", "check_150": "free", "check_200": "free"}
    near = _frame([(20 + 25 / math.cos(math.pi / 16) + 1.0, 0, 20, 100)])   # 1 m from the polygonal buffer
    assert check_vertiport(_site(), near, (136,))["check_136"] == "1.0 m from b0 (buffered), under the 2 m margin"
    assert check_vertiport(_site(), low, (150,)) == {"check_ground": "free", "check_150": "free"}
    assert set(check_vertiport(_site(lon=-73.0), low, (136,)).values()) == {"outside the building data"}
    assert check_vertiport(_site(elev=160), low, (150,))["check_150"] == "ground at or above the altitude"
    with pytest.raises(ValueError, match="cruise altitude 100 m is outside"):
        check_vertiport(_site(), low, (100,))


@settings(max_examples=25, deadline=None)
@given(dx=st.floats(-200, 200), dy=st.floats(-200, 200), half=st.floats(5, 60), top=st.floats(40, 400))
def test_the_altitude_checks_follow_the_buffers_and_only_free_up_higher(dx, dy, half, top):
    """Inside the exact 25 m buffer of a building whose top + 50 m exceeds h: not free at h; more than the
    polygonal excess (0.49 m) plus the 2 m margin beyond it, or lower than h - 50 m: free. And a site free at
    an altitude is free at every higher one (raising the cruise only removes obstacles)."""
    frame = _frame([(dx, dy, half, top)])
    altitudes = (136.0, 150.0, 200.0, 300.0, 450.0)
    verdicts = check_vertiport(_site(), frame, altitudes)
    gap = math.hypot(max(abs(dx) - half, 0.0), max(abs(dy) - half, 0.0))   # site to footprint, m
    if max(abs(dx), abs(dy)) > half + 0.5:
        assert verdicts["check_ground"] == "free"
    elif max(abs(dx), abs(dy)) < half - 0.5:
        assert verdicts["check_ground"] == "inside b0 'Tower' (footprint)"
    free = [verdicts[f"check_{h:g}"] == "free" for h in altitudes]
    assert free == sorted(free), verdicts            # False ... False True ... True
    for h, ok in zip(altitudes, free):
        if top + 50 <= h or gap > 25 / math.cos(math.pi / 16) + 2.5:
            assert ok, (h, verdicts)
        elif gap < 24.5:
            assert not ok, (h, verdicts)
