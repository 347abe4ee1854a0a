"""Wind that varies with altitude: ``W(h)``, tabulated or as a power law, and Open-Meteo's hourly profile.

The paper assumes one constant wind (:class:`uamlit.params.Wind`, the default everywhere). Real wind
strengthens with height above the city's roughness and turns with it. A *wind profile*
(:class:`WindProfile`) gives the horizontal wind vector ``W(h) = (W_E, W_N)`` at altitude ``h`` (metres
above mean sea level, the altitude of :class:`uamlit.trajectory.ocp.OcpProblem`):

* :class:`TabulatedWind`: values at a few heights, each component interpolated linearly in height and
  held constant beyond the lowest and the highest height;
* :class:`PowerLawWind`: the classic ``|W(h)| = |W_ref| ((h - z_g) / h_ref)^alpha`` over ground elevation
  ``z_g``, one direction at all heights (``alpha`` about 0.14 over open water, 0.3-0.4 over a city);
  :func:`fit_power_law` fits one to a tabulated profile by least squares in log-log.

How the flight sees it (:mod:`uamlit.pipeline`): the cruise and the GCS edge costs see the wind at the
cruise altitude, ``W(h_c)``; the vertical phases hover in the wind of every altitude they pass, so
their horizontal airspeed is ``V_l = |W(h)|`` (heading into it), which changes the drag, the thrust
and the power. :meth:`speed` is generic (numpy or CasADi) so that the OCP and the verification use the
same profile.

Open-Meteo (:func:`fetch_openmeteo_profile`) gives hourly wind at 10, 80, 120 and 180 m above ground
and at pressure levels above (1000-850 hPa, about 100-1500 m, with their geopotential heights), from
its Historical Forecast API, for a chosen date and hour. The client is tested against a server on
127.0.0.1 serving a synthetic response in Open-Meteo's documented format.
"""

from __future__ import annotations

import math
import urllib.parse
from dataclasses import dataclass
from datetime import date
from typing import Any, Protocol

import casadi as ca
import numpy as np

from uamlit.data.wind import WindDataError, get_open_meteo_json, hourly_of, wind_from_hourly
from uamlit.params import Wind

#: Open-Meteo's Historical Forecast API (hourly archive of its weather models, with height and
#: pressure levels).
OPEN_METEO_HISTORICAL_FORECAST_URL = "https://historical-forecast-api.open-meteo.com/v1/forecast"
#: Heights above ground (m) with hourly wind in Open-Meteo's forecast models.
OPEN_METEO_HEIGHTS_M = (10, 80, 120, 180)
#: Pressure levels (hPa) asked for above them: about 110 m (1000 hPa) to 1500 m (850 hPa).
OPEN_METEO_PRESSURE_LEVELS_HPA = (1000, 975, 950, 925, 900, 850)
#: Knots below and above every tabulated profile that hold its end values (constant extrapolation,
#: identical in numpy and in CasADi's linear interpolant).
_FAR_BELOW_M, _FAR_ABOVE_M = -1.0e5, 1.0e6


class WindProfile(Protocol):
    """A horizontal wind that depends on altitude."""

    def at(self, altitude_m: float) -> Wind:
        """The wind vector at ``altitude_m`` (m AMSL)."""
        ...

    def speed(self, altitude_m: Any) -> Any:
        """``|W(h)|``, m/s: numpy in, numpy out; CasADi in, CasADi out."""
        ...

    def describe(self) -> str:
        """One line naming the profile and its source."""
        ...


def _is_casadi(x: Any) -> bool:
    return isinstance(x, (ca.SX, ca.MX, ca.DM))


