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
# # 3. Candidate corridors: the Graph of Convex Sets
#
# The regions of chapter 2 become the vertices of a graph; two regions are joined by edges both ways when
# they overlap (Section III-B). A path through the graph is a sequence of regions, and a point in each
# overlap gives a polyline that stays inside the regions. The shortest such path is a mixed-integer
# program {cite}`marcucci2024`; its convex relaxation (flows $y_e \in [0, 1]$) is solved with CVXPY and
# Clarabel, and randomized rounding of the flows gives a few candidate sequences.
#
# **Formulation.** For every directed edge $e = (i, j)$: a flow $y_e$, a tail point $z_e = y_e x_e$ in
# the perspective of region $i$ and a head point $z'_e = y_e x'_e$, the transition point, in the
# perspective of **both** $i$ and $j$ ($A_i z'_e \le b_i y_e$ and $A_j z'_e \le b_j y_e$). The paper's
# Eq. 25 puts $x'_e$ only in region $j$, which lets a straight piece cut between two regions; requiring the
# transition point to lie in both keeps every piece inside one region. Flow conservation, no revisits and
# point continuity are the paper's Eqs. 21-24; a virtual source and sink join every region that contains
# the start or the goal.
#
# **Cost.** The paper's edge weight (Eq. 18) divides the distance by a ground speed fixed per edge. uamlit
# uses instead the exact minimum time of a straight piece with displacement $\Delta$ at the maximum
# airspeed $V$ in the constant wind $W$: the least $t$ with $\|\Delta - W t\|_2 \le V t$. It is a
# second-order cone, positively homogeneous, so it survives the perspective; the relaxation's value is
# then a true lower bound on every candidate's time.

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
from dataclasses import replace

import matplotlib.pyplot as plt

from uamlit import book, gcs, maps, plots, tables
from uamlit.pipeline import decompose_regions
from uamlit.studies import results, stages

prepared = book.flight(origin_lat, origin_lon, origin_elev_m, dest_lat, dest_lon, dest_elev_m,
                       altitude_m, half_width_m, buildings)
obstacles, dec = prepared.obstacles, decompose_regions(prepared)   # chapters 1 and 2
start, goal = prepared.start_xy, prepared.goal_xy
# the paper's limits and wind, the wind (true east/north) turned into the grid axes of EPSG:32118
wind, limits = prepared.wind_grid, prepared.params.limits

# %% [markdown] tags=[]
# ## The graph and its relaxation

# %% tags=[]
options = gcs.GcsOptions()
graph = gcs.build_graph(dec.regions, start, goal, wind, limits, options)
relax = gcs.solve_relaxation(graph, options)
print(f"{graph.n_regions} regions, {graph.n_region_edges} region-to-region edges; "
      f"relaxation {relax.status}, "
      f"value {relax.value_s:.2f} s")

# %% tags=[]
plots.flow_graph_axes(graph, relax, obstacles)
plt.show()

# %% [markdown] tags=[]
# *Figure 3.1: the graph of convex sets; edges between region centroids, shaded and thickened by their
# relaxed flow $y_e$.*

# %% [markdown] tags=[]
# ## Candidate sequences
#
# Random walks from the start follow outgoing edges with probability proportional to their flow (no
# region visited twice, backtracking at dead ends), plus the greedy largest-flow walk. Distinct
# sequences are ranked by their exact minimum travel time (a small convex program with the sequence
# fixed), and the best few are kept.

# %% tags=[]
result = gcs.find_candidates(dec.regions, start, goal, wind, limits, options)
tables.candidates_table(result).round(3)

# %% tags=[]
plots.candidates_along_track(result, dec.regions, obstacles)
plt.show()

# %% [markdown] tags=[]
# *Figure 3.2: the candidate paths; the regions of the best one in blue, drawn along the route
# (distance along the origin-destination line against the offset across it; the cross axis is
# exaggerated by the factor on its label).*

# %% tags=["nbval-ignore-output"]
maps.regions_map(dec.regions, obstacles, highlight=result.best.region_ids)

# %% [markdown] tags=[]
# ## Tightness
#
# The relaxation's value is a lower bound on the time of every sequence, so the ratio of the relaxation to
# the best candidate measures how tight it is; the flow carried by the best candidate's edges says how
# clearly the relaxation chose it.

# %% tags=[]
print(f"relaxation {result.relaxation_value_s:.2f} s, "
      f"best candidate {result.best_time_s:.2f} s, ratio {result.tightness:.4f}; "
      f"smallest flow along the best candidate {result.best_min_flow:.3f}, "
      f"{result.n_unique_sequences} distinct sequences from the walks")

# %% [markdown] tags=[]
# ### The effect of overlap pruning
#
# Heavily overlapping regions give many nearly equivalent routes, which spreads the relaxed flow. uamlit
# drops regions contained in another and edges whose overlap is under 5 % of the smaller region (never
# disconnecting start and goal). The table compares the planner with and without pruning, and with the
# paper's constant-ground-speed edge cost.

# %% tags=[]
variants = {"uamlit default": options,
            "no pruning": replace(options, prune_contained=False,
                                  min_overlap_fraction=0.0),
            "paper's edge cost (Eq. 18)": replace(options, cost_model="constant")}
stages.gcs_variants(dec.regions, start, goal, wind, limits, variants).round(3)

# %% [markdown] tags=[]
# ## Every row of Table III
#
# The planner on every corridor of Table III, as `uamlit plan` runs it (`data/results/stages.csv`, written
# by `uamlit results`).

# %% tags=[]
table = results.read("stages", results_dir)   # uamlit.studies.stages.stages_table
table[["origin", "altitude_m", "regions", "edges", "relaxation_s", "best_s", "tightness",
       "candidates"]].round(3)

# %% tags=[]
table[["origin", "altitude_m", "gcs_s"]].round(2)
