"""Deconfliction over a small route library: pad slots, delays, priorities, the limit, and the run's
files re-checked from tracks.csv. The routes are straight climbs, cruises and descents between real
vertiports, written as an atlas's routes.parquet (the format `uamlit atlas` writes) and read back."""

from __future__ import annotations

import json

import geopandas as gpd
import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st
import shapely

from uamlit.data.geo import to_latlon, to_planar
from uamlit.data.vertiports import load_vertiports
from uamlit.traffic.demand import FlightRequest
from uamlit.traffic.resolve import PadBook, ResolveOptions, resolve
from uamlit.traffic.routes import route_library
from uamlit.traffic.run import read_tracks, run_traffic, TrafficOptions
from uamlit.traffic.separation import check_separation

SITES = ("downtown-heliport", "east-34th-street-heliport", "long-island-city", "brooklyn-navy-yard")
T0 = pd.Timestamp("2026-06-01T12:00:00Z")


def vertiports():
    return tuple(v for v in load_vertiports("data/vertiports.csv") if v.id in SITES)


def straight_row(o, d, alt, speed=25.0, climb_s=60.0, margin=3.0):
    e, n = to_planar(np.array([o.lat, d.lat]), np.array([o.lon, d.lon]))
    length = float(np.hypot(e[1] - e[0], n[1] - n[0]))
    k = np.linspace(0, 1, 12)
    east, north = e[0] + k * (e[1] - e[0]), n[0] + k * (n[1] - n[0])
    t_cr = climb_s + k * length / speed
    t = np.concatenate([[0.0], t_cr, [t_cr[-1] + climb_s]])
    ee, nn = np.concatenate([[e[0]], east, [e[1]]]), np.concatenate([[n[0]], north, [n[1]]])
    zz = np.concatenate([[o.ground_elev_m], np.full(12, alt), [d.ground_elev_m]])
    lat, lon = to_latlon(ee, nn)
    return {"key": f"{alt:g}/{o.id}/{d.id}", "altitude_m": float(alt), "origin_id": o.id, "dest_id": d.id,
            "status": "ok", "verified": True, "certified": True, "flight_time_s": float(t[-1]),
            "energy_MJ": 50.0, "track_margin_m": margin, "track_t_s": [round(float(x), 2) for x in t],
            "geometry": shapely.LineString(np.column_stack([np.round(lon, 7), np.round(lat, 7), zz]))}


@pytest.fixture(scope="module")
def atlas_dir(tmp_path_factory):
    vs = {v.id: v for v in vertiports()}
    rows = [straight_row(vs[a], vs[b], alt) for a in SITES for b in SITES if a != b for alt in (136.0, 200.0)]
    rows.append({**straight_row(vs[SITES[0]], vs[SITES[1]], 150.0), "status": "dnc", "verified": False})
    d = tmp_path_factory.mktemp("atlas")
    gpd.GeoDataFrame(rows, geometry="geometry", crs="EPSG:4326").to_parquet(d / "routes.parquet")
    return d


def req(fid, o, d, minute=0.0, priority=0):
    return FlightRequest(fid, o, d, T0 + pd.Timedelta(minutes=minute), priority)


def test_library_reads_only_flown_and_verified_routes(atlas_dir):
    lib = route_library(atlas_dir)
    assert len(lib.routes) == 4 * 3 * 2 and (SITES[0], SITES[1], 150.0) not in lib.routes
    r = lib.options(SITES[0], SITES[1])
    assert [x.altitude_m for x in r] == [136.0, 200.0]        # equal times: lower first
    assert r[0].ascent_s == pytest.approx(60.0) and r[0].descent_s == pytest.approx(60.0)
    assert r[0].track.margin_m == pytest.approx(3.02)


def test_pad_book_slots_and_columns():
    book = PadBook({"a": 1}, 60.0)
    assert book.free_pad("a", 0.0, (0.0, 60.0)) == 0
    book.book("a", 0, 0.0, (0.0, 60.0))
    assert book.free_pad("a", 59.0, (59.0, 70.0)) is None        # inside the slot
    assert book.free_pad("a", 61.0, (61.0, 120.0)) == 0
    # a landing at 100 whose descent (40 s) overlaps the take-off's climb column
    assert book.free_pad("a", 100.0, (50.0, 100.0)) is None


