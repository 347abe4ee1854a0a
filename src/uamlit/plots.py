"""Static matplotlib figures for the book (planar EPSG:32118 coordinates, kilometres on the axes)."""

from __future__ import annotations

from typing import Sequence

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


def regions_axes(regions, obstacles: ObstacleSet, ax: Axes | None = None, *, highlight: Sequence[int] = ()) -> Axes:
    """IRIS regions (translucent green; ``highlight`` ids in blue) over the obstacles (red)."""
    if ax is None:
        _, ax = plt.subplots(figsize=(10, 4.5), constrained_layout=True)
    corridor_axes(obstacles, ax, colour_by_height=False)
    hl = set(int(i) for i in highlight)
    polygons_axes([r.polygon for r in regions if int(r.id) not in hl], ax, facecolor="tab:green", alpha=0.12,
                  edgecolor="tab:green", linewidth=0.4)
    if hl:
        polygons_axes([r.polygon for r in regions if int(r.id) in hl], ax, facecolor="tab:blue", alpha=0.25,
                      edgecolor="tab:blue", linewidth=0.8)
    return ax


def ellipse_xy(C: np.ndarray, d: np.ndarray, n: int = 100) -> np.ndarray:
    """Points of the ellipse {C u + d : |u| = 1}, (n, 2)."""
    t = np.linspace(0, 2 * np.pi, n)
    return (np.asarray(C) @ np.stack([np.cos(t), np.sin(t)])).T + np.asarray(d)


def region_growth_axes(steps, obstacles: ObstacleSet, ax: Axes | None = None, pad_m: float = 150.0) -> Axes:
    """IRIS iterations of one region: polygon and inscribed ellipse after each iteration (darker = later)."""
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 6), constrained_layout=True)
    last = steps[-1]
    xmin, ymin, xmax, ymax = last.polygon.bounds
    box = shapely.box(xmin - pad_m, ymin - pad_m, xmax + pad_m, ymax + pad_m)
    near = [g for g in obstacles.gdf.geometry.values if g.intersects(box)]
    polygons_axes(near, ax, facecolor="tab:red", alpha=0.5, edgecolor="darkred", linewidth=0.5)
    cmap = plt.get_cmap("Blues")
    for k, r in enumerate(steps, 1):
        c = cmap(0.35 + 0.65 * k / len(steps))
        v = np.vstack([r.vertices, r.vertices[:1]]) / KM
        ax.plot(v[:, 0], v[:, 1], color=c, lw=1.2, label=f"iteration {r.iterations}")
        e = ellipse_xy(r.C, r.d) / KM
        ax.plot(e[:, 0], e[:, 1], color=c, lw=1, ls="--")
    ax.plot(*np.asarray(last.seed) / KM, "k+", ms=10, label="seed")
    ax.set_xlim((xmin - pad_m) / KM, (xmax + pad_m) / KM)
    ax.set_ylim((ymin - pad_m) / KM, (ymax + pad_m) / KM)
    ax.set_aspect("equal")
    ax.set_xlabel("easting, km")
    ax.set_ylabel("northing, km")
    ax.legend(fontsize=7, loc="best")
    return ax


def flow_graph_axes(graph, relaxation, obstacles: ObstacleSet, ax: Axes | None = None) -> Axes:
    """The graph of convex sets: region centroids joined by edges shaded by the relaxed flow y_e."""
    if ax is None:
        _, ax = plt.subplots(figsize=(10, 4.5), constrained_layout=True)
    corridor_axes(obstacles, ax, colour_by_height=False)
    polygons_axes([r.polygon for r in graph.regions], ax, facecolor="none", edgecolor="tab:green", linewidth=0.3)
    n = graph.n_regions
    pts = np.vstack([graph.centroids, graph.start, graph.goal]) / KM
    flow = np.asarray(relaxation.flow)
    order = np.argsort(flow)
    for e in order:
        u, v = graph.edges[e]
        a = float(np.clip(flow[e], 0, 1))
        ax.plot(pts[[u, v], 0], pts[[u, v], 1], color=plt.cm.plasma_r(0.15 + 0.85 * a),
                lw=0.3 + 2.5 * a, alpha=0.15 + 0.85 * a, zorder=2 + a)
    ax.plot(pts[:n, 0], pts[:n, 1], ".", color="0.3", ms=3)
    sm = plt.cm.ScalarMappable(cmap="plasma_r", norm=plt.Normalize(0, 1))
    plt.colorbar(sm, ax=ax, label="relaxed flow $y_e$", shrink=0.8)
    return ax


