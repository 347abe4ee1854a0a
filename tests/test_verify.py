"""Verification catches what it must: obstacle entries (also between nodes), bound violations, and
controls that do not reproduce the states."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from uamlit.geo import to_planar
from uamlit.ocp import OcpOptions, OcpProblem, solve_gcs_ocp
from uamlit.regions import Region
from uamlit.verify import VerifyOptions, check_obstacles, resimulate, verify

_E, _N = (float(v) for v in to_planar(40.70, -73.95))


def box(rid: int, x0: float, x1: float, y0: float, y1: float) -> Region:
    A = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    b = np.array([x1, -x0, y1, -y0])
    v = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)
    return Region(rid, A, b, v.mean(0), np.eye(2), v.mean(0), 1, v)


REGIONS = [box(0, _E - 200, _E + 4200, _N - 200, _N + 200), box(1, _E + 3800, _E + 4200, _N - 200, _N + 1200)]
PATH = np.array([[_E, _N], [_E + 4000, _N], [_E + 4000, _N + 1000]])
OBSTACLES = [shapely.box(_E + 500, _N + 300, _E + 3700, _N + 2000)]
PROBLEM = OcpProblem(tuple(PATH[0]), tuple(PATH[-1]), 10.0, 5.0, 150.0)


@pytest.fixture(scope="module")
def solved():
    r = solve_gcs_ocp(PROBLEM, REGIONS, PATH, 20)
    assert r.ok
    return r.trajectory


def _verify(traj, obstacles=OBSTACLES):
    return verify(traj, obstacles, PROBLEM.vehicle, PROBLEM.limits, PROBLEM.wind)


def test_solution_passes(solved) -> None:
    v = _verify(solved)
    assert v.to_dict()["min_clearance_m"] == pytest.approx(v.min_clearance_m)
    assert v.passed, v.failures
    assert v.min_clearance_m > 50
    assert v.max_drift_m < v.allowed_drift_m and v.max_alt_drift_m < VerifyOptions().max_alt_drift_m
    assert v.bound("pitch").max_violation <= v.bound("pitch").tolerance


def test_node_moved_into_obstacle_fails(solved) -> None:
    s = solved.cruise_slice()
    k = s.start + (s.stop - s.start) // 3
    east, north = solved.east_m.copy(), solved.north_m.copy()
    east[k], north[k] = _E + 2000, _N + 1000          # inside the building
    v = _verify(solved.replace(east_m=east, north_m=north))
    assert not v.passed and v.enters_obstacle and v.n_obstacles_entered == 1
    assert v.min_clearance_m == 0.0
    assert any("obstacle" in f for f in v.failures)


def test_piece_crossing_obstacle_between_nodes_is_caught(solved) -> None:
    # both nodes outside a thin wall, the straight piece between them through it
    s = solved.cruise_slice()
    k = s.start + (s.stop - s.start) // 3
    p, q = np.array([solved.east_m[k], solved.north_m[k]]), np.array([solved.east_m[k + 1], solved.north_m[k + 1]])
    mid = 0.5 * (p + q)
    d = (q - p) / np.linalg.norm(q - p)
    n = np.array([-d[1], d[0]])
    wall = shapely.Polygon([mid - 0.5 * d - 30 * n, mid + 0.5 * d - 30 * n, mid + 0.5 * d + 30 * n, mid - 0.5 * d + 30 * n])
    assert not shapely.Point(p).intersects(wall) and not shapely.Point(q).intersects(wall)
    clearance, entered = check_obstacles(solved, [wall])
    assert entered == 1 and clearance == 0.0
    assert not _verify(solved, [wall]).passed


def test_pitch_above_limit_fails(solved) -> None:
    pitch = solved.pitch_deg.copy()
    s = solved.cruise_slice()
    pitch[s.start + 5] = 12.0
    v = _verify(solved.replace(pitch_deg=pitch))
    assert not v.passed
    assert not v.bound("pitch").ok
    assert v.bound("pitch").max_violation == pytest.approx(2.0)
    assert any(f.startswith("pitch") for f in v.failures)


def test_wrong_controls_fail_resimulation(solved) -> None:
    thrust = solved.thrust_N * 1.002     # 0.2 % more thrust: climbs away in the vertical phases
    v = _verify(solved.replace(thrust_N=thrust))
    assert not v.passed
    assert v.max_alt_drift_m > VerifyOptions().max_alt_drift_m


def test_energy_and_power_bounds(solved) -> None:
    from uamlit.params import Vehicle
    small = Vehicle(max_power_kw=100.0, max_energy_mj=10.0)
    v = verify(solved, OBSTACLES, small, PROBLEM.limits, PROBLEM.wind)
    assert not v.bound("power").ok and not v.bound("energy").ok


def test_planar_and_latlon_resimulations_differ_by_frame_only(solved) -> None:
    sim = resimulate(solved, PROBLEM.vehicle, PROBLEM.wind)
    s = solved.cruise_slice()
    d = np.hypot(sim["east_ll"][s] - sim["east_pl"][s], sim["north_ll"][s] - sim["north_pl"][s])
    length = float(np.sum(np.hypot(*np.diff(solved.cruise_xy(), axis=0).T)))
    # spherical R_e + h vs the ellipsoid + EPSG:32118 projection: a fraction of a percent of the distance
    assert 0.0 < d.max() < 0.005 * length


def test_to_dict_is_json_safe(solved) -> None:
    import json

    v = _verify(solved, [])                      # no obstacles: infinite clearance
    assert v.min_clearance_m == float("inf")
    d = v.to_dict()
    assert d["min_clearance_m"] is None and d["passed"] is v.passed
    assert d["bounds"][0]["name"] == v.bounds[0].name and "ok" in d["bounds"][0]
    json.dumps(d, allow_nan=False)
    assert 0.0 <= v.max_bound_violation_ratio <= 1.0


def test_bounds_between_points_hold_and_are_checked(solved) -> None:
    """The default transcription keeps the speeds, angles and rates within their limits between the
    collocation points; with the bounds imposed only at the points the flight exceeds them there, and
    verification says so."""
    v = _verify(solved)
    for name in ("vertical_speed", "horizontal_airspeed", "pitch", "roll", "pitch_rate", "roll_rate"):
        b = v.bound(f"{name}_between_points")
        assert b.max_violation <= b.tolerance, (name, b)
    loose = solve_gcs_ocp(PROBLEM, REGIONS, PATH, 20, OcpOptions(continuous_bounds=False))
    assert loose.ok and loose.flight_time_s < solved.flight_time_s   # the overshoot buys time
    vl = _verify(loose.trajectory)
    assert not vl.passed
    assert any("between_points" in f for f in vl.failures)
    sim = resimulate(loose.trajectory, PROBLEM.vehicle, PROBLEM.wind)
    assert np.nanmax(sim["vv_max"]) > PROBLEM.limits.max_vertical_speed_ms * 1.05
