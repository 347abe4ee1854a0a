import json
from contextlib import nullcontext

import pytest

from uamlit.cli import EXIT_INPUT, EXIT_OK, main

FIG3 = ["--origin", "40.82540,-73.92008", "--origin-elev", "35", "--altitude", "136"]


@pytest.fixture
def env(buildings_path, monkeypatch):
    monkeypatch.setenv("UAMLIT_BUILDINGS", str(buildings_path))


@pytest.mark.realdata
def test_plan_bl1_writes_summary_and_obstacles(env, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["plan", *FIG3, "--method", "bl1", "--out", str(out)]) == EXIT_OK
    summary = json.loads((out / "summary.json").read_text())
    assert summary["method"] == "bl1" and summary["status"] == "ok"
    assert summary["flight_time_s"] == pytest.approx(628, abs=1)
    assert summary["n_obstacles"] == 13 and summary["distance_km"] == pytest.approx(23.82, abs=0.01)
    for key in ("runtime_s", "origin", "dest", "altitude_m"):
        assert key in summary
    fc = json.loads((out / "obstacles.geojson").read_text())
    assert len(fc["features"]) == 13
    props = fc["features"][0]["properties"]
    assert {"id", "top_amsl_m"} <= set(props)
    lon, lat = fc["features"][0]["geometry"]["coordinates"][0][0][:2]
    assert -74.1 < lon < -73.7 and 40.5 < lat < 40.9


@pytest.mark.realdata
@pytest.mark.parametrize("args,message", [
    (["--origin", "40.8254", "--altitude", "136"], "cannot parse coordinate"),
    (["--origin", "40.8254,-73.92", "--altitude", "100"], "outside the permitted 136-1225"),
    (["--origin", "40.8254,-73.92", "--altitude", "1300"], "outside the permitted 136-1225"),
    (["--origin", "42.5,-73.9", "--altitude", "136"], "outside the New York City area"),
    (["--origin", "40.46,-74.25", "--altitude", "136"], "outside the building data's coverage"),
    (["--origin", "40.74844,-73.98566", "--altitude", "136"], "inside obstacle"),
    (["--origin", "40.8254,-73.92", "--altitude", "136", "--buildings", "/nonexistent.geojson"], "does not exist"),
    (["--origin", "40.8254,-73.92", "--altitude", "136", "--max-solve-wall-s", "0"], "--max-solve-wall-s must be positive"),
    (["--origin", "40.8254,-73.92", "--altitude", "136", "--polish-tol", "2"], "--polish-tol must lie between 0 and 1"),
])
def test_plan_errors_exit_nonzero_and_write_nothing(env, tmp_path, capsys, args, message):
    out = tmp_path / "run"
    with pytest.raises(SystemExit) if "cannot parse" in message else nullcontext():
        code = main(["plan", *args, "--out", str(out)])
        assert code == EXIT_INPUT
    err = capsys.readouterr().err
    assert message in err
    assert len([line for line in err.splitlines() if "error" in line]) == 1
    assert not out.exists()
    assert not list(tmp_path.iterdir())


def test_malformed_buildings_file(tmp_path, capsys):
    bad = tmp_path / "bad.geojson"
    bad.write_text("{ not json")
    out = tmp_path / "run"
    assert main(["plan", *FIG3, "--buildings", str(bad), "--out", str(out)]) == EXIT_INPUT
    assert "bad.geojson: cannot read" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.realdata
@pytest.mark.slow
def test_plan_gcs_ocp_writes_every_file(env, tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["plan", "--origin", "40.72531,-73.93393", "--origin-elev", "30", "--altitude", "163",
                 "--n-cr", "20", "--candidates", "1", "--out", str(out)])
    summary = json.loads((out / "summary.json").read_text())
    assert code == EXIT_OK and summary["status"] == "ok" and summary["method"] == "gcs-ocp"
    for name in ("trajectory.csv", "trajectory.geojson", "trajectory.czml", "trajectory.kml", "regions.geojson",
                 "candidates.geojson", "obstacles.geojson"):
        assert (out / name).stat().st_size > 0, name
    v = summary["verification"]
    assert v["passed"] and v["collision_free"] and summary["n_solves"] == 1
    assert summary["flight_time_s"] >= summary["lower_bound_s"] > 0 and summary["gap_pct"] >= 0
    import pandas as pd

    traj = pd.read_csv(out / "trajectory.csv")
    assert list(traj["phase"].unique()) == ["ascent", "cruise", "descent"]
    assert traj["alt_m"].iloc[0] == pytest.approx(30) and traj["alt_m"].iloc[-1] == pytest.approx(4)
    assert {"t_s", "lat", "lon", "east_m", "north_m", "heading_deg", "airspeed_h_ms", "airspeed_v_ms",
            "ground_speed_ms", "pitch_deg", "roll_deg", "thrust_N", "power_kW", "energy_MJ"} <= set(traj.columns)


