"""Tests of issue 14 (chapter 7): objectives, the energy bound, wind profiles and their Open-Meteo client,
the Pareto front on one route, and the best-altitude search."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from localserver import LocalServer
from uamlit.data import wind_profile as wp
from uamlit.data.wind import WindDataError
from uamlit.params import Wind
from uamlit.studies import beyond
from uamlit.studies.altitude import altitude_slopes, best_altitude, best_altitude_table, objective_column
from uamlit.studies.pareto import ParetoFront, front_on_route
from uamlit.trajectory.bounds import energy_lower_bound, lower_bound
from uamlit.trajectory.ocp import OcpOptions, solve_gcs_ocp

from test_ocp import PATH, PROBLEM, REGIONS, UNGUARDED, _E, _N  # the dog-leg


@pytest.fixture(scope="module")
def time_and_energy(dogleg_n20):
    # the least-energy flight without the heading guard (as the search's first solve): 195 iterations and
    # 6 s instead of 169 and 12 s with it, and 2e-6 less energy
    t = dogleg_n20
    e = solve_gcs_ocp(PROBLEM, REGIONS, PATH, 20, replace(UNGUARDED, objective="energy"))
    return t, e


# --- objectives ---------------------------------------------------------------------------------------
def test_minimum_energy_uses_no_more_energy_and_no_less_time(time_and_energy) -> None:
    t, e = time_and_energy
    assert t.ok and e.ok
    et, ee = t.trajectory.energy_MJ[-1], e.trajectory.energy_MJ[-1]
    assert ee <= et * (1 + 1e-6)
    assert e.flight_time_s >= t.flight_time_s * (1 - 1e-6)
    assert ee < 0.99 * et and e.flight_time_s > 1.05 * t.flight_time_s   # a real trade-off, not a tie


def test_energy_lower_bound_is_below_both_flights(time_and_energy) -> None:
    bound = energy_lower_bound(PROBLEM, lower_bound(PROBLEM, float(np.sum(np.linalg.norm(np.diff(PATH, axis=0), axis=1)))))
    assert bound.climb_mj == pytest.approx(2940 * 9.80665 * 140 / 0.9 / 1e6, rel=1e-3)
    for r in time_and_energy:
        assert 0 < bound.total_mj < r.trajectory.energy_MJ[-1]


def test_objective_value_and_bad_objectives() -> None:
    assert OcpOptions().objective_value(600.0, 100.0) == 600.0
    assert OcpOptions(objective="energy").objective_value(600.0, 100.0) == 100.0
    assert OcpOptions(objective="cost-index", cost_index_s_per_mj=2.0).objective_value(600.0, 100.0) == 800.0
    with pytest.raises(ValueError, match="unknown objective"):
        OcpOptions(objective="fuel")
    with pytest.raises(ValueError, match="cost index"):
        OcpOptions(objective="cost-index", cost_index_s_per_mj=-1.0)


@pytest.mark.slow
def test_pareto_front_on_a_route_is_monotone() -> None:
    t = solve_gcs_ocp(PROBLEM, REGIONS, PATH, 20)
    points = front_on_route(PROBLEM, REGIONS, PATH, (20,), (5.0, 20.0, 100.0), minimum_time=t.trajectory)
    front = ParetoFront(points, "dogleg")
    assert [p.objective for p in points] == ["time", "cost-index", "cost-index", "cost-index", "energy"]
    assert all(p.converged for p in points)
    assert front.monotone()
    df = front.table()
    assert df["time_pct"].iloc[0] == 0 and df["energy_pct"].iloc[-1] < 0
    assert front.energy_saved_pct(1e9) == pytest.approx(-df["energy_pct"].min())


# --- wind profiles ------------------------------------------------------------------------------------
def test_tabulated_profile_interpolates_by_hand() -> None:
    p = wp.TabulatedWind((10.0, 110.0, 310.0), (1.0, 3.0, 3.0), (0.0, 4.0, 8.0))
    w = p.at(60.0)                                   # halfway 10-110: (2, 2)
    assert (w.east_ms, w.north_ms) == pytest.approx((2.0, 2.0))
    w = p.at(210.0)                                  # halfway 110-310: (3, 6)
    assert (w.east_ms, w.north_ms) == pytest.approx((3.0, 6.0))
    assert p.at(0.0) == Wind(east_ms=1.0, north_ms=0.0) and p.at(5000.0) == Wind(east_ms=3.0, north_ms=8.0)
    assert p.speed(np.array([60.0, 210.0])) == pytest.approx([math.sqrt(8), math.sqrt(45)])


def test_casadi_and_numpy_profiles_agree() -> None:
    import casadi as ca

    h = ca.MX.sym("h")
    for prof in (wp.TabulatedWind((10.0, 110.0, 310.0), (1.0, 3.0, 3.0), (0.0, 4.0, 8.0)),
                 wp.PowerLawWind(Wind(east_ms=2.0, north_ms=5.0), 0.3, ground_elevation_m=5.0)):
        f = ca.Function("s", [h], [prof.speed(h)])
        for x in (-50.0, 0.0, 37.0, 150.0, 900.0, 1e4):
            assert float(f(x)) == pytest.approx(float(prof.speed(x)), rel=1e-9, abs=1e-5)


def test_power_law_by_hand_and_fit() -> None:
    p = wp.PowerLawWind(Wind(east_ms=3.0, north_ms=4.0), 0.25, reference_height_m=10.0, ground_elevation_m=20.0)
    assert p.speed(180.0) == pytest.approx(5.0 * 16 ** 0.25)          # 160 m above ground
    assert p.at(20.0).speed_ms == pytest.approx(5.0 * 0.1 ** 0.25)    # below 1 m: the 1 m wind
    heights = (30.0, 100.0, 300.0, 1000.0)
    table = wp.TabulatedWind(heights, *zip(*[(p.at(h).east_ms, p.at(h).north_ms) for h in heights]), source="law")
    fit = wp.fit_power_law(table, ground_elevation_m=20.0)
    assert fit.alpha == pytest.approx(0.25, abs=1e-9)
    assert (fit.reference.east_ms, fit.reference.north_ms) == pytest.approx((3.0, 4.0), rel=1e-9)


@pytest.mark.parametrize("kw, match", [
    (dict(altitudes_m=(10.0, 5.0), east_ms=(1, 1), north_ms=(1, 1)), "increase"),
    (dict(altitudes_m=(10.0,), east_ms=(1, 2), north_ms=(1,)), "equally many"),
    (dict(altitudes_m=(10.0,), east_ms=(float("nan"),), north_ms=(1,)), "finite"),
])
def test_bad_profiles_are_rejected(kw, match) -> None:
    with pytest.raises(ValueError, match=match):
        wp.TabulatedWind(**kw)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-20, 20), min_size=3, max_size=3), st.lists(st.floats(-20, 20), min_size=3, max_size=3),
       st.floats(-100, 2000))
def test_interpolated_wind_stays_within_its_neighbours(east, north, h) -> None:
    p = wp.TabulatedWind((0.0, 200.0, 800.0), east, north)
    w = p.at(h)
    assert min(east) - 1e-9 <= w.east_ms <= max(east) + 1e-9
    assert min(north) - 1e-9 <= w.north_ms <= max(north) + 1e-9


def test_constant_profile_reproduces_the_constant_wind_flight(time_and_energy) -> None:
    flat = time_and_energy[0]
    prof = solve_gcs_ocp(PROBLEM.with_profile(wp.TabulatedWind.constant(PROBLEM.wind)), REGIONS, PATH, 20)
    # the same NLP up to its symbols (an interpolant of h in place of a number), so IPOPT's iterates differ
    # within its tolerance (1e-4): measured 4e-6 to 3.5e-5 relative on the flight time; the energy of a
    # minimum-time flight is pinned only by the objective's tiny energy weight: 4e-5 to 1.0e-3 measured
    assert prof.flight_time_s == pytest.approx(flat.flight_time_s, rel=1e-4)
    assert prof.trajectory.energy_MJ[-1] == pytest.approx(flat.trajectory.energy_MJ[-1], rel=5e-3)
    assert prof.records[0].n_variables == flat.records[0].n_variables


@pytest.mark.slow
def test_vertical_phases_hover_in_the_wind_of_their_altitude() -> None:
    from uamlit.trajectory.verify import verify
    from uamlit.data.obstacles import FootprintSet

    law = wp.PowerLawWind(Wind(east_ms=2.0, north_ms=6.0), 0.3, ground_elevation_m=0.0)
    problem = PROBLEM.with_profile(law)
    r = solve_gcs_ocp(problem, REGIONS, PATH, 20)
    tr = r.trajectory
    vert = tr.phase != "cruise"
    assert tr.airspeed_h_ms[vert] == pytest.approx(law.speed(tr.alt_m[vert]), rel=1e-9)
    assert np.max(tr.ground_speed_ms[vert]) < 1e-6                          # hovering over the vertiport
    c = tr.cruise_xy()
    from uamlit.data.geo import true_wind
    v = verify(tr, FootprintSet.from_polygons([], lateral_buffer_m=0.0), problem.vehicle, problem.limits,
               true_wind(problem.wind, c[0], c[-1]), wind_profile=law)
    assert v.max_alt_drift_m < 0.5 and v.passed, v.failures
    # the same controls re-simulated in the constant cruise wind drift in altitude: the profile matters
    v0 = verify(tr, FootprintSet.from_polygons([], lateral_buffer_m=0.0), problem.vehicle, problem.limits,
                true_wind(problem.wind, c[0], c[-1]))
    assert v0.max_alt_drift_m >= v.max_alt_drift_m


def test_profile_must_match_the_cruise_wind() -> None:
    from dataclasses import replace

    with pytest.raises(ValueError, match="profile's wind at the cruise altitude"):
        replace(PROBLEM, wind_profile=wp.synthetic_windy())
    with pytest.raises(ValueError, match="cannot hover"):
        PROBLEM.with_profile(wp.PowerLawWind(Wind(east_ms=0.0, north_ms=60.0), 0.0))


# --- the Open-Meteo profile client --------------------------------------------------------------------
def forecast(hour_values: dict, elevation: float = 10.0, unit: str = "m/s") -> bytes:
    """A SYNTHETIC response in the documented format of Open-Meteo's forecast API (not real data)."""
    times = [f"2024-03-01T{h:02d}:00" for h in range(24)]
    hourly = {"time": times}
    units = {"time": "iso8601"}
    for name, value in hour_values.items():
        hourly[name] = [None] * 24
        hourly[name][12] = value
        units[name] = unit if name.startswith("wind_speed") else ("°" if "direction" in name else "m")
    return json.dumps({"latitude": 40.7, "longitude": -74.0, "elevation": elevation, "utc_offset_seconds": 0,
                       "timezone": "UTC", "hourly_units": units, "hourly": hourly}).encode()


