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
# # 4. The trajectory: a minimum-time optimal control problem through the regions
#
# For each candidate sequence of chapter 3, an optimal control problem (OCP) designs the whole flight:
# vertical ascent, level cruise, vertical descent (Sections II and III-C of the paper).
#
# **States and controls.** Ascent and descent: $s = [h, V_v]$, $u = [T, \theta]$. Cruise:
# $s = [x_E, x_N, \psi, V_l]$ at $h = h_c$, $u = [T, \theta, \phi]$.
#
# **Model.** Airspeed $V = \sqrt{V_l^2 + V_v^2}$, drag $D = \tfrac12 \rho V^2 S C_D$, rotor angle of attack
# $\alpha = \theta + \tan^{-1}(V_v / V_l)$, induced velocity $v_i$ from
# $v_i = v_h^2 / \sqrt{(V\cos\alpha)^2 + (V\sin\alpha + v_i)^2}$ with $v_h^2 = T / (2 n_r \rho \pi R^2)$
# (a decision variable with this equation, squared, as a constraint), profile power factor
# $F_p = 1 + 4.6 (V\cos\alpha / \Omega R)^2$, battery power
# $P = [\kappa T v_i + \tfrac18 \rho \pi \Omega^3 R^5 \sigma C_{d_r} F_p + \max(T V \sin\alpha, 0)] / \eta$
# and energy $E = \int P\,dt$. Dynamics: $\dot h = V_v$, $\dot V_v = (T\cos\theta - D\sin\gamma)/m - g$
# in the vertical phases; in cruise
#
# $$\dot x_E = V_l \sin\psi + W_E,\quad \dot x_N = V_l\cos\psi + W_N,\quad
#   \dot\psi = \frac{T \sin\phi}{m V_l},\quad \dot V_l = \frac{T\cos\phi\sin\theta - D\cos\gamma}{m}.$$
#
# **Frame.** The paper writes the cruise in latitude and longitude,
# $\dot\lambda = (V_l\cos\psi + W_N)/(R_e + h)$, $\dot\tau = (V_l\sin\psi + W_E)/((R_e + h)\cos\lambda)$.
# uamlit solves it in EPSG:32118 metres, where the polygons of chapter 2 are linear constraints
# $A_i x \le b_i$. That projection's grid north differs from true north by the meridian convergence
# $\gamma$ (about $0.01$-$0.15^\circ$ in NYC): the OCP flies a *grid* heading in the wind turned into grid
# axes, and every heading that leaves the OCP (the CSV, CZML and KML files) is converted back to true
# north. The verification below re-simulates the solved controls twice: on the planar equations (its
# distance from the solution is the *integration drift*) and on the paper's own latitude/longitude
# equations with the ellipsoid's radii of curvature, true wind and true heading (its distance from the
# planar re-simulation is the *frame error*).
#
# **Constraints.** Hover in the wind during the vertical phases ($V_l = |W|$, $\phi = 0$, heading into
# the wind, $T\sin\theta = D\cos\gamma$); level flight in cruise ($V_v = 0$, $T\cos\phi\cos\theta = mg$);
# the bounds of Eq. 9 and Table II; continuity of the states across phase changes, and of the thrust
# and the pitch too; $h(0) = h_0$, $h(t_F) = h_F$, $V_v(0) = V_v(t_F) = 0$. The objective is $t_F$.
#
# **Why the thrust is continuous at the phase links.** The paper asks continuity of the states only, so
# an OCP may let the thrust jump where one phase hands over to the next. A rotor's thrust cannot jump,
# and a jump makes the model and the lower bound below disagree: a climb that ends braking (thrust
# $m(g - a_{max})$) holds its position in the wind with a pitch of $	an	heta = kW^2/(m(g - a_{max}))$,
# about 3.4 times the hover pitch $	heta_w$, and hands that pitch to the cruise, which then accelerates
# earlier than the bound allows. In a 20 m/s head wind over 3 km such a flight beat its own bound by
# 0.05 s. With the thrust continuous the climb ends hovering ($\dot V_v = 0$), so the cruise starts at
# $	heta_w$, as the bound assumes; `tests/test_bounds.py` flies that counterexample and a search over head,
# tail and cross winds up to 90 % of $V_{l,max}$, and no verified flight is below its bound.
#
# **GCS-OCP.** The cruise is split into segments, one per region of the candidate, in order (Eq. 28). Every
# point of a segment lies in its region, and the point where two segments meet lies in *both* regions.
# Between the points the Hermite-Simpson position is a cubic; its two inner Bernstein control points,
# $x_k + h v_k/3$ and $x_{k+1} - h v_{k+1}/3$, are kept in the region too, so the whole continuous curve
# (inside the convex hull of its control points) stays in the region, 2 m inside its edges
# (`OcpOptions.obstacle_margin_m`).
#
# **Algorithm 1, bound-driven** (`uamlit.trajectory.algorithm1`). The paper solves the OCP for every candidate and
# every $N_{cr}$ and keeps the fastest. uamlit ranks the candidates by a bound on what each can give (its
# exact convex-restriction time from chapter 3, stretched by the speed envelope below, plus the vertical
# phases' bounds), solves the best first from $N_{cr} = 40$ up to its first solve that passes
# verification, and stops as soon as the fastest verified flight is within 1 % of the lower bound
# (*certified*) or no remaining candidate's bound can beat it by more than 1 %. The paper's exhaustive
# loop stays available (`--exhaustive`) and is compared below.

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
departure = "2026-01-01T12:00:00.000000Z"  # ISO 8601: epoch of the plan's times
workdir = "../_out/book"
results_dir = None  # the result tables; None: the committed data/results (uamlit results)

