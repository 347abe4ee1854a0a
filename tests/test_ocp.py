"""GCS-OCP and D-OCP solves on synthetic regions and circles (small N_cr to stay fast)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pytest
import shapely

from uamlit.trajectory.bounds import lower_bound_s
from uamlit.data.geo import to_planar
from uamlit.trajectory.ocp import (CircleOptions, GuardOptions, OcpOptions, OcpProblem, Trajectory, TranscriptionOptions,
                                   circles_from_polygons, run_d_ocp, run_gcs_ocp,
                                   solve_d_ocp, solve_gcs_ocp, time_parametrise)
from uamlit.params import SolverOptions, Wind
from uamlit.decomposition.regions import Region
from uamlit.data.geo import true_wind
from uamlit.data.obstacles import FootprintSet
from uamlit.trajectory.verify import verify as _verify_true


def verify(traj, obstacles, vehicle, limits, wind_grid):
    """Verification of a test trajectory: the problems here are posed in grid axes (their wind is a grid
    wind) and their obstacles are already the buffered planforms (so a zero lateral buffer)."""
    c = traj.cruise_xy()
    return _verify_true(traj, FootprintSet.from_polygons(obstacles, lateral_buffer_m=0.0), vehicle, limits,
                        true_wind(wind_grid, c[0], c[-1]))

_E, _N = (float(v) for v in to_planar(40.70, -73.95))   # somewhere in Brooklyn, EPSG:32118


box = Region.box


# Three boxes forcing a dog-leg around two buildings.
REGIONS = [box(10, _E - 200, _E + 1700, _N - 200, _N + 200), box(11, _E + 1300, _E + 1700, _N - 200, _N + 1700),
           box(12, _E + 1300, _E + 5200, _N + 1300, _N + 1700)]
PATH = np.array([[_E, _N], [_E + 1500, _N], [_E + 1500, _N + 1500], [_E + 5000, _N + 1500]])
OBSTACLES = [shapely.box(_E + 500, _N + 300, _E + 1200, _N + 2000), shapely.box(_E + 1800, _N - 500, _E + 6000, _N + 1200)]
PROBLEM = OcpProblem(tuple(PATH[0]), tuple(PATH[-1]), 10.0, 5.0, 150.0)

# The OCP without the heading guard: the first solve of each candidate in the search (the guard comes on
# demand), 35 IPOPT iterations and about 1.5 s on the dog-leg at N_cr = 40 where the guarded solve takes 206
# and 15 s. The tests whose claim does not involve the guard use it.
UNGUARDED = OcpOptions(guards=GuardOptions(heading_error_tol_rad=np.inf))

# A short L (1 km east, then 1 km north, through two boxes) for the tests whose claim does not depend on
# the route (the phase protocol's hold): a solve takes 2-4 s where the dog-leg's take 5-16 s.
L_REGIONS = [box(30, _E - 200, _E + 1200, _N - 200, _N + 200), box(31, _E + 800, _E + 1200, _N - 200, _N + 1200)]
L_PATH = np.array([[_E, _N], [_E + 1000, _N], [_E + 1000, _N + 1000]])
L_PROBLEM = OcpProblem(tuple(L_PATH[0]), tuple(L_PATH[-1]), 10.0, 5.0, 150.0)


@dataclass(frozen=True)
class FakeCandidate:
    region_ids: tuple[int, ...]
    path: np.ndarray


@pytest.fixture(scope="module")
def dogleg(dogleg_n20):
    return dogleg_n20


def _pieces_inside(traj: Trajectory, regions: list[Region]) -> bool:
    """Every straight piece between consecutive cruise points lies in one region (both ends in it)."""
    xy = traj.cruise_xy()
    inside = np.array([[bool(r.contains(p, tol_m=1e-2)) for r in regions] for p in xy])
    return bool(np.all(np.any(inside[:-1] & inside[1:], axis=1)))


def test_gcs_ocp_dogleg_converges_inside_regions(dogleg) -> None:
    assert dogleg.ok and dogleg.trajectory is not None
    rec = dogleg.records[0]
    assert rec.converged and rec.iterations > 0 and rec.ipopt_time_s > 0
    assert rec.n_variables > 0 and rec.n_constraints > 0
    assert rec.n_cruise == 20 and rec.n_cruise_intervals == 20 + 2 * OcpOptions().transcription.end_refinement
    traj = dogleg.trajectory
    assert _pieces_inside(traj, REGIONS)
    assert traj.flight_time_s == pytest.approx(dogleg.flight_time_s)
    assert traj.alt_m[0] == pytest.approx(10.0) and traj.alt_m[-1] == pytest.approx(5.0)
    assert traj.airspeed_v_ms[0] == pytest.approx(0.0) and traj.airspeed_v_ms[-1] == pytest.approx(0.0)
    assert np.all(np.diff(traj.t_s) > 0)
    assert np.all(np.diff(traj.energy_MJ) >= 0)
    # mesh guard: over every cruise interval (node to node) V_l + 1 m/s changes by at most a factor 2
    s = traj.cruise_slice()
    v = traj.airspeed_h_ms[s][::2] + OcpOptions().guards.airspeed_ratio_offset_ms
    ratio = np.maximum(v[1:] / v[:-1], v[:-1] / v[1:])
    assert ratio.max() <= OcpOptions().guards.max_airspeed_ratio * (1 + 1e-6)
    # end blocks: the first and last end_refinement intervals no longer than end_step_max_s
    e, cap = OcpOptions().transcription.end_refinement, OcpOptions().transcription.end_step_max_s
    t = traj.t_s[s][::2]
    assert np.all(np.diff(t)[:e] <= cap * (1 + 1e-6)) and np.all(np.diff(t)[-e:] <= cap * (1 + 1e-6))


def test_gcs_ocp_dogleg_verifies(dogleg) -> None:
    v = verify(dogleg.trajectory, OBSTACLES, PROBLEM.vehicle, PROBLEM.limits, PROBLEM.wind)
    assert v.passed, v.failures
    assert not v.enters_obstacle and v.min_clearance_m > 0
    assert all(b.ok for b in v.bounds)


def test_lower_bound_below_solutions(dogleg) -> None:
    # the shortest obstacle-free path through the boxes is longer than the straight line
    lb = lower_bound_s(PROBLEM, PROBLEM.distance_m)
    assert lb < dogleg.flight_time_s


@pytest.mark.parametrize("scheme", ["euler", "trapezoid"])
def test_other_schemes_converge(scheme: str) -> None:
    r = solve_gcs_ocp(PROBLEM, REGIONS, PATH, 20, OcpOptions(transcription=TranscriptionOptions(scheme=scheme)))
    assert r.ok
    assert _pieces_inside(r.trajectory, REGIONS)
    assert lower_bound_s(PROBLEM, PROBLEM.distance_m) < r.flight_time_s


def test_free_durations_not_slower_than_paper_allocation() -> None:
    paper = OcpOptions(transcription=TranscriptionOptions(node_allocation="equal", segment_durations="shared", end_refinement=0))
    free = OcpOptions(transcription=TranscriptionOptions(node_allocation="equal", segment_durations="free", end_refinement=0))
    rp = solve_gcs_ocp(PROBLEM, REGIONS, PATH, 20, paper)
    rf = solve_gcs_ocp(PROBLEM, REGIONS, PATH, 20, free)
    assert rp.ok and rf.ok
    # free per-segment durations contain the shared-step solutions: never (meaningfully) slower
    assert rf.flight_time_s <= rp.flight_time_s + 1.0


def test_real_scale_straight_run() -> None:
    goal = (_E + 16000.0, _N + 12000.0)   # 20 km
    prob = OcpProblem((_E, _N), goal, 10.0, 5.0, 150.0)
    reg = box(0, _E - 500, goal[0] + 500, _N - 500, goal[1] + 500)
    path = np.array([prob.origin_xy, goal])
    # The paper's Euler scheme: converges, but its controls do not reproduce its states (km of drift).
    euler = solve_gcs_ocp(prob, [reg], path, 20, OcpOptions(transcription=TranscriptionOptions(scheme="euler")))
    assert euler.ok
    ve = verify(euler.trajectory, [], prob.vehicle, prob.limits, prob.wind)
    assert not ve.passed and ve.integration_drift_m > 1000
    # N_cr = 40 resolves the low-speed turn out of the into-wind hover well enough to verify.
    r = solve_gcs_ocp(prob, [reg], path, 40)
    assert r.ok
    lb = lower_bound_s(prob, prob.distance_m)
    assert lb < r.flight_time_s < 1.1 * lb
    v = verify(r.trajectory, [], prob.vehicle, prob.limits, prob.wind)
    assert v.passed, v.failures
    # most of the cruise at the speed limit, energy well inside the battery
    assert np.max(r.trajectory.airspeed_h_ms) == pytest.approx(prob.limits.max_horizontal_speed_ms, rel=1e-2)
    assert r.trajectory.energy_MJ[-1] < 0.2 * prob.vehicle.max_energy_mj


def test_d_ocp_avoids_circles() -> None:
    prob = OcpProblem((_E, _N), (_E + 5000, _N + 1000), 10.0, 5.0, 150.0)
    polys = [shapely.Point(_E + 1500, _N + 300).buffer(150), shapely.box(_E + 2800, _N + 400, _E + 3200, _N + 900),
             shapely.Point(_E + 3800, _N + 900).buffer(100)]
    circles = circles_from_polygons(polys)
    r = solve_d_ocp(prob, circles, 20)
    assert r.ok
    circle_polys = [shapely.Point(c[0], c[1]).buffer(c[2] * (1 - 1e-4), 256) for c in circles]
    v = verify(r.trajectory, polys, prob.vehicle, prob.limits, prob.wind)
    assert v.passed, v.failures
    vc = verify(r.trajectory, circle_polys, prob.vehicle, prob.limits, prob.wind)
    assert not vc.enters_obstacle
    # the straight line would hit the first circle, so the detour costs time over the bound
    assert lower_bound_s(prob, prob.distance_m) < r.flight_time_s


@pytest.mark.slow
def test_run_d_ocp_reports_every_solve() -> None:
    prob = OcpProblem((_E, _N), (_E + 3000, _N), 10.0, 5.0, 150.0)
    circles = np.array([[_E + 1500, _N + 50, 120.0]])
    r = run_d_ocp(prob, circles, n_cruise_set=(24, 20), until_accepted=False)
    assert len(r.records) == 2 and r.ok
    assert [x.n_cruise for x in r.records] == [20, 24]   # increasing N_cr
    assert r.flight_time_s == pytest.approx(min(x.flight_time_s for x in r.records if x.converged))
    assert r.ipopt_time_s == pytest.approx(sum(x.ipopt_time_s for x in r.records))
    # with an acceptance test that rejects the fastest, the other N_cr is chosen
    ra = run_d_ocp(prob, circles, n_cruise_set=(20, 24), accept=lambda tr: tr.flight_time_s > r.flight_time_s + 1e-6,
                   until_accepted=False)
    assert ra.ok and ra.n_rejected == 1 and ra.best_label != r.best_label
    assert sorted(x.accepted for x in ra.records) == [False, True]


def test_run_d_ocp_stops_at_the_first_accepted_n_cr() -> None:
    prob = OcpProblem((_E, _N), (_E + 3000, _N), 10.0, 5.0, 150.0)
    circles = np.array([[_E + 1500, _N + 50, 120.0]])
    tested = []

    def accept(tr):
        tested.append(tr.flight_time_s)
        return len(tested) > 1   # reject the first converged solve, approve the next

    r = run_d_ocp(prob, circles, n_cruise_set=(20, 24, 28), accept=accept)
    assert [x.n_cruise for x in r.records] == [20, 24]   # N_cr = 28 never solved
    assert r.ok and r.n_rejected == 1 and len(tested) == 2   # each trajectory verified once
    assert r.best_label == "d-ocp/N24"


def test_circles_from_polygons() -> None:
    c = circles_from_polygons([shapely.box(0, 0, 2, 2), shapely.box(10, 0, 16, 2)])
    np.testing.assert_allclose(c, [[1, 1, np.sqrt(2)], [13, 1, np.sqrt(10)]])


# a second, longer candidate: up first, then east (through other boxes)
TWO_REGIONS = REGIONS + [box(20, _E - 200, _E + 200, _N - 200, _N + 1700),
                         box(21, _E - 200, _E + 5200, _N + 1300, _N + 1700)]
TWO_CANDS = [FakeCandidate((20, 21), np.array([PATH[0], [_E, _N + 1500], PATH[-1]])),
             FakeCandidate((10, 11, 12), PATH)]


@pytest.fixture(scope="module")
def two_candidates():
    return run_gcs_ocp(PROBLEM, TWO_REGIONS, TWO_CANDS, n_cruise_set=(20,), options=UNGUARDED)


def test_run_gcs_ocp_keeps_best_candidate(two_candidates) -> None:
    r = two_candidates
    assert r.ok and len(r.records) == 2 and r.n_rejected == 0
    assert all(rec.accepted is None for rec in r.records)     # no acceptance test given
    times = {rec.label: rec.flight_time_s for rec in r.records}
    assert r.flight_time_s == pytest.approx(min(times.values()))
    assert r.best_label == min(times, key=times.get)
    df = r.trajectory.to_dataframe()
    assert list(df.columns[:17]) == ["t_s", "phase", "east_m", "north_m", "alt_m", "lat", "lon", "heading_deg",
                                     "heading_true_deg", "airspeed_h_ms", "airspeed_v_ms", "ground_speed_ms", "pitch_deg", "roll_deg",
                                     "thrust_N", "power_kW", "energy_MJ"]
    assert set(df["phase"]) == {"ascent", "cruise", "descent"}


def test_accept_chooses_fastest_accepted_solve(two_candidates) -> None:
    fastest = two_candidates.flight_time_s
    seen = []

    def accept(tr: Trajectory) -> bool:         # reject the fastest: the other candidate must win
        seen.append(tr.flight_time_s)
        return tr.flight_time_s > fastest + 1e-6

    r = run_gcs_ocp(PROBLEM, TWO_REGIONS, TWO_CANDS, n_cruise_set=(20,), options=UNGUARDED, accept=accept)
    assert len(seen) == 2                         # every converged solve tested once
    assert r.ok and r.n_rejected == 1 and r.n_converged == 2
    assert r.flight_time_s > fastest
    assert r.best_label != two_candidates.best_label
    by_label = {rec.label: rec for rec in r.records}
    assert by_label[r.best_label].accepted is True
    assert by_label[two_candidates.best_label].accepted is False


def test_all_rejected_keeps_best_rejected_trajectory() -> None:
    r = run_gcs_ocp(PROBLEM, REGIONS, [FakeCandidate((10, 11, 12), PATH)], n_cruise_set=(20, 24),
                    options=UNGUARDED, accept=lambda tr: False)
    assert r.status == "rejected" and not r.ok
    assert r.n_rejected == 2 and all(rec.accepted is False for rec in r.records)
    assert r.trajectory is not None                # kept so the caller can report why it failed
    assert r.flight_time_s == pytest.approx(min(rec.flight_time_s for rec in r.records))
    assert r.trajectory.flight_time_s == pytest.approx(r.flight_time_s)


def test_dnc_records_are_json_safe() -> None:
    import json

    prob = OcpProblem(PROBLEM.origin_xy, PROBLEM.destination_xy, 10.0, 5.0, 150.0)
    r = run_gcs_ocp(prob, REGIONS, [FakeCandidate((10, 11, 12), PATH)], n_cruise_set=(20,),
                    options=OcpOptions(solver=SolverOptions(max_iterations=2)), accept=lambda tr: True)
    assert r.status == "dnc" and r.trajectory is None and r.n_rejected == 0
    rec = r.records[0]
    assert not rec.converged and np.isnan(rec.flight_time_s) and rec.accepted is None
    d = rec.to_dict()
    assert d["flight_time_s"] is None and d["label"] == rec.label
    json.dumps(d, allow_nan=False)


def test_input_errors() -> None:
    with pytest.raises(ValueError, match="not inside region"):
        solve_gcs_ocp(PROBLEM, REGIONS[1:], PATH[1:], 20)
    with pytest.raises(ValueError, match="points"):
        solve_gcs_ocp(PROBLEM, REGIONS, PATH[:-1], 20)
    with pytest.raises(ValueError, match="cruise altitude"):
        OcpProblem((0, 0), (1000, 0), 10.0, 5.0, 100.0)
    with pytest.raises(ValueError, match="not below"):
        OcpProblem((0, 0), (1000, 0), 200.0, 5.0, 150.0)
    with pytest.raises(ValueError, match="scheme"):
        solve_gcs_ocp(PROBLEM, REGIONS, PATH, 20, OcpOptions(transcription=TranscriptionOptions(scheme="rk4")))  # type: ignore[arg-type]


def test_time_parametrisation_respects_wind() -> None:
    path = np.array([[0.0, 0.0], [0.0, 10000.0], [0.0, 0.0]])
    prof = time_parametrise(path, 45.0, 1.0, Wind(0.0, 5.0))
    t_out = prof.t_of_s(10000.0)
    t_back = prof.t_of_s(20000.0) - t_out
    assert t_back > t_out   # against the wind on the way back
    assert prof.speed(5000.0) == pytest.approx(50.0, rel=1e-3)


def test_calm_air_leaves_hover_heading_free() -> None:
    # without the heading guard, as the search's first solve: 36 IPOPT iterations at N_cr = 30, where the
    # guarded solve needs 236 (536 at N_cr = 20, 885 at 40: why the guarded calm-air solve is so sensitive
    # to the mesh is not known); the flight verifies either way
    prob = OcpProblem(PROBLEM.origin_xy, PROBLEM.destination_xy, 10.0, 5.0, 150.0, wind=Wind(0.0, 0.0))
    r = solve_gcs_ocp(prob, REGIONS, PATH, 30, UNGUARDED)
    assert r.ok
    traj = r.trajectory
    s = traj.cruise_slice()
    assert traj.airspeed_h_ms[s.start] == pytest.approx(0.0, abs=1e-6)
    v = verify(traj, OBSTACLES, prob.vehicle, prob.limits, prob.wind)
    assert v.passed, v.failures


# --------------------------------------------------------------------------------------------------
# Issue 9: the continuous curve, the vertical phases, the deterministic budget
# --------------------------------------------------------------------------------------------------
def _bernstein_points(traj: Trajectory, wind: Wind) -> np.ndarray:
    """The inner Bernstein control points of every cruise interval's position cubic (Hermite-Simpson)."""
    from uamlit.trajectory import dynamics as dyn
    s = traj.cruise_slice()
    idx = np.arange(s.start, s.stop)[::2]
    xy = np.column_stack([traj.east_m, traj.north_m])
    ve, vn = dyn.planar_velocity(traj.airspeed_h_ms, np.radians(traj.heading_deg), wind)
    v = np.column_stack([ve, vn])
    h = np.diff(traj.t_s[idx])[:, None]
    return np.vstack([xy[idx[:-1]] + h * v[idx[:-1]] / 3, xy[idx[1:]] - h * v[idx[1:]] / 3])


