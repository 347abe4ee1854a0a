"""The atlas (``uamlit.studies.atlas``, ``uamlit atlas``): the task list, reason rows for pairs that cannot be
flown, resumability, the command line's one-line errors, and a real Dask scheduler with two worker
processes, one of them killed in the middle.

The flights are real GCS-OCP plans on the embedded building data between sites of the Lower Manhattan
waterfront, a few hundred metres to 2 km apart at 136 m (3-25 s each, depending on the machine's load):
the Downtown Manhattan Heliport (``data/places.csv``) and two illustrative sites (Brooklyn Bridge Park,
Governors Island); Newark airport and a Tottenville site lie outside the building data, so their pairs are
reason rows at once."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import numpy as np
import pytest

from uamlit.studies import atlas
from uamlit.studies.atlas import AtlasOptions, atlas_chunks, atlas_tasks, plan_chunk, run_atlas

REPO = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent

HEADER = "id,name,lat,lon,ground_elev_m,pads,kind,source,pads_source,check_ground,check_136,check_150,check_200"
PADS = "assumed for the test"
SITES = {
    "downtown-heliport": ("Downtown Manhattan Heliport (Pier 6)", 40.70111, -74.00889, 2.1, "heliport",
                          "FAA 5010 airport master record JRB"),
    "bbp-pier-1": ("Brooklyn Bridge Park, Pier 1", 40.6990, -73.9990, 3.0, "illustrative", "illustrative test site"),
    "governors-island": ("Governors Island, west lawn", 40.6880, -74.0190, 3.0, "illustrative",
                         "illustrative test site"),
    "newark": ("Newark Liberty International Airport", 40.69250, -74.16861, 5.5, "airport",
               "FAA airport reference point KEWR"),
    "tottenville": ("Tottenville waterfront", 40.5100, -74.2400, 3.0, "illustrative", "illustrative test site"),
}


def write_sites(path: Path, ids) -> Path:
    lines = [HEADER] + [f'{i},"{SITES[i][0]}",{SITES[i][1]},{SITES[i][2]},{SITES[i][3]},1,{SITES[i][4]},'
                        f'"{SITES[i][5]}",{PADS},free,free,free,free' for i in ids]
    path.write_text("\n".join(lines) + "\n")
    return path


def sites(tmp_path: Path, ids):
    from uamlit.data.vertiports import load_vertiports

    return load_vertiports(write_sites(tmp_path / "vertiports.csv", ids))


FLYABLE = ("downtown-heliport", "bbp-pier-1", "governors-island")
OUTSIDE = ("newark", "tottenville")


# --------------------------------------------------------------------------------------------------
# Fast: tasks, keys, reason rows
# --------------------------------------------------------------------------------------------------
def test_tasks_order_and_keys(tmp_path, buildings_path):
    vs = sites(tmp_path, ("downtown-heliport", "bbp-pier-1", "newark"))
    tasks = atlas_tasks(vs, (136.0, 200.0))
    assert len(tasks) == 3 * 2 * 2
    assert [t.key for t in tasks[:6]] == [
        "136/downtown-heliport/bbp-pier-1", "136/downtown-heliport/newark", "136/bbp-pier-1/downtown-heliport",
        "136/bbp-pier-1/newark", "136/newark/downtown-heliport", "136/newark/bbp-pier-1"]
    assert [t.key for t in tasks[6:]] == [k.replace("136/", "200/") for k in (t.key for t in tasks[:6])]
    assert len({t.key for t in tasks}) == len(tasks)
    assert atlas_tasks(vs, (136.0, 200.0)) == tasks                     # deterministic
    config = AtlasOptions(altitudes_m=(136.0,)).plan_config()
    chunks = atlas_chunks(tasks, 5, config, buildings_path)
    assert [len(c.tasks) for c in chunks] == [5, 5, 2]
    assert [t for c in chunks for t in c.tasks] == tasks
    assert [c.key for c in chunks] == [c.key for c in atlas_chunks(tasks, 5, config, buildings_path)]
    assert [c.key[:5] for c in chunks] == ["00000", "00001", "00002"]
    other = atlas_chunks(tasks, 5, AtlasOptions(objective="energy").plan_config(), buildings_path)
    assert not {c.key for c in chunks} & {c.key for c in other}          # another config, other parts
    with pytest.raises(ValueError, match="at least 2 vertiports"):
        atlas_tasks(vs[:1], (136.0,))
    with pytest.raises(ValueError, match="outside the permitted"):
        AtlasOptions(altitudes_m=(100.0,))


def test_not_flyable_pairs_are_rows_with_their_reason(tmp_path, buildings_path):
    vs = sites(tmp_path, ("downtown-heliport", "newark"))
    tasks = atlas_tasks(vs, (136.0,))
    t0 = time.perf_counter()
    rows = plan_chunk(tasks, buildings_path, AtlasOptions().plan_config())
    assert time.perf_counter() - t0 < 10
    assert [r["key"] for r in rows] == ["136/downtown-heliport/newark", "136/newark/downtown-heliport"]
    for r in rows:
        assert r["status"] == "not_flyable" and r["reason"] == "outside the data"
        assert "outside the building data" in r["message"] and "\n" not in r["message"]
        assert r["flight_time_s"] is None and r["track_wkb"] is None and r["straight_km"] > 13
    assert atlas.reason_of("the origin 40.70000,-74.00000 is enclosed by buildings at 136 m (...)") == "enclosed"
    assert atlas.reason_of("the destination lies inside obstacle 123 (buffered planform)") == "inside an obstacle"
    assert atlas.reason_of("something new") == "planning error"


def test_resume_of_reason_rows_only(tmp_path, buildings_path):
    """A whole run on a LocalCluster with pairs outside the data (fast), a part deleted, the rerun plans
    only that chunk and writes the same files."""
    vs = sites(tmp_path, ("newark", "tottenville", "downtown-heliport"))
    out = tmp_path / "atlas"
    opts = AtlasOptions(altitudes_m=(136.0,), chunk_size=2, workers=1)
    lines: list[str] = []
    # every pair has an end outside the building data
    first = run_atlas(vs, buildings_path, opts, out, progress=lines.append)
    assert len(first.routes) == 6 and set(first.routes["status"]) == {"not_flyable"}
    assert lines[-1].startswith("[" + "#" * 30 + "] 6/6 flights")
    routes, summary = (out / "routes.parquet").read_bytes(), (out / "summary.csv").read_text()
    s = pd.read_csv(out / "summary.csv")
    assert s[["altitude_m", "pairs", "ok", "not_ok", "n_outside_the_data"]].values.tolist() == [[136, 6, 0, 6, 6]]
    assert s["flight_time_median_s"].isna().all()
    parts = sorted((out / "parts").glob("*.parquet"))
    assert len(parts) == 3
    parts[1].unlink()
    again = run_atlas(vs, buildings_path, opts, out)
    assert again.planned_chunks == (parts[1].stem,)
    assert set(again.skipped_chunks) == {parts[0].stem, parts[2].stem}
    assert (out / "routes.parquet").read_bytes() == routes and (out / "summary.csv").read_text() == summary


# --------------------------------------------------------------------------------------------------
# The command line: bad input is one line and no output
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("case", ["missing", "malformed", "low", "high", "one-site", "cost-index", "unknown-site",
                                  "one-chosen", "max-iter"])
def test_cli_bad_input_one_line_no_output(tmp_path, capsys, case):
    from uamlit import cli

    csv = write_sites(tmp_path / "v.csv", ("downtown-heliport", "bbp-pier-1"))
    out = tmp_path / "out"
    argv = {"missing": ["--vertiports", str(tmp_path / "nope.csv")],
            "malformed": ["--vertiports", str(csv), "--altitudes", "136,abc"],
            "low": ["--vertiports", str(csv), "--altitudes", "100,150"],
            "high": ["--vertiports", str(csv), "--altitudes", "136,1300"],
            "one-site": ["--vertiports", str(write_sites(tmp_path / "one.csv", ("downtown-heliport",)))],
            "cost-index": ["--vertiports", str(csv), "--objective", "cost-index"],
            "unknown-site": ["--vertiports", str(csv), "--sites", "downtown-heliport,atlantis"],
            "one-chosen": ["--vertiports", str(csv), "--sites", "bbp-pier-1"],
            "max-iter": ["--vertiports", str(csv), "--max-iter", "0"]}[case]
    rc = cli.main(["atlas", *argv, "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == cli.EXIT_INPUT
    assert len(err) == 1 and err[0].startswith("uamlit: error:"), err
    expected = {"missing": "no such file", "malformed": "cannot parse", "low": "outside the permitted 136-1225",
                "high": "outside the permitted 136-1225", "one-site": "at least 2 vertiports",
                "cost-index": "--cost-index", "unknown-site": "--sites: atlantis not in",
                "one-chosen": "at least 2 vertiports", "max-iter": "--max-iter must be at least 1"}[case]
    assert expected in err[0]
    assert not out.exists()


# --------------------------------------------------------------------------------------------------
# Slow: real flights, resumability, and a killed worker
# --------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def reference(tmp_path_factory, buildings_path):
    """The 6 flights among the three waterfront sites at 136 m, chunk size 1, on a LocalCluster."""
    tmp = tmp_path_factory.mktemp("atlas-ref")
    vs = sites(tmp, FLYABLE)
    out = tmp / "atlas"
    res = run_atlas(vs, buildings_path, AtlasOptions(altitudes_m=(136.0,), chunk_size=1, workers=2), out)
    return vs, out, res


@pytest.mark.slow
def test_flights_rows_and_resume(reference, tmp_path, buildings_path):
    vs, ref_out, res = reference
    r = res.routes
    assert r["key"].tolist() == [t.key for t in atlas_tasks(vs, (136.0,))]
    assert (r["status"] == "ok").all() and r["verified"].all() and (r["reason"] == "ok").all()
    # certified: within the 1 % certificate tolerance of the lower bound (from Governors Island the
    # calibrated stop ends 1.5-2.2 % above it: ok and verified, not certified)
    assert r["certified"].tolist() == (r["gap_pct"] <= 1.0).tolist() and r["certified"].sum() >= 4
    assert (r["flight_time_s"] >= r["lower_bound_s"]).all()
    assert (r["flown_km"] >= r["straight_km"] - 1e-3).all()
    assert r.crs.to_epsg() == 4326 and r.geometry.has_z.all()
    for g, t, h in zip(r.geometry, r["track_t_s"], r["altitude_m"]):
        z = [c[2] for c in g.coords]
        assert len(t) == len(z) and t[0] == 0.0 and list(t) == sorted(t) and max(z) <= h + 0.5
    assert not set(atlas.TIMING_COLUMNS[1:]) & set(r.columns)           # no run time in the routes
    back = atlas.read_routes(ref_out / "routes.parquet")
    pd.testing.assert_frame_equal(pd.DataFrame(back.drop(columns="geometry")),
                                  pd.DataFrame(r.drop(columns="geometry")), check_dtype=False)
    # resume: delete one part, the rerun plans only that chunk and writes the same routes file
    out = tmp_path / "atlas"
    shutil.copytree(ref_out, out)
    parts = sorted((out / "parts").glob("*.parquet"))
    victim = parts[2]
    victim.unlink()
    again = run_atlas(vs, buildings_path, AtlasOptions(altitudes_m=(136.0,), chunk_size=1, workers=1), out)
    assert again.planned_chunks == (victim.stem,) and len(again.skipped_chunks) == 5
    assert (out / "routes.parquet").read_bytes() == (ref_out / "routes.parquet").read_bytes()
    assert (out / "summary.csv").read_bytes() == (ref_out / "summary.csv").read_bytes()


def _parts(out: Path) -> list[Path]:
    return sorted((out / "parts").glob("*.parquet")) if (out / "parts").is_dir() else []


def _start(cmd, log: Path) -> subprocess.Popen:
    fh = open(log, "wb")
    return subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT, cwd=REPO, start_new_session=True)


@pytest.mark.slow
def test_killed_worker_gives_the_complete_identical_atlas(reference, tmp_path):
    """A real scheduler and two workers as separate processes; one worker is killed (SIGKILL) after the
    first chunk is written; the atlas is complete and identical to the LocalCluster's."""
    vs, ref_out, _ = reference
    csv = write_sites(tmp_path / "vertiports.csv", FLYABLE)
    sched_file = tmp_path / "scheduler.json"
    out = tmp_path / "atlas"
    procs: list[subprocess.Popen] = []
    try:
        procs.append(_start([str(VENV_BIN / "dask"), "scheduler", "--port", "0", "--no-dashboard",
                             "--scheduler-file", str(sched_file)], tmp_path / "scheduler.log"))
        deadline = time.time() + 60
        while not (sched_file.is_file() and sched_file.stat().st_size):
            assert time.time() < deadline, (tmp_path / "scheduler.log").read_text()
            time.sleep(0.2)
        time.sleep(0.2)
        address = json.loads(sched_file.read_text())["address"]
        workers = [_start([str(VENV_BIN / "dask"), "worker", address, "--nworkers", "1", "--nthreads", "1",
                           "--no-nanny", "--no-dashboard"], tmp_path / f"worker{i}.log") for i in range(2)]
        procs += workers
        from distributed import Client

        with Client(address, timeout=60) as c:
            c.wait_for_workers(2, timeout=120)
        run = _start([str(VENV_BIN / "uamlit"), "atlas", "--vertiports", str(csv), "--altitudes", "136",
                      "--out", str(out), "--scheduler", address, "--chunk-size", "1"], tmp_path / "atlas.log")
        procs.append(run)
        deadline = time.time() + 900
        while not _parts(out):
            assert run.poll() is None, (tmp_path / "atlas.log").read_text()
            assert time.time() < deadline
            time.sleep(0.1)
        n_at_kill = len(_parts(out))
        os.kill(workers[0].pid, signal.SIGKILL)
        workers[0].wait(timeout=30)
        rc = run.wait(timeout=1200)
        log = (tmp_path / "atlas.log").read_text()
        assert rc == 0, log
        assert n_at_kill < 6
        assert len(_parts(out)) == 6
        got = atlas.read_routes(out / "routes.parquet")
        want = atlas.read_routes(ref_out / "routes.parquet")
        pd.testing.assert_frame_equal(pd.DataFrame(got.drop(columns="geometry")),
                                      pd.DataFrame(want.drop(columns="geometry")))
        assert got.geometry.to_wkb().tolist() == want.geometry.to_wkb().tolist()
        assert (out / "routes.parquet").read_bytes() == (ref_out / "routes.parquet").read_bytes()
        assert (out / "summary.csv").read_bytes() == (ref_out / "summary.csv").read_bytes()
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.kill()
                try:
                    p.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    pass