# %% tags=[]
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from myst_nb import glue

from uamlit import book, maps, plots
from uamlit.params import G_MS2, Params
from uamlit.pipeline import PlanConfig, decompose_regions, plan_candidates, scenario_bound, trajectory_stage
from uamlit.report.exports import parse_departure
from uamlit.report.outputs import write_plan
from uamlit.studies import results

out = Path(workdir)
prepared = book.flight(origin_lat, origin_lon, origin_elev_m, dest_lat, dest_lon, dest_elev_m,
                       altitude_m, half_width_m, buildings)                # chapter 1
p, obstacles = prepared.params, prepared.obstacles
dec = decompose_regions(prepared)                                          # chapter 2
cands = plan_candidates(prepared, dec, PlanConfig())                       # chapter 3

# %% tags=["remove-cell"]
from uamlit.trajectory import dynamics

k_m = dynamics.drag_constant(p.vehicle) / p.vehicle.mass_kg   # level flight: dV/dt = g tan(theta) - k V^2 / m
a_pitch = G_MS2 * np.tan(np.radians(p.limits.max_pitch_deg))
glue("acc_hover", f"{a_pitch - k_m * p.wind.speed_ms ** 2:.2f}", display=False)
glue("acc_vmax", f"{a_pitch - k_m * p.limits.max_horizontal_speed_ms ** 2:.2f}", display=False)
glue("acc_limit", f"{p.limits.max_accel_ms2:.2f}", display=False)

# %% [markdown] tags=[]
# ## Algorithm 1 on the book's flight

# %% tags=[]
result = trajectory_stage(prepared, dec, cands)
traj = result.trajectory
print(f"status {result.status}: flight time {result.flight_time_s:.1f} s, "
      f"energy {traj.energy_MJ[-1]:.1f} MJ "
      f"({100 * traj.energy_MJ[-1] / Params().vehicle.max_energy_mj:.1f} % "
      "of the usable battery)")
print(f"lower bound {result.lower_bound_s:.1f} s: "
      f"gap {result.summary()['gap_pct']:.2f} %; {len(result.ocp.records)} solve(s), "
      f"stopped: {result.stop_reason}")

# %% tags=[]
records = pd.DataFrame([r.__dict__ for r in result.ocp.records])
records[["label", "n_cruise", "status", "iterations", "n_variables", "n_constraints",
         "flight_time_s", "accepted"]].round(2)

# %% tags=["nbval-ignore-output"]
records[["label", "ipopt_time_s", "build_time_s"]].round(3)

# %% tags=["remove-cell"]
first = records.iloc[0]
repairs = records.iloc[1:][records["label"].iloc[1:].str.startswith(first["label"] + "/")]
if bool(first["accepted"]):
    guard_note = "Here the first solve, without the guard, passes verification and is kept."
else:
    said = [f"`{r['label']}` ({int(r['iterations'])} iterations, {int(r['n_constraints'] - first['n_constraints'])} "
            f"rows more) {'passes' if bool(r['accepted']) else 'fails'} it" for _, r in repairs.iterrows()]
    guard_note = ("Here the first solve, without the guard, fails verification"
                  + ("." if not said else "; then " + ", and ".join(said) + "."))
