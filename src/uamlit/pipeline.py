"""The chain of stages for one scenario: buildings -> obstacles -> (regions -> candidates -> trajectory).

Each stage takes plain inputs and returns a result object; this module only validates a scenario
against the data and hands results from one stage to the next.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Callable

import geopandas as gpd
import numpy as np

from uamlit.trajectory.baselines import BL1Result, bl1
from uamlit.data.buildings import BuildingData, covers
from uamlit.margins import OBSTACLE_MARGIN_M
from uamlit.data.geo import CorridorGeometry, to_planar
from uamlit.data.obstacles import FootprintSet, ObstacleOptions, ObstacleSet, footprints_at_altitude, obstacles_at_altitude
from uamlit.io import rounded
from uamlit.params import Params, SolverOptions
from uamlit.data.scenarios import Scenario

if TYPE_CHECKING:
    from uamlit.trajectory.bounds import LowerBound


class PlanningError(ValueError):
    """A scenario that cannot be planned with the given data; the message says why."""


@dataclass(frozen=True, eq=False)
class Prepared:
    """A validated scenario with its corridor and obstacles (EPSG:32118)."""

    scenario: Scenario
    params: Params
    corridor: CorridorGeometry
    obstacles: ObstacleSet
    #: The whole building frame the scenario was prepared from (EPSG:4326): verification checks every
    #: building within reach of a trajectory, and diagnostics look at other altitudes.
    buildings: gpd.GeoDataFrame | None = None
    #: Raw planar footprints of every building that is an obstacle at the cruise altitude, anywhere in
    #: the data (:func:`uamlit.data.obstacles.footprints_at_altitude`): what verification measures the exact
    #: clearance against (D-OCP is not confined to the corridor).
    footprints: FootprintSet | None = None
    #: Wind varying with altitude (:mod:`uamlit.data.wind_profile`), or None for the constant
    #: ``params.wind``; with a profile, ``params.wind`` is its wind at the cruise altitude.
    wind_profile: Any = None

    @property
    def wind_grid(self):
        """The wind in EPSG:32118 grid axes (:func:`uamlit.data.geo.grid_wind`): what the OCP, the GCS edge
        costs and the planar re-simulation use; ``params.wind`` stays in true east/north axes."""
        from uamlit.data.geo import grid_wind

        return grid_wind(self.params.wind, self.corridor.start, self.corridor.goal)

    @property
    def planar_scale(self) -> float:
        """Grid metres per metre flown at the cruise altitude at the cruise midpoint
        (:func:`uamlit.trajectory.dynamics.planar_scale`)."""
        from uamlit.data.geo import reference_point
        from uamlit.trajectory.dynamics import planar_scale

        lat, lon = reference_point(self.corridor.start, self.corridor.goal)
        return planar_scale(lat, lon, self.scenario.altitude_m)

    @property
    def start_xy(self) -> np.ndarray:
        return np.asarray(self.corridor.start)

    def verify(self, trajectory):
        """Verify ``trajectory`` as it would be flown (:func:`uamlit.trajectory.verify.verify`): against
        the exact footprints of this scenario's obstacles, its vehicle, limits and wind (profile)."""
        from uamlit.trajectory.verify import verify

        p = self.params
        return verify(trajectory, self.footprints, p.vehicle, p.limits, p.wind, wind_profile=self.wind_profile)

    @property
    def goal_xy(self) -> np.ndarray:
        return np.asarray(self.corridor.goal)


def check_coverage(scenario: Scenario, buildings: gpd.GeoDataFrame) -> None:
    """Both end points must lie inside the area the building data covers (its bounding box)."""
    lon0, lat0, lon1, lat1 = buildings.total_bounds
    for what, lat, lon in (("origin", scenario.origin_lat, scenario.origin_lon),
                           ("destination", scenario.dest_lat, scenario.dest_lon)):
        if not covers(buildings, lat, lon):
            raise PlanningError(
                f"{what} {lat:.5f},{lon:.5f} is outside the building data's coverage "
                f"(lat {lat0:.3f}..{lat1:.3f}, lon {lon0:.3f}..{lon1:.3f})"
            )


def _check_margin(what: str, xy, obstacles: ObstacleSet, altitude_m: float) -> None:
    """An end point closer than ``OBSTACLE_MARGIN_M`` to a buffered planform cannot start (or end) a
    flight that keeps that margin (the OCP's regions are shrunk by it): one line, instead of an NLP that
    IPOPT finds infeasible on every candidate (measured: 20 solves, 350-750 s, on a tower-side origin
    1.46 m from a buffer)."""
    if not len(obstacles.gdf):
        return
    dist = obstacles.distances_m(xy)
    k = int(np.argmin(dist))
    if dist[k] < OBSTACLE_MARGIN_M:
        from uamlit.data.freespace import format_latlon

        raise PlanningError(
            f"the {what} {format_latlon(xy)} is {dist[k]:.2f} m from the buffered planform of "
            f"{obstacles.gdf['id'].iloc[k]} at {altitude_m:g} m, and the trajectory keeps {OBSTACLE_MARGIN_M:g} m "
            f"from the buffers: move it at least {OBSTACLE_MARGIN_M - dist[k]:.2f} m away")


