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
# # 7. Beyond the paper: energy, wind at altitude, the best cruise altitude
#
# The paper minimises the flight time in one constant wind at a few given altitudes, and its conclusion
# names what it leaves out: energy as an objective, and wind that varies with altitude and time. An
# operator asks the next questions at once: what does a few per cent more time buy in battery energy,
# how does a windy day change the flight, and at which altitude should it go? This chapter answers them
# with the same verified three-phase OCP, for the five origins of Table III.
#
# **Objectives.** `uamlit plan --objective time|energy|cost-index --cost-index C` minimises the flight
# time $t_F$ (the paper's), the battery energy $E(t_F)$, or the *cost index* combination
# $t_F + c\,E(t_F)$, with $c$ in seconds per MJ: what one MJ of battery is worth in seconds of flight.
# Every flight also reports a lower bound on its energy (`uamlit.trajectory.bounds.phase_energy_bound`),
# built as the time bound is, one phase at a time, each step a relaxation of the model: a phase starts and
# ends at the same speed (rest to rest, or hover airspeed to hover airspeed), so accelerating and slowing
# back down costs at least the steady flight at each speed, and the energy of a phase is at least the
# integral of the least steady power at its speed; the vertical phases must cover their height and the
# cruise its distance in the wind (the least-time path among the obstacles, or the displacement), which
# Jensen's inequality on the convex hull of that power turns into a bound over the phase's duration; roll
# only adds power. With `--objective energy` Algorithm 1 stops as soon as a verified flight is within 5 %
# of this bound (*certified*), as it does within 1 % of the time bound for `time`.
#
# **Wind that varies with altitude.** A profile $W(h)$ (`uamlit.data.wind_profile`) is tabulated
# (Open-Meteo's hourly wind at 10, 80, 120 and 180 m above ground and at the pressure levels above,
# interpolated linearly in height) or a power law $|W(h)| = |W_{ref}| ((h - z_g)/h_{ref})^\alpha$. The
# cruise and the GCS edge costs see the wind at the cruise altitude; the vertical phases hover in the
# wind of every altitude they pass ($V_l = |W(h)|$, heading into it), which changes their drag, thrust
# and power, and the verification re-simulates them in it. The paper's constant wind stays the default
# and reproduces Table III. Planning in strong wind exposed two small frame effects of the planar
# transcription, now modelled: a wind of constant true direction turns by about 0.1° in the grid axes
# across a route, and a flight at altitude $h$ covers $R/(R+h)$ of the ground distance per metre flown
# (with the projection's scale factor). Without them, the flights in the windy profile and those above
# about 250 m ended metres away from their planar re-simulation over the ellipsoid, beyond the 1 m that
# verification allows; with them, every flight of this chapter ends within {glue:text}`frame_max` m of it.
#
# **The best altitude.** `uamlit best-altitude` plans a flight over a grid of cruise altitudes on Dask,
# from the lowest permitted (136 m) to where the corridor's obstacles vanish (the tallest top plus the
# 50 m buffer), plus 100 and 250 m above, and reports the altitude of least time, energy or cost index
# with the curve. Higher means fewer obstacles and, in a real profile, stronger wind, but a longer climb
# and descent at 1.5 m/s.
#
# The results below come from `uamlit results` (`uamlit.studies.beyond`, run on Dask and cached like
# Table III, written to `data/results/pareto.csv`, `wind.csv` and `altitudes.csv`); every flight is
# GCS-OCP, verified as flown. (The wind and altitude flights are planned by Algorithm 1, which moves on
# until a solve verifies; each Pareto point is one solve of the route's candidate, and the table says
# whether it verified.)

# %% tags=["parameters"]
results_dir = None  # the result tables; None: the committed data/results (uamlit results)
# a date (YYYY-MM-DD) and hour (UTC) to plan the book's flight in Open-Meteo's wind profile of that
# hour (needs a network); None: skipped
wind_date = None
wind_hour = 12
# the book's flight (chapters 1-5), planned in the real profile of section 7.4
origin_lat = 40.8254
origin_lon = -73.92008
origin_elev_m = 35.0
dest_lat = 40.63972
dest_lon = -73.77889
dest_elev_m = 4.0
altitude_m = 136.0
buildings = None  # building file; None: $UAMLIT_BUILDINGS, else the embedded NYC file

# %% tags=[]
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from myst_nb import glue

from uamlit.report import plots, tables
from uamlit.studies import beyond
from uamlit.studies.altitude import altitude_slopes, best_altitude_table
from uamlit.studies.results import read
from uamlit.trajectory.algorithm1 import n_cruise_of_label

pareto, wind, altitudes, table3 = (read(name, results_dir)
                                   for name in ("pareto", "wind", "altitudes", "table3"))