def test_curve_control_points_inside_the_regions(dogleg) -> None:
    pts = _bernstein_points(dogleg.trajectory, PROBLEM.wind)
    union = shapely.union_all([r.polygon for r in REGIONS])
    margin = OcpOptions().obstacle_margin_m
    # every control point inside the union of the regions shrunk by the margin (IPOPT tolerance 0.1 m)
    assert np.all(shapely.distance(union.buffer(-margin + 0.1), shapely.points(pts)) == 0.0)
    # without the hull constraints the curve may leave the regions between the points
    loose = solve_gcs_ocp(PROBLEM, REGIONS, PATH, 20, replace(UNGUARDED, continuous_obstacles=False, obstacle_margin_m=0.0))
    assert loose.ok
    out = shapely.distance(union, shapely.points(_bernstein_points(loose.trajectory, PROBLEM.wind)))
    assert np.max(out) > 0.0


def test_a_start_closer_to_its_region_edge_than_the_margin_is_flown() -> None:
    """The margin is the flown flight's allowance for drift, which is zero at the pinned start: a start 1 m
    inside its region's west edge (less than the 2 m margin) eases that row to 0.95 m instead of making the
    NLP infeasible; the other rows keep the full margin."""
    from uamlit.trajectory.ocp.obstacles import END_ROW_SLACK_M, _end_margins

    tight = [box(10, _E - 1.0, _E + 1700, _N - 200, _N + 200), *REGIONS[1:]]
    r = solve_gcs_ocp(PROBLEM, tight, PATH, 20)
    assert r.ok and _pieces_inside(r.trajectory, tight)
    margins = _end_margins(tight[0].A, tight[0].b, PATH[0], OcpOptions().obstacle_margin_m)
    assert margins[1] == pytest.approx(1.0 - END_ROW_SLACK_M) and np.all(margins[[0, 2, 3]] == 2.0)
    assert _end_margins(REGIONS[0].A, REGIONS[0].b, PATH[0], 2.0).tolist() == [2.0] * 4