def prepare(scenario: Scenario, buildings: BuildingData | gpd.GeoDataFrame, params: Params | None = None,
            obstacle_options: ObstacleOptions | None = None, wind_profile: Any = None) -> Prepared:
    """Validate ``scenario`` and compute its corridor and obstacles at the cruise altitude. With a
    ``wind_profile`` the cruise (and the GCS edge costs) see its wind at the cruise altitude."""
    params = params or Params()
    if wind_profile is not None:
        params = replace(params, wind=wind_profile.at(scenario.altitude_m))
    gdf = buildings.buildings if isinstance(buildings, BuildingData) else buildings
    params.limits.check_altitude(scenario.altitude_m)
    scenario.validate()
    check_coverage(scenario, gdf)
    start = to_planar(scenario.origin_lat, scenario.origin_lon)
    goal = to_planar(scenario.dest_lat, scenario.dest_lon)
    corridor = CorridorGeometry.from_points(start, goal, params.corridor)
    obstacles = obstacles_at_altitude(gdf, corridor, scenario.altitude_m, params.limits, obstacle_options)
    for what, xy in (("origin", corridor.start), ("destination", corridor.goal)):
        hits = obstacles.contains_point(xy)
        if hits:
            raise PlanningError(
                f"the {what} lies inside obstacle {hits[0]} (buffered planform) at cruise altitude "
                f"{scenario.altitude_m:g} m: choose another point or a higher altitude"
            )
        _check_margin(what, xy, obstacles, scenario.altitude_m)
    footprints = footprints_at_altitude(gdf, scenario.altitude_m, params.limits, obstacle_options)
    return check_free_space(Prepared(scenario, params, corridor, obstacles, gdf, footprints, wind_profile))


def check_free_space(prepared: Prepared) -> Prepared:
    """Raise :class:`PlanningError` with one line when the corridor's free space does not join the
    origin to the destination (an enclosed endpoint, a passage only the exact buffers leave open, ...,
    with the lowest cruise altitude that joins them; :mod:`uamlit.data.freespace`); else return ``prepared``.
    The common case costs one polygon union (15-50 ms)."""
    from uamlit.data.freespace import check_endpoints

    report = check_endpoints(prepared.obstacles, prepared.buildings, prepared.params.limits)
    if not report.ok:
        raise PlanningError(report.message)
    return prepared


def run_bl1(prepared: Prepared) -> BL1Result:
    s = prepared.scenario
    return bl1(s.distance_m, s.origin_elev_m, s.dest_elev_m, s.altitude_m, prepared.params.bl1)


# --------------------------------------------------------------------------------------------------
# Planning one scenario with one method
# --------------------------------------------------------------------------------------------------
#: The planning budget of one IPOPT solve. **200 iterations**, the deterministic budget that decides
#: convergence, so that the same inputs give the same statuses on any machine (the paper uses 3000).
#: Every converged D-OCP solve we have recorded needed at most ~170 iterations (166, on 73 circles;
#: GCS-OCP has its own budget, below), while a D-OCP solve on the densest corridors costs 0.2-1 s per iteration, so
#: 3000 would cost up to 50 minutes per solve; 200 bounds a non-converging D-OCP row to about 10
#: minutes of worker time. A solve that reaches the limit is ``dnc``. **A 30-minute wall-time safety
#: net** (IPOPT's ``max_wall_time``, shared by the rounds of D-OCP's active set) only stops a runaway
#: solve: it is far above the slowest solve, converged or not, of every Table III row (at most about 1 s
#: per iteration x 200 iterations; the column ``ipopt_s_max_solve`` of ``data/results/table3.csv`` is the
#: slowest converged one), so it decides no status on a reasonable machine, even a loaded one (a 120 s
#: net did: D-OCP on row 3/168 ended ``timeout`` instead of ``failed_verification`` on a busier
#: machine). A solve it stops is reported as its own status, ``timeout``.
PLAN_SOLVER = SolverOptions(max_iterations=200, max_wall_time_s=1800.0)
#: The iteration budget of GCS-OCP's solves: **400**. A GCS-OCP iteration costs 20-60 ms (a D-OCP one
#: 0.2-1 s), and among the towers the first candidate of a tower-side route can need more than 200:
#: Midtown (c) of :mod:`uamlit.studies.dense` converged in 269 iterations (10 s) and was ``dnc`` after
#: 20 solves and 781 s at 200, all of whose solves stopped at the limit. Every GCS-OCP solve of Table III
#: converges within 115 iterations, so its rows are unchanged; D-OCP keeps the 200 of
#: :data:`PLAN_SOLVER` (its rows too).
GCS_OCP_MAX_ITERATIONS = 400


