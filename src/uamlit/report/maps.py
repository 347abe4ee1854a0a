"""Interactive folium maps of corridors, obstacles, regions and trajectories (EPSG:4326 on screen)."""

from __future__ import annotations

from typing import Iterable, Sequence

import folium
import geopandas as gpd
import matplotlib as mpl
import numpy as np
import shapely

from uamlit.data.geo import LONLAT_CRS, PLANAR_CRS, to_latlon
from uamlit.data.obstacles import ObstacleSet
from uamlit.data.scenarios import Scenario

HEIGHT_CMAP = "viridis"


def _lonlat(geoms: Sequence[shapely.Geometry]) -> gpd.GeoSeries:
    return gpd.GeoSeries(list(geoms), crs=PLANAR_CRS).to_crs(LONLAT_CRS)


def height_colour(values: np.ndarray, vmin: float, vmax: float) -> list[str]:
    cmap = mpl.colormaps[HEIGHT_CMAP]
    span = max(vmax - vmin, 1e-9)
    return [mpl.colors.to_hex(cmap((v - vmin) / span)) for v in np.asarray(values, float)]


def corridor_map(obstacles: ObstacleSet, *, zoom_start: int = 12, tiles: str | None = "OpenStreetMap") -> folium.Map:
    """A folium map of the corridor rectangle, its end points and the obstacles coloured by top height."""
    corridor = obstacles.corridor
    rect = _lonlat([corridor.polygon]).iloc[0]
    lat_c, lon_c = rect.centroid.y, rect.centroid.x
    m = folium.Map(location=[lat_c, lon_c], zoom_start=zoom_start, tiles=tiles, control_scale=True)
    folium.GeoJson(rect.__geo_interface__, name="corridor",
                   style_function=lambda _: {"color": "#444", "weight": 1.5, "fill": False, "dashArray": "6 4"}).add_to(m)
    gdf = obstacles.to_lonlat()
    if len(gdf):
        tops = gdf["top_amsl_m"].to_numpy(float)
        gdf = gdf.assign(colour=height_colour(tops, np.nanmin(tops), np.nanmax(tops)))
        folium.GeoJson(
            gdf[["id", "top_amsl_m", "source", "colour", "geometry"]].to_json(drop_id=True), name="obstacles",
            style_function=lambda f: {"color": f["properties"]["colour"], "fillColor": f["properties"]["colour"],
                                      "weight": 1, "fillOpacity": 0.6},
            tooltip=folium.GeoJsonTooltip(["id", "top_amsl_m", "source"], aliases=["id", "top AMSL (m)", "source"]),
        ).add_to(m)
    for (e, n), label, colour in ((corridor.start, "origin", "green"), (corridor.goal, "destination", "red")):
        lat, lon = to_latlon(e, n)
        folium.CircleMarker([float(lat), float(lon)], radius=7, color=colour, fill=True, fill_opacity=1,
                            tooltip=label).add_to(m)
    m.fit_bounds([[rect.bounds[1], rect.bounds[0]], [rect.bounds[3], rect.bounds[2]]])
    folium.LayerControl(collapsed=True).add_to(m)
    return m


def add_polygons(m: folium.Map, geoms: Sequence[shapely.Geometry], name: str, colour: str,
                 tooltips: Sequence[str] | None = None, fill_opacity: float = 0.1) -> None:
    """Add planar polygons (EPSG:32118) to a folium map as one layer."""
    gdf = gpd.GeoDataFrame({"tip": list(tooltips) if tooltips else [name] * len(geoms)},
                           geometry=list(geoms), crs=PLANAR_CRS).to_crs(LONLAT_CRS)
    folium.GeoJson(gdf.to_json(drop_id=True), name=name,
                   style_function=lambda _: {"color": colour, "weight": 1, "fillOpacity": fill_opacity},
                   tooltip=folium.GeoJsonTooltip(["tip"], labels=False)).add_to(m)


def add_path(m: folium.Map, xy: np.ndarray, name: str, colour: str = "orange", weight: float = 3) -> None:
    lat, lon = to_latlon(np.asarray(xy)[:, 0], np.asarray(xy)[:, 1])
    folium.PolyLine(list(zip(lat.tolist(), lon.tolist())), color=colour, weight=weight, tooltip=name).add_to(
        folium.FeatureGroup(name=name).add_to(m))


def regions_map(regions, obstacles: ObstacleSet, highlight: Sequence[int] = ()) -> folium.Map:
    """Obstacles, IRIS regions (highlighted ones in blue) on a folium map."""
    m = corridor_map(obstacles)
    hl = set(int(i) for i in highlight)
    add_polygons(m, [r.polygon for r in regions if int(r.id) not in hl], "regions", "green",
                 [f"region {r.id}, {r.area_m2 / 1e6:.3f} km²" for r in regions if int(r.id) not in hl])
    if hl:
        add_polygons(m, [r.polygon for r in regions if int(r.id) in hl], "selected regions", "blue",
                     [f"region {r.id}" for r in regions if int(r.id) in hl], fill_opacity=0.25)
    return m


