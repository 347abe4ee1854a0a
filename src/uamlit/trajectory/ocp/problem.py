"""The problem and result types of the OCP: :class:`OcpProblem`, :class:`OcpOptions`, :class:`SolveRecord`,
:class:`Trajectory`, :class:`OcpResult` and the IPOPT status constants.

The transcription they configure is described in the package docstring (:mod:`uamlit.trajectory.ocp`).
"""

from __future__ import annotations

import math
from pathlib import Path
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from uamlit.margins import OBSTACLE_MARGIN_M
from uamlit.io import json_safe  # noqa: F401 - re-exported: the one JSON conversion
from uamlit.params import Limits, SolverOptions, Transcription, Vehicle, Wind
from uamlit.trajectory import dynamics as dyn

Scheme = Literal["euler", "trapezoid", "hermite-simpson"]
NodeAllocation = Literal["equal", "time"]
SegmentDurations = Literal["free", "shared"]
Objective = Literal["time", "energy", "cost-index"]
#: The objectives an OCP can minimise (:attr:`OcpOptions.objective`).
OBJECTIVES: tuple[str, ...] = ("time", "energy", "cost-index")

#: IPOPT return statuses counted as converged.
CONVERGED_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
#: IPOPT return statuses of a solve stopped by the wall-time safety net (machine dependent).
TIMEOUT_STATUSES = ("Maximum_WallTime_Exceeded", "Maximum_CpuTime_Exceeded")


def check_objective(objective: str, cost_index_s_per_mj: float) -> None:
    """Raise ``ValueError`` (one line) for an unknown objective or a cost index that is not >= 0 s/MJ."""
    if objective not in OBJECTIVES:
        raise ValueError(f"unknown objective {objective!r}; choose from {', '.join(OBJECTIVES)}")
    if not (math.isfinite(cost_index_s_per_mj) and cost_index_s_per_mj >= 0):
        raise ValueError(f"the cost index must be a finite number >= 0 s/MJ, got {cost_index_s_per_mj:g}")


def objective_value(objective: str, cost_index_s_per_mj: float, flight_time_s: Any, energy_mj: Any) -> Any:
    """What ``objective`` gives flights of these times and energies (numbers or arrays and columns alike):
    the time, the energy (MJ), or ``t_F + c E`` (s)."""
    if objective == "energy":
        return energy_mj
    if objective == "cost-index":
        return flight_time_s + cost_index_s_per_mj * energy_mj
    return flight_time_s


def _calm(wind: Wind) -> bool:
    """No wind: the hover heading ``atan2(-W_E, -W_N)`` is undefined, and left free."""
    return dyn.is_calm(wind)


