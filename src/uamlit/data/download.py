"""Download the tall NYC building footprints from NYC Open Data (Socrata SODA API).

The paper takes its obstacles from the NYC Open Data *Building Footprints* dataset. Only a building whose
roof can reach the lowest cruise altitude after the vertical buffer is added can ever be an obstacle, so
only those footprints are fetched. With the paper's values (:class:`uamlit.params.Limits`) that is a top of
at least ``h_min - L_v = 136 - 50 = 86`` m above mean sea level.

The height filter
-----------------
The dataset gives the roof height (``height_roof``, older exports ``heightroof``) and the ground elevation
(``ground_elevation``, older ``groundelev``), both in **feet**. With ``T`` the threshold converted to feet,
the SoQL ``$where`` clause is::

    (height_roof + ground_elevation) >= T OR height_roof >= T

The first branch is the top above mean sea level. The second keeps a footprint whose roof height alone
reaches ``T``: when the ground elevation is missing (null) the sum is null and the first branch is false,
so without it such a tall building would be dropped silently. Because ground elevations in NYC are
nearly always positive, the second branch adds almost nothing else.

An optional bounding box ``(lon_min, lat_min, lon_max, lat_max)`` adds
``AND within_box(the_geom, lat_max, lon_min, lat_min, lon_max)``: SoQL's ``within_box`` takes the
north-west corner then the south-east corner, each as *latitude, longitude* (the conventional order, not
GeoJSON's).

Paging, retries, cache
----------------------
Pages of ``$limit`` features are requested from the ``.geojson`` resource endpoint at growing ``$offset``
with the stable order ``$order=:id`` (Socrata's row id), until a page holds fewer than ``$limit``
features. Each page is cached under ``cache_dir`` in a file named by a hash of (base URL, dataset, the
page's full query), so a repeated call needs no network, and a download that failed part-way resumes at
the first missing page. Connection errors, timeouts and HTTP 429/5xx are retried with exponential backoff;
any other HTTP error fails at once. The pages are merged into one GeoJSON FeatureCollection, written
atomically (:func:`uamlit.io.atomic_write_bytes`): a failure never leaves a partial output file.
"""

from __future__ import annotations

import hashlib
import http.client
import json
import math
import re
import time
import urllib.error
import urllib.parse
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

from uamlit import __version__
from uamlit.io import atomic_write_bytes
from uamlit.params import Limits

#: Metres per (international) foot; the dataset's heights are in feet.
FOOT_M = 0.3048
#: NYC Open Data's Socrata host.
NYC_OPEN_DATA_URL = "https://data.cityofnewyork.us"
#: Dataset id of the current Building Footprints dataset.
BUILDING_FOOTPRINTS_DATASET = "5zhs-2jue"

_USER_AGENT = f"uamlit/{__version__}"
_FIELD_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_DATASET_RE = re.compile(r"^[a-z0-9]{4}-[a-z0-9]{4}$")
_RETRY_STATUS = frozenset({429}) | frozenset(range(500, 600))


def default_min_top_m(limits: Limits | None = None) -> float:
    """Lowest top (m AMSL) a building can have and still be an obstacle: ``h_min - L_v`` (86 m in the paper)."""
    limits = limits or Limits()
    return limits.min_altitude_m - limits.vertical_buffer_m


class DownloadError(Exception):
    """A download failed; the message names the URL or file and the cause in one line."""


class HttpError(DownloadError):
    """An HTTP GET failed for good (after the retries, or at once for a non-retryable status).

    ``status`` is the HTTP status, or ``None`` when no response arrived (connection error, timeout);
    ``body`` is the response body of the last attempt (empty without a response).
    """

    def __init__(self, message: str, *, url: str, status: int | None, body: bytes = b"") -> None:
        super().__init__(message)
        self.url = url
        self.status = status
        self.body = body