# --------------------------------------------------------------------------------------------------
# What chapter 8 shows: the pair table and the best altitude per pair (synthetic routes)
# --------------------------------------------------------------------------------------------------
def _toy_routes():
    import pandas as pd

    rows = []
    times = {("a", "b"): (300.0, 290.0), ("b", "a"): (310.0, 310.0005), ("a", "c"): (400.0, None)}
    for (o, d), (t136, t200) in times.items():
        for h, t in ((136.0, t136), (200.0, t200)):
            rows.append({"origin_id": o, "dest_id": d, "altitude_m": h, "status": "ok" if t else "not_flyable",
                         "flight_time_s": t})
    return pd.DataFrame(rows)


def test_pair_matrix_is_origin_by_destination_with_gaps_blank():
    from uamlit.studies.atlas import pair_matrix

    m = pair_matrix(_toy_routes(), 200.0)
    assert list(m.index) == list(m.columns) == ["a", "b", "c"]
    assert m.loc["a", "b"] == 290.0 and np.isnan(m.loc["a", "c"]) and np.isnan(m.loc["a", "a"])


def test_best_altitude_saves_against_the_lowest_and_ties_keep_the_lower():
    from uamlit.studies.atlas import best_altitudes

    best = best_altitudes(_toy_routes()).set_index(["origin_id", "dest_id"])
    assert best.loc[("a", "b"), "best_altitude_m"] == 200.0
    assert best.loc[("a", "b"), "saved_s"] == pytest.approx(10.0)
    assert best.loc[("a", "b"), "saved_pct"] == pytest.approx(100 * 10 / 300)
    assert best.loc[("b", "a"), "best_altitude_m"] == 136.0      # 0.5 ms slower higher up: a tie
    assert best.loc[("a", "c"), "best_altitude_m"] == 136.0      # not flown at 200 m


