"""Golden values: the NLP size and the flight time of a small fixed GCS-OCP solve and of one real row,
pinned (sizes exactly, times within 0.1 %) as openap-top's golden test pins its objective. A change of
these numbers is a change of behaviour: intended ones update them in the same commit, with the reason."""

from __future__ import annotations

import pytest

from uamlit.trajectory.ocp import solve_gcs_ocp

from test_ocp import PATH, PROBLEM, REGIONS

#: The dog-leg of tests/test_ocp.py at N_cr = 20 (three boxes, 5.6 km).
SMALL = dict(n_variables=2508, n_constraints=5172, flight_time_s=344.268)
#: Table III row origin 1 at 163 m, bound-driven GCS-OCP: the chosen solve and the bound.
ROW = dict(best="cand0/N40", n_variables=3026, n_constraints=6308, flight_time_s=555.611, lower_bound_s=555.404)


def test_golden_small_solve() -> None:
    r = solve_gcs_ocp(PROBLEM, REGIONS, PATH, 20)
    rec = r.records[0]
    assert (rec.n_variables, rec.n_constraints) == (SMALL["n_variables"], SMALL["n_constraints"])
    assert r.flight_time_s == pytest.approx(SMALL["flight_time_s"], rel=1e-3)


def test_golden_real_row(buildings) -> None:
    from uamlit.pipeline import plan
    from uamlit.data.scenarios import table3_scenarios

    sc = next(s for s in table3_scenarios() if s.origin_id == "1" and s.altitude_m == 163.0)
    r = plan(sc, buildings, "gcs-ocp")
    best = next(x for x in r.ocp.records if x.label == r.ocp.best_label)
    assert r.status == "ok" and r.ocp.best_label == ROW["best"]
    assert (best.n_variables, best.n_constraints) == (ROW["n_variables"], ROW["n_constraints"])
    assert r.flight_time_s == pytest.approx(ROW["flight_time_s"], rel=1e-3)
    assert r.lower_bound_s == pytest.approx(ROW["lower_bound_s"], rel=1e-3)
