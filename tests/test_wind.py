"""Tests of uamlit.data.wind: direction convention, vector mean, and the Open-Meteo client on a local server."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from localserver import LocalServer as _Server
from uamlit.params import Params, Wind
from uamlit.data.wind import (
    OPEN_METEO_ARCHIVE_URL,
    WindDataError,
    WindQuery,
    estimate_from_response,
    fetch_openmeteo_wind,
    paper_wind,
    wind_from_hourly,
)

Reply = tuple[int, bytes]


def LocalServer(reply) -> _Server:  # noqa: N802 - reads like the class it configures
    return _Server(reply, base_path="/v1/archive")


@pytest.fixture(autouse=True)
def _no_proxy(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("http_proxy", "https_proxy", "HTTP_PROXY", "HTTPS_PROXY", "all_proxy", "ALL_PROXY"):
        monkeypatch.delenv(name, raising=False)


def recorded(speeds: list, directions: list, height: str = "10m", unit: str = "m/s") -> bytes:
    """A response in Open-Meteo's archive format (as recorded from the real API)."""
    times = [f"2024-01-01T{h:02d}:00" for h in range(len(speeds))]
    return json.dumps(
        {
            "latitude": 40.710335,
            "longitude": -73.99307,
            "generationtime_ms": 0.05,
            "utc_offset_seconds": 0,
            "timezone": "UTC",
            "timezone_abbreviation": "UTC",
            "elevation": 27.0,
            "hourly_units": {"time": "iso8601", f"wind_speed_{height}": unit, f"wind_direction_{height}": "°"},
            "hourly": {"time": times, f"wind_speed_{height}": speeds, f"wind_direction_{height}": directions},
        }
    ).encode()


def query_for(server: LocalServer, **kw: object) -> WindQuery:
    base = dict(
        latitude=40.7128, longitude=-74.006, start_date="2024-01-01", end_date="2024-01-01",
        base_url=server.url, retries=2, backoff_s=0.001, timeout_s=2.0,
    )
    base.update(kw)
    return WindQuery(**base)  # type: ignore[arg-type]


# --- constant wind and the direction convention -----------------------------------------------------------


def test_paper_wind_is_the_params_default() -> None:
    assert paper_wind() == Wind() == Params().wind


@pytest.mark.parametrize(
    ("direction", "expected"),
    [
        (180.0, (0.0, 5.0)),  # from the south: blows north
        (0.0, (0.0, -5.0)),  # from the north: blows south
        (270.0, (5.0, 0.0)),  # from the west: blows east
        (90.0, (-5.0, 0.0)),  # from the east: blows west
        (360.0, (0.0, -5.0)),
    ],
)
def test_single_hour_direction_convention(direction: float, expected: tuple[float, float]) -> None:
    east, north = wind_from_hourly([5.0], [direction])
    assert east == pytest.approx(expected[0], abs=1e-12)
    assert north == pytest.approx(expected[1], abs=1e-12)


def test_vector_mean_by_hand() -> None:
    # from the north-east at sqrt(2) m/s blows toward the south-west: (-1, -1)
    assert wind_from_hourly([math.sqrt(2.0)], [45.0]) == pytest.approx((-1.0, -1.0))
    # 4 m/s from the south and 2 m/s from the west: mean of (0, 4) and (2, 0)
    assert wind_from_hourly([4.0, 2.0], [180.0, 270.0]) == pytest.approx((1.0, 2.0))
    # opposite hours cancel
    assert wind_from_hourly([3.0, 3.0], [10.0, 190.0]) == pytest.approx((0.0, 0.0), abs=1e-12)