@dataclass(frozen=True)
class TabulatedWind:
    """Wind given at a few altitudes (m AMSL, increasing), each component linear in between."""

    altitudes_m: tuple[float, ...]
    east_ms: tuple[float, ...]
    north_ms: tuple[float, ...]
    #: Where the values come from (shown in tables and figures; "synthetic" when made up).
    source: str = "tabulated"

    def __post_init__(self) -> None:
        for name in ("altitudes_m", "east_ms", "north_ms"):
            object.__setattr__(self, name, tuple(float(v) for v in getattr(self, name)))
        n = len(self.altitudes_m)
        if n == 0 or not (len(self.east_ms) == len(self.north_ms) == n):
            raise ValueError(f"a wind profile needs equally many altitudes, east and north values, got "
                             f"{n}, {len(self.east_ms)}, {len(self.north_ms)}")
        values = np.array([self.altitudes_m, self.east_ms, self.north_ms])
        if not np.all(np.isfinite(values)):
            raise ValueError("a wind profile's altitudes and components must be finite numbers")
        if np.any(np.diff(self.altitudes_m) <= 0):
            raise ValueError("a wind profile's altitudes must increase strictly")

    @classmethod
    def constant(cls, wind: Wind, source: str = "constant") -> "TabulatedWind":
        """The same wind at every altitude."""
        return cls((0.0,), (wind.east_ms,), (wind.north_ms,), source)

    def _knots(self) -> tuple[list[float], list[float], list[float]]:
        h = [_FAR_BELOW_M, *self.altitudes_m, _FAR_ABOVE_M]
        e = [self.east_ms[0], *self.east_ms, self.east_ms[-1]]
        n = [self.north_ms[0], *self.north_ms, self.north_ms[-1]]
        return h, e, n

    def components(self, altitude_m: Any) -> tuple[Any, Any]:
        """``(W_E(h), W_N(h))``, m/s (numpy or CasADi)."""
        h, e, n = self._knots()
        if _is_casadi(altitude_m):
            fe = ca.interpolant("wind_e", "linear", [h], e)
            fn = ca.interpolant("wind_n", "linear", [h], n)
            return fe(altitude_m), fn(altitude_m)
        x = np.asarray(altitude_m, float)
        return np.interp(x, h, e), np.interp(x, h, n)

    def at(self, altitude_m: float) -> Wind:
        e, n = self.components(float(altitude_m))
        return Wind(east_ms=float(e), north_ms=float(n))

    def speed(self, altitude_m: Any) -> Any:
        e, n = self.components(altitude_m)
        if _is_casadi(altitude_m):
            return ca.sqrt(e**2 + n**2 + 1e-12)
        return np.hypot(e, n)

    def describe(self) -> str:
        return (f"{self.source}: {len(self.altitudes_m)} heights, {min(self.altitudes_m):g}-"
                f"{max(self.altitudes_m):g} m")


@dataclass(frozen=True)
class PowerLawWind:
    """``W(h) = W_ref ((h - z_g) / h_ref)^alpha``: the reference wind's direction at every height."""

    #: The wind at the reference height.
    reference: Wind
    #: Exponent alpha (about 0.14 over open water, 0.3-0.4 over a city centre).
    alpha: float
    #: Reference height above ground, m.
    reference_height_m: float = 10.0
    #: Ground elevation, m AMSL (heights above ground are ``h - z_g``).
    ground_elevation_m: float = 0.0
    #: Heights above ground below this use its wind (the law goes to 0 at the ground), m.
    min_height_m: float = 1.0
    source: str = "power law"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.alpha) and 0.0 <= self.alpha <= 1.0):
            raise ValueError(f"power-law exponent alpha must lie in 0..1, got {self.alpha:g}")
        if not (self.reference_height_m > 0 and self.min_height_m > 0):
            raise ValueError("the reference and the minimum height must be positive")

    def _factor(self, altitude_m: Any) -> Any:
        above = altitude_m - self.ground_elevation_m
        if _is_casadi(altitude_m):
            return (ca.fmax(above, self.min_height_m) / self.reference_height_m) ** self.alpha
        return (np.maximum(np.asarray(above, float), self.min_height_m) / self.reference_height_m) ** self.alpha

    def at(self, altitude_m: float) -> Wind:
        f = float(self._factor(float(altitude_m)))
        return Wind(east_ms=self.reference.east_ms * f, north_ms=self.reference.north_ms * f)

    def speed(self, altitude_m: Any) -> Any:
        return self.reference.speed_ms * self._factor(altitude_m)

    def describe(self) -> str:
        return (f"{self.source}: {self.reference.speed_ms:.1f} m/s at {self.reference_height_m:g} m, "
                f"alpha {self.alpha:g}")


