"""The paper's parameters, written once.

Every default below is a value of the GCS-OCP paper (Table II and Sections II and IV-A). Other modules
take these dataclasses as arguments and never repeat the numbers. Units are in the field names
(``_m``, ``_ms`` = m/s, ``_deg``, ``_kw``, ``_mj``, ...) or in the docstrings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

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
    """Discretisation settings (Section IV-B); the NLP solver's are :class:`SolverOptions`."""

    #: Intervals in vertical ascent N_as.
    n_ascent: int = 10
    #: Intervals in vertical descent N_de.
    n_descent: int = 10
    #: Cruise interval counts N_cr tried (the paper varies N_cr between 20 and 100).
    n_cruise: tuple[int, ...] = (20, 40, 60, 80, 100)


@dataclass(frozen=True)
class SolverOptions:
    """Every IPOPT setting of one OCP solve, in one place (defaults: the paper's, Section IV-D).

    :class:`uamlit.trajectory.ocp.OcpOptions` carries one (``solver``); the planning pipeline's
    :class:`uamlit.pipeline.PlanConfig` gives its own budget (200 iterations, a 30-minute safety net).
    """

    #: IPOPT convergence tolerance (the paper's).
    tol: float = 1e-4
    #: The tolerance of the energy and cost-index objectives (beyond the paper). Their minimum is flat
    #: (the energy changes little with the flight time near it): on a 5 km dog-leg IPOPT stopped 0.05 %
    #: above the minimum energy at 1e-4, on it at 1e-6, for 8 more iterations.
    energy_tol: float = 1e-6
    #: IPOPT iteration limit of one solve (the paper's): the deterministic budget, so convergence never
    #: depends on the machine's speed.
    max_iterations: int = 3000
    #: Safety net on the wall time of one solve, s (IPOPT's ``max_wall_time``; inf: none). A solve it
    #: stops is reported as ``timeout``, its own, machine-dependent status.
    max_wall_time_s: float = math.inf
    #: IPOPT barrier-parameter strategy. ``"adaptive"`` needed ~40 % fewer iterations than IPOPT's
    #: default ``"monotone"`` in the benchmark and, at the paper's tol = 1e-4, stopped at slightly
    #: shorter flight times (0.1-0.5 %).
    mu_strategy: str = "adaptive"
    #: IPOPT print level (0: silent).
    print_level: int = 0
    #: Further IPOPT options as (name, value) pairs, e.g. (("linear_solver", "mumps"),).
    extra: tuple[tuple[str, Any], ...] = ()

    def __post_init__(self) -> None:
        if not (self.tol > 0 and self.energy_tol > 0):
            raise ValueError(f"solver tolerances must be positive, got {self.tol:g} and {self.energy_tol:g}")
        if not self.max_iterations >= 1:
            raise ValueError(f"solver iteration limit must be at least 1, got {self.max_iterations}")
        if not self.max_wall_time_s > 0:
            raise ValueError(f"solver wall-time safety net must be positive, got {self.max_wall_time_s:g}")

    def nlpsol_options(self, objective: str = "time") -> dict[str, Any]:
        """CasADi ``nlpsol`` options for IPOPT (with CasADi's timing records on) for an OCP minimising
        ``objective`` (``time``: ``tol``; otherwise the smaller of ``tol`` and ``energy_tol``)."""
        tol = self.tol if objective == "time" else min(self.tol, self.energy_tol)
        opts: dict[str, Any] = {"ipopt.tol": tol, "ipopt.max_iter": int(self.max_iterations),
                                "ipopt.print_level": int(self.print_level), "ipopt.sb": "yes",
                                "ipopt.mu_strategy": self.mu_strategy, "print_time": False, "record_time": True}
        if math.isfinite(self.max_wall_time_s):
            opts["ipopt.max_wall_time"] = float(self.max_wall_time_s)
        opts.update({f"ipopt.{k}": v for k, v in self.extra})
        return opts

    def spend(self, spent_s: float) -> "SolverOptions":
        """These options with ``spent_s`` taken off the wall-time safety net (at least 1 ms left)."""
        if spent_s <= 0 or not math.isfinite(self.max_wall_time_s):
            return self
        return replace(self, max_wall_time_s=max(self.max_wall_time_s - spent_s, 1e-3))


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


def parameter_table(params: Params | None = None,
                    solver: SolverOptions | None = None) -> list[tuple[str, str, str, str]]:
    """Rows (group, name, value, unit) of every parameter and of the paper's solver settings, for the
    book's parameter table; numbers are formatted exactly (``%g`` with 6 significant digits), never
    rounded to a display precision."""
    from dataclasses import fields

    params = params or Params()
    groups = [(f.name, getattr(params, f.name)) for f in fields(params)] + [("solver", solver or SolverOptions())]
    rows: list[tuple[str, str, str, str]] = []
    for group_name, group in groups:
        for f in fields(group):
            value = getattr(group, f.name)
            if f.name == "extra" and not value:
                continue
            name, unit = _split_unit(f.name)
            rows.append((group_name, name, _format_value(value), unit))
    return rows


def _format_value(value: Any) -> str:
    if isinstance(value, tuple):
        return ", ".join(_format_value(v) for v in value)
    return f"{value:g}" if isinstance(value, (int, float)) else str(value)


_UNITS = {
    "_kg": "kg", "_m2": "m²", "_ms2": "m/s²", "_ms": "m/s", "_rads": "rad/s", "_degs": "°/s",
    "_deg": "°", "_kw": "kW", "_mj": "MJ", "_m": "m", "_s": "s",
}


def _split_unit(name: str) -> tuple[str, str]:
    for suffix, unit in _UNITS.items():
        if name.endswith(suffix):
            return name[: -len(suffix)], unit
    return name, ""