glue("guard_note", guard_note, display=False)

# %% [markdown] tags=[]
# **The heading guard on demand.** Hermite-Simpson integrates the heading with Simpson's rule on each
# interval, which errs where a roll reversal and a change of airspeed share one long interval, and a
# heading error persists along the rest of the route. A mesh-accuracy row (the *heading guard*,
# `GuardOptions.heading_error_tol_rad`) keeps Simpson's increment within $10^{-5}$ rad of Boole's five-point
# rule on every interior interval. But that row is a fourth difference of the turn rate, whose gradient
# vanishes on a straight, steady cruise: where it binds there, IPOPT's multipliers grow and its Hessian
# needs a regularisation of up to $10^{18}$, and a solve can take a hundred times its usual time (the
# measurements are in `uamlit.trajectory.algorithm1.solve_guarded_on_demand`). So Algorithm 1 solves each
# candidate without it first and keeps a flight that passes verification (the test the guard served); a
# flight that fails it is solved again with the heading guard and a bound on the Hermite midpoint's error,
# started from the first solution (label `.../guarded`). {glue:text}`guard_note`

# %% [markdown] tags=[]
# ### Bound-driven against exhaustive
#
# The paper's loop on the same candidates, every candidate at every $N_{cr}$, takes minutes; it runs
# once in `uamlit results` (`uamlit.studies.ablations.search_table`, on the book's default flight,
# origin 5 at 136 m) and this chapter reads its table, as it reads the other experiments below.

# %% tags=[]
search = results.read("search", results_dir)
search[["search", "flight_time_s", "solves", "best solve", "stopped", "gap_pct"]].round(3)

# %% tags=[]
search[["search", "ocp_s"]].round(1)

# %% tags=["remove-cell"]
bd, ex = (search.set_index("search").loc[k] for k in ("bound-driven", "exhaustive"))
glue("bd_diff", f"{100 * (bd['flight_time_s'] / ex['flight_time_s'] - 1):.3f}", display=False)
glue("bd_n", int(bd["solves"]), display=False)
glue("ex_n", int(ex["solves"]), display=False)

# %% [markdown] tags=[]
# *Table 4.1: Algorithm 1 on the book's default flight, bound-driven and exhaustive.* The bound-driven
# answer is {glue:text}`bd_diff` % from the exhaustive one with {glue:text}`bd_n` solve(s) instead of
# {glue:text}`ex_n` (chapter 6 shows it on every row of Table III).
#
# ## The certificate: a lower bound on the flight time
#
# `uamlit.trajectory.bounds` bounds the flight time of *every* trajectory that satisfies the model, so the gap
# between a solved flight and the bound certifies how far from optimal it can be. The three phases follow
# each other, $t_F \ge t_{up} + t_h + t_{down}$, and each term is bounded on its own:
#
# 1. **Vertical phases.** $|V_v| \le 1.5$ m/s and $|\dot V_v| \le a_{max}$, at rest at both ends: the
#    rest-to-rest time $d / V_{v,max} + V_{v,max} / a_{max}$ over the height difference $d$ bounds each.
# 2. **A speed envelope for the cruise.** In level flight $\dot V_l = g\tan\theta - k V_l^2/m$ with
#    $k = \tfrac12\rho S C_D$, $|\theta| \le 10^\circ$ and $|\dot\theta| \le 5^\circ$/s. The cruise starts
#    and ends hovering in the wind ($V_l = |W|$, with the pitch of the hover balance), so
#    $\theta(t) \le \min(\theta_{max}, \theta_0 + r t)$; by ODE comparison $V_l(t) \le v_{acc}(t)$, the solution
#    of $\dot v = g\tan(\min(\theta_{max}, \theta_0 + rt)) - k v^2/m$ from $|W|$, and, backwards from the end,
#    $V_l(T - s) \le v_{dec}(s)$ with the drag helping ($+k v^2/m$). So
#    $V_l(t) \le e_T(t) = \min(V_{l,max}, v_{acc}(t), v_{dec}(T - t))$: at most {glue:text}`acc_hover` m/s² of
#    speed-up at hover and {glue:text}`acc_vmax` m/s² at $V_{l,max}$, far below the acceleration limit
#    $a_{max}$ = {glue:text}`acc_limit` m/s² that a point mass could use.
# 3. **The displacement in the wind.** The air velocity $u$ ($|u| = V_l$) integrates to
#    $\Delta - W T$ whatever the path, so $|\Delta - WT| \le \int_0^T e_T\,dt$; the least such $T$ bounds the
#    cruise. Refined by the turn out of the hover: $u \cdot e$ starts and ends at $-W\cdot e$ and changes at
#    most at the rate allowed by the rate-limited pitch and roll.
# 4. **The obstacles.** The least time at $V_{l,max}$ in the wind among the corridor's buffered
#    footprints (a visibility graph weighted by travel time, with buffers inscribed in the exact ones) is
#    $\tau_W$; a ground velocity $u + W$ with $|u| = s$ covers that metric at most at the rate
#    $(s + |W|)/(V_{l,max} + |W|)$, so $\int_0^T (e_T + |W|)\,dt \ge \tau_W (V_{l,max} + |W|)$.
#
# The cruise term is the larger of 3 and 4. Everything left out (power, the heading dynamics, the turn
# radii) can only make the true optimum slower. The module docstring of `uamlit.trajectory.bounds` gives each
# step in full; `tests/test_bounds.py` checks the bound below every solved flight over random routes,
# altitudes and winds.

