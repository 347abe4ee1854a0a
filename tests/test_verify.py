"""Verification catches what it must: a flown or planned path inside a building's exact 25 m buffer
(also between the points), bound violations, controls that do not reproduce the states (integration
drift), and the frame conversion between the planar grid and latitude/longitude."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
import shapely
from pyproj import Geod, Proj

from uamlit.trajectory import dynamics as dyn
from uamlit.data.geo import PLANAR_CRS, grid_wind, to_latlon, to_planar, true_wind
from uamlit.data.obstacles import FootprintSet
from uamlit.trajectory.ocp import OcpOptions, OcpProblem, Trajectory, TranscriptionOptions, cumulative_integral, solve_gcs_ocp
from uamlit.params import Limits, Vehicle, Wind
from uamlit.decomposition.regions import Region
from uamlit.trajectory.verify import (VerifyOptions, curve_clearance, exact_clearance_m, latlon_rates_true, planned_curve,
                           resimulate, verify)

_E, _N = (float(v) for v in to_planar(40.70, -73.95))
VEH, LIM = Vehicle(), Limits()


def box(rid: int, x0: float, x1: float, y0: float, y1: float) -> Region:
    A = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    b = np.array([x1, -x0, y1, -y0])
    v = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)
    return Region(rid, A, b, v.mean(0), np.eye(2), v.mean(0), 1, v)


REGIONS = [box(0, _E - 200, _E + 4200, _N - 200, _N + 200), box(1, _E + 3800, _E + 4200, _N - 200, _N + 1200)]
PATH = np.array([[_E, _N], [_E + 4000, _N], [_E + 4000, _N + 1000]])
#: A raw building footprint (its 25 m buffer is what the path must stay out of).
FOOTPRINTS = [shapely.box(_E + 500, _N + 300, _E + 3700, _N + 2000)]
PROBLEM = OcpProblem(tuple(PATH[0]), tuple(PATH[-1]), 10.0, 5.0, 150.0)
#: The OCP works in grid axes: PROBLEM.wind is a grid wind; verify takes the true wind.
TRUE_WIND = true_wind(PROBLEM.wind, PATH[0], PATH[-1])


@pytest.fixture(scope="module")
def solved(corner_n20):
    r = corner_n20
    assert r.ok
    return r.trajectory


def _verify(traj, footprints=FOOTPRINTS, wind=TRUE_WIND, vehicle=PROBLEM.vehicle):
    return verify(traj, footprints, vehicle, PROBLEM.limits, wind)


# --------------------------------------------------------------------------------------------------
# Hand-built flights (Hermite-Simpson layout: nodes at even points, midpoints between)
# --------------------------------------------------------------------------------------------------
def _flight(t, east, north, psi, vl, phi, theta, thrust, alt=150.0, scheme="hermite-simpson") -> Trajectory:
    """A level cruise (every point "cruise" but the last, "descent") from per-point arrays, with its power
    and energy."""
    n = t.size
    lat, lon = to_latlon(east, north)
    z = np.zeros(n)
    vi = dyn.induced_velocity(thrust, theta, vl, z, VEH)
    power_w = dyn.power_w(thrust, vi, theta, vl, z, VEH)
    phase = np.array(["cruise"] * (n - 1) + ["descent"])
    return Trajectory(t_s=t, phase=phase, east_m=east, north_m=north, alt_m=np.full(n, alt), lat=lat, lon=lon,
                      heading_deg=np.degrees(psi), airspeed_h_ms=vl, airspeed_v_ms=z, ground_speed_ms=vl,
                      pitch_deg=np.degrees(theta), roll_deg=np.degrees(phi), thrust_N=thrust,
                      power_kW=power_w / 1e3, energy_MJ=cumulative_integral(t, power_w, scheme) / 1e6,
                      induced_velocity_ms=vi, scheme=scheme)


def _level_trim(v: float, phi: float = 0.0) -> tuple[float, float]:
    """Thrust and pitch of steady level flight at airspeed v and roll phi: T cos(phi) cos(theta) = m g,
    T cos(phi) sin(theta) = D."""
    d = float(dyn.drag(v, 0.0, VEH))
    theta = math.atan2(d, VEH.weight_n)
    return VEH.weight_n / (math.cos(phi) * math.cos(theta)), theta


def straight_flight(start, azimuth_grid_deg: float, length_m: float, v: float = 50.0, wind_grid=Wind(0.0, 0.0),
                    n_nodes: int = 41, heading_error_deg: float = 0.0, alt: float = 150.0) -> Trajectory:
    """A constant-airspeed straight level flight along ``azimuth_grid_deg`` (grid) in a grid wind: the
    heading crabs into the wind so that the ground track is straight; ``heading_error_deg`` is added to
    the written heading only (the positions stay on the line)."""
    u = np.array([math.sin(math.radians(azimuth_grid_deg)), math.cos(math.radians(azimuth_grid_deg))])
    w = np.array(wind_grid.vector)
    cross = w[0] * u[1] - w[1] * u[0]
    gs = float(w @ u) + math.sqrt(v**2 - cross**2)
    air = gs * u - w
    psi0 = math.atan2(air[0], air[1])
    npt = 2 * (n_nodes - 1) + 1
    t = np.linspace(0.0, length_m / gs, npt)
    xy = np.asarray(start, float) + np.outer(gs * t, u)
    T, th = _level_trim(v)
    one = np.ones(npt)
    return _flight(t, xy[:, 0], xy[:, 1], (psi0 + math.radians(heading_error_deg)) * one, v * one, 0 * one,
                   th * one, T * one, alt)


def turning_flight(v: float = 40.0, phi_deg: float = 8.0, turn_deg: float = 90.0, n_nodes: int = 7) -> Trajectory:
    """A steady coordinated right turn from heading 0 (no wind): nodes on the circle."""
    phi = math.radians(phi_deg)
    T, th = _level_trim(v, phi)
    omega = T * math.sin(phi) / (VEH.mass_kg * v)
    dur = math.radians(turn_deg) / omega
    npt = 2 * (n_nodes - 1) + 1
    t = np.linspace(0.0, dur, npt)
    psi = omega * t
    r = v / omega
    east, north = _E + r * (1.0 - np.cos(psi)), _N + r * np.sin(psi)
    one = np.ones(npt)
    return _flight(t, east, north, psi, v * one, phi * one, th * one, T * one)


# --------------------------------------------------------------------------------------------------
# Exact clearance
# --------------------------------------------------------------------------------------------------
def test_exact_clearance_24_m_fails_26_m_passes() -> None:
    fp = shapely.box(0.0, 0.0, 50.0, 50.0)
    assert exact_clearance_m(shapely.Point(74.0, 25.0), fp) == pytest.approx(-1.0)
    assert exact_clearance_m(shapely.Point(76.0, 25.0), fp) == pytest.approx(1.0)
    # a 2 km straight flight passing 24 m / 26 m beside a building
    for gap, ok in ((24.0, False), (26.0, True)):
        tr = straight_flight((_E, _N), 90.0, 2000.0)
        b = shapely.box(_E + 900, _N + gap, _E + 1100, _N + gap + 60)
        v = verify(tr, [b], VEH, LIM, Wind(0.0, 0.0))
        assert v.planned_clearance_m == pytest.approx(gap - 25.0, abs=0.02)
        assert v.flown_clearance_m == pytest.approx(gap - 25.0, abs=0.05)
        assert v.passed is ok, v.failures
        assert v.enters_obstacle is (not ok)
        if not ok:
            assert any("planned path enters the 25 m buffer" in f for f in v.failures)


def test_curve_between_points_cutting_a_corner_fails() -> None:
    """Every point (node and midpoint) is outside the building's buffer, and so is the polyline through
    them, but the continuous turn between two nodes cuts the buffered corner."""
    tr = turning_flight()
    wg = Wind(0.0, 0.0)
    curve = planned_curve(tr, wg)
    xy = tr.cruise_xy()
    poly_line = shapely.LineString(xy)
    # the curve point farthest outside the polyline (the turn bulges outwards, away from its centre)
    d = shapely.distance(shapely.points(curve.xy), poly_line)
    k = int(np.argmax(d))
    assert d[k] > 1.0
    omega = tr.thrust_N[0] * math.sin(math.radians(tr.roll_deg[0])) / (VEH.mass_kg * tr.airspeed_h_ms[0])
    centre = np.array([_E + tr.airspeed_h_ms[0] / omega, _N])          # of the right turn from heading 0
    out = (curve.xy[k] - centre) / np.linalg.norm(curve.xy[k] - centre)
    corner = curve.xy[k] + out * (25.0 - 0.5 * d[k])
    # a building whose corner is at `corner`, extending away from the turn
    tang = np.array([-out[1], out[0]])
    b = shapely.Polygon([corner, corner + 80 * out + 40 * tang, corner + 160 * out, corner + 80 * out - 40 * tang])
    assert shapely.distance(poly_line, b) > 25.0                       # what a check of the points would see
    assert np.all(shapely.distance(shapely.points(xy), b) > 25.0)
    c = curve_clearance(curve, FootprintSet.from_polygons([b]))
    assert c.clearance_m == pytest.approx(-0.5 * d[k], abs=0.02)
    v = verify(tr, [b], VEH, LIM, wg)
    assert not v.passed and v.planned_clearance_m < 0 and v.enters_obstacle
    assert any(f.startswith("planned path enters") for f in v.failures)


def test_only_buildings_within_reach_are_measured_but_far_ones_give_the_clearance() -> None:
    tr = straight_flight((_E, _N), 90.0, 2000.0)
    near = shapely.box(_E + 900, _N + 60, _E + 1100, _N + 100)
    far = shapely.box(_E + 900, _N + 5000, _E + 1100, _N + 5100)
    v = verify(tr, [far, near], VEH, LIM, Wind(0.0, 0.0))
    assert v.n_footprints_checked == 1 and v.nearest_footprint_id == "1"
    assert v.min_clearance_m == pytest.approx(35.0, abs=0.05)
    v = verify(tr, [far], VEH, LIM, Wind(0.0, 0.0))
    assert v.min_clearance_m == pytest.approx(5000 - 25.0, abs=0.05)


# --------------------------------------------------------------------------------------------------
# Integration drift and frame error
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("azimuth", [90.0, 0.0])
def test_straight_20_km_flight_latlon_agrees_with_planar(azimuth: float) -> None:
    """20 km east-west and north-south at 40.7 N in the paper's wind: the lat/lon re-simulation on the
    ellipsoid (true wind, true heading = grid + convergence) lands within 5 cm of the planar one, which
    models the grid's scale at the cruise altitude and the wind's turn in grid axes; a flight built
    with flat-earth kinematics (as here) therefore drifts from it by the scale, 20 km x (1 - s)."""
    wind = Wind(1.6, 4.9)
    start = np.array([_E - 10000.0, _N]) if azimuth == 90.0 else np.array([_E, _N - 10000.0])
    u = np.array([math.sin(math.radians(azimuth)), math.cos(math.radians(azimuth))])
    wg = grid_wind(wind, start, start + 20000.0 * u)
    tr = straight_flight(start, azimuth, 20000.0, wind_grid=wg)
    v = verify(tr, [], VEH, LIM, wind)
    assert v.frame_error_m < 0.05   # measured 0.001 m east-west, 0.024 m north-south (k varies with latitude)
    from uamlit.trajectory.verify import cruise_planar_scale

    assert v.integration_drift_m == pytest.approx(20000.0 * (1.0 - cruise_planar_scale(tr)), rel=0.1, abs=0.02)
    assert v.passed, v.failures
    # the planar re-simulation with the wind left unrotated would drift by the convergence angle
    v_true_as_grid = verify(tr, [], VEH, LIM, true_wind(wind, start, start + 20000.0 * u))
    assert v_true_as_grid.integration_drift_m > 0.1


def test_heading_off_by_0_2_deg_over_20_km_fails() -> None:
    tr = straight_flight((_E - 10000.0, _N), 90.0, 20000.0, heading_error_deg=0.2)
    v = verify(tr, [], VEH, LIM, Wind(0.0, 0.0))
    assert v.integration_drift_m == pytest.approx(20000.0 * math.sin(math.radians(0.2)), rel=0.01)   # ~70 m
    assert v.frame_error_m < 1.0
    assert not v.passed
    assert any("planar re-simulation drifts" in f for f in v.failures)


@pytest.mark.parametrize("lat,lon", [(40.58, -74.15), (40.75, -73.98), (40.88, -73.80)])
def test_true_heading_is_grid_heading_plus_pyproj_convergence(lat: float, lon: float) -> None:
    """The lat/lon re-simulation's true azimuth minus the grid heading is pyproj's meridian convergence,
    and its displacement, projected to EPSG:32118, points along the grid heading."""
    psi = math.radians(30.0)
    phi, lam = math.radians(lat), math.radians(lon)
    dlat, dlon = latlon_rates_true(phi, lam, psi, 50.0, 0.0, Wind(0.0, 0.0))
    m_r, n_r = dyn.radii_of_curvature(phi)
    azimuth_true = math.degrees(math.atan2(dlon * n_r * math.cos(phi), dlat * m_r))
    gamma = Proj(PLANAR_CRS).get_factors(lon, lat).meridian_convergence
    assert azimuth_true - 30.0 == pytest.approx(gamma, abs=1e-9)
    # 1 s of flight: the geodesic with that true azimuth, projected, has grid azimuth psi
    lon2, lat2, _ = Geod(ellps="GRS80").fwd(lon, lat, azimuth_true, 50.0)
    e0, n0 = to_planar(lat, lon)
    e1, n1 = to_planar(lat2, lon2)
    assert math.degrees(math.atan2(e1 - e0, n1 - n0)) == pytest.approx(30.0, abs=1e-5)
    # the lat/lon rates move 50 m along the ground
    assert math.hypot(dlat * m_r, dlon * n_r * math.cos(phi)) == pytest.approx(50.0, rel=1e-12)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(lat=st.floats(40.45, 41.0), lon=st.floats(-74.30, -73.60))
def test_closed_form_convergence_is_pyprojs(lat: float, lon: float) -> None:
    """The meridian convergence n (lon - lon_0) of the Lambert conformal conic (``lcc_cone``, used at
    every step of the re-simulation) is PROJ's, everywhere in the accepted box, to 1e-10 degrees."""
    from uamlit.data.geo import lcc_cone

    n, lon0 = lcc_cone()
    gamma = Proj(PLANAR_CRS).get_factors(lon, lat).meridian_convergence
    assert n * (lon - lon0) == pytest.approx(gamma, abs=1e-10)


