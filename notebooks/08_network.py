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
# # 8. The network: an atlas of vertiport pairs
#
# Chapters 1-7 plan one flight at a time. An operator or a city planner asks a network question first:
# from each vertiport to each other, at which altitude, how long, how much energy, and where can we not
# fly? `uamlit atlas` answers it among the buildings. It plans every ordered pair of a vertiport file at
# every cruise altitude with GCS-OCP, exactly as `uamlit plan` does: each flight is verified as flown
# and carries its lower bound. The pairs run in chunks on Dask worker processes (a local cluster, or
# any scheduler with `--scheduler`). The results go into a GeoParquet of routes with their 4D tracks,
# and a rerun plans only what is missing.
#
# **The vertiports** (`data/vertiports.csv`, `uamlit.data.vertiports`) are the real heliports and
# airports of `data/places.csv` and *illustrative* sites: piers, parks and waterfront lots chosen
# where demand would be. Each illustrative site is labelled as such, and no authority stands behind
# it or behind any pad count. Every site is checked free at ground level and at each atlas altitude:
# it must not lie inside a building or inside a buffered obstacle, and it must lie inside the
# building data. The file stores the checks' results.
#
# **The atlas.** It covers all {glue:text}`n_sites` sites of the file at {glue:text}`altitudes`,
# {glue:text}`n_tasks` ordered pairs in all, built by
# `uamlit atlas --vertiports data/vertiports.csv --altitudes 200,300,450 --out data/results/atlas` (the
# command is in the README). Every flight is planned as `uamlit plan` plans it (the heading guard on
# demand, 400 iterations per solve), with a budget of 6 solves per flight's search instead of 10. Its
# flights' run times add up to {glue:text}`worker_hours` hours of worker time, about
# {glue:text}`wall_min` minutes on two worker processes. At 200 and 300 m most of Manhattan's towers
# stay below the 50 m clearance. 450 m is the lowest level that clears both by the vertical minimum of
# chapter 9 (137.16 m): a second layer for traffic, where only the supertall towers are obstacles. The
# atlas starts at 200 m because the lower altitudes are not yet affordable for the whole file: at 136 m a
# pair between the Manhattan sites took up to 5.6 minutes (the East 34th Street heliport to Yankee
# Stadium: 6 solves, none verified), and the first 40 flights at 136 m took 22 minutes on 2 cores (both
# measured beside a test run).

# %% tags=["parameters"]
results_dir = None  # the result tables; None: the committed data/results (with the atlas in atlas/)

# %% tags=[]
import pandas as pd
from myst_nb import glue

from uamlit import maps, plots
from uamlit.data.vertiports import load_vertiports
from uamlit.params import Limits
from uamlit.studies import atlas

sites = load_vertiports()
routes, summary = atlas.read_atlas(results_dir)
timings = atlas.read_timings(results_dir)
in_atlas = [v for v in sites if v.id in set(routes["origin_id"])]
altitudes = sorted(routes["altitude_m"].unique())
ok = routes[routes["status"] == "ok"]
glue("n_sites", str(len(in_atlas)), display=False)
glue("n_file", str(len(sites)), display=False)
glue("altitudes", (", ".join(f"{h:g}" for h in altitudes[:-1]) + " and " if len(altitudes) > 1 else "")
     + f"{altitudes[-1]:g} m", display=False)
glue("n_tasks", f"{len(routes):,}", display=False)
glue("worker_hours", f"{timings['runtime_s'].sum() / 3600:.1f}", display=False)
glue("wall_min", f"{timings['runtime_s'].sum() / 2 / 60:.0f}", display=False)
glue("n_ok", f"{len(ok):,}", display=False)
glue("n_certified", f"{int(ok['certified'].fillna(False).astype(bool).sum()):,}", display=False)
glue("gap_max", f"{ok['gap_pct'].max():.2f}", display=False)
glue("gap_median", f"{ok['gap_pct'].median():.2f}", display=False)
pd.DataFrame([{"id": v.id, "name": v.name, "borough": v.borough, "kind": v.kind, "pads": v.pads,
               "ground m": v.ground_elev_m, **dict(v.checks)} for v in in_atlas])