SAMPLE = {"wind_speed_10m": 4.0, "wind_direction_10m": 180.0, "wind_speed_80m": 6.0, "wind_direction_80m": 180.0,
          "wind_speed_120m": 7.0, "wind_direction_120m": 270.0, "wind_speed_180m": 8.0, "wind_direction_180m": 270.0,
          "wind_speed_1000hPa": 7.5, "wind_direction_1000hPa": 270.0, "geopotential_height_1000hPa": 120.0,
          "wind_speed_925hPa": 12.0, "wind_direction_925hPa": 90.0, "geopotential_height_925hPa": 760.0}


def _query(server, **kw):
    return wp.ProfileQuery(40.7, -74.0, "2024-03-01", 12, base_url=server.url, retries=1, backoff_s=0.001,
                           timeout_s=2.0, **kw)


def test_profile_client_asks_for_the_hour_and_reads_the_levels() -> None:
    with LocalServer(lambda p, q, n: (200, forecast(SAMPLE)), flat_query=True, base_path="/v1/forecast") as srv:
        prof = wp.fetch_openmeteo_profile(_query(srv))
    _, params = srv.requests[0]
    assert params["start_date"] == params["end_date"] == "2024-03-01" and params["wind_speed_unit"] == "ms"
    assert "wind_speed_180m" in params["hourly"] and "geopotential_height_850hPa" in params["hourly"]
    # heights above ground + the 10 m elevation; 1000 hPa (120 m AMSL) lies below the 180 m level: dropped
    assert prof.altitudes_m == (20.0, 90.0, 130.0, 190.0, 760.0)
    assert (prof.east_ms[0], prof.north_ms[0]) == pytest.approx((0.0, 4.0), abs=1e-12)     # from the south
    assert (prof.east_ms[2], prof.north_ms[2]) == pytest.approx((7.0, 0.0), abs=1e-12)     # from the west
    assert (prof.east_ms[4], prof.north_ms[4]) == pytest.approx((-12.0, 0.0), abs=1e-12)   # from the east
    assert "2024-03-01T12:00" in prof.source


