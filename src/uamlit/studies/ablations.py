"""The experiments of chapter 4 on the book's flight (origin 5, the Bronx, to JFK at 136 m), as result
tables (``uamlit results`` writes them to ``data/results/``; the chapter reads them):

* :func:`search_table`: Algorithm 1 bound-driven against the paper's exhaustive loop (every candidate at
  every N_cr: 25 solves);
* :func:`short_routes_table`: the gap to the lower bound on short straight routes in a cross and a tail
  wind (where the bound is loose);
* :func:`bounds_between_table`: the bounds imposed at the solver's points only, or at every instant;
* :func:`schemes_table`: forward Euler, the trapezoidal rule and Hermite-Simpson on the same candidate;
* :func:`allocation_table`: the paper's equal node split with one shared step against free segment
  durations;
* :func:`end_blocks_table`: the refined ends of the cruise and of the vertical phases.

Each solve is verified as flown (:meth:`uamlit.pipeline.Prepared.verify`). They run on the candidate that
the bound-driven search chose, at N_cr = 40 (the end blocks at the chosen solve's N_cr).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import pandas as pd

from uamlit.data.scenarios import Scenario, table3_scenarios
from uamlit.pipeline import PlanConfig, PlanResult, Prepared, ocp_problem, plan, trajectory_stage
from uamlit.trajectory import ocp
from uamlit.trajectory.bounds import vertical_phase_bounds_s
from uamlit.trajectory.algorithm1 import n_cruise_of_label

__all__ = ["BookFlight", "allocation_table", "book_flight", "book_flight_studies", "bounds_between_table",
           "end_blocks_table", "schemes_table", "search_table", "short_routes_table"]


def book_scenario() -> Scenario:
    """The book's flight: Table III's origin 5 at 136 m (the paper's Fig. 3 example)."""
    return next(s for s in table3_scenarios() if s.origin_id == "5" and s.altitude_m == 136.0)


@dataclass(frozen=True, eq=False)
class BookFlight:
    """The book's flight planned by GCS-OCP (bound-driven), with the candidate and N_cr it chose."""

    prepared: Prepared
    result: PlanResult

    @property
    def sequence(self) -> list:
        """The chosen candidate's regions, in flight order."""
        regs = {r.id: r for r in self.result.decomposition.regions}
        return [regs[i] for i in self.result.chosen_candidate.region_ids]

    @property
    def path(self) -> np.ndarray:
        return self.result.chosen_candidate.path

    @property
    def n_cruise(self) -> int:
        """The N_cr of the chosen solve."""
        return n_cruise_of_label(self.result.ocp.best_label)


def book_flight(buildings, scenario: Scenario | None = None) -> BookFlight:
    """Plan ``scenario`` (default the book's flight) with GCS-OCP, as chapter 4 does."""
    result = plan(scenario or book_scenario(), buildings, "gcs-ocp")
    return BookFlight(result.prepared, result)


def search_table(flight: BookFlight) -> pd.DataFrame:
    """Algorithm 1 bound-driven (the flight's own search) against the paper's exhaustive loop on the same
    regions and candidates: flight time, solves, the solve kept, why the search stopped, the gap to the
    lower bound and the OCP stage's run time."""
    r = flight.result
    full = trajectory_stage(flight.prepared, r.decomposition, r.gcs, PlanConfig(search="exhaustive"))
    return pd.DataFrame([
        {"search": name, "flight_time_s": x.flight_time_s, "solves": len(x.ocp.records),
         "best solve": x.ocp.best_label, "stopped": x.stop_reason, "gap_pct": x.summary()["gap_pct"],
         "ocp_s": x.stage_times_s["ocp"]}
        for name, x in (("bound-driven", r), ("exhaustive", full))])


def short_routes_table(distances_m=(600.0, 1500.0, 5000.0), wind_ms: float = 5.15,
                       altitude_m: float = 150.0, n_cruise: int = 40) -> pd.DataFrame:
    """Straight routes from a hover at 10 m to one at 5 m, cruising at ``altitude_m`` in a free box, with a
    cross and a tail wind of ``wind_ms``: the flight time against the lower bound and the gap (%).
    ``n_cruise`` is Algorithm 1's first N_cr (40): at 20 the 1500 m tail-wind route converged in 12
    iterations to a local solution of 371.5 s (52.6 % above its bound), where N_cr = 30 or 40, or the
    initial guess at half of V_l,max, give 249.2-249.4 s."""
    from uamlit.decomposition.regions import Region
    from uamlit.params import Wind
    from uamlit.trajectory.bounds import lower_bound

    rows = []
    for d in distances_m:
        for wind_name, w in (("cross wind", Wind(0.0, wind_ms)), ("tail wind", Wind(wind_ms, 0.0))):
            pr = ocp.OcpProblem((0.0, 0.0), (d, 0.0), 10.0, 5.0, altitude_m, wind=w)
            box = Region.box(0, -300.0, d + 300.0, -300.0, 300.0)
            r = ocp.solve_gcs_ocp(pr, [box], np.array([(0.0, 0.0), (d, 0.0)]), n_cruise)
            lbt = lower_bound(pr, d).total_s
            rows.append({"distance_m": d, "wind": wind_name, "flight_time_s": r.flight_time_s,
                         "bound_s": lbt, "gap_pct": 100 * (r.flight_time_s / lbt - 1)})
    return pd.DataFrame(rows)


def _solve(flight: BookFlight, n_cruise: int, options: "ocp.OcpOptions") -> "ocp.OcpResult":
    return ocp.solve_gcs_ocp(ocp_problem(flight.prepared), flight.sequence, flight.path, n_cruise, options)


def bounds_between_table(flight: BookFlight, n_cruise: int = 40) -> pd.DataFrame:
    """The chosen candidate with the bounds at the solver's points only and at every instant (the
    default): flight time, verified, and the largest violation of each bound between the points."""
    rows = []
    for name, o in {"bounds at the points only": ocp.OcpOptions(transcription=ocp.TranscriptionOptions(continuous_bounds=False)),
                    "uamlit default": ocp.OcpOptions()}.items():
        r = _solve(flight, n_cruise, o)
        vr = flight.prepared.verify(r.trajectory)
        between = {b.name.removesuffix("_between_points"): b.max_violation
                   for b in vr.bounds if "between" in b.name}
        rows.append({"transcription": name, "flight_time_s": r.flight_time_s, "verified": vr.passed, **between})
    return pd.DataFrame(rows)


def schemes_table(flight: BookFlight, n_cruise: int = 40) -> pd.DataFrame:
    """The chosen candidate transcribed by forward Euler (the paper's), the trapezoidal rule and
    Hermite-Simpson (the default): status, flight time, NLP size and iterations, the re-simulation's
    drift and frame error, and the IPOPT time."""
    rows = []
    for scheme in ("euler", "trapezoid", "hermite-simpson"):
        r = _solve(flight, n_cruise, ocp.OcpOptions(transcription=ocp.TranscriptionOptions(scheme=scheme)))
        vv = flight.prepared.verify(r.trajectory) if r.trajectory is not None else None
        rec = r.records[-1]
        rows.append({"scheme": scheme, "status": r.status, "flight_time_s": r.flight_time_s,
                     "variables": rec.n_variables, "iterations": rec.iterations,
                     "integration_drift_m": vv.integration_drift_m if vv else None,
                     "frame_error_m": vv.frame_error_m if vv else None,
                     "alt_drift_m": vv.max_alt_drift_m if vv else None, "ipopt_s": rec.ipopt_time_s})
    return pd.DataFrame(rows)


def allocation_table(flight: BookFlight, n_cruise: int = 40) -> pd.DataFrame:
    """The paper's node allocation (equal nodes per region, one shared step) against uamlit's (free
    segment durations, nodes in proportion to the guess's time per segment): status, flight time and
    IPOPT iterations."""
    rows = []
    for name, o in {"paper: equal nodes, one step": ocp.OcpOptions(transcription=ocp.TranscriptionOptions(
                        node_allocation="equal", segment_durations="shared")),
                    "uamlit default": ocp.OcpOptions()}.items():
        r = _solve(flight, n_cruise, o)
        rows.append({"allocation": name, "status": r.status, "flight_time_s": r.flight_time_s,
                     "iterations": r.records[-1].iterations})
    return pd.DataFrame(rows)


def end_blocks_table(flight: BookFlight) -> pd.DataFrame:
    """The chosen candidate at the chosen N_cr with the earlier and the default refinement of the ends:
    flight time, the vertical phases against their rest-to-rest bounds, the drift and the verdict."""
    s, p = flight.prepared.scenario, flight.prepared.params
    b_as, b_de = vertical_phase_bounds_s(s.origin_elev_m, s.dest_elev_m, s.altitude_m, p.limits)
    rows = []
    for name, o in {"10 x 3 s end blocks, 10 equal vertical steps (before)":
                    ocp.OcpOptions(transcription=ocp.TranscriptionOptions(
                        end_refinement=10, end_step_max_s=3.0, vertical_end_refinement=0)),
                    "20 x 1 s end blocks": ocp.OcpOptions(transcription=ocp.TranscriptionOptions(end_refinement=20)),
                    "uamlit default (30 x 1 s, 2 short vertical steps at each end)": ocp.OcpOptions()}.items():
        r = _solve(flight, flight.n_cruise, o)
        tr = r.trajectory
        t_as = tr.t_s[tr.phase == "cruise"][0] - tr.t_s[0]
        t_de = tr.t_s[-1] - tr.t_s[tr.phase == "descent"][0]
        vr = flight.prepared.verify(tr)
        rows.append({"transcription": name, "flight_time_s": r.flight_time_s,
                     "ascent_s": t_as, "ascent / bound": t_as / b_as,
                     "descent_s": t_de, "descent / bound": t_de / b_de,
                     "integration_drift_m": vr.integration_drift_m, "verified": vr.passed})
    return pd.DataFrame(rows)


def book_flight_studies(buildings, progress: Callable[[str], None] | None = None) -> dict[str, pd.DataFrame]:
    """Every table of this module, by its name in ``data/results/``."""
    say = progress or (lambda _m: None)
    flight = book_flight(buildings)
    say(f"book's flight: {flight.result.status}, {flight.result.flight_time_s:.1f} s")
    tables = {}
    for name, make in (("search", lambda: search_table(flight)), ("short_routes", short_routes_table),
                       ("bounds_between", lambda: bounds_between_table(flight)),
                       ("schemes", lambda: schemes_table(flight)), ("allocation", lambda: allocation_table(flight)),
                       ("end_blocks", lambda: end_blocks_table(flight))):
        tables[name] = make()
        say(f"chapter 4 study {name}: {len(tables[name])} rows")
    return tables