def test_vertical_phases_within_one_percent_of_their_bounds(dogleg) -> None:
    from uamlit.trajectory.bounds import vertical_phase_bounds_s

    traj = dogleg.trajectory
    t_as = traj.t_s[traj.phase == "cruise"][0] - traj.t_s[0]
    t_de = traj.t_s[-1] - traj.t_s[traj.phase == "descent"][0]
    b_as, b_de = vertical_phase_bounds_s(10.0, 5.0, 150.0, PROBLEM.limits)
    assert b_as <= t_as <= 1.01 * b_as and b_de <= t_de <= 1.01 * b_de
    # the paper's ten equal steps spend seconds on each ramp
    equal = solve_gcs_ocp(PROBLEM, REGIONS, PATH, 20, OcpOptions(transcription=TranscriptionOptions(vertical_end_refinement=0)))
    tr = equal.trajectory
    assert tr.t_s[tr.phase == "cruise"][0] - tr.t_s[0] > 1.03 * b_as


def test_dnc_is_decided_by_iterations_not_wall_time() -> None:
    prob = OcpProblem((_E, _N), (_E + 3000, _N), 10.0, 5.0, 150.0)
    circles = np.array([[_E + 1500, _N + 50, 120.0]])
    statuses = []
    for wall in (30.0, 60.0):
        o = OcpOptions(solver=SolverOptions(max_iterations=5, max_wall_time_s=wall))
        r = run_d_ocp(prob, circles, n_cruise_set=(20,), options=o)
        statuses.append((r.status, tuple(x.status for x in r.records), tuple(x.iterations for x in r.records)))
    assert statuses[0] == statuses[1] == ("dnc", ("Maximum_Iterations_Exceeded",), (5,))
    # the wall-time safety net, when it stops a solve, is its own status
    t = run_d_ocp(prob, circles, n_cruise_set=(20,), options=OcpOptions(solver=SolverOptions(max_wall_time_s=1e-3)))
    assert t.status == "timeout" and t.trajectory is None