@pytest.mark.parametrize("reply, match", [
    ((200, forecast(SAMPLE, unit="km/h")), "expected m/s"),
    ((200, b"not json"), "not valid JSON"),
    ((400, json.dumps({"error": True, "reason": "Parameter 'hourly' is invalid"}).encode()), "is invalid"),
    ((200, forecast({"wind_speed_10m": 4.0})), "no wind at hour"),
    ((200, forecast({**SAMPLE, "wind_speed_80m": "fast"})), "not a number"),
])
def test_profile_client_errors_are_one_line(reply, match) -> None:
    with LocalServer(lambda p, q, n: reply, base_path="/v1/forecast") as srv:
        with pytest.raises(WindDataError, match=match) as exc:
            wp.fetch_openmeteo_profile(_query(srv))
    assert "\n" not in str(exc.value)


def test_profile_query_rejects_bad_input() -> None:
    for kw in (dict(date="2024-13-01"), dict(hour_utc=24), dict(latitude=95.0)):
        with pytest.raises(ValueError):
            wp.ProfileQuery(**{**dict(latitude=40.7, longitude=-74.0, date="2024-03-01"), **kw})


# --- best altitude ------------------------------------------------------------------------------------
def test_best_altitude_picks_the_least_objective_among_verified() -> None:
    curve = pd.DataFrame({"altitude_m": [136.0, 200.0, 300.0], "status": ["ok", "ok", "failed_verification"],
                          "flight_time_s": [700.0, 690.0, 600.0], "energy_MJ": [120.0, 125.0, 90.0]})
    assert best_altitude(curve).altitude_m == 200.0                       # 300 m is faster but not verified
    assert best_altitude(curve, "energy").altitude_m == 136.0
    assert best_altitude(curve, "cost-index", 10.0).objective_value == pytest.approx(1900.0)
    assert list(objective_column(curve, "cost-index", 1.0)) == [820.0, 815.0, 690.0]
    with pytest.raises(ValueError, match="no altitude"):
        best_altitude(curve.assign(status="dnc"))