@dataclass(frozen=True)
class PlanConfig:
    """Everything that decides a plan besides the scenario and the data (defaults: the paper's)."""

    params: Params = field(default_factory=Params)
    #: Cruise interval counts tried (default: ``params.transcription.n_cruise``).
    n_cruise: tuple[int, ...] | None = None
    #: Candidate polygon sequences kept by the GCS planner.
    n_candidates: int = 5
    #: Seed of the randomized rounding.
    seed: int = 0
    #: The IPOPT settings of every solve (:class:`uamlit.params.SolverOptions`): the paper's tolerance,
    #: with the planning budget :data:`PLAN_SOLVER` instead of the paper's 3000 iterations.
    solver: SolverOptions = field(default_factory=lambda: PLAN_SOLVER)
    #: The iteration budget of the solves on GCS's candidates (:data:`GCS_OCP_MAX_ITERATIONS`); None:
    #: ``solver.max_iterations`` (D-OCP always takes ``solver``'s).
    gcs_max_iterations: int | None = GCS_OCP_MAX_ITERATIONS
    #: Algorithm 1: ``bound-driven`` (:mod:`uamlit.trajectory.algorithm1`: the fewest solves that certify the
    #: answer) or ``exhaustive`` (the paper's: every candidate at every N_cr).
    search: str = "bound-driven"
    #: Certificate tolerance of the bound-driven search (a fraction of the lower bound).
    certificate_tolerance: float = 0.01
    #: The bound-driven search's heading guard on demand (:attr:`uamlit.trajectory.algorithm1.SearchOptions.guard_on_demand`):
    #: each candidate solved without the guard first, with it only when that flight fails verification.
    guard_on_demand: bool = True
    #: The bound-driven search's solve budget (:attr:`uamlit.trajectory.algorithm1.SearchOptions.max_solves`,
    #: 10); None: no budget.
    max_solves: int | None = 10
    #: The bound-driven search's polishing tolerance (:attr:`uamlit.trajectory.algorithm1.SearchOptions.polish_tol`):
    #: a verified flight far above its certificate is solved again to this IPOPT tolerance. None: not done.
    polish_tol: float | None = None
    #: The transcription: ``ours`` (Hermite-Simpson, free durations, refined ends; OcpOptions' defaults)
    #: or ``paper`` (:func:`paper_transcription`, the ablation of chapter 6).
    transcription: str = "ours"
    #: What the OCP minimises: ``time`` (the paper's), ``energy`` or ``cost-index`` (``t_F + c E``).
    objective: str = "time"
    #: The cost index c of ``objective="cost-index"``, s/MJ.
    cost_index_s_per_mj: float = 0.0
    #: Wind varying with altitude (:mod:`uamlit.data.wind_profile`); None: the constant ``params.wind``.
    wind_profile: Any = None

    def __post_init__(self) -> None:
        from uamlit.trajectory.ocp.problem import check_objective

        check_objective(self.objective, self.cost_index_s_per_mj)
        if self.gcs_max_iterations is not None and int(self.gcs_max_iterations) < 1:
            raise ValueError(f"the GCS-OCP iteration budget must be at least 1, got {self.gcs_max_iterations}")
        if self.search not in SEARCHES:
            raise ValueError(f"unknown search {self.search!r}; choose from {', '.join(SEARCHES)}")
        if self.polish_tol is not None and not (math.isfinite(self.polish_tol) and 0 < self.polish_tol < 1):
            raise ValueError(f"the polishing tolerance must lie in (0, 1), got {self.polish_tol}")
        if self.transcription not in TRANSCRIPTIONS:
            raise ValueError(f"unknown transcription {self.transcription!r}; choose from {', '.join(TRANSCRIPTIONS)}")

    def ocp_options(self, method: str = "gcs-ocp"):
        """The OCP options of ``method``'s solves: ``gcs-ocp`` (the candidates' solves, with
        ``gcs_max_iterations``) or ``d-ocp`` (``solver`` as it is)."""
        from uamlit.trajectory.ocp import OcpOptions

        extra = paper_transcription() if self.transcription == "paper" else {}
        solver = self.solver
        if method == "gcs-ocp" and self.gcs_max_iterations is not None:
            solver = replace(solver, max_iterations=int(self.gcs_max_iterations))
        elif method not in ("gcs-ocp", "d-ocp"):
            raise ValueError(f"unknown method {method!r} of the OCP options; choose gcs-ocp or d-ocp")
        return OcpOptions(solver=solver, objective=self.objective,
                          cost_index_s_per_mj=float(self.cost_index_s_per_mj), **extra)


SEARCHES = ("bound-driven", "exhaustive")
TRANSCRIPTIONS = ("ours", "paper")


def paper_transcription() -> dict[str, Any]:
    """The paper's transcription (Section IV-B) as keyword arguments of OcpOptions: forward Euler, one
    shared cruise step, the cruise nodes split equally among the regions, no refined ends
    (:meth:`TranscriptionOptions.paper`), no airspeed-ratio guard, no obstacle margin."""
    from uamlit.trajectory.ocp import GuardOptions, TranscriptionOptions

    return dict(transcription=TranscriptionOptions.paper(), guards=GuardOptions(max_airspeed_ratio=float("inf")),
                obstacle_margin_m=0.0)


