import datetime as dt
import json
from xml.etree import ElementTree as ET

import pandas as pd
import pytest

from uamlit.report.exports import DEFAULT_DEPARTURE, parse_departure, trajectory_czml, trajectory_geojson, trajectory_kml
from uamlit.data.geo import NYC_GEOID_UNDULATION_M, amsl_to_ellipsoidal, geoid_undulation_m

DEP = dt.datetime(2026, 5, 1, 8, 30, tzinfo=dt.timezone.utc)
DF = pd.DataFrame({"t_s": [0.0, 70.0, 400.5, 480.0], "phase": ["ascent", "cruise", "cruise", "descent"],
                   "lat": [40.8254, 40.8254, 40.64, 40.63972], "lon": [-73.92, -73.92, -73.78, -73.77889],
                   "alt_m": [35.0, 136.0, 136.0, 4.0]})


def test_geojson_is_3d_with_times():
    fc = json.loads(trajectory_geojson(DF, DEP, {"method": "gcs-ocp"}))
    f = fc["features"][0]
    assert f["geometry"]["type"] == "LineString"
    assert f["geometry"]["coordinates"][1] == [-73.92, 40.8254, 136.0]
    assert f["properties"]["times_s"][-1] == 480.0
    assert f["properties"]["times_utc"][0] == "2026-05-01T08:30:00.000000Z"
    assert f["properties"]["method"] == "gcs-ocp"


def test_czml_parses_back_with_epoch_and_positions():
    doc = json.loads(trajectory_czml(DF, DEP))
    assert doc[0]["id"] == "document" and doc[0]["version"] == "1.0"
    pos = doc[1]["position"]
    assert pos["epoch"].startswith("2026-05-01T08:30:00")
    samples = pos["cartographicDegrees"]
    assert len(samples) == 4 * len(DF)
    assert samples[4:8] == [70.0, -73.92, 40.8254, pytest.approx(136.0 + NYC_GEOID_UNDULATION_M)]
    assert doc[1]["availability"].endswith("2026-05-01T08:38:00.000000Z")


def test_kml_parses_back_with_coordinates_and_times():
    root = ET.fromstring(trajectory_kml(DF, DEP).encode())
    ns = {"k": "http://www.opengis.net/kml/2.2", "gx": "http://www.google.com/kml/ext/2.2"}
    coords = root.find(".//k:LineString/k:coordinates", ns).text.split()
    assert len(coords) == 4
    lon, lat, alt = map(float, coords[2].split(","))
    assert (lon, lat, alt) == pytest.approx((-73.78, 40.64, 136.0))
    whens = [w.text for w in root.findall(".//gx:Track/k:when", ns)]
    assert whens[-1] == "2026-05-01T08:38:00.000000Z"
    assert len(root.findall(".//gx:Track/gx:coord", ns)) == 4


def test_exports_reject_bad_tables():
    with pytest.raises(ValueError, match="lacks column"):
        trajectory_kml(DF.drop(columns="alt_m"))
    with pytest.raises(ValueError, match="at least two"):
        trajectory_czml(DF.iloc[:1])


def _with_headings():
    from uamlit.data.geo import to_planar

    df = DF.copy()
    e, n = to_planar(df["lat"], df["lon"])
    df["east_m"], df["north_m"] = e, n
    df["heading_deg"] = [359.99, 150.0, 150.0, 0.0]      # grid headings
    return df


def _pyproj_true(df):
    from pyproj import Proj

    gamma = Proj("EPSG:32118").get_factors(df["lon"].to_numpy(), df["lat"].to_numpy()).meridian_convergence
    return (df["heading_deg"].to_numpy() + gamma) % 360.0