def test_book_checks_the_building_file_before_running_anything(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("UAMLIT_BUILDINGS", raising=False)
    assert main(["book", "--buildings", str(tmp_path / "missing.geojson"), "--no-html"]) == EXIT_INPUT
    assert "does not exist" in capsys.readouterr().err
    monkeypatch.setenv("UAMLIT_BUILDINGS", str(tmp_path))
    assert main(["book", "--no-html"]) == EXIT_INPUT
    assert "is a directory, not a file" in capsys.readouterr().err


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if "error" in line]
    assert len(errors) == 1 and "Traceback" not in err, err
    return errors[0]


@pytest.mark.realdata
@pytest.mark.parametrize("args,message", [
    (["--origin", "40.8254,-73.92", "--dest-elev", "-50", "--altitude", "136"],
     "destination elevation -50 m is outside the plausible NYC range -10..200 m AMSL"),
    (["--origin", "40.8254,-73.92", "--origin-elev", "250", "--altitude", "300"], "origin elevation 250 m is outside"),
    # a negative first number is read as the value, not as an option (here: longitude first, so swapped)
    (["--origin", "-74.0022,40.7536", "--altitude", "136"], "(latitude and longitude swapped?)"),
    (["--origin", "40.8254,-73.92", "--dest", "-73.77889,40.63972", "--altitude", "136"], "destination -73.77889"),
    (["--origin", "40.8254,-73.92", "--altitude", "136", "--buildings", "{tmp}"], "is a directory, not a file"),
    (["--origin", "atlantis", "--altitude", "136"], "cannot parse coordinate or place 'atlantis'"),
])
def test_input_gaps_give_one_line_and_exit_2(env, tmp_path, capsys, args, message):
    out = tmp_path / "run"
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    with pytest.raises(SystemExit) if "atlantis" in args else nullcontext():
        assert main(["plan", *args, "--method", "bl1", "--out", str(out)]) == EXIT_INPUT
    assert message in _one_error_line(capsys)
    assert not out.exists()


@pytest.mark.realdata
def test_named_places_and_departure(env, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["plan", "--origin", "downtown-heliport", "--dest", "jfk", "--altitude", "136", "--method", "bl1",
                 "--departure", "2027-03-05T06:07:08-05:00", "--out", str(out)]) == EXIT_OK
    summary = json.loads((out / "summary.json").read_text())
    assert summary["departure_utc"].startswith("2027-03-05T11:07:08")
    assert summary["origin"] == {"lat": 40.70111, "lon": -74.00889, "elev_m": 2.1}    # the place's elevation
    assert summary["dest"] == {"lat": 40.63972, "lon": -73.77889, "elev_m": 4.0}


def test_data_info_names_the_embedded_file_and_its_vintage(capsys, monkeypatch):
    monkeypatch.delenv("UAMLIT_BUILDINGS", raising=False)
    assert main(["data", "info"]) == EXIT_OK
    out = capsys.readouterr().out
    assert "nyc_tall_buildings.parquet (embedded default)" in out and "vintage: DoITT 3D Building Model 2014" in out


def _hashes(folder):
    import hashlib

    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir()) if p.is_file()}


