"""The constant wind field: the paper's value, and how to estimate one from Open-Meteo's archive.

The paper (Section IV-A) assumes one constant, horizontal wind ``W = (W_E, W_N)`` and takes it from the
Open-Meteo Historical Weather API: ``W_E = 1.6``, ``W_N = 4.9`` m/s (:class:`uamlit.params.Wind`). This
module returns that value and can recompute such an estimate for any place and period.

Directions
----------
Weather data give the *meteorological* direction: where the wind blows **from**, in degrees clockwise
from north (a south wind, 180 deg, blows toward the north). The trajectory model needs the velocity, the
vector the air moves **toward**. For speed ``s`` and direction ``d``::

    east  = -s * sin(d)
    north = -s * cos(d)

so a 5 m/s wind from the south (``d = 180``) is ``(0, +5)``. The constant wind is the vector mean of the
hourly velocities. Besides it, :class:`WindEstimate` reports the mean speed and the *steadiness*, the
ratio of the vector-mean speed to the mean speed: 1 when the wind never changes direction, near 0 when
the directions cancel out (then a constant wind is a poor summary of the period).
"""

from __future__ import annotations

import json
import math
import urllib.parse
from dataclasses import dataclass
from datetime import date
from typing import Any, Sequence

from uamlit.data.download import HttpError, http_get
from uamlit.params import Wind

#: Open-Meteo's Historical Weather (reanalysis archive) endpoint.
OPEN_METEO_ARCHIVE_URL = "https://archive-api.open-meteo.com/v1/archive"
#: Heights above ground for which Open-Meteo's archive has hourly wind.
HEIGHT_LEVELS = ("10m", "100m")


class WindDataError(Exception):
    """Wind data could not be fetched or are unusable; the message says why in one line."""


def paper_wind() -> Wind:
    """The paper's constant wind (Section IV-A), ``W_E = 1.6``, ``W_N = 4.9`` m/s."""
    return Wind()


def wind_from_hourly(speeds: Sequence[float], directions_deg: Sequence[float]) -> tuple[float, float]:
    """Vector mean (east, north), m/s, of hourly winds given as speed and meteorological direction.

    ``directions_deg`` are where each wind blows *from*, degrees clockwise from north. Raises
    ``ValueError`` for empty or unequal inputs, non-finite values or negative speeds.
    """
    if len(speeds) != len(directions_deg):
        raise ValueError(f"{len(speeds)} speeds but {len(directions_deg)} directions")
    if len(speeds) == 0:
        raise ValueError("no hourly wind values to average")
    east = north = 0.0
    for i, (s, d) in enumerate(zip(speeds, directions_deg)):
        s, d = float(s), float(d)
        if not (math.isfinite(s) and math.isfinite(d)):
            raise ValueError(f"hour {i}: speed {s} or direction {d} is not a finite number")
        if s < 0:
            raise ValueError(f"hour {i}: negative wind speed {s}")
        rad = math.radians(d)
        east -= s * math.sin(rad)
        north -= s * math.cos(rad)
    n = len(speeds)
    return east / n, north / n


@dataclass(frozen=True)
class WindQuery:
    """An Open-Meteo archive request: place (degrees WGS84), inclusive ISO date range, wind height."""

    latitude: float
    longitude: float
    start_date: str
    end_date: str
    #: ``"10m"`` or ``"100m"`` above ground (Open-Meteo's ``wind_speed_10m`` / ``wind_speed_100m``).
    height: str = "10m"
    base_url: str = OPEN_METEO_ARCHIVE_URL
    timeout_s: float = 60.0
    #: Extra attempts after the first on connection errors, timeouts and HTTP 429/5xx.
    retries: int = 3
    backoff_s: float = 1.0

    def __post_init__(self) -> None:
        if not (-90.0 <= self.latitude <= 90.0):
            raise ValueError(f"latitude {self.latitude} is outside -90..90 degrees")
        if not (-180.0 <= self.longitude <= 180.0):
            raise ValueError(f"longitude {self.longitude} is outside -180..180 degrees")
        try:
            start, end = date.fromisoformat(self.start_date), date.fromisoformat(self.end_date)
        except (TypeError, ValueError):
            raise ValueError(
                f"start_date {self.start_date!r} and end_date {self.end_date!r} must be ISO dates YYYY-MM-DD"
            ) from None
        if start > end:
            raise ValueError(f"start_date {self.start_date} is after end_date {self.end_date}")
        if self.height not in HEIGHT_LEVELS:
            raise ValueError(f"height {self.height!r} is not one of {', '.join(HEIGHT_LEVELS)}")
        if not self.base_url.startswith(("http://", "https://")):
            raise ValueError(f"base_url {self.base_url!r} is not an http(s) URL")
        if self.timeout_s <= 0 or self.retries < 0 or self.backoff_s < 0:
            raise ValueError("timeout_s must be > 0, retries and backoff_s >= 0")

    @property
    def speed_variable(self) -> str:
        return f"wind_speed_{self.height}"

    @property
    def direction_variable(self) -> str:
        return f"wind_direction_{self.height}"

    def params(self) -> dict[str, str]:
        """The URL query parameters sent to Open-Meteo."""
        return {
            "latitude": repr(float(self.latitude)),
            "longitude": repr(float(self.longitude)),
            "start_date": self.start_date,
            "end_date": self.end_date,
            "hourly": f"{self.speed_variable},{self.direction_variable}",
            "wind_speed_unit": "ms",
            "timezone": "UTC",
        }

    def url(self) -> str:
        return f"{self.base_url}?{urllib.parse.urlencode(self.params(), safe=',')}"