# --------------------------------------------------------------------------------------------------
# The OCP's solution
# --------------------------------------------------------------------------------------------------
def test_solution_passes(solved) -> None:
    v = _verify(solved)
    assert v.to_dict()["min_clearance_m"] == pytest.approx(v.min_clearance_m)
    assert v.passed, v.failures
    assert v.min_clearance_m > 50
    assert v.min_clearance_m == min(v.planned_clearance_m, v.flown_clearance_m)
    assert v.integration_drift_m < VerifyOptions().max_integration_drift_m
    assert v.frame_error_m < VerifyOptions().max_frame_error_m
    assert v.max_alt_drift_m < VerifyOptions().max_alt_drift_m
    assert v.bound("pitch").max_violation <= v.bound("pitch").tolerance


def test_node_moved_into_obstacle_fails(solved) -> None:
    s = solved.cruise_slice()
    k = s.start + (s.stop - s.start) // 3
    east, north = solved.east_m.copy(), solved.north_m.copy()
    east[k], north[k] = _E + 2000, _N + 1000          # inside the building
    v = _verify(solved.replace(east_m=east, north_m=north))
    assert not v.passed and v.enters_obstacle and v.n_obstacles_entered == 1
    assert v.planned_clearance_m <= -25.0
    assert any("planned path enters" in f for f in v.failures)


