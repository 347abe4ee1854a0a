"""Vertiports: the sites of the atlas (issue 23), read from ``data/vertiports.csv``, and their checks.

One row per site: ``id``, ``name``, ``borough`` (optional), ``lat``, ``lon`` (degrees, WGS84),
``ground_elev_m`` (m above mean sea level), ``pads`` (an integer >= 1), ``kind`` (``heliport``,
``airport`` or ``illustrative``), ``source`` (where the position and the elevation come from),
``pads_source`` (where the pad count comes from), and the check columns ``check_ground``,
``check_<altitude>`` (e.g. ``check_136``).

The real heliports and airports are those of ``data/places.csv`` with its FAA positions, elevations and
source text. Every other site is *illustrative*: a pier, a park or a waterfront lot chosen where demand
would be, with no authority behind it, and says so in ``kind`` and in ``source``. No pad count of the file
comes from an authority (none is published in the repository's data); ``pads_source`` says so.

The check columns are computed, never typed: :func:`write_checks` (``python -m uamlit.data.vertiports``)
recomputes them with :func:`check_vertiport` from a building file (the embedded one by default). A site
is checked as :func:`uamlit.pipeline.prepare` checks a flight's end point:

* *coverage*: the site lies in the bounding box of the building data (``pipeline.check_coverage``);
  outside it nothing is known, and every check says ``outside the building data``;
* *ground*: the point is in no building footprint of the file (DOF obstacles are circles there). The
  embedded file holds only tall buildings (top >= 60 m AMSL or >= 50 m above ground): a site free at the
  ground of that file may still be on a low roof or a street, which the file cannot tell;
* *each cruise altitude* ``h``: the point is in no buffered obstacle of
  :func:`uamlit.data.obstacles.obstacles_at_altitude` (a building whose top + ``L_v`` = 50 m exceeds ``h``,
  its planform buffered by ``L_l`` = 25 m, polygonal and containing the round buffer), and at least
  :data:`uamlit.margins.OBSTACLE_MARGIN_M` from every one (the OCP keeps that margin; ``prepare`` refuses an
  end point closer).

Verdicts are short strings: ``free``, ``inside <id> '<name>' (footprint)``, ``inside <id> (buffered)``,
``1.3 m from <id> (buffered), under the 2 m margin``, ``outside the building data``, ``ground at or above
the altitude``.
"""

from __future__ import annotations

import argparse
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import geopandas as gpd
import numpy as np
import pandas as pd
import shapely

from uamlit.data.buildings import BuildingData, covers
from uamlit.data.geo import NYC_BOUNDS, CorridorGeometry, to_planar
from uamlit.data.obstacles import ObstacleOptions, obstacles_at_altitude
from uamlit.data.scenarios import DATA_DIR, ELEVATION_RANGE_M
from uamlit.io import atomic_write_text, read_csv_strings
from uamlit.margins import OBSTACLE_MARGIN_M
from uamlit.params import Limits

__all__ = ["ATLAS_ALTITUDES_M", "DEFAULT_VERTIPORTS", "KINDS", "REQUIRED_COLUMNS", "Vertiport", "check_columns",
           "check_vertiport", "compute_checks", "load_vertiports", "write_checks"]

#: The committed vertiport file.
DEFAULT_VERTIPORTS = DATA_DIR / "vertiports.csv"
#: The cruise altitudes of the atlas, m AMSL: the check columns of the committed file.
ATLAS_ALTITUDES_M: tuple[float, ...] = (136.0, 150.0, 200.0, 300.0, 450.0)
#: What a site is: a real heliport or airport of ``data/places.csv``, or an illustrative site.
KINDS = ("heliport", "airport", "illustrative")
#: The columns every vertiport file must have (``borough`` and the check columns are optional).
REQUIRED_COLUMNS = ("id", "name", "lat", "lon", "ground_elev_m", "pads", "kind", "source", "pads_source")
#: The verdict of a check that passed.
FREE = "free"
#: The verdict of every check of a site outside the building data's coverage.
OUTSIDE = "outside the building data"
#: Half-size of the small corridor put around a site for :func:`obstacles_at_altitude`, m, and the box
#: of buildings handed to it, degrees (about 1.7 km: the obstacles near a site, the neighbours the
#: unknown-height rule looks at within 100 m of them, and more).
_PROBE_M = 100.0
_NEAR_DEG = 0.02


