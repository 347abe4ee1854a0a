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
# # 6. Results: Table III, reproduced
#
# `uamlit results` (`make results`) runs BL1, D-OCP and GCS-OCP on every row of `data/scenarios.csv` as
# tasks on Dask and writes one tidy table (`data/results/table3.csv` and `.parquet`; `uamlit table3 --out
# DIR` writes it elsewhere), each task cached by a hash of every input;
# `uamlit results --protocols` also runs GCS-OCP under the paper's exhaustive Algorithm 1 and with the
# paper's transcription on every row (`data/results/protocols.csv`). This chapter reads both and puts
# them next to the paper's Table III (`data/paper_table3.csv`).
#
# Our origins are reconstructed (chapter 1), our building data are not the paper's (heights to the tip of
# spires and antennas, FAA obstacles as circles, 2014 polygons outside two OSM boxes), and our
# transcription and node allocation differ from the paper's where measurements favoured other choices
# (chapter 4). Nothing below was adjusted to match the paper.

# %% tags=["parameters"]
# the result tables; None: the committed data/results (Table III by `uamlit results`, GCS-OCP exhaustive
# and with the paper's transcription by `uamlit results --protocols`)
results_dir = None
workdir = "../_out/book"
# the book's flight (chapters 1-5); shown beside Table III when it is not one of its rows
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
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from myst_nb import glue

from uamlit.report import maps, tables
from uamlit.data.scenarios import load_paper_table3, table3_scenarios
from uamlit.studies.results import read

table3 = read("table3", results_dir)
results = pd.concat([table3, read("protocols", results_dir)], ignore_index=True)
paper = load_paper_table3()
side = tables.table3_side_by_side(results, paper)
counts = table3["status"].value_counts()
print(f"{len(table3)} results: " + ", ".join(f"{n} {s}" for s, n in counts.items()))

# %% [markdown] tags=[]
# ## Flight times, ours and the paper's

# %% tags=[]
cols = ["origin", "altitude_m", "obs", "paper obs", "BL1", "paper BL1", "D-OCP",
        "paper D-OCP", "GCS-OCP", "paper GCS-OCP", "GCS-OCP vs paper %"]


def num(x):
    """A flight time in whole seconds; a status as it is; "–" for nothing."""
    if isinstance(x, (int, float, np.floating)) and pd.notna(x):
        return f"{x:.0f}"
    if x is None or (isinstance(x, float) and np.isnan(x)):
        return "–"
    return str(x)


(side[cols].style.set_uuid("table3").format(num, subset=cols[2:])
 .format("{:g}", subset=["altitude_m"]).hide(axis="index"))

# %% [markdown] tags=[]
# *Table 6.1: total flight times (s). "dnc": no $N_{cr}$ gave a converged solve within the iteration limit of
# chapter 5 (a count, so the same on any machine); "timeout": the wall-time safety net stopped a solve;
# "failed_verification": converged, but no solve passed the verification of chapter 4.*

# %% [markdown] tags=[]
# ## Your flight
#
# `uamlit book --origin ... --dest ... --altitude ...` builds this book for another flight. When that
# flight is not a row of Table III, its three methods appear here in the columns of Table 6.1: GCS-OCP
# as chapter 4 planned it, BL1 and D-OCP as chapter 5 did (read from the summaries they saved).

# %% tags=[]
import json
from dataclasses import replace
from pathlib import Path

from IPython.display import Markdown, display

from uamlit.params import CorridorOptions, Params
from uamlit.data.scenarios import Scenario

flight = Scenario(origin_lat, origin_lon, altitude_m, origin_elev_m,
                  dest_lat, dest_lon, dest_elev_m)
fields = ("origin_lat", "origin_lon", "origin_elev_m", "dest_lat", "dest_lon",
          "dest_elev_m", "altitude_m")
ours = [getattr(flight, f) for f in fields]
row3 = next((s for s in table3_scenarios()
             if np.allclose([getattr(s, f) for f in fields], ours, rtol=0, atol=1e-7)),
            None)


def same_flight(summary: dict) -> bool:
    """Whether a saved summary.json is of this book's flight."""
    o, d = summary.get("origin", {}), summary.get("dest", {})
    saved = [o.get("lat"), o.get("lon"), o.get("elev_m"), d.get("lat"), d.get("lon"),
             d.get("elev_m"), summary.get("altitude_m"), summary.get("half_width_m")]
    return None not in saved and np.allclose(saved, [*ours, half_width_m],
                                             rtol=0, atol=1e-7)


