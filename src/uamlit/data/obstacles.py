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
from typing import Literal, Sequence

import geopandas as gpd
import numpy as np
import shapely

from uamlit.margins import LENGTH_TIE_M
from uamlit.data.geo import LONLAT_CRS, PLANAR_CRS, CorridorGeometry
from uamlit.io import atomic_write_text
from uamlit.params import Limits


@dataclass(frozen=True)
class ObstacleOptions:
    """How obstacles are built from buildings."""

    #: Segments per quarter circle of the lateral buffer's rounded corners.
    buffer_quad_segs: int = 4
    #: Buildings of unknown height (non-finite ``top_amsl_m``), always counted and reported:
    #:
    #: * ``"tallest_within_100m"`` (default, conservative): as tall as the tallest building of known
    #:   height whose footprint lies within ``UNKNOWN_HEIGHT_RADIUS_M`` (100 m) of its own; an obstacle at
    #:   every altitude if there is none;
    #: * ``"obstacle"``: an obstacle at every altitude;
    #: * ``"exclude"``: never an obstacle.
    unknown_height: Literal["tallest_within_100m", "obstacle", "exclude"] = "tallest_within_100m"


@dataclass(frozen=True, eq=False)
class ObstacleSet:
    """The buffered obstacles of one cruise corridor at one altitude, in EPSG:32118 metres."""

    altitude_m: float
    corridor: CorridorGeometry
    #: Columns ``id``, ``top_amsl_m``, ``source`` and the buffered planform ``geometry`` (EPSG:32118).
    gdf: gpd.GeoDataFrame
    #: Buildings of unknown height touching the corridor (excluded or included per the options).
    n_unknown_height: int = 0
    #: How many of those are obstacles at this altitude under ``ObstacleOptions.unknown_height``.
    n_unknown_obstacles: int = 0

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

    def distances_m(self, xy: tuple[float, float]) -> np.ndarray:
        """Distance from the planar point to every obstacle's buffered planform, m (in ``gdf`` order)."""
        return shapely.distance(self.gdf.geometry.values, shapely.Point(*xy))

    def save(self, path: str | Path) -> None:
        """Write the set as JSON (planar WKB, full precision), atomically."""
        data = {
            "altitude_m": self.altitude_m,
            "corridor": {"start": self.corridor.start, "goal": self.corridor.goal,
                         "half_width_m": self.corridor.half_width_m, "end_margin_m": self.corridor.end_margin_m},
            "n_unknown_height": self.n_unknown_height,
            "n_unknown_obstacles": self.n_unknown_obstacles,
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
        return cls(float(data["altitude_m"]), corridor, gdf, int(data["n_unknown_height"]),
                   int(data.get("n_unknown_obstacles", 0)))


UNKNOWN_HEIGHT_RADIUS_M = 100.0


def effective_tops(buildings: gpd.GeoDataFrame, rule: str = "tallest_within_100m",
                   planar: np.ndarray | None = None) -> np.ndarray:
    """The top AMSL (m) each building is treated as having: ``top_amsl_m`` where known; for the unknown
    ones per ``rule`` (see :class:`ObstacleOptions`): the tallest known top within
    ``UNKNOWN_HEIGHT_RADIUS_M`` (``+inf`` if none), ``+inf`` (``"obstacle"``) or ``-inf`` (``"exclude"``).
    ``planar``: the footprints in EPSG:32118 if already at hand."""
    top = buildings["top_amsl_m"].to_numpy(float).copy()
    unknown = ~np.isfinite(top)
    if not unknown.any():
        return top
    if rule == "exclude":
        top[unknown] = -np.inf
    elif rule == "obstacle":
        top[unknown] = np.inf
    elif rule == "tallest_within_100m":
        geoms = planar if planar is not None else buildings.geometry.to_crs(PLANAR_CRS).values
        geoms = np.asarray(geoms, dtype=object)
        known = np.flatnonzero(~unknown)
        eff = np.full(int(unknown.sum()), np.inf)
        if known.size:
            tree = shapely.STRtree(geoms[known])
            q, k = tree.query(geoms[unknown], predicate="dwithin", distance=UNKNOWN_HEIGHT_RADIUS_M)
            if q.size:
                best = np.full(eff.size, -np.inf)
                np.maximum.at(best, q, top[known][k])
                eff = np.where(np.isfinite(best), best, np.inf)
        top[unknown] = eff
    else:
        raise ValueError(f"unknown unknown_height rule {rule!r}: choose tallest_within_100m, obstacle or exclude")
    return top


def obstacles_at_altitude(
    buildings: gpd.GeoDataFrame,
    corridor: CorridorGeometry,
    altitude_m: float,
    limits: Limits | None = None,
    options: ObstacleOptions | None = None,
) -> ObstacleSet:
    """The buffered building planforms that are obstacles for a cruise at ``altitude_m`` in ``corridor``.

    ``buildings`` is the GeoDataFrame of :func:`uamlit.data.buildings.load_buildings` (EPSG:4326). Buildings of
    unknown height are treated per ``options.unknown_height`` (as :func:`footprints_at_altitude` does).
    """
    limits = limits or Limits()
    options = options or ObstacleOptions()
    limits.check_altitude(altitude_m)
    unknown = ~np.isfinite(buildings["top_amsl_m"].to_numpy(float))
    top = effective_tops(buildings, options.unknown_height)
    tall = top + limits.vertical_buffer_m > altitude_m
    keep = tall | unknown
    sub = buildings.loc[keep, ["id", "top_amsl_m", "source", "geometry"]].to_crs(PLANAR_CRS)
    sub_tall = tall[keep]
    rect = corridor.polygon
    # within the buffer of the corridor, and within LENGTH_TIE_M of it (never fewer obstacles by rounding)
    near = shapely.dwithin(sub.geometry.values, rect, limits.lateral_buffer_m + LENGTH_TIE_M)
    sub, sub_tall = sub[near], sub_tall[near]
    is_unknown = ~np.isfinite(sub["top_amsl_m"].to_numpy(float))
    n_unknown = int(is_unknown.sum())
    n_unknown_obstacles = int((is_unknown & sub_tall).sum())
    sub = sub[sub_tall]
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
    return ObstacleSet(float(altitude_m), corridor, gdf, n_unknown, n_unknown_obstacles)


@dataclass(frozen=True, eq=False)
class FootprintSet:
    """The *raw* (unbuffered) planar footprints, EPSG:32118, of every building that is an obstacle at a
    cruise altitude, over the whole data set (not only a corridor): what verification measures exact
    clearances against (``shapely.distance(path, footprint) - lateral_buffer_m``)."""

    altitude_m: float
    ids: tuple[str, ...]
    #: Raw footprints (shapely polygons), EPSG:32118.
    geometries: np.ndarray
    #: Top AMSL used for the obstacle test (unknown heights per ``unknown_height``; ``inf`` = every altitude).
    top_amsl_m: np.ndarray
    lateral_buffer_m: float
    #: Buildings of unknown height in the data, and how many of them are obstacles at this altitude.
    n_unknown_height: int = 0
    n_unknown_obstacles: int = 0
    unknown_height: str = "tallest_within_100m"

    def __post_init__(self) -> None:
        object.__setattr__(self, "geometries", np.asarray(self.geometries, dtype=object))
        object.__setattr__(self, "_tree", shapely.STRtree(self.geometries))

    @property
    def tree(self) -> shapely.STRtree:
        return self._tree  # type: ignore[attr-defined]

    def __len__(self) -> int:
        return int(self.geometries.size)

    @classmethod
    def from_polygons(cls, polygons, lateral_buffer_m: float = Limits().lateral_buffer_m,
                      altitude_m: float = math.nan, ids=None) -> "FootprintSet":
        """A set from raw planar footprints given directly (tests, other data)."""
        geoms = np.asarray(list(polygons), dtype=object)
        ids = tuple(str(i) for i in (ids if ids is not None else range(geoms.size)))
        return cls(float(altitude_m), ids, geoms, np.full(geoms.size, np.inf), float(lateral_buffer_m))

    def exact_clearance(self, geom: shapely.Geometry) -> np.ndarray:
        """``distance(geom, footprint) - lateral_buffer_m`` for every footprint (m; < 0 inside a buffer)."""
        return shapely.distance(geom, self.geometries) - self.lateral_buffer_m

    def inscribed_buffers(self, ids: Sequence[str] | None = None, quad_segs: int = 8) -> list[shapely.Polygon]:
        """The ``L_l`` buffers of the footprints (all, or those with ``ids``) as polygons *inside* the exact
        buffers: GEOS puts the vertices of a round buffer on the arcs, so every chord lies within
        ``L_l`` of the footprint. What a lower bound needs (obstacles never larger than the true ones);
        the planner's obstacles are the circumscribed ones of :func:`obstacles_in_corridor`."""
        geoms = self.geometries
        if ids is not None:
            keep = set(ids)
            geoms = geoms[np.fromiter((i in keep for i in self.ids), bool, len(self.ids))]
        buffered = shapely.buffer(geoms, self.lateral_buffer_m, quad_segs=quad_segs)
        return [p for g in buffered for p in getattr(g, "geoms", [g]) if not p.is_empty]

    def near(self, geom: shapely.Geometry, margin_m: float) -> np.ndarray:
        """Indices of the footprints whose buffered planform lies within ``margin_m`` of ``geom``."""
        return np.sort(self.tree.query(geom, predicate="dwithin", distance=self.lateral_buffer_m + margin_m))


def footprints_at_altitude(buildings: gpd.GeoDataFrame, altitude_m: float, limits: Limits | None = None,
                           options: ObstacleOptions | None = None) -> FootprintSet:
    """Every building of ``buildings`` (EPSG:4326, ``top_amsl_m``) that is an obstacle at ``altitude_m``
    (``top + L_v > h``, unknown heights per ``options.unknown_height``), as raw planar footprints."""
    limits = limits or Limits()
    options = options or ObstacleOptions()
    unknown = ~np.isfinite(buildings["top_amsl_m"].to_numpy(float))
    planar = None
    if unknown.any() and options.unknown_height == "tallest_within_100m":
        planar = np.asarray(buildings.geometry.to_crs(PLANAR_CRS).values, dtype=object)
    top = effective_tops(buildings, options.unknown_height, planar)
    tall = top + limits.vertical_buffer_m > altitude_m
    if planar is not None:
        geoms = planar[tall]
    else:
        geoms = np.asarray(buildings.geometry[tall].to_crs(PLANAR_CRS).values, dtype=object)
    ids = tuple(str(i) for i in buildings["id"].to_numpy()[tall])
    return FootprintSet(float(altitude_m), ids, geoms, top[tall], float(limits.lateral_buffer_m),
                        int(unknown.sum()), int((unknown & tall).sum()), options.unknown_height)
