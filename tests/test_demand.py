"""The demand of uamlit.traffic.demand: the schedule file (one-line errors, the write-read round trip, a
hypothesis property over random schedules) and the random schedule (its count, window, pairs, determinism,
the gravity weights and the priority share, checked statistically with fixed seeds), on the sites of the
committed data/vertiports.csv."""

from __future__ import annotations

import math
import re
from datetime import datetime, timedelta, timezone
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import stats

from uamlit.data.vertiports import DEFAULT_VERTIPORTS, Vertiport, load_vertiports
from uamlit.traffic.demand import (SCHEDULE_COLUMNS, DemandOptions, FlightRequest, ScheduleError, demand_table,
                                   generate_schedule, pair_weights, read_schedule, write_schedule)

HEADER = ",".join(SCHEDULE_COLUMNS)
SITES: tuple[Vertiport, ...] = load_vertiports(DEFAULT_VERTIPORTS)
IDS = [v.id for v in SITES]
PADS = {v.id: v.pads for v in SITES}
ALL_PAIRS = [(o, d) for o in IDS for d in IDS if o != d]


def utc(text: str) -> pd.Timestamp:
    return pd.Timestamp(text).tz_convert("UTC")


def write(tmp_path: Path, text: str, name: str = "schedule.csv") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def schedule_error(path: Path) -> str:
    with pytest.raises(ScheduleError) as info:
        read_schedule(path, SITES)
    message = str(info.value)
    assert "\n" not in message, message
    assert str(path) in message, message
    return message


def test_the_committed_sites_are_what_the_tests_assume() -> None:
    assert "jfk" in PADS and "newark" in PADS and "downtown-heliport" in PADS
    assert len(IDS) > 10 and len(set(PADS.values())) > 1   # different pad counts: the gravity model is not uniform


# --------------------------------------------------------------------------------------------------
# Reading: good files
# --------------------------------------------------------------------------------------------------
def test_read_keeps_file_order_converts_offsets_to_utc_and_defaults_priority(tmp_path) -> None:
    path = write(tmp_path, f"{HEADER}\n"
                           "B2,jfk,newark,2026-06-01T15:00:07+02:00,1\n"
                           "A1, newark , jfk ,2026-06-01T12:30:00Z,\n"
                           "C3,downtown-heliport,jfk,2026-06-01T08:00:00-04:00,-2\n")
    got = read_schedule(path, SITES)
    assert [q.flight_id for q in got] == ["B2", "A1", "C3"]
    assert got[0] == FlightRequest("B2", "jfk", "newark", utc("2026-06-01T13:00:07Z"), 1)
    assert got[1] == FlightRequest("A1", "newark", "jfk", utc("2026-06-01T12:30:00Z"), 0)
    assert got[2].earliest_departure_utc == utc("2026-06-01T12:00:00Z") and got[2].priority == -2
    for q in got:
        assert str(q.earliest_departure_utc.tz) == "UTC"


def test_the_priority_column_is_optional(tmp_path) -> None:
    path = write(tmp_path, "flight_id,origin_id,dest_id,earliest_departure_utc\nX,jfk,newark,2026-06-01T12:00:00Z\n")
    assert read_schedule(path, SITES) == (FlightRequest("X", "jfk", "newark", utc("2026-06-01T12:00:00Z")),)


# --------------------------------------------------------------------------------------------------
# Reading: one line per problem
# --------------------------------------------------------------------------------------------------
GOOD_ROW = "F1,jfk,newark,2026-06-01T12:00:00Z,0"

