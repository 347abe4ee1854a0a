"""Baselines that need no optimisation. BL1 (Section V-B): the back-of-the-envelope flight time.

BL1 ignores wind, obstacles and the vehicle dynamics: it climbs and descends vertically at a constant
vertical airspeed and cruises the geodesic (straight) distance at a constant horizontal airspeed
(1.5 and 50.4 m/s, after Chati et al. 2025; ``uamlit.params.BL1Speeds``).
"""

from __future__ import annotations

from dataclasses import dataclass

from uamlit.params import BL1Speeds


@dataclass(frozen=True)
class BL1Result:
    """BL1 times (s) and the cruise distance (m)."""

    distance_m: float
    ascent_s: float
    cruise_s: float
    descent_s: float

    @property
    def flight_time_s(self) -> float:
        return self.ascent_s + self.cruise_s + self.descent_s


def bl1(distance_m: float, origin_elev_m: float, dest_elev_m: float, altitude_m: float,
        speeds: BL1Speeds | None = None) -> BL1Result:
    """BL1 flight time for a cruise of ``distance_m`` at ``altitude_m`` (all heights AMSL, metres)."""
    speeds = speeds or BL1Speeds()
    for name, elev in (("origin", origin_elev_m), ("destination", dest_elev_m)):
        if elev > altitude_m:
            raise ValueError(f"{name} elevation {elev:g} m is above the cruise altitude {altitude_m:g} m")
    return BL1Result(
        distance_m=float(distance_m),
        ascent_s=(altitude_m - origin_elev_m) / speeds.vertical_ms,
        cruise_s=distance_m / speeds.cruise_ms,
        descent_s=(altitude_m - dest_elev_m) / speeds.vertical_ms,
    )