# %% tags=[]
terms = scenario_bound(prepared)
cruise = result.flight_time_s - terms.ascent_s - terms.descent_s
pd.DataFrame([{"term": "ascent", "bound_s": terms.ascent_s},
              {"term": "cruise: displacement in the wind", "bound_s": terms.cruise_wind_s},
              {"term": "cruise: least-time path among the obstacles", "bound_s": terms.cruise_path_s},
              {"term": "descent", "bound_s": terms.descent_s},
              {"term": "total", "bound_s": terms.total_s},
              {"term": "solved flight", "bound_s": result.flight_time_s},
              {"term": "solved cruise", "bound_s": cruise}]).round(2)

# %% [markdown] tags=[]
# *Table 4.2: the bound's terms on the book's flight, against the solved flight.*
#
# **Where the bound is loose.** With a tail wind the vehicle hovers facing backwards and must turn its
# air velocity through the route's direction; the bound lets pitch and roll act together in any
# direction, which a heading that turns at a finite rate cannot. On short straight routes:

# %% tags=[]
short = results.read("short_routes", results_dir)   # uamlit.studies.ablations.short_routes_table
short.round(2)

# %% tags=["remove-cell"]
cw, tw = short[short["wind"] == "cross wind"], short[short["wind"] == "tail wind"]
glue("cw_gap", f"{cw['gap_pct'].max():.2f}", display=False)
glue("tw_lo", f"{tw['gap_pct'].min():.1f}", display=False)
glue("tw_hi", f"{tw['gap_pct'].max():.1f}", display=False)

# %% [markdown] tags=[]
# *Table 4.3: the gap on short straight routes, 150 m cruise, 5.15 m/s of wind.* With a cross wind the
# gap is at most {glue:text}`cw_gap` %; with a tail wind it is {glue:text}`tw_lo`-{glue:text}`tw_hi` %,
# above the 1 % goal: the bound, not the flight, is loose there (a finer $N_{cr}$ does not shorten these
# flights), and a bound that follows the heading through the turn is left for later.
#
# ### Among the towers: which side is loose
#
# Table III's origins lie in open neighbourhoods. From tower-side origins (free points within 60 m of a
# buffered footprint in Lower Manhattan, Midtown and Downtown Brooklyn, `uamlit.studies.dense`) to JFK at
# 136 m, the gaps grow. Each gap is split at the chosen candidate's own bound (the least time through its
# regions at $V_{l,max}$ in the wind, stretched by the speed envelope): between the global bound and the
# candidate bound lies what the candidate's regions give up against the visibility path in the exact free
# space, between the candidate bound and the flight what that bound leaves out, above all the turns (the
# bank and roll limits give a turn radius of about 1.4 km at $V_{l,max}$, and every corner among the towers
# costs speed). And each flight is re-solved on its candidate at twice its $N_{cr}$ and from a slower
# initial guess (70 % instead of 90 % of $V_{l,max}$): if either beat it by more than the tolerance, the
# flight would be the loose side.

