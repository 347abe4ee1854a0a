"""Tests of uamlit.data.download against a local Socrata-like HTTP server (no real host is ever contacted)."""

from __future__ import annotations

import json
import socket
import time
from dataclasses import replace
from pathlib import Path
from typing import Callable, Iterator

import pytest

from localserver import LocalServer as _Server
from uamlit.data.download import (
    FOOT_M,
    DownloadError,
    DownloadOptions,
    HttpError,
    cache_key,
    download_tall_footprints,
    http_get,
    page_query,
    soql_where,
)
from uamlit.params import Limits

DATASET = "5zhs-2jue"

Reply = tuple[int, bytes]
Handler = Callable[[str, dict[str, str], int], Reply]


def LocalServer(reply) -> _Server:  # noqa: N802 - reads like the class it configures
    return _Server(reply, flat_query=True)


def feature(i: int) -> dict:
    lon, lat = -74.0 + i * 1e-4, 40.7
    ring = [[lon, lat], [lon + 5e-5, lat], [lon + 5e-5, lat + 5e-5], [lon, lat + 5e-5], [lon, lat]]
    return {
        "type": "Feature",
        "geometry": {"type": "MultiPolygon", "coordinates": [[ring]]},
        "properties": {"bin": str(1000000 + i), "height_roof": str(300 + i), "ground_elevation": "10"},
    }


def socrata(features: list[dict], dataset: str = DATASET) -> Handler:
    """A handler that pages ``features`` like Socrata's .geojson endpoint, honouring $limit/$offset."""

    def reply(path: str, query: dict[str, str], n: int) -> Reply:
        if path != f"/resource/{dataset}.geojson":
            return 404, b'{"code":"not_found","message":"no such dataset"}'
        limit, offset = int(query["$limit"]), int(query["$offset"])
        page = {"type": "FeatureCollection", "features": features[offset : offset + limit]}
        return 200, json.dumps(page).encode()

    return reply


