"""Golden values: the NLP size and the flight time of a small fixed GCS-OCP solve and of one real row,
pinned (sizes exactly, times within 0.1 %) as openap-top's golden test pins its objective. A change of
these numbers is a change of behaviour: intended ones update them in the same commit, with the reason."""

from __future__ import annotations

import pytest

#: The dog-leg of tests/test_ocp.py at N_cr = 20 (three boxes, 5.6 km; the fixture ``dogleg_n20`` of conftest).
#: (2724 variables, 5874 constraints since the thrust is continuous at the phase links and the path
#: constraints hold between the points: hull rows with their induced velocity and climb power, the level
#: balance at the quarter points; 2508 / 5172 and 344.268 s before; 5658 constraints and 344.836 s since
#: the acceleration and power rows left the midpoints, where they repeated the hull rows: 5874 and 344.863 s;
#: 5498 and 344.540 s since the cruise flies the level thrust between its points and has no level band.)
SMALL = dict(n_variables=2724, n_constraints=5498, flight_time_s=344.540)
#: Table III row origin 1 at 163 m, bound-driven GCS-OCP: the chosen solve and the bound.
#: (3282 / 7150 and 555.788 s since the thrust link and the path constraints between the points; 3026 / 6308
#: and 555.611 s before; the bound, 555.276 s, did not change; 6894 constraints and 555.761 s since the
#: midpoints lost their acceleration and power rows: 7150 and 555.788 s; 6694 and 556.589 s since the
#: cruise flies the level thrust between its points and has no level band; 6654 and 555.778 s since the
#: bound-driven search solves without the heading guard first and keeps a flight that verifies, as this
#: one does: the 40 heading-guard rows are gone, and the flight, no longer bent by them, is 0.8 s faster.)
ROW = dict(best="cand0/N40", n_variables=3282, n_constraints=6654, flight_time_s=555.778, lower_bound_s=555.276)


def test_golden_small_solve(dogleg_n20) -> None:
    r = dogleg_n20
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