def test_best_altitude_table_and_slopes_per_origin_and_wind() -> None:
    curve = pd.DataFrame({"origin": "5", "wind": "paper", "altitude_m": [136.0, 200.0, 300.0],
                          "status": ["ok", "ok", "failed_verification"], "paper_altitude": [False, True, True],
                          "flight_time_s": [680.0, 690.0, 600.0], "energy_MJ": [120.0, 125.0, 90.0]})
    both = pd.concat([curve, curve.assign(wind="windy", flight_time_s=[700.0, 695.0, 650.0])], ignore_index=True)
    best = best_altitude_table(both).set_index("wind")
    assert list(best.index) == ["paper", "windy"] and list(best["verified"]) == ["2/3", "2/3"]
    paper = best.loc["paper"]
    assert (paper["best for time, m"], paper["best for energy, m"], paper["paper's best, m"]) == (136.0, 136.0, 200.0)
    assert paper["grid"] == "136, 200, 300" and paper["time vs paper's best %"] == round(-1000 / 690, 2)
    assert best.loc["windy", "best for time, m"] == 200.0 and best.loc["windy", "time vs paper's best %"] == 0.0
    slopes = altitude_slopes(both).set_index("wind")           # the verified flights only: 136 m and 200 m
    assert slopes.loc["paper", "s per 100 m"] == pytest.approx(10 / 0.64)
    assert slopes.loc["windy", "s per 100 m"] == pytest.approx(-5 / 0.64)
    assert slopes.loc["paper", "MJ per 100 m"] == pytest.approx(5 / 0.64)