def flight_summary(method: str) -> dict:
    """Chapter 4's or 5's saved summary of this flight; planned anew if missing."""
    f = Path(workdir) / method / "summary.json"
    saved = json.loads(f.read_text()) if f.exists() else None
    if saved is not None and same_flight(saved):
        return saved
    from uamlit.data.buildings import load_buildings
    from uamlit.pipeline import PlanConfig, plan

    p = replace(Params(), corridor=replace(CorridorOptions(), half_width_m=half_width_m))
    return plan(flight, load_buildings(buildings), method, PlanConfig(params=p)).summary()


if row3 is not None and half_width_m == CorridorOptions().half_width_m:
    display(Markdown(f"This book's flight is Table III's row origin {row3.origin_id} at "
                     f"{row3.altitude_m:g} m: its three methods are in Table 6.1."))
    mine = None
else:
    summaries = {m: flight_summary(m) for m in ("bl1", "d-ocp", "gcs-ocp")}
    mine = tables.flight_side_by_side(summaries)
    display(Markdown(f"*This book's flight ({flight.distance_m / 1000:.2f} km "
                     f"at {altitude_m:g} m, "
                     f"corridor half-width {half_width_m:g} m): total flight times (s), "
                     "in the columns of Table 6.1; the paper has no such row.*"))
    display(mine[cols].style.set_uuid("your_flight").format(num, subset=cols[2:])
            .format("{:g}", subset=["altitude_m"]).hide(axis="index"))

# %% [markdown] tags=[]
# ## The paper's four findings, on our numbers
#
# **(1) BL1 underestimates the flight time.**

# %% tags=[]
ok = side[side["BL1 vs GCS-OCP %"].notna()]
diff, paper_diff = ok["BL1 vs GCS-OCP %"], paper["diff_bl1_pct"]
print(f"BL1 is below GCS-OCP on {int((diff < 0).sum())} of {len(ok)} rows, by "
      f"{-diff.max():.1f} to {-diff.min():.1f} % "
      f"(the paper: {-paper_diff.max():.0f} to {-paper_diff.min():.0f} %)")
side[["origin", "altitude_m", "BL1 vs GCS-OCP %", "paper BL1 vs GCS-OCP %"]]

# %% [markdown] tags=[]
# **(2) GCS-OCP gives shorter flights than D-OCP**, and **(3) D-OCP fails or degrades with many
# obstacles while GCS-OCP does not.**

# %% tags=[]
both = side[side["D-OCP vs GCS-OCP %"].notna()]
longer = both["D-OCP vs GCS-OCP %"]
print(f"where both converged and verified ({len(both)} rows), "
      f"D-OCP is longer than GCS-OCP on {int((longer > 0).sum())}, "
      f"by up to {longer.max():.1f} %")
d = results[results["method"] == "d-ocp"]
g = results[results["method"] == "gcs-ocp"]
for name, r in (("D-OCP", d), ("GCS-OCP", g)):
    bad = r[r["status"] != "ok"]
    where = (f", with {bad['n_obstacles'].min()}-{bad['n_obstacles'].max()} obstacles"
             if len(bad) else "")
    print(f"{name}: {len(bad)} rows not ok{where}; "
          f"ok up to {r[r['status'] == 'ok']['n_obstacles'].max()} obstacles")
side[["origin", "altitude_m", "obs", "D-OCP", "GCS-OCP", "D-OCP vs GCS-OCP %",
      "paper D-OCP vs GCS-OCP %"]]

# %% tags=["remove-cell"]
d_bad = d[d["status"] != "ok"].sort_values(["origin", "altitude_m"])
glue("n_both", len(both), display=False)
glue("n_docp_longer", int((both["D-OCP vs GCS-OCP %"] > 0).sum()), display=False)
glue("docp_max_longer", f"{both['D-OCP vs GCS-OCP %'].max():.1f}", display=False)
not_ok = zip(d_bad["origin"], d_bad["altitude_m"], d_bad["n_obstacles"], d_bad["status_reason"])
glue("docp_not_ok", ", ".join(f"origin {o} at {a:g} m ({n} obstacles, {st})"
                              for o, a, n, st in not_ok) or "no row", display=False)
glue("gcs_ok", f"{int((g['status'] == 'ok').sum())} of {len(g)}", display=False)
glue("gcs_max_obs", int(g[g["status"] == "ok"]["n_obstacles"].max()), display=False)

