"""The pipeline's promises that no stage test can make alone: a status is a property of the inputs,
not of the machine's load."""

from __future__ import annotations

import multiprocessing as mp
import os

import pytest

from uamlit.data.scenarios import table3_scenarios
from uamlit.pipeline import PLAN_SOLVER, plan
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