@dataclass(frozen=True)
class WindEstimate:
    """A constant wind estimated from hourly data, with how well one vector summarises the period."""

    wind: Wind
    #: Hours with both speed and direction, used in the averages.
    n_hours: int
    #: Hours skipped because Open-Meteo gave null for speed or direction.
    n_missing: int
    #: Mean of the hourly speeds, m/s.
    mean_speed_ms: float
    #: Speed of the vector-mean wind, m/s.
    vector_mean_speed_ms: float
    #: ``vector_mean_speed_ms / mean_speed_ms`` in [0, 1] (1 when the mean speed is 0).
    steadiness: float
    query: WindQuery


def _error_reason(body: bytes) -> str | None:
    """Open-Meteo's ``reason`` when ``body`` is its ``{"error": true, "reason": ...}`` JSON."""
    try:
        payload = json.loads(body)
    except (UnicodeDecodeError, json.JSONDecodeError):
        return None
    if isinstance(payload, dict) and payload.get("error") is True:
        return str(payload.get("reason", "no reason given"))
    return None


def hourly_of(payload: Any, url: str) -> dict:
    """The ``hourly`` object of an Open-Meteo response; :class:`WindDataError` if it is not a JSON object,
    is Open-Meteo's error answer or has none."""
    if not isinstance(payload, dict):
        raise WindDataError(f"Open-Meteo response from {url} is not a JSON object")
    if payload.get("error") is True:
        raise WindDataError(f"Open-Meteo refused {url}: {payload.get('reason', 'no reason given')}")
    hourly = payload.get("hourly")
    if not isinstance(hourly, dict):
        raise WindDataError(f"Open-Meteo response from {url} has no 'hourly' object")
    return hourly


def estimate_from_response(payload: Any, query: WindQuery) -> WindEstimate:
    """Validate an Open-Meteo archive JSON response and reduce it to a :class:`WindEstimate`."""
    url = query.url()
    hourly = hourly_of(payload, url)
    keys = ("time", query.speed_variable, query.direction_variable)
    missing = [k for k in keys if not isinstance(hourly.get(k), list)]
    if missing:
        raise WindDataError(f"Open-Meteo response from {url} lacks hourly {', '.join(missing)}")
    times, speeds, dirs = (hourly[k] for k in keys)
    if not (len(times) == len(speeds) == len(dirs)):
        raise WindDataError(
            f"Open-Meteo response from {url} has {len(times)} times, {len(speeds)} speeds "
            f"and {len(dirs)} directions"
        )
    units = payload.get("hourly_units")
    if isinstance(units, dict) and query.speed_variable in units and units[query.speed_variable] != "m/s":
        raise WindDataError(
            f"Open-Meteo response from {url} gives {query.speed_variable} in "
            f"{units[query.speed_variable]!r}, expected 'm/s'"
        )
    good_s: list[float] = []
    good_d: list[float] = []
    for i, (s, d) in enumerate(zip(speeds, dirs)):
        if s is None or d is None:
            continue
        if isinstance(s, bool) or isinstance(d, bool) or not isinstance(s, (int, float)) or not isinstance(
            d, (int, float)
        ):
            raise WindDataError(f"Open-Meteo response from {url}: hour {times[i]} has non-numeric {s!r}, {d!r}")
        good_s.append(float(s))
        good_d.append(float(d))
    if not good_s:
        raise WindDataError(f"Open-Meteo response from {url} has no hour with both wind speed and direction")
    try:
        east, north = wind_from_hourly(good_s, good_d)
    except ValueError as exc:
        raise WindDataError(f"Open-Meteo response from {url}: {exc}") from None
    mean_speed = sum(good_s) / len(good_s)
    vector_speed = math.hypot(east, north)
    steadiness = vector_speed / mean_speed if mean_speed > 0 else 1.0
    return WindEstimate(
        wind=Wind(east_ms=east, north_ms=north),
        n_hours=len(good_s),
        n_missing=len(speeds) - len(good_s),
        mean_speed_ms=mean_speed,
        vector_mean_speed_ms=vector_speed,
        steadiness=min(steadiness, 1.0),
        query=query,
    )


def fetch_openmeteo_wind(query: WindQuery) -> WindEstimate:
    """Fetch hourly wind from the Open-Meteo archive and return the constant (vector-mean) wind.

    Asks for ``wind_speed_unit=ms`` and ``timezone=UTC``. Raises :class:`WindDataError` when the request
    fails (after retries), when Open-Meteo answers ``{"error": true, "reason": ...}``, or when the
    response is malformed or holds no usable hour.
    """
    return estimate_from_response(get_open_meteo_json(query.url(), query.retries, query.backoff_s, query.timeout_s),
                                  query)


def get_open_meteo_json(url: str, retries: int, backoff_s: float, timeout_s: float) -> Any:
    """The JSON body of an Open-Meteo request; :class:`WindDataError` (one line) when the request fails
    after retries, when Open-Meteo refuses it (with its ``reason``) or when the body is not JSON."""
    try:
        body = http_get(url, retries=retries, backoff_s=backoff_s, timeout_s=timeout_s)
    except HttpError as exc:
        reason = _error_reason(exc.body)
        if reason is not None:
            raise WindDataError(f"Open-Meteo refused {url} (HTTP {exc.status}): {reason}") from None
        raise WindDataError(f"Open-Meteo request failed: {exc}") from None
    try:
        return json.loads(body)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise WindDataError(f"Open-Meteo response from {url} is not valid JSON ({exc})") from None
