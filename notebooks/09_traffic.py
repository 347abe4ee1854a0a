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
# # 9. Traffic: many flights, separated by proof
#
# One safe flight is not air traffic. An operator or a regulator asks next how many flights the city's
# vertiports can carry at once, at what delay, with no two aircraft ever too close. `uamlit traffic`
# answers that over the atlas of chapter 8. It takes a schedule of flight requests: an origin, a
# destination, an earliest departure and a priority. Each flight flies one of the atlas's routes, verified
# as flown. The requests are deconflicted by pad slots and ground delay, and by the other altitudes where
# delay alone is not enough. Then the separation of every pair of flights is *proven* on the flights as
# flown: the check reads back the published `tracks.csv` and uses exact closest approaches, never
# samples.
#
# **The rules** (`uamlit.traffic.separation.SeparationOptions`) are the published ones:
#
# - En route, two aircraft must be 0.3 NM (556 m) apart horizontally, as in NASA's UAM strategic
#   deconfliction study, or 450 ft (137 m) apart vertically, the RTCA DO-365 well-clear threshold (no
#   UAM-specific value is published).
# - At a vertiport, one operation per pad per 60 s (NASA).
# - Inside a 600 m *terminal area* that two flights share, the pad slots replace the en-route minima.
#   Nowhere may two aircraft come closer than the near-mid-air-collision volume (500 ft horizontally,
#   100 ft vertically).
#
# Each track carries a margin: the distance within which the re-simulated flight and the solved one stay
# of the published polyline at every instant. The two flights' margins are added to every minimum.
#
# **The scenario** is the committed run, built by
# `uamlit traffic --generate --flights-per-hour 334 --hours 3 --seed 1 --capacity 100,200,300,400,500 --sensitivity 200 --no-pictures --out data/results/traffic`.
# It has {glue:text}`n_req` requests over three hours among the {glue:text}`n_sites` vertiports that
# the committed atlas flies. They are drawn by a gravity model: pair $(o, d)$ with probability
# proportional to $\text{pads}_o \cdot \text{pads}_d$, at times uniform over the window.

# %% tags=["parameters"]
results_dir = None  # the result tables; None: the committed data/results (with the traffic in traffic/)

# %% tags=[]
import pandas as pd
from myst_nb import glue

from uamlit import maps, plots
from uamlit.data.vertiports import load_vertiports
from uamlit.traffic import run as traffic
from uamlit.traffic.separation import SeparationOptions, check_separation

sites = load_vertiports()
t = traffic.read_traffic(results_dir)
flights, summary, pairs = t["flights"], t["summary"], t["pairs"]
flown = flights[flights["status"] == "flown"]
rules = SeparationOptions()
glue("n_req", f"{summary['flights_requested']:,}", display=False)
glue("n_sites", str(summary["vertiports"]), display=False)
glue("n_flown", f"{summary['flights_flown']:,}", display=False)
glue("n_not_flown", f"{summary['flights_not_flown']:,}", display=False)
glue("n_losses", str(summary["losses_of_separation"]), display=False)
glue("n_pairs", f"{summary['pairs_checked_exactly']:,}", display=False)
glue("n_overlap", f"{summary['pairs_overlapping_in_time']:,}", display=False)
glue("d_median", f"{summary['delay_median_s'] / 60:.1f}", display=False)
glue("d_p95", f"{summary['delay_p95_s'] / 60:.1f}", display=False)
glue("d_max", f"{summary['delay_max_s'] / 60:.1f}", display=False)
glue("delayed_pct", f"{100 * summary['delayed_share']:.0f}", display=False)
glue("alt_changed", str(summary["altitude_changed"]), display=False)
glue("alt_split", ", ".join(f"{n:,} at {float(h):g} m" for h, n in sorted(summary["altitudes"].items(),
                                                                       key=lambda kv: float(kv[0]))), display=False)
glue("margin_max", f"{summary['track_margin_max_m']:.1f}", display=False)
glue("min_h", f"{summary['min_horizontal_en_route_m']:.0f}", display=False)
pd.DataFrame([{"": k, "value": v} for k, v in summary.items() if not isinstance(v, (dict, list))])