# --------------------------------------------------------------------------------------------------
# D-OCP: each cruise piece constrained against the circles near it (the active-set loop)
# --------------------------------------------------------------------------------------------------
def _hull_clearance_m(traj: Trajectory, circles: np.ndarray, wind: Wind) -> np.ndarray:
    """Per circle, the least distance from its centre to the convex hull of any cruise interval's four
    Bernstein control points, minus its radius (what D-OCP's separating half-planes guarantee)."""
    s = traj.cruise_slice()
    idx = np.arange(s.start, s.stop)[::2]
    xy = np.column_stack([traj.east_m, traj.north_m])
    inner = _bernstein_points(traj, wind).reshape(2, -1, 2)
    hulls = [shapely.MultiPoint([xy[a], b1, b2, xy[b]]).convex_hull
             for a, b, b1, b2 in zip(idx[:-1], idx[1:], inner[0], inner[1])]
    return np.array([min(shapely.distance(h, shapely.Point(c[0], c[1])) for h in hulls) - c[2] for c in circles])


# the three obstacles of test_d_ocp_avoids_circles and three far from the route
_ACTIVE_PROBLEM = OcpProblem((_E, _N), (_E + 5000, _N + 1000), 10.0, 5.0, 150.0)
_ACTIVE_CIRCLES = np.vstack([
    circles_from_polygons([shapely.Point(_E + 1500, _N + 300).buffer(150),
                           shapely.box(_E + 2800, _N + 400, _E + 3200, _N + 900),
                           shapely.Point(_E + 3800, _N + 900).buffer(100)]),
    [[_E + 1000, _N + 1500, 120.0], [_E + 2500, _N - 1200, 200.0], [_E + 4500, _N - 600, 90.0]]])


