"""Geography: coordinate systems, geodesic distance, the cruise corridor and its seed grid.

All planar work is done in EPSG:32118 (NAD83 / New York Long Island, metres), the paper's
"NYC-specific NAD83 Cartesian" system; x is easting and y is northing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any
from functools import lru_cache

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from pyproj import Geod, Transformer

from uamlit.params import CorridorOptions

#: The planar CRS of every geometric computation.
PLANAR_CRS = "EPSG:32118"
#: Geographic CRS of inputs and outputs (longitude, latitude order in files, as in GeoJSON).
LONLAT_CRS = "EPSG:4326"
#: Bounding box (lon_min, lat_min, lon_max, lat_max) inside which EPSG:32118 is meant to be used and
#: inside which uamlit accepts coordinates (New York City and its surroundings).
NYC_BOUNDS = (-74.30, 40.45, -73.60, 41.00)

_GEOD = Geod(ellps="WGS84")


@lru_cache(maxsize=None)
def _transformer(src: str, dst: str) -> Transformer:
    return Transformer.from_crs(src, dst, always_xy=True)


def to_planar(lat: ArrayLike, lon: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Latitude/longitude (degrees) to EPSG:32118 (east, north) metres."""
    east, north = _transformer(LONLAT_CRS, PLANAR_CRS).transform(np.asarray(lon, float), np.asarray(lat, float))
    return np.asarray(east, float), np.asarray(north, float)


