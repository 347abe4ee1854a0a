"""Buildings: load building footprints with the top of each structure above mean sea level.

``load_buildings(path)`` reads

* the shared tall-buildings file (``top_amsl_m`` and ``source`` already present; see its README),
* NYC Open Data *Building Footprints* exports in either schema -- ``height_roof`` + ``ground_elevation``
  or the older ``heightroof`` + ``groundelev``, both in feet, where 0 or empty means unknown -- as
  GeoJSON or as CSV with a WKT geometry column,
* any GeoPackage / GeoParquet / GeoJSON with a ``top_amsl_m`` column (metres).

With no path and no ``$UAMLIT_BUILDINGS``, the embedded default is used: ``data/buildings/nyc_tall_buildings.parquet``
(the project's development file as GeoParquet; provenance and terms in ``data/buildings/README.md``).

It returns a :class:`BuildingData` whose ``buildings`` GeoDataFrame (EPSG:4326) has at least ``id``,
``top_amsl_m`` (NaN when unknown), ``height_known``, ``source`` and the footprint ``geometry``. Invalid
geometries are repaired and counted; unknown heights are counted and reported, never silently dropped.
Every problem raises :class:`BuildingDataError` with the file name and what is wrong.
"""

from __future__ import annotations

import datetime as dt
import json
import os
from dataclasses import dataclass
from pathlib import Path

import geopandas as gpd
import numpy as np
import pandas as pd
import shapely

from uamlit.data.geo import LONLAT_CRS, NYC_BOUNDS
from uamlit.data.scenarios import DATA_DIR

#: Feet to metres.
FT_M = 0.3048
#: Environment variable naming the default building file.
BUILDINGS_ENV = "UAMLIT_BUILDINGS"
#: The building file used when neither a path nor ``$UAMLIT_BUILDINGS`` is given (see its README).
EMBEDDED_BUILDINGS = DATA_DIR / "buildings" / "nyc_tall_buildings.parquet"
#: Key of the GeoParquet file metadata in which uamlit keeps a file's vintage and terms.
_METADATA_KEY = b"uamlit"

#: Open Data height schemas: (roof height column, ground elevation column), both feet.
OPEN_DATA_SCHEMAS = (("height_roof", "ground_elevation"), ("heightroof", "groundelev"))
_WKT_COLUMNS = ("the_geom", "geometry", "wkt", "geom", "WKT")
_ID_COLUMNS = ("id", "bin", "BIN", "doitt_id", "DOITT_ID", "globalid", "OAS", "osm_id")


class BuildingDataError(ValueError):
    """A building file that cannot be used; the message names the file and the problem."""


@dataclass(frozen=True, eq=False)
class BuildingData:
    """Loaded buildings and what the loader had to do to them."""

    buildings: gpd.GeoDataFrame
    path: Path
    #: ``shared_tall``, ``open_data_height_roof``, ``open_data_heightroof`` or ``top_amsl_m``.
    schema: str
    n_features: int
    n_repaired: int
    #: Features whose height (hence top) is unknown; kept with ``top_amsl_m`` = NaN.
    n_unknown_height: int
    #: Open Data features with known roof height but unknown ground elevation (top = roof height).
    n_unknown_ground: int
    #: Features without any polygonal geometry (dropped; counted here).
    n_empty_geometry: int
    #: When the data were surveyed or assembled, as far as the file tells (see :func:`file_vintage`).
    vintage: str = ""

    def report(self) -> str:
        return (
            f"{self.path.name}: {self.n_features} buildings ({self.schema}); "
            f"{self.n_repaired} invalid geometries repaired, {self.n_unknown_height} with unknown height, "
            f"{self.n_unknown_ground} with unknown ground elevation, {self.n_empty_geometry} without geometry"
        )


def buildings_choice(path: str | os.PathLike | None = None) -> str:
    """Which rule picks the building file: ``given``, ``$UAMLIT_BUILDINGS`` or ``embedded default``."""
    if path is not None:
        return "given"
    return f"${BUILDINGS_ENV}" if os.environ.get(BUILDINGS_ENV) else "embedded default"