# %% tags=[]
dense = results.read("dense", results_dir)   # uamlit.studies.dense.dense_table
flown = dense[dense["status"] == "ok"]
flown[["route", "n_obstacles", "flight_time_s", "lower_bound_s", "gap_pct", "candidate_bound_s",
       "bound_side_pct", "flight_side_pct", "finer_s", "other_guess_s", "flight_slack_pct"]].round(2)

# %% tags=["remove-cell"]
loose = flown[flown["gap_pct"] > 1.0]
for key, value in {"tw_routes": len(flown), "tw_loose": len(loose),
                   "tw_slack": f"{flown['flight_slack_pct'].max():.2f}",
                   "tw_turn_lo": f"{loose['flight_side_pct'].min():.1f}",
                   "tw_turn_hi": f"{loose['flight_side_pct'].max():.1f}",
                   "tw_reg_lo": f"{loose['bound_side_pct'].min():.1f}",
                   "tw_reg_hi": f"{loose['bound_side_pct'].max():.1f}",
                   "tw_solves": f"{flown['n_solves'].median():.0f}"}.items():
    glue(key, value, display=False)
slack = flown[flown["flight_slack_pct"] > 1.0]
if slack.empty:
    slack_note = f"The flights are tight, and the gaps (up to {flown['gap_pct'].max():.1f} %) are the bounds'."
else:
    worst = slack.loc[slack["flight_slack_pct"].idxmax()]
    slack_note = (f"On {', '.join(slack['route'])} the flight is the loose side: its verified solve "
                  f"{worst['best_solve']} is {worst['flight_slack_pct']:.2f} % slower than its re-solve, so its gap "
                  f"({worst['gap_pct']:.1f} %) is partly the flight's; on the others the gaps (up to "
                  f"{flown.drop(slack.index)['gap_pct'].max():.1f} %) are the bounds'.")
glue("tw_slack_note", slack_note, display=False)

# %% [markdown] tags=[]
# *Table 4.4: GCS-OCP among the towers (136 m, to JFK); the gap split at the chosen candidate's bound, in %
# of the global bound, and the flight re-solved (s; `flight_slack_pct`: how much the faster verified
# re-solve beats it, %).* On {glue:text}`tw_routes` flown routes the re-solves beat no flight by more than
# {glue:text}`tw_slack` %. {glue:text}`tw_slack_note` On the {glue:text}`tw_loose` routes above 1 %,
# {glue:text}`tw_turn_lo`-{glue:text}`tw_turn_hi` %
# lie between the candidate's bound and its flight, which is the turns: the candidate bound lets the
# vehicle turn at once at every corner of the path. A further {glue:text}`tw_reg_lo`-{glue:text}`tw_reg_hi` %
# lie between the global bound and the candidate's: either a route outside the candidate's regions is
# faster (the flight's side), or the visibility path there, which hugs the corners no vehicle can turn at
# speed, is (the bound's); the two are told apart only by a bound that charges the turns. Such a bound (a
# curvature- or corner-speed-aware path bound, proven step by step like the one above) is not built yet.
# Until it is, these flights cannot be certified, and Algorithm 1 keeps the first verified candidate that is
# within 5 % of its own bound (stop reason `calibrated`, `uamlit.trajectory.algorithm1`): where every
# candidate was solved, the flights exceeded their own bounds by the same ratio within 0.05 %, so no other
# candidate could beat the incumbent by the 1 % tolerance. The search took a median of
# {glue:text}`tw_solves` solve(s) per flown route, and the gap is reported as it is.
#
# ## The example flight (the paper's Fig. 3)

# %% tags=[]
plots.trajectory_profiles(traj)
plt.show()

# %% [markdown] tags=[]
# *Figure 4.1: (a) altitude, latitude and longitude, (c) airspeeds and ground speed, (d) heading, pitch and
# roll, (e) energy, thrust and power against time; dotted lines mark the phase changes.*

# %% tags=[]
best = result.chosen_candidate or cands.best
plots.cruise_along_track(traj, dec.regions, obstacles, highlight=best.region_ids)
plt.show()

# %% [markdown] tags=[]
# *Figure 4.2: the cruise (orange) through the regions of the chosen candidate (blue), the other
# regions (green) and the buffered obstacles (red). Top: along the route, distance along the straight
# origin-destination line against the offset across it; the cross axis is exaggerated (by the factor
# on its label), so round obstacles appear as tall ellipses. Below, to scale: the numbered places (if any) where
# the cruise passes within 100 m of an obstacle's 25 m buffer, closest first (the map of Figure 4.3
# shows the same flight from above).*

