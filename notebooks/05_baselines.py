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
# # 5. Baselines: BL1, D-OCP and GCS-OCP
#
# Two baselines frame GCS-OCP (Section V-B of the paper):
#
# * **BL1**, the back-of-the-envelope estimate: vertical climb and descent at 1.5 m/s and the geodesic
#   distance at 50.4 m/s, with no wind, no obstacles and no dynamics;
# * **D-OCP**, the direct approach: one OCP with the same model that *avoids* the obstacles, each
#   approximated by a circle (centre: the centroid of the buffered planform; radius: its largest distance
#   to a vertex), by requiring every cruise segment to keep at least the radius from every centre (Eq. 27).
#   The segment-circle distance is written with one separating direction per segment and circle, which is
#   exact and smooth. The initial guess is the straight line, as the paper's D-OCP has no planner.
#   As in the paper (Section V-B: D-OCP is run "over multiple cruise intervals $N_{cr}$ till
#   convergence"), D-OCP tries $N_{cr}$ = 20, 40, ... in turn and stops at the first solve that converges
#   and passes the verification of chapter 4; when none does, the result is DNC (did not converge).
#   GCS-OCP, by its bound-driven Algorithm 1 (chapter 4), solves candidates in the order of their bounds,
#   each from $N_{cr} = 40$ up to its first verified solve, until the flight is certified within 1 % of
#   the lower bound: both methods stop at their first verified solve.
#
# Every IPOPT solve, of either method, has the paper's tolerance ($10^{-4}$) and a fixed **iteration
# limit**: 200 for D-OCP (`PlanConfig.solver`) and 400 for GCS-OCP's solves on the candidates
# (`PlanConfig.gcs_max_iterations`; both `uamlit plan --max-iter`): convergence is decided by a
# count, never by the clock, so the same inputs give the same statuses on any machine. The paper's 3000
# iterations would cost up to 50 minutes per D-OCP solve on the dense corridors (0.2-1 s per iteration
# there); every converged D-OCP solve we have recorded needed at most about 170 (the results table lists
# the IPOPT statuses of every row), and 200 keeps a non-converging D-OCP row to about 10 minutes. A
# GCS-OCP iteration costs 20-60 ms, and among the towers a first solve can need more than 200 (Table
# 5.4). A **DNC** means "no $N_{cr}$ converged within the limit". A wall-time cap of 30 minutes per solve
# (`--max-solve-wall-s`) remains as a safety net against a runaway solve; a solve it stops would be reported
# as its own status, **timeout**. It is far above the slowest solve of Table III (the slowest converged
# one took {glue:text}`slowest_solve` s; a non-converging D-OCP solve stops at 200 iterations, at most
# about 1 s each), so no status of this book depends on the machine's speed or load. D-OCP constrains each cruise interval only against the circles near it (an active set of
# interval-circle pairs, `CircleOptions.active_set`): the pairs within 400 m of the straight initial
# guess first, then, re-solving from the solution, every pair the solution comes within 50 m of, until
# the solution clears every circle. A relaxation whose solution is feasible for the full problem is a
# local optimum of it; on a dense corridor it keeps a few hundred of the 5,000-10,000 pairs, and one
# iteration costs milliseconds instead of seconds.
# D-OCP's obstacle constraint keeps the whole Hermite cubic of each cruise interval (its four Bernstein
# control points) outside every circle, as GCS-OCP keeps it inside its regions (chapter 4).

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
departure = "2026-01-01T12:00:00.000000Z"  # ISO 8601: epoch of the plans' times
workdir = "../_out/book"
results_dir = None  # the result tables; None: the committed data/results (uamlit results)

# %% tags=[]
from dataclasses import replace
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

from myst_nb import glue

from uamlit.data.buildings import load_buildings
from uamlit.report.exports import parse_departure
from uamlit.report.outputs import write_plan
from uamlit.params import CorridorOptions, Params
from uamlit.pipeline import PlanConfig, plan
from uamlit.data.scenarios import Scenario
from uamlit.studies import results

out = Path(workdir)
scenario = Scenario(origin_lat, origin_lon, altitude_m, origin_elev_m,
                    dest_lat, dest_lon, dest_elev_m)
p = replace(Params(), corridor=replace(CorridorOptions(), half_width_m=half_width_m))
data = load_buildings(buildings)

