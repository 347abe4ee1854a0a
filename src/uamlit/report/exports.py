"""4D exports of a trajectory: GeoJSON (3D LineString with times), CZML (Cesium) and KML (Google Earth).

All take the trajectory table of :meth:`uamlit.trajectory.ocp.Trajectory.to_dataframe` (one row per node with at
least ``t_s``, ``phase``, ``lat``, ``lon``, ``alt_m``) and a departure time (UTC) that becomes the epoch.
Altitudes are metres above mean sea level (AMSL) in the GeoJSON and the KML (``altitudeMode`` absolute,
which Google Earth reads as AMSL); CZML positions are heights above the WGS84 ellipsoid, as Cesium reads
them: AMSL plus the geoid undulation (:func:`uamlit.data.geo.amsl_to_ellipsoidal`, about -32.7 m in NYC).
The departure is :data:`DEFAULT_DEPARTURE` unless given (``--departure``), so outputs are deterministic. Headings are written from *true* north (``heading_true_deg``,
the grid heading of the OCP plus the meridian convergence of EPSG:32118, see
:func:`with_true_heading`): the CSV column, and the KML track's ``gx:angles``.
"""

from __future__ import annotations

import datetime as dt
import json
from xml.etree import ElementTree as ET

import pandas as pd

#: Default departure time of exported flights (UTC): a fixed epoch, so the files are deterministic;
#: ``--departure`` of ``uamlit plan``/``batch``/``book`` sets another (see :func:`parse_departure`).
DEFAULT_DEPARTURE = dt.datetime(2026, 1, 1, 12, 0, 0, tzinfo=dt.timezone.utc)
_KML_NS = "http://www.opengis.net/kml/2.2"
_GX_NS = "http://www.google.com/kml/ext/2.2"


def parse_departure(text: str) -> dt.datetime:
    """An ISO 8601 time (``2026-05-01T08:30``, ``2026-05-01T08:30:00-04:00``, ``...Z``) as an aware UTC
    datetime; a time without offset is UTC. Raises ``ValueError`` with one line."""
    try:
        t = dt.datetime.fromisoformat(str(text).strip().replace("z", "Z"))
    except ValueError:
        raise ValueError(f"cannot parse departure time {text!r}: expected ISO 8601, e.g. 2026-05-01T08:30Z") from None
    return (t if t.tzinfo else t.replace(tzinfo=dt.timezone.utc)).astimezone(dt.timezone.utc)


def iso_utc(t: dt.datetime) -> str:
    return t.astimezone(dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def with_true_heading(df: pd.DataFrame) -> pd.DataFrame:
    """The table with a ``heading_true_deg`` column (degrees from true north, in [0, 360)) right after
    ``heading_deg`` (the grid heading): kept if present, else computed from ``heading_deg`` and
    ``east_m``/``north_m`` (or ``lat``/``lon``) with :func:`uamlit.data.geo.grid_to_true_heading_deg`. A table
    without ``heading_deg`` is returned unchanged."""
    if "heading_true_deg" in df.columns or "heading_deg" not in df.columns:
        return df
    from uamlit.data.geo import grid_to_true_heading_deg, meridian_convergence_deg

    if {"east_m", "north_m"} <= set(df.columns):
        true = grid_to_true_heading_deg(df["heading_deg"], df["east_m"], df["north_m"])
    else:
        true = (df["heading_deg"].to_numpy(float) + meridian_convergence_deg(df["lat"], df["lon"])) % 360.0
    out = df.copy()
    out.insert(list(df.columns).index("heading_deg") + 1, "heading_true_deg", true)
    return out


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
        "times_utc": [iso_utc(departure + dt.timedelta(seconds=t)) for t in times],
        "phase": [str(p) for p in df["phase"]] if "phase" in df else None,
        **(properties or {}),
    }
    feature = {"type": "Feature", "geometry": {"type": "LineString", "coordinates": coords}, "properties": props}
    return json.dumps({"type": "FeatureCollection", "features": [feature]})


def trajectory_czml(df: pd.DataFrame, departure: dt.datetime = DEFAULT_DEPARTURE, name: str = "eVTOL flight") -> str:
    """A time-dynamic CZML document (czml3): the vehicle's sampled position (heights above the WGS84
    ellipsoid: AMSL plus the geoid undulation) and its path."""
    from czml3 import Clock, Document, Packet
    from czml3.properties import Color, Path, Point, PolylineMaterial, Position, SolidColorMaterial
    from czml3.types import TimeInterval

    from uamlit.data.geo import amsl_to_ellipsoidal

    _check(df)
    t_end = departure + dt.timedelta(seconds=float(df["t_s"].iloc[-1]))
    h_ell = amsl_to_ellipsoidal(df["alt_m"], df["lat"], df["lon"])
    samples: list[float] = []
    for r, h in zip(df.itertuples(), h_ell):
        samples += [float(r.t_s), float(r.lon), float(r.lat), round(float(h), 3)]
    interval = TimeInterval(start=departure, end=t_end)
    df = with_true_heading(df)
    extra = {}
    if "heading_true_deg" in df.columns:
        # a sampled custom property (Cesium reads it as a SampledProperty): the heading from true north
        extra["properties"] = {"heading_true_deg": {
            "epoch": iso_utc(departure),
            "number": [v for r in df.itertuples() for v in (float(r.t_s), round(float(r.heading_true_deg), 6))]}}
    doc = Document(packets=[
        Packet(id="document", name=name, version="1.0",
               clock=Clock(interval=interval, currentTime=departure, multiplier=10)),
        Packet(
            id="evtol", name=name, availability=interval,
            position=Position(epoch=departure, cartographicDegrees=samples, interpolationAlgorithm="LINEAR"),
            point=Point(pixelSize=10, color=Color(rgba=[255, 140, 0, 255])),
            path=Path(width=3, leadTime=0, trailTime=float(df["t_s"].iloc[-1]) + 1.0,
                      material=PolylineMaterial(solidColor=SolidColorMaterial(color=Color(rgba=[255, 140, 0, 255])))),
            **extra,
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
        ET.SubElement(track, k("when")).text = iso_utc(departure + dt.timedelta(seconds=float(r.t_s)))
    for r in df.itertuples():
        ET.SubElement(track, f"{{{_GX_NS}}}coord").text = f"{r.lon:.8f} {r.lat:.8f} {r.alt_m:.3f}"
    df = with_true_heading(df)
    if "heading_true_deg" in df.columns:          # heading from true north, as Google Earth expects
        for h in df["heading_true_deg"]:
            ET.SubElement(track, f"{{{_GX_NS}}}angles").text = f"{float(h):.4f} 0 0"
    return ET.tostring(root, encoding="unicode", xml_declaration=True)