# %% [markdown] tags=[]
# ## 8.1 What the atlas says
#
# Of the {glue:text}`n_tasks` pairs, {glue:text}`n_ok` are flown and verified. Of those,
# {glue:text}`n_certified` are certified within 1 % of their lower bound; the median gap is
# {glue:text}`gap_median` % and the largest {glue:text}`gap_max` %. Every other pair is a row with
# its reason, never a gap in the table. The summary counts them per altitude.

# %% tags=[]
summary

# %% [markdown] tags=[]
# The routes as flown, one layer per altitude and coloured by flight time; a vertiport's marker grows
# with its pads (Figure 8.1).

# %% tags=["nbval-ignore-output"]
maps.atlas_map(routes, in_atlas)

# %% [markdown] tags=[]
# ## 8.2 Pair times and the best altitude
#
# Figure 8.2 shows the flight time of every pair at the lowest altitude. The matrix is not symmetric.
# In the paper's wind ($W_N$ 4.9, $W_E$ 1.6 m/s), a flight against the wind is slower than its return.

# %% tags=[]
ax = plots.pair_matrix_axes(atlas.pair_matrix(routes, altitudes[0]), label=f"flight time at {altitudes[0]:g} m, s")

# %% [markdown] tags=[]
# Figure 8.3 and Table 8.3 give, per pair flown at the lowest altitude, the time that the best of the
# atlas's altitudes saves against it. Higher means fewer obstacles and straighter paths, but a longer
# climb and descent at 1.5 m/s: the next altitude up costs {glue:text}`climb_cost_s` s more of vertical
# flight, the highest {glue:text}`climb_cost_top_s` s more than the lowest. Here {glue:text}`n_higher` of the {glue:text}`n_pairs` pairs are fastest higher up, and the
# largest saving is {glue:text}`saved_max` s ({glue:text}`saved_max_pct` %).

# %% tags=[]
best = atlas.best_altitudes(routes)
higher = best[best["best_altitude_m"] > best["reference_m"]]
glue("n_pairs", str(len(best)), display=False)
v_v = Limits().max_vertical_speed_ms
glue("climb_cost_s", f"{2 * (altitudes[1] - altitudes[0]) / v_v:.1f}" if len(altitudes) > 1 else "-", display=False)
glue("climb_cost_top_s", f"{2 * (altitudes[-1] - altitudes[0]) / v_v:.1f}", display=False)
glue("n_higher", str(len(higher)), display=False)
glue("saved_max", f"{best['saved_s'].max():.1f}", display=False)
glue("saved_max_pct", f"{best['saved_pct'].max():.1f}", display=False)
ax = plots.altitude_savings_axes(best)
best.sort_values("saved_s", ascending=False).head(10).round(2)

# %% [markdown] tags=[]
# ## 8.3 Where the atlas cannot fly, and where it is not certified
#
# A pair that cannot be flown has its reason. Newark and Staten Island lie outside the embedded building
# data, so nothing can be said about their obstacles there. A pair *cut off* at an altitude is closed by
# buildings within its corridor, and its line names the lowest cruise altitude that frees it. A pair whose
# regions *do not join* has a free way that is narrower than the trajectory's margins. A `dnc` pair did not
# converge within the iteration limit at any $N_{cr}$ of any candidate. Table 8.4 counts the pairs by
# reason; Table 8.5 gives the line of each pair that is not flown, apart from those outside the data.

# %% tags=[]
not_ok = routes[routes["status"] != "ok"]
not_ok.groupby(["altitude_m", "status", "reason"], dropna=False).size().rename("pairs").reset_index()

# %% tags=[]
with pd.option_context("display.max_colwidth", 400):
    display(not_ok[not_ok["reason"] != "outside the data"][["altitude_m", "origin_id", "dest_id", "reason",
                                                             "message"]])

# %% [markdown] tags=[]
# A flight that is ok but not certified within 1 % has its gap and the rule that stopped the search
# (Table 8.6; chapter 4 explains the calibrated stop; a search also stops at its `budget` of solves).
# {glue:text}`n_uncert_manhattan` of these {glue:text}`n_uncert` flights start or end in Manhattan.
# Among the towers the bound leaves out the turns, and a bound that charges them is future work; with
# the wind behind it a flight must also brake or turn out of its hover into the wind, which the bound
# charges only in part (chapter 4). The largest gap, {glue:text}`worst_gap` % ({glue:text}`worst_gap_pair`,
# {glue:text}`worst_gap_regions` free region), is the flight's side, on a route with no building in its
# way. IPOPT declared convergence at its tolerance far from the optimum: the flight climbs at a mean
# {glue:text}`worst_gap_vv` m/s, where the certified flights at its altitude climb at a median
# {glue:text}`peer_vv` m/s (1.5 m/s allowed). The search refines a solve only when it lies within 1 % of
# the certificate, and the pair has no other candidate, so it stopped there. The same pair is certified
# at {glue:text}`worst_gap_others`. `uamlit atlas --polish-tol 1e-6` solves such a flight again to a
# tighter tolerance. It is off in the committed atlas, because it would change rows planned without it;
# the README gives what it changes on the uncertified flights.