def test_atlas_pictures_draw_the_flown_routes():
    import geopandas as gpd
    import matplotlib
    import shapely

    matplotlib.use("Agg")
    from uamlit.data.vertiports import load_vertiports
    from uamlit.report import maps, plots
    from uamlit.studies.atlas import best_altitudes, pair_matrix

    sites = [v for v in load_vertiports() if v.id in ("downtown-heliport", "jfk", "laguardia")]
    df = _toy_routes().replace({"a": "downtown-heliport", "b": "jfk", "c": "laguardia"})
    line = shapely.LineString([(-74.0, 40.70, 2.0), (-73.9, 40.68, 136.0), (-73.78, 40.64, 4.0)])
    routes = gpd.GeoDataFrame(df, geometry=[line] * len(df), crs="EPSG:4326")
    html = maps.atlas_map(routes, sites).get_root().render()
    assert html.count("L.polyline") == int((routes["status"] == "ok").sum())
    assert "136 m" in html and "200 m" in html and "Downtown Manhattan Heliport" in html
    ax = plots.pair_matrix_axes(pair_matrix(routes, 136.0))
    assert [t.get_text() for t in ax.get_xticklabels()] == ["downtown-heliport", "jfk", "laguardia"]
    ax = plots.altitude_savings_axes(best_altitudes(routes))
    assert len(ax.patches) == 3