@dataclass(frozen=True, eq=False)
class PlanResult:
    """The outcome of one method on one scenario, with every stage's result it produced."""

    method: str
    status: str  # "ok", "dnc", "timeout" or "failed_verification"
    prepared: Prepared
    runtime_s: float
    flight_time_s: float | None
    bl1: BL1Result | None = None
    decomposition: Any = None
    gcs: Any = None
    ocp: Any = None
    verification: Any = None
    lower_bound_s: float | None = None
    stage_times_s: dict = field(default_factory=dict)
    #: The lower bound on the battery energy, MJ (:func:`uamlit.trajectory.bounds.phase_energy_bound`).
    energy_lower_bound_mj: float | None = None
    #: What the OCP minimised: ``time``, ``energy`` or ``cost-index:<c>`` (c in s/MJ).
    objective: str = "time"
    #: Why Algorithm 1 stopped (:data:`uamlit.trajectory.algorithm1.STOP_REASONS`; ``all`` for the exhaustive
    #: search, ``first verified`` for D-OCP), None for BL1.
    stop_reason: str | None = None

    @property
    def status_reason(self) -> str:
        """The status with its reason: ``converged``, ``dnc: iteration limit``, ``dnc: local
        infeasibility``, ``dnc: restoration failed``, ``timeout`` or ``rejected: <first failure>``."""
        if self.status == "ok":
            return "converged"
        if self.status == "failed_verification":
            fails = list(getattr(self.verification, "failures", []) or [])
            return "rejected: " + (fails[0] if fails else "verification")
        if self.status == "timeout" or self.ocp is None:
            return self.status
        return "dnc: " + _dnc_reason(self.ocp.records)

    @property
    def trajectory(self):
        return None if self.ocp is None else self.ocp.trajectory

    @property
    def chosen_candidate(self):
        """The GCS candidate whose solve gave the trajectory (labels are ``cand<i>/N<n_cr>``)."""
        if self.gcs is None or self.ocp is None or not self.ocp.best_label.startswith("cand"):
            return None
        return self.gcs.candidates[int(self.ocp.best_label.split("/")[0].removeprefix("cand"))]

    @property
    def chosen_regions(self) -> list | None:
        """The regions of :attr:`chosen_candidate`, in its order (None without one)."""
        cand = self.chosen_candidate
        if cand is None:
            return None
        by_id = {int(r.id): r for r in self.decomposition.regions}
        return [by_id[int(i)] for i in cand.region_ids]

    @property
    def chosen_n_cruise(self) -> int | None:
        """The N_cr of the solve that gave the trajectory (None without a GCS candidate)."""
        from uamlit.trajectory.algorithm1 import n_cruise_of_label

        return None if self.chosen_candidate is None else n_cruise_of_label(self.ocp.best_label)

    def summary(self) -> dict:
        """The content of ``summary.json``."""
        s = self.prepared.scenario
        out: dict[str, Any] = {
            "method": self.method,
            "status": self.status,
            "flight_time_s": rounded(self.flight_time_s),
            "runtime_s": rounded(self.runtime_s),
            "n_obstacles": self.prepared.obstacles.count,
            "distance_km": round(s.distance_m / 1000.0, 4),
            "origin": {"lat": s.origin_lat, "lon": s.origin_lon, "elev_m": s.origin_elev_m},
            "dest": {"lat": s.dest_lat, "lon": s.dest_lon, "elev_m": s.dest_elev_m},
            "altitude_m": s.altitude_m,
            "half_width_m": self.prepared.corridor.half_width_m,
            "stage_times_s": {k: rounded(v) for k, v in self.stage_times_s.items()},
        }
        if self.bl1 is not None:
            out["phases_s"] = {"ascent": self.bl1.ascent_s, "cruise": self.bl1.cruise_s, "descent": self.bl1.descent_s}
        if self.decomposition is not None:
            out["n_regions"] = len(self.decomposition.regions)
            out["coverage"] = rounded(self.decomposition.coverage, 4)
        if self.gcs is not None:
            out["n_candidates"] = len(self.gcs.candidates)
            out["relaxation_value_s"] = rounded(self.gcs.relaxation_value_s)
            out["best_candidate_s"] = rounded(self.gcs.best_time_s)
        out["status_reason"] = self.status_reason
        if self.stop_reason is not None:
            out["stop_reason"] = self.stop_reason
        if self.ocp is not None:
            out["ipopt_time_s"] = rounded(self.ocp.ipopt_time_s)
            out["build_time_s"] = rounded(sum(r.build_time_s for r in self.ocp.records))
            out["eval_time_s"] = rounded(sum(r.eval_time_s for r in self.ocp.records))
            out["n_solves"] = len(self.ocp.records)
            out["best_solve"] = self.ocp.best_label
            out["n_rejected"] = self.ocp.n_rejected
            out["solves"] = [r.to_dict() for r in self.ocp.records]
            traj = self.ocp.trajectory
            out["energy_MJ"] = rounded(float(traj.energy_MJ[-1])) if traj is not None else None
        out["objective"] = self.objective
        if self.energy_lower_bound_mj is not None:
            out["energy_lower_bound_MJ"] = rounded(self.energy_lower_bound_mj)
        if self.lower_bound_s is not None:
            out["lower_bound_s"] = rounded(self.lower_bound_s)
            out["gap_pct"] = (rounded(100.0 * (self.flight_time_s - self.lower_bound_s) / self.lower_bound_s, 2)
                              if self.flight_time_s is not None else None)
        if self.verification is not None:
            v = self.verification
            out["verification"] = {
                "passed": bool(v.passed), "collision_free": not v.enters_obstacle,
                "min_clearance_m": rounded(v.min_clearance_m), "planned_clearance_m": rounded(v.planned_clearance_m),
                "flown_clearance_m": rounded(v.flown_clearance_m), "latlon_clearance_m": rounded(v.latlon_clearance_m),
                "max_bound_violation_ratio": rounded(v.max_bound_violation_ratio, 4), "worst_bound": v.worst_bound,
                "max_between_points_ratio": rounded(v.max_between_points_ratio, 2),
                "worst_between_points": v.worst_between_points,
                "integration_drift_m": rounded(v.integration_drift_m), "frame_error_m": rounded(v.frame_error_m),
                "max_alt_drift_m": rounded(v.max_alt_drift_m), "failures": list(v.failures),
            }
        phases = self.phase_times()
        if phases:
            out["phase_times_s"] = phases
        return out

    def phase_times(self) -> dict:
        """Ascent and descent times of the trajectory against their lower bounds
        (:func:`uamlit.trajectory.bounds.rest_to_rest_time_s`), s; empty without a trajectory."""
        traj = self.trajectory
        if traj is None:
            return {}
        from uamlit.trajectory.bounds import vertical_phase_bounds_s

        ph = np.asarray(traj.phase)
        t_as = float(traj.t_s[np.flatnonzero(ph == "cruise")[0]] - traj.t_s[0])
        t_de = float(traj.t_s[-1] - traj.t_s[np.flatnonzero(ph == "descent")[0]])
        s = self.prepared.scenario
        b_as, b_de = vertical_phase_bounds_s(s.origin_elev_m, s.dest_elev_m, s.altitude_m, self.prepared.params.limits)
        return {"ascent": rounded(t_as), "ascent_bound": rounded(b_as), "descent": rounded(t_de), "descent_bound": rounded(b_de),
                "cruise": rounded(traj.flight_time_s - t_as - t_de)}

    def row(self) -> dict:
        """One flat row of the results table."""
        s = self.summary()
        v = s.get("verification", {})
        return {
            "status": s["status"], "status_reason": s["status_reason"], "stop_reason": s.get("stop_reason"),
            "flight_time_s": s["flight_time_s"], "runtime_s": s["runtime_s"],
            "ipopt_time_s": s.get("ipopt_time_s"), "build_time_s": s.get("build_time_s"),
            "eval_time_s": s.get("eval_time_s"), "n_solves": s.get("n_solves"),
            **{f"{k}_s": val for k, val in s["stage_times_s"].items()},
            "n_obstacles": s["n_obstacles"], "n_regions": s.get("n_regions"),
            "lower_bound_s": s.get("lower_bound_s"), "gap_pct": s.get("gap_pct"), "energy_MJ": s.get("energy_MJ"),
            "objective": s.get("objective"), "energy_lower_bound_MJ": s.get("energy_lower_bound_MJ"),
            "collision_free": v.get("collision_free"), "min_clearance_m": v.get("min_clearance_m"),
            "planned_clearance_m": v.get("planned_clearance_m"), "flown_clearance_m": v.get("flown_clearance_m"),
            "latlon_clearance_m": v.get("latlon_clearance_m"),
            "max_bound_violation_ratio": v.get("max_bound_violation_ratio"),
            "between_points_ratio": v.get("max_between_points_ratio"),
            "integration_drift_m": v.get("integration_drift_m"), "frame_error_m": v.get("frame_error_m"),
            **{f"{k}_s": val for k, val in s.get("phase_times_s", {}).items()},
            "distance_km": s["distance_km"],
            **self._solver_size(),
        }

    def _solver_size(self) -> dict:
        """For the paper's Fig. 4: the median IPOPT time of one solve, and the NLP size and iterations
        of the solve at the smallest N_cr (present for every method and status)."""
        if self.ocp is None or not self.ocp.records:
            return {}
        recs = self.ocp.records
        first = min(recs, key=lambda r: r.n_cruise)
        converged = [r.ipopt_time_s for r in recs if r.converged]
        return {"ipopt_s_per_solve": rounded(float(np.median([r.ipopt_time_s for r in recs]))),
                "ipopt_s_max_solve": rounded(float(max(converged))) if converged else None,
                "ipopt_statuses": ";".join(sorted({r.status for r in recs})),
                "nlp_n_cruise": first.n_cruise, "nlp_variables": first.n_variables,
                "nlp_constraints": first.n_constraints, "nlp_iterations": first.iterations}