# --------------------------------------------------------------------------------------------------
# Problem, options, results
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class OcpProblem:
    """One trajectory-design problem: vertiports, elevations, cruise altitude and the paper's parameters.

    Points are EPSG:32118 (east, north) metres; altitudes are metres AMSL.
    """

    origin_xy: tuple[float, float]
    destination_xy: tuple[float, float]
    origin_elevation_m: float
    destination_elevation_m: float
    cruise_altitude_m: float
    vehicle: Vehicle = field(default_factory=Vehicle)
    limits: Limits = field(default_factory=Limits)
    wind: Wind = field(default_factory=Wind)
    transcription: Transcription = field(default_factory=Transcription)
    #: Wind that varies with altitude (:mod:`uamlit.data.wind_profile`), or None for the constant ``wind``.
    #: The vertical phases hover in ``W(h)`` (``V_l = |W(h)|``); the cruise flies in ``wind``, which must
    #: then be the profile's wind at the cruise altitude (:meth:`with_profile` makes such a problem).
    wind_profile: Any = None
    #: Planar metres per metre flown in cruise (:func:`uamlit.trajectory.dynamics.planar_scale`: the
    #: projection's scale factor and the cruise altitude's); 1 for a flat-earth problem.
    planar_scale: float = 1.0
    #: How the cruise wind turns in grid axes across the route (:class:`uamlit.data.geo.WindTurn`; None:
    #: a constant grid wind, the flat-earth problem).
    wind_turn: Any = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "origin_xy", tuple(float(v) for v in self.origin_xy))
        object.__setattr__(self, "destination_xy", tuple(float(v) for v in self.destination_xy))
        self.limits.check_altitude(self.cruise_altitude_m)
        for name, elev in (("origin", self.origin_elevation_m), ("destination", self.destination_elevation_m)):
            if not elev < self.cruise_altitude_m:
                raise ValueError(f"{name} elevation {elev:g} m is not below the cruise altitude "
                                 f"{self.cruise_altitude_m:g} m")
        if math.dist(self.origin_xy, self.destination_xy) < 1.0:
            raise ValueError("origin and destination coincide")
        if self.wind.speed_ms >= self.limits.max_horizontal_speed_ms:
            raise ValueError("wind speed is not below the maximum horizontal airspeed: cannot hover")
        if self.wind_profile is not None:   # (the cruise wind may be in grid axes, the profile in true ones,
            # and snapped to 30 bits: uamlit.margins.snapped)
            if abs(float(self.wind_profile.speed(self.cruise_altitude_m)) - self.wind.speed_ms) > 1e-7:
                raise ValueError("the cruise wind is not the wind profile's wind at the cruise altitude")
            lo = min(self.origin_elevation_m, self.destination_elevation_m)
            h = np.linspace(lo, self.cruise_altitude_m, 200)
            if float(np.max(self.wind_profile.speed(h))) >= self.limits.max_horizontal_speed_ms:
                raise ValueError("the wind profile reaches the maximum horizontal airspeed: cannot hover")

    def with_profile(self, profile: Any, cruise_wind: Wind | None = None) -> "OcpProblem":
        """This problem in the wind profile ``profile``: the cruise in ``cruise_wind`` (default: the
        profile's wind at the cruise altitude; the pipeline passes it in EPSG:32118 grid axes)."""
        from dataclasses import replace

        return replace(self, wind=cruise_wind or profile.at(self.cruise_altitude_m), wind_profile=profile)

    def vertical_airspeed_ms(self, altitude_m: Any) -> Any:
        """The hover airspeed ``|W(h)|`` of the vertical phases (numpy or CasADi; the constant hover
        airspeed of ``wind`` without a profile)."""
        if self.wind_profile is None:
            return dyn.hover_airspeed(self.wind)
        return self.wind_profile.speed(altitude_m)

    @property
    def distance_m(self) -> float:
        """Straight-line planar distance between origin and destination."""
        return math.dist(self.origin_xy, self.destination_xy)