def test_piece_crossing_obstacle_between_points_is_caught(solved) -> None:
    # both points outside a thin wall's buffer, the path between them through it (the widest-spaced pair)
    s = solved.cruise_slice()
    k = s.start + int(np.argmax(np.hypot(np.diff(solved.east_m[s]), np.diff(solved.north_m[s]))))
    p, q = np.array([solved.east_m[k], solved.north_m[k]]), np.array([solved.east_m[k + 1], solved.north_m[k + 1]])
    assert np.linalg.norm(q - p) > 60
    mid = 0.5 * (p + q)
    d = (q - p) / np.linalg.norm(q - p)
    n = np.array([-d[1], d[0]])
    wall = shapely.Polygon([mid - 0.5 * d - 30 * n, mid + 0.5 * d - 30 * n, mid + 0.5 * d + 30 * n, mid - 0.5 * d + 30 * n])
    assert shapely.distance(shapely.Point(p), wall) > 25 and shapely.distance(shapely.Point(q), wall) > 25
    c = curve_clearance(planned_curve(solved, PROBLEM.wind), FootprintSet.from_polygons([wall]))
    assert c.clearance_m <= -25.0 and c.entered == {"0"}
    v = _verify(solved, [wall])
    assert not v.passed and v.flown_clearance_m < 0 and v.planned_clearance_m < 0