def test_same_route_same_time_is_delayed_until_separated(atlas_dir):
    lib = route_library(atlas_dir)
    res = resolve([req("F1", SITES[0], SITES[1]), req("F2", SITES[0], SITES[1])], lib, vertiports())
    f1, f2 = sorted(res.flights, key=lambda f: f.request.flight_id)
    assert f1.delay_s == 0 and f1.cause == "none"
    assert f2.delay_s > 0 and f2.cause != "none"
    # in trail at 25 m/s the en-route minimum plus both margins needs >= 22.5 s, past the terminal area
    assert f2.delay_s >= (555.6 + 6.04) / 25.0


def test_priority_goes_first(atlas_dir):
    lib = route_library(atlas_dir)
    res = resolve([req("F1", SITES[0], SITES[1]), req("F2", SITES[0], SITES[1], priority=1)], lib, vertiports())
    by = {f.request.flight_id: f for f in res.flights}
    assert by["F2"].delay_s == 0 and by["F1"].delay_s > 0


def test_max_delay_leaves_flights_unflown_with_a_reason(atlas_dir):
    lib = route_library(atlas_dir)
    reqs = [req(f"F{i}", SITES[0], SITES[1]) for i in range(6)]
    res = resolve(reqs, lib, vertiports(), ResolveOptions(max_delay_s=60.0))
    assert res.unscheduled and all("within 60 s" in u.reason for u in res.unscheduled)
    assert len(res.flights) + len(res.unscheduled) == 6


def test_run_writes_files_and_reproves_separation(atlas_dir, tmp_path):
    lib = route_library(atlas_dir)
    rng = np.random.default_rng(3)
    reqs = []
    for i in range(40):
        o, d = rng.choice(len(SITES), 2, replace=False)
        reqs.append(req(f"F{i:03d}", SITES[o], SITES[d], int(rng.integers(0, 30 * 60)) / 60.0))
    run = run_traffic(reqs, lib, vertiports(), tmp_path / "out", TrafficOptions(workers=0, pictures=True))
    s = run.summary
    assert s["flights_requested"] == 40 and s["losses_of_separation"] == 0
    files = {p.name for p in (tmp_path / "out").iterdir()}
    assert {"flights.csv", "tracks.csv", "pairs.csv", "summary.json", "timings.json", "schedule.csv",
            "traffic.czml", "traffic_map.html"} <= files
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["losses_of_separation"] == 0
    # a re-check from the files alone: the same pairs, zero losses, and the pads slotted
    fl = pd.read_csv(tmp_path / "out" / "flights.csv")
    tr, _ = read_tracks(tmp_path / "out" / "tracks.csv", fl)
    assert set(tr) == set(fl.loc[fl.status == "flown", "flight_id"])
    for site in SITES:
        ops = sorted([*pd.to_datetime(fl.loc[fl.origin_id == site, "departure_utc"]),
                      *pd.to_datetime(fl.loc[fl.dest_id == site, "arrival_utc"])])
        pads = next(v.pads for v in vertiports() if v.id == site)
        # never more operations within any 60 s than the site has pads
        for k in range(len(ops)):
            inside = [x for x in ops if ops[k] <= x < ops[k] + pd.Timedelta(seconds=60)]
            assert len(inside) <= pads
    # the same run again gives the same files (no run time in them)
    run2 = run_traffic(reqs, lib, vertiports(), tmp_path / "out2", TrafficOptions(workers=0, pictures=False))
    for name in ("flights.csv", "tracks.csv", "pairs.csv"):
        assert (tmp_path / "out" / name).read_bytes() == (tmp_path / "out2" / name).read_bytes()
    assert run2.summary == s


def test_losses_are_found_when_the_resolver_is_bypassed(atlas_dir):
    """The global check is not a formality: two flights forced onto one route at once lose separation."""
    lib = route_library(atlas_dir)
    r = lib.options(SITES[0], SITES[2])[0]
    b = lib.options(SITES[2], SITES[0])[0]
    sep = check_separation({"A": r.track.shifted(0.0), "B": b.track.shifted(0.0)}, {"A": {}, "B": {}})
    assert sep.n_losses == 1