@dataclass(frozen=True)
class Vertiport:
    """One site of ``data/vertiports.csv`` (see the module docstring)."""

    id: str
    name: str
    lat: float
    lon: float
    ground_elev_m: float
    pads: int
    kind: str
    source: str
    pads_source: str
    borough: str = ""
    #: The file's check columns as ``(column, verdict)`` pairs, in file order (``()`` if it has none).
    checks: tuple[tuple[str, str], ...] = ()

    @property
    def latlon(self) -> tuple[float, float]:
        return self.lat, self.lon

    @property
    def verdicts(self) -> dict[str, str]:
        """The file's check columns, ``{"check_ground": "free", "check_136": ...}``."""
        return dict(self.checks)

    @property
    def illustrative(self) -> bool:
        return self.kind == "illustrative"


def check_columns(altitudes_m: Iterable[float] = ATLAS_ALTITUDES_M) -> list[str]:
    """The check columns for these altitudes: ``check_ground``, ``check_136``, ..."""
    return ["check_ground"] + [f"check_{float(h):g}" for h in altitudes_m]


# --------------------------------------------------------------------------------------------------
# Reading and validating
# --------------------------------------------------------------------------------------------------
def _read_table(path: Path) -> pd.DataFrame:
    return read_csv_strings(path, "vertiport file", ValueError)


