"""Scenarios: origin-destination pairs with a cruise altitude, as in the rows of the paper's Table III.

``data/scenarios.csv`` holds the 18 rows of Table III. The paper does not publish its origins, only
their distance to JFK and their elevation; uamlit's origins are reconstructed (see the book's chapter 1):
each lies on the circle around the JFK point whose radius is the distance implied by the paper's BL1
column, and keeps the paper's origin elevation.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from uamlit.data.geo import check_in_nyc, geodesic_distance_m

#: The repository's data folder (scenarios and the paper's Table III).
DATA_DIR = Path(__file__).resolve().parents[3] / "data"
SCENARIOS_CSV = DATA_DIR / "scenarios.csv"
PAPER_TABLE3_CSV = DATA_DIR / "paper_table3.csv"

#: Plausible ground (pad, roof) elevations of a flight's end points in NYC, m AMSL: the lowest ground is a
#: little below sea level, and the highest vertiport would be a roof of at most ~200 m.
ELEVATION_RANGE_M = (-10.0, 200.0)

_COLUMNS = ("origin", "name", "lat", "lon", "elev_m", "altitude_m", "dest_lat", "dest_lon", "dest_elev_m")


@dataclass(frozen=True)
class Scenario:
    """One flight: origin and destination (degrees, elevations in m AMSL) and the cruise altitude."""

    origin_lat: float
    origin_lon: float
    altitude_m: float
    origin_elev_m: float = 0.0
    dest_lat: float = 40.63972
    dest_lon: float = -73.77889
    dest_elev_m: float = 4.0
    origin_id: str = "custom"
    name: str = ""

    @property
    def distance_m(self) -> float:
        """Geodesic distance origin-destination (WGS84), metres."""
        return geodesic_distance_m(self.origin_lat, self.origin_lon, self.dest_lat, self.dest_lon)

    @property
    def label(self) -> str:
        return f"origin {self.origin_id} at {self.altitude_m:g} m"

    def validate(self) -> None:
        """Raise ``ValueError`` for coordinates outside NYC, elevations outside :data:`ELEVATION_RANGE_M`
        or elevations above the cruise altitude."""
        check_in_nyc(self.origin_lat, self.origin_lon, "origin")
        check_in_nyc(self.dest_lat, self.dest_lon, "destination")
        lo, hi = ELEVATION_RANGE_M
        for what, elev in (("origin", self.origin_elev_m), ("destination", self.dest_elev_m)):
            if not lo <= elev <= hi:
                raise ValueError(f"{what} elevation {elev:g} m is outside the plausible NYC range {lo:g}..{hi:g} m AMSL")
            if elev >= self.altitude_m:
                raise ValueError(f"{what} elevation {elev:g} m is not below the cruise altitude {self.altitude_m:g} m")


def load_scenarios(path: str | Path = SCENARIOS_CSV) -> list[Scenario]:
    """Read a scenario CSV (columns: origin, name, lat, lon, elev_m, altitude_m, dest_lat, dest_lon,
    dest_elev_m; the last three default to JFK when absent)."""
    path = Path(path)
    try:
        df = pd.read_csv(path)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise ValueError(f"{path}: cannot read scenarios ({exc})") from exc
    missing = [c for c in _COLUMNS[:6] if c not in df.columns and c != "name"]
    if missing:
        raise ValueError(f"{path}: missing column(s) {', '.join(missing)}")
    default = Scenario(0.0, 0.0, 0.0)
    out = []
    for i, r in df.iterrows():
        try:
            out.append(Scenario(
                origin_lat=float(r["lat"]), origin_lon=float(r["lon"]), altitude_m=float(r["altitude_m"]),
                origin_elev_m=float(r["elev_m"]),
                dest_lat=float(r.get("dest_lat", default.dest_lat)),
                dest_lon=float(r.get("dest_lon", default.dest_lon)),
                dest_elev_m=float(r.get("dest_elev_m", default.dest_elev_m)),
                origin_id=str(r["origin"]), name=str(r.get("name", "")),
            ))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{path}: row {i + 2} is malformed ({exc})") from exc
    return out


def load_paper_table3(path: str | Path = PAPER_TABLE3_CSV) -> pd.DataFrame:
    """The paper's Table III (times in s; ``DNC`` = did not converge, read as NaN with a flag)."""
    df = pd.read_csv(path)
    df["docp_dnc"] = df["docp_flight_s"].astype(str).str.upper().eq("DNC")
    for col in ("docp_flight_s", "docp_runtime_s", "docp_ipopt_s", "diff_docp_pct"):
        df[col] = pd.to_numeric(df[col], errors="coerce")
    return df


def table3_scenarios() -> list[Scenario]:
    """The 18 Table III scenarios of ``data/scenarios.csv``."""
    return load_scenarios(SCENARIOS_CSV)