def resolve_buildings_path(path: str | os.PathLike | None = None) -> Path:
    """The building file: the given path, else ``$UAMLIT_BUILDINGS``, else :data:`EMBEDDED_BUILDINGS`.
    Raises :class:`BuildingDataError` (one line) if the chosen file is missing or is a directory."""
    chosen = path if path is not None else (os.environ.get(BUILDINGS_ENV) or None)
    if chosen is None:
        if not EMBEDDED_BUILDINGS.is_file():
            raise BuildingDataError(
                f"no building file given and the embedded default {EMBEDDED_BUILDINGS} is missing: "
                f"pass --buildings PATH or set {BUILDINGS_ENV}"
            )
        return EMBEDDED_BUILDINGS
    p = Path(chosen).expanduser()
    if p.is_dir():
        raise BuildingDataError(f"building file {p} is a directory, not a file")
    if not p.is_file():
        raise BuildingDataError(f"building file {p} does not exist")
    return p


def file_vintage(p: Path, raw: pd.DataFrame | None = None) -> str:
    """The data's vintage: the ``vintage`` a uamlit GeoParquet file records in its metadata, else the
    latest NYC Open Data edit date in the file, else the file's modification date."""
    if p.suffix.lower() in (".parquet", ".geoparquet"):
        import pyarrow.parquet as pq

        meta = pq.read_schema(p).metadata or {}
        if _METADATA_KEY in meta:
            return str(json.loads(meta[_METADATA_KEY]).get("vintage", ""))
    for col in ("last_edited_date", "lstmoddate"):
        if raw is not None and col in raw.columns:
            latest = pd.to_datetime(raw[col], errors="coerce", utc=True).max()
            if pd.notna(latest):
                return f"NYC Open Data footprints edited up to {latest:%Y-%m-%d}"
    mtime = dt.datetime.fromtimestamp(p.stat().st_mtime, dt.timezone.utc)
    return f"unknown (file modified {mtime:%Y-%m-%d})"


def load_buildings(path: str | os.PathLike | None = None) -> BuildingData:
    """Load a building file (see the module docstring for the accepted formats)."""
    p = resolve_buildings_path(path)
    raw = _read_any(p)
    if len(raw) == 0:
        raise BuildingDataError(f"{p}: the file holds no features")
    raw = _to_lonlat(raw, p)
    schema, top, known, unknown_ground = _heights(raw, p)
    geoms, n_repaired, empty = _repair(raw.geometry.values)
    out = gpd.GeoDataFrame(
        {
            "id": _ids(raw, p),
            "top_amsl_m": top,
            "height_known": known,
            "source": raw["source"].astype(str).values if "source" in raw else _default_source(schema, p),
        },
        geometry=geoms,
        crs=LONLAT_CRS,
    )
    for extra in ("name", "height_agl_m", "ground_elev_m", "ground_elev_source", "geometry_kind"):
        if extra in raw.columns:
            out[extra] = raw[extra].values
    out = out[~empty].reset_index(drop=True)
    _check_coverage(out, p)
    return BuildingData(
        buildings=out,
        path=p,
        schema=schema,
        n_features=len(out),
        n_repaired=int(n_repaired),
        n_unknown_height=int((~out["height_known"]).sum()),
        n_unknown_ground=int(unknown_ground[~empty].sum()),
        n_empty_geometry=int(empty.sum()),
        vintage=file_vintage(p, raw),
    )


def _read_any(p: Path) -> gpd.GeoDataFrame:
    suffix = "".join(p.suffixes[-2:]).lower() if p.suffix.lower() == ".gz" else p.suffix.lower()
    try:
        if suffix in (".csv", ".csv.gz"):
            return _read_csv(p)
        if suffix in (".parquet", ".geoparquet"):
            return gpd.read_parquet(p)
        if suffix.endswith(".gz"):                      # e.g. .geojson.gz: GDAL reads it through /vsigzip/
            return gpd.read_file(f"/vsigzip/{p}")
        return gpd.read_file(p)
    except BuildingDataError:
        raise
    except Exception as exc:  # noqa: BLE001 - any reader failure is a malformed file for the user
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise BuildingDataError(f"{p}: cannot read the file as building footprints ({first})") from exc