#: IPOPT's return statuses of an unconverged solve, by the reason they name.
_DNC_REASONS = {"Maximum_Iterations_Exceeded": "iteration limit", "Infeasible_Problem_Detected": "local infeasibility",
                "Restoration_Failed": "restoration failed", "Error_In_Step_Computation": "step computation failed",
                "Not_Enough_Degrees_Of_Freedom": "too few degrees of freedom"}


def _dnc_reason(records) -> str:
    """The reason of the last unconverged solve of ``records`` (IPOPT's status in words)."""
    last = [r.status for r in records if not r.converged] or ["unknown"]
    return _DNC_REASONS.get(last[-1], last[-1].replace("_", " ").lower())




def ocp_problem(prepared: Prepared):
    """The scenario's OCP. Its computed numbers (the grid wind, the planar scale, the wind's turn) are
    snapped to 30 significant bits (:func:`uamlit.margins.snapped`), so that IPOPT gets the same inputs on
    every machine (numpy's trigonometric functions differ by a last bit between processors)."""
    from dataclasses import astuple

    from uamlit.data.geo import WindTurn, wind_turn
    from uamlit.margins import snapped
    from uamlit.params import Wind
    from uamlit.trajectory.ocp import OcpProblem

    s, p = prepared.scenario, prepared.params
    w = prepared.wind_grid
    turn = WindTurn(*(snapped(v) for v in astuple(wind_turn(prepared.corridor.start, prepared.corridor.goal))))
    return OcpProblem(
        origin_xy=prepared.corridor.start, destination_xy=prepared.corridor.goal,
        origin_elevation_m=s.origin_elev_m, destination_elevation_m=s.dest_elev_m, cruise_altitude_m=s.altitude_m,
        vehicle=p.vehicle, limits=p.limits, wind=Wind(snapped(w.east_ms), snapped(w.north_ms)),
        transcription=p.transcription, wind_profile=prepared.wind_profile,
        planar_scale=snapped(prepared.planar_scale), wind_turn=turn,
    )


