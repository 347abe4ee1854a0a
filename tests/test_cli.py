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
    assert main(["book", "--no-html"]) == EXIT_INPUT
    assert "no building file given" in capsys.readouterr().err