# %% [markdown] tags=[]
# On our numbers: where both methods converge and verify ({glue:text}`n_both` rows), D-OCP is the longer
# on {glue:text}`n_docp_longer`, by at most {glue:text}`docp_max_longer` %. Both are run under the same
# protocol here, "first verified" (see *Like for like* below). D-OCP is not ok on:
# {glue:text}`docp_not_ok`. GCS-OCP is ok and verified on {glue:text}`gcs_ok` rows, up to
# {glue:text}`gcs_max_obs` obstacles.

# %% [markdown] tags=[]
# **(4) The flight time grows with the cruise altitude** (for the same origin).

# %% tags=[]
fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
for origin, r in g[g["status"] == "ok"].groupby("origin"):
    r = r.sort_values("altitude_m")
    ax.plot(r["altitude_m"], r["flight_time_s"], "o-", label=f"origin {origin} (ours)")
for origin, r in paper.groupby("origin"):
    ax.plot(r["altitude_m"], r["gcsocp_flight_s"], "x:", color="0.5")
ax.plot([], [], "x:", color="0.5", label="the paper")
ax.set_xlabel("cruise altitude, m AMSL")
ax.set_ylabel("GCS-OCP flight time, s")
ax.legend(fontsize=8)
plt.show()

# %% [markdown] tags=[]
# *Figure 6.1: GCS-OCP flight time against the cruise altitude for each origin; the paper's values in grey.*
#
# ### The findings, decided
#
# Each finding is a test on the results, decided per origin: **(1)** holds for an origin when BL1 is
# below GCS-OCP on all its rows; **(2)** when GCS-OCP is not longer than D-OCP (by more than 0.1 %) on
# every row where both are ok; **(3)** when GCS-OCP is ok on every row and D-OCP fails on at least one;
# **(4)** when the GCS-OCP flight time is non-decreasing in the cruise altitude.

# %% tags=[]
verdicts = tables.findings_table(results)
verdicts.style.set_uuid("findings").hide(axis="index")

# %% tags=["remove-cell"]
for k, col in enumerate(verdicts.columns[2:], 1):
    held = verdicts[verdicts[col] == True]["origin"].tolist()  # noqa: E712
    glue(f"finding{k}", f"{len(held)} of {len(verdicts)} origins"
         + (f" ({', '.join(held)})" if 0 < len(held) < len(verdicts) else ""), display=False)

# %% [markdown] tags=[]
# *Table 6.2: the paper's four findings, decided per origin on our results.*
#
# Finding 1 holds for {glue:text}`finding1`, finding 2 for {glue:text}`finding2`, finding 3 for
# {glue:text}`finding3` and finding 4 for {glue:text}`finding4`. Where finding 3 fails, D-OCP converged
# and verified on every row of the origin: our D-OCP shares the transcription, the refined ends and
# the exact smooth circle constraints of GCS-OCP, and its rows fail only where the circles are dense.
#
# ## Like for like
#
# The paper runs D-OCP over its $N_{cr}$ set "till convergence" and GCS-OCP over every candidate and
# every $N_{cr}$. Here both stop at their first verified solve: D-OCP from the smallest $N_{cr}$ up,
# GCS-OCP (bound-driven Algorithm 1, chapter 4) candidate by candidate in the order of their bounds, each
# from $N_{cr} = 40$ up, until its flight is certified within 1 % of the lower bound. GCS-OCP's exhaustive
# protocol (all 25 solves) is run once more for comparison; D-OCP's exhaustive protocol is not run (its
# dense rows cost minutes per solve).

# %% tags=[]
proto = tables.protocol_table(results)
cols = ["origin", "altitude_m", "obs", "GCS-OCP (bound-driven)", "solves",
        "GCS-OCP (exhaustive)", "exhaustive solves", "bound-driven vs exhaustive %",
        "D-OCP (first verified)", "D-OCP solves", "D-OCP vs GCS-OCP, first verified %",
        "D-OCP vs GCS-OCP exhaustive %"]
proto[cols].style.set_uuid("protocol").format(precision=2, na_rep="").hide(axis="index")

# %% tags=[]
proto[["origin", "altitude_m", "run s", "exhaustive run s"]].round(1)