@dataclass(frozen=True)
class TranscriptionOptions:
    """How the three phases are cut into intervals and collocated. The paper's are ``scheme="euler"``,
    ``node_allocation="equal"``, ``segment_durations="shared"``, ``end_refinement=0`` and
    ``vertical_end_refinement=0`` (:meth:`paper`); the defaults are the better-measured ones
    (``benchmarks/bench_ocp.py``): Hermite-Simpson re-simulates to within metres where Euler drifts by
    kilometres, and free per-segment durations give 15-20 % shorter flights through several regions
    than one shared step (a shared step forces equal time in every region)."""

    #: Quadrature of the dynamics: ``"euler"`` (paper), ``"trapezoid"`` or ``"hermite-simpson"``.
    scheme: Scheme = "hermite-simpson"
    #: Cruise nodes per segment: ``"equal"`` (paper: N_cr divided equally among the regions) or
    #: ``"time"`` (proportional to the guessed time spent in each segment; at least one each).
    node_allocation: NodeAllocation = "time"
    #: ``"free"``: every cruise segment has its own duration; ``"shared"``: one step for all cruise.
    segment_durations: SegmentDurations = "free"
    #: With ``segment_durations="free"``: this many extra cruise intervals (on top of N_cr) open the
    #: first segment and as many close the last, each group with its own duration, so that the
    #: low-speed turn from the hover heading (into the wind) towards the route and the acceleration are
    #: resolved by short steps (see the package docstring). 0 disables them (exactly N_cr intervals).
    end_refinement: int = 30
    #: Longest interval allowed in those end blocks, s (``inf``: no limit). 30 x 1 s covers the turn and
    #: the acceleration from hover to near V_l,max. Measured on a straight 20 km run (N_cr = 40), the
    #: planar re-simulation ends 7.5 m from the solution with 20 x 1 s, 54 m with 20 x 0.5 s (the
    #: acceleration then spills into the long interior intervals), 0.7 m with 30 x 1 s; the earlier
    #: 10 x 3 s left 38-58 m on the real rows (a ~0.13 degree heading error from the turn out of hover).
    end_step_max_s: float = 1.0
    #: Intervals added at each end of each vertical phase (on top of N_as / N_de), each end group with
    #: its own free duration: the ramps from rest to V_v,max and back take a fraction of a second
    #: (thrust has no rate limit), and with ten equal steps of ~9 s the cubic speed profile spent
    #: about 4 s on each ramp (ascent 95.9 s against its 88.9 s bound on the no-obstacle row 1/163).
    #: 0 gives the paper's N_as equal intervals.
    vertical_end_refinement: int = 2
    #: Hermite-Simpson only: the speed, pitch, roll and rate bounds hold *between* the collocation
    #: points too, not only at them. The speeds V_v and V_l are cubic on each interval (the Hermite
    #: interpolant of the transcription) and stay within their bounds when the cubic's Bernstein
    #: coefficients ``x_k + h f_k / 3`` and ``x_{k+1} - h f_{k+1} / 3`` do (convex hull); the pitch and roll
    #: are quadratic (node, midpoint, node) and stay within ``+-max`` when ``2 u_m - (u_k + u_{k+1}) / 2``
    #: does; the rates are bounded on the quadratic (``quadratic_rate_limits``). Without this, the
    #: re-simulated flight exceeded V_v,max by 40 % and V_l,max by 9 % between the points of otherwise
    #: feasible solutions (``benchmarks/bench_ocp.py``).
    continuous_bounds: bool = True
    #: Hermite-Simpson only: bound the pitch and roll rates on the quadratic control interpolant (exact
    #: in continuous time) instead of by point differences (implied by ``continuous_bounds``).
    quadratic_rate_limits: bool = False

    @classmethod
    def paper(cls) -> "TranscriptionOptions":
        """The paper's transcription (Section IV-B): forward Euler, one shared cruise step, the cruise
        nodes split equally among the regions, no refined ends."""
        return cls(scheme="euler", node_allocation="equal", segment_durations="shared", end_refinement=0,
                   vertical_end_refinement=0)