# %% tags=[]
uncert = ok[~ok["certified"].fillna(False).astype(bool)]
manhattan = {v.id for v in sites if v.borough == "Manhattan"}
glue("n_uncert", str(len(uncert)), display=False)
glue("n_uncert_manhattan", str(int((uncert["origin_id"].isin(manhattan) | uncert["dest_id"].isin(manhattan)).sum())),
     display=False)
worst_gap = uncert.loc[uncert["gap_pct"].idxmax()]
glue("worst_gap", f"{worst_gap['gap_pct']:.0f}", display=False)
glue("worst_gap_pair", f"{worst_gap['origin_id']} to {worst_gap['dest_id']} at {worst_gap['altitude_m']:g} m", display=False)
glue("worst_gap_regions", str(worst_gap["n_regions"]), display=False)
glue("worst_gap_vv", f"{atlas.vertical_rates(worst_gap)[0]:.2f}", display=False)
peers = ok[(ok["altitude_m"] == worst_gap["altitude_m"]) & ok["certified"].fillna(False).astype(bool)]
glue("peer_vv", f"{peers.apply(lambda r: atlas.vertical_rates(r)[0], axis=1).median():.2f}", display=False)
same = ok[(ok["origin_id"] == worst_gap["origin_id"]) & (ok["dest_id"] == worst_gap["dest_id"])
          & ok["certified"].fillna(False).astype(bool)]
glue("worst_gap_others", " and ".join(f"{h:g} m" for h in same["altitude_m"]) or "no other altitude", display=False)
uncert[["altitude_m", "origin_id", "dest_id", "flight_time_s", "lower_bound_s", "gap_pct", "stop_reason"]].round(2)

# %% [markdown] tags=[]
# ## 8.4 What it costs
#
# The run times come from the committed `timings.csv` of the atlas's run, measured on 2 cores with two
# Dask worker processes. Per pair the median is {glue:text}`rt_median` s and the 95th percentile
# {glue:text}`rt_p95` s. The slowest pair, {glue:text}`rt_worst_pair`, took {glue:text}`rt_worst` s.
# Its search ended with status {glue:text}`rt_worst_status` after {glue:text}`rt_worst_solves` solves.
# The pairs that cannot be flown take a fraction of a second, apart from the searches that end `dnc`. The
# flights to and from the airports take a median {glue:text}`rt_airports` s. The workers' CPU time is
# {glue:text}`cpu_share` % of their wall time (nothing else ran beside them).

# %% tags=[]
worst = timings.loc[timings["runtime_s"].idxmax()]
glue("rt_median", f"{timings['runtime_s'].median():.1f}", display=False)
glue("cpu_share", f"{100 * timings['cpu_s'].sum() / timings['runtime_s'].sum():.0f}", display=False)
glue("rt_p95", f"{timings['runtime_s'].quantile(0.95):.0f}", display=False)
glue("rt_worst", f"{worst['runtime_s']:.0f}", display=False)
h, o, d = worst["key"].split("/")
glue("rt_worst_pair", f"{o} to {d} at {h} m", display=False)
by_key = routes.set_index("key")
glue("rt_worst_status", str(by_key.loc[worst["key"], "status"]), display=False)
glue("rt_worst_solves", str(by_key.loc[worst["key"], "n_solves"]), display=False)
airports = routes["key"][routes["status"].eq("ok") & (routes["origin_id"].isin(["jfk", "laguardia"])
                                                      | routes["dest_id"].isin(["jfk", "laguardia"]))]
glue("rt_airports", f"{timings.set_index('key').loc[airports, 'runtime_s'].median():.1f}", display=False)
timings.sort_values("runtime_s", ascending=False).head(8)[["key", "runtime_s", "ocp_s", "ipopt_time_s"]].round(1)