@pytest.mark.parametrize(
    ("speeds", "dirs", "match"),
    [
        ([], [], "no hourly"),
        ([1.0, 2.0], [0.0], "2 speeds but 1 directions"),
        ([-1.0], [0.0], "negative"),
        ([float("nan")], [0.0], "finite"),
    ],
)
def test_wind_from_hourly_rejects_bad_input(speeds: list, dirs: list, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        wind_from_hourly(speeds, dirs)


hours = st.lists(
    st.tuples(st.floats(0.0, 40.0), st.floats(0.0, 360.0)), min_size=1, max_size=30
)


@settings(max_examples=60, deadline=None)
@given(hours)
def test_vector_mean_properties(data: list[tuple[float, float]]) -> None:
    speeds = [s for s, _ in data]
    dirs = [d for _, d in data]
    east, north = wind_from_hourly(speeds, dirs)
    # never faster than the mean speed (triangle inequality)
    assert math.hypot(east, north) <= sum(speeds) / len(speeds) + 1e-9
    # turning every direction by 180 degrees reverses the mean
    e2, n2 = wind_from_hourly(speeds, [d + 180.0 for d in dirs])
    assert (e2, n2) == pytest.approx((-east, -north), abs=1e-9)


# --- the query -----------------------------------------------------------------------------------------


def test_query_defaults_and_params() -> None:
    q = WindQuery(40.6413, -73.7781, "2023-01-01", "2023-12-31", height="100m")
    assert q.base_url == OPEN_METEO_ARCHIVE_URL
    assert q.params() == {
        "latitude": "40.6413", "longitude": "-73.7781", "start_date": "2023-01-01", "end_date": "2023-12-31",
        "hourly": "wind_speed_100m,wind_direction_100m", "wind_speed_unit": "ms", "timezone": "UTC",
    }


@pytest.mark.parametrize(
    "kw",
    [
        {"latitude": 91.0},
        {"longitude": -181.0},
        {"start_date": "2024-13-01"},
        {"start_date": "2024-02-01", "end_date": "2024-01-01"},
        {"height": "80m"},
        {"base_url": "file:///etc/passwd"},
        {"retries": -1},
    ],
)
def test_bad_query_is_rejected(kw: dict) -> None:
    base = dict(latitude=40.7, longitude=-74.0, start_date="2024-01-01", end_date="2024-01-31")
    base.update(kw)
    with pytest.raises(ValueError):
        WindQuery(**base)  # type: ignore[arg-type]


# --- the client ---------------------------------------------------------------------------------------


def test_fetch_sends_the_right_query_and_averages_the_vectors() -> None:
    body = recorded([4.0, None, 2.0, 3.0], [180.0, 200.0, 270.0, None])
    with LocalServer(lambda p, q, n: (200, body)) as server:
        query = query_for(server, start_date="2024-01-01", end_date="2024-01-02")
        estimate = fetch_openmeteo_wind(query)
    assert len(server.requests) == 1
    path, params = server.requests[0]
    assert path == "/v1/archive"
    assert params == {
        "latitude": ["40.7128"], "longitude": ["-74.006"],
        "start_date": ["2024-01-01"], "end_date": ["2024-01-02"],
        "hourly": ["wind_speed_10m,wind_direction_10m"], "wind_speed_unit": ["ms"], "timezone": ["UTC"],
    }
    # hours 0 and 2 are complete: (0, 4) and (2, 0) -> (1, 2)
    assert estimate.wind.east_ms == pytest.approx(1.0)
    assert estimate.wind.north_ms == pytest.approx(2.0)
    assert (estimate.n_hours, estimate.n_missing) == (2, 2)
    assert estimate.mean_speed_ms == pytest.approx(3.0)
    assert estimate.vector_mean_speed_ms == pytest.approx(math.sqrt(5.0))
    assert estimate.steadiness == pytest.approx(math.sqrt(5.0) / 3.0)
    assert estimate.query is query


def test_fetch_100m_asks_for_the_100m_variables() -> None:
    body = recorded([6.0, 6.0], [225.0, 225.0], height="100m")
    with LocalServer(lambda p, q, n: (200, body)) as server:
        estimate = fetch_openmeteo_wind(query_for(server, height="100m"))
    assert server.requests[0][1]["hourly"] == ["wind_speed_100m,wind_direction_100m"]
    assert estimate.wind.east_ms == pytest.approx(6.0 / math.sqrt(2.0))
    assert estimate.wind.north_ms == pytest.approx(6.0 / math.sqrt(2.0))
    assert estimate.steadiness == pytest.approx(1.0)


def test_server_errors_are_retried() -> None:
    body = recorded([5.0], [180.0])

    def flaky(p: str, q: dict, n: int) -> Reply:
        return (502, b"bad gateway") if n == 1 else (200, body)

    with LocalServer(flaky) as server:
        estimate = fetch_openmeteo_wind(query_for(server))
    assert len(server.requests) == 2
    assert estimate.wind.north_ms == pytest.approx(5.0)


def test_open_meteo_error_reason_is_reported() -> None:
    reason = "Parameter 'start_date' is out of allowed range from 1940-01-01 to 2026-12-08"
    body = json.dumps({"error": True, "reason": reason}).encode()
    with LocalServer(lambda p, q, n: (400, body)) as server:
        with pytest.raises(WindDataError) as info:
            fetch_openmeteo_wind(query_for(server))
    assert len(server.requests) == 1  # a 400 is not retried
    assert reason in str(info.value) and "HTTP 400" in str(info.value)
    with LocalServer(lambda p, q, n: (200, body)) as server:
        with pytest.raises(WindDataError, match="out of allowed range"):
            fetch_openmeteo_wind(query_for(server))


def test_exhausted_retries_name_the_url() -> None:
    with LocalServer(lambda p, q, n: (503, b"down")) as server:
        query = query_for(server, retries=1)
        with pytest.raises(WindDataError) as info:
            fetch_openmeteo_wind(query)
    assert len(server.requests) == 2
    assert "HTTP 503" in str(info.value) and server.url in str(info.value)


@pytest.mark.parametrize(
    ("payload", "match"),
    [
        ([1, 2], "not a JSON object"),
        ({"latitude": 40.7}, "no 'hourly'"),
        ({"hourly": {"time": ["t0"], "wind_speed_10m": [1.0]}}, "lacks hourly wind_direction_10m"),
        (
            {"hourly": {"time": ["t0", "t1"], "wind_speed_10m": [1.0], "wind_direction_10m": [0.0, 0.0]}},
            "2 times, 1 speeds and 2 directions",
        ),
        (json.loads(recorded([None, 2.0], [10.0, None])), "no hour with both"),
        (json.loads(recorded([3.0], [10.0], unit="km/h")), "expected 'm/s'"),
        (json.loads(recorded(["fast"], [10.0])), "non-numeric"),
        (json.loads(recorded([-3.0], [10.0])), "negative"),
    ],
)
def test_malformed_responses_are_rejected(payload: object, match: str) -> None:
    query = WindQuery(40.7, -74.0, "2024-01-01", "2024-01-01", base_url="http://127.0.0.1:9/v1/archive")
    with pytest.raises(WindDataError, match=match):
        estimate_from_response(payload, query)


def test_invalid_json_body_is_rejected() -> None:
    with LocalServer(lambda p, q, n: (200, b"<html>")) as server:
        with pytest.raises(WindDataError, match="not valid JSON"):
            fetch_openmeteo_wind(query_for(server))


def test_estimate_can_replace_the_paper_wind_in_params() -> None:
    body = recorded([5.0, 5.0], [180.0, 180.0])
    with LocalServer(lambda p, q, n: (200, body)) as server:
        estimate = fetch_openmeteo_wind(query_for(server))
    params = replace(Params(), wind=estimate.wind)
    assert params.wind.vector == pytest.approx((0.0, 5.0), abs=1e-12)
