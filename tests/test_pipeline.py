"""The pipeline's promises that no stage test can make alone: a status is a property of the inputs,
not of the machine's load."""

from __future__ import annotations

import multiprocessing as mp
import os

import pytest

from uamlit.data.scenarios import table3_scenarios
from uamlit.pipeline import PLAN_SOLVER, PlanConfig, plan
from uamlit.studies import results


def _spin() -> None:   # pragma: no cover - runs in a child process until terminated
    while True:
        pass


@pytest.mark.slow
@pytest.mark.realdata
def test_a_status_does_not_depend_on_the_machines_load(buildings) -> None:
    """D-OCP on row 3/168, whose status a 120 s wall-time net turned from ``failed_verification`` into
    ``timeout`` on a busier machine, planned while every core is kept busy: the committed status, solves
    and flight time (the 200-iteration budget decides; the 30-minute net is far above the slowest solve)."""
    assert PLAN_SOLVER.max_wall_time_s >= 1800
    s = next(s for s in table3_scenarios() if s.origin_id == "3" and s.altitude_m == 168.0)
    ref = results.read("table3").set_index(["origin", "altitude_m", "method"]).loc[("3", 168.0, "d-ocp")]
    spinners = [mp.Process(target=_spin, daemon=True) for _ in range(os.cpu_count() or 2)]
    for p in spinners:
        p.start()
    try:
        r = plan(s, buildings, "d-ocp")
    finally:
        for p in spinners:
            p.terminate()
    assert (r.status, len(r.ocp.records)) == (ref["status"], ref["n_solves"])
    if r.flight_time_s is not None:
        assert abs(r.flight_time_s - float(ref["flight_time_s"])) <= 1e-3


def test_gcs_ocp_has_its_own_iteration_budget_and_d_ocp_keeps_200() -> None:
    """GCS-OCP's solves get GCS_OCP_MAX_ITERATIONS (400), D-OCP the planning budget (200); None gives
    GCS-OCP the solver's; a budget below 1 or an unknown method is refused."""
    from dataclasses import replace

    from uamlit.pipeline import GCS_OCP_MAX_ITERATIONS, PlanConfig

    c = PlanConfig()
    assert (GCS_OCP_MAX_ITERATIONS, PLAN_SOLVER.max_iterations) == (400, 200)
    assert c.ocp_options().solver.max_iterations == 400
    assert c.ocp_options("d-ocp").solver == PLAN_SOLVER
    assert c.ocp_options().solver == replace(PLAN_SOLVER, max_iterations=400)   # the rest of the solver unchanged
    assert PlanConfig(gcs_max_iterations=None).ocp_options().solver == PLAN_SOLVER
    with pytest.raises(ValueError, match="at least 1"):
        PlanConfig(gcs_max_iterations=0)
    with pytest.raises(ValueError, match="unknown method 'bl1'"):
        c.ocp_options("bl1")


def test_max_iter_on_the_command_line_sets_both_budgets() -> None:
    """``uamlit plan --max-iter N`` gives every solve N; without it each method keeps its default."""
    from uamlit.cli import _config_from_args, build_parser

    base = ["plan", "--origin", "40.825,-73.92", "--altitude", "136", "--out", "unused"]
    default = _config_from_args(build_parser().parse_args(base))
    assert (default.ocp_options().solver.max_iterations, default.ocp_options("d-ocp").solver.max_iterations) == (400, 200)
    given = _config_from_args(build_parser().parse_args([*base, "--max-iter", "150"]))
    assert (given.ocp_options().solver.max_iterations, given.ocp_options("d-ocp").solver.max_iterations) == (150, 150)


@pytest.mark.slow
@pytest.mark.realdata
def test_a_tower_side_route_needing_more_than_200_iterations_flies(buildings) -> None:
    """Midtown (c) of the dense routes (issue 21): its first candidate converges in more than 200
    iterations, so at a 200-iteration budget every solve stopped at the limit (20 solves, ``dnc``); with
    GCS-OCP's budget it flies, verified, from its first solve (with the heading guard on every solve, as
    then; on demand, the default, it flies too)."""
    from uamlit.studies.dense import dense_scenarios

    s = next(s for s in dense_scenarios(buildings) if s.name == "Midtown (c)")
    r = plan(s, buildings, "gcs-ocp", PlanConfig(guard_on_demand=False))
    assert r.status == "ok" and len(r.ocp.records) == 1
    assert 200 < r.ocp.records[0].iterations <= 400
    assert plan(s, buildings, "gcs-ocp").status == "ok"