def test_origin_scenarios_are_one_table3_row_per_origin() -> None:
    assert [(s.origin_id, s.altitude_m) for s in beyond.origin_scenarios()] == [(o, 136.0) for o in "12345"]
    assert [s.origin_id for s in beyond.origin_scenarios(163.0)] == ["1"]


# --- the planar frame: scale at altitude and the wind's turn in grid axes ----------------------------
def test_planar_scale_by_hand() -> None:
    from uamlit.data.geo import scale_factor
    from uamlit.trajectory.dynamics import planar_scale, radii_of_curvature

    lat, lon = 40.70, -73.95
    k = float(scale_factor(lat, lon))
    assert planar_scale(lat, lon, 0.0) == pytest.approx(k, rel=1e-15)
    m, n = radii_of_curvature(math.radians(lat))
    r = math.sqrt(m * n)
    assert planar_scale(lat, lon, 1000.0) == pytest.approx(k * r / (r + 1000.0), rel=1e-15)
    assert 1.5e-4 < 1 - planar_scale(lat, lon, 1000.0) / k < 1.7e-4


def test_wind_turn_follows_the_convergence() -> None:
    from uamlit.data.geo import TURN_MODEL_ERROR_RAD, meridian_convergence_deg, to_latlon, wind_turn

    start, goal = np.array([_E - 15000.0, _N + 8000.0]), np.array([_E + 15000.0, _N - 8000.0])
    turn = wind_turn(start, goal)
    mid = 0.5 * (start + goal)
    assert turn.angle(*mid) == 0.0
    g0 = math.radians(float(meridian_convergence_deg(*to_latlon(*mid))))
    for p in (start, goal, mid + [3000.0, 12000.0]):
        g = math.radians(float(meridian_convergence_deg(*to_latlon(*p))))
        assert turn.angle(*p) == pytest.approx(g - g0, abs=TURN_MODEL_ERROR_RAD / 2)   # measured 2.2e-6 rad
    assert abs(turn.angle(*start)) > 1e-3                          # ~0.1 deg: metres of drift in a strong wind


def test_turning_wind_loosens_the_bound_only_slightly() -> None:
    from dataclasses import replace

    from uamlit.data.geo import wind_turn
    from uamlit.trajectory.bounds import wind_slack_ms

    flat = PROBLEM
    turned = replace(PROBLEM, wind_turn=wind_turn(PROBLEM.origin_xy, PROBLEM.destination_xy))
    eps = wind_slack_ms(turned)
    assert 0 < eps < 0.01 * PROBLEM.wind.speed_ms
    b0, b1 = lower_bound(flat, 5000.0).total_s, lower_bound(turned, 5000.0).total_s
    assert b1 <= b0 and b1 > b0 * (1 - 1e-3)