def to_latlon(east: ArrayLike, north: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """EPSG:32118 (east, north) metres to latitude/longitude degrees."""
    lon, lat = _transformer(PLANAR_CRS, LONLAT_CRS).transform(np.asarray(east, float), np.asarray(north, float))
    return np.asarray(lat, float), np.asarray(lon, float)


def geodesic_distance_m(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    """Distance on the WGS84 ellipsoid, metres."""
    _, _, dist = _GEOD.inv(lon1, lat1, lon2, lat2)
    return float(dist)


def parse_latlon(text: str) -> tuple[float, float]:
    """Parse ``"LAT,LON"`` (degrees). Raises ``ValueError`` with a clear message."""
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) != 2:
        raise ValueError(f"cannot parse coordinate {text!r}: expected LAT,LON in degrees")
    try:
        lat, lon = float(parts[0]), float(parts[1])
    except ValueError:
        raise ValueError(f"cannot parse coordinate {text!r}: expected LAT,LON in degrees") from None
    if not (math.isfinite(lat) and math.isfinite(lon)) or abs(lat) > 90 or abs(lon) > 180:
        raise ValueError(f"coordinate {text!r} is not a valid latitude,longitude")
    return lat, lon


def check_in_nyc(lat: float, lon: float, what: str = "point") -> None:
    """Raise ``ValueError`` if a point lies outside the area uamlit's planar CRS is meant for."""
    lon0, lat0, lon1, lat1 = NYC_BOUNDS
    if not (lat0 <= lat <= lat1 and lon0 <= lon <= lon1):
        hint = " (latitude and longitude swapped?)" if (lat0 <= lon <= lat1 and lon0 <= lat <= lon1) else ""
        raise ValueError(
            f"{what} {lat:.5f},{lon:.5f} is outside the New York City area "
            f"(lat {lat0}..{lat1}, lon {lon0}..{lon1}){hint}"
        )


@dataclass(frozen=True)
class CorridorGeometry:
    """The cruise corridor: a rectangle along the straight line from the start to the end of cruise.

    Coordinates are EPSG:32118 metres. ``u`` is the unit vector from start to goal and ``n`` the unit
    normal to its left; the rectangle spans ``[-end_margin, length + end_margin]`` along ``u`` and
    ``[-half_width, half_width]`` along ``n``.
    """

    start: tuple[float, float]
    goal: tuple[float, float]
    half_width_m: float
    end_margin_m: float

    @classmethod
    def from_points(
        cls, start: ArrayLike, goal: ArrayLike, options: CorridorOptions | None = None
    ) -> "CorridorGeometry":
        options = options or CorridorOptions()
        s = tuple(float(v) for v in np.asarray(start, float))
        g = tuple(float(v) for v in np.asarray(goal, float))
        if options.half_width_m <= 0:
            raise ValueError(f"corridor half-width must be positive, got {options.half_width_m:g} m")
        if math.dist(s, g) < 1.0:
            raise ValueError("start and goal of cruise coincide: nothing to plan")
        return cls(s, g, float(options.half_width_m), float(options.end_margin_m))  # type: ignore[arg-type]

    @property
    def length_m(self) -> float:
        return math.dist(self.start, self.goal)

    @property
    def u(self) -> NDArray[np.float64]:
        d = np.subtract(self.goal, self.start)
        return d / np.linalg.norm(d)

    @property
    def n(self) -> NDArray[np.float64]:
        ux, uy = self.u
        return np.array([-uy, ux])

    def to_local(self, xy: ArrayLike) -> NDArray[np.float64]:
        """Planar points (..., 2) to (along, across) corridor coordinates, metres."""
        d = np.asarray(xy, float) - np.asarray(self.start)
        return np.stack([d @ self.u, d @ self.n], axis=-1)

    def from_local(self, st: ArrayLike) -> NDArray[np.float64]:
        """(along, across) corridor coordinates (..., 2) to planar points."""
        st = np.asarray(st, float)
        return np.asarray(self.start) + st[..., :1] * self.u + st[..., 1:2] * self.n

    @property
    def halfspaces(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The rectangle as ``A x <= b`` (4 rows, unit normals)."""
        u, n = self.u, self.n
        s = np.asarray(self.start)
        a = np.array([u, -u, n, -n])
        b = np.array([
            u @ s + self.length_m + self.end_margin_m,
            -(u @ s) + self.end_margin_m,
            n @ s + self.half_width_m,
            -(n @ s) + self.half_width_m,
        ])
        return a, b

    @property
    def polygon(self) -> shapely.Polygon:
        lo, hi = -self.end_margin_m, self.length_m + self.end_margin_m
        w = self.half_width_m
        corners = self.from_local([[lo, -w], [hi, -w], [hi, w], [lo, w]])
        return shapely.Polygon(corners)

    def seed_grid(self, max_spacing_m: float) -> NDArray[np.float64]:
        """Grid points along and across the line, every point at most ``max_spacing_m`` from its
        neighbours along either axis, the outermost ones on the rectangle's edges. Rows of (east, north),
        ordered along the line first."""
        if max_spacing_m <= 0:
            raise ValueError("seed spacing must be positive")
        lo, hi = -self.end_margin_m, self.length_m + self.end_margin_m
        n_along = max(2, math.ceil((hi - lo) / max_spacing_m) + 1)
        n_across = max(2, math.ceil(2 * self.half_width_m / max_spacing_m) + 1)
        s = np.linspace(lo, hi, n_along)
        t = np.linspace(-self.half_width_m, self.half_width_m, n_across)
        # Start from the centre line and alternate outwards, so seeds on the straight line come first.
        t = t[np.argsort(np.abs(t), kind="stable")]
        ss, tt = np.meshgrid(s, t, indexing="xy")
        return self.from_local(np.stack([ss.ravel(), tt.ravel()], axis=-1))


# --------------------------------------------------------------------------------------------------
# Grid and true directions (meridian convergence)
# --------------------------------------------------------------------------------------------------
# EPSG:32118 is a conformal (Lambert) projection: its grid north differs from true north by the meridian
# convergence gamma (``pyproj.Proj.get_factors(...).meridian_convergence``, degrees, positive east of
# the central meridian -74 deg), and distances are scaled by the point scale factor k (1 +- 2e-5 in
# NYC). An azimuth measured from true north is the grid azimuth plus gamma:
# ``azimuth_true = azimuth_grid + gamma``. The OCP and the GCS work in grid axes; headings and winds
# are converted wherever they cross frames.


@lru_cache(maxsize=None)
def _proj():
    from pyproj import Proj

    return Proj(PLANAR_CRS)


@lru_cache(maxsize=1)
def lcc_cone() -> tuple[float, float]:
    """``(n, lon_0)`` of the planar CRS, a Lambert conformal conic with two standard parallels on its
    ellipsoid: the cone constant ``n = (ln m_1 - ln m_2) / (ln t_1 - ln t_2)`` (``m = cos(phi) /
    sqrt(1 - e^2 sin^2(phi))``, ``t = tan(pi/4 - phi/2) / ((1 - e sin(phi)) / (1 + e sin(phi)))^(e/2)``,
    Snyder, *Map Projections: A Working Manual*, eqs. 15-8, 15-9, 14-15) and the central meridian,
    degrees, read from the CRS's parameters."""
    from pyproj import CRS

    crs = CRS(PLANAR_CRS)
    params = {p.name: p.value for p in crs.coordinate_operation.params}
    inv_f = crs.ellipsoid.inverse_flattening
    e = math.sqrt(2.0 / inv_f - 1.0 / inv_f**2)

    def m(phi: float) -> float:
        return math.cos(phi) / math.sqrt(1.0 - (e * math.sin(phi)) ** 2)

    def t(phi: float) -> float:
        es = e * math.sin(phi)
        return math.tan(math.pi / 4 - phi / 2) / ((1.0 - es) / (1.0 + es)) ** (e / 2)

    p1 = math.radians(params["Latitude of 1st standard parallel"])
    p2 = math.radians(params["Latitude of 2nd standard parallel"])
    n = (math.log(m(p1)) - math.log(m(p2))) / (math.log(t(p1)) - math.log(t(p2)))
    return n, float(params["Longitude of false origin"])


def meridian_convergence_deg(lat: ArrayLike, lon: ArrayLike) -> NDArray[np.float64]:
    """Meridian convergence gamma of EPSG:32118 at (lat, lon) degrees: the angle from true north to grid
    north, degrees (``azimuth_true = azimuth_grid + gamma``), from PROJ's factors. (The re-simulation uses
    the closed form of :func:`lcc_cone` on one point at every step: equal to 1e-11 degrees, but the
    planner keeps PROJ's value, since IPOPT's path on the book's flight moved by 0.02 s with that change.)"""
    f = _proj().get_factors(np.asarray(lon, float), np.asarray(lat, float))
    return np.asarray(f.meridian_convergence, float)


def scale_factor(lat: ArrayLike, lon: ArrayLike) -> NDArray[np.float64]:
    """Point scale factor k of EPSG:32118 (grid metres per ground metre; conformal, so the same in
    every direction)."""
    f = _proj().get_factors(np.asarray(lon, float), np.asarray(lat, float))
    return np.asarray(f.meridional_scale, float)


def grid_to_true_heading_deg(heading_grid_deg: ArrayLike, east: ArrayLike, north: ArrayLike
                             ) -> NDArray[np.float64]:
    """Heading from true north (degrees, in [0, 360)) of a grid heading at planar points."""
    lat, lon = to_latlon(east, north)
    return np.mod(np.asarray(heading_grid_deg, float) + meridian_convergence_deg(lat, lon), 360.0)


def true_to_grid_components(east_ms: ArrayLike, north_ms: ArrayLike, gamma_deg: ArrayLike
                            ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A horizontal vector's (east, north) components in true axes turned into grid axes
    (rotation by -gamma in azimuth)."""
    g = np.radians(np.asarray(gamma_deg, float))
    e, n = np.asarray(east_ms, float), np.asarray(north_ms, float)
    return e * np.cos(g) - n * np.sin(g), e * np.sin(g) + n * np.cos(g)


def reference_point(start_xy: ArrayLike, goal_xy: ArrayLike) -> tuple[float, float]:
    """The point where a flight's constant grid frame is evaluated: the midpoint of its cruise, as
    (lat, lon) degrees. The convergence changes by about 0.1 deg across a 20 km route, so a constant
    rotation at the midpoint errs by at most ~0.05 deg on the wind (under 1 m of drift over a flight)."""
    mid = 0.5 * (np.asarray(start_xy, float) + np.asarray(goal_xy, float))
    lat, lon = to_latlon(mid[0], mid[1])
    return float(lat), float(lon)


#: A bound on the error of :class:`WindTurn`'s linear model over a route of NYC (measured 2.2e-6 rad at
#: 17 km from the reference point; the error grows with the square of the distance).
TURN_MODEL_ERROR_RAD = 1e-5


@dataclass(frozen=True)
class WindTurn:
    """How a wind of constant *true* direction turns in EPSG:32118's grid axes across a route: by
    ``delta(e, n) = de (e - e0) + dn (n - n0)`` rad from its grid direction at the reference point
    ``(e0, n0)``. The meridian convergence changes by about 0.1 deg across 20 km, so a grid wind held
    constant drifts a flight by metres in a strong wind; its linear model errs by about 2e-6 rad at
    17 km from the reference (measured; a few centimetres of drift), :data:`TURN_MODEL_ERROR_RAD`."""

    e0: float = 0.0
    n0: float = 0.0
    de_rad_per_m: float = 0.0
    dn_rad_per_m: float = 0.0

    def angle(self, east: Any, north: Any) -> Any:
        """``delta`` at planar points (numpy or CasADi), rad."""
        return self.de_rad_per_m * (east - self.e0) + self.dn_rad_per_m * (north - self.n0)

    @property
    def is_zero(self) -> bool:
        return self.de_rad_per_m == 0.0 and self.dn_rad_per_m == 0.0


def wind_turn(start_xy: ArrayLike, goal_xy: ArrayLike, step_m: float = 1000.0) -> WindTurn:
    """The :class:`WindTurn` of a route: the gradient of the convergence at :func:`reference_point` by
    central differences over ``step_m`` (the convergence is the grid's rotation from true north)."""
    mid = 0.5 * (np.asarray(start_xy, float) + np.asarray(goal_xy, float))
    e = mid[0] + np.array([step_m, -step_m, 0.0, 0.0])
    n = mid[1] + np.array([0.0, 0.0, step_m, -step_m])
    lat, lon = to_latlon(e, n)
    g = np.radians(meridian_convergence_deg(lat, lon))
    return WindTurn(float(mid[0]), float(mid[1]), float((g[0] - g[1]) / (2 * step_m)),
                    float((g[2] - g[3]) / (2 * step_m)))


def _rotated_wind(wind: "Wind", start_xy: ArrayLike, goal_xy: ArrayLike, sign: float) -> "Wind":
    """``wind`` turned by ``sign`` times the convergence at :func:`reference_point` (-1: true to grid)."""
    from uamlit.params import Wind

    lat, lon = reference_point(start_xy, goal_xy)
    e, n = true_to_grid_components(wind.east_ms, wind.north_ms, -sign * meridian_convergence_deg(lat, lon))
    return Wind(float(e), float(n))


def grid_wind(wind: "Wind", start_xy: ArrayLike, goal_xy: ArrayLike) -> "Wind":
    """The wind (given in true east/north components, as the paper and Open-Meteo give it) in the grid
    axes of EPSG:32118, rotated by the convergence at :func:`reference_point`. The OCP, the GCS edge
    costs and the planar re-simulation use this; the latitude/longitude re-simulation uses ``wind``."""
    return _rotated_wind(wind, start_xy, goal_xy, -1.0)


def true_wind(wind_grid: "Wind", start_xy: ArrayLike, goal_xy: ArrayLike) -> "Wind":
    """The inverse of :func:`grid_wind`: a wind given in grid axes turned back into true east/north
    components (rotation by +gamma at :func:`reference_point`)."""
    return _rotated_wind(wind_grid, start_xy, goal_xy, +1.0)


# --------------------------------------------------------------------------------------------------
# Heights: above mean sea level (the geoid) and above the WGS84 ellipsoid
# --------------------------------------------------------------------------------------------------
# uamlit's altitudes are heights above mean sea level (the building tops are NAVD88 / FAA AMSL). CZML
# (Cesium) positions are heights above the WGS84 ellipsoid: h = H + N, with N the geoid undulation. In New
# York City the EGM96 geoid lies about 32.7 m *below* the ellipsoid (N = -32.7 m; EGM2008 and NGS GEOID18
# agree to within a few decimetres, and N varies by well under a metre across lon -74.3..-73.6,
# lat 40.45..41.0). No geoid grid ships with PROJ's wheels and none can be fetched offline, so uamlit uses
# this documented regional value as a constant: the residual (< 1 m) is far below the 25 m buffers.

#: EGM96 geoid undulation N in New York City, metres (ellipsoidal height = height AMSL + N).
NYC_GEOID_UNDULATION_M = -32.7


def geoid_undulation_m(lat: ArrayLike, lon: ArrayLike) -> NDArray[np.float64]:
    """Geoid undulation N (metres, ellipsoid minus geoid) at (lat, lon) degrees inside :data:`NYC_BOUNDS`:
    the regional constant :data:`NYC_GEOID_UNDULATION_M`. Raises ``ValueError`` outside NYC, where it
    does not hold."""
    lat_a, lon_a = np.broadcast_arrays(np.asarray(lat, float), np.asarray(lon, float))
    lon0, lat0, lon1, lat1 = NYC_BOUNDS
    if not ((lat_a >= lat0) & (lat_a <= lat1) & (lon_a >= lon0) & (lon_a <= lon1)).all():
        raise ValueError(f"geoid undulation is only known for the NYC area (lat {lat0}..{lat1}, lon {lon0}..{lon1})")
    return np.full(lat_a.shape, NYC_GEOID_UNDULATION_M)


def amsl_to_ellipsoidal(alt_amsl_m: ArrayLike, lat: ArrayLike, lon: ArrayLike) -> NDArray[np.float64]:
    """Height above the WGS84 ellipsoid (metres) of a height above mean sea level: ``H + N``."""
    return np.asarray(alt_amsl_m, float) + geoid_undulation_m(lat, lon)