# %% tags=["remove-cell"]
bd_ex = proto["bound-driven vs exhaustive %"].dropna()
glue("bd_max", f"{bd_ex.max():.3f}", display=False)
glue("bd_solves", int(proto["solves"].sum()), display=False)
glue("ex_solves", int(proto["exhaustive solves"].sum()), display=False)
fv = proto["D-OCP vs GCS-OCP, first verified %"].dropna()
glue("fv_n", len(fv), display=False)
glue("fv_lo", f"{fv.min():.1f}", display=False)
glue("fv_hi", f"{fv.max():.1f}", display=False)

# %% [markdown] tags=[]
# *Table 6.3: the two protocols. Flight times in s; the differences are of the first method against
# the second.*
#
# The bound-driven search is at most {glue:text}`bd_max` % slower than the exhaustive one on any row,
# with {glue:text}`bd_solves` solves against {glue:text}`ex_solves`. Under the same "first verified"
# protocol, D-OCP against GCS-OCP ranges from {glue:text}`fv_lo` to {glue:text}`fv_hi` % over the
# {glue:text}`fv_n` rows where both are ok.

# %% [markdown] tags=[]
# ## Where we differ from the paper, and why
#
# The findings agree; the numbers row by row do not, and nothing here was tuned to make them agree.
# Five causes, from the data to the solver:
#
# * **Data vintage** (chapter 1). The shared building file's heights run to the tips of spires and
#   antennas, FAA obstacles are 76 m circles, and Manhattan outside two OpenStreetMap boxes is the 2014
#   state; the paper used NYC Open Data roof heights of its own date. Our obstacle counts therefore differ
#   row by row (the `obs` columns above).
# * **Origins.** The paper does not publish its origins. Ours lie at the distance its BL1 column implies
#   and at its elevations, so BL1 agrees to 0.3 %, but on bearings of our choosing. The wind (4.9 m/s
#   north, 1.6 m/s east) is a head- or crosswind by an amount that depends on the bearing, so the same
#   distance can take a few per cent more or less time.
# * **Transcription** (chapter 4). The paper integrates with forward Euler over 20-100 cruise intervals
#   of 16-24 km; re-simulating such a solution with the same controls misses the destination by
#   kilometres, so the paper's flight times carry a discretisation error of either sign. Ours use
#   Hermite-Simpson, and every reported trajectory is re-simulated and verified. The ablation below runs
#   the paper's transcription on every row.
# * **Node allocation** (chapter 4). The paper splits $N_{cr}$ equally between the polygons of a candidate,
#   with one time step for the whole cruise; a shared step forces equal time in every region, which
#   costs time wherever the regions differ in length (chapter 4's node-allocation table).
# * **D-OCP.** Ours shares the transcription, the end refinement and the verification of GCS-OCP, and
#   keeps the whole continuous cruise curve (every interval's cubic, by its control points), not only
#   its nodes, outside every circle.
#
# The rows with at most one obstacle separate the solver from the obstacles: there D-OCP and GCS-OCP
# solve almost the same problem, in the paper as here.

# %% tags=[]
few = tables.few_obstacles_table(side, results, max_paper_obstacles=1)
few[["origin", "altitude_m", "obs", "paper obs", "GCS-OCP", "paper GCS-OCP",
     "paper D-OCP", "GCS-OCP vs paper %", "ours vs lower bound %"]]

# %% tags=["remove-cell"]
pf = paper[paper["n_obstacles"] <= 1]
pd_gcs = 100 * (pf["docp_flight_s"] - pf["gcsocp_flight_s"]).abs() / pf["gcsocp_flight_s"]
glue("paper_few_agree", f"{pd_gcs.max():.0f}", display=False)
glue("paper_docp_max", f"{paper['diff_docp_pct'].max():.0f}", display=False)
glue("few_lo", f"{-few['GCS-OCP vs paper %'].max():.0f}", display=False)
glue("few_hi", f"{-few['GCS-OCP vs paper %'].min():.0f}", display=False)
glue("few_gap_lo", f"{few['ours vs lower bound %'].min():.1f}", display=False)
glue("few_gap_hi", f"{few['ours vs lower bound %'].max():.1f}", display=False)

# %% [markdown] tags=[]
# *Table 6.4: the rows with at most one obstacle in the paper's data (flight times in s).*
#
# On these rows the paper's GCS-OCP and D-OCP agree with each other to within
# {glue:text}`paper_few_agree` %, yet lie
# {glue:text}`few_lo`-{glue:text}`few_hi` % above ours, while ours are within {glue:text}`few_gap_lo`-{glue:text}`few_gap_hi` % of the
# lower bound that no feasible trajectory can beat (last column). The difference therefore comes from the
# transcription and the solutions, not from obstacles or the planner. With obstacles, the paper's D-OCP is
# up to {glue:text}`paper_docp_max` % slower than its GCS-OCP; ours, where it converges, is within
# {glue:text}`docp_max_longer` %
# (finding 2). A D-OCP started on the straight line through the circles can end in a poorer local
# optimum, which our exact, smooth segment-circle constraint and the shared refinement seem to avoid on
# these corridors; D-OCP's weakness shows as DNC instead (finding 3).

