"""The paper's parameters, written once.

Every default below is a value of the GCS-OCP paper (Table II and Sections II and IV-A). Other modules
take these dataclasses as arguments and never repeat the numbers. Units are in the field names
(``_m``, ``_ms`` = m/s, ``_deg``, ``_kw``, ``_mj``, ...) or in the docstrings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

#: Acceleration due to gravity used by the paper, m/s^2 (Section II-B).
G_MS2 = 9.8
#: Air density used by the paper, kg/m^3 (Section II-A).
RHO_KGM3 = 1.225
#: Earth radius used in the paper's latitude/longitude cruise dynamics, m (Section II-B).
EARTH_RADIUS_M = 6_371_000.0


@dataclass(frozen=True)
class Vehicle:
    """The 2940 kg quadcopter eVTOL of the paper (Table II), after Pradeep & Wei (2020)."""

    mass_kg: float = 2940.0
    #: Reference area S for drag, m^2.
    ref_area_m2: float = 1.1984
    #: Fuselage drag coefficient C_D (dimensionless).
    drag_coeff: float = 1.0
    #: Induced power factor kappa.
    induced_power_factor: float = 1.15
    #: Rotor angular speed Omega, rad/s.
    rotor_speed_rads: float = 30.12
    #: Rotor radius R, m.
    rotor_radius_m: float = 4.0
    #: Rotor solidity ratio sigma.
    solidity: float = 0.055
    #: Mean blade drag coefficient C_dr.
    blade_drag_coeff: float = 0.0089
    #: Number of rotors n_r.
    n_rotors: int = 4
    #: Efficiency parameter eta.
    efficiency: float = 0.9
    #: Maximum battery power P_max, kW.
    max_power_kw: float = 494.25
    #: Usable battery energy E_max, MJ (0.85 x 1331 MJ).
    max_energy_mj: float = 0.85 * 1331.0

    @property
    def weight_n(self) -> float:
        """Weight m g, N."""
        return self.mass_kg * G_MS2


@dataclass(frozen=True)
class Limits:
    """Operating limits (Eq. 9 and Table II) and the obstacle buffers (Section II-D)."""

    #: Maximum vertical airspeed V_v,max, m/s.
    max_vertical_speed_ms: float = 1.5
    #: Maximum horizontal airspeed V_l,max, m/s.
    max_horizontal_speed_ms: float = 50.4
    #: Maximum pitch |theta|, degrees.
    max_pitch_deg: float = 10.0
    #: Maximum roll |phi|, degrees.
    max_roll_deg: float = 10.0
    #: Maximum pitch rate, degrees/s.
    max_pitch_rate_degs: float = 5.0
    #: Maximum roll rate, degrees/s.
    max_roll_rate_degs: float = 5.0
    #: Maximum horizontal and vertical acceleration a_max = g / sqrt(2), m/s^2.
    max_accel_ms2: float = G_MS2 / math.sqrt(2.0)
    #: Lowest permissible cruise altitude h_min, m AMSL.
    min_altitude_m: float = 136.0
    #: Highest permissible cruise altitude h_max, m AMSL.
    max_altitude_m: float = 1225.0
    #: Vertical safety buffer L_v added to building tops, m.
    vertical_buffer_m: float = 50.0
    #: Lateral safety buffer L_l around building planforms, m.
    lateral_buffer_m: float = 25.0

    def check_altitude(self, altitude_m: float) -> None:
        """Raise ``ValueError`` naming the problem when a cruise altitude is outside [h_min, h_max]."""
        if not (self.min_altitude_m <= altitude_m <= self.max_altitude_m):
            raise ValueError(
                f"cruise altitude {altitude_m:g} m is outside the permitted "
                f"{self.min_altitude_m:g}-{self.max_altitude_m:g} m AMSL"
            )


@dataclass(frozen=True)
class Wind:
    """A constant, horizontal wind field (Section II): eastward and northward components, m/s.

    The default is the paper's Open-Meteo estimate for NYC (W_E = 1.6, W_N = 4.9 m/s).
    """

    east_ms: float = 1.6
    north_ms: float = 4.9

    @property
    def speed_ms(self) -> float:
        return math.hypot(self.east_ms, self.north_ms)

    @property
    def vector(self) -> tuple[float, float]:
        """(east, north), m/s."""
        return (self.east_ms, self.north_ms)


@dataclass(frozen=True)
class Transcription:
    """Discretisation and NLP-solver settings (Sections IV-B and IV-D)."""

    #: Intervals in vertical ascent N_as.
    n_ascent: int = 10
    #: Intervals in vertical descent N_de.
    n_descent: int = 10
    #: Cruise interval counts N_cr tried (the paper varies N_cr between 20 and 100).
    n_cruise: tuple[int, ...] = (20, 40, 60, 80, 100)
    #: IPOPT convergence tolerance.
    ipopt_tol: float = 1e-4
    #: IPOPT iteration limit.
    ipopt_max_iter: int = 3000


@dataclass(frozen=True)
class BL1Speeds:
    """The back-of-the-envelope baseline BL1 (Section V-B, after Chati et al. 2025)."""

    #: Constant vertical airspeed in ascent and descent, m/s.
    vertical_ms: float = 1.5
    #: Constant cruise airspeed, m/s.
    cruise_ms: float = 50.4


@dataclass(frozen=True)
class CorridorOptions:
    """Cruise-corridor settings (Section III-A)."""

    #: Half-width of the corridor rectangle on each side of the straight start-goal line, m.
    #: The paper uses 500-1500 m depending on the scenario.
    half_width_m: float = 1000.0
    #: Largest distance between neighbouring seed points of the corridor grid, m.
    max_seed_spacing_m: float = 141.0
    #: Extension of the rectangle beyond the start and the end of cruise along the line, m. The paper's
    #: rectangle ends at the two points; a small margin keeps them strictly inside (not on an edge), so
    #: that "the region containing the start" is well defined in floating point.
    end_margin_m: float = 100.0


@dataclass(frozen=True)
class Params:
    """All parameters of one study, each group with the paper's defaults."""

    vehicle: Vehicle = field(default_factory=Vehicle)
    limits: Limits = field(default_factory=Limits)
    wind: Wind = field(default_factory=Wind)
    transcription: Transcription = field(default_factory=Transcription)
    bl1: BL1Speeds = field(default_factory=BL1Speeds)
    corridor: CorridorOptions = field(default_factory=CorridorOptions)


def parameter_table(params: Params | None = None) -> list[tuple[str, str, str, str]]:
    """Rows (group, name, value, unit) of every parameter, for the book's parameter table; values are
    formatted exactly (``%g`` with 6 significant digits), never rounded to a display precision."""
    from dataclasses import fields

    params = params or Params()
    rows: list[tuple[str, str, str, str]] = []
    for group_field in fields(params):
        group = getattr(params, group_field.name)
        for f in fields(group):
            value = getattr(group, f.name)
            name, unit = _split_unit(f.name)
            text = ", ".join(f"{v:g}" for v in value) if isinstance(value, tuple) else f"{value:g}"
            rows.append((group_field.name, name, text, unit))
    return rows


_UNITS = {
    "_kg": "kg", "_m2": "m²", "_ms2": "m/s²", "_ms": "m/s", "_rads": "rad/s", "_degs": "°/s",
    "_deg": "°", "_kw": "kW", "_mj": "MJ", "_m": "m",
}


def _split_unit(name: str) -> tuple[str, str]:
    for suffix, unit in _UNITS.items():
        if name.endswith(suffix):
            return name[: -len(suffix)], unit
    return name, ""
