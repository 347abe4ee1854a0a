"""Interactive folium maps of corridors, obstacles, regions and trajectories (EPSG:4326 on screen)."""

from __future__ import annotations

from typing import Sequence

import folium
import geopandas as gpd
import matplotlib as mpl
import numpy as np
import shapely

from uamlit.geo import LONLAT_CRS, PLANAR_CRS, to_latlon
from uamlit.obstacles import ObstacleSet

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