def test_traffic_figures_draw_what_they_are_given(atlas_dir):
    import matplotlib

    matplotlib.use("Agg")
    from uamlit.report import plots
    from uamlit.traffic.run import capacity_curve, demand_at_median_delay, flights_frame

    lib = route_library(atlas_dir)
    curve = capacity_curve(lib, vertiports(), [20, 60], hours=0.5)
    assert list(curve["flights"]) == [10, 30] and (curve["losses"] == 0).all()
    ax = plots.capacity_axes(curve)
    assert len(ax.lines) == 3 and list(ax.lines[0].get_xdata()) == [20.0, 60.0]
    # the knee interpolates between the rates measured, None when never reached
    fake = pd.DataFrame({"flights_per_hour": [100, 200], "delay_median_s": [100.0, 500.0]})
    assert demand_at_median_delay(fake) == pytest.approx(150.0)
    assert demand_at_median_delay(fake, 900.0) is None
    res = resolve([req(f"F{i}", SITES[i % 2], SITES[2]) for i in range(6)], lib, vertiports())
    fl = flights_frame(res)
    ax = plots.pad_use_axes(fl, {v.id: v.pads for v in vertiports()})
    assert {t.get_text() for t in ax.get_legend().get_texts()} >= {SITES[0], SITES[1], SITES[2]}
    pairs = pd.DataFrame({"min_horizontal_m": [600.0, 900.0, np.inf]})
    ax = plots.separation_axes(pairs, 555.6, 152.4)
    assert sum(p.get_height() for p in ax.patches) == 2