@dataclass(frozen=True)
class DownloadOptions:
    """What to download and how. Defaults fetch the current NYC dataset with the paper's threshold.

    ``retries`` is the number of extra attempts after the first one (so ``retries=4`` means up to five
    requests per page); the wait before extra attempt ``k`` (``k = 0, 1, ...``) is ``backoff_s * 2**k``.
    ``cache_dir`` is resolved against the current working directory at call time.
    """

    base_url: str = NYC_OPEN_DATA_URL
    dataset: str = BUILDING_FOOTPRINTS_DATASET
    page_size: int = 50_000
    #: Threshold on the top above mean sea level, metres (default ``h_min - L_v``).
    min_top_m: float = field(default_factory=default_min_top_m)
    height_field: str = "height_roof"
    ground_field: str = "ground_elevation"
    #: Geometry column used by the bounding-box filter.
    geometry_field: str = "the_geom"
    retries: int = 4
    backoff_s: float = 1.0
    timeout_s: float = 120.0
    cache_dir: Path = Path("data/cache")
    #: Optional (lon_min, lat_min, lon_max, lat_max), degrees WGS84.
    bbox: tuple[float, float, float, float] | None = None
    #: Safety stop against a server that ignores ``$offset``.
    max_pages: int = 1000

    def __post_init__(self) -> None:
        if not re.match(r"^https?://[^\s/]+", self.base_url):
            raise ValueError(f"base_url {self.base_url!r} is not an http(s) URL")
        if not _DATASET_RE.match(self.dataset):
            raise ValueError(f"dataset {self.dataset!r} is not a Socrata dataset id like 'abcd-1234'")
        for name in ("height_field", "ground_field", "geometry_field"):
            value = getattr(self, name)
            if not _FIELD_RE.match(value):
                raise ValueError(f"{name} {value!r} is not a plain SoQL column name")
        if self.page_size < 1:
            raise ValueError(f"page_size must be at least 1, got {self.page_size}")
        if not math.isfinite(self.min_top_m):
            raise ValueError(f"min_top_m must be a finite number, got {self.min_top_m}")
        if self.retries < 0:
            raise ValueError(f"retries must be >= 0, got {self.retries}")
        if self.backoff_s < 0:
            raise ValueError(f"backoff_s must be >= 0, got {self.backoff_s}")
        if self.timeout_s <= 0:
            raise ValueError(f"timeout_s must be > 0, got {self.timeout_s}")
        if self.max_pages < 1:
            raise ValueError(f"max_pages must be at least 1, got {self.max_pages}")
        object.__setattr__(self, "cache_dir", Path(self.cache_dir))
        if self.bbox is not None:
            if len(self.bbox) != 4:
                raise ValueError(f"bbox must be (lon_min, lat_min, lon_max, lat_max), got {self.bbox!r}")
            lon_min, lat_min, lon_max, lat_max = (float(v) for v in self.bbox)
            if not (-180 <= lon_min < lon_max <= 180 and -90 <= lat_min < lat_max <= 90):
                raise ValueError(
                    f"bbox {self.bbox!r} is not (lon_min, lat_min, lon_max, lat_max) with min < max in degrees"
                )
            object.__setattr__(self, "bbox", (lon_min, lat_min, lon_max, lat_max))

    @property
    def min_top_ft(self) -> float:
        """The threshold in feet, as compared in the ``$where`` clause."""
        return self.min_top_m / FOOT_M

    @property
    def resource_url(self) -> str:
        """The ``.geojson`` resource endpoint of the dataset."""
        return f"{self.base_url.rstrip('/')}/resource/{self.dataset}.geojson"


@dataclass(frozen=True)
class DownloadResult:
    """Outcome of :func:`download_tall_footprints`."""

    path: Path
    n_features: int
    n_pages: int
    #: True when every page came from the cache (no network request was made).
    from_cache: bool
    #: The SoQL ``$where`` clause used.
    where: str
    #: The URL of every page, in order.
    urls: tuple[str, ...]


def soql_where(options: DownloadOptions) -> str:
    """The SoQL ``$where`` clause of the height (and optional bounding-box) filter; see the module docstring."""
    h, g = options.height_field, options.ground_field
    t = f"{options.min_top_ft:.3f}"
    where = f"({h} + {g}) >= {t} OR {h} >= {t}"
    if options.bbox is not None:
        lon_min, lat_min, lon_max, lat_max = options.bbox
        box = f"within_box({options.geometry_field}, {lat_max!r}, {lon_min!r}, {lat_min!r}, {lon_max!r})"
        where = f"({where}) AND {box}"
    return where


def page_query(options: DownloadOptions, offset: int) -> dict[str, str]:
    """The query parameters of the page starting at ``offset``."""
    return {
        "$where": soql_where(options),
        "$order": ":id",
        "$limit": str(options.page_size),
        "$offset": str(offset),
    }


def page_url(options: DownloadOptions, offset: int) -> str:
    """Full URL of the page starting at ``offset``."""
    query = urllib.parse.urlencode(page_query(options, offset), quote_via=urllib.parse.quote, safe="$:,()")
    return f"{options.resource_url}?{query}"


def cache_key(base_url: str, dataset: str, query: Mapping[str, str]) -> str:
    """Hash naming the cache file of one page: (base URL, dataset, query) in a canonical form."""
    canonical = json.dumps(
        {"base_url": base_url.rstrip("/"), "dataset": dataset, "query": dict(sorted(query.items()))},
        sort_keys=True,
        separators=(",", ":"),
    )
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()[:32]


