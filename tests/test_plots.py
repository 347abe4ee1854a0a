"""The book's along-track figures draw, in the corridor's own frame (``CorridorGeometry.to_local``)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import geopandas as gpd  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import shapely  # noqa: E402

from uamlit import plots  # noqa: E402
from uamlit.data.geo import PLANAR_CRS, CorridorGeometry  # noqa: E402
from uamlit.data.obstacles import ObstacleSet  # noqa: E402
from uamlit.params import CorridorOptions  # noqa: E402


class _Traj:
    def __init__(self, xy):
        self.xy = np.asarray(xy, float)

    def cruise_xy(self):
        return self.xy


class _Region:
    def __init__(self, id_, polygon):
        self.id, self.polygon = id_, polygon


def _scene():
    start, goal = np.array([300_000.0, 70_000.0]), np.array([312_000.0, 55_000.0])   # ~19 km, SE
    c = CorridorGeometry.from_points(start, goal, CorridorOptions())
    # an obstacle 60 m to the left of the line at km 8, and one far from the path
    near = shapely.Point(c.from_local([8000.0, 60.0 + 40.0])).buffer(40.0)
    far = shapely.Point(c.from_local([3000.0, -800.0])).buffer(40.0)
    gdf = gpd.GeoDataFrame({"id": ["a", "b"], "top_amsl_m": [200.0, 180.0], "source": ["x", "x"]},
                           geometry=[near, far], crs=PLANAR_CRS)
    obstacles = ObstacleSet(136.0, c, gdf)
    s = np.linspace(0.0, c.length_m, 60)
    path = c.from_local(np.column_stack([s, -30.0 * np.sin(np.pi * s / c.length_m)]))
    regions = [_Region(0, c.polygon.buffer(-10)), _Region(1, shapely.box(*c.polygon.bounds))]
    return c, obstacles, _Traj(path), regions


def test_cruise_along_track_draws_the_path_in_the_corridor_frame() -> None:
    c, obstacles, traj, regions = _scene()
    ax = plots.cruise_along_track(traj, regions, obstacles, c, highlight=[0])
    try:
        line = next(ln for ln in ax.lines if ln.get_label() == "cruise")
        expected = c.to_local(traj.cruise_xy())
        np.testing.assert_allclose(np.asarray(line.get_xdata()) * plots.KM, expected[:, 0], atol=1e-6)
        np.testing.assert_allclose(line.get_ydata(), expected[:, 1], atol=1e-6)
        # the cross axis is stretched, and says so
        assert "exaggerated" in ax.get_ylabel()
        assert ax.get_aspect() > 1 / plots.KM
        # the obstacles are drawn in the same frame: the near one is centred 100 m left at km 8
        obst = ax.collections[-1]
        centre = obst.get_paths()[0].vertices.mean(axis=0)
        assert abs(centre[0] - 8.0) < 0.01 and abs(centre[1] - 100.0) < 2.0
        # one close pass (the near obstacle's buffer at ~27 m), drawn to scale in a zoom panel
        zooms = [a for a in ax.figure.axes if a is not ax]
        assert len(zooms) == 1
        assert zooms[0].get_aspect() == 1.0
        assert "km 8.0" in zooms[0].get_title()
        ax.figure.canvas.draw()
    finally:
        plt.close(ax.figure)


def test_along_track_figures_draw_on_given_axes() -> None:
    c, obstacles, traj, regions = _scene()
    fig, (a, b) = plt.subplots(2, 1)
    try:
        plots.cruise_along_track(traj, None, obstacles, ax=a, exaggeration=5)
        assert fig.axes == [a, b]   # no zoom panels on a given axes
        assert a.get_aspect() == 5 / plots.KM
        assert "5×" in a.get_ylabel()
        plots.along_track_axes(obstacles, regions, b, highlight=[1])
        fig.canvas.draw()
    finally:
        plt.close(fig)