def fit_power_law(profile: TabulatedWind, reference_height_m: float = 10.0, ground_elevation_m: float = 0.0,
                  max_height_m: float = 1500.0) -> PowerLawWind:
    """Least-squares fit of ``log|W| = log|W_ref| + alpha log((h - z_g) / h_ref)`` to the profile's heights
    between 1 m and ``max_height_m`` above ground; the direction is that of the vector mean of the points.
    ``alpha`` is clipped to 0..1."""
    h = np.asarray(profile.altitudes_m) - ground_elevation_m
    e, n = np.asarray(profile.east_ms), np.asarray(profile.north_ms)
    s = np.hypot(e, n)
    keep = (h >= 1.0) & (h <= max_height_m) & (s > 0)
    if keep.sum() < 2:
        raise ValueError("a power law needs at least two heights with wind between 1 m and "
                         f"{max_height_m:g} m above ground")
    x, y = np.log(h[keep] / reference_height_m), np.log(s[keep])
    alpha, log_ref = np.polyfit(x, y, 1)
    alpha = float(np.clip(alpha, 0.0, 1.0))
    log_ref = float(np.mean(y - alpha * x))
    de, dn = float(e[keep].mean()), float(n[keep].mean())
    norm = math.hypot(de, dn) or 1.0
    ref = math.exp(log_ref)
    return PowerLawWind(Wind(east_ms=ref * de / norm, north_ms=ref * dn / norm), alpha, reference_height_m,
                        ground_elevation_m, source=f"power law fitted to {profile.source}")


# --------------------------------------------------------------------------------------------------
# Open-Meteo's hourly profile
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ProfileQuery:
    """One hour of Open-Meteo's wind profile at a place (degrees WGS84), a date (ISO) and an hour (UTC)."""

    latitude: float
    longitude: float
    date: str
    hour_utc: int = 12
    pressure_levels_hpa: tuple[int, ...] = OPEN_METEO_PRESSURE_LEVELS_HPA
    base_url: str = OPEN_METEO_HISTORICAL_FORECAST_URL
    timeout_s: float = 60.0
    retries: int = 3
    backoff_s: float = 1.0

    def __post_init__(self) -> None:
        if not (-90.0 <= self.latitude <= 90.0 and -180.0 <= self.longitude <= 180.0):
            raise ValueError(f"place {self.latitude}, {self.longitude} is not a latitude and longitude in degrees")
        try:
            date.fromisoformat(self.date)
        except (TypeError, ValueError):
            raise ValueError(f"date {self.date!r} is not an ISO date YYYY-MM-DD") from None
        if not (isinstance(self.hour_utc, int) and 0 <= self.hour_utc <= 23):
            raise ValueError(f"hour {self.hour_utc!r} is not an hour 0-23 (UTC)")
        if not self.base_url.startswith(("http://", "https://")):
            raise ValueError(f"base_url {self.base_url!r} is not an http(s) URL")

    def variables(self) -> list[str]:
        names = [f"wind_{q}_{h}m" for h in OPEN_METEO_HEIGHTS_M for q in ("speed", "direction")]
        for p in self.pressure_levels_hpa:
            names += [f"wind_speed_{p}hPa", f"wind_direction_{p}hPa", f"geopotential_height_{p}hPa"]
        return names

    def params(self) -> dict[str, str]:
        return {"latitude": repr(float(self.latitude)), "longitude": repr(float(self.longitude)),
                "start_date": self.date, "end_date": self.date, "hourly": ",".join(self.variables()),
                "wind_speed_unit": "ms", "timezone": "UTC"}

    def url(self) -> str:
        return f"{self.base_url}?{urllib.parse.urlencode(self.params(), safe=',')}"

    @property
    def time_key(self) -> str:
        return f"{self.date}T{self.hour_utc:02d}:00"


def _value(hourly: dict, name: str, i: int, url: str) -> float | None:
    col = hourly.get(name)
    if not isinstance(col, list) or i >= len(col) or col[i] is None:
        return None
    v = col[i]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise WindDataError(f"Open-Meteo response from {url}: {name} at hour {i} is {v!r}, not a number")
    return float(v)