def _one_line(data: bytes, limit: int = 200) -> str:
    text = " ".join(data.decode("utf-8", errors="replace").split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def http_get(
    url: str,
    *,
    retries: int,
    backoff_s: float,
    timeout_s: float,
    headers: Mapping[str, str] | None = None,
    sleep: Callable[[float], None] = time.sleep,
) -> bytes:
    """GET ``url`` and return the body, retrying transient failures with exponential backoff.

    Connection errors, timeouts and HTTP 429/5xx are retried up to ``retries`` extra times, waiting
    ``backoff_s * 2**k`` seconds before extra attempt ``k``. Any other HTTP error status raises at once.
    Raises :class:`HttpError` (a :class:`DownloadError`) with a one-line message naming the URL.
    """
    request_headers = {"User-Agent": _USER_AGENT, "Accept": "application/json, application/geo+json"}
    request_headers.update(headers or {})
    last_problem = ""
    last_status: int | None = None
    last_body = b""
    for attempt in range(retries + 1):
        if attempt:
            sleep(backoff_s * 2 ** (attempt - 1))
        request = urllib.request.Request(url, headers=request_headers, method="GET")
        try:
            with urllib.request.urlopen(request, timeout=timeout_s) as response:
                return response.read()
        except urllib.error.HTTPError as exc:
            body = exc.read() if exc.fp is not None else b""
            detail = f"HTTP {exc.code} {exc.reason}" + (f": {_one_line(body)}" if body else "")
            if exc.code not in _RETRY_STATUS:
                raise HttpError(f"{detail} from {url}", url=url, status=exc.code, body=body) from None
            last_problem, last_status, last_body = detail, exc.code, body
        except urllib.error.URLError as exc:
            last_problem, last_status, last_body = f"connection failed ({exc.reason})", None, b""
        except (http.client.HTTPException, OSError) as exc:
            kind = "timed out" if isinstance(exc, TimeoutError) else f"connection failed ({exc!r})"
            last_problem, last_status, last_body = kind, None, b""
    raise HttpError(
        f"gave up on {url} after {retries + 1} attempt(s): {last_problem}",
        url=url,
        status=last_status,
        body=last_body,
    )


def _parse_page(data: bytes, source: str) -> dict[str, Any]:
    """Decode one page; raise :class:`DownloadError` naming ``source`` unless it is a FeatureCollection."""
    try:
        page = json.loads(data)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DownloadError(f"{source} is not valid JSON ({exc})") from None
    if not isinstance(page, dict) or page.get("type") != "FeatureCollection" or not isinstance(
        page.get("features"), list
    ):
        snippet = _one_line(data, 120)
        raise DownloadError(f"{source} is not a GeoJSON FeatureCollection: {snippet}")
    return page


def download_tall_footprints(
    out_path: str | Path,
    options: DownloadOptions = DownloadOptions(),
    *,
    force: bool = False,
    progress: Callable[[str], None] | None = None,
) -> DownloadResult:
    """Download the footprints passing :func:`soql_where` into one GeoJSON FeatureCollection at ``out_path``.

    Pages already in the cache are read from it unless ``force`` is true, in which case every page is
    requested again (and the cache refreshed); an unreadable cache entry is fetched again. ``progress``
    receives a one-line message after each page. The output is written only once all pages are in,
    atomically, so on any error ``out_path`` is left as it was.
    Raises :class:`DownloadError` on failure.
    """
    out_path = Path(out_path)
    cache_dir = Path(options.cache_dir)
    features: list[Any] = []
    urls: list[str] = []
    all_cached = True
    offset = 0
    for page_no in range(1, options.max_pages + 1):
        query = page_query(options, offset)
        url = page_url(options, offset)
        cache_file = cache_dir / f"footprints-{cache_key(options.base_url, options.dataset, query)}.geojson"
        page: dict[str, Any] | None = None
        from_cache = False
        if not force and cache_file.is_file():
            try:
                page = _parse_page(cache_file.read_bytes(), f"cache file {cache_file}")
                from_cache = True
            except (OSError, DownloadError):
                page = None  # unreadable cache entry: fetch the page again
        if page is None:
            data = http_get(url, retries=options.retries, backoff_s=options.backoff_s, timeout_s=options.timeout_s)
            page = _parse_page(data, f"response of {url}")
            try:
                atomic_write_bytes(cache_file, data)
            except OSError as exc:
                raise DownloadError(f"cannot write cache file {cache_file}: {exc}") from None
        all_cached = all_cached and from_cache
        urls.append(url)
        page_features = page["features"]
        features.extend(page_features)
        if progress is not None:
            source = "cache" if from_cache else "network"
            progress(
                f"page {page_no} (offset {offset}): {len(page_features)} footprints from {source}, "
                f"{len(features)} in total"
            )
        if len(page_features) < options.page_size:
            break
        offset += options.page_size
    else:
        raise DownloadError(
            f"{options.resource_url} still returned full pages after {options.max_pages} pages "
            f"of {options.page_size}; does the server honour $offset? (raise max_pages if not)"
        )
    collection = {"type": "FeatureCollection", "features": features}
    try:
        atomic_write_bytes(out_path, json.dumps(collection, separators=(",", ":")).encode("utf-8"))
    except OSError as exc:
        raise DownloadError(f"cannot write output file {out_path}: {exc}") from None
    return DownloadResult(
        path=out_path,
        n_features=len(features),
        n_pages=len(urls),
        from_cache=all_cached,
        where=soql_where(options),
        urls=tuple(urls),
    )
