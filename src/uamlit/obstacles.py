"""Obstacles at a cruise altitude (Section III-A, ``GetObstacles``).

A building is an obstacle for cruise altitude ``h_c`` when its top plus the vertical buffer exceeds
``h_c`` (``top_amsl_m + L_v > h_c``). Its planform is buffered laterally by ``L_l`` and kept when the
buffered planform touches the corridor rectangle. The real planform shapes are kept (no hulls, no
circles): later stages need them exactly.

The lateral buffer is a polygon. A round buffer approximated by a polygon with ``q`` segments per
quarter circle lies *inside* the true Minkowski sum by up to ``L_l (1 - cos(pi / 4q))``; uamlit instead
buffers by ``L_l / cos(pi / 4q)``, so that the polygonal buffer *contains* the true ``L_l`` buffer and the
obstacles are never smaller than the paper's.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import geopandas as gpd
import numpy as np
import shapely

from uamlit.geo import LONLAT_CRS, PLANAR_CRS, CorridorGeometry
from uamlit.io import atomic_write_text
from uamlit.params import Limits


@dataclass(frozen=True)
class ObstacleOptions:
    """How obstacles are built from buildings."""

    #: Segments per quarter circle of the lateral buffer's rounded corners.
    buffer_quad_segs: int = 4
    #: Buildings of unknown height: ``"exclude"`` (counted and reported) or ``"obstacle"`` (treated as
    #: taller than any cruise altitude, the conservative choice).
    unknown_height: Literal["exclude", "obstacle"] = "exclude"


@dataclass(frozen=True, eq=False)
class ObstacleSet:
    """The buffered obstacles of one cruise corridor at one altitude, in EPSG:32118 metres."""

    altitude_m: float
    corridor: CorridorGeometry
    #: Columns ``id``, ``top_amsl_m``, ``source`` and the buffered planform ``geometry`` (EPSG:32118).
    gdf: gpd.GeoDataFrame
    #: Buildings of unknown height touching the corridor (excluded or included per the options).
    n_unknown_height: int = 0

    @property
    def count(self) -> int:
        """The paper's "# obs.": buildings whose buffered planform touches the corridor."""
        return len(self.gdf)

    @property
    def polygons(self) -> list[shapely.Polygon]:
        """Every buffered planform as single polygons (multi-part planforms exploded)."""
        return [p for g in self.gdf.geometry.values for p in getattr(g, "geoms", [g])]

    @property
    def union(self) -> shapely.Geometry:
        return shapely.union_all(self.gdf.geometry.values)

    def to_lonlat(self) -> gpd.GeoDataFrame:
        return self.gdf.to_crs(LONLAT_CRS)

    def contains_point(self, xy: tuple[float, float]) -> list[str]:
        """Ids of the obstacles whose buffered planform contains the planar point (boundary included)."""
        pt = shapely.Point(xy)
        hits = shapely.intersects(self.gdf.geometry.values, pt)
        return [str(i) for i in self.gdf["id"].values[hits]]

    def save(self, path: str | Path) -> None:
        """Write the set as JSON (planar WKB, full precision), atomically."""
        data = {
            "altitude_m": self.altitude_m,
            "corridor": {"start": self.corridor.start, "goal": self.corridor.goal,
                         "half_width_m": self.corridor.half_width_m, "end_margin_m": self.corridor.end_margin_m},
            "n_unknown_height": self.n_unknown_height,
            "id": [str(i) for i in self.gdf["id"]],
            "top_amsl_m": [float(t) for t in self.gdf["top_amsl_m"]],
            "source": [str(s) for s in self.gdf["source"]],
            "wkb": [g.wkb_hex for g in self.gdf.geometry.values],
        }
        atomic_write_text(path, json.dumps(data))

    @classmethod
    def load(cls, path: str | Path) -> "ObstacleSet":
        data = json.loads(Path(path).read_text())
        c = data["corridor"]
        corridor = CorridorGeometry(tuple(c["start"]), tuple(c["goal"]), c["half_width_m"], c["end_margin_m"])
        gdf = gpd.GeoDataFrame(
            {"id": data["id"], "top_amsl_m": data["top_amsl_m"], "source": data["source"]},
            geometry=shapely.from_wkb(data["wkb"]) if data["wkb"] else [],
            crs=PLANAR_CRS,
        )
        return cls(float(data["altitude_m"]), corridor, gdf, int(data["n_unknown_height"]))


def obstacles_at_altitude(
    buildings: gpd.GeoDataFrame,
    corridor: CorridorGeometry,
    altitude_m: float,
    limits: Limits | None = None,
    options: ObstacleOptions | None = None,
) -> ObstacleSet:
    """The buffered building planforms that are obstacles for a cruise at ``altitude_m`` in ``corridor``.

    ``buildings`` is the GeoDataFrame of :func:`uamlit.buildings.load_buildings` (EPSG:4326).
    """
    limits = limits or Limits()
    options = options or ObstacleOptions()
    limits.check_altitude(altitude_m)
    top = buildings["top_amsl_m"].to_numpy(float)
    unknown = ~np.isfinite(top)
    tall = np.isfinite(top) & (top + limits.vertical_buffer_m > altitude_m)
    if options.unknown_height == "obstacle":
        tall |= unknown
    keep = tall | unknown
    sub = buildings.loc[keep, ["id", "top_amsl_m", "source", "geometry"]].to_crs(PLANAR_CRS)
    rect = corridor.polygon
    near = shapely.dwithin(sub.geometry.values, rect, limits.lateral_buffer_m)
    sub = sub[near]
    is_unknown = ~np.isfinite(sub["top_amsl_m"].to_numpy(float))
    n_unknown = int(is_unknown.sum())
    if options.unknown_height == "exclude":
        sub = sub[~is_unknown]
    q = options.buffer_quad_segs
    distance = limits.lateral_buffer_m / math.cos(math.pi / (4 * q))
    buffered = shapely.buffer(sub.geometry.values, distance, quad_segs=q)
    touches = shapely.intersects(buffered, rect)
    gdf = gpd.GeoDataFrame(
        {"id": sub["id"].values[touches], "top_amsl_m": sub["top_amsl_m"].values[touches],
         "source": sub["source"].values[touches]},
        geometry=buffered[touches],
        crs=PLANAR_CRS,
    ).sort_values("top_amsl_m", ascending=False, kind="stable").reset_index(drop=True)
    return ObstacleSet(float(altitude_m), corridor, gdf, n_unknown)
