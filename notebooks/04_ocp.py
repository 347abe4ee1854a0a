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
# the bounds of Eq. 9 and Table II; continuity of the states across phase changes;
# $h(0) = h_0$, $h(t_F) = h_F$, $V_v(0) = V_v(t_F) = 0$. The objective is $t_F$.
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

# %% tags=[]
from dataclasses import replace
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from myst_nb import glue

from uamlit import gcs, iris, maps, ocp, plots
from uamlit.book import load_stages
from uamlit.data.buildings import load_buildings
from uamlit.data.scenarios import Scenario
from uamlit.params import CorridorOptions, Params
from uamlit.pipeline import PlanConfig, ocp_problem, prepare, trajectory_stage
from uamlit.report.exports import parse_departure
from uamlit.report.outputs import write_plan
from uamlit.trajectory.verify import verify

out = Path(workdir)
scenario = Scenario(origin_lat, origin_lon, altitude_m, origin_elev_m,
                    dest_lat, dest_lon, dest_elev_m)
p = replace(Params(), corridor=replace(CorridorOptions(), half_width_m=half_width_m))
# chapter 1's stage, validated
prepared = prepare(scenario, load_buildings(buildings).buildings, p)
obstacles = prepared.obstacles
stages = load_stages(workdir)
dec, cands = stages.decomposition, stages.candidates    # chapters 2 and 3


def check(trajectory):
    """Verification of a flight as it would be flown (true wind, exact footprints)."""
    return verify(trajectory, prepared.footprints, p.vehicle, p.limits, p.wind)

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

# %% [markdown] tags=[]
# ### Bound-driven against exhaustive
#
# The paper's loop on the same candidates: every candidate at every $N_{cr}$.

# %% tags=[]
full = trajectory_stage(prepared, dec, cands, PlanConfig(search="exhaustive"))
compare = pd.DataFrame([
    {"search": name, "flight_time_s": r.flight_time_s, "solves": len(r.ocp.records),
     "best solve": r.ocp.best_label, "stopped": r.stop_reason,
     "gap_pct": r.summary()["gap_pct"]}
    for name, r in (("bound-driven", result), ("exhaustive", full))])
compare.round(3)

# %% tags=["nbval-ignore-output"]
pd.DataFrame({"search": ["bound-driven", "exhaustive"],
              "runtime_s": [result.stage_times_s["ocp"], full.stage_times_s["ocp"]]}).round(1)

# %% tags=["remove-cell"]
glue("bd_diff", f"{100 * (result.flight_time_s / full.flight_time_s - 1):.3f}", display=False)
glue("bd_n", len(result.ocp.records), display=False)
glue("ex_n", len(full.ocp.records), display=False)

# %% [markdown] tags=[]
# *Table 4.1: Algorithm 1 on the book's flight, bound-driven and exhaustive.* The bound-driven answer is
# {glue:text}`bd_diff` % from the exhaustive one with {glue:text}`bd_n` solve(s) instead of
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
#    $V_l(t) \le e_T(t) = \min(V_{l,max}, v_{acc}(t), v_{dec}(T - t))$: about 1.73 m/s² of speed-up at hover,
#    1.09 m/s² at 50.4 m/s, not the 2.94 m/s² of a point mass.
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
from uamlit.pipeline import scenario_bound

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
import math

from uamlit.trajectory.bounds import lower_bound as problem_bound
from uamlit.params import Wind
from uamlit.decomposition.regions import Region

rows = []
for d in (600.0, 1500.0, 5000.0):
    for wind_name, w in (("cross wind", Wind(0.0, 5.15)), ("tail wind", Wind(5.15, 0.0))):
        pr = ocp.OcpProblem((0.0, 0.0), (d, 0.0), 10.0, 5.0, 150.0, wind=w)
        box = Region.box(0, -300.0, d + 300.0, -300.0, 300.0)
        r = ocp.solve_gcs_ocp(pr, [box], np.array([(0.0, 0.0), (d, 0.0)]), 20)
        lbt = problem_bound(pr, d).total_s
        rows.append({"distance_m": d, "wind": wind_name, "flight_time_s": r.flight_time_s,
                     "bound_s": lbt, "gap_pct": 100 * (r.flight_time_s / lbt - 1)})