def test_pitch_above_limit_fails(solved) -> None:
    pitch = solved.pitch_deg.copy()
    s = solved.cruise_slice()
    pitch[s.start + 5] = 12.0
    v = _verify(solved.replace(pitch_deg=pitch))
    assert not v.passed
    assert not v.bound("pitch").ok
    assert v.bound("pitch").max_violation == pytest.approx(2.0)
    assert v.bound("pitch").ratio == pytest.approx(2.0 / (1e-3 * 10.0))
    assert any(f.startswith("pitch") for f in v.failures)


def test_wrong_controls_fail_resimulation(solved) -> None:
    thrust = solved.thrust_N * 1.002     # 0.2 % more thrust: climbs away in the vertical phases
    v = _verify(solved.replace(thrust_N=thrust))
    assert not v.passed
    assert v.max_alt_drift_m > VerifyOptions().max_alt_drift_m


def test_energy_and_power_bounds(solved) -> None:
    small = Vehicle(max_power_kw=100.0, max_energy_mj=10.0)
    v = _verify(solved, vehicle=small)
    assert not v.bound("power").ok and not v.bound("energy").ok
    assert v.max_bound_violation_ratio == max(v.bound("power").ratio, v.bound("energy").ratio)
    assert v.worst_bound in ("power", "energy")


