import datetime as dt
import json
from xml.etree import ElementTree as ET

import pandas as pd
import pytest

from uamlit.exports import trajectory_czml, trajectory_geojson, trajectory_kml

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
    assert samples[4:8] == [70.0, -73.92, 40.8254, 136.0]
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