def test_true_heading_column_matches_pyproj():
    from uamlit.report.exports import with_true_heading

    df = _with_headings()
    out = with_true_heading(df)
    cols = list(out.columns)
    assert cols[cols.index("heading_deg") + 1] == "heading_true_deg"
    assert out["heading_true_deg"].to_numpy() == pytest.approx(_pyproj_true(df), abs=1e-9)
    # east of the central meridian (-74 deg) the convergence is positive (0.05-0.15 deg here)
    assert 0.04 < out["heading_true_deg"].iloc[1] - 150.0 < 0.2
    assert out["heading_true_deg"].iloc[0] == pytest.approx((359.99 + _pyproj_true(df)[0] - 359.99) % 360.0)
    # without east/north: from lat/lon; an existing column is kept
    assert with_true_heading(df.drop(columns=["east_m", "north_m"]))["heading_true_deg"].to_numpy() == \
        pytest.approx(_pyproj_true(df), abs=1e-9)
    kept = df.assign(heading_true_deg=1.0)
    assert with_true_heading(kept) is kept


def test_kml_and_czml_write_true_headings():
    df = _with_headings()
    root = ET.fromstring(trajectory_kml(df, DEP).encode())
    ns = {"k": "http://www.opengis.net/kml/2.2", "gx": "http://www.google.com/kml/ext/2.2"}
    angles = [float(a.text.split()[0]) for a in root.findall(".//gx:Track/gx:angles", ns)]
    assert angles == pytest.approx(_pyproj_true(df), abs=1e-4)
    doc = json.loads(trajectory_czml(df, DEP))
    num = doc[1]["properties"]["heading_true_deg"]["number"]
    assert num[1::2] == pytest.approx(_pyproj_true(df), abs=1e-5) and num[0::2] == list(df["t_s"])


def test_czml_heights_are_ellipsoidal_kml_stays_amsl():
    """Cesium reads CZML heights above the WGS84 ellipsoid: AMSL + N, N about -32.7 m in NYC."""
    assert -34.0 < NYC_GEOID_UNDULATION_M < -31.5
    assert geoid_undulation_m([40.64, 40.83], [-73.78, -73.92]) == pytest.approx([NYC_GEOID_UNDULATION_M] * 2)
    with pytest.raises(ValueError, match="only known for the NYC area"):
        geoid_undulation_m(51.5, -0.1)
    samples = json.loads(trajectory_czml(DF, DEP))[1]["position"]["cartographicDegrees"]
    heights = samples[3::4]
    assert heights == pytest.approx(list(DF["alt_m"] + NYC_GEOID_UNDULATION_M), abs=1e-3)
    assert heights == pytest.approx(list(amsl_to_ellipsoidal(DF["alt_m"], DF["lat"], DF["lon"])), abs=1e-3)
    root = ET.fromstring(trajectory_kml(DF, DEP).encode())
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    assert root.find(".//k:LineString/k:altitudeMode", ns).text == "absolute"
    alts = [float(c.split(",")[2]) for c in root.find(".//k:LineString/k:coordinates", ns).text.split()]
    assert alts == pytest.approx(list(DF["alt_m"]))


def test_departure_sets_the_epoch_of_czml_and_geojson():
    other = parse_departure("2027-03-05T06:07:08-05:00")
    assert other == dt.datetime(2027, 3, 5, 11, 7, 8, tzinfo=dt.timezone.utc)
    assert parse_departure("2027-03-05T06:07") == dt.datetime(2027, 3, 5, 6, 7, tzinfo=dt.timezone.utc)
    with pytest.raises(ValueError, match="cannot parse departure time"):
        parse_departure("tomorrow")
    for dep, stamp in ((DEFAULT_DEPARTURE, "2026-01-01T12:00:00"), (other, "2027-03-05T11:07:08")):
        doc = json.loads(trajectory_czml(DF, dep))
        assert doc[0]["clock"]["currentTime"].startswith(stamp) and doc[1]["position"]["epoch"].startswith(stamp)
        props = json.loads(trajectory_geojson(DF, dep))["features"][0]["properties"]
        assert props["times_utc"][0].startswith(stamp)