def test_the_atlas_plans_with_plans_budget() -> None:
    """The atlas's GCS-OCP solves get ``uamlit plan``'s budget by default (as the committed atlas was
    planned), any other when set (``uamlit atlas --max-iter``); below 1 is refused."""
    from uamlit.cli import build_parser
    from uamlit.pipeline import GCS_OCP_MAX_ITERATIONS

    assert AtlasOptions().plan_config().ocp_options().solver.max_iterations == GCS_OCP_MAX_ITERATIONS
    assert AtlasOptions(max_iterations=300).plan_config().ocp_options().solver.max_iterations == 300
    with pytest.raises(ValueError, match="at least 1"):
        AtlasOptions(max_iterations=0)
    base = ["atlas", "--vertiports", "v.csv", "--out", "atlas"]
    assert build_parser().parse_args(base).max_iter is None
    assert build_parser().parse_args(base + ["--max-iter", "200"]).max_iter == 200
    # the search's solve budget: 6 per flight in the atlas, 10 in uamlit plan
    from uamlit.pipeline import PlanConfig

    assert AtlasOptions().plan_config().max_solves == 6 and PlanConfig().max_solves == 10
    assert build_parser().parse_args(base + ["--max-solves", "3"]).max_solves == 3
    with pytest.raises(ValueError, match="solve budget"):
        AtlasOptions(max_solves=0)