@pytest.mark.slow
def test_d_ocp_reduced_circles_match_all_circles() -> None:
    prob, circles = _ACTIVE_PROBLEM, _ACTIVE_CIRCLES
    margin = OcpOptions().obstacle_margin_m
    full = solve_d_ocp(prob, circles, 20, OcpOptions(circles=CircleOptions(active_set=False)))
    red = solve_d_ocp(prob, circles, 20)
    rf, rr = full.records[0], red.records[0]
    assert full.status == red.status == "ok"
    assert rf.circle_rounds == 1 and rf.circle_pairs == rf.circle_pairs_all == 80 * len(circles)
    assert rr.circle_rounds == 1 and rr.circle_pairs_all == rf.circle_pairs_all
    assert rr.circle_pairs < rf.circle_pairs_all / 10 and rr.n_constraints < rf.n_constraints
    # the reduced optimum is feasible for the full problem: every piece's hull clears every grown circle
    assert np.all(_hull_clearance_m(red.trajectory, circles, prob.wind) >= margin - 0.1)
    # IPOPT's tol = 1e-4 leaves ~1e-3 of t_F between two runs from the same guess (measured 7e-4 here:
    # the far circles' inactive rows change IPOPT's path, not the optimum)
    assert red.flight_time_s == pytest.approx(full.flight_time_s, rel=2e-3)
    # ... and it is a local optimum of the full problem: the full NLP (every pair; each new pair's
    # direction towards the closest point of its piece), started at it with a negligible barrier, stays
    # there. (IPOPT's adaptive barrier would restart from mu ~ 0.1 and may follow the central path to a
    # neighbouring optimum: the minimum time is nearly flat in the free durations.)
    from dataclasses import replace

    from uamlit.trajectory.ocp.guess import _cruise_spec
    from uamlit.trajectory.ocp.obstacles import _hull_proximity, _initial_circle_mask, _pairs_of, _solution_pieces
    from uamlit.trajectory.ocp.solve import _solve
    tight = OcpOptions(energy_weight=0.0, solver=SolverOptions(tol=1e-8))
    red_t = solve_d_ocp(prob, circles, 20, tight)
    spec = _cruise_spec(prob, np.array([prob.origin_xy, prob.destination_xy]), 20, tight, None, circles)
    rec, _, values = _solve(prob, replace(spec, circle_pairs=_pairs_of(
        _initial_circle_mask(spec, circles, tight))), tight, "reduced")
    assert rec.flight_time_s == pytest.approx(red_t.flight_time_s, rel=1e-12)   # the same solve
    pairs = _pairs_of(np.ones((80, len(circles)), bool))
    pieces = _solution_pieces(values, 2, True)
    warm = {**values, "cr_beta": _hull_proximity(pieces[pairs[:, 0]], circles[pairs[:, 1], :2])[1]}
    still = OcpOptions(energy_weight=0.0, solver=SolverOptions(tol=1e-8, mu_strategy="monotone", extra=(
        ("mu_init", 1e-9), ("bound_push", 1e-12), ("bound_frac", 1e-12),
        ("slack_bound_push", 1e-12), ("slack_bound_frac", 1e-12))))
    rec_full, _, _ = _solve(prob, replace(spec, circle_pairs=pairs), still, "full", warm)
    assert rec_full.converged and rec_full.n_constraints == rf.n_constraints
    assert rec_full.iterations < 30
    assert rec_full.flight_time_s == pytest.approx(red_t.flight_time_s, rel=1e-6)