def _read_csv(p: Path) -> gpd.GeoDataFrame:
    df = pd.read_csv(p, low_memory=False)
    col = next((c for c in _WKT_COLUMNS if c in df.columns), None)
    if col is None:
        raise BuildingDataError(
            f"{p}: CSV has no WKT geometry column (looked for {', '.join(_WKT_COLUMNS)})"
        )
    try:
        geoms = shapely.from_wkt(df[col].astype("string").fillna("").replace("", None).to_numpy(object))
    except shapely.errors.ShapelyError as exc:
        raise BuildingDataError(f"{p}: column {col!r} holds malformed WKT ({exc})") from exc
    return gpd.GeoDataFrame(df.drop(columns=[col]), geometry=geoms, crs=LONLAT_CRS)


def _to_lonlat(gdf: gpd.GeoDataFrame, p: Path) -> gpd.GeoDataFrame:
    """Reproject a declared CRS to EPSG:4326 and catch coordinates that cannot be degrees."""
    if gdf.crs is not None and not gdf.crs.equals(LONLAT_CRS):
        try:
            gdf = gdf.to_crs(LONLAT_CRS)
        except Exception as exc:  # noqa: BLE001
            raise BuildingDataError(f"{p}: cannot transform CRS {gdf.crs} to {LONLAT_CRS} ({exc})") from exc
    finite = gdf.geometry.values[~gdf.geometry.isna().to_numpy()]
    if len(finite) == 0:
        raise BuildingDataError(f"{p}: no feature has a geometry")
    xmin, ymin, xmax, ymax = shapely.total_bounds(finite)
    if max(abs(xmin), abs(xmax)) > 180 or max(abs(ymin), abs(ymax)) > 90:
        raise BuildingDataError(
            f"{p}: coordinates ({xmin:.0f}..{xmax:.0f}, {ymin:.0f}..{ymax:.0f}) are not degrees: wrong CRS "
            f"(expected longitude/latitude, {LONLAT_CRS}, or a file that declares its CRS)"
        )
    return gdf


def _heights(raw: pd.DataFrame, p: Path) -> tuple[str, np.ndarray, np.ndarray, np.ndarray]:
    """(schema, top_amsl_m, height_known, ground_unknown) from whichever schema the file uses."""
    n = len(raw)
    if "top_amsl_m" in raw.columns:
        top = pd.to_numeric(raw["top_amsl_m"], errors="coerce").to_numpy(float)
        schema = "shared_tall" if "height_agl_m" in raw.columns else "top_amsl_m"
        return schema, top, np.isfinite(top), np.zeros(n, bool)
    for roof_col, ground_col in OPEN_DATA_SCHEMAS:
        if roof_col in raw.columns:
            if ground_col not in raw.columns:
                raise BuildingDataError(f"{p}: has {roof_col!r} but no {ground_col!r} column")
            roof = pd.to_numeric(raw[roof_col], errors="coerce").to_numpy(float)
            ground = pd.to_numeric(raw[ground_col], errors="coerce").to_numpy(float)
            roof_known = np.isfinite(roof) & (roof > 0)
            ground_known = np.isfinite(ground) & (ground > 0)
            # Unknown ground elevation: the top is the roof height above a ground at sea level (counted).
            top = np.where(roof_known, (roof + np.where(ground_known, ground, 0.0)) * FT_M, np.nan)
            return f"open_data_{roof_col}", top, roof_known, roof_known & ~ground_known
    raise BuildingDataError(
        f"{p}: no height column: expected 'top_amsl_m' (metres) or NYC Open Data "
        f"'height_roof'+'ground_elevation' / 'heightroof'+'groundelev' (feet)"
    )