def test_solver_options_tighten_only_the_energy_objectives() -> None:
    from uamlit.params import SolverOptions

    s = SolverOptions()
    assert s.nlpsol_options()["ipopt.tol"] == 1e-4
    assert s.nlpsol_options("energy")["ipopt.tol"] == 1e-6 == s.nlpsol_options("cost-index")["ipopt.tol"]
    with pytest.raises(ValueError, match="tolerances must be positive"):
        SolverOptions(energy_tol=0.0)


@pytest.mark.realdata
def test_altitude_grid_for_an_origin_inside_an_obstacle_at_136_m(buildings) -> None:
    from uamlit.data.scenarios import Scenario
    from uamlit.pipeline import PlanningError, prepare
    from uamlit.studies.altitude import altitude_grid, obstacle_free_altitude_m

    esb = Scenario(40.74844, -73.98566, 136.0)      # the Empire State Building: inside an obstacle at 136 m
    with pytest.raises(PlanningError, match="inside obstacle"):
        prepare(esb, buildings)
    free = obstacle_free_altitude_m(esb, buildings)
    assert free > 443.0 + 50.0                       # above its own roof and the 50 m buffer
    grid = altitude_grid(esb, buildings)
    assert grid[0] == 136.0 and math.ceil(free) in grid and len(grid) == 7


def test_profile_client_rejects_units_that_are_not_an_object() -> None:
    body = json.loads(forecast(SAMPLE))
    body["hourly_units"] = "m/s"
    with LocalServer(lambda p, q, n: (200, json.dumps(body).encode()), base_path="/v1/forecast") as srv:
        with pytest.raises(WindDataError, match="hourly_units"):
            wp.fetch_openmeteo_profile(_query(srv))


@pytest.mark.slow
@pytest.mark.realdata
def test_an_energy_leaning_flight_is_verified_and_counts_its_energy(buildings) -> None:
    """Table III row 3 (136 m), its first candidate at N_cr = 40, cost index 100 s/MJ: with the guards of
    the objectives that weigh energy the flight verifies and its energy as flown is the NLP's within
    0.01 % (measured: drift 1.1 m, 0.005 %); without them (the energy and midpoint guards off, no
    smoothing) the pitch chatters between nodes and midpoints, the flight drifts beyond 5 m and its
    energy is under-counted by more than 0.2 % (measured 22.1 m and 0.41 %)."""
    from dataclasses import replace

    from uamlit.data.scenarios import table3_scenarios
    from uamlit.pipeline import PlanConfig, decompose_regions, ocp_problem, plan_candidates, prepare

    s = next(s for s in table3_scenarios() if (s.origin_id, s.altitude_m) == ("3", 136.0))
    prepared = prepare(s, buildings)
    dec = decompose_regions(prepared)
    cand = plan_candidates(prepared, dec, PlanConfig()).candidates[0]
    by_id = {int(r.id): r for r in dec.regions}
    regions = [by_id[int(i)] for i in cand.region_ids]
    guarded = OcpOptions(objective="cost-index", cost_index_s_per_mj=100.0)
    bare = replace(guarded, guards=replace(guarded.guards, energy_error_tol_j=math.inf, midpoint_error_tol_m=math.inf),
                   energy_control_smoothing=0.0)
    v, under = {}, {}
    for name, opts in (("guarded", guarded), ("bare", bare)):
        r = solve_gcs_ocp(ocp_problem(prepared), regions, cand.path, 40, opts)
        assert r.ok, name
        v[name] = prepared.verify(r.trajectory)
        under[name] = v[name].bound("energy_as_flown").max_violation / r.trajectory.energy_MJ[-1]
        print(name, f"drift {v[name].integration_drift_m:.2f} m, energy under-counted by {100 * under[name]:.3f} %",
              v[name].failures)
    assert v["guarded"].passed, v["guarded"].failures
    assert under["guarded"] < 1e-4
    assert not v["bare"].passed and v["bare"].integration_drift_m > 5.0
    assert under["bare"] > 2e-3
