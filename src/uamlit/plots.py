"""Static matplotlib figures for the book (planar EPSG:32118 coordinates, kilometres on the axes)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import shapely
from matplotlib.axes import Axes
from matplotlib.collections import PatchCollection
from matplotlib.patches import Polygon as MplPolygon

from uamlit.obstacles import ObstacleSet

KM = 1000.0


def _patches(geoms, **kw) -> PatchCollection:
    patches = []
    for g in geoms:
        for p in getattr(g, "geoms", [g]):
            patches.append(MplPolygon(np.asarray(p.exterior.coords) / KM, closed=True))
    return PatchCollection(patches, **kw)


def corridor_axes(obstacles: ObstacleSet, ax: Axes | None = None, *, colour_by_height: bool = True) -> Axes:
    """Plan view of the corridor, its end points and the obstacles (coloured by top height)."""
    if ax is None:
        _, ax = plt.subplots(figsize=(9, 4.5), constrained_layout=True)
    c = obstacles.corridor
    rect = np.asarray(c.polygon.exterior.coords) / KM
    ax.plot(rect[:, 0], rect[:, 1], color="0.3", lw=1, ls="--", label="corridor")
    if obstacles.count:
        geoms = obstacles.gdf.geometry.values
        pc = _patches(geoms, edgecolor="0.2", linewidth=0.3)
        per_part = [t for g, t in zip(geoms, obstacles.gdf["top_amsl_m"]) for _ in getattr(g, "geoms", [g])]
        if colour_by_height:
            pc.set_array(np.asarray(per_part, float))
            pc.set_cmap("viridis")
            plt.colorbar(pc, ax=ax, label="top of building, m AMSL", shrink=0.8)
        else:
            pc.set_facecolor("tab:red")
        ax.add_collection(pc)
    ax.plot(*np.asarray(c.start) / KM, "o", color="green", ms=8, label="origin")
    ax.plot(*np.asarray(c.goal) / KM, "*", color="red", ms=12, label="destination")
    ax.set_aspect("equal")
    ax.set_xlabel("easting, km (EPSG:32118)")
    ax.set_ylabel("northing, km")
    ax.legend(loc="best", fontsize=8)
    return ax


def polygons_axes(geoms, ax: Axes, **kw) -> PatchCollection:
    """Add shapely polygons (planar metres) to ``ax`` as patches."""
    pc = _patches([g for g in geoms if isinstance(g, shapely.Geometry)], **kw)
    ax.add_collection(pc)
    return pc