def _repair(geoms: np.ndarray) -> tuple[np.ndarray, int, np.ndarray]:
    """Make geometries valid and polygonal. Returns (geometries, number repaired, empty mask)."""
    geoms = np.asarray(geoms, dtype=object)
    missing = shapely.is_missing(geoms)
    invalid = ~missing & ~shapely.is_valid(np.where(missing, None, geoms))
    fixed = geoms.copy()
    if invalid.any():
        fixed[invalid] = [_polygonal(g) for g in shapely.make_valid(geoms[invalid])]
    polygonal = np.array(
        [g is not None and g.geom_type in ("Polygon", "MultiPolygon") and not g.is_empty for g in fixed]
    )
    return fixed, int(invalid.sum()), ~polygonal


def _polygonal(g: shapely.Geometry) -> shapely.Geometry | None:
    if g.geom_type in ("Polygon", "MultiPolygon"):
        return g
    parts = [q for q in getattr(g, "geoms", []) if q.geom_type in ("Polygon", "MultiPolygon")]
    return shapely.union_all(parts) if parts else None


def _ids(raw: pd.DataFrame, p: Path) -> np.ndarray:
    if "source" in raw.columns and "top_amsl_m" in raw.columns and "height_agl_m" in raw.columns:
        # The shared file: one id column per source.
        src = raw["source"].astype(str)
        keys = {"osm": ("osm_id", "osm"), "nyc_doitt": ("DOITT_ID", "doitt"), "faa": ("OAS", "dof")}
        ids = pd.Series([""] * len(raw), index=raw.index, dtype=object)
        for prefix, (col, tag) in keys.items():
            if col in raw.columns:
                sel = src.str.startswith(prefix)
                vals = raw.loc[sel, col]
                if pd.api.types.is_float_dtype(vals):
                    vals = vals.astype("Int64")
                ids[sel] = tag + ":" + vals.astype(str)
        blank = ids == ""
        ids[blank] = "row:" + pd.Series(np.flatnonzero(blank.to_numpy()), index=ids[blank].index).astype(str)
        # Source ids are not always unique (DoITT placeholders such as DOITT_ID 0): number the repeats.
        rank = ids.groupby(ids).cumcount()
        ids[rank > 0] = ids[rank > 0] + "#" + rank[rank > 0].astype(str)
        return ids.to_numpy(object)
    for col in _ID_COLUMNS:
        if col in raw.columns and raw[col].notna().all() and raw[col].astype(str).is_unique:
            return raw[col].astype(str).to_numpy(object)
    return np.array([f"row:{i}" for i in range(len(raw))], dtype=object)


def covers(buildings: gpd.GeoDataFrame, lat: float, lon: float) -> bool:
    """Whether a point lies inside the area the building data covers: its bounding box (EPSG:4326)."""
    lon0, lat0, lon1, lat1 = buildings.total_bounds
    return bool(lat0 <= lat <= lat1 and lon0 <= lon <= lon1)


def _default_source(schema: str, p: Path) -> str:
    return "nyc_open_data_footprints" if schema.startswith("open_data") else p.stem


def _check_coverage(gdf: gpd.GeoDataFrame, p: Path) -> None:
    if len(gdf) == 0:
        raise BuildingDataError(f"{p}: no feature has a usable polygon footprint")
    lon0, lat0, lon1, lat1 = NYC_BOUNDS
    xmin, ymin, xmax, ymax = gdf.total_bounds
    inside = not (xmax < lon0 or xmin > lon1 or ymax < lat0 or ymin > lat1)
    if inside:
        return
    swapped = not (ymax < lon0 or ymin > lon1 or xmax < lat0 or xmin > lat1)
    if swapped:
        raise BuildingDataError(
            f"{p}: coordinates look like (latitude, longitude); GeoJSON needs (longitude, latitude): "
            "latitude and longitude are swapped"
        )
    raise BuildingDataError(
        f"{p}: the footprints (lon {xmin:.3f}..{xmax:.3f}, lat {ymin:.3f}..{ymax:.3f}) are not in "
        f"New York City (lon {lon0}..{lon1}, lat {lat0}..{lat1})"
    )