def profile_from_response(payload: Any, query: ProfileQuery) -> TabulatedWind:
    """Validate an Open-Meteo forecast response and return the hour's profile (altitudes m AMSL: heights
    above ground plus the response's ``elevation``; pressure levels at their geopotential height, kept
    above the highest height level)."""
    url = query.url()
    hourly = hourly_of(payload, url)
    if not isinstance(hourly.get("time"), list):
        raise WindDataError(f"Open-Meteo response from {url} has no hourly times")
    units = payload.get("hourly_units") or {}
    if not isinstance(units, dict):
        raise WindDataError(f"Open-Meteo response from {url} has 'hourly_units' that is not an object")
    bad = sorted({u for k, u in units.items() if k.startswith("wind_speed") and u != "m/s"})
    if bad:
        raise WindDataError(f"Open-Meteo response from {url} gives wind speeds in {', '.join(bad)}, expected m/s")
    if query.time_key not in hourly["time"]:
        raise WindDataError(f"Open-Meteo response from {url} has no hour {query.time_key}")
    i = hourly["time"].index(query.time_key)
    elevation = payload.get("elevation", 0.0)
    if isinstance(elevation, bool) or not isinstance(elevation, (int, float)):
        raise WindDataError(f"Open-Meteo response from {url} has a non-numeric elevation {elevation!r}")
    points: list[tuple[float, float, float]] = []
    for h in OPEN_METEO_HEIGHTS_M:
        s, d = _value(hourly, f"wind_speed_{h}m", i, url), _value(hourly, f"wind_direction_{h}m", i, url)
        if s is not None and d is not None:
            points.append((float(elevation) + h, *wind_from_hourly([s], [d])))
    top = float(elevation) + max(OPEN_METEO_HEIGHTS_M)
    for p in query.pressure_levels_hpa:
        s, d = _value(hourly, f"wind_speed_{p}hPa", i, url), _value(hourly, f"wind_direction_{p}hPa", i, url)
        z = _value(hourly, f"geopotential_height_{p}hPa", i, url)
        if s is not None and d is not None and z is not None and z > top:
            points.append((z, *wind_from_hourly([s], [d])))
    if not points:
        raise WindDataError(f"Open-Meteo response from {url} has no wind at hour {query.time_key}")
    points.sort()
    alt, east, north = zip(*points)
    if np.any(np.diff(alt) <= 0):
        raise WindDataError(f"Open-Meteo response from {url} has two levels at one height")
    src = f"Open-Meteo {query.time_key} UTC at {query.latitude:.4f}, {query.longitude:.4f}"
    return TabulatedWind(alt, east, north, source=src)


def fetch_openmeteo_profile(query: ProfileQuery) -> TabulatedWind:
    """Fetch one hour's wind profile from Open-Meteo (``wind_speed_unit=ms``, ``timezone=UTC``). Raises
    :class:`uamlit.data.wind.WindDataError` with one line when the request fails (after retries), when
    Open-Meteo answers ``{"error": true, ...}``, or when the response is malformed."""
    return profile_from_response(get_open_meteo_json(query.url(), query.retries, query.backoff_s, query.timeout_s),
                                 query)


# --------------------------------------------------------------------------------------------------
# Named profiles of the book
# --------------------------------------------------------------------------------------------------
def calm() -> TabulatedWind:
    """No wind at any altitude."""
    return TabulatedWind.constant(Wind(east_ms=0.0, north_ms=0.0), source="calm")


def synthetic_windy(reference_ms: float = 8.0, alpha: float = 0.3) -> PowerLawWind:
    """A **synthetic** windy day (not data): a power law with a city-centre exponent, ``reference_ms``
    at 10 m, blowing from the paper's wind direction (toward 18 deg, i.e. from the south-southwest)."""
    w = Wind()
    f = reference_ms / w.speed_ms
    return PowerLawWind(Wind(east_ms=w.east_ms * f, north_ms=w.north_ms * f), alpha,
                        source=f"synthetic power law ({reference_ms:g} m/s at 10 m, alpha {alpha:g})")