def _number(text: str, path: Path, where: str, column: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{path}: {where}: {column} {text!r} is not a number") from None
    if not math.isfinite(value):
        raise ValueError(f"{path}: {where}: {column} {text!r} is not a finite number")
    return value


def _parse_row(r: dict[str, str], path: Path, where: str, checks: Sequence[str]) -> Vertiport:
    lat = _number(r["lat"], path, where, "lat")
    lon = _number(r["lon"], path, where, "lon")
    lon0, lat0, lon1, lat1 = NYC_BOUNDS
    if not (lat0 <= lat <= lat1 and lon0 <= lon <= lon1):
        swapped = " (latitude and longitude swapped?)" if (lat0 <= lon <= lat1 and lon0 <= lat <= lon1) else ""
        raise ValueError(f"{path}: {where}: {lat:g},{lon:g} is outside the NYC area "
                         f"(lat {lat0}..{lat1}, lon {lon0}..{lon1}){swapped}")
    elev = _number(r["ground_elev_m"], path, where, "ground_elev_m")
    lo, hi = ELEVATION_RANGE_M
    if not lo <= elev <= hi:
        raise ValueError(f"{path}: {where}: ground_elev_m {elev:g} m is outside the plausible NYC range "
                         f"{lo:g}..{hi:g} m AMSL")
    try:
        pads = int(r["pads"].strip())
    except ValueError:
        raise ValueError(f"{path}: {where}: pads {r['pads']!r} is not an integer") from None
    if pads < 1:
        raise ValueError(f"{path}: {where}: pads {pads} is not an integer >= 1")
    kind = r["kind"].strip()
    if kind not in KINDS:
        raise ValueError(f"{path}: {where}: kind {r['kind']!r} is not one of {', '.join(KINDS)}")
    for column in ("name", "source", "pads_source"):
        if not r[column].strip():
            raise ValueError(f"{path}: {where}: empty {column} (every site says what it is and where it comes from)")
    if kind == "illustrative" and "illustrative" not in r["source"].lower():
        raise ValueError(f"{path}: {where}: kind is illustrative but its source does not say 'illustrative'")
    return Vertiport(id=r["id"].strip(), name=r["name"].strip(), lat=lat, lon=lon, ground_elev_m=elev, pads=pads,
                     kind=kind, source=r["source"].strip(), pads_source=r["pads_source"].strip(),
                     borough=r.get("borough", "").strip(), checks=tuple((c, r[c].strip()) for c in checks))


def load_vertiports(path: str | os.PathLike = DEFAULT_VERTIPORTS) -> tuple[Vertiport, ...]:
    """The sites of a vertiport file, in file order. Every problem (unreadable file, missing column, empty
    or repeated id, a coordinate that is not a finite number or not in NYC, an implausible elevation,
    ``pads`` not an integer >= 1, an unknown ``kind``, an empty ``name``/``source``/``pads_source``, an
    illustrative site whose source does not say so) raises ``ValueError`` with one line naming the file,
    the row (its line in the file) and id, and the problem."""
    path = Path(path)
    df = _read_table(path)
    missing = [c for c in REQUIRED_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"{path}: missing column(s) {', '.join(missing)} (a vertiport file has "
                         f"{', '.join(REQUIRED_COLUMNS)})")
    if len(df) == 0:
        raise ValueError(f"{path}: the file holds no vertiport")
    checks = [c for c in df.columns if c.startswith("check_")]
    seen: dict[str, int] = {}
    out = []
    for i, r in enumerate(df.to_dict("records")):
        line = i + 2
        vid = r["id"].strip()
        if not vid:
            raise ValueError(f"{path}: row {line}: empty id")
        if vid in seen:
            raise ValueError(f"{path}: row {line}: id {vid!r} repeats row {seen[vid]}")
        seen[vid] = line
        out.append(_parse_row(r, path, f"row {line} (id {vid!r})", checks))
    return tuple(out)


# --------------------------------------------------------------------------------------------------
# Checking a site against the building data
# --------------------------------------------------------------------------------------------------
def _frame(buildings: BuildingData | gpd.GeoDataFrame) -> gpd.GeoDataFrame:
    return buildings.buildings if isinstance(buildings, BuildingData) else buildings


def _label(row_id: object, name: object) -> str:
    name = "" if name is None or (isinstance(name, float) and math.isnan(name)) else str(name).strip()
    return f"{row_id} '{name}'" if name and name.lower() not in ("nan", "none") else str(row_id)


def check_vertiport(v: Vertiport, buildings: BuildingData | gpd.GeoDataFrame, altitudes_m: Iterable[float],
                    limits: Limits | None = None, options: ObstacleOptions | None = None) -> dict[str, str]:
    """The verdicts of a site (see the module docstring): ``{"check_ground": ..., "check_136": ...}``, one
    per altitude of ``altitudes_m`` (m AMSL, each within the limits' ``[h_min, h_max]``). ``buildings``:
    what :func:`uamlit.data.buildings.load_buildings` returns, or its frame (EPSG:4326)."""
    limits = limits or Limits()
    altitudes = [float(h) for h in altitudes_m]
    for h in altitudes:
        limits.check_altitude(h)
    keys = check_columns(altitudes)
    gdf = _frame(buildings)
    if not covers(gdf, v.lat, v.lon):   # as uamlit.pipeline.check_coverage decides
        return dict.fromkeys(keys, OUTSIDE)
    bounds = shapely.bounds(np.asarray(gdf.geometry.values, dtype=object))
    near = ((bounds[:, 0] <= v.lon + _NEAR_DEG) & (bounds[:, 2] >= v.lon - _NEAR_DEG)
            & (bounds[:, 1] <= v.lat + _NEAR_DEG) & (bounds[:, 3] >= v.lat - _NEAR_DEG))
    sub = gdf[near]
    out: dict[str, str] = {}
    pt = shapely.Point(v.lon, v.lat)
    hits = np.flatnonzero(shapely.intersects(np.asarray(sub.geometry.values, dtype=object), pt))
    if len(hits):
        k = hits[0]
        names = sub["name"].to_numpy(object) if "name" in sub.columns else [None] * len(sub)
        more = f" and {len(hits) - 1} more" if len(hits) > 1 else ""
        out["check_ground"] = f"inside {_label(sub['id'].to_numpy(object)[k], names[k])} (footprint){more}"
    else:
        out["check_ground"] = FREE
    x, y = (float(c) for c in to_planar(v.lat, v.lon))
    corridor = CorridorGeometry((x - _PROBE_M / 2, y), (x + _PROBE_M / 2, y), _PROBE_M, _PROBE_M)
    for key, h in zip(keys[1:], altitudes):
        if v.ground_elev_m >= h:
            out[key] = "ground at or above the altitude"
            continue
        obs = obstacles_at_altitude(sub, corridor, h, limits, options)
        inside = obs.contains_point((x, y))
        if inside:
            more = f" and {len(inside) - 1} more" if len(inside) > 1 else ""
            out[key] = f"inside {inside[0]} (buffered){more}"
            continue
        dist = obs.distances_m((x, y)) if len(obs.gdf) else np.empty(0)
        k = int(np.argmin(dist)) if dist.size else -1
        if k >= 0 and dist[k] < OBSTACLE_MARGIN_M:
            out[key] = (f"{dist[k]:.1f} m from {obs.gdf['id'].iloc[k]} (buffered), under the "
                        f"{OBSTACLE_MARGIN_M:g} m margin")
        else:
            out[key] = FREE
    return out


def compute_checks(sites: Sequence[Vertiport], buildings: BuildingData | gpd.GeoDataFrame | None = None,
                   altitudes_m: Iterable[float] = ATLAS_ALTITUDES_M) -> dict[str, dict[str, str]]:
    """:func:`check_vertiport` of every site, by id (``buildings`` None: the embedded building file)."""
    if buildings is None:
        from uamlit.data.buildings import load_buildings

        buildings = load_buildings(None)
    gdf = _frame(buildings)
    altitudes = tuple(altitudes_m)
    return {v.id: check_vertiport(v, gdf, altitudes) for v in sites}


def write_checks(path: str | os.PathLike = DEFAULT_VERTIPORTS,
                 buildings: BuildingData | gpd.GeoDataFrame | None = None,
                 altitudes_m: Iterable[float] = ATLAS_ALTITUDES_M,
                 out: str | os.PathLike | None = None) -> pd.DataFrame:
    """Recompute the check columns of a vertiport file (replacing any old ``check_*`` columns) and write
    the file (to ``out``, default in place, atomically); every other cell is kept as it is written.
    ``buildings`` None: the embedded building file. Returns the table written."""
    path = Path(path)
    sites = load_vertiports(path)
    altitudes = tuple(altitudes_m)
    results = compute_checks(sites, buildings, altitudes)
    df = _read_table(path)
    df = df[[c for c in df.columns if not c.startswith("check_")]]
    for col in check_columns(altitudes):
        df[col] = [results[v.id][col] for v in sites]
    atomic_write_text(out if out is not None else path, df.to_csv(index=False, lineterminator="\n"))
    return df


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m uamlit.data.vertiports [FILE] [--buildings PATH] [--altitudes 136,150,200,300]``."""
    ap = argparse.ArgumentParser(prog="python -m uamlit.data.vertiports",
                                 description="Recompute the check columns of a vertiport file.")
    ap.add_argument("file", nargs="?", default=str(DEFAULT_VERTIPORTS))
    ap.add_argument("--buildings", default=None, help="building file (default: $UAMLIT_BUILDINGS or the embedded one)")
    ap.add_argument("--altitudes", default=",".join(f"{h:g}" for h in ATLAS_ALTITUDES_M))
    args = ap.parse_args(argv)
    from uamlit.data.buildings import load_buildings

    altitudes = tuple(float(h) for h in args.altitudes.split(","))
    df = write_checks(args.file, load_buildings(args.buildings), altitudes)
    cols = check_columns(altitudes)
    not_free = [(r["id"], c, r[c]) for r in df.to_dict("records") for c in cols if r[c] != FREE]
    print(f"{args.file}: {len(df)} sites, {len(df) * len(cols) - len(not_free)} of {len(df) * len(cols)} checks free")
    for vid, col, verdict in not_free:
        print(f"  {vid} {col}: {verdict}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