def decompose_regions(prepared: Prepared):
    """IRIS on the corridor's free space (chapter 2), seeded at the start and the goal of cruise first
    and joining them along the free space when the grid regions do not. Raises :class:`PlanningError`
    (one line) when the regions cannot join them: why the free space does not, or that it does."""
    from uamlit.data.freespace import format_latlon
    from uamlit.decomposition.decompose import decompose
    from uamlit.decomposition.growth import IrisOptions

    c = prepared.corridor
    dec = decompose(prepared.obstacles.polygons, c,
                    IrisOptions(seed_spacing_m=prepared.params.corridor.max_seed_spacing_m),
                    priority_seeds=[c.start, c.goal])
    if not dec.endpoints_connected:
        check_free_space(prepared)  # raises when the free space itself does not join them
        from uamlit.decomposition.decompose import endpoints_joined
        from uamlit.planning.graph import NarrowPassageError, build_graph

        if endpoints_joined(dec.regions, c.start, c.goal):   # joined, but only through thin overlaps
            try:
                build_graph(dec.regions, c.start, c.goal, prepared.wind_grid, prepared.params.limits)
            except NarrowPassageError as e:
                raise PlanningError(narrow_passage_message(prepared, e)) from None
        upper_m = 25.0   # the search's half-width: it tells widths up to 50 m
        w = _free_width_m(prepared, upper_m)
        width = "" if w is None else (f", its widest way at least {2 * upper_m:g} m wide" if w >= 2 * upper_m
                                      else f", its widest way {w:.1f} m wide")
        raise PlanningError(
            f"the IRIS regions do not join the origin {format_latlon(c.start)} to the destination "
            f"{format_latlon(c.goal)} at {prepared.scenario.altitude_m:g} m although the free space does"
            f"{width} ({len(dec.regions)} regions, {dec.path_seeds} seeds along the free path)")
    return dec


def plan_candidates(prepared: Prepared, decomposition, config: PlanConfig):
    """The GCS planner on the regions (chapter 3)."""
    from uamlit.planning.gcs import GcsOptions, find_candidates

    from uamlit.planning.graph import NarrowPassageError

    opts = replace(GcsOptions(), max_candidates=config.n_candidates, seed=config.seed)
    try:
        return find_candidates(decomposition.regions, prepared.start_xy, prepared.goal_xy, prepared.wind_grid,
                               prepared.params.limits, opts)
    except NarrowPassageError as e:
        raise PlanningError(narrow_passage_message(prepared, e)) from None


def _free_width_m(prepared: Prepared, upper_m: float) -> float | None:
    """The width of the free space's widest way from the origin to the destination, m, searched up to
    ``2 * upper_m`` (:func:`uamlit.data.freespace.passage_width_m`); None without the building frame."""
    from uamlit.data.freespace import obstacle_options_of, passage_width_m

    if prepared.buildings is None:
        return None
    return passage_width_m(prepared.buildings, prepared.corridor, prepared.scenario.altitude_m,
                           prepared.params.limits, obstacle_options_of(prepared.obstacles), upper_m)


def narrow_passage_message(prepared: Prepared, e) -> str:
    """One line for a route joined only through a passage too narrow to fly (``e``, a
    :class:`uamlit.planning.graph.NarrowPassageError`): where it is, how wide, and the lowest cruise
    altitude at which one of the buildings beside it is no longer an obstacle (its top + L_v)."""
    from uamlit.data.freespace import format_latlon

    obs = prepared.obstacles.gdf
    h = prepared.scenario.altitude_m
    lim = prepared.params.limits
    dist = prepared.obstacles.distances_m(e.xy)
    near = np.asarray(dist <= float(np.min(dist)) + e.needed_m) if len(obs) else np.zeros(0, bool)
    tops = np.ceil(obs["top_amsl_m"].to_numpy(float)[near] + lim.vertical_buffer_m)
    tops = tops[np.isfinite(tops) & (tops > h) & (tops <= lim.max_altitude_m)]
    ids = ", ".join(sorted(obs["id"].astype(str).to_numpy()[near])[:4])
    higher = (f"; at {float(tops.min()):.0f} m or higher one of the buildings beside it ({ids}) is no longer an "
              f"obstacle" if len(tops) else "")
    free_w = _free_width_m(prepared, e.needed_m / 2)
    free = ("" if free_w is None else "; the free space's widest way from the origin to the destination is "
            + (f"at least {e.needed_m:g} m wide, so the regions miss it" if free_w >= e.needed_m
               else f"{free_w:.1f} m wide"))
    return (f"at {h:g} m the free regions join the origin to the destination only through a passage "
            f"{e.width_m:.1f} m wide at {format_latlon(e.xy)} (the trajectory keeps {OBSTACLE_MARGIN_M:g} m "
            f"inside the regions and the planner needs passages {e.needed_m:g} m wide){free}{higher}")


def scenario_bound(prepared: Prepared) -> "LowerBound":
    """The scenario's lower bound on the flight time and its terms (:mod:`uamlit.trajectory.bounds`): the cruise
    path is the least-time path at ``V_l,max`` in the (grid) wind among the corridor's obstacles
    (:mod:`uamlit.decomposition.visibility`), each taken no larger than its exact buffer."""
    from uamlit.trajectory.bounds import lower_bound as bound
    from uamlit.planning.gcs import segment_time
    from uamlit.decomposition.visibility import shortest_path

    problem = ocp_problem(prepared)
    wind = np.asarray(problem.wind.vector, float)
    v_max = problem.limits.max_horizontal_speed_ms
    obstacles = prepared.footprints.inscribed_buffers(prepared.obstacles.gdf["id"].astype(str).tolist())
    sp = shortest_path(obstacles, prepared.start_xy, prepared.goal_xy,
                       edge_cost=lambda d: segment_time(d, wind, v_max))
    return bound(problem, sp.length_m, sp.cost)