@dataclass(frozen=True)
class GuardOptions:
    """Mesh-accuracy and numerical guards of the cruise: rows that are no part of the model but keep the
    transcribed flight close to the one flown (see the package docstring)."""

    #: Mesh-accuracy guard: over one cruise interval (node to node) ``V_l + airspeed_ratio_offset_ms``
    #: may change by at most this factor (``inf`` disables it). The turn rate ``T sin(phi) / (m V_l)``
    #: varies like ``1 / V_l``; Simpson's rule on ``1 / V`` over an interval where V grows by a factor
    #: 2 errs by 0.2 %, by a factor 10 (the free grid's choice: hover speed to V_l,max in one long
    #: interval) by 18 %, which left 30 degrees of heading error (km of drift) on real rows.
    max_airspeed_ratio: float = 2.0
    #: Offset in that ratio, m/s (> 0, so that a cruise from V_l = 0 in calm air can accelerate).
    airspeed_ratio_offset_ms: float = 1.0
    #: Mesh-accuracy guard (Hermite-Simpson; ``inf`` disables it): on every cruise interval outside the
    #: end blocks, Simpson's rule for the heading (``psi' = omega``) agrees within this, rad, with Boole's
    #: five-point rule, whose two extra points (at 1/4 and 3/4 of the interval) evaluate
    #: ``T sin(phi) / (m V_l)`` on the controls' quadratics and the airspeed's Hermite cubic -- the flight
    #: the re-simulation flies (see :func:`_quadrature_error_guard`). A heading error persists along the
    #: rest of the route: on Table III row 5 (136 m) a roll-out during the end of the acceleration in
    #: one 14.6 s interval made 0.21 degrees (99 m of drift at N_cr = 40, 35 m at 60); with 1e-5 the same
    #: solves drift 2-4 m for the same flight time (within 0.01 %).
    heading_error_tol_rad: float = 1e-5
    #: The same guard on the positions (``east' = V_l sin(psi) + W_E``, north likewise, with the heading
    #: on its Hermite cubic), m per interval (``inf`` disables it).
    position_error_tol_m: float = math.inf
    #: The same guard on the battery energy (``E' = P`` with the power of the flown controls at the
    #: quarter points), J per interval (``inf`` disables it), when the objective weighs energy
    #: (:attr:`weighs_energy`). Simpson's rule is exact for a quadratic power, but the power is not
    #: quadratic where the pitch swings within one long interval (the climb term ``max(T V sin(alpha),
    #: 0)`` and the induced power): minimising energy, the NLP put such swings into 24 s intervals and
    #: under-counted the energy they cost, by 1.4 % on Table III row 3 (136 m) at N_cr = 100 (the
    #: flown energy, integrated densely on the re-simulation, 116.22 MJ against the NLP's 114.60 MJ);
    #: with 1 kJ it errs by 0.003 %. Minimum-time flights are not guarded: their energy is a tie-break,
    #: and the NLP over-counts it there (0.06 % on the same row).
    energy_error_tol_j: float = 1000.0
    #: Mesh-accuracy guard at the midpoints, m, when the objective weighs energy: the Hermite cubic puts
    #: an interval's midpoint ``h^2 (a_0 - 2 a_m + a_1) / 96`` from the flight whose acceleration is the
    #: quadratic through the point values ``a`` (along the path ``a_l``, across it ``V_l omega``).
    midpoint_error_tol_m: float = 1.0
    #: The midpoint guard on every objective, minimum time too (the guarded re-solve of the bound-driven
    #: search sets it, :func:`uamlit.trajectory.algorithm1.solve_guarded_on_demand`).
    midpoint_guard_always: bool = False
    #: Numerical guard on the turn rate |omega|, rad/s (inactive above ~2 m/s airspeed).
    max_turn_rate_rads: float = 1.0

@dataclass(frozen=True)
class CircleOptions:
    """D-OCP's obstacles as circles: the active set of (piece, circle) pairs (:func:`solve_d_ocp`)."""

    #: D-OCP: constrain each cruise piece only against the circles near it and grow that set until the
    #: solution clears every circle (the active-set loop of :func:`solve_d_ocp`); ``False`` gives every
    #: (piece, circle) pair its separating direction in one solve.
    active_set: bool = True
    #: D-OCP active set, first solve: a (piece, circle) pair is kept when the circle, grown by its
    #: ``obstacle_margin_m``, comes within this distance of the piece's initial guess, m.
    reach_m: float = 400.0
    #: D-OCP active set, later solves: a pair not kept is added (with the same circle's pairs of the two
    #: neighbouring pieces) when the solved piece's control-point hull comes within this distance of the
    #: grown circle, m (0: only pairs that the solution violates; ``inf``: every pair after the first
    #: solve, i.e. the full problem re-solved from the reduced optimum). The loop ends when none is added.
    guard_m: float = 50.0
    #: D-OCP active set: at most this many solves on a reduced pair set; if the last one still comes
    #: within ``guard_m`` of a circle it was not constrained against, one more solve with every pair.
    max_rounds: int = 4

@dataclass(frozen=True)
class GuessOptions:
    """The initial guess: the candidate's polyline flown at a fraction of the limits (:func:`time_parametrise`)."""

    #: Cruise airspeed of the initial guess as a fraction of V_l,max.
    speed_fraction: float = 0.9
    #: Vertical airspeed of the initial guess as a fraction of V_v,max.
    vertical_fraction: float = 0.95
    #: Along-path acceleration of the initial guess's speed profile, m/s^2.
    accel_ms2: float = 1.0