@pytest.mark.slow
def test_d_ocp_active_set_adds_a_circle_the_guess_missed() -> None:
    # a large circle just south of the straight line pushes the route north, into a small circle that
    # is beyond the first solve's reach of the straight guess (188 m > 100 m)
    prob = OcpProblem((_E, _N), (_E + 3000, _N), 10.0, 5.0, 150.0)
    circles = np.array([[_E + 1500, _N - 60, 300.0], [_E + 1000, _N + 200, 60.0]])
    margin = OcpOptions().obstacle_margin_m
    r = solve_d_ocp(prob, circles, 20, OcpOptions(circles=CircleOptions(reach_m=100.0)))
    assert r.ok
    rec = r.records[0]
    assert rec.circle_rounds >= 2 and rec.circle_pairs < rec.circle_pairs_all
    clearance = _hull_clearance_m(r.trajectory, circles, prob.wind)
    assert np.all(clearance >= margin - 0.1)
    assert clearance[1] < margin + 5.0            # the added circle is active
    # the flown (re-simulated) flight clears the circles too
    circle_polys = [shapely.Point(c[0], c[1]).buffer(c[2] * (1 - 1e-4), 256) for c in circles]
    assert not verify(r.trajectory, circle_polys, prob.vehicle, prob.limits, prob.wind).enters_obstacle