# %% tags=["nbval-ignore-output"]
maps.trajectory_map(traj, dec.regions, obstacles, highlight=best.region_ids)

# %% [markdown] tags=[]
# *Figure 4.3: the flight on the map; the time slider plays it (10 s per step).*

# %% [markdown] tags=[]
# ## Verification
#
# Every trajectory uamlit reports is checked as it would be flown. (a) The continuous planned curve (the
# Hermite cubics, sampled to within 1 cm), (b) the re-simulated flight and (c) the re-simulated
# latitude/longitude flight (the one the exported files describe) all stay outside the *exact* 25 m buffer
# of every building within reach (distance to the raw footprint minus 25 m, not the polygonal buffer the
# planner uses). (d) Every bound and path constraint of the model (speeds, angles, rates, accelerations,
# thrust, power, energy and the force balances) holds at the points and between them (`*_between_points`:
# on the re-simulated flight and the controls it flies, the cruise's thrust the level thrust of its pitch
# and roll, nine instants per interval, with the
# same tolerances), each reported as a fraction of its own tolerance. (e) At the phase changes the
# re-simulated climb reaches the cruise with no vertical speed, and the re-simulated cruise ends with the
# descent's hover air velocity, airspeed and heading as one vector (`*_at_phase_change`). (f) The planar re-simulation ends within 5 m
# of the solution (integration drift) and the latitude/longitude re-simulation within 1 m of the planar
# one (frame error). (g) The energy of the flight as flown (the power of the re-simulation, integrated
# over every interval) exceeds the trajectory's by at most 0.5 % (`energy_as_flown`; this minimum-time
# flight, whose energy is only a tie-break of the objective, under-counts it by 0.13 %, in one long
# interval where the pitch goes below 0 and the climb power's $\max(\cdot, 0)$ has its kink; the flights
# that weigh energy, chapter 7, are exact to 0.01 %). No tolerance is a percentage of the route. Between the checked instants the flight
# is smooth (cubic states, quadratic controls), but a limit could still be exceeded there by the
# interpolation error of nine samples: that is what "every instant" means here.

# %% tags=[]
v = result.verification
print(f"passed: {v.passed}; "
      f"clearance of the planned curve {v.planned_clearance_m:.1f} m, "
      f"of the flown flight {v.flown_clearance_m:.1f} m (lat/lon {v.latlon_clearance_m:.1f} m); "
      f"integration drift {v.integration_drift_m:.2f} m, "
      f"frame error {v.frame_error_m:.2f} m, "
      f"altitude drift {v.max_alt_drift_m:.3f} m")
pd.DataFrame([{"bound": b.name, "tolerance": b.tolerance, "unit": b.unit,
               "largest violation, % of tolerance": round(100 * b.ratio), "ok": b.ok}
              for b in v.bounds])

# %% [markdown] tags=[]
# *Table 4.4: the verification of the book's flight, bound by bound.*
#
# ### Bounds between the points
#
# A collocation transcription imposes the bounds at its points only. Between them the Hermite-Simpson
# states are cubics and the controls quadratics, and an optimiser that wants time will use the room: with
# the bounds at the points only, the re-simulated flight climbs at {glue:text}`bb_climb` m/s where 1.5 m/s is
# the limit and cruises {glue:text}`bb_vl` m/s above $V_{l,max}$ between points, while every point is
# within bounds. uamlit's default (`TranscriptionOptions.continuous_bounds`) also bounds the cubics (by their
# Bernstein coefficients) and the quadratics; it imposes the thrust, acceleration and power limits at the
# controls' hull point of every interval (the thrust has no rate limit, so the climb's and the flare's
# ramps are bang-bang, and a quadratic through three points on a limit bulges past it between them: by
# 27 kW of power in the landing flare before). The midpoints carry no acceleration or power row of their
# own: where the thrust sits on a limit over an interval, that row and the hull point's are one row twice,
# and the degenerate pair stalled IPOPT (the book's flight took 114 s instead of 6 s). Between its points
# the cruise flies the thrust that keeps it level at its pitch and roll, $T = m g / (\cos\theta \cos\phi)$,
# as an altitude hold does; the NLP's thrust equals it at every point. (A quadratic thrust of its own was
# off the level balance by 109 N inside a roll reversal, and a band on the balance at the quarter points,
# degenerate with the rate and hull rows there, made IPOPT's iterations up to 20 times dearer.)
# Verification then checks
# every path constraint of the model on the re-simulated flight, nine instants per interval, with the
# same tolerances as at the points (`*_between_points`). It costs {glue:text}`bb_cost` % of the flight
# time here.

