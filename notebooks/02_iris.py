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
# # 2. Convex decomposition of the free space (IRIS)
#
# GCS-OCP never asks the optimiser to *avoid* obstacles. Instead, it fills the obstacle-free part of the
# corridor with intersecting convex polygons and asks the trajectory to *pass through* a sequence of them
# (Section III-A of the paper). The polygons are grown by IRIS {cite}`deits2014` from every seed of the
# corridor grid (at most 141 m apart):
#
# 1. from the current ellipse $\mathcal{E}(C, d) = \{C\tilde x + d : \|\tilde x\|_2 \le 1\}$, find
#    separating lines to the obstacles (the closest point of each obstacle in the ellipse's whitened
#    frame, the tangent line there; obstacles already cut off by an earlier line are skipped), and
#    intersect them with the corridor rectangle: a convex polygon $\{x : A x \le b\}$;
# 2. find the largest ellipse inscribed in that polygon, $\max \log\det C$ subject to
#    $\|C a_i\|_2 + a_i^\top d \le b_i$;
# 3. repeat until the ellipse area grows by less than 2 %.
#
# Building planforms are not convex. uamlit splits each buffered planform *exactly* into convex pieces
# (a constrained Delaunay triangulation merged into larger convex pieces), so no free space is lost to
# hulls or circles, and certifies every separating line against the piece's vertices. The inscribed
# ellipse, a problem with five unknowns in 2D, is solved by a dedicated Newton barrier method; a CVXPY +
# Clarabel version is kept as the reference it is tested against.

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
results_dir = None  # the result tables; None: the committed data/results (uamlit results)

# %% tags=[]
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import shapely
from myst_nb import glue

from uamlit import book, maps, plots, tables
from uamlit.decomposition.decompose import decompose
from uamlit.decomposition.growth import growth_steps
from uamlit.decomposition.pieces import ConvexPieces
from uamlit.studies import results

# chapter 1's stage: the flight's corridor and obstacles
obstacles = book.flight(origin_lat, origin_lon, origin_elev_m, dest_lat, dest_lon, dest_elev_m,
                        altitude_m, half_width_m, buildings).obstacles
print(f"{obstacles.count} obstacles at {obstacles.altitude_m:g} m")

# %% [markdown] tags=[]
# ## The regions of the book's corridor

# %% tags=[]
# the pipeline's stage: the grid seeds, after seeds at the start and the goal of cruise
dec = decompose(obstacles.polygons, obstacles.corridor,
                priority_seeds=[obstacles.corridor.start, obstacles.corridor.goal])
print(f"{len(dec.regions)} regions from {dec.seeds_used} of {dec.seeds_tried} seeds "
      f"({dec.seeds_in_obstacle} in obstacles, {dec.seeds_covered} already covered, "
      f"{dec.regions_discarded} regions discarded as contained or near-duplicate)")
print(f"coverage of the free corridor area: {100 * dec.coverage:.2f} %")

# %% tags=["nbval-ignore-output"]
print(f"time: {dec.total_s:.2f} s in all; "
      f"median {1000 * np.median(dec.region_times_s):.1f} ms per region")
pd.Series(dec.timings, name="seconds").round(3)

# %% tags=[]
ax = plots.along_track_axes(obstacles, dec.regions)
ax.set_title(f"{len(dec.regions)} IRIS regions at {obstacles.altitude_m:g} m")
plt.show()

# %% [markdown] tags=[]
# *Figure 2.1: the obstacle-free corridor covered by intersecting convex regions (green) around the
# buffered obstacles (red), drawn along the route: distance along the straight origin-destination line
# against the offset across it. The cross axis is exaggerated (by the factor on its label), so round
# obstacles appear as tall ellipses.*

# %% tags=["nbval-ignore-output"]
maps.regions_map(dec.regions, obstacles)

# %% [markdown] tags=[]
# *Figure 2.2: the same regions on the map (interactive; hover for a region's id and area).*

# %% [markdown] tags=[]
# ## One region, iteration by iteration
#
# The region grown from the seed closest to the nearest obstacle, stopped after 1, 2, 3, ... iterations:
# each polygon (solid) contains its inscribed ellipse (dashed); the ellipse grows until its area gains
# less than 2 %.

# %% tags=[]
pieces = ConvexPieces.from_polygons(obstacles.polygons)
A, b = obstacles.corridor.halfspaces
grid = obstacles.corridor.seed_grid(141.0)
clearance = shapely.distance(shapely.points(grid), obstacles.union)
seed = grid[np.argmin(np.where(clearance > 0, clearance, np.inf))]
steps = growth_steps(seed, pieces, A, b)  # stopped after 1, 2, ... iterations
tables.growth_table(steps).round(0)

# %% tags=[]
plots.region_growth_axes(steps, obstacles)
plt.show()

# %% [markdown] tags=[]
# *Figure 2.3: IRIS growth of one region near an obstacle: polygons (solid) and inscribed ellipses
# (dashed), later iterations darker.*

# %% [markdown] tags=[]
# ## Coverage and timing for every row of Table III
#
# The same stage on every corridor of Table III (`uamlit results` runs it,
# `uamlit.studies.stages.stages_table`, and commits `data/results/stages.csv`).

# %% tags=[]
table = results.read("stages", results_dir)
table[["origin", "altitude_m", "obstacles", "convex pieces", "regions",
       "coverage_pct"]].round(2)

# %% tags=[]
table[["origin", "altitude_m", "regions", "iris_s", "median_ms_per_region"]].round(3)

# %% tags=["remove-cell"]
glue("iris_max_s", f"{table['iris_s'].max():.1f}", display=False)
glue("iris_cov_min", f"{table['coverage_pct'].min():.1f}", display=False)

# %% [markdown] tags=[]
# Every corridor is decomposed in at most {glue:text}`iris_max_s` s on a 2-core machine (the run of
# `uamlit results`) with at least {glue:text}`iris_cov_min` % of its free area covered (the benchmark
# `benchmarks/bench_iris.py` measures this for the hardest row). The paper's IRIS, GCS and OCP together
# took 400-2400 s per row.