glue("frame_max", f"{max(wind['frame_error_m'].max(), altitudes['frame_error_m'].max()):.2f}", display=False)

# %% [markdown] tags=[]
# ## 7.1 The time-energy trade-off
#
# For the book's flight (origin 5, the Bronx, at 136 m) and a dense Manhattan row (origin 3, the Upper
# West Side, at 136 m), the cost index sweeps from 0 (minimum time) to 100 s/MJ, and the energy
# objective closes the front. The route is held fixed (the candidate polygon sequence and $N_{cr}$ of the
# minimum-time plan), so the front shows the speed and power trade-off along one route; a point that does
# not verify is solved again at the next finer $N_{cr}$. Every point is verified as flown, its energy
# included: the power of the re-simulated flight, integrated over every interval, may exceed the
# flight's energy by at most 0.5 % (the flights below that weigh energy are exact to 0.01 %). That check is why the energy-leaning points are transcribed with
# more care than the minimum-time ones. The least-energy cruise is a singular arc (its power is nearly
# linear in the pitch), so without guards Hermite-Simpson's pitch chattered between nodes and midpoints:
# the flight drifted 11-22 m from its re-simulation and under-counted its energy by up to 1.4 %. With
# an energy quadrature guard, a bound on the Hermite midpoint's error and a small control smoothing
# (`GuardOptions.energy_error_tol_j`, `midpoint_error_tol_m`, `energy_control_smoothing`)
# {glue:text}`p_first_n` of the {glue:text}`p_points` points verify at the route's own $N_{cr}$.

# %% tags=[]
fig, ax = plt.subplots(figsize=(7, 4.5))
for (origin, name), front in pareto.groupby(["origin", "name"], sort=False):
    plots.pareto_axes(front, ax, label=f"origin {origin}, {name}")
ax.legend(fontsize=8)
plt.show()

# %% [markdown] tags=[]
# *Figure 7.1: flight time against battery energy along the Pareto fronts (GCS-OCP at 136 m, the paper's
# wind). Labels: the cost index $c$, s/MJ. Square: minimum time; diamond: minimum energy. Filled points
# passed verification as flown, hollow ones did not.*

# %% tags=[]
cols = ["origin", "objective", "cost_index_s_per_mj", "flight_time_s", "energy_mj", "time_pct",
        "energy_pct", "verified", "n_cruise"]
pareto[cols].style.set_uuid("pareto").format({"cost_index_s_per_mj": "{:g}", "flight_time_s": "{:.1f}", "energy_mj": "{:.2f}",
                           "time_pct": "{:+.2f}", "energy_pct": "{:+.2f}"}, na_rep="-").hide(axis="index")

# %% [markdown] tags=[]
# *Table 7.1: the fronts' points; time and energy in per cent of the minimum-time flight's.*

# %% tags=["remove-cell"]
for origin, front in pareto.groupby("origin", sort=False):
    t, e = front.iloc[0], front.iloc[-1]
    glue(f"p{origin}_t0", f"{t['flight_time_s']:.1f}", display=False)
    glue(f"p{origin}_e0", f"{t['energy_mj']:.1f}", display=False)
    glue(f"p{origin}_t1", f"{e['flight_time_s']:.1f}", display=False)
    glue(f"p{origin}_e1", f"{e['energy_mj']:.1f}", display=False)
    glue(f"p{origin}_dt", f"{e['time_pct']:.1f}", display=False)
    glue(f"p{origin}_de", f"{-e['energy_pct']:.1f}", display=False)
    ok = front[front["verified"] & (front["time_pct"] <= 2.0)]
    glue(f"p{origin}_2pct", f"{-ok['energy_pct'].min():.1f}", display=False)
    glue(f"p{origin}_verified", f"{int(front['verified'].sum())} of {len(front)}", display=False)
book = table3[(table3["origin"] == "5") & (table3["altitude_m"] == 136) & (table3["method"] == "gcs-ocp")].iloc[0]
glue("p_points", len(pareto), display=False)
glue("p_first_n", int((pareto["verified"] & (pareto["n_cruise"] == pareto["route"].map(n_cruise_of_label))).sum()),
     display=False)
glue("p5_ebound", f"{book['energy_lower_bound_MJ']:.1f}", display=False)
glue("p5_ebound_pct", f"{100 * (pareto[pareto['origin'] == '5']['energy_mj'].min() / book['energy_lower_bound_MJ'] - 1):.1f}",
     display=False)