# %% [markdown] tags=[]
# ## The three methods on the book's flight

# %% tags=[]
plans = {m: plan(scenario, data, m, PlanConfig(params=p)) for m in ("bl1", "d-ocp", "gcs-ocp")}
for m, r in plans.items():   # (chapter 6 reads the summaries of another flight)
    _ = write_plan(r, out / m, departure=parse_departure(departure))
summaries = {m: r.summary() for m, r in plans.items()}
keys = ["status", "flight_time_s", "n_obstacles", "lower_bound_s", "gap_pct", "energy_MJ",
        "n_solves"]
side = pd.DataFrame({m: {k: r.get(k) for k in keys} for m, r in summaries.items()})
side.loc["verified"] = [r.get("verification", {}).get("passed") if m != "bl1" else None
                        for m, r in summaries.items()]
side

# %% tags=["nbval-ignore-output"]
pd.DataFrame({m: {"runtime_s": r.get("runtime_s"), "ipopt_time_s": r.get("ipopt_time_s")}
              for m, r in summaries.items()})

# %% [markdown] tags=[]
# ## Scaling with the number of obstacles (the paper's Fig. 4)
#
# For every row of Table III (the results table of chapter 6, `data/results/table3.csv`): the size of one
# NLP (at the smallest $N_{cr}$ of the set) and the median IPOPT time of one solve, against the number of
# obstacles. GCS-OCP's size depends on the regions of its candidate and their sides; D-OCP's grows with
# every obstacle (one separating direction per cruise segment and circle).

# %% tags=[]
table = results.read("table3", results_dir)
glue("slowest_solve", f"{table['ipopt_s_max_solve'].max():.0f}", display=False)
scaling = table[table["method"].isin(["gcs-ocp", "d-ocp"])]
scaling[["origin", "altitude_m", "n_obstacles", "method", "status", "nlp_variables",
         "nlp_constraints", "nlp_iterations"]]

# %% tags=[]
fig, axs = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
for method, g in scaling.groupby("method"):
    g = g.sort_values("n_obstacles")
    for ax, col in zip(axs, ("ipopt_s_per_solve", "nlp_variables", "nlp_constraints")):
        ax.plot(g["n_obstacles"], g[col], "o", label=method)
        ax.set_xlabel("number of obstacles")
        ax.set_ylabel(col.replace("_", " "))
axs[0].set_yscale("log")
axs[0].legend()
plt.show()

# %% [markdown] tags=[]
# *Figure 5.1: one IPOPT solve of D-OCP and GCS-OCP: median solver time, NLP variables and constraints
# against the number of obstacles (every row of Table III).*

# %% [markdown] tags=[]
# ### Beyond Table III: denser corridors
#
# Table III's corridors hold at most about 200 obstacles; Midtown's hold up to 600. The stage times of
# GCS-OCP and D-OCP on the corridor from Columbus Circle to JFK (`benchmarks/bench_scaling.py`, run once
# on one 2-core machine; at 136 m that origin is enclosed by buildings, 139 m frees it):

# %% tags=[]
scale = results.read("scaling", results_dir)   # benchmarks/bench_scaling.py --out
scale[["corridor", "altitude_m", "method", "status", "n_obstacles", "n_regions", "n_solves",
       "gap_pct", "iris_s", "gcs_s", "ocp_s", "total_s"]].round(2)

# %% tags=["remove-cell"]
dense = scale[scale["method"] == "gcs-ocp"].sort_values("n_obstacles").iloc[-1]
glue("dense_obs", int(dense["n_obstacles"]), display=False)
glue("dense_solves", int(dense["n_solves"]), display=False)
glue("dense_gap", f"{dense['gap_pct']:.1f}", display=False)
glue("dense_iris", f"{dense['iris_s']:.1f}", display=False)
glue("dense_gcs", f"{dense['gcs_s']:.1f}", display=False)
glue("dense_ocp", f"{dense['ocp_s']:.0f}", display=False)
glue("dense_docp", scale[(scale["method"] == "d-ocp")
                         & (scale["n_obstacles"] == dense["n_obstacles"])]["status"].iloc[0],
     display=False)