BAD_ROWS = {
    "unknown origin": ("F1,atlantis,newark,2026-06-01T12:00:00Z,0", ["data row 1", "'F1'", "unknown origin_id",
                                                                     "'atlantis'", "known:"]),
    "unknown destination": ("F1,jfk,jfkk,2026-06-01T12:00:00Z,0", ["unknown dest_id", "'jfkk'", "did you mean 'jfk'"]),
    "origin is destination": ("F1,jfk,jfk,2026-06-01T12:00:00Z,0", ["origin and destination", "'jfk'"]),
    "not a time": ("F1,jfk,newark,tomorrow at noon,0", ["earliest_departure_utc", "not an ISO 8601 time"]),
    "now is not a time": ("F1,jfk,newark,now,0", ["not an ISO 8601 time"]),
    "naive time": ("F1,jfk,newark,2026-06-01T12:00:00,0", ["no time zone", "time zone is needed"]),
    "date only": ("F1,jfk,newark,2026-06-01,0", ["time zone is needed"]),
    "priority a word": ("F1,jfk,newark,2026-06-01T12:00:00Z,high", ["priority", "'high'", "not an integer"]),
    "priority a fraction": ("F1,jfk,newark,2026-06-01T12:00:00Z,1.5", ["priority", "not an integer"]),
    "priority with underscore": ("F1,jfk,newark,2026-06-01T12:00:00Z,1_0", ["not an integer"]),
    "empty flight id": (" ,jfk,newark,2026-06-01T12:00:00Z,0", ["data row 1", "empty flight_id"]),
    "empty origin": ("F1,,newark,2026-06-01T12:00:00Z,0", ["empty origin_id"]),
}


@pytest.mark.parametrize("case", sorted(BAD_ROWS))
def test_a_bad_row_is_one_line_naming_the_file_the_row_and_the_problem(tmp_path, case) -> None:
    row, words = BAD_ROWS[case]
    message = schedule_error(write(tmp_path, f"{HEADER}\n{row}\n"))
    for word in words:
        assert word in message, (word, message)


def test_a_bad_row_further_down_names_its_data_row(tmp_path) -> None:
    path = write(tmp_path, f"{HEADER}\n{GOOD_ROW}\nF2,jfk,newark,2026-06-01T12:00:00Z,0\n"
                           "F3,jfk,mars,2026-06-01T12:00:00Z,0\n")
    message = schedule_error(path)
    assert "data row 3 (flight 'F3')" in message and "'mars'" in message


def test_an_unknown_site_names_only_a_few_known_ones(tmp_path) -> None:
    message = schedule_error(write(tmp_path, f"{HEADER}\nF1,atlantis,newark,2026-06-01T12:00:00Z,0\n"))
    named = [i for i in IDS if f" {i}," in message or f" {i} " in message]
    assert 1 <= len(named) <= 5, message
    assert f"and {len(IDS) - 5} more" in message


def test_a_duplicate_flight_id_names_both_rows(tmp_path) -> None:
    message = schedule_error(write(tmp_path, f"{HEADER}\n{GOOD_ROW}\nF2,jfk,newark,2026-06-01T12:00:00Z,0\n"
                                             "F1,newark,jfk,2026-06-01T13:00:00Z,0\n"))
    assert "data row 3" in message and "repeats data row 1" in message and "duplicate" in message


def test_a_missing_column_is_named(tmp_path) -> None:
    message = schedule_error(write(tmp_path, "flight_id,origin_id,earliest_departure_utc\n"
                                             "F1,jfk,2026-06-01T12:00:00Z\n"))
    assert "missing column" in message and "dest_id" in message and "origin_id," not in message.split("(")[0]


def test_an_empty_schedule_is_refused(tmp_path) -> None:
    assert "no flight request" in schedule_error(write(tmp_path, f"{HEADER}\n"))


def test_a_missing_file_is_named(tmp_path) -> None:
    assert "no such schedule file" in schedule_error(tmp_path / "nowhere.csv")


@pytest.mark.parametrize("content", [b"", b"\xff\xfe\x00\x81\x00binary\x00\xff", None],
                         ids=["empty", "binary", "folder"])
def test_a_file_that_is_not_a_csv_is_one_line(tmp_path, content) -> None:
    path = tmp_path / "schedule.csv"
    if content is None:
        path.mkdir()
    else:
        path.write_bytes(content)
    assert "cannot read the schedule file as CSV" in schedule_error(path)


def test_a_text_file_that_is_not_a_schedule_says_which_columns_are_missing(tmp_path) -> None:
    message = schedule_error(write(tmp_path, '{"flights": [1, 2, 3]}\n'))
    assert "missing column(s) flight_id, origin_id, dest_id, earliest_departure_utc" in message