# %% [markdown] tags=[]
# On the book's flight the minimum-time end takes {glue:text}`p5_t0` s and {glue:text}`p5_e0` MJ; the
# minimum-energy end {glue:text}`p5_t1` s and {glue:text}`p5_e1` MJ: {glue:text}`p5_dt` % more time for
# {glue:text}`p5_de` % less energy. The first per cents of time are the cheapest: up to 2 % more time
# saves {glue:text}`p5_2pct` % of the energy. On the Manhattan row the ends are {glue:text}`p3_t0` s /
# {glue:text}`p3_e0` MJ and {glue:text}`p3_t1` s / {glue:text}`p3_e1` MJ ({glue:text}`p3_dt` % more time,
# {glue:text}`p3_de` % less energy; 2 % more time saves {glue:text}`p3_2pct` %). Verified: {glue:text}`p5_verified`
# points on the book's flight, {glue:text}`p3_verified` on the Manhattan row. The route is the same, so
# the saving comes from flying it slower than $V_{l,max}$, where the drag power is lower. The energy
# bound of the book's flight is {glue:text}`p5_ebound` MJ: its least-energy flight is within
# {glue:text}`p5_ebound_pct` % of any flight's energy.

# %% [markdown] tags=[]
# ## 7.2 Wind that varies with altitude
#
# Three conditions for the five origins at 136 m: a calm day, the paper's constant wind (4.9 m/s north,
# 1.6 m/s east, at every height), and a windy day given by a **synthetic** power-law profile (8 m/s at
# 10 m, $\alpha = 0.3$, a city-centre exponent, blowing from the paper's direction; made up, not data).
# With a network, set `wind_date` in the parameters to plan the book's flight in the real profile of that
# hour (section 7.4).

# %% tags=[]
plots.wind_profile_axes(beyond.WINDS, np.linspace(0, 1300, 131))
plt.show()

# %% [markdown] tags=[]
# *Figure 7.2: the wind speed of the three conditions against altitude (the synthetic windy profile is
# made up, not data).*

# %% tags=[]
effect = tables.wind_effect_table(wind)
effect.style.set_uuid("wind").format({"flight_time_s": "{:.1f}", "energy_MJ": "{:.2f}", "time vs paper's wind %": "{:+.2f}",
                     "energy vs paper's wind %": "{:+.2f}"}, na_rep="-").hide(axis="index")

# %% [markdown] tags=[]
# *Table 7.2: GCS-OCP (minimum time) for the five origins at 136 m in each wind; the change from the
# paper's wind, %. "windy (synthetic)" is a made-up profile.*

# %% tags=["remove-cell"]
def pct_range(col: pd.Series) -> str:
    return f"{col.min():+.1f} to {col.max():+.1f}"


for w, key in (("calm", "calm"), ("windy (synthetic)", "windy")):
    sub = effect[effect["wind"] == w]
    glue(f"{key}_ok", f"{int((sub['status'] == 'ok').sum())} of {len(sub)}", display=False)
    glue(f"{key}_dt", pct_range(sub["time vs paper's wind %"]), display=False)
    glue(f"{key}_de", pct_range(sub["energy vs paper's wind %"]), display=False)
glue("windy_136", f"{beyond.WINDS['windy (synthetic)'].speed(136.0):.1f}", display=False)
windy = effect[effect["wind"] == "windy (synthetic)"]
glue("windy_cheaper", ", ".join(windy[windy["energy vs paper's wind %"] < 0]["origin"]) or "none", display=False)

# %% [markdown] tags=[]
# Against the paper's wind, a calm day changes the flight times by {glue:text}`calm_dt` % and the
# energies by {glue:text}`calm_de` % ({glue:text}`calm_ok` verified); the windy profile,
# {glue:text}`windy_136` m/s at 136 m and blowing towards the north-northeast, changes them by
# {glue:text}`windy_dt` % and {glue:text}`windy_de` % ({glue:text}`windy_ok` verified). The time and the
# energy move apart because the wind acts twice. In cruise it changes the ground speed: the routes to JFK
# run south-east, so this wind is mostly a cross-wind with a head-wind part, and the flights take longer.
# In the vertical phases the vehicle hovers in it, and a hover in wind needs less power (the edgewise
# flow through the rotors lowers the induced velocity of Eq. 2), Table 7.3:

# %% tags=[]
hover = tables.hover_power_table(beyond.WINDS, (50.0, 136.0))
hover.style.set_uuid("hover").format({"altitude_m": "{:g}", "wind_ms": "{:.1f}", "hover power kW": "{:.1f}"}).hide(axis="index")

# %% [markdown] tags=[]
# *Table 7.3: the battery power of a steady hover in each wind at 50 m and 136 m (Eq. 1 with
# $V_l = |W(h)|$).*

# %% tags=["remove-cell"]
hp = hover.set_index(["wind", "altitude_m"])["hover power kW"]
glue("hover_calm", f"{hp[('calm', 136.0)]:.0f}", display=False)
glue("hover_paper", f"{hp[('paper', 136.0)]:.0f}", display=False)
glue("hover_windy", f"{hp[('windy (synthetic)', 136.0)]:.0f}", display=False)