# %% [markdown] tags=[]
# *Table 5.3: the stages on the dense corridors (times in s, of one machine).*
#
# IRIS and GCS stay within seconds ({glue:text}`dense_iris` s and {glue:text}`dense_gcs` s at
# {glue:text}`dense_obs` obstacles), and the OCP stage takes {glue:text}`dense_solves` solve(s)
# ({glue:text}`dense_ocp` s); D-OCP ends {glue:text}`dense_docp`. No flight comes within 1 % of the bound
# there (the gap is {glue:text}`dense_gap` %: the turns, chapter 4's Table 4.4), so the search cannot
# certify; it stops on the `calibrated` rule of Algorithm 1 instead of trying every candidate at every
# $N_{cr}$.
#
# ### Tower-side vertiports
#
# The routes of chapter 4's Table 4.4, with those the planner cannot fly: free points within 60 m of a
# buffered footprint in three districts, to JFK at 136 m (`uamlit.studies.dense`, the committed
# `data/results/dense.csv`; `benchmarks/bench_dense.py` plans them on Dask beside two Table III rows).

# %% tags=[]
dense = results.read("dense", results_dir)   # uamlit.studies.dense.dense_table
dense[["route", "status", "stop_reason", "n_solves", "iterations_max", "flight_time_s", "gap_pct", "runtime_s"]].round(2)

# %% tags=[]
for _, row in dense[dense["status"] != "ok"].iterrows():
    print(f"{row['route']}: {row['status_reason']}")

# %% tags=["remove-cell"]
ok = dense[dense["status"] == "ok"]
dnc = dense[dense["status"] == "dnc"]
for key, value in {"tw_n": len(dense), "tw_ok": len(ok), "tw_cert": int((ok["stop_reason"] == "certified").sum()),
                   "tw_median": f"{ok['runtime_s'].median():.0f}", "tw_worst": f"{ok['runtime_s'].max():.0f}",
                   "tw_nf": int((dense["status"] == "not flyable").sum()),
                   "tw_worst_route": ok.loc[ok["runtime_s"].idxmax(), "route"],
                   "tw_worst_solves": int(ok.loc[ok["runtime_s"].idxmax(), "n_solves"]),
                   "tw_worst_best": ok.loc[ok["runtime_s"].idxmax(), "best_solve"],
                   "tw_repaired": int(ok["best_solve"].str.count("/").gt(1).sum()),
                   "tw_iter": int(ok["iterations_max"].max()),
                   "tw_iter_route": ok.loc[ok["iterations_max"].idxmax(), "route"],
                   "tw_dnc_note": (f"{len(dnc)} route(s) end dnc: no solve converged within the limit."
                                   if len(dnc) else "No route ends dnc.")}.items():
    glue(key, value, display=False)

# %% [markdown] tags=[]
# *Table 5.4: GCS-OCP from tower-side origins to JFK at 136 m (run times in s, of one machine, with the
# two re-solves of Table 4.4 not counted).* Of {glue:text}`tw_n` routes {glue:text}`tw_ok` fly,
# {glue:text}`tw_cert` of them certified within 1 %, in a median of {glue:text}`tw_median` s and at most
# {glue:text}`tw_worst` s per flight (the slowest, {glue:text}`tw_worst_route`, takes
# {glue:text}`tw_worst_solves` solves until its solve {glue:text}`tw_worst_best` verifies). Among the towers the
# mesh-accuracy guards are needed: {glue:text}`tw_repaired` of the {glue:text}`tw_ok` flights are repaired
# solves (`.../guarded` or `.../midpoint`, chapter 4), whose first solve, without the heading guard, failed
# verification. {glue:text}`tw_nf` route(s) cannot be flown
# and say why in one line, at once: the free space joins them to the route only through a passage narrower
# than the 5 m the trajectory needs with its 2 m margin (its place, its width, the free space's width and the
# altitude at which a building beside it stops being an obstacle are printed above). An origin closer than
# the margin to a buffer is refused the same way when the routes are drawn. {glue:text}`tw_dnc_note` The
# solves here need up to {glue:text}`tw_iter` IPOPT iterations ({glue:text}`tw_iter_route`), more than
# D-OCP's 200: this is why GCS-OCP's solves have a budget of 400 (an iteration costs 20-60 ms). At 200,
# Midtown (c) ended `dnc`: every solve of its search stopped at the limit, and every candidate was tried at
# every $N_{cr}$ (`tests/test_pipeline.py` plans it).