def test_the_atlas_guards_on_demand_unless_asked() -> None:
    """The atlas plans as ``uamlit plan`` does, the heading guard on demand (the committed atlas was
    planned so); ``guard_on_demand=False`` (``uamlit atlas --guard-always``) keeps it on every solve."""
    from uamlit.cli import build_parser
    from uamlit.pipeline import PlanConfig

    assert AtlasOptions().plan_config().guard_on_demand is True and PlanConfig().guard_on_demand is True
    assert AtlasOptions(guard_on_demand=False).plan_config().guard_on_demand is False
    base = ["atlas", "--vertiports", "v.csv", "--out", "atlas"]
    assert build_parser().parse_args(base + ["--guard-always"]).guard_always is True
    assert build_parser().parse_args(base).guard_always is False


#: Committed atlas rows the test below re-plans: a Queens pair at each altitude, a flight across Lower
#: Manhattan's towers (several regions), and a pair outside the building data (a reason row).
SAMPLE_KEYS = ("200/flushing/jamaica", "300/east-34th-street-heliport/coney-island", "450/laguardia/jfk",
               "200/downtown-heliport/newark")


@pytest.mark.slow
@pytest.mark.realdata
def test_a_sample_of_the_committed_atlas_replans_bit_identically(buildings_path) -> None:
    """``uamlit atlas`` from an empty cache rebuilds the committed atlas bit-identically (issue 23): a
    sample of its rows, re-planned with the defaults (:class:`AtlasOptions`) as a worker plans them, equals
    the committed rows in every column, the track's WKB included (the numbers are written at the
    precision that is stable: ms, mm, 1e-7 degrees)."""
    from uamlit.batch import cached_buildings
    from uamlit.data.vertiports import DEFAULT_VERTIPORTS, load_vertiports

    routes, _ = atlas.read_atlas()
    assert sorted(routes["altitude_m"].unique()) == list(AtlasOptions().altitudes_m)
    tasks = {t.key: t for t in atlas_tasks(load_vertiports(DEFAULT_VERTIPORTS), AtlasOptions().altitudes_m)}
    assert list(routes["key"]) == list(tasks)                 # every pair, in the task order
    data, config = cached_buildings(buildings_path), AtlasOptions().plan_config()
    ours = atlas.routes_frame([atlas._part_frame([atlas.plan_task(tasks[k], data, config)]) for k in SAMPLE_KEYS])
    ref = routes.set_index("key").loc[list(SAMPLE_KEYS)].reset_index()
    assert set(ref["status"]) == {"ok", "not_flyable"}
    cols = [c for c in atlas.ROUTE_COLUMNS if c != "track_t_s"]
    pd.testing.assert_frame_equal(pd.DataFrame(ours[cols]), pd.DataFrame(ref[cols]), check_exact=True)

    def times(df):
        return [None if v is None else [float(x) for x in v] for v in df["track_t_s"]]

    assert times(ours) == times(ref)
    assert [g.wkb if g is not None else None for g in ours.geometry] == \
        [g.wkb if g is not None else None for g in ref.geometry]