# %% [markdown] tags=[]
# At 136 m a hover takes {glue:text}`hover_calm` kW on a calm day, {glue:text}`hover_paper` kW in the
# paper's wind and {glue:text}`hover_windy` kW in the windy profile: the climbs and descents get cheaper
# as the wind strengthens, which outweighs the longer cruise at origins {glue:text}`windy_cheaper`
# (Table 7.2).

# %% [markdown] tags=[]
# ## 7.3 The best cruise altitude
#
# Every origin over its altitude grid (four altitudes from 136 m to where its corridor's obstacles
# vanish, 100 and 250 m above, and the paper's altitudes), in the paper's wind and in the windy profile.

# %% tags=[]
winds = list(dict.fromkeys(altitudes["wind"]))
plots.altitude_curves(altitudes, winds)
plt.show()

# %% [markdown] tags=[]
# *Figure 7.3: flight time (top) and battery energy (bottom) of the verified GCS-OCP flights against the
# cruise altitude, per origin and wind; rings mark the paper's altitudes. The windy profile is
# synthetic.*

# %% tags=[]
best = best_altitude_table(altitudes)
best.drop(columns=["grid"]).style.set_uuid("best_altitude").format(precision=1).hide(axis="index")

# %% [markdown] tags=[]
# *Table 7.4: per origin and wind, the verified altitude of least time (with its time and energy), that of
# least energy, and the best of the paper's altitudes (by time).*

# %% tags=["remove-cell"]
n_cases = len(best)
glue("n_rows", n_cases, display=False)
glue("n_lowest_time", int((best["best for time, m"] == 136.0).sum()), display=False)
glue("n_lowest_energy", int((best["best for energy, m"] == 136.0).sum()), display=False)
glue("alt_verified", f"{int((altitudes['status'] == 'ok').sum())} of {len(altitudes)}", display=False)
slopes = altitude_slopes(altitudes)
for w, key in (("paper", "paper"), ("windy (synthetic)", "windy")):
    sub = slopes[slopes["wind"] == w]
    glue(f"{key}_s100", f"{sub['s per 100 m'].min():.1f}-{sub['s per 100 m'].max():.1f}", display=False)
    glue(f"{key}_mj100", f"{sub['MJ per 100 m'].min():.2f}-{sub['MJ per 100 m'].max():.2f}", display=False)

# %% [markdown] tags=[]
# The lowest permitted altitude, 136 m, is the fastest in {glue:text}`n_lowest_time` and the least
# energy in {glue:text}`n_lowest_energy` of the {glue:text}`n_rows` cases (five origins, two winds), and
# the paper's altitudes above it are slower. Over the grid each 100 m of altitude adds
# {glue:text}`paper_s100` s and {glue:text}`paper_mj100` MJ in the paper's wind,
# {glue:text}`windy_s100` s and {glue:text}`windy_mj100` MJ in the windy profile (least-squares slopes
# per origin): the climb and the descent at 1.5 m/s take 2 x 67 s per 100 m, while the corridors above
# the tallest buildings are barely shorter than the routes between them, and the wind of the windy
# profile grows with height. Verified: {glue:text}`alt_verified` flights of the grid.

# %% [markdown] tags=[]
# ## 7.4 A real day
#
# With `wind_date` set (and a network), this cell fetches Open-Meteo's wind profile of that hour at the
# origin and plans the book's flight in it; the fitted power law is shown beside it.

# %% tags=["nbval-ignore-output"]
if wind_date is None:
    print("wind_date is None: no real profile fetched (set it, e.g. '2024-03-01', with a network)")
else:
    from uamlit.data.scenarios import Scenario
    from uamlit.data.buildings import load_buildings
    from uamlit.data.wind_profile import ProfileQuery, fetch_openmeteo_profile, fit_power_law
    from uamlit.pipeline import PlanConfig, plan

    flight = Scenario(origin_lat, origin_lon, altitude_m, origin_elev_m, dest_lat, dest_lon, dest_elev_m)
    real = fetch_openmeteo_profile(ProfileQuery(flight.origin_lat, flight.origin_lon, wind_date, wind_hour))
    law = fit_power_law(real, ground_elevation_m=flight.origin_elev_m)
    plots.wind_profile_axes({real.source: real, law.describe(): law}, np.linspace(0, 1300, 131))
    plt.show()
    r = plan(flight, load_buildings(buildings), "gcs-ocp", PlanConfig(wind_profile=real))
    print(r.status, r.summary()["flight_time_s"], "s", r.summary()["energy_MJ"], "MJ")