def trajectory_map(traj, regions, obstacles: ObstacleSet, highlight: Sequence[int] = (),
                   departure_iso: str = "2026-01-01T12:00:00") -> folium.Map:
    """The cruise over regions and obstacles, with a time slider that plays the flight
    (folium's TimestampedGeoJson)."""
    import datetime as dt

    from folium.plugins import TimestampedGeoJson

    m = regions_map(regions, obstacles, highlight) if regions is not None else corridor_map(obstacles)
    add_path(m, traj.cruise_xy(), "cruise")
    t0 = dt.datetime.fromisoformat(departure_iso)
    feats = [{
        "type": "Feature",
        "geometry": {"type": "Point", "coordinates": [float(lo), float(la)]},
        "properties": {"time": (t0 + dt.timedelta(seconds=float(t))).isoformat(),
                       "popup": f"t = {t:.0f} s, {ph}, altitude {h:.0f} m",
                       "icon": "circle", "iconstyle": {"color": "darkorange", "fillColor": "orange", "radius": 6}},
    } for t, la, lo, h, ph in zip(traj.t_s, traj.lat, traj.lon, traj.alt_m, traj.phase)]
    TimestampedGeoJson({"type": "FeatureCollection", "features": feats}, period="PT10S", duration="PT10S",
                       add_last_point=True, auto_play=False, loop=False, transition_time=100).add_to(m)
    return m


def routes_map(scenarios: Iterable[Scenario], location: Sequence[float] = (40.72, -73.87),
               zoom_start: int = 11) -> folium.Map:
    """Each origin of ``scenarios`` (one per ``origin_id``, the last of its scenarios) on a folium map: a
    marker and the straight line to its destination, both with the origin's id and name as tooltip."""
    m = folium.Map(location=list(location), zoom_start=zoom_start)
    for s in {s.origin_id: s for s in scenarios}.values():
        tip = f"origin {s.origin_id}: {s.name}"
        folium.PolyLine([(s.origin_lat, s.origin_lon), (s.dest_lat, s.dest_lon)], tooltip=tip,
                        weight=3).add_to(m)
        folium.Marker((s.origin_lat, s.origin_lon), tooltip=tip).add_to(m)
    return m


def atlas_map(routes: gpd.GeoDataFrame, vertiports: Sequence, value: str = "flight_time_s",
              label: str = "flight time, s", zoom_start: int = 11) -> folium.Map:
    """The atlas's flown routes on a folium map, one layer per cruise altitude, each route coloured by
    ``value`` (a column of ``routes``, EPSG:4326 tracks with ``altitude_m`` and ``status``; only ``ok``
    rows are drawn), with the vertiports as markers (their name, kind and pads as tooltip) and a legend."""
    import branca.colormap as bcm

    ok = routes[routes["status"] == "ok"]
    vals = ok[value].to_numpy(float)
    lo, hi = (float(np.nanmin(vals)), float(np.nanmax(vals))) if len(vals) else (0.0, 1.0)
    cmap = bcm.LinearColormap(["#440154", "#21918c", "#fde725"], vmin=lo, vmax=max(hi, lo + 1e-9), caption=label)
    lat0 = float(np.mean([v.lat for v in vertiports])) if len(vertiports) else 40.72
    lon0 = float(np.mean([v.lon for v in vertiports])) if len(vertiports) else -73.9
    m = folium.Map(location=[lat0, lon0], zoom_start=zoom_start, control_scale=True)
    for h, group in ok.groupby("altitude_m", sort=True):
        layer = folium.FeatureGroup(name=f"{h:g} m", show=bool(h == ok["altitude_m"].min()))
        for row in group.itertuples():
            xy = np.asarray(row.geometry.coords)
            folium.PolyLine([(float(la), float(lo_)) for lo_, la, *_ in xy], color=cmap(getattr(row, value)),
                            weight=2, opacity=0.8,
                            tooltip=f"{row.origin_id} -> {row.dest_id} at {h:g} m: {getattr(row, value):.0f}").add_to(layer)
        layer.add_to(m)
    for v in vertiports:
        folium.CircleMarker([v.lat, v.lon], radius=4 + v.pads, color="black", weight=1, fill=True,
                            fill_color="white", fill_opacity=1,
                            tooltip=f"{v.name} ({v.kind}, {v.pads} pads)").add_to(m)
    cmap.add_to(m)
    folium.LayerControl(collapsed=False).add_to(m)
    return m