@pytest.mark.slow
def test_the_proof_on_dask_worker_processes_is_the_proof_in_process(atlas_dir):
    from dask.distributed import Client, LocalCluster

    from uamlit.traffic.run import flight_sites, flights_frame, tracks_frame

    lib = route_library(atlas_dir)
    reqs = [req(f"F{i:02d}", SITES[i % 4], SITES[(i + 1 + i // 4) % 4], i / 3.0) for i in range(24)
            if SITES[i % 4] != SITES[(i + 1 + i // 4) % 4]]
    res = resolve(reqs, lib, vertiports())
    fl = flights_frame(res)
    tr, _ = read_tracks(tracks_frame(res), fl, res.epoch_utc)
    alone = check_separation(tr, flight_sites(fl, vertiports()))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        spread = check_separation(tr, flight_sites(fl, vertiports()), client=client, chunk_size=3)
        assert len(client.scheduler_info()["workers"]) == 2
    assert alone.n_pairs_checked > 6 and alone.n_losses == 0
    pd.testing.assert_frame_equal(alone.pairs, spread.pairs)


def test_opposite_flows_take_the_layer_that_arrives_earliest(tmp_path):
    vs = {v.id: v for v in vertiports()}
    a, b = SITES[0], SITES[2]
    rows = [straight_row(vs[o], vs[d], alt, climb_s=60.0 + (alt - 136.0) / 1.5)
            for o, d in ((a, b), (b, a)) for alt in (136.0, 300.0)]
    gpd.GeoDataFrame(rows, geometry="geometry", crs="EPSG:4326").to_parquet(tmp_path / "routes.parquet")
    lib = route_library(tmp_path)
    res = resolve([req("F1", a, b), req("F2", b, a)], lib, vertiports())
    by = {f.request.flight_id: f for f in res.flights}
    assert by["F1"].route.altitude_m == 136.0 and by["F1"].cause == "none"
    # head-on at 136 m the second would wait for the first to land; 164 m higher it leaves at once
    f2 = by["F2"]
    assert f2.route.altitude_m == 300.0 and f2.altitude_changed and f2.delay_s == 0.0
    assert f2.cause == "separation" and f2.conflict_with == "F1"
    assert f2.arrival_delay_s == pytest.approx(2 * 164.0 / 1.5)


def test_rule_sensitivity_is_the_cli_table_and_reuses_a_given_baseline(atlas_dir):
    from uamlit.traffic.run import flights_frame, rule_sensitivity, study_point, study_row

    lib, vs = route_library(atlas_dir), vertiports()
    reqs = [req(f"F{i}", SITES[i % 2], SITES[2 + i % 2], minute=i / 4) for i in range(12)]
    table = rule_sensitivity(reqs, lib, vs)
    assert table["rules"].tolist() == ["baseline", "horizontal 0.3 -> 0.1 NM", "pad slot 60 -> 45 s"]
    assert (table["losses"] == 0).all() and table["flights"].tolist() == [12, 12, 12]
    base = study_point(reqs, lib, vs)
    assert table.loc[0, "total_delay_s"] == base["total_delay_s"]
    assert base == study_row(flights_frame(resolve(reqs, lib, vs)), check_separation(
        *_tracks_and_sites(reqs, lib, vs)))
    # a baseline given is used as it is, not recomputed
    fake = {**base, "total_delay_s": 2 * base["total_delay_s"] + 10.0}
    again = rule_sensitivity(reqs, lib, vs, baseline=fake)
    assert again.loc[0, "total_delay_s"] == fake["total_delay_s"]
    assert again.loc[1:, "total_delay_s"].tolist() == table.loc[1:, "total_delay_s"].tolist()


def _tracks_and_sites(reqs, lib, vs):
    from uamlit.traffic.run import flight_sites, flights_frame, tracks_frame

    res = resolve(reqs, lib, vs)
    fl = flights_frame(res)
    tr, _ = read_tracks(tracks_frame(res), fl, res.epoch_utc)
    return tr, flight_sites(fl, vs)


def _sites_of(flights):
    from uamlit.data.geo import to_planar

    xy = {}
    for v in vertiports():
        e, n = to_planar(np.array([v.lat]), np.array([v.lon]))
        xy[v.id] = (float(e[0]), float(n[0]))
    return {f.request.flight_id: {s: xy[s] for s in (f.request.origin_id, f.request.dest_id)} for f in flights}


def test_a_blocked_pair_is_flown_the_other_way_round_when_that_delays_less(atlas_dir):
    """Long Island City to the Navy Yard, then the Navy Yard to East 34th Street, both asked at noon: in
    priority order the second waits 170 s for the first to land; the other way round the first waits
    40 s. The swap keeps that order, and the global exact check finds no loss of separation."""
    lib = route_library(atlas_dir)
    reqs = [req("F1", SITES[2], SITES[3]), req("F2", SITES[3], SITES[1])]
    greedy = {f.request.flight_id: f for f in resolve(reqs, lib, vertiports()).flights}
    assert greedy["F1"].delay_s == 0 and greedy["F2"].delay_s == pytest.approx(170.0)
    assert greedy["F2"].cause == "separation" and greedy["F2"].conflict_with == "F1"
    res = resolve(reqs, lib, vertiports(), ResolveOptions(swap_blocked=True))
    by = {f.request.flight_id: f for f in res.flights}
    assert (res.n_swaps_tried, res.n_swaps_kept) == (1, 1)
    assert by["F2"].delay_s == 0 and by["F1"].delay_s == pytest.approx(40.0) and by["F1"].conflict_with == "F2"
    assert [f.request.flight_id for f in res.flights] == ["F2", "F1"]
    sep = check_separation({f.request.flight_id: f.track for f in res.flights}, _sites_of(res.flights))
    assert sep.n_losses == 0


@settings(max_examples=12, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.sampled_from([(a, b) for a in SITES for b in SITES if a != b]),
                          st.sampled_from((0.0, 0.25, 0.5, 1.0, 2.0))), min_size=2, max_size=7))
def test_the_swap_pass_never_adds_delay_nor_a_loss(atlas_dir, schedule):
    """On random schedules the swap pass never raises the summed arrival delay of the flights, flies the
    same flights, and the global exact check finds no loss of separation."""
    lib = route_library(atlas_dir)
    reqs = [req(f"F{i}", o, d, minute) for i, ((o, d), minute) in enumerate(schedule)]
    plain = resolve(reqs, lib, vertiports())
    res = resolve(reqs, lib, vertiports(), ResolveOptions(swap_blocked=True))
    assert sorted(f.request.flight_id for f in res.flights) == sorted(f.request.flight_id for f in plain.flights)
    assert sum(f.arrival_delay_s for f in res.flights) <= sum(f.arrival_delay_s for f in plain.flights) + 1e-9
    assert res.n_swaps_kept <= res.n_swaps_tried
    sep = check_separation({f.request.flight_id: f.track for f in res.flights}, _sites_of(res.flights))
    assert sep.n_losses == 0