# %% tags=[]
between = results.read("bounds_between", results_dir)   # uamlit.studies.ablations.bounds_between_table
between.round(3)

# %% tags=["remove-cell"]
pts, cont = (between.set_index("transcription").loc[k] for k in ("bounds at the points only", "uamlit default"))
glue("bb_climb", f"{p.limits.max_vertical_speed_ms + pts['vertical_speed']:.1f}", display=False)
glue("bb_vl", f"{pts['horizontal_airspeed']:.1f}", display=False)
glue("bb_cost", f"{100 * (cont['flight_time_s'] / pts['flight_time_s'] - 1):.2f}", display=False)

# %% [markdown] tags=[]
# *Table 4.5: the chosen candidate of the book's default flight at $N_{cr} = 40$ with the bounds at the points
# only and at every instant: the largest violations between the points (m/s, degrees, degrees/s, m/s²,
# kW, N).*

# %% [markdown] tags=[]
# ## Transcription: Forward Euler against Hermite-Simpson
#
# The paper transcribes the dynamics with Forward Euler. The same problem with the trapezoidal rule and
# with Hermite-Simpson collocation, on the chosen candidate of the book's default flight at $N_{cr} = 40$:
# the re-simulation drift is the honest measure of accuracy.

# %% tags=[]
schemes = results.read("schemes", results_dir)   # uamlit.studies.ablations.schemes_table
schemes.drop(columns="ipopt_s").round(2)

# %% tags=[]
schemes[["scheme", "ipopt_s"]].round(3)

# %% [markdown] tags=[]
# ## Node allocation: the paper's equal split against free segment durations
#
# The paper divides the cruise nodes equally among the regions with one common time step. uamlit's default
# gives each segment its own duration (equal steps inside a segment) and splits the nodes in proportion to
# the time the initial guess spends in each segment.

# %% tags=[]
results.read("allocation", results_dir).round(2)   # uamlit.studies.ablations.allocation_table

# %% [markdown] tags=[]
# ## Turns out of hover and the ends of the vertical phases
#
# The cruise starts hovering into the wind at $V_l = |W| \approx 5$ m/s and turns towards the route while
# it accelerates; the turn rate $T\sin\phi/(m V_l)$ varies like $1/V_l$ there, and a heading error of
# 0.1 degrees made in that turn is 35 m at the end of a 20 km route. uamlit opens and closes the cruise
# with *end blocks* of short intervals (`TranscriptionOptions.end_refinement` intervals of at most
# `end_step_max_s`, on top of $N_{cr}$). The vertical phases get two short intervals at each end
# (`vertical_end_refinement`): the ramps from rest to 1.5 m/s take a fraction of a second, and ten
# equal steps of {glue:text}`vstep_lo`-{glue:text}`vstep_hi` s spread each ramp over a whole step. The table compares the settings on the
# chosen candidate at the $N_{cr}$ of the chosen solve; the time bounds are the rest-to-rest bounds of
# chapter 4's certificate. (At a coarse $N_{cr}$ the mid-route turns between regions can drift by tens of metres
# whatever the end blocks; verification rejects those solves, as the `accepted` column above shows.)

# %% tags=[]
ends = results.read("end_blocks", results_dir)   # uamlit.studies.ablations.end_blocks_table
ends.round(3)

# %% tags=["remove-cell"]
glue("vstep_lo", f"{min(ends.loc[0, 'ascent_s'], ends.loc[0, 'descent_s']) / 10:.0f}", display=False)
glue("vstep_hi", f"{max(ends.loc[0, 'ascent_s'], ends.loc[0, 'descent_s']) / 10:.0f}", display=False)

# %% [markdown] tags=[]
# *Table 4.6: end blocks and vertical steps on the chosen candidate and $N_{cr}$. The integration
# drift is the distance between the planar re-simulation of the solved controls (adaptive DOP853) and
# the solved points; the verification accepts at most 5 m.*

# %% tags=[]
_ = write_plan(result, out / "gcs-ocp", departure=parse_departure(departure))