def test_book_for_another_flight_rejects_a_bad_origin_before_any_chapter(tmp_path, capsys, monkeypatch):
    import uamlit.book

    monkeypatch.setattr(uamlit.book, "execute_chapters", lambda *a, **k: pytest.fail("a chapter ran"))
    out = tmp_path / "book"
    # the README's old example: inside a buffered planform at 180 m
    assert main(["book", "--origin", "40.7580,-73.9855", "--altitude", "180", "--out", str(out)]) == EXIT_INPUT
    assert "inside obstacle" in _one_error_line(capsys)
    assert main(["book", "--origin", "40.8254,-73.92", "--altitude", "100", "--out", str(out)]) == EXIT_INPUT
    assert "outside the permitted 136-1225" in _one_error_line(capsys)
    assert not out.exists()


@pytest.mark.realdata
def test_book_for_another_flight_writes_only_under_its_folder(tmp_path, capsys):
    import nbformat

    from uamlit.book import NOTEBOOKS

    before = _hashes(NOTEBOOKS)
    out = tmp_path / "book"
    assert main(["book", "--origin", "origin-1", "--altitude", "150", "--chapters", "01_data", "--no-html",
                 "--out", str(out)]) == EXIT_OK
    assert _hashes(NOTEBOOKS) == before
    nb = nbformat.read(out / "notebooks" / "01_data.ipynb", as_version=4)
    injected = [c.source for c in nb.cells if "injected-parameters" in c.metadata.get("tags", [])]
    assert len(injected) == 1 and "altitude_m = 150" in injected[0]
    assert "origin_lat = 40.72531" in injected[0] and "origin_elev_m = 30" in injected[0]   # origin-1's own
    assert any(c.get("outputs") for c in nb.cells if c.cell_type == "code")
    assert (out / "_toc.yml").exists() and "01_data" in (out / "_toc.yml").read_text()
    assert "02_iris" not in (out / "_toc.yml").read_text()


@pytest.mark.parametrize("args, message", [
    (["--objective", "cost-index"], "needs --cost-index"),
    (["--objective", "energy", "--cost-index", "5"], "--cost-index needs --objective cost-index"),
    (["--objective", "cost-index", "--cost-index", "-3"], "--cost-index must be a finite number >= 0"),
    (["--objective", "cost-index", "--cost-index", "inf"], "--cost-index must be a finite number >= 0"),
    (["--wind", "open-meteo"], "needs --wind-date"),
    (["--wind", "gale"], "is not paper, calm, synthetic-windy, open-meteo or a JSON file"),
])
def test_objective_and_wind_errors_exit_nonzero_and_write_nothing(env, tmp_path, capsys, args, message):
    out = tmp_path / "run"
    assert main(["plan", *FIG3, *args, "--out", str(out)]) == EXIT_INPUT
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_unknown_objective_is_an_argparse_error(env, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["plan", *FIG3, "--objective", "fuel", "--out", str(tmp_path / "run")])
    assert exc.value.code == EXIT_INPUT
    assert "invalid choice: 'fuel'" in capsys.readouterr().err


def test_malformed_wind_profile_file(env, tmp_path, capsys):
    bad = tmp_path / "wind.json"
    bad.write_text(json.dumps({"altitudes_m": [10, 5], "east_ms": [1, 1], "north_ms": [0, 0]}))
    assert main(["plan", *FIG3, "--wind", str(bad), "--out", str(tmp_path / "run")]) == EXIT_INPUT
    assert "increase strictly" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.realdata
def test_best_altitude_on_two_altitudes_picks_the_faster(env, tmp_path, capsys):
    out = tmp_path / "best"
    code = main(["best-altitude", "--origin", "40.82540,-73.92008", "--origin-elev", "35", "--altitudes", "136,300",
                 "--workers", "1", "--out", str(out)])
    assert code == EXIT_OK
    summary = json.loads((out / "summary.json").read_text())
    curve = {r["altitude_m"]: r for r in summary["curve"]}
    assert set(curve) == {136.0, 300.0} and all(r["status"] == "ok" for r in curve.values())
    faster = min(curve, key=lambda h: curve[h]["flight_time_s"])
    assert summary["best_altitude_m"] == faster == 136.0        # 164 m less climb and descent at 1.5 m/s
    assert curve[300.0]["flight_time_s"] - curve[136.0]["flight_time_s"] > 2 * 164 / 1.5 * 0.8
    assert (out / "altitudes.csv").exists()