short = pd.DataFrame(rows)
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
# Hermite cubics, sampled to within 1 cm) and (b) the re-simulated flight both stay outside the *exact*
# 25 m buffer of every building within reach (distance to the raw footprint minus 25 m, not the polygonal
# buffer the planner uses). (c) Every bound of Table II holds at the points and between them
# (`*_between_points`: on the re-simulated flight and the control interpolant it flies), each reported
# as a fraction of its own tolerance. (d) The planar re-simulation ends within 5 m of the solution
# (integration drift) and the latitude/longitude re-simulation within 1 m of the planar one (frame
# error). No tolerance is a percentage of the route.

# %% tags=[]
v = result.verification
print(f"passed: {v.passed}; "
      f"clearance of the planned curve {v.planned_clearance_m:.1f} m, "
      f"of the flown flight {v.flown_clearance_m:.1f} m; "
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
# the bounds at the points only, the re-simulated flight climbs at 2.1 m/s where 1.5 m/s is the limit and
# cruises above $V_{l,max}$ between points, while every point is within bounds. uamlit's default
# (`OcpOptions.continuous_bounds`) also bounds the cubics (by their Bernstein coefficients) and the
# quadratics, so the limits hold at every instant; it costs about 1 % of flight time.

# %% tags=[]
problem = ocp_problem(prepared)
regs = {r.id: r for r in dec.regions}
seq = [regs[i] for i in best.region_ids]
rows = []
variants = {"bounds at the points only":
            replace(ocp.OcpOptions(), continuous_bounds=False),
            "uamlit default": ocp.OcpOptions()}
for name, o in variants.items():
    r = ocp.solve_gcs_ocp(problem, seq, best.path, 40, o)
    vr = check(r.trajectory)
    between = {b.name.removesuffix("_between_points"): b.max_violation
               for b in vr.bounds if "between" in b.name}
    rows.append({"transcription": name, "flight_time_s": r.flight_time_s,
                 "verified": vr.passed, **between})
pd.DataFrame(rows).round(3)

# %% [markdown] tags=[]
# *Table 4.5: the same candidate at $N_{cr} = 40$ with the bounds at the points only and at every instant:
# the largest violations between the points (m/s, degrees, degrees/s).*

# %% [markdown] tags=[]
# ## Transcription: Forward Euler against Hermite-Simpson
#
# The paper transcribes the dynamics with Forward Euler. The same problem with the trapezoidal rule and
# with Hermite-Simpson collocation, on the best candidate at $N_{cr} = 40$: the re-simulation drift is the
# honest measure of accuracy.

# %% tags=[]
rows = []
for scheme in ("euler", "trapezoid", "hermite-simpson"):
    r = ocp.solve_gcs_ocp(problem, seq, best.path, 40,
                          replace(ocp.OcpOptions(), scheme=scheme))
    vv = check(r.trajectory) if r.trajectory is not None else None
    rec = r.records[-1]
    rows.append({"scheme": scheme, "status": r.status, "flight_time_s": r.flight_time_s,
                 "variables": rec.n_variables, "iterations": rec.iterations,
                 "integration_drift_m": vv.integration_drift_m if vv else None,
                 "frame_error_m": vv.frame_error_m if vv else None,
                 "alt_drift_m": vv.max_alt_drift_m if vv else None,
                 "ipopt_s": rec.ipopt_time_s})
schemes = pd.DataFrame(rows)
schemes.drop(columns="ipopt_s").round(2)

# %% tags=["nbval-ignore-output"]
schemes[["scheme", "ipopt_s"]].round(3)

# %% [markdown] tags=[]
# ## Node allocation: the paper's equal split against free segment durations
#
# The paper divides the cruise nodes equally among the regions with one common time step. uamlit's default
# gives each segment its own duration (equal steps inside a segment) and splits the nodes in proportion to
# the time the initial guess spends in each segment.

# %% tags=[]
rows = []
variants = {"paper: equal nodes, one step":
            replace(ocp.OcpOptions(), node_allocation="equal",
                    segment_durations="shared"),
            "uamlit default": ocp.OcpOptions()}
for name, o in variants.items():
    r = ocp.solve_gcs_ocp(problem, seq, best.path, 40, o)
    rows.append({"allocation": name, "status": r.status, "flight_time_s": r.flight_time_s,
                 "iterations": r.records[-1].iterations})
allocation = pd.DataFrame(rows)
allocation.drop(columns="iterations").round(2)

# %% tags=["nbval-ignore-output"]
# IPOPT's iteration count on the paper's allocation (a poor local optimum) varies by a few
# per cent with the floating-point order of the linear algebra
allocation[["allocation", "iterations"]]

# %% [markdown] tags=[]
# ## Turns out of hover and the ends of the vertical phases
#
# The cruise starts hovering into the wind at $V_l = |W| \approx 5$ m/s and turns towards the route while
# it accelerates; the turn rate $T\sin\phi/(m V_l)$ varies like $1/V_l$ there, and a heading error of
# 0.1 degrees made in that turn is 35 m at the end of a 20 km route. uamlit opens and closes the cruise
# with *end blocks* of short intervals (`OcpOptions.end_refinement` intervals of at most
# `end_step_max_s`, on top of $N_{cr}$). The vertical phases get two short intervals at each end
# (`vertical_end_refinement`): the ramps from rest to 1.5 m/s take a fraction of a second, and ten
# equal steps of about 9 s spread each ramp over a whole step. The table compares the settings on the
# chosen candidate at the $N_{cr}$ of the chosen solve; the time bounds are the rest-to-rest bounds of
# chapter 4's certificate. (At a coarse $N_{cr}$ the mid-route turns between regions can drift by tens of metres
# whatever the end blocks; verification rejects those solves, as the `accepted` column above shows.)

# %% tags=[]
from uamlit.trajectory.bounds import vertical_phase_bounds_s

b_as, b_de = vertical_phase_bounds_s(scenario.origin_elev_m, scenario.dest_elev_m,
                                     altitude_m, p.limits)
n_chosen = int(result.ocp.best_label.split("/N")[1])   # the chosen solve's N_cr
rows = []
variants = {"10 x 3 s end blocks, 10 equal vertical steps (before)":
            replace(ocp.OcpOptions(), end_refinement=10, end_step_max_s=3.0,
                    vertical_end_refinement=0),
            "20 x 1 s end blocks": replace(ocp.OcpOptions(), end_refinement=20),
            "uamlit default (30 x 1 s, 2 short vertical steps at each end)":
            ocp.OcpOptions()}
for name, o in variants.items():
    r = ocp.solve_gcs_ocp(problem, seq, best.path, n_chosen, o)
    tr = r.trajectory
    t_as = tr.t_s[tr.phase == "cruise"][0] - tr.t_s[0]
    t_de = tr.t_s[-1] - tr.t_s[tr.phase == "descent"][0]
    vr = check(tr)
    rows.append({"transcription": name, "flight_time_s": r.flight_time_s,
                 "ascent_s": t_as, "ascent / bound": t_as / b_as,
                 "descent_s": t_de, "descent / bound": t_de / b_de,
                 "integration_drift_m": vr.integration_drift_m, "verified": vr.passed})
pd.DataFrame(rows).round(3)

# %% [markdown] tags=[]
# *Table 4.6: end blocks and vertical steps on the chosen candidate and $N_{cr}$. The integration
# drift is the distance between the planar re-simulation of the solved controls (adaptive DOP853) and
# the solved points; the verification accepts at most 5 m.*

# %% tags=[]
_ = write_plan(result, out / "gcs-ocp", departure=parse_departure(departure))