# %% [markdown] tags=[]
# ## 9.1 The traffic of three hours
#
# Of the {glue:text}`n_req` requests, {glue:text}`n_flown` fly and {glue:text}`n_not_flown` find no slot
# within the hour that a flight may wait. The median ground delay is {glue:text}`d_median` min, the 95th
# percentile {glue:text}`d_p95` min and the largest {glue:text}`d_max` min; {glue:text}`delayed_pct` %
# of the flights leave late. Table 9.1 gives the causes. A pad slot means a pad of the origin, or of the
# destination at the arrival time, was taken. Separation means the exact check found a loss with a
# flight committed before. {glue:text}`alt_changed` flights fly at another altitude than their fastest;
# by cruise altitude the flights split as {glue:text}`alt_split`. The atlas's 450 m layer cruises 250 m
# above its 200 m layer, so the two never meet outside the terminal areas, whatever the tracks' margins.

# %% tags=[]
flown.groupby("cause").agg(flights=("flight_id", "size"), delay_median_s=("delay_s", "median"),
                           delay_max_s=("delay_s", "max")).round(1)

# %% [markdown] tags=[]
# Figure 9.1 animates the first half hour of the run, with each aircraft every 30 s coloured by its
# delay. `traffic_map.html` and `traffic.czml`, for Cesium's time slider, hold the whole run; they are
# written by `uamlit traffic` without `--no-pictures`.

# %% tags=["nbval-ignore-output"]
tracks_utc = t["tracks"].assign(time_utc=pd.to_datetime(t["tracks"]["time_utc"], utc=True))
first = tracks_utc["time_utc"].min() + pd.Timedelta(minutes=30)
early = flown[pd.to_datetime(flown["departure_utc"], utc=True) < first]["flight_id"]
maps.traffic_map(tracks_utc[tracks_utc["flight_id"].isin(early)], sites, 30.0, flown)

# %% [markdown] tags=[]
# Pad use over time (Figure 9.2) shows where the capacity goes. Every vertiport of the model is one
# point, climbed and descended vertically, so every aircraft that uses it shares one column. A take-off
# cannot climb through a landing's descent, whatever the number of pads, and a climb or a descent at
# 1.5 m/s lasts a minute and a half. The busiest site carries {glue:text}`ops_max` operations in its busiest hour,
# {glue:text}`ops_pad_pct` % of the one operation per pad per minute that its pad slots would allow: the
# shared column, not the pads, sets the capacity.

# %% tags=[]
ops = pd.concat([pd.DataFrame({"site": flown["origin_id"], "t": flown["departure_utc"]}),
                 pd.DataFrame({"site": flown["dest_id"], "t": flown["arrival_utc"]})])
per_hour = ops.assign(h=pd.to_datetime(ops["t"], utc=True).dt.floor("h")).groupby(["site", "h"]).size()
busiest = per_hour.idxmax()[0]
glue("ops_max", str(int(per_hour.max())), display=False)
glue("ops_pad_pct", f"{100 * per_hour.max() / (60 * next(v.pads for v in sites if v.id == busiest)):.0f}",
     display=False)
ax = plots.pad_use_axes(flown, {v.id: v.pads for v in sites})

# %% [markdown] tags=[]
# ## 9.2 Separation, proven
#
# The check pairs flights through a broad phase: time bins and a grid of cells the size of the minimum.
# That leaves {glue:text}`n_pairs` pairs to check exactly, out of {glue:text}`n_overlap` pairs that
# overlap in time. On the union of both tracks' points the relative position is linear in time, so the
# lost instants are roots of a quadratic (horizontal) and a linear function (vertical). The result is
# **{glue:text}`n_losses` losses of separation**.
#
# The tracks' largest margin is {glue:text}`margin_max` m. Outside shared terminal areas, the closest
# horizontal approach of two vertically close aircraft is {glue:text}`min_h` m (Figure 9.3). Anyone can
# re-check this with their own code from `tracks.csv` (flight id, UTC time, latitude, longitude, altitude
# AMSL, linear between points) and `flights.csv` (the margins). The next cell re-checks it here from the
# committed files.