# %% [markdown] tags=[]
# ### The paper's transcription, as an ablation
#
# `uamlit table3` also runs GCS-OCP with the paper's transcription (`--transcription paper`: forward
# Euler, one shared cruise step, the cruise nodes split equally among the regions, no refined ends) and
# the paper's selection (the fastest converged solve of every candidate and $N_{cr}$; verification only
# reports on it). The miss is the largest distance between the re-simulated flight and the solved one.

# %% tags=[]
abl = tables.ablation_table(results, paper)
cols = ["origin", "altitude_m", "ours", "paper's transcription", "the paper", "miss km",
        "paper's transcription vs ours %", "the paper vs ours %",
        "the paper vs paper's transcription %"]
abl[cols].style.set_uuid("ablation").format(precision=1, na_rep="").hide(axis="index")

# %% tags=[]
abl[["origin", "altitude_m", "paper's transcription IPOPT s", "ours IPOPT s"]].round(2)

# %% tags=["remove-cell"]
a_ok = abl.dropna(subset=["paper's transcription vs ours %"])
moved = a_ok["paper's transcription vs ours %"]
glue("abl_n", len(a_ok), display=False)
glue("abl_lo", f"{moved.min():.1f}", display=False)
glue("abl_hi", f"{moved.max():.1f}", display=False)
glue("abl_miss_lo", f"{a_ok['miss km'].min():.1f}", display=False)
glue("abl_miss_hi", f"{a_ok['miss km'].max():.1f}", display=False)
glue("paper_vs_ours_lo", f"{abl['the paper vs ours %'].min():.1f}", display=False)
glue("paper_vs_ours_hi", f"{abl['the paper vs ours %'].max():.1f}", display=False)
closer = a_ok["the paper vs ours %"].abs() < a_ok["the paper vs paper's transcription %"].abs()
glue("abl_closer", f"{int(closer.sum())} of {len(a_ok)}", display=False)

# %% [markdown] tags=[]
# *Table 6.5: GCS-OCP with the paper's transcription against ours and against the paper's Table III
# (flight times in s; the miss of the re-simulated flight in km).*
#
# With the paper's transcription the flight times move by {glue:text}`abl_lo` to {glue:text}`abl_hi` %
# from ours on the {glue:text}`abl_n` rows where it converged, and its re-simulated flights miss their
# own solutions by {glue:text}`abl_miss_lo` to {glue:text}`abl_miss_hi` km: those times describe no flight
# that the model can fly. The paper's numbers lie {glue:text}`paper_vs_ours_lo` to
# {glue:text}`paper_vs_ours_hi` % from ours and closer to ours than to this transcription on
# {glue:text}`abl_closer` rows. So the paper's Table III is not what this transcription gives either:
# forward Euler with one shared step and an equal node split, as we read Section IV-B, is slower than
# the paper reports and misses by kilometres, and what the paper's solver did beyond it (its initial
# guess, its stopping rule) is not in the paper. What the ablation does show is that a transcription
# whose re-simulation misses by kilometres can report flight times tens of per cent away from the
# model's, in either direction; every time in this book is therefore verified by re-simulation.
#
# ## The lower bound and the gap

# %% tags=[]
cert = tables.certificate_table(results)
(cert.style.set_uuid("bound").format(precision=2, na_rep="")
 .format("{:g}", subset=["altitude_m"]).hide(axis="index"))

# %% tags=["remove-cell"]
cg = cert[cert["method"] == "gcs-ocp"].dropna(subset=["gap_pct"])
glue("gap_lo", f"{cg['gap_pct'].min():.2f}", display=False)
glue("gap_hi", f"{cg['gap_pct'].max():.2f}", display=False)
glue("gap_met", f"{int(cg['gap <= tol'].sum())} of {len(g)}", display=False)