@pytest.fixture(autouse=True)
def _no_proxy(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("http_proxy", "https_proxy", "HTTP_PROXY", "HTTPS_PROXY", "all_proxy", "ALL_PROXY"):
        monkeypatch.delenv(name, raising=False)


@pytest.fixture
def make_options(tmp_path: Path) -> Iterator[Callable[..., DownloadOptions]]:
    def make(server: LocalServer, **kw: object) -> DownloadOptions:
        base = dict(
            base_url=server.url, page_size=2, retries=2, backoff_s=0.001, timeout_s=2.0,
            cache_dir=tmp_path / "cache",
        )
        base.update(kw)
        return DownloadOptions(**base)  # type: ignore[arg-type]

    yield make


# --- the query -------------------------------------------------------------------------------------------


def test_default_threshold_is_min_altitude_minus_vertical_buffer() -> None:
    limits = Limits()
    options = DownloadOptions()
    assert options.min_top_m == limits.min_altitude_m - limits.vertical_buffer_m
    assert options.min_top_ft * FOOT_M == pytest.approx(options.min_top_m)
    assert options.resource_url == f"https://data.cityofnewyork.us/resource/{DATASET}.geojson"


def test_where_clause_keeps_top_amsl_or_roof_height() -> None:
    options = DownloadOptions(min_top_m=FOOT_M * 300)
    assert soql_where(options) == "(height_roof + ground_elevation) >= 300.000 OR height_roof >= 300.000"
    old = DownloadOptions(min_top_m=FOOT_M * 300, height_field="heightroof", ground_field="groundelev")
    assert soql_where(old) == "(heightroof + groundelev) >= 300.000 OR heightroof >= 300.000"


def test_where_clause_bbox_uses_within_box_in_lat_lon_order() -> None:
    options = DownloadOptions(min_top_m=FOOT_M * 300, bbox=(-74.05, 40.55, -73.7, 40.9))
    where = soql_where(options)
    assert where.startswith("((height_roof + ground_elevation) >= 300.000 OR height_roof >= 300.000) AND ")
    # north-west corner (lat_max, lon_min), then south-east corner (lat_min, lon_max)
    assert where.endswith("within_box(the_geom, 40.9, -74.05, 40.55, -73.7)")


def test_page_query_is_ordered_and_paged() -> None:
    q = page_query(DownloadOptions(page_size=10), 30)
    assert q["$order"] == ":id" and q["$limit"] == "10" and q["$offset"] == "30"


@pytest.mark.parametrize(
    "kw",
    [
        {"height_field": "height_roof) OR (1=1"},
        {"ground_field": ""},
        {"dataset": "../etc"},
        {"base_url": "ftp://example.org"},
        {"page_size": 0},
        {"retries": -1},
        {"timeout_s": 0.0},
        {"min_top_m": float("nan")},
        {"bbox": (-73.7, 40.55, -74.05, 40.9)},
        {"bbox": (-74.05, 40.55, -73.7)},
    ],
)
def test_bad_options_are_rejected(kw: dict) -> None:
    with pytest.raises(ValueError):
        DownloadOptions(**kw)


def test_cache_key_depends_on_every_part() -> None:
    q = {"$where": "x", "$offset": "0"}
    k = cache_key("http://a", DATASET, q)
    assert k == cache_key("http://a/", DATASET, dict(reversed(list(q.items()))))
    assert k != cache_key("http://b", DATASET, q)
    assert k != cache_key("http://a", "abcd-1234", q)
    assert k != cache_key("http://a", DATASET, {**q, "$offset": "2"})


# --- downloading -----------------------------------------------------------------------------------------


def test_pages_are_merged_until_a_short_page(tmp_path: Path, make_options) -> None:
    features = [feature(i) for i in range(5)]
    seen: list[str] = []
    with LocalServer(socrata(features)) as server:
        options = make_options(server)
        result = download_tall_footprints(tmp_path / "out" / "tall.geojson", options, progress=seen.append)
    assert [q["$offset"] for _, q in server.requests] == ["0", "2", "4"]
    for path, q in server.requests:
        assert path == f"/resource/{DATASET}.geojson"
        assert q["$limit"] == "2" and q["$order"] == ":id" and q["$where"] == soql_where(options)
    data = json.loads((tmp_path / "out" / "tall.geojson").read_text())
    assert data["type"] == "FeatureCollection"
    assert data["features"] == features
    assert (result.n_features, result.n_pages, result.from_cache) == (5, 3, False)
    assert result.path == tmp_path / "out" / "tall.geojson"
    assert result.where == soql_where(options) and len(result.urls) == 3
    assert seen == [
        "page 1 (offset 0): 2 footprints from network, 2 in total",
        "page 2 (offset 2): 2 footprints from network, 4 in total",
        "page 3 (offset 4): 1 footprints from network, 5 in total",
    ]


def test_exact_multiple_of_page_size_ends_with_an_empty_page(tmp_path: Path, make_options) -> None:
    with LocalServer(socrata([feature(i) for i in range(4)])) as server:
        result = download_tall_footprints(tmp_path / "t.geojson", make_options(server))
    assert len(server.requests) == 3
    assert result.n_features == 4


def test_second_call_uses_cache_and_force_redownloads(tmp_path: Path, make_options) -> None:
    features = [feature(i) for i in range(3)]
    with LocalServer(socrata(features)) as server:
        options = make_options(server)
        first = download_tall_footprints(tmp_path / "a.geojson", options)
        assert len(server.requests) == 2
        second = download_tall_footprints(tmp_path / "b.geojson", options)
        assert len(server.requests) == 2  # no network at all
        assert second.from_cache and not first.from_cache
        assert (tmp_path / "a.geojson").read_bytes() == (tmp_path / "b.geojson").read_bytes()
        forced = download_tall_footprints(tmp_path / "b.geojson", options, force=True)
        assert len(server.requests) == 4 and not forced.from_cache
        other = download_tall_footprints(tmp_path / "c.geojson", replace(options, min_top_m=120.0))
        assert len(server.requests) == 6 and not other.from_cache


def test_corrupt_cache_entry_is_fetched_again(tmp_path: Path, make_options) -> None:
    with LocalServer(socrata([feature(0)])) as server:
        options = make_options(server)
        download_tall_footprints(tmp_path / "a.geojson", options)
        (entry,) = (tmp_path / "cache").iterdir()
        entry.write_text('{"type": "FeatureColl')
        result = download_tall_footprints(tmp_path / "a.geojson", options)
    assert len(server.requests) == 2 and not result.from_cache and result.n_features == 1
    assert json.loads(entry.read_text())["type"] == "FeatureCollection"


def test_transient_errors_are_retried(tmp_path: Path, make_options) -> None:
    page = socrata([feature(0)])

    def flaky(path: str, query: dict[str, str], n: int) -> Reply:
        if n == 1:
            return 503, b"busy"
        if n == 2:
            return 429, b"slow down"
        return page(path, query, n)

    with LocalServer(flaky) as server:
        result = download_tall_footprints(tmp_path / "t.geojson", make_options(server))
    assert len(server.requests) == 3
    assert result.n_features == 1


def test_client_error_fails_at_once_with_status_and_url(tmp_path: Path, make_options) -> None:
    with LocalServer(socrata([feature(0)], dataset="abcd-1234")) as server:
        with pytest.raises(DownloadError) as info:
            download_tall_footprints(tmp_path / "t.geojson", make_options(server))
    assert len(server.requests) == 1
    message = str(info.value)
    assert "HTTP 404" in message and f"{server.url}/resource/{DATASET}.geojson" in message
    assert "\n" not in message
    assert not (tmp_path / "t.geojson").exists()


def test_failure_on_page_two_leaves_no_output_and_resumes_later(tmp_path: Path, make_options) -> None:
    features = [feature(i) for i in range(3)]
    good = socrata(features)
    broken = {"on": True}

    def fails_on_page_two(path: str, query: dict[str, str], n: int) -> Reply:
        if broken["on"] and query["$offset"] != "0":
            return 500, b"internal error"
        return good(path, query, n)

    out = tmp_path / "out"
    out.mkdir()
    target = out / "tall.geojson"
    with LocalServer(fails_on_page_two) as server:
        options = make_options(server, retries=2)
        with pytest.raises(DownloadError) as info:
            download_tall_footprints(target, options)
        assert len(server.requests) == 1 + 3  # page 1, then page 2 three times
        assert "HTTP 500" in str(info.value) and "3 attempt" in str(info.value)
        assert list(out.iterdir()) == []  # neither output nor temporary file
        target.write_text("old")
        with pytest.raises(DownloadError):
            download_tall_footprints(target, options)
        assert target.read_text() == "old"  # an existing output is untouched
        broken["on"] = False
        n_before = len(server.requests)
        result = download_tall_footprints(target, options)
        assert [q["$offset"] for _, q in server.requests[n_before:]] == ["2"]  # page 1 from the cache
    assert result.n_features == 3 and not result.from_cache
    assert json.loads(target.read_text())["features"] == features


def test_non_geojson_response_is_an_error(tmp_path: Path, make_options) -> None:
    with LocalServer(lambda p, q, n: (200, b'{"rows": []}')) as server:
        with pytest.raises(DownloadError, match="not a GeoJSON FeatureCollection"):
            download_tall_footprints(tmp_path / "t.geojson", make_options(server))
    with LocalServer(lambda p, q, n: (200, b"<html>oops")) as server:
        with pytest.raises(DownloadError, match="not valid JSON"):
            download_tall_footprints(tmp_path / "t.geojson", make_options(server))
    assert not (tmp_path / "t.geojson").exists()


def test_server_ignoring_offset_hits_max_pages(tmp_path: Path, make_options) -> None:
    full = json.dumps({"type": "FeatureCollection", "features": [feature(0), feature(1)]}).encode()
    with LocalServer(lambda p, q, n: (200, full)) as server:
        with pytest.raises(DownloadError, match="max_pages"):
            download_tall_footprints(tmp_path / "t.geojson", make_options(server, max_pages=3))
    assert len(server.requests) == 3


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_connection_errors_are_retried_then_reported() -> None:
    url = f"http://127.0.0.1:{_closed_port()}/x"
    waits: list[float] = []
    with pytest.raises(HttpError) as info:
        http_get(url, retries=3, backoff_s=0.5, timeout_s=1.0, sleep=waits.append)
    assert waits == [0.5, 1.0, 2.0]  # exponential backoff
    assert info.value.status is None
    assert url in str(info.value) and "4 attempt" in str(info.value) and "connection failed" in str(info.value)


def test_timeout_is_retried() -> None:
    def slow_first(path: str, query: dict[str, str], n: int) -> Reply:
        if n == 1:
            time.sleep(0.6)
        return 200, b"ok"

    with LocalServer(slow_first) as server:
        body = http_get(server.url + "/t", retries=1, backoff_s=0.0, timeout_s=0.2)
    assert body == b"ok"
    assert len(server.requests) == 2
