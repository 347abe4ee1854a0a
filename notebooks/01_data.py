# ---
# jupyter:
#   jupytext:
#     cell_metadata_filter: tags,-all
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.7
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown] tags=[]
# # 1. Data: buildings, obstacles, wind and the BL1 baseline
#
# The first stage of GCS-OCP (Section III-A of the paper) turns building footprints into the obstacles of
# one cruise: at cruise altitude $h_c$ a building is an obstacle when its top plus the vertical buffer
# $L_v$ exceeds $h_c$; its planform is buffered laterally by $L_l$; and only obstacles that touch the
# corridor rectangle around the straight origin-destination line count. All planar work is in EPSG:32118
# (NAD83 / New York Long Island, metres).

# %% tags=["parameters"]
origin_lat = 40.8254
origin_lon = -73.92008
origin_elev_m = 35.0
dest_lat = 40.63972
dest_lon = -73.77889
dest_elev_m = 4.0
altitude_m = 136.0
half_width_m = 1000.0  # corridor half-width (uamlit.params.CorridorOptions)
buildings = None  # building file; None: $UAMLIT_BUILDINGS, else the embedded NYC file

# %% tags=[]
from dataclasses import replace

import matplotlib.pyplot as plt
import pandas as pd

from uamlit import params, plots, maps
from uamlit.data.buildings import load_buildings
from uamlit.pipeline import prepare, run_bl1
from uamlit.data.scenarios import Scenario, table3_scenarios
from uamlit.studies import stages

pd.set_option("display.precision", 2)
scenario = Scenario(origin_lat, origin_lon, altitude_m, origin_elev_m,
                    dest_lat, dest_lon, dest_elev_m)
p = replace(params.Params(),
            corridor=replace(params.CorridorOptions(), half_width_m=half_width_m))

# %% [markdown] tags=[]
# ## The building data
#
# The development data set combines the NYC DoITT 3D building model (2014), two OpenStreetMap extracts
# (2024, 2025) and the FAA Digital Obstacle File (2024); see its README. Each feature carries
# `top_amsl_m`, the top of the structure above mean sea level. The loader also reads NYC Open Data
# *Building Footprints* exports, and reports what it had to repair or could not know.

# %% tags=[]
data = load_buildings(buildings)
print(data.report())
tops = data.buildings.groupby("source")["top_amsl_m"].describe()
tops[["count", "50%", "max"]].round(1)

# %% [markdown] tags=[]
# ## The vehicle, its limits and the wind
#
# The paper's Table II; every value below is a default of `uamlit.params`, written once there.

# %% tags=[]
pd.DataFrame(params.parameter_table(), columns=["group", "parameter", "value", "unit"]
             ).set_index(["group", "parameter"])

# %% [markdown] tags=[]
# The wind is constant (the paper's Open-Meteo estimate for NYC); `uamlit.data.wind` can derive another
# constant wind from Open-Meteo's historical hourly data for a point and a date range.

# %% tags=[]
wind = params.Wind()
print(f"W_E = {wind.east_ms} m/s, W_N = {wind.north_ms} m/s, "
      f"speed {wind.speed_ms:.2f} m/s")

# %% [markdown] tags=[]
# ## The corridor and its obstacles

# %% tags=[]
prepared = prepare(scenario, data, p)
obs = prepared.obstacles
print(f"{scenario.distance_m / 1000:.2f} km to the destination; "
      f"{obs.count} obstacles at {altitude_m:g} m "
      f"in a corridor of half-width {prepared.corridor.half_width_m:g} m")
obs.gdf[["id", "top_amsl_m", "source"]].head(10)

# %% tags=["nbval-ignore-output"]
maps.corridor_map(obs)

# %% [markdown] tags=[]
# *Figure 1.1: the corridor (dashed), the origin (green), the destination (red) and the buffered obstacles
# at the cruise altitude, coloured by the top of the building (interactive).*

# %% tags=[]
ax = plots.corridor_axes(obs)
ax.set_title(f"Obstacles at {altitude_m:g} m AMSL")
plt.show()

# %% [markdown] tags=[]
# *Figure 1.2: the same corridor in the planar CRS. Obstacles are the real buffered planforms, not hulls.*

# %% [markdown] tags=[]
# ## BL1 and the obstacle counts for every row of Table III
#
# The paper does not publish its origins. uamlit reconstructs them (`data/scenarios.csv`): each origin lies
# at the distance from the JFK point that the paper's BL1 column implies, keeps the paper's origin
# elevation, and was placed on that circle where its corridor's obstacle counts came closest to the
# paper's. BL1 climbs and descends at 1.5 m/s and cruises the geodesic distance at 50.4 m/s.

# %% tags=[]
table = stages.data_table(table3_scenarios(), data)
table

# %% tags=[]
print(f"largest BL1 difference from the paper: {table['bl1_diff_pct'].abs().max():.2f} %")
print(f"obstacle counts: ours {table['n_obstacles'].sum()} in total, "
      f"the paper's {table['paper_n_obstacles'].sum()}")

# %% [markdown] tags=[]
# The BL1 times agree with the paper's to a fraction of a percent, so the distances are right. The
# obstacle counts differ because the data differ: the paper used NYC Open Data building footprints with
# roof heights, while this data set measures heights to the tip of spires and antennas (DoITT) and adds
# FAA obstacles as circles, and the exact origins are not known.