@dataclass(frozen=True)
class OcpOptions:
    """Everything that decides how an OCP is transcribed and solved, one idea per group: the
    transcription (:class:`TranscriptionOptions`), the guards (:class:`GuardOptions`), D-OCP's circles
    (:class:`CircleOptions`), the initial guess (:class:`GuessOptions`), the obstacles' rows, the
    objective and the solver (:class:`uamlit.params.SolverOptions`)."""

    #: How the phases are cut into intervals and collocated.
    transcription: TranscriptionOptions = field(default_factory=TranscriptionOptions)
    #: The cruise's mesh-accuracy and numerical guards.
    guards: GuardOptions = field(default_factory=GuardOptions)
    #: D-OCP's circle active set.
    circles: CircleOptions = field(default_factory=CircleOptions)
    #: The initial guess.
    guess: GuessOptions = field(default_factory=GuessOptions)
    #: Cruise curve inside its regions: the Bernstein control points of each cruise interval's
    #: Hermite cubic of position (``x_k + h v_k / 3`` and ``x_{k+1} - h v_{k+1} / 3``) satisfy the
    #: interval's region (GCS-OCP) or clear every circle (D-OCP), so the continuous curve, not only its
    #: points, avoids the obstacles (convex hull). Hermite-Simpson only.
    continuous_obstacles: bool = True
    #: Safety margin, m: the regions are shrunk by it (``A x <= b - margin``, unit normals) and the D-OCP
    #: circles grown by it, so that the flown flight -- which differs from the solved curve by the
    #: re-simulation's drift and IPOPT's constraint tolerance -- stays outside the exact 25 m buffer.
    obstacle_margin_m: float = OBSTACLE_MARGIN_M
    #: Weight of the quadratic penalty on consecutive control differences (mean of squares, controls
    #: scaled by m g and by their angle limits) added to the objective t_F / t_ref; 0 disables it.
    #: It suppressed node/midpoint roll ringing before ``continuous_bounds``, which now does that job
    #: (see the package docstring); with both, IPOPT needed 20-60 % more time for the same solutions.
    control_smoothing: float = 0.0
    #: The control smoothing used instead when the objective weighs energy (:attr:`weighs_energy`). The
    #: least-energy cruise is a singular arc: its power is nearly linear in the pitch (``T V sin(theta)``
    #: at the level thrust), so the NLP is almost indifferent to how the pitch is spread over an
    #: interval and Hermite-Simpson's pitch chatters between nodes and midpoints (7.8 degrees at the
    #: nodes, 0 at the midpoints, on the same mean), a flight the midpoints describe 14 m away from the
    #: one flown. The penalty picks the smooth representative: on that row the re-simulation drifts
    #: 1.2 m instead of 11-15 m for 0.07 % more energy.
    energy_control_smoothing: float = 0.1
    #: Weight of the battery energy E(t_F) / E_guess added to the objective t_F / t_ref. The minimum
    #: time is nearly degenerate in cruise (pitch and thrust can alternate between node and midpoint at
    #: the same mean acceleration while V_l sits on its bound); a tiny energy term picks the
    #: least-energy trajectory among the (almost) fastest ones. 0 disables it.
    energy_weight: float = 1e-2
    #: The IPOPT settings (:class:`uamlit.params.SolverOptions`; default: the paper's tolerance and
    #: iteration limit).
    solver: SolverOptions = field(default_factory=SolverOptions)
    #: What is minimised: ``"time"`` (the paper's t_F, with the tiny ``energy_weight`` tie-break),
    #: ``"energy"`` (the battery energy E(t_F)) or ``"cost-index"`` (``t_F + c E(t_F)``, ``c`` =
    #: ``cost_index_s_per_mj`` seconds per MJ: what one MJ is worth in seconds of flight).
    objective: Objective = "time"
    #: The cost index c of ``objective="cost-index"``, s/MJ (0: minimum time; large: minimum energy).
    cost_index_s_per_mj: float = 0.0

    def __post_init__(self) -> None:
        check_objective(self.objective, self.cost_index_s_per_mj)

    @property
    def weighs_energy(self) -> bool:
        """Whether the objective weighs the energy beyond a tie-break (``energy``, or a cost index > 0)."""
        return self.objective == "energy" or (self.objective == "cost-index" and self.cost_index_s_per_mj > 0)

    @property
    def smoothing(self) -> float:
        """The control smoothing weight of this objective (``control_smoothing``, or
        ``energy_control_smoothing`` when it weighs energy)."""
        return self.energy_control_smoothing if self.weighs_energy else self.control_smoothing

    def objective_value(self, flight_time_s: float, energy_mj: float) -> float:
        """The value this objective gives a flight (s for time and cost index, MJ for energy)."""
        return float(objective_value(self.objective, self.cost_index_s_per_mj, float(flight_time_s),
                                     float(energy_mj)))