# %% [markdown] tags=[]
# *Table 6.6: every GCS-OCP and D-OCP row with its status and reason, its solves, why the search
# stopped, and the flight time against the lower bound of chapter 4 (no feasible trajectory can be
# faster).*
#
# The GCS-OCP flights are within {glue:text}`gap_lo`-{glue:text}`gap_hi` % of the lower bound: the 1 %
# certificate is met on {glue:text}`gap_met` rows.
#
# ## Verified as flown
#
# Every trajectory of Table III is verified as it would be flown (chapter 4): the planned curve and the
# re-simulated planar and latitude/longitude flights outside the exact 25 m buffer of every building
# within reach, every bound and path constraint at the solver's points and at nine instants of every
# interval between them (the worst at the points and the worst between them, each as a fraction of its
# tolerance), the planar re-simulation within 5 m of the solution (integration drift) and the
# latitude/longitude re-simulation within 1 m of the planar one (frame error). The vertical phases are
# shown against their rest-to-rest time bounds.

# %% tags=[]
flown = table3[table3["method"].isin(["gcs-ocp", "d-ocp"])
               & (table3["status"] == "ok")].copy()
flown["ascent / bound"] = flown["ascent_s"] / flown["ascent_bound_s"]
flown["descent / bound"] = flown["descent_s"] / flown["descent_bound_s"]
cols = ["origin", "altitude_m", "method", "status", "planned_clearance_m",
        "flown_clearance_m", "latlon_clearance_m", "integration_drift_m", "frame_error_m",
        "max_bound_violation_ratio", "between_points_ratio", "ascent_s", "ascent / bound", "descent_s",
        "descent / bound"]
(flown.sort_values(["origin", "altitude_m", "method"])[cols].style.set_uuid("flown")
 .format(precision=2).format("{:g}", subset=["altitude_m"])
 .format("{:.4f}", subset=["ascent / bound", "descent / bound"])
 .hide(axis="index"))

# %% tags=["remove-cell"]
gf = flown[flown["method"] == "gcs-ocp"]
glue("max_drift", f"{flown['integration_drift_m'].max():.2f}", display=False)
glue("max_frame", f"{flown['frame_error_m'].max():.2f}", display=False)
glue("min_flown_clear", f"{flown[['flown_clearance_m', 'latlon_clearance_m']].min().min():.1f}", display=False)
glue("max_between", f"{flown['between_points_ratio'].max():.2f}", display=False)
worst = max(flown["ascent / bound"].max(), flown["descent / bound"].max())
glue("max_vert_excess", f"{100 * (worst - 1):.2f}", display=False)
rej = table3[table3["status"] == "failed_verification"]
glue("rejected", "; ".join(f"{m} at origin {o}, {a:g} m ({r})" for m, o, a, r in
                           zip(rej["method"], rej["origin"], rej["altitude_m"], rej["status_reason"]))
     or "none", display=False)

# %% [markdown] tags=[]
# *Table 6.7: the verification of every verified row as flown: clearances (m) of the planned curve and of
# the re-simulated planar and latitude/longitude flights from the exact buffered footprints, the
# integration drift and the frame error (m), the worst bound at the points and between them as a
# fraction of its tolerance, and the vertical phases against their bounds.*
#
# Over all rows the integration drift is at most {glue:text}`max_drift` m, the frame error at most
# {glue:text}`max_frame` m, the flown flights keep at least {glue:text}`min_flown_clear` m from every exact
# buffer, the largest violation of any limit between the points is {glue:text}`max_between` times its
# tolerance, and no vertical phase is more than {glue:text}`max_vert_excess` % above its time bound.
# Rows whose every converged solve failed verification (reported, never used): {glue:text}`rejected`.

# %% [markdown] tags=[]
# ## Run times

# %% tags=[]
side[["origin", "altitude_m", "GCS-OCP run s", "paper GCS-OCP run s", "GCS-OCP IPOPT s",
      "paper GCS-OCP IPOPT s", "D-OCP run s", "paper D-OCP run s"]].round(1)

# %% tags=[]
print(f"GCS-OCP: {g['runtime_s'].sum():.0f} s for all rows here, "
      f"the paper's {paper['gcsocp_runtime_s'].sum():.0f} s; "
      f"all three methods: {table3['runtime_s'].sum():.0f} s of worker time "
      f"(the whole table on 2 Dask workers: benchmarks/bench_table3.py)")

# %% [markdown] tags=[]
# ## The five routes

# %% tags=["nbval-ignore-output"]
maps.routes_map(table3_scenarios())

# %% [markdown] tags=[]
# *Figure 6.2: the five origins of Table III and their straight lines to JFK.*