def test_d_ocp_active_set_shares_the_wall_time_budget() -> None:
    from uamlit.trajectory.ocp.solve import _spend_wall_time

    o = OcpOptions(solver=SolverOptions(max_wall_time_s=120.0, tol=1e-6))
    assert _spend_wall_time(o, 20.0).solver == SolverOptions(max_wall_time_s=100.0, tol=1e-6)
    assert _spend_wall_time(o, 500.0).solver.max_wall_time_s == pytest.approx(1e-3)
    assert _spend_wall_time(OcpOptions(), 20.0) == OcpOptions()
    assert "ipopt.max_wall_time" not in OcpOptions().solver.nlpsol_options()
    assert o.solver.nlpsol_options()["ipopt.max_wall_time"] == 120.0


def test_paper_transcription_misses_by_far_more_than_ours(dogleg) -> None:
    """The paper's transcription (forward Euler, one shared step, equal node split) on the dog-leg: its
    re-simulated flight misses its own solution by at least 100 times more than ours (measured at
    N_cr = 20: 2.5 m for ours, 5.0 km for the paper's, whose flight is also 33 % longer)."""
    from uamlit.pipeline import paper_transcription

    paper = solve_gcs_ocp(PROBLEM, REGIONS, PATH, 20, OcpOptions(**paper_transcription()))
    assert paper.ok and dogleg.ok
    miss_paper = verify(paper.trajectory, OBSTACLES, PROBLEM.vehicle, PROBLEM.limits, PROBLEM.wind).integration_drift_m
    miss_ours = verify(dogleg.trajectory, OBSTACLES, PROBLEM.vehicle, PROBLEM.limits, PROBLEM.wind).integration_drift_m
    assert miss_ours < 5.0
    assert miss_paper > 100.0 * max(miss_ours, 0.5)


# A short first leg east, then a long leg to the north-north-east: the turn onto it falls at the end of
# the acceleration from hover, in the long (~20 s) intervals of the second segment.
TURN_REGIONS = [box(20, _E - 200, _E + 600, _N - 200, _N + 200), box(21, _E + 200, _E + 6000, _N - 200, _N + 12000)]
TURN_PATH = np.array([[_E, _N], [_E + 400, _N], [_E + 5500, _N + 11500]])
TURN_PROBLEM = OcpProblem(tuple(TURN_PATH[0]), tuple(TURN_PATH[-1]), 10.0, 5.0, 150.0)


@pytest.mark.parametrize("n_cruise", [20, pytest.param(40, marks=pytest.mark.slow)])
def test_turn_in_long_intervals_resimulates_within_5_m(n_cruise: int) -> None:
    """The heading guard (``heading_error_tol_rad``) keeps a roll-out during the acceleration out of
    one long interval: without it this dog-leg drifts 41 m (N_cr 20) and 5.1 m (N_cr 40) as flown,
    with it under 1 m, for the same flight time within 0.1 % (measured at N_cr 40: 451.56 s with it,
    451.21 s without; IPOPT stops within about 1e-4 of each local optimum)."""
    on = solve_gcs_ocp(TURN_PROBLEM, TURN_REGIONS, TURN_PATH, n_cruise)
    off = solve_gcs_ocp(TURN_PROBLEM, TURN_REGIONS, TURN_PATH, n_cruise, UNGUARDED)
    assert on.ok and off.ok
    v = verify(on.trajectory, [], TURN_PROBLEM.vehicle, TURN_PROBLEM.limits, TURN_PROBLEM.wind)
    assert v.integration_drift_m < 5.0, v.failures
    assert on.flight_time_s <= off.flight_time_s * (1 + 1e-3)


def test_trajectory_save_load_is_exact(dogleg, tmp_path) -> None:
    tr = dogleg.trajectory
    tr.save(tmp_path / "t.json")
    back = Trajectory.load(tmp_path / "t.json")
    assert back.scheme == tr.scheme
    for c in Trajectory.COLUMNS:
        np.testing.assert_array_equal(getattr(back, c), getattr(tr, c))
    (tmp_path / "x.json").write_text('{"kind": "something"}')
    with pytest.raises(ValueError, match="not a saved trajectory"):
        Trajectory.load(tmp_path / "x.json")


# --------------------------------------------------------------------------------------------------
# The phase protocol: a new phase and a new constraint are one class each, with no edits elsewhere
# --------------------------------------------------------------------------------------------------
from types import SimpleNamespace  # noqa: E402

import casadi as ca  # noqa: E402

from uamlit.trajectory import dynamics as dyn  # noqa: E402
from uamlit.trajectory.ocp import BuildContext, Phase, PhaseColumns, VerticalPhase, CruisePhase  # noqa: E402
from uamlit.trajectory.ocp.transcription import _block_steps_mx, block_steps, points_per_interval  # noqa: E402


@dataclass(frozen=True)
class _HoldSymbols:
    prefix: str
    blocks: tuple[int, ...]
    T: object
    th: object
    dur: object
    duration: object

    @property
    def controls(self) -> dict:
        return {"T": self.T, "theta": self.th}