def plan(scenario: Scenario, buildings: BuildingData | gpd.GeoDataFrame, method: str = "gcs-ocp",
         config: PlanConfig | None = None, progress: Callable[[str], None] | None = None) -> PlanResult:
    """Plan one flight with ``method`` (``bl1``, ``gcs-ocp`` or ``d-ocp``) and verify it."""
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose from {', '.join(METHODS)}")
    config = config or PlanConfig()
    prepared, say, t0, times = _prepare_timed(scenario, buildings, config, progress)
    return METHODS[method](prepared, config, say, t0, times)


def _prepare_timed(scenario: Scenario, buildings, config: PlanConfig, progress: Callable[[str], None] | None):
    """``prepare`` as the first, timed stage of a plan: (prepared, say, t0, times)."""
    say = progress or (lambda _msg: None)
    t0 = time.perf_counter()
    times: dict[str, float] = {}
    prepared = prepare(scenario, buildings, config.params, wind_profile=config.wind_profile)
    times["obstacles"] = time.perf_counter() - t0
    say(f"{prepared.obstacles.count} obstacles at {scenario.altitude_m:g} m")
    return prepared, say, t0, times


def _plan_bl1(prepared, config, say, t0, times) -> PlanResult:
    b = run_bl1(prepared)
    return PlanResult("bl1", "ok", prepared, time.perf_counter() - t0, b.flight_time_s, bl1=b, stage_times_s=times)


def _acceptor(prepared: Prepared, cache: dict):
    """``accept(trajectory)`` for Algorithm 1: a solve counts only if it passes verification. The findings
    are kept (by trajectory identity) so the chosen trajectory is not verified twice."""

    def accept(trajectory) -> bool:
        v = prepared.verify(trajectory)
        cache[id(trajectory)] = v
        return bool(v.passed)

    return accept


def _finish(method, prepared, ocp_result, t0, times, say, verified: dict, bound: "LowerBound | None" = None,
            energy_bound_mj: float | None = None, **stages) -> PlanResult:
    """Status from the OCP outcome: ``ok`` (the least-time verified solve), ``failed_verification`` (solves
    converged but none passed verification; the least-time one is reported with its findings), ``dnc``
    (no solve converged within the iteration limit) or ``timeout`` (the wall-time safety net stopped a
    solve)."""
    traj = ocp_result.trajectory
    verification = verified.get(id(traj)) if traj is not None else None
    if traj is not None and verification is None:
        verification = prepared.verify(traj)
    if ocp_result.status == "ok" and verification is not None and verification.passed:
        status = "ok"
    elif traj is not None:
        status = "failed_verification"
    else:
        status = ocp_result.status   # "dnc" (iteration limit) or "timeout" (the wall-time safety net)
    flight = ocp_result.flight_time_s if traj is not None else None
    if verification is not None:
        say(f"verification: {'passed' if verification.passed else 'FAILED: ' + '; '.join(verification.failures)}")
    from uamlit.trajectory.bounds import phase_energy_bound

    bound = scenario_bound(prepared) if bound is None else bound
    if energy_bound_mj is None:
        energy_bound_mj = phase_energy_bound(ocp_problem(prepared), bound).total_mj
    return PlanResult(method, status, prepared, time.perf_counter() - t0, flight, ocp=ocp_result,
                      verification=verification, stage_times_s=times, lower_bound_s=bound.total_s,
                      energy_lower_bound_mj=energy_bound_mj,
                      objective=config_objective(stages.pop("config", None)), **stages)


def config_objective(config: "PlanConfig | None") -> str:
    """``time``, ``energy`` or ``cost-index:<c>``: the objective of ``config`` as one word."""
    if config is None or config.objective == "time":
        return "time"
    return "energy" if config.objective == "energy" else f"cost-index:{config.cost_index_s_per_mj:g}"


def trajectory_stage(prepared: Prepared, decomposition, gcs_result, config: PlanConfig | None = None,
                     progress: Callable[[str], None] | None = None, t0: float | None = None,
                     times: dict | None = None, method: str = "gcs-ocp") -> PlanResult:
    """Algorithm 1 on the candidates of chapter 3 (chapter 4): bound-driven by default
    (:mod:`uamlit.trajectory.algorithm1`), or every candidate x every N_cr (``config.search = "exhaustive"``);
    either way the least flight time among the solves that pass verification. With the paper's
    transcription (``config.transcription = "paper"``) the selection is the paper's: every converged
    solve counts, and verification only reports on the chosen one."""
    from uamlit.trajectory.algorithm1 import SearchOptions, run_bound_driven
    from uamlit.trajectory.ocp import run_gcs_ocp

    config = config or PlanConfig()
    say = progress or (lambda _msg: None)
    t0 = time.perf_counter() if t0 is None else t0
    times = {} if times is None else times
    ts = time.perf_counter()
    verified: dict = {}
    n_cr = config.n_cruise or prepared.params.transcription.n_cruise
    problem = ocp_problem(prepared)
    accept = None if config.transcription == "paper" else _acceptor(prepared, verified)
    bound = scenario_bound(prepared)
    lb = bound.total_s
    energy_lb = None
    if config.search == "bound-driven":
        from uamlit.trajectory.bounds import phase_energy_bound

        search = SearchOptions(tolerance=config.certificate_tolerance, guard_on_demand=config.guard_on_demand,
                               max_solves=config.max_solves, polish_tol=config.polish_tol)
        energy_lb = phase_energy_bound(problem, bound).total_mj
        sr = run_bound_driven(problem, decomposition.regions, gcs_result.candidates, lb, n_cr,
                              config.ocp_options(), accept, search, energy_lower_bound_mj=energy_lb)
        res, stop = sr.ocp, sr.stop_reason
    else:
        res, stop = run_gcs_ocp(problem, decomposition.regions, gcs_result.candidates, n_cr,
                                config.ocp_options(), accept=accept), "all"
    times["ocp"] = time.perf_counter() - ts
    say(f"OCP: {len(res.records)} solves, {res.status}, stopped: {stop} ({times['ocp']:.2f} s)")
    return _finish(method, prepared, res, t0, times, say, verified, bound, energy_lb, decomposition=decomposition,
                   gcs=gcs_result, stop_reason=stop, config=config)