# --------------------------------------------------------------------------------------------------
# Writing and the round trip
# --------------------------------------------------------------------------------------------------
def test_write_then_read_is_the_identity_and_times_are_utc_to_the_second(tmp_path) -> None:
    schedule = generate_schedule(SITES, ALL_PAIRS, DemandOptions(flights_per_hour=40, hours=2, seed=5,
                                                                 priority_share=0.3))
    path = write_schedule(schedule, tmp_path / "out" / "schedule.csv")
    assert read_schedule(path, SITES) == schedule
    lines = path.read_text().splitlines()
    assert lines[0] == HEADER and len(lines) == len(schedule) + 1
    stamp = re.compile(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ")
    assert all(stamp.fullmatch(line.split(",")[3]) for line in lines[1:])
    assert [p.name for p in path.parent.iterdir()] == ["schedule.csv"]   # no temporary file left


def test_write_formats_an_offset_time_in_utc_with_z(tmp_path) -> None:
    t = pd.Timestamp(datetime(2026, 6, 1, 15, 0, 7, tzinfo=timezone(timedelta(hours=2))))
    path = write_schedule([FlightRequest("M1", "jfk", "newark", t, 1)], tmp_path / "s.csv")
    assert path.read_text() == f"{HEADER}\nM1,jfk,newark,2026-06-01T13:00:07Z,1\n"


@pytest.mark.parametrize("case", ["empty", "duplicate", "fraction"])
def test_write_refuses_what_read_would_not_read_back(tmp_path, case) -> None:
    t = utc("2026-06-01T12:00:00Z")
    requests = {"empty": [],
                "duplicate": [FlightRequest("A", "jfk", "newark", t), FlightRequest("A", "newark", "jfk", t)],
                "fraction": [FlightRequest("A", "jfk", "newark", t + pd.Timedelta(milliseconds=250))]}[case]
    path = tmp_path / "s.csv"
    with pytest.raises(ScheduleError) as info:
        write_schedule(requests, path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message
    words = {"empty": "no flight request", "duplicate": "duplicate flight id", "fraction": "fraction of a second"}
    assert words[case] in message
    assert not path.exists()


_ID_CHARS = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_.:/ ,\"'#"
_OFFSETS = [timezone(timedelta(minutes=m)) for m in (-600, -330, -240, 0, 60, 120, 345, 720, 840)]


@st.composite
def schedules(draw) -> list[tuple[FlightRequest, str]]:
    """Valid schedules: distinct ids (with commas, quotes and inner spaces), pairs of the committed sites,
    whole-second times in several offsets, each with the text of its time as a file may hold it."""
    ids = draw(st.lists(st.text(_ID_CHARS, min_size=1, max_size=12).filter(lambda s: s == s.strip()),
                        min_size=1, max_size=25, unique=True))
    out = []
    for fid in ids:
        o, d = draw(st.sampled_from(ALL_PAIRS))
        local = draw(st.datetimes(min_value=datetime(1990, 1, 1), max_value=datetime(2100, 12, 31),
                                  timezones=st.sampled_from(_OFFSETS))).replace(microsecond=0)
        zulu = local.astimezone(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
        text = local.isoformat() if draw(st.booleans()) else zulu
        out.append((FlightRequest(fid, o, d, pd.Timestamp(local), draw(st.integers(-3, 3))), text))
    return out


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(schedules())
def test_random_valid_schedules_round_trip(tmp_path, rows) -> None:
    requests = tuple(q for q, _ in rows)
    # a file written by hand, times with their offsets
    frame = pd.DataFrame([(q.flight_id, q.origin_id, q.dest_id, text, str(q.priority)) for q, text in rows],
                         columns=list(SCHEDULE_COLUMNS))
    by_hand = tmp_path / "by_hand.csv"
    frame.to_csv(by_hand, index=False)
    assert read_schedule(by_hand, SITES) == requests
    # and the file of write_schedule
    written = write_schedule(requests, tmp_path / "written.csv")
    back = read_schedule(written, SITES)
    assert back == requests
    assert all(str(q.earliest_departure_utc.tz) == "UTC" for q in back)


# --------------------------------------------------------------------------------------------------
# FlightRequest and DemandOptions
# --------------------------------------------------------------------------------------------------
def test_a_flight_request_is_stored_in_utc_and_checks_itself() -> None:
    q = FlightRequest("A", "jfk", "newark", pd.Timestamp("2026-06-01T08:00:00-04:00"), np.int64(2))
    assert str(q.earliest_departure_utc.tz) == "UTC" and q.earliest_departure_utc.hour == 12
    assert q.priority == 2 and type(q.priority) is int
    t = utc("2026-06-01T12:00:00Z")
    for bad, words in [(dict(earliest_departure_utc=pd.Timestamp("2026-06-01T12:00:00")), "time zone is needed"),
                       (dict(earliest_departure_utc="2026-06-01T12:00:00Z"), "not a time"),
                       (dict(dest_id="jfk"), "origin and destination"),
                       (dict(priority=True), "not an integer"),
                       (dict(priority=1.0), "not an integer"),
                       (dict(flight_id=""), "flight_id"),
                       (dict(flight_id=" A"), "surrounding spaces")]:
        fields = dict(flight_id="A", origin_id="jfk", dest_id="newark", earliest_departure_utc=t) | bad
        with pytest.raises(ValueError, match=words) as info:
            FlightRequest(**fields)
        assert "\n" not in str(info.value)


@pytest.mark.parametrize("bad, words", [
    (dict(flights_per_hour=0.0), "flights_per_hour"), (dict(flights_per_hour=-5.0), "flights_per_hour"),
    (dict(flights_per_hour=math.nan), "flights_per_hour"), (dict(flights_per_hour=math.inf), "flights_per_hour"),
    (dict(hours=0.0), "hours"), (dict(hours=math.inf), "hours"), (dict(hours="3"), "not a number"),
    (dict(priority_share=-0.01), "priority_share"), (dict(priority_share=1.5), "priority_share"),
    (dict(priority_share=math.nan), "priority_share"),
    (dict(start_utc="noon"), "not an ISO 8601 time"), (dict(start_utc="2026-06-01T12:00:00"), "time zone is needed"),
    (dict(start_utc="2026-06-01T12:00:00.5Z"), "whole second"),
    (dict(seed=-1), "seed"), (dict(seed=1.5), "seed"),
    (dict(flights_per_hour=0.1, hours=1.0), "no flight"),
])
def test_demand_options_refuse_bad_values_with_one_line(bad, words) -> None:
    with pytest.raises(ValueError, match=words) as info:
        DemandOptions(**bad)
    assert "\n" not in str(info.value)


def test_demand_options_defaults() -> None:
    o = DemandOptions()
    assert (o.flights_per_hour, o.hours, o.seed, o.priority_share) == (330.0, 3.0, 1, 0.05)
    assert o.n_flights == 990 and o.start == utc("2026-06-01T12:00:00Z")
    assert DemandOptions(start_utc="2026-06-01T14:00:00+02:00").start == o.start


# --------------------------------------------------------------------------------------------------
# The gravity model
# --------------------------------------------------------------------------------------------------
def test_pair_weights_are_the_pad_products_normalised_over_the_given_pairs() -> None:
    w = pair_weights(SITES, ALL_PAIRS)
    assert list(w) == ALL_PAIRS and math.isclose(sum(w.values()), 1.0, rel_tol=1e-12)
    total = sum(PADS[o] * PADS[d] for o, d in ALL_PAIRS)
    for (o, d), p in w.items():
        assert math.isclose(p, PADS[o] * PADS[d] / total, rel_tol=1e-12)
    # over a subset: only those pairs, renormalised
    few = [("jfk", "newark"), ("newark", "jfk"), ("red-hook", "jamaica")]
    assert pair_weights(SITES, few) == pytest.approx({few[0]: 16 / 36, few[1]: 16 / 36, few[2]: 4 / 36})


@pytest.mark.parametrize("pairs, words", [([], "no flyable pair"),
                                          ([("jfk", "atlantis")], "unknown vertiport 'atlantis'"),
                                          ([("jfk", "jfk")], "same site"),
                                          ([("jfk", "newark"), ("jfk", "newark")], "given twice"),
                                          (["jfk"], "not an (origin_id, dest_id) pair")])
def test_pair_weights_refuse_bad_pairs(pairs, words) -> None:
    with pytest.raises(ValueError) as info:
        pair_weights(SITES, pairs)
    assert words in str(info.value) and "\n" not in str(info.value)
    with pytest.raises(ValueError):
        generate_schedule(SITES, pairs, DemandOptions(flights_per_hour=10, hours=1))


# --------------------------------------------------------------------------------------------------
# The random schedule
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("rate, hours, n", [(330.0, 3.0, 990), (100.0, 2.5, 250), (333.3, 1.0, 333), (7.0, 0.5, 4)])
def test_the_schedule_has_exactly_n_flights_sorted_inside_the_window(rate, hours, n) -> None:
    o = DemandOptions(flights_per_hour=rate, hours=hours, seed=3)
    s = generate_schedule(SITES, ALL_PAIRS, o)
    assert len(s) == n
    times = [q.earliest_departure_utc for q in s]
    end = o.start + pd.Timedelta(hours=hours)
    assert all(o.start <= t < end for t in times)
    assert times == sorted(times)
    assert all(t.microsecond == 0 and t.nanosecond == 0 and str(t.tz) == "UTC" for t in times)
    assert [q.flight_id for q in s] == [f"F{k:04d}" for k in range(1, n + 1)]


def test_ids_widen_past_9999_flights() -> None:
    s = generate_schedule(SITES, ALL_PAIRS, DemandOptions(flights_per_hour=12345, hours=1))
    assert s[0].flight_id == "F00001" and s[-1].flight_id == "F12345"


def test_a_one_second_window_keeps_the_draw_order() -> None:
    o = DemandOptions(flights_per_hour=36000.0, hours=1 / 3600, seed=8)
    s = generate_schedule(SITES, ALL_PAIRS, o)
    assert len(s) == 10 and {q.earliest_departure_utc for q in s} == {o.start}
    # the documented draws: seconds, then pairs (exact integer cumulative weights), then priorities
    rng = np.random.default_rng(8)
    rng.integers(0, 1, size=10, dtype=np.int64)
    cum = np.cumsum([PADS[a] * PADS[b] for a, b in ALL_PAIRS])
    which = np.searchsorted(cum, rng.random(10, dtype=np.float64) * cum[-1], side="right")
    assert [(q.origin_id, q.dest_id) for q in s] == [ALL_PAIRS[i] for i in which]


def test_only_the_given_pairs_are_flown() -> None:
    few = [("jfk", "newark"), ("laguardia", "downtown-heliport"), ("st-george", "hunts-point")]
    s = generate_schedule(SITES, few, DemandOptions(flights_per_hour=200, hours=1))
    assert {(q.origin_id, q.dest_id) for q in s} == set(few)


def test_the_same_seed_gives_the_same_schedule_and_another_seed_another() -> None:
    o = DemandOptions(flights_per_hour=120, hours=1, seed=42)
    a = generate_schedule(SITES, ALL_PAIRS, o)
    b = generate_schedule(list(SITES), list(ALL_PAIRS), DemandOptions(flights_per_hour=120, hours=1, seed=42))
    assert a == b
    c = generate_schedule(SITES, ALL_PAIRS, DemandOptions(flights_per_hour=120, hours=1, seed=43))
    assert c != a and len(c) == len(a)
    assert [q.earliest_departure_utc for q in c] != [q.earliest_departure_utc for q in a]
    assert [(q.origin_id, q.dest_id) for q in c] != [(q.origin_id, q.dest_id) for q in a]


def test_a_golden_schedule_pins_the_stream() -> None:
    """The first flights of the default options, as written by this version: a change of the draws (their
    order, dtypes, the pair lookup) changes them."""
    s = generate_schedule(SITES, ALL_PAIRS)
    assert len(s) == 990
    head = [(q.flight_id, q.origin_id, q.dest_id, q.earliest_departure_utc.isoformat(), q.priority) for q in s[:2]]
    assert head == [("F0001", "west-30th-street-heliport", "laguardia", "2026-06-01T12:00:22+00:00", 0),
                    ("F0002", "jamaica", "long-island-city", "2026-06-01T12:00:29+00:00", 0)]


N_LARGE = 30000


@pytest.fixture(scope="module")
def large() -> tuple[FlightRequest, ...]:
    return generate_schedule(SITES, ALL_PAIRS, DemandOptions(flights_per_hour=N_LARGE / 2, hours=2, seed=2026,
                                                             priority_share=0.2))


def _chi2_p(counts: np.ndarray, probabilities: np.ndarray) -> float:
    expected = probabilities * counts.sum()
    return float(stats.chi2.sf(((counts - expected) ** 2 / expected).sum(), df=len(counts) - 1))


def test_pair_frequencies_follow_the_gravity_weights(large) -> None:
    w = pair_weights(SITES, ALL_PAIRS)
    index = {p: i for i, p in enumerate(w)}
    counts = np.bincount([index[(q.origin_id, q.dest_id)] for q in large], minlength=len(w)).astype(float)
    p = np.array(list(w.values()))
    assert counts.sum() == N_LARGE
    assert _chi2_p(counts, p) > 1e-3
    # per pair: within 4.5 standard errors (462 pairs: a false alarm has probability < 0.4 %)
    z = (counts - N_LARGE * p) / np.sqrt(N_LARGE * p * (1 - p))
    assert np.abs(z).max() < 4.5
    # the test can fail: uniform pairs are rejected
    assert _chi2_p(counts, np.full(len(w), 1 / len(w))) < 1e-6
    # a pair of 4-pad sites is flown about 4 times as often as a pair of 2-pad sites (16 against 4)
    big = [i for (o, d), i in index.items() if PADS[o] == PADS[d] == 4]
    small = [i for (o, d), i in index.items() if PADS[o] == PADS[d] == 2]
    assert 3.0 < counts[big].mean() / counts[small].mean() < 5.0   # 16/4 = 4 expected


def test_departures_are_uniform_over_the_window(large) -> None:
    start = DemandOptions().start
    seconds = np.array([(q.earliest_departure_utc - start).total_seconds() for q in large])
    assert stats.kstest(seconds / 7200.0, "uniform").pvalue > 1e-3


def test_the_priority_share(large) -> None:
    share = np.mean([q.priority for q in large])
    assert set(q.priority for q in large) == {0, 1}
    assert abs(share - 0.2) < 4 * math.sqrt(0.2 * 0.8 / N_LARGE)
    none = generate_schedule(SITES, ALL_PAIRS, DemandOptions(flights_per_hour=300, hours=1, priority_share=0.0))
    every = generate_schedule(SITES, ALL_PAIRS, DemandOptions(flights_per_hour=300, hours=1, priority_share=1.0))
    assert {q.priority for q in none} == {0} and {q.priority for q in every} == {1}


# --------------------------------------------------------------------------------------------------
# The demand table
# --------------------------------------------------------------------------------------------------
def test_demand_table_counts_flights_per_origin_and_hour() -> None:
    s = generate_schedule(SITES, ALL_PAIRS)   # 990 flights over 3 h from 12:00Z
    table = demand_table(s)
    assert list(table.columns) == [0, 1, 2] and table.index.name == "origin_id"
    assert list(table.index) == sorted({q.origin_id for q in s})
    assert int(table.to_numpy().sum()) == 990
    for origin in ("jfk", "red-hook"):
        for h in range(3):
            lo = utc("2026-06-01T12:00:00Z") + pd.Timedelta(hours=h)
            hi = lo + pd.Timedelta(hours=1)
            assert table.loc[origin, h] == sum(q.origin_id == origin and lo <= q.earliest_departure_utc < hi for q in s)


def test_demand_table_with_a_start_and_empty_hours() -> None:
    t = utc("2026-06-01T12:10:00Z")
    s = [FlightRequest("A", "jfk", "newark", t), FlightRequest("B", "jfk", "newark", t + pd.Timedelta(hours=3)),
         FlightRequest("C", "newark", "jfk", t + pd.Timedelta(minutes=5))]
    table = demand_table(s, start_utc="2026-06-01T11:00:00Z")
    assert table.loc["jfk"].tolist() == [0, 1, 0, 0, 1] and table.loc["newark"].tolist() == [0, 1, 0, 0, 0]
    assert demand_table(s).loc["jfk"].tolist() == [1, 0, 0, 1]
    with pytest.raises(ValueError, match="before the start"):
        demand_table(s, start_utc="2026-06-01T13:00:00Z")
    assert demand_table([]).empty