@dataclass(frozen=True)
class Hold(Phase):
    """A hover hold at the cruise altitude over the origin for ``duration_s`` (thrust and pitch of the
    hover, the induced velocity and power as in the other phases, its energy chained)."""

    duration_s: float
    n_intervals: int = 4
    name: str = "hold"
    prefix: str = "ho"

    def guess(self, problem, options):
        return SimpleNamespace(duration=self.duration_s)

    def build(self, ctx: BuildContext, g) -> _HoldSymbols:
        nlp, problem, options, s = ctx.nlp, ctx.problem, ctx.options, ctx.scales
        veh, m = problem.vehicle, points_per_interval(options.transcription.scheme)
        npt = m * self.n_intervals + 1
        thrust, theta = dyn.hover_thrust_n(veh, problem.wind)
        vi0 = float(dyn.induced_velocity(thrust, theta, s.vw, 0.0, veh))
        T = nlp.var("ho_T", npt, s.mg, thrust, 0.0)
        th = nlp.var("ho_theta", npt, s.th_max, theta, -s.th_max, s.th_max)
        vi = nlp.var("ho_vi", npt, s.vh_ref, vi0, 0.0)
        c = nlp.var("ho_c", npt, s.p_max, 0.0, 0.0)
        dur = nlp.var("ho_dur", 1, s.t_ref, self.duration_s, self.duration_s, self.duration_s)
        dt, _ = _block_steps_mx(dur, (self.n_intervals,), m)
        nlp.eq(dyn.hover_balance_residual(T, th, s.vw, 0.0, veh), 100.0)
        nlp.eq(dyn.vertical_acceleration(T, th, s.vw, 0.0, veh), 1.0)
        nlp.eq(dyn.induced_velocity_residual(vi, T, th, s.vw, 0.0, veh), s.vh_ref**4)
        nlp.constrain(c - dyn.climb_power_w(T, th, s.vw, 0.0), 0.0, np.inf, s.p_max)
        P = dyn.power_from_parts_w(T, vi, th, s.vw, 0.0, c, veh)
        ctx.energy.add(nlp, options.transcription.scheme, self.prefix, P, dt, npt, self.duration_s)
        return _HoldSymbols(self.prefix, (self.n_intervals,), T, th, dur, ca.sum1(dur))

    def columns(self, sym, value, problem, options) -> PhaseColumns:
        n = value(sym.T).size
        full = lambda v: np.full(n, float(v))  # noqa: E731
        return PhaseColumns(block_steps(value(sym.dur), sym.blocks, points_per_interval(options.transcription.scheme)),
                            full(problem.cruise_altitude_m), full(0.0), full(problem.origin_xy[0]),
                            full(problem.origin_xy[1]), full(np.nan), full(dyn.hover_airspeed(problem.wind)),
                            full(problem.wind.east_ms), full(problem.wind.north_ms), value(sym.T), value(sym.th),
                            full(0.0))


@dataclass(frozen=True)
class ArriveNotBefore:
    """A required time of arrival: ``t_F >= t_s`` (a constraint on the phases' durations)."""

    t_s: float

    def apply(self, ctx: BuildContext, phases) -> None:
        t_f = sum((p.duration for p in phases[1:]), phases[0].duration)
        ctx.nlp.constrain(t_f, self.t_s, np.inf, ctx.scales.t_ref)


def test_a_hold_is_one_new_phase() -> None:
    # on the short L at N_cr = 10: the hold takes IPOPT 160 iterations there, 917 on the dog-leg at N_cr = 20
    base = solve_gcs_ocp(L_PROBLEM, L_REGIONS, L_PATH, 10)

    def with_hold(problem, spec):
        return VerticalPhase.ascent(problem), Hold(60.0), CruisePhase(spec), VerticalPhase.descent(problem)

    held = solve_gcs_ocp(L_PROBLEM, L_REGIONS, L_PATH, 10, phases=with_hold)
    assert base.status == held.status == "ok"
    tr = held.trajectory
    hold = tr.phase == "hold"
    # the hold lasts 60 s over the origin at the cruise altitude, between the ascent and the cruise
    t_hold = tr.t_s[np.flatnonzero(hold)]
    assert list(dict.fromkeys(tr.phase)) == ["ascent", "hold", "cruise", "descent"]
    assert tr.t_s[np.flatnonzero(tr.phase == "cruise")[0]] - t_hold[0] == pytest.approx(60.0, abs=1e-6)
    assert np.allclose(tr.alt_m[hold], L_PROBLEM.cruise_altitude_m) and np.allclose(tr.east_m[hold], L_PATH[0, 0])
    # it costs its 60 s (the phases around it start and end in the same hover) and the hover's energy
    assert held.flight_time_s - base.flight_time_s == pytest.approx(60.0, abs=0.5)
    hover_kw = float(np.median(tr.power_kW[hold]))
    assert tr.energy_MJ[-1] - base.trajectory.energy_MJ[-1] == pytest.approx(hover_kw * 60.0 / 1e3, rel=0.05)


def test_a_time_of_arrival_is_one_new_constraint(dogleg) -> None:
    base = dogleg
    late = solve_gcs_ocp(PROBLEM, REGIONS, PATH, 20, constraints=(ArriveNotBefore(base.flight_time_s + 30.0),))
    assert late.status == "ok"
    assert late.flight_time_s == pytest.approx(base.flight_time_s + 30.0, abs=1e-3)
