"""4D exports of a trajectory: GeoJSON (3D LineString with times), CZML (Cesium) and KML (Google Earth).

All take the trajectory table of :meth:`uamlit.ocp.Trajectory.to_dataframe` (one row per node with at
least ``t_s``, ``phase``, ``lat``, ``lon``, ``alt_m``) and a departure time (UTC) that becomes the epoch.
Altitudes are metres above mean sea level.
"""

from __future__ import annotations

import datetime as dt
import json
from xml.etree import ElementTree as ET

import pandas as pd

#: Default departure time of exported flights (UTC); any time works, the flight is relative to it.
DEFAULT_DEPARTURE = dt.datetime(2026, 1, 1, 12, 0, 0, tzinfo=dt.timezone.utc)
_KML_NS = "http://www.opengis.net/kml/2.2"
_GX_NS = "http://www.google.com/kml/ext/2.2"


def _iso(t: dt.datetime) -> str:
    return t.astimezone(dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def _check(df: pd.DataFrame) -> None:
    missing = {"t_s", "lat", "lon", "alt_m"} - set(df.columns)
    if missing:
        raise ValueError(f"trajectory table lacks column(s) {', '.join(sorted(missing))}")
    if len(df) < 2:
        raise ValueError("a trajectory needs at least two nodes")


def trajectory_geojson(df: pd.DataFrame, departure: dt.datetime = DEFAULT_DEPARTURE, properties: dict | None = None) -> str:
    """A Feature with a 3D LineString ([lon, lat, alt_m]) and the node times (s and ISO UTC)."""
    _check(df)
    coords = [[round(float(r.lon), 8), round(float(r.lat), 8), round(float(r.alt_m), 3)] for r in df.itertuples()]
    times = [float(t) for t in df["t_s"]]
    props = {
        "times_s": times,
        "times_utc": [_iso(departure + dt.timedelta(seconds=t)) for t in times],
        "phase": [str(p) for p in df["phase"]] if "phase" in df else None,
        **(properties or {}),
    }
    feature = {"type": "Feature", "geometry": {"type": "LineString", "coordinates": coords}, "properties": props}
    return json.dumps({"type": "FeatureCollection", "features": [feature]})


def trajectory_czml(df: pd.DataFrame, departure: dt.datetime = DEFAULT_DEPARTURE, name: str = "eVTOL flight") -> str:
    """A time-dynamic CZML document (czml3): the vehicle's sampled position and its path."""
    from czml3 import Clock, Document, Packet
    from czml3.properties import Color, Path, Point, PolylineMaterial, Position, SolidColorMaterial
    from czml3.types import TimeInterval

    _check(df)
    t_end = departure + dt.timedelta(seconds=float(df["t_s"].iloc[-1]))
    samples: list[float] = []
    for r in df.itertuples():
        samples += [float(r.t_s), float(r.lon), float(r.lat), float(r.alt_m)]
    interval = TimeInterval(start=departure, end=t_end)
    doc = Document(packets=[
        Packet(id="document", name=name, version="1.0",
               clock=Clock(interval=interval, currentTime=departure, multiplier=10)),
        Packet(
            id="evtol", name=name, availability=interval,
            position=Position(epoch=departure, cartographicDegrees=samples, interpolationAlgorithm="LINEAR"),
            point=Point(pixelSize=10, color=Color(rgba=[255, 140, 0, 255])),
            path=Path(width=3, leadTime=0, trailTime=float(df["t_s"].iloc[-1]) + 1.0,
                      material=PolylineMaterial(solidColor=SolidColorMaterial(color=Color(rgba=[255, 140, 0, 255])))),
        ),
    ])
    return doc.dumps()


def trajectory_kml(df: pd.DataFrame, departure: dt.datetime = DEFAULT_DEPARTURE, name: str = "eVTOL flight") -> str:
    """KML for Google Earth: the 3D path as a LineString (absolute altitude) plus a time-stamped gx:Track."""
    _check(df)
    ET.register_namespace("", _KML_NS)
    ET.register_namespace("gx", _GX_NS)
    k = lambda tag: f"{{{_KML_NS}}}{tag}"  # noqa: E731
    root = ET.Element(k("kml"))
    doc = ET.SubElement(root, k("Document"))
    ET.SubElement(doc, k("name")).text = name
    style = ET.SubElement(doc, k("Style"), id="path")
    line = ET.SubElement(style, k("LineStyle"))
    ET.SubElement(line, k("color")).text = "ff008cff"
    ET.SubElement(line, k("width")).text = "3"
    pm = ET.SubElement(doc, k("Placemark"))
    ET.SubElement(pm, k("name")).text = f"{name} path"
    ET.SubElement(pm, k("styleUrl")).text = "#path"
    ls = ET.SubElement(pm, k("LineString"))
    ET.SubElement(ls, k("altitudeMode")).text = "absolute"
    ET.SubElement(ls, k("coordinates")).text = " ".join(
        f"{r.lon:.8f},{r.lat:.8f},{r.alt_m:.3f}" for r in df.itertuples())
    track_pm = ET.SubElement(doc, k("Placemark"))
    ET.SubElement(track_pm, k("name")).text = f"{name} (timed)"
    track = ET.SubElement(track_pm, f"{{{_GX_NS}}}Track")
    ET.SubElement(track, k("altitudeMode")).text = "absolute"
    for r in df.itertuples():
        ET.SubElement(track, k("when")).text = _iso(departure + dt.timedelta(seconds=float(r.t_s)))
    for r in df.itertuples():
        ET.SubElement(track, f"{{{_GX_NS}}}coord").text = f"{r.lon:.8f} {r.lat:.8f} {r.alt_m:.3f}"
    return ET.tostring(root, encoding="unicode", xml_declaration=True)