def candidates_axes(gcs_result, regions, obstacles: ObstacleSet, ax: Axes | None = None) -> Axes:
    """The candidate paths (best first) over the regions of the best candidate."""
    best = gcs_result.candidates[0]
    ax = regions_axes(regions, obstacles, ax, highlight=best.region_ids)
    for c in gcs_result.candidates[::-1]:
        p = np.asarray(c.path) / KM
        ax.plot(p[:, 0], p[:, 1], lw=1.8 if c.rank == 0 else 0.9, label=f"#{c.rank}: {c.time_s:.1f} s",
                zorder=5 if c.rank == 0 else 4)
    ax.legend(fontsize=7, loc="best")
    return ax


def trajectory_profiles(traj, lower_bound_s: float | None = None):
    """The paper's Fig. 3 (a, c, d, e): altitude/lat/lon, airspeeds, angles, energy/thrust/power vs time."""
    t = traj.t_s
    fig, axs = plt.subplots(2, 2, figsize=(11, 7), constrained_layout=True)
    a = axs[0, 0]
    a.plot(t, traj.alt_m, color="k")
    a.set_ylabel("altitude, m AMSL")
    a2 = a.twinx()
    a2.plot(t, traj.lat, color="tab:blue", label="latitude")
    a2.plot(t, traj.lon - traj.lon[0] + traj.lat[0], color="tab:orange", ls="--",
            label=f"longitude (shifted by {traj.lat[0] - traj.lon[0]:.2f}°)")
    a2.set_ylabel("degrees")
    a2.legend(fontsize=7, loc="center right")
    a.set_title("(a) altitude, latitude and longitude")
    b = axs[0, 1]
    b.plot(t, traj.airspeed_h_ms, label="horizontal airspeed $V_l$")
    b.plot(t, traj.airspeed_v_ms, label="vertical airspeed $V_v$")
    b.plot(t, traj.ground_speed_ms, ls=":", label="ground speed")
    b.set_ylabel("m/s")
    b.legend(fontsize=7)
    b.set_title("(c) airspeed")
    c = axs[1, 0]
    c.plot(t, np.unwrap(np.radians(traj.heading_deg)) * 180 / np.pi, label="heading ψ")
    c.set_ylabel("heading, °")
    c2 = c.twinx()
    c2.plot(t, traj.pitch_deg, color="tab:green", label="pitch θ")
    c2.plot(t, traj.roll_deg, color="tab:red", label="roll φ")
    c2.set_ylabel("pitch, roll, °")
    c2.legend(fontsize=7, loc="lower right")
    c.set_title("(d) heading, pitch and roll")
    d = axs[1, 1]
    d.plot(t, traj.power_kW, label="battery power, kW")
    d.plot(t, traj.thrust_N / 1e3, label="thrust, kN")
    d.set_ylabel("kW, kN")
    d2 = d.twinx()
    d2.plot(t, traj.energy_MJ, color="k", ls="--", label="energy, MJ")
    d2.set_ylabel("energy, MJ")
    d.legend(fontsize=7, loc="upper left")
    d2.legend(fontsize=7, loc="lower right")
    d.set_title("(e) energy, thrust and power")
    for ax in axs.flat:
        ax.set_xlabel("time, s")
        for x in _phase_changes(traj):
            ax.axvline(x, color="0.6", lw=0.6, ls=":")
    return fig


def _phase_changes(traj) -> list[float]:
    ph = np.asarray(traj.phase)
    return [float(traj.t_s[i]) for i in range(1, len(ph)) if ph[i] != ph[i - 1]]


def cruise_axes(traj, regions, obstacles: ObstacleSet, highlight: Sequence[int] = (), ax: Axes | None = None) -> Axes:
    """The paper's Fig. 3(b): the cruise over the obstacles and the regions (as seen from above)."""
    ax = regions_axes(regions, obstacles, ax, highlight=highlight) if regions is not None else corridor_axes(
        obstacles, ax, colour_by_height=False)
    xy = traj.cruise_xy() / KM
    ax.plot(xy[:, 0], xy[:, 1], color="tab:orange", lw=1.5, marker=".", ms=3, label="cruise", zorder=6)
    ax.legend(fontsize=7, loc="best")
    return ax