@pytest.mark.slow
@pytest.mark.realdata
def test_best_altitude_batch_form(env, tmp_path):
    import pandas as pd

    rows = tmp_path / "flights.csv"
    rows.write_text("origin,name,lat,lon,elev_m,altitude_m,dest_name,dest_lat,dest_lon,dest_elev_m\n"
                    "1,Greenpoint,40.72531,-73.93393,30,136,JFK,40.63972,-73.77889,4.0\n"
                    "1,Greenpoint,40.72531,-73.93393,30,150,JFK,40.63972,-73.77889,4.0\n")
    out = tmp_path / "best"
    assert main(["best-altitude", "--scenarios", str(rows), "--altitudes", "136,150", "--workers", "1",
                 "--out", str(out)]) == EXIT_OK
    best = pd.read_csv(out / "best.csv")
    curve = pd.read_csv(out / "altitudes.csv")
    assert len(best) == 1 and len(curve) == 2          # the two rows are one flight
    fastest = curve.loc[curve["flight_time_s"].idxmin(), "altitude_m"]
    assert best["best_altitude_m"].iloc[0] == fastest


def test_results_rejects_an_unknown_study_in_one_line(tmp_path, capsys):
    assert main(["results", "--studies", "table3,tables", "--out", str(tmp_path)]) == EXIT_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown study tables" in err[0] and "table3" in err[0]
    assert not any(tmp_path.iterdir())   # nothing written


# --------------------------------------------------------------------------------------------------
# uamlit traffic
# --------------------------------------------------------------------------------------------------
def _traffic_atlas(tmp_path):
    import geopandas as gpd

    from test_resolve import SITES, straight_row, vertiports

    vs = {v.id: v for v in vertiports()}
    rows = [straight_row(vs[a], vs[b], 136.0) for a in SITES for b in SITES if a != b]
    d = tmp_path / "atlas"
    d.mkdir()
    gpd.GeoDataFrame(rows, geometry="geometry", crs="EPSG:4326").to_parquet(d / "routes.parquet")
    return d


def test_traffic_generates_deconflicts_and_proves(tmp_path, capsys):
    atlas = _traffic_atlas(tmp_path)
    out = tmp_path / "traffic"
    code = main(["traffic", "--generate", "--flights-per-hour", "60", "--hours", "0.5", "--seed", "4",
                 "--atlas", str(atlas), "--out", str(out), "--workers", "0", "--no-pictures"])
    assert code == EXIT_OK
    summary = json.loads((out / "summary.json").read_text())
    assert summary["flights_requested"] == 30 and summary["losses_of_separation"] == 0
    assert json.loads(capsys.readouterr().out)["flights_flown"] == summary["flights_flown"]
    # the schedule written is read back by the file form and gives the same flights
    out2 = tmp_path / "again"
    assert main(["traffic", str(out / "schedule.csv"), "--atlas", str(atlas), "--out", str(out2), "--workers", "0",
                 "--no-pictures"]) == EXIT_OK
    assert (out / "flights.csv").read_bytes() == (out2 / "flights.csv").read_bytes()


def test_traffic_capacity_and_sensitivity_tables(tmp_path):
    import pandas as pd

    atlas = _traffic_atlas(tmp_path)
    out = tmp_path / "traffic"
    assert main(["traffic", "--generate", "--flights-per-hour", "40", "--hours", "0.5", "--atlas", str(atlas),
                 "--out", str(out), "--workers", "0", "--no-pictures", "--capacity", "20,80",
                 "--capacity-hours", "0.5", "--sensitivity"]) == EXIT_OK
    curve = pd.read_csv(out / "capacity.csv")
    assert curve["flights_per_hour"].tolist() == [20.0, 80.0] and curve["flights"].tolist() == [10, 40]
    assert (curve["losses"] == 0).all() and curve["delay_median_s"].is_monotonic_increasing
    sens = pd.read_csv(out / "sensitivity.csv")
    assert sens["rules"].tolist() == ["baseline", "horizontal 0.3 -> 0.1 NM", "pad slot 60 -> 45 s"]
    # the baseline row is the run's own flights
    flights = pd.read_csv(out / "flights.csv")
    flown = flights[flights["status"] == "flown"]
    assert sens.loc[0, "flown"] == len(flown) and sens.loc[0, "total_delay_s"] == pytest.approx(flown["delay_s"].sum())
    assert (sens["losses"] == 0).all() and sens["nasa_change_pct"].tolist()[1:] == [-7.3, -28.4]
    # or on a schedule of its own demand, over --capacity-hours
    out2 = tmp_path / "own"
    assert main(["traffic", "--generate", "--flights-per-hour", "40", "--hours", "0.5", "--atlas", str(atlas),
                 "--out", str(out2), "--workers", "0", "--no-pictures", "--sensitivity", "80",
                 "--capacity-hours", "0.5"]) == EXIT_OK
    sens2 = pd.read_csv(out2 / "sensitivity.csv")
    assert sens2["flights"].tolist() == [40, 40, 40] and sens2.loc[0, "total_delay_s"] == pytest.approx(
        curve.loc[1, "total_delay_s"])
    assert not (out2 / "capacity.csv").exists()