@dataclass(frozen=True)
class SolveRecord:
    """One IPOPT run.

    ``flight_time_s`` is NaN for a solve that did not converge; :meth:`to_dict` gives JSON-safe values
    (``None`` instead of NaN / inf).
    """

    label: str
    n_cruise: int
    scheme: str
    status: str
    converged: bool
    iterations: int
    ipopt_time_s: float
    #: Building the NLP: the transcription plus CasADi's solver with its derivatives, s.
    build_time_s: float
    n_variables: int
    n_constraints: int
    flight_time_s: float
    #: Cruise intervals actually transcribed: ``n_cruise`` (N_cr, raised to the number of segments if
    #: smaller) plus the end blocks' ``2 * TranscriptionOptions.end_refinement``.
    n_cruise_intervals: int = 0
    #: Whether the selection's ``accept`` test approved the converged solution: ``True`` / ``False``;
    #: ``None`` if the solve did not converge or no test was given.
    accepted: bool | None = None
    #: D-OCP: solves of the circle active-set loop behind this record (its ``iterations``,
    #: ``ipopt_time_s`` and ``build_time_s`` are their totals; the NLP size and the status are the
    #: last solve's); 1 with ``CircleOptions.active_set`` off; 0 for GCS-OCP.
    circle_rounds: int = 0
    #: D-OCP: (cruise piece, circle) pairs with a separating direction in the last solve, and all pairs.
    circle_pairs: int = 0
    circle_pairs_all: int = 0
    #: Of ``ipopt_time_s``: CasADi's evaluations of the objective, the constraints and their
    #: derivatives (gradient, Jacobian, Hessian of the Lagrangian), s; the rest is IPOPT's own work,
    #: mostly the factorisation of the KKT system.
    eval_time_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """The fields as a JSON-safe dict: non-finite floats become ``None``."""
        from dataclasses import asdict

        return {k: json_safe(v) for k, v in asdict(self).items()}


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A solved trajectory, one entry per node (``N_as + N_cr + N_de + 1`` nodes).

    ``phase[k]`` is the phase of the interval that *starts* at node ``k`` (the last node is
    ``"descent"``); the two phase-change nodes are shared by both phases (see the package docstring).
    Between nodes the controls are held (``scheme="euler"``), linear (``"trapezoid"``) or quadratic
    through node, midpoint, node (``"hermite-simpson"``, whose midpoints are included as points: then
    points ``2q, 2q+1, 2q+2`` form collocation interval ``q``), which is how :mod:`uamlit.trajectory.verify`
    re-simulates them.
    """

    t_s: NDArray[np.float64]
    phase: NDArray[np.str_]
    east_m: NDArray[np.float64]
    north_m: NDArray[np.float64]
    alt_m: NDArray[np.float64]
    lat: NDArray[np.float64]
    lon: NDArray[np.float64]
    heading_deg: NDArray[np.float64]
    airspeed_h_ms: NDArray[np.float64]
    airspeed_v_ms: NDArray[np.float64]
    ground_speed_ms: NDArray[np.float64]
    pitch_deg: NDArray[np.float64]
    roll_deg: NDArray[np.float64]
    thrust_N: NDArray[np.float64]
    power_kW: NDArray[np.float64]
    energy_MJ: NDArray[np.float64]
    induced_velocity_ms: NDArray[np.float64]
    scheme: str = "trapezoid"

    COLUMNS = ("t_s", "phase", "east_m", "north_m", "alt_m", "lat", "lon", "heading_deg", "airspeed_h_ms",
               "airspeed_v_ms", "ground_speed_ms", "pitch_deg", "roll_deg", "thrust_N", "power_kW",
               "energy_MJ", "induced_velocity_ms")

    @property
    def flight_time_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])

    @property
    def n_nodes(self) -> int:
        return int(self.t_s.size)

    def cruise_slice(self) -> slice:
        """Nodes of the cruise polyline: first cruise node to first descent node, inclusive."""
        idx = np.flatnonzero(self.phase == "cruise")
        return slice(int(idx[0]), int(idx[-1]) + 2)

    def cruise_xy(self) -> NDArray[np.float64]:
        s = self.cruise_slice()
        return np.column_stack([self.east_m[s], self.north_m[s]])

    def replace(self, **changes: Any) -> "Trajectory":
        """A copy with some columns replaced (e.g. to corrupt one in a test)."""
        from dataclasses import replace

        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Every column as a list (exact floats; JSON-safe) and the scheme."""
        return {"kind": "uamlit.Trajectory", "scheme": self.scheme,
                "columns": {c: json_safe(np.asarray(getattr(self, c)).tolist()) for c in self.COLUMNS}}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "Trajectory":
        if d.get("kind") != "uamlit.Trajectory":
            raise ValueError(f"not a saved trajectory (kind {d.get('kind')!r})")
        cols = d["columns"]
        return cls(**{c: np.asarray(cols[c], str if c == "phase" else float) for c in cls.COLUMNS},
                   scheme=str(d["scheme"]))

    def save(self, path: str | Path) -> None:
        """Write this trajectory as JSON, atomically (:meth:`load` reads it back exactly)."""
        import json

        from uamlit.io import atomic_write_text

        atomic_write_text(path, json.dumps(self.to_dict()))

    @classmethod
    def load(cls, path: str | Path) -> "Trajectory":
        import json

        return cls.from_dict(json.loads(Path(path).read_text()))

    def to_dataframe(self):  # -> pandas.DataFrame
        import pandas as pd

        from uamlit.data.geo import grid_to_true_heading_deg

        df = pd.DataFrame({c: getattr(self, c) for c in self.COLUMNS})
        # heading_deg is the grid heading of EPSG:32118 (the OCP's state); readers want true north too
        df.insert(df.columns.get_loc("heading_deg") + 1, "heading_true_deg",
                  grid_to_true_heading_deg(self.heading_deg, self.east_m, self.north_m))
        return df