def test_energy_is_checked_as_flown(solved) -> None:
    """The flight's energy, integrated on the re-simulation, agrees with the trajectory's within
    ``energy_rel_tol`` (the solve over-counts it by 0.04 %); an under-counted energy fails, an over-counted
    one is conservative and passes."""
    assert _verify(solved).bound("energy_as_flown").max_violation == 0.0
    e = solved.energy_MJ
    low = _verify(solved.replace(energy_MJ=e * 0.993))
    assert not low.passed and not low.bound("energy_as_flown").ok
    assert 0.006 * e[-1] < low.bound("energy_as_flown").max_violation < 0.007 * e[-1]
    assert _verify(solved.replace(energy_MJ=e * 0.997)).passed
    assert _verify(solved.replace(energy_MJ=e * 1.01)).passed


def test_bounds_are_ratios_and_constants_are_not_checked(solved) -> None:
    v = _verify(solved)
    names = {b.name for b in v.bounds}
    assert not names & {"hover_ground_speed", "cruise_altitude"}
    # every ratio is violation / tolerance (0 for a zero-tolerance bound that holds, e.g. time_monotone)
    assert all(b.ratio == (b.max_violation / b.tolerance if b.tolerance > 0 else 0.0) for b in v.bounds)
    assert v.max_bound_violation_ratio == pytest.approx(max(b.ratio for b in v.bounds))
    assert 0.0 <= v.max_bound_violation_ratio <= 1.0
    # the cruise's vertical speed is written as 0 by the assembler: not part of the vertical-speed check
    vv = solved.airspeed_v_ms.copy()
    vv[solved.phase == "cruise"] = 99.0
    assert _verify(solved.replace(airspeed_v_ms=vv)).bound("vertical_speed").max_violation == 0.0


def test_planar_and_latlon_resimulations_differ_by_under_a_metre(solved) -> None:
    sim = resimulate(solved, PROBLEM.vehicle, TRUE_WIND)
    s = solved.cruise_slice()
    d = np.hypot(sim.latlon_east_m[s] - sim.planar_east_m[s], sim.latlon_north_m[s] - sim.planar_north_m[s])
    assert np.all(np.isfinite(d)) and d.max() < 1.0