@pytest.mark.parametrize("rows, needle", [
    ("F1,downtown-heliport,mars,2026-06-01T12:00:00Z,0\n", "unknown dest_id 'mars'"),
    ("F1,jfk,jfk,2026-06-01T12:00:00Z,0\n", "origin"),
    ("F1,downtown-heliport,long-island-city,noon,0\n", "earliest_departure_utc"),
    ("F1,downtown-heliport,long-island-city,2026-06-01T12:00:00Z,0\n"
     "F1,downtown-heliport,long-island-city,2026-06-01T12:05:00Z,0\n", "duplicate"),
    ("F1,downtown-heliport,jfk,2026-06-01T12:00:00Z,0\n", "no flown route"),
])
def test_traffic_bad_schedule_is_one_line(tmp_path, capsys, rows, needle):
    atlas = _traffic_atlas(tmp_path)
    sched = tmp_path / "s.csv"
    sched.write_text("flight_id,origin_id,dest_id,earliest_departure_utc,priority\n" + rows)
    out = tmp_path / "out"
    assert main(["traffic", str(sched), "--atlas", str(atlas), "--out", str(out), "--workers", "0"]) == EXIT_INPUT
    err = capsys.readouterr().err.strip()
    assert needle in err and "\n" not in err and not out.exists()


def test_traffic_needs_one_source_of_demand(tmp_path, capsys):
    assert main(["traffic", "--out", str(tmp_path / "o")]) == EXIT_INPUT
    assert "SCHEDULE.csv or --generate" in capsys.readouterr().err


def test_traffic_flies_only_the_altitudes_asked(tmp_path, capsys):
    """``--altitudes`` keeps the atlas's routes at those altitudes; an altitude the atlas does not fly, or
    a list that is not numbers, is one line and exit 2, with nothing written."""
    import geopandas as gpd
    import pandas as pd

    from test_resolve import SITES, straight_row, vertiports

    vs = {v.id: v for v in vertiports()}
    rows = [straight_row(vs[a], vs[b], h) for h in (136.0, 300.0) for a in SITES for b in SITES if a != b]
    atlas = tmp_path / "atlas"
    atlas.mkdir()
    gpd.GeoDataFrame(rows, geometry="geometry", crs="EPSG:4326").to_parquet(atlas / "routes.parquet")
    base = ["traffic", "--generate", "--flights-per-hour", "60", "--hours", "0.5", "--seed", "4", "--atlas",
            str(atlas), "--workers", "0", "--no-pictures"]
    assert main(base + ["--out", str(tmp_path / "one"), "--altitudes", "300"]) == EXIT_OK
    flights = pd.read_csv(tmp_path / "one" / "flights.csv")
    assert set(flights.loc[flights["status"] == "flown", "altitude_m"]) == {300.0}
    for bad, needle in (("450", "no route at 450 m"), ("3x0", "expected comma-separated altitudes")):
        out = tmp_path / f"bad-{bad}"
        capsys.readouterr()
        assert main(base + ["--out", str(out), "--altitudes", bad]) == EXIT_INPUT
        err = capsys.readouterr().err.strip()
        assert needle in err and "\n" not in err and not out.exists()
