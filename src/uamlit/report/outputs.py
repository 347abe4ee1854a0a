"""The files a plan writes into its output folder (all GeoJSON in EPSG:4326), written all-or-nothing."""

from __future__ import annotations

import datetime as dt
import json
from pathlib import Path

import geopandas as gpd
import shapely

from uamlit.data.geo import LONLAT_CRS, PLANAR_CRS, to_latlon
from uamlit.io import atomic_write_text, staged_dir


def obstacles_geojson(obstacles) -> str:
    """The buffered obstacles (id, top_amsl_m, source)."""
    return obstacles.to_lonlat()[["id", "top_amsl_m", "source", "geometry"]].to_json(drop_id=True)


def regions_geojson(decomposition) -> str:
    """Each IRIS region as a Feature with its id, seed (lat/lon), area (m^2) and iteration count."""
    regions = decomposition.regions
    lat, lon = to_latlon([r.seed[0] for r in regions], [r.seed[1] for r in regions])
    gdf = gpd.GeoDataFrame(
        {"id": [int(r.id) for r in regions], "seed_lat": lat.round(7), "seed_lon": lon.round(7),
         "area_m2": [round(r.area_m2, 1) for r in regions], "iterations": [int(r.iterations) for r in regions]},
        geometry=[r.polygon for r in regions], crs=PLANAR_CRS,
    ).to_crs(LONLAT_CRS)
    return gdf.to_json(drop_id=True)


def candidates_geojson(gcs_result) -> str:
    """Each GCS candidate's geometric path as a LineString with its region ids and estimated time."""
    cands = gcs_result.candidates
    gdf = gpd.GeoDataFrame(
        {"rank": [int(c.rank) for c in cands], "region_ids": [json.dumps([int(i) for i in c.region_ids]) for c in cands],
         "time_s": [round(float(c.time_s), 3) for c in cands], "length_m": [round(float(c.length_m), 1) for c in cands]},
        geometry=[shapely.LineString(c.path) for c in cands], crs=PLANAR_CRS,
    ).to_crs(LONLAT_CRS)
    return gdf.to_json(drop_id=True)


def write_plan(result, out: str | Path, formats: tuple[str, ...] = ("czml", "kml"),
               departure: dt.datetime | None = None) -> list[Path]:
    """Write every file of a :class:`uamlit.pipeline.PlanResult` into ``out``; nothing if anything fails.
    ``departure`` (UTC) is the epoch of the time-stamped files (default :data:`uamlit.report.exports.DEFAULT_DEPARTURE`)."""
    from uamlit.report import exports
    departure = departure or exports.DEFAULT_DEPARTURE

    files: dict[str, str] = {"obstacles.geojson": obstacles_geojson(result.prepared.obstacles)}
    if result.decomposition is not None:
        files["regions.geojson"] = regions_geojson(result.decomposition)
    if result.gcs is not None:
        files["candidates.geojson"] = candidates_geojson(result.gcs)
    traj = result.trajectory
    if traj is not None:
        df = exports.with_true_heading(traj.to_dataframe())    # heading_true_deg next to the grid heading_deg
        files["trajectory.csv"] = df.drop(columns=[c for c in ("induced_velocity_ms",) if c in df]).to_csv(
            index=False, float_format="%.6f")
        props = {"method": result.method, "status": result.status, "flight_time_s": result.flight_time_s}
        files["trajectory.geojson"] = exports.trajectory_geojson(df, departure, properties=props)
        if "czml" in formats:
            files["trajectory.czml"] = exports.trajectory_czml(df, departure, name=f"uamlit {result.method}")
        if "kml" in formats:
            files["trajectory.kml"] = exports.trajectory_kml(df, departure, name=f"uamlit {result.method}")
    files["summary.json"] = json.dumps({**result.summary(), "departure_utc": exports.iso_utc(departure)}, indent=2)
    with staged_dir(out) as tmp:
        for name, text in files.items():
            atomic_write_text(tmp / name, text)
    return [Path(out) / n for n in files]