def test_to_dict_is_json_safe(solved) -> None:
    v = _verify(solved, [])                      # no buildings: infinite clearance
    assert v.min_clearance_m == float("inf")
    d = v.to_dict()
    assert d["min_clearance_m"] is None and d["passed"] is v.passed
    for key in ("integration_drift_m", "frame_error_m", "planned_clearance_m", "flown_clearance_m",
                "max_bound_violation_ratio", "worst_bound", "failures", "max_alt_drift_m"):
        assert key in d
    assert d["bounds"][0]["name"] == v.bounds[0].name and "ok" in d["bounds"][0] and "ratio" in d["bounds"][0]
    json.dumps(d, allow_nan=False)


def test_bounds_between_points_hold_and_are_checked(solved) -> None:
    """The default transcription keeps the speeds, angles and rates within their limits between the
    collocation points; with the bounds imposed only at the points the flight exceeds them there, and
    verification says so."""
    v = _verify(solved)
    for name in ("vertical_speed", "horizontal_airspeed", "pitch", "roll", "pitch_rate", "roll_rate"):
        b = v.bound(f"{name}_between_points")
        assert b.max_violation <= b.tolerance, (name, b)
    loose = solve_gcs_ocp(PROBLEM, REGIONS, PATH, 20, OcpOptions(transcription=TranscriptionOptions(continuous_bounds=False)))
    assert loose.ok
    vl = _verify(loose.trajectory)
    assert not vl.passed
    assert any("between_points" in f for f in vl.failures)
    sim = resimulate(loose.trajectory, PROBLEM.vehicle, TRUE_WIND)
    assert np.nanmax(sim.samples.airspeed_v_ms) > PROBLEM.limits.max_vertical_speed_ms * 1.05


def test_every_path_constraint_is_checked_between_the_points(solved) -> None:
    """Every bound and path constraint of the model has its between-the-points check, with the same
    tolerance as at the points; the default transcription passes them all."""
    v = _verify(solved)
    at_points = {b.name: b for b in v.bounds if not b.name.endswith(("_between_points", "_at_phase_change"))}
    between = {b.name.removesuffix("_between_points"): b for b in v.bounds if b.name.endswith("_between_points")}
    # integrals and the clock (the energy is checked as flown, test_energy_is_checked_as_flown)
    assert set(at_points) - set(between) <= {"energy", "energy_as_flown", "time_monotone"}
    for name, b in between.items():
        assert b.tolerance == at_points[name].tolerance, name
        assert b.ok, (name, b)
    assert v.max_between_points_ratio == max(b.ratio for b in between.values())


def test_phase_change_continuity_is_checked(solved) -> None:
    """The re-simulated climb must reach the cruise with the cruise's vertical speed (0): a climb whose
    last thrust is 2 % high arrives still climbing, and verification says so."""
    v = _verify(solved)
    assert v.bound("vertical_speed_at_phase_change").ok and v.bound("air_velocity_at_phase_change").ok
    s = solved.cruise_slice()
    T = solved.thrust_N.copy()
    T[s.start - 2:s.start] *= 1.02
    bad = _verify(solved.replace(thrust_N=T))
    assert not bad.bound("vertical_speed_at_phase_change").ok
    assert any("vertical_speed_at_phase_change" in f for f in bad.failures)
    # a cruise that ends 1 degree off the descent's hover heading: a 0.09 m/s jump of the air velocity at
    # the hover's 5.15 m/s, against 0.05 m/s allowed (0.2 degrees would pass: 0.018 m/s)
    for dpsi, ok in ((1.0, False), (0.2, True)):
        hdg = solved.heading_deg.copy()
        hdg[s.stop - 1:] += dpsi
        b = _verify(solved.replace(heading_deg=hdg)).bound("air_velocity_at_phase_change")
        assert b.ok is ok, (dpsi, b)


def test_latlon_flight_is_measured_against_the_buildings(solved) -> None:
    """The latitude/longitude flight (the one the exported files describe) has its own exact clearance,
    within the frame error of the planar flight's, and a wall across the route fails it too."""
    v = _verify(solved)
    assert abs(v.latlon_clearance_m - v.flown_clearance_m) <= v.frame_error_m + 0.05
    assert v.min_clearance_m == min(v.planned_clearance_m, v.flown_clearance_m, v.latlon_clearance_m)
    wall = shapely.box(_E + 1990, _N - 300, _E + 2010, _N + 300)      # across the first region
    w = _verify(solved, [wall])
    assert w.latlon_clearance_m < 0 and any("lat/lon re-simulated flight enters" in f for f in w.failures)
