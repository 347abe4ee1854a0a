"""The chain of stages for one scenario: buildings -> obstacles -> (regions -> candidates -> trajectory).

Each stage takes plain inputs and returns a result object; this module only validates a scenario
against the data and hands results from one stage to the next.
"""

from __future__ import annotations

from dataclasses import dataclass

import geopandas as gpd
import numpy as np

from uamlit.baselines import BL1Result, bl1
from uamlit.buildings import BuildingData
from uamlit.geo import CorridorGeometry, to_planar
from uamlit.obstacles import ObstacleOptions, ObstacleSet, obstacles_at_altitude
from uamlit.params import Params
from uamlit.scenarios import Scenario


class PlanningError(ValueError):
    """A scenario that cannot be planned with the given data; the message says why."""


@dataclass(frozen=True, eq=False)
class Prepared:
    """A validated scenario with its corridor and obstacles (EPSG:32118)."""

    scenario: Scenario
    params: Params
    corridor: CorridorGeometry
    obstacles: ObstacleSet

    @property
    def start_xy(self) -> np.ndarray:
        return np.asarray(self.corridor.start)

    @property
    def goal_xy(self) -> np.ndarray:
        return np.asarray(self.corridor.goal)


def check_coverage(scenario: Scenario, buildings: gpd.GeoDataFrame) -> None:
    """Both end points must lie inside the area the building data covers (its bounding box)."""
    lon0, lat0, lon1, lat1 = buildings.total_bounds
    for what, lat, lon in (("origin", scenario.origin_lat, scenario.origin_lon),
                           ("destination", scenario.dest_lat, scenario.dest_lon)):
        if not (lat0 <= lat <= lat1 and lon0 <= lon <= lon1):
            raise PlanningError(
                f"{what} {lat:.5f},{lon:.5f} is outside the building data's coverage "
                f"(lat {lat0:.3f}..{lat1:.3f}, lon {lon0:.3f}..{lon1:.3f})"
            )


def prepare(scenario: Scenario, buildings: BuildingData | gpd.GeoDataFrame, params: Params | None = None,
            obstacle_options: ObstacleOptions | None = None) -> Prepared:
    """Validate ``scenario`` and compute its corridor and obstacles at the cruise altitude."""
    params = params or Params()
    gdf = buildings.buildings if isinstance(buildings, BuildingData) else buildings
    params.limits.check_altitude(scenario.altitude_m)
    scenario.validate()
    check_coverage(scenario, gdf)
    start = to_planar(scenario.origin_lat, scenario.origin_lon)
    goal = to_planar(scenario.dest_lat, scenario.dest_lon)
    corridor = CorridorGeometry.from_points(start, goal, params.corridor)
    obstacles = obstacles_at_altitude(gdf, corridor, scenario.altitude_m, params.limits, obstacle_options)
    for what, xy in (("origin", corridor.start), ("destination", corridor.goal)):
        hits = obstacles.contains_point(xy)
        if hits:
            raise PlanningError(
                f"the {what} lies inside obstacle {hits[0]} (buffered planform) at cruise altitude "
                f"{scenario.altitude_m:g} m: choose another point or a higher altitude"
            )
    return Prepared(scenario, params, corridor, obstacles)


def run_bl1(prepared: Prepared) -> BL1Result:
    s = prepared.scenario
    return bl1(s.distance_m, s.origin_elev_m, s.dest_elev_m, s.altitude_m, prepared.params.bl1)