@dataclass(frozen=True, eq=False)
class OcpResult:
    """Outcome of one OCP or of the best over several (Algorithm 1).

    ``status``:

    * ``"ok"``: at least one solve converged (and, if an ``accept`` test was given, was accepted);
      ``trajectory`` is the accepted one with the least flight time;
    * ``"rejected"``: solves converged but ``accept`` rejected every one of them; ``trajectory`` is the
      rejected one with the least flight time (so that the caller can report why it failed);
    * ``"dnc"``: no solve converged within its iteration limit; ``trajectory`` is ``None`` and
      ``flight_time_s`` NaN;
    * ``"timeout"``: no solve converged and at least one was stopped by the wall-time safety net (the
      only status that may depend on the machine).
    """

    status: Literal["ok", "rejected", "dnc", "timeout"]
    flight_time_s: float
    trajectory: Trajectory | None
    records: tuple[SolveRecord, ...]
    #: Label of the run that gave the trajectory (candidate index and N_cr), "" if dnc.
    best_label: str = ""
    #: Converged solves that the ``accept`` test rejected.
    n_rejected: int = 0

    @property
    def ipopt_time_s(self) -> float:
        """Sum of IPOPT wall times of all recorded solves."""
        return float(sum(r.ipopt_time_s for r in self.records))

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def n_converged(self) -> int:
        return sum(1 for r in self.records if r.converged)