def _region_stages(prepared: Prepared, config: PlanConfig, say: Callable[[str], None], times: dict):
    """IRIS (chapter 2) and GCS (chapter 3) on the prepared corridor, timed into ``times``."""
    ts = time.perf_counter()
    dec = decompose_regions(prepared)
    times["iris"] = time.perf_counter() - ts
    say(f"IRIS: {len(dec.regions)} regions, coverage {100 * dec.coverage:.1f} % ({times['iris']:.2f} s)")
    ts = time.perf_counter()
    g = plan_candidates(prepared, dec, config)
    times["gcs"] = time.perf_counter() - ts
    say(f"GCS: {len(g.candidates)} candidates, best {g.best_time_s:.1f} s ({times['gcs']:.2f} s)")
    return dec, g


def _plan_gcs_ocp(prepared, config, say, t0, times, method: str = "gcs-ocp") -> PlanResult:
    dec, g = _region_stages(prepared, config, say, times)
    return trajectory_stage(prepared, dec, g, config, say, t0, times, method)


@dataclass(frozen=True, eq=False)
class RegionsResult:
    """The regions and candidates of one corridor, without an OCP (``uamlit regions``)."""

    prepared: Prepared
    decomposition: Any
    gcs: Any
    stage_times_s: dict

    def summary(self) -> dict:
        """The content of ``summary.json``."""
        dec, g, t = self.decomposition, self.gcs, self.stage_times_s
        return {"n_obstacles": self.prepared.obstacles.count, "n_regions": len(dec.regions),
                "coverage": rounded(dec.coverage, 4), "n_edges": int(g.n_edges),
                "relaxation_value_s": rounded(g.relaxation_value_s), "best_candidate_s": rounded(g.best_time_s),
                "n_candidates": len(g.candidates), "altitude_m": self.prepared.scenario.altitude_m,
                "stage_times_s": {k: rounded(v) for k, v in t.items()}}


def plan_regions(scenario: Scenario, buildings: BuildingData | gpd.GeoDataFrame, config: PlanConfig | None = None,
                 progress: Callable[[str], None] | None = None) -> RegionsResult:
    """Chapters 1-3 for one corridor: the obstacles, the IRIS regions and the GCS candidates."""
    config = config or PlanConfig()
    prepared, say, _t0, times = _prepare_timed(scenario, buildings, config, progress)
    dec, g = _region_stages(prepared, config, say, times)
    return RegionsResult(prepared, dec, g, times)


def _plan_d_ocp(prepared, config, say, t0, times) -> PlanResult:
    from uamlit.trajectory.ocp import circles_from_polygons, run_d_ocp

    ts = time.perf_counter()
    circles = circles_from_polygons(list(prepared.obstacles.gdf.geometry.values))
    n_cr = config.n_cruise or prepared.params.transcription.n_cruise
    verified: dict = {}
    res = run_d_ocp(ocp_problem(prepared), circles, n_cr, config.ocp_options("d-ocp"), accept=_acceptor(prepared, verified))
    times["ocp"] = time.perf_counter() - ts
    say(f"D-OCP: {len(res.records)} solves, {res.status} ({times['ocp']:.2f} s)")
    return _finish("d-ocp", prepared, res, t0, times, say, verified, stop_reason="first verified", config=config)


def _plan_gcs_ocp_exhaustive(prepared, config, say, t0, times) -> PlanResult:
    return _plan_gcs_ocp(prepared, replace(config, search="exhaustive"), say, t0, times, "gcs-ocp-exhaustive")


def _plan_gcs_ocp_paper(prepared, config, say, t0, times) -> PlanResult:
    return _plan_gcs_ocp(prepared, replace(config, search="exhaustive", transcription="paper"), say, t0, times,
                         "gcs-ocp-paper")


#: The methods: BL1, GCS-OCP (Algorithm 1 per ``PlanConfig.search``), D-OCP, and two protocols of
#: GCS-OCP run once for Table III: the paper's exhaustive Algorithm 1 with our transcription, and the
#: paper's transcription (the ablation of chapter 6).
METHODS: dict[str, Callable[..., PlanResult]] = {"bl1": _plan_bl1, "gcs-ocp": _plan_gcs_ocp, "d-ocp": _plan_d_ocp,
                                                 "gcs-ocp-exhaustive": _plan_gcs_ocp_exhaustive,
                                                 "gcs-ocp-paper": _plan_gcs_ocp_paper}
