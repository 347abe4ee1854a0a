"""Algorithm 1, bound-driven (uamlit.trajectory.algorithm1): the stopping rule and agreement with the exhaustive loop."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from uamlit.trajectory.algorithm1 import (GUARDED, MIDPOINT, SearchOptions, candidate_bounds_s, certified, n_cruise_of_label,
                                          next_candidate_can_improve, run_bound_driven, solve_guarded_on_demand)
from uamlit.trajectory.bounds import lower_bound, lower_bound_s, phase_energy_bound
from uamlit.trajectory.ocp import OcpOptions, solve_gcs_ocp
from uamlit.planning.gcs import segment_time

from test_ocp import PATH, PROBLEM, REGIONS, UNGUARDED


@dataclass(frozen=True)
class Cand:
    region_ids: tuple[int, ...]
    path: np.ndarray
    time_s: float


def _restriction_time(path: np.ndarray) -> float:
    return float(np.sum(segment_time(np.diff(path, axis=0), np.asarray(PROBLEM.wind.vector),
                                     PROBLEM.limits.max_horizontal_speed_ms)))


CAND = Cand(tuple(int(r.id) for r in REGIONS), PATH, _restriction_time(PATH))


def test_stopping_rule() -> None:
    assert certified(101.0, 100.0, 0.01) and not certified(101.5, 100.0, 0.01)
    # a candidate whose bound is more than the tolerance below the incumbent may still improve it
    assert next_candidate_can_improve(95.0, 100.0, 0.01)
    assert not next_candidate_can_improve(99.5, 100.0, 0.01)


def test_candidate_bound_is_below_its_solve() -> None:
    (b,) = candidate_bounds_s(PROBLEM, [CAND])
    r = solve_gcs_ocp(PROBLEM, REGIONS, PATH, 40, UNGUARDED)
    assert lower_bound_s(PROBLEM, PROBLEM.distance_m) <= b <= r.flight_time_s


def test_stops_on_a_certified_incumbent() -> None:
    # a bound just below the solve certifies the first verified solve: one solve (without the guard, which
    # comes on demand), two candidates untried
    t = solve_gcs_ocp(PROBLEM, REGIONS, PATH, 40, UNGUARDED).flight_time_s
    sr = run_bound_driven(PROBLEM, REGIONS, [CAND, CAND, CAND], t * 0.999, (20, 40, 60))
    assert sr.stop_reason == "certified" and len(sr.ocp.records) == 1
    assert sr.ocp.records[0].n_cruise == 40 and sr.ocp.flight_time_s == pytest.approx(t)


@pytest.mark.slow
def test_continues_while_a_candidate_bound_is_lower_and_stops_on_bounds() -> None:
    # uncertifiable (a bound of 1 s): with a tight tolerance the second candidate's bound is still below
    # the incumbent, so it is solved; with a loose one it cannot beat the incumbent by the tolerance
    proven = SearchOptions(tolerance=1e-6, calibrated_stop=False)
    tight = run_bound_driven(PROBLEM, REGIONS, [CAND, CAND], 1.0, (40,), search=proven)
    assert tight.stop_reason == "exhausted" and len(tight.ocp.records) == 2
    loose = run_bound_driven(PROBLEM, REGIONS, [CAND, CAND], 1.0, (40,), search=SearchOptions(tolerance=0.5))
    assert loose.stop_reason == "bounds" and len(loose.ocp.records) == 1


@pytest.mark.slow
def test_calibrated_stop_keeps_the_first_verified_candidate_near_its_own_bound() -> None:
    """Uncertifiable (a global bound of 1 s): the second candidate's bound equals the first's, so if
    candidates' flights exceed their bounds by the incumbent's ratio it cannot beat the incumbent: one
    solve, stop ``calibrated`` (and no refinement, which cannot reach the certificate). An incumbent
    further above its own bound than ``calibrated_ratio_max`` does not stop the search."""
    sr = run_bound_driven(PROBLEM, REGIONS, [CAND, CAND], 1.0, (40, 60), search=SearchOptions(tolerance=1e-6))
    assert sr.stop_reason == "calibrated" and [r.label for r in sr.ocp.records] == ["cand0/N40"]
    (b,) = candidate_bounds_s(PROBLEM, [CAND])
    assert sr.ocp.flight_time_s <= SearchOptions().calibrated_ratio_max * b
    strict = SearchOptions(tolerance=1e-6, calibrated_ratio_max=1.0)
    go_on = run_bound_driven(PROBLEM, REGIONS, [CAND, CAND], 1.0, (40,), search=strict)
    assert go_on.stop_reason == "exhausted" and len(go_on.ocp.records) == 2


@pytest.mark.slow
def test_refinement_only_within_reach_of_the_certificate() -> None:
    """A verified solve far above the bound is not refined; one just above the certificate is."""
    t = solve_gcs_ocp(PROBLEM, REGIONS, PATH, 40).flight_time_s
    far = run_bound_driven(PROBLEM, REGIONS, [CAND], t / 1.05, (40, 60))
    assert [r.label for r in far.ocp.records] == ["cand0/N40"] and far.stop_reason == "exhausted"
    near = run_bound_driven(PROBLEM, REGIONS, [CAND], t / 1.015, (40, 60))
    assert [r.label for r in near.ocp.records] == ["cand0/N40", "cand0/N60"]


@pytest.mark.slow
def test_energy_objective_is_certified_by_the_energy_bound() -> None:
    """With the energy objective a bound within ``energy_tolerance`` of the first verified solve certifies
    it (one solve, the other candidates untried); a bound too low falls back to the near-ties rule."""
    energy = OcpOptions(objective="energy")
    e = float(solve_gcs_ocp(PROBLEM, REGIONS, PATH, 40, energy).trajectory.energy_MJ[-1])
    sr = run_bound_driven(PROBLEM, REGIONS, [CAND, CAND, CAND], 1.0, (40, 60), energy,
                          energy_lower_bound_mj=e / 1.04)
    assert sr.stop_reason == "certified" and len(sr.ocp.records) == 1
    assert sr.energy_lower_bound_mj == pytest.approx(e / 1.04)
    assert SearchOptions().energy_tolerance == 0.05
    low = run_bound_driven(PROBLEM, REGIONS, [CAND, CAND], 1.0, (40,), energy, energy_lower_bound_mj=e / 1.2)
    assert low.stop_reason == "near-ties" and len(low.ocp.records) == 2
    # the real bound of the dog-leg is below its minimum-energy flight and certifies it
    path_m = float(np.sum(np.linalg.norm(np.diff(PATH, axis=0), axis=1)))
    e_lb = phase_energy_bound(PROBLEM, lower_bound(PROBLEM, PROBLEM.distance_m, path_m / 50.4)).total_mj
    assert e_lb <= e <= 1.05 * e_lb
    # the time objective ignores the energy bound
    t = run_bound_driven(PROBLEM, REGIONS, [CAND], 1.0, (40,), energy_lower_bound_mj=1e9)
    assert t.stop_reason == "exhausted"


@pytest.mark.slow
def test_a_locally_infeasible_candidate_is_not_refined() -> None:
    """Two regions overlapping in a 3 m strip, which the 2 m margin empties: IPOPT finds the NLP locally
    infeasible, and the search moves to the next candidate instead of the finer N_cr (unless asked)."""
    from test_ocp import _E, _N, box

    thin = [box(10, _E - 200, _E + 1501.5, _N - 200, _N + 200), box(11, _E + 1498.5, _E + 1700, _N - 200, _N + 1700),
            REGIONS[2]]
    cand = Cand(tuple(int(r.id) for r in thin), PATH, CAND.time_s)
    sr = run_bound_driven(PROBLEM, thin, [cand], 1.0, (40, 60))
    assert [(r.label, r.status) for r in sr.ocp.records] == [("cand0/N40", "Infeasible_Problem_Detected")]
    both = run_bound_driven(PROBLEM, thin, [cand], 1.0, (40, 60), search=SearchOptions(refine_infeasible=True))
    assert [r.label for r in both.ocp.records] == ["cand0/N40", "cand0/N60"]


def test_unverified_solves_move_to_the_next_n_cr() -> None:
    # an acceptance test that rejects N_cr = 40 makes the search refine to 60: without the guard on demand,
    # one solve per N_cr with the options given (here unguarded, to be quick); on demand, N_cr = 40 is solved
    # again with the guards first (and rejected)
    def accept(tr):
        return len(tr.t_s) > 2 * (40 + 60) + 60

    always = run_bound_driven(PROBLEM, REGIONS, [CAND], 1.0, (40, 60), UNGUARDED, accept=accept,
                              search=SearchOptions(guard_on_demand=False))
    assert [r.label for r in always.ocp.records] == ["cand0/N40", "cand0/N60"]
    assert always.ocp.best_label == "cand0/N60"
    sr = run_bound_driven(PROBLEM, REGIONS, [CAND], 1.0, (40, 60), accept=accept)
    assert [r.label for r in sr.ocp.records] == ["cand0/N40", "cand0/N40" + GUARDED, "cand0/N40" + MIDPOINT, "cand0/N60"]
    assert sr.ocp.best_label == "cand0/N60" and n_cruise_of_label(sr.ocp.best_label) == 60


def test_the_search_stops_at_its_solve_budget() -> None:
    """A rejecting acceptance test (every N_cr and guard rung fails) would try every solve; the budget stops
    the search after the ladder that reaches it (3 solves at N_cr = 40, budget 2: N_cr = 60 and the second
    candidate untried), with reason ``budget`` and the least-time rejected flight reported (a count, the same
    on any machine)."""
    sr = run_bound_driven(PROBLEM, REGIONS, [CAND, CAND], 1.0, (40, 60), accept=lambda tr: False,
                          search=SearchOptions(max_solves=2))
    assert [r.label for r in sr.ocp.records] == ["cand0/N40", "cand0/N40" + GUARDED, "cand0/N40" + MIDPOINT]
    assert sr.stop_reason == "budget" and sr.ocp.status == "rejected"
    free = run_bound_driven(PROBLEM, REGIONS, [CAND], 1.0, (40,), accept=lambda tr: False,
                            search=SearchOptions(max_solves=None))
    assert len(free.ocp.records) == 3 and free.stop_reason == "exhausted"     # without one: every solve


def test_label_gives_the_n_cruise() -> None:
    assert n_cruise_of_label("cand0/N40") == 40 and n_cruise_of_label("cand12/N100" + GUARDED) == 100
    assert n_cruise_of_label("cand1/N60" + MIDPOINT) == 60 and n_cruise_of_label("cand0/N40/polished/guarded") == 40


def test_guard_on_demand_keeps_a_verified_first_solve_and_repairs_a_rejected_one() -> None:
    """The first solve has no heading guard (the same flight as a solve with ``heading_error_tol_rad``
    inf); a flight that passes the acceptance test is kept alone. One that fails it is solved again with
    the heading guard (more rows), started from it, and that solve is the answer if it passes; if it
    fails too, with the midpoint guard as well (more rows again)."""
    opts, free = OcpOptions(), UNGUARDED
    kept = solve_guarded_on_demand(PROBLEM, REGIONS, PATH, 40, opts, "cand0/N40", lambda tr: True)
    assert [r.records[0].label for r in kept] == ["cand0/N40"]
    assert kept[0].flight_time_s == solve_gcs_ocp(PROBLEM, REGIONS, PATH, 40, free).flight_time_s
    seen: list[int] = []

    def second_only(tr) -> bool:
        seen.append(len(tr.t_s))
        return len(seen) > 1

    sr = run_bound_driven(PROBLEM, REGIONS, [CAND], 1.0, (40,), opts, accept=second_only)
    first, repaired = sr.ocp.records
    assert (first.label, repaired.label) == ("cand0/N40", "cand0/N40" + GUARDED) and len(seen) == 2
    assert repaired.n_constraints > first.n_constraints and repaired.n_variables == first.n_variables
    assert sr.ocp.status == "ok" and sr.ocp.best_label == "cand0/N40" + GUARDED
    third: list[int] = []
    ladder = solve_guarded_on_demand(PROBLEM, REGIONS, PATH, 40, opts, "c", lambda tr: third.append(1) or len(third) > 2)
    assert [r.records[0].label for r in ladder] == ["c", "c" + GUARDED, "c" + MIDPOINT] and ladder[-1].ok
    assert ladder[2].records[0].n_constraints > ladder[1].records[0].n_constraints
    # the guard off (heading_error_tol_rad inf): nothing to repair, one solve as asked
    alone = solve_guarded_on_demand(PROBLEM, REGIONS, PATH, 40, free, "c", lambda tr: False)
    assert [r.records[0].label for r in alone] == ["c"]


@pytest.mark.slow
@pytest.mark.parametrize("row", ["1/136", "2/165"])
def test_bound_driven_matches_exhaustive_on_real_rows(buildings, row) -> None:
    """On two real rows the bound-driven answer is within 0.1 % of the exhaustive loop's with a fraction
    of the solves (measured: 0.029 % slower and 0.0005 % faster, 1 solve against 25: the bound-driven
    search's first solve has no heading guard, so it may beat every guarded solve of the loop)."""
    from uamlit.pipeline import plan
    from uamlit.data.scenarios import table3_scenarios

    sc = next(s for s in table3_scenarios() if f"{s.origin_id}/{int(s.altitude_m)}" == row)
    fast, full = plan(sc, buildings, "gcs-ocp"), plan(sc, buildings, "gcs-ocp-exhaustive")
    assert fast.status == full.status == "ok"
    assert fast.stop_reason == "certified" and full.stop_reason == "all"
    assert abs(fast.flight_time_s / full.flight_time_s - 1.0) <= 0.001
    assert len(fast.ocp.records) < len(full.ocp.records) == 25
    assert fast.summary()["gap_pct"] <= 1.0


@pytest.mark.slow
def test_a_solve_far_above_the_certificate_is_polished_only_when_asked() -> None:
    """With ``polish_tol`` a verified solve more than ``refine_reach`` above the certificate is solved again
    to that tolerance (``/polished``) and the better flight kept; a certified first solve is not."""
    from uamlit.trajectory.algorithm1 import POLISHED

    t = solve_gcs_ocp(PROBLEM, REGIONS, PATH, 40).flight_time_s
    polish = SearchOptions(polish_tol=1e-6)
    far = run_bound_driven(PROBLEM, REGIONS, [CAND], t / 1.05, (40, 60), search=polish)
    assert [r.label for r in far.ocp.records] == ["cand0/N40", "cand0/N40" + POLISHED]
    assert far.ocp.flight_time_s <= t and far.ocp.records[1].converged
    near = run_bound_driven(PROBLEM, REGIONS, [CAND], t * 0.999, (40, 60), search=polish)
    assert [r.label for r in near.ocp.records] == ["cand0/N40"] and near.stop_reason == "certified"


@pytest.mark.slow
@pytest.mark.realdata
def test_polishing_certifies_a_flight_ipopt_stopped_early(buildings_path) -> None:
    """LaGuardia to JFK at 450 m (the committed atlas's largest gap, one free region): at the paper's
    tolerance IPOPT declares convergence 80 % above the bound; polished to 1e-6 the flight is certified."""
    from uamlit.batch import cached_buildings
    from uamlit.data.vertiports import DEFAULT_VERTIPORTS, load_vertiports
    from uamlit.pipeline import plan
    from uamlit.studies.atlas import AtlasOptions, atlas_tasks

    task = next(t for t in atlas_tasks(load_vertiports(DEFAULT_VERTIPORTS), (450.0,)) if t.key == "450/laguardia/jfk")
    res = plan(task.scenario(), cached_buildings(buildings_path), "gcs-ocp", AtlasOptions(polish_tol=1e-6).plan_config())
    first, polished = res.ocp.records
    assert first.converged and first.flight_time_s > 1.5 * res.lower_bound_s
    assert polished.label.endswith("/polished") and res.status == "ok" and res.stop_reason == "certified"
    assert certified(res.flight_time_s, res.lower_bound_s, 0.01)


def test_the_polishing_tolerance_is_passed_down_and_checked() -> None:
    from uamlit.cli import build_parser
    from uamlit.pipeline import PlanConfig
    from uamlit.studies.atlas import AtlasOptions

    assert PlanConfig().polish_tol is None and SearchOptions().polish_tol is None
    assert AtlasOptions(polish_tol=1e-6).plan_config().polish_tol == 1e-6
    for bad in (0.0, 1.0, float("nan")):
        with pytest.raises(ValueError, match="polishing tolerance"):
            PlanConfig(polish_tol=bad)
    args = build_parser().parse_args(["atlas", "--vertiports", "v.csv", "--out", "a", "--polish-tol", "1e-6"])
    assert args.polish_tol == 1e-6