# %% tags=[]
tracks, _ = traffic.read_tracks(t["tracks"], flights)
recheck = check_separation(tracks, traffic.flight_sites(flights, sites), rules)
glue("recheck_losses", str(recheck.n_losses), display=False)
glue("recheck_pairs", f"{recheck.n_pairs_checked:,}", display=False)
ax = plots.separation_axes(pairs, rules.horizontal_m, rules.nmac_horizontal_m)

# %% [markdown] tags=[]
# Re-checked from the files: {glue:text}`recheck_pairs` pairs, {glue:text}`recheck_losses` losses.

# %% [markdown] tags=[]
# ## 9.3 Capacity
#
# The same generator at 100-500 flights per hour (one hour each, the same seed) gives the capacity curve
# of Figure 9.4. The median delay passes 5 minutes at {glue:text}`knee` flights per hour. Every point of
# the curve is deconflicted and its separation proven (the `losses` column of Table 9.2).

# %% tags=[]
curve = pd.read_csv(traffic.traffic_dir(results_dir) / "capacity.csv")
knee = traffic.demand_at_median_delay(curve)
glue("knee", "more than the largest measured" if knee is None else f"about {knee:.0f}", display=False)
ax = plots.capacity_axes(curve)
curve

# %% [markdown] tags=[]
# ## 9.4 Beside NASA's study
#
# NASA's study of 20 vertiports around Dallas-Fort Worth (Bosson and Lauderdale, AIAA Aviation 2018) has
# two hours of traffic and the same rules: 0.3 NM and 60 s. It reports zero losses of separation and how
# the total delay changes when the rules are relaxed. Table 9.3 relaxes ours in the same way, on the
# capacity curve's schedule at 200 flights per hour, where every flight still flies under every rule
# and the total delays compare the same flights (at this chapter's demand, flights that find no
# slot within the hour drop out of the total). The comparison is of direction and size only. NASA flies
# point masses on open routes and resolves conflicts in the air as well. Here full-dynamics flights among
# buildings are resolved on the ground, and the vertiports are points with one shared column.

# %% tags=[]
pd.read_csv(traffic.traffic_dir(results_dir) / "sensitivity.csv")

# %% [markdown] tags=[]
# ## 9.5 What it costs, and what is not built
#
# The committed run took {glue:text}`t_total` s on 2 cores: {glue:text}`t_resolve` s to deconflict and
# {glue:text}`t_check` s to prove the separation on two Dask worker processes. That is
# {glue:text}`t_per_flight` ms per flight and {glue:text}`realtime` times faster than the three hours it
# plans. `benchmarks/bench_traffic.py` measures the same.
#
# After the pass in priority order, `uamlit traffic --swap` (`ResolveOptions.swap_blocked`) tries each
# flight held back by the separation from a flight of its own priority with that flight the other way
# round, and keeps the pair when it arrives earlier in sum. Every flight placed again is checked exactly
# against every committed flight, and the global proof covers the result. It is off in the committed
# run: on these 1,002 flights it had not finished seven minutes after the pass in priority order.
#
# Not built yet:
#
# - re-planning a flight with a required time of arrival, and around the committed flights as moving
#   obstacles (the OCP's phase protocol takes such constraints, chapter 4);
# - a fast search over orderings (the swap of two flights above is too slow for the default), and
#   orderings of groups of more than two conflicting flights;
# - planning independent flights in parallel on Dask against one snapshot (the flights are committed
#   one after the other here; the proof and the studies of 9.3-9.4 run on the workers);
# - the dispersal of the pads of one vertiport.
#
# Until those exist, delay and another altitude are the levers when a route is busy.

# %% tags=[]
tim = t["timings"]
glue("t_total", f"{tim['total_s']:.0f}", display=False)
glue("t_resolve", f"{tim['resolve_s']:.0f}", display=False)
glue("t_check", f"{tim['check_s']:.0f}", display=False)
glue("t_per_flight", f"{tim['per_flight_ms']:.0f}", display=False)
glue("realtime", f"{3 * 3600 / tim['total_s']:.0f}", display=False)
pd.DataFrame([tim])
