"""The optimal control program: GCS-OCP (Section III-C) and D-OCP (Section II-D), transcribed (Section IV).

**Frame.** The cruise is solved in EPSG:32118 metres (east, north), where the polygon containment of
Eq. 28 is linear: ``east' = V_l sin(psi) + W_E``, ``north' = V_l cos(psi) + W_N``, with ``psi`` the
*grid* heading and ``W`` the wind in grid axes (the pipeline passes :func:`uamlit.data.geo.grid_wind`, the
true wind turned by the meridian convergence). ``Trajectory.heading_deg`` is that grid heading;
``to_dataframe()`` adds ``heading_true_deg``. The paper's latitude/longitude equations are used by
:mod:`uamlit.trajectory.verify` to measure the frame error.

**Decision variables** (all scaled to order one: positions in km, time in units of a reference time,
thrust in units of ``m g``, angles in units of their limits, power in units of ``P_max``):

* ascent and descent points: ``h, V_v, T, theta, v_i, c, E``; one duration each;
* cruise points: ``east, north, psi, V_l, T, theta, phi, v_i, c, omega, E``; either one duration per
  cruise block (``segment_durations="free"``: a block is a segment, i.e. the part of the cruise in one
  region, plus two *end blocks* of ``end_refinement`` extra intervals each that open the first segment
  and close the last; equal steps inside a block) or one duration for the whole cruise (``"shared"``,
  equal steps everywhere, as in the paper; no end blocks).

**End blocks.** The cruise starts and ends hovering into the wind (``V_l = |W|``, ~5 m/s), so it begins
with a turn towards the route at low airspeed, where the turn rate ``T sin(phi) / (m V_l)`` is large and
varies like ``1 / V_l`` while the vehicle accelerates. A heading error made there persists along the
whole route, so an open-loop re-simulation drifts by ``distance x error``: 0.13 degrees over 20 km is
45 m. The end blocks (default 30 intervals of at most ``end_step_max_s = 1`` s at each end, *in
addition to* N_cr, so that they exist however many regions share N_cr) resolve that turn and the
acceleration to within a metre of re-simulated drift, together with the airspeed-ratio guard (without
it the optimiser shrank an end block to 2 s and crossed the low-speed phase in one 120 s interval: 30
degrees of heading error). With ``end_refinement = 0`` the cruise has exactly N_cr intervals (the
paper's count).

**Vertical phases.** Each has N_as (N_de) equal intervals plus ``vertical_end_refinement`` short
intervals at each end, each group with its own free duration, so that the ramps from rest to
``V_v,max`` and back (a fraction of a second: thrust has no rate limit) are not spread over a whole
9 s step; each phase then ends within 0.1 % of its rest-to-rest time bound.

"Points" are the nodes (Euler, trapezoid) or the nodes and interval midpoints (Hermite-Simpson,
separated form: states and controls at the midpoints are variables too, and every path constraint and
bound holds at them). A phase of ``n`` intervals has ``n + 1`` or ``2 n + 1`` points.

``v_i`` is the induced velocity, tied to Eq. 2 by the squared residual
:func:`uamlit.trajectory.dynamics.induced_velocity_residual` ``= 0`` with ``v_i >= 0``. ``c`` is an epigraph
variable for the non-smooth ``max(T V sin(alpha), 0)`` of the power: ``c >= 0``,
``c >= T V sin(alpha)``. Since ``P`` enters only through the upper bounds ``P <= P_max`` and
``E <= E_max`` (and ``P >= 0`` holds automatically), replacing ``max`` by any ``c >= max`` leaves the
feasible set unchanged. ``omega`` is the turn rate, defined by ``m V_l omega = T sin(phi)``
(Eq. 8 multiplied by ``V_l``, no division) and guarded by ``|omega| <= max_turn_rate_rads``
(a numerical guard that is only active below ~2 m/s airspeed). ``E`` is the energy, a state with
``E' = P`` (the epigraph power), ``E(0) = 0``, ``0 <= E <= E_max`` at every point.

**Constraints.** Dynamics by forward Euler (the paper's), trapezoidal or Hermite-Simpson
collocation (the default: it re-simulates one to two orders of magnitude more faithfully at equal
N_cr for a similar IPOPT time; see ``benchmarks/bench_ocp.py``); the path constraints of
Section II-C at every point; the bounds of Eq. 9 at every point (accelerations are the dynamics'
right-hand sides there); pitch and roll rates by differences of consecutive points,
``|theta_{k+1} - theta_k| <= thetadot_max (t_{k+1} - t_k)``. One mesh-accuracy guard (not a model
constraint): over every cruise interval ``(V_l + 1 m/s)`` changes by at most a factor
``OcpOptions.max_airspeed_ratio = 2`` (see there), so that the free durations cannot put the whole
acceleration from hover into one long interval. A second (Hermite-Simpson): on every cruise interval
outside the end blocks, Simpson's heading increment agrees with Boole's five-point rule on the flown
interpolants within ``OcpOptions.heading_error_tol_rad`` (:func:`_quadrature_error_guard`), so that a
roll-out during an airspeed change cannot sit in one long interval (a persistent heading error).

**Phase changes.** The last ascent node and the first cruise node are the *same instant*: the states
are continuous (``h = h_c``, ``V_v = 0`` because cruise is level, ``V_l = |W|`` and ``psi`` into the
wind because the ascent hovers in the wind, position = origin), and so are the pitch ``theta`` (its
rate is limited, so it cannot jump in zero time) and ``phi = 0``. The thrust may change there (the
paper asks continuity of the states only, and thrust has no rate limit). The same holds at the start of
descent. Boundary conditions ``h(0) = h_0``, ``h(t_F) = h_F``, ``V_v(0) = V_v(t_F) = 0``.

**Obstacles.** GCS-OCP: cruise segment ``j`` (its points, both ends included) lies in region ``j`` of
the candidate, ``A_j x <= b_j - margin``; a transition point is constrained by both neighbouring
regions. With Hermite-Simpson (``continuous_obstacles``, default) the two inner Bernstein control
points of every interval's position cubic, ``x_k + h v_k / 3`` and ``x_{k+1} - h v_{k+1} / 3``, lie in
the region too, so the whole continuous curve (inside the hull of its control points) does, not only
its points. D-OCP: obstacles are circles (:func:`circles_from_polygons`); for each cruise piece (an
interval's cubic, by its four control points) and circle ``(c, r)`` a separating direction
``n = (cos(beta), sin(beta))`` is a decision variable and ``n.(p - c) >= r + margin`` for every control
point ``p``: the hull, hence the curve, lies in that half-plane (Eq. 27, conservative by the hull). It
is smooth, unlike the clipped projection. Only the (piece, circle) pairs near the route get such a
direction (``OcpOptions.circle_active_set``): a relaxation, re-solved with the pairs its solution comes
close to until it clears every circle, when it is a local optimum of the all-pairs problem
(:func:`solve_d_ocp`). ``obstacle_margin_m`` (2 m) keeps the flown flight, which
differs from the solved curve by the re-simulation's drift, outside the exact 25 m buffer. Distances
are planar (EPSG:32118) instead of great-circle.

**Objective.** ``min t_F = t_as + sum(cruise durations) + t_de`` (scaled by a reference time), plus a
tiny energy term (``OcpOptions.energy_weight``). With the bounds imposed at the collocation points
only, the NLP is free to let the controls alternate between nodes and midpoints: the roll alternating
in sign over the long mid-route intervals with a zero Simpson sum of the turn rate (the transcribed
heading stays put while the continuous-time controls turn the vehicle; on the real rows 1-2 degrees of
heading error, i.e. several hundred metres of drift), and the pitch and thrust alternating so that the
cubic speed profile overshoots V_l,max and V_v,max between the points. ``OcpOptions.continuous_bounds``
(default) bounds the Hermite cubics and control quadratics on every interval, which removes both; an
optional quadratic penalty on consecutive control differences (``control_smoothing``, default 0, which
was 1e-3 before) is kept for experiments.

**Initial guess.** The candidate's waypoint polyline, time-parametrised from hover to hover with
``guess_speed_fraction * V_l,max`` airspeed in the wind and ``guess_accel_ms2`` at both ends
(:func:`time_parametrise`); headings, airspeeds, pitch and roll follow from finite differences.
D-OCP starts from the straight line (the paper's D-OCP has no planner).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Literal, Protocol, Sequence

import casadi as ca
import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from uamlit.trajectory import dynamics as dyn
from uamlit.data.geo import to_latlon
from uamlit.params import G_MS2, Limits, Transcription, Vehicle, Wind
from uamlit.decomposition.regions import Region

Scheme = Literal["euler", "trapezoid", "hermite-simpson"]
NodeAllocation = Literal["equal", "time"]
SegmentDurations = Literal["free", "shared"]

#: Average battery power assumed by the initial guess of the energy state, W.
_GUESS_POWER_W = 250e3
#: IPOPT return statuses counted as converged.
CONVERGED_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
#: IPOPT return statuses of a solve stopped by the wall-time safety net (machine dependent).
TIMEOUT_STATUSES = ("Maximum_WallTime_Exceeded", "Maximum_CpuTime_Exceeded")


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

    @property
    def distance_m(self) -> float:
        """Straight-line planar distance between origin and destination."""
        return math.dist(self.origin_xy, self.destination_xy)


@dataclass(frozen=True)
class OcpOptions:
    """Transcription choices. The paper's are ``scheme="euler"``, ``node_allocation="equal"``,
    ``segment_durations="shared"``, ``end_refinement=0``, ``control_smoothing=0``; the defaults are the
    better-measured ones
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
    #: resolved by short steps (see the module docstring). 0 disables them (exactly N_cr intervals).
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
    #: Cruise curve inside its regions: the Bernstein control points of each cruise interval's
    #: Hermite cubic of position (``x_k + h v_k / 3`` and ``x_{k+1} - h v_{k+1} / 3``) satisfy the
    #: interval's region (GCS-OCP) or clear every circle (D-OCP), so the continuous curve, not only its
    #: points, avoids the obstacles (convex hull). Hermite-Simpson only.
    continuous_obstacles: bool = True
    #: Safety margin, m: the regions are shrunk by it (``A x <= b - margin``, unit normals) and the D-OCP
    #: circles grown by it, so that the flown flight -- which differs from the solved curve by the
    #: re-simulation's drift and IPOPT's constraint tolerance -- stays outside the exact 25 m buffer.
    obstacle_margin_m: float = 2.0
    #: D-OCP: constrain each cruise piece only against the circles near it and grow that set until the
    #: solution clears every circle (the active-set loop of :func:`solve_d_ocp`); ``False`` gives every
    #: (piece, circle) pair its separating direction in one solve.
    circle_active_set: bool = True
    #: D-OCP active set, first solve: a (piece, circle) pair is kept when the circle, grown by its
    #: ``obstacle_margin_m``, comes within this distance of the piece's initial guess, m.
    circle_reach_m: float = 400.0
    #: D-OCP active set, later solves: a pair not kept is added (with the same circle's pairs of the two
    #: neighbouring pieces) when the solved piece's control-point hull comes within this distance of the
    #: grown circle, m (0: only pairs that the solution violates; ``inf``: every pair after the first
    #: solve, i.e. the full problem re-solved from the reduced optimum). The loop ends when none is added.
    circle_guard_m: float = 50.0
    #: D-OCP active set: at most this many solves on a reduced pair set; if the last one still comes
    #: within ``circle_guard_m`` of a circle it was not constrained against, one more solve with every pair.
    circle_max_rounds: int = 4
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
    #: Hermite-Simpson only: bound the pitch and roll rates on the quadratic control interpolant (exact
    #: in continuous time) instead of by point differences (implied by ``continuous_bounds``).
    quadratic_rate_limits: bool = False
    #: Cruise airspeed of the initial guess as a fraction of V_l,max.
    guess_speed_fraction: float = 0.9
    #: Vertical airspeed of the initial guess as a fraction of V_v,max.
    guess_vertical_fraction: float = 0.95
    #: Along-path acceleration of the initial guess's speed profile, m/s^2.
    guess_accel_ms2: float = 1.0
    #: Numerical guard on the turn rate |omega|, rad/s (inactive above ~2 m/s airspeed).
    max_turn_rate_rads: float = 1.0
    #: Weight of the quadratic penalty on consecutive control differences (mean of squares, controls
    #: scaled by m g and by their angle limits) added to the objective t_F / t_ref; 0 disables it.
    #: It suppressed node/midpoint roll ringing before ``continuous_bounds``, which now does that job
    #: (see the module docstring); with both, IPOPT needed 20-60 % more time for the same solutions.
    control_smoothing: float = 0.0
    #: Weight of the battery energy E(t_F) / E_guess added to the objective t_F / t_ref. The minimum
    #: time is nearly degenerate in cruise (pitch and thrust can alternate between node and midpoint at
    #: the same mean acceleration while V_l sits on its bound); a tiny energy term picks the
    #: least-energy trajectory among the (almost) fastest ones. 0 disables it.
    energy_weight: float = 1e-2
    #: Hermite-Simpson only: the speed, pitch, roll and rate bounds hold *between* the collocation
    #: points too, not only at them. The speeds V_v and V_l are cubic on each interval (the Hermite
    #: interpolant of the transcription) and stay within their bounds when the cubic's Bernstein
    #: coefficients ``x_k + h f_k / 3`` and ``x_{k+1} - h f_{k+1} / 3`` do (convex hull); the pitch and roll
    #: are quadratic (node, midpoint, node) and stay within ``+-max`` when ``2 u_m - (u_k + u_{k+1}) / 2``
    #: does; the rates are bounded on the quadratic (``quadratic_rate_limits``). Without this, the
    #: re-simulated flight exceeded V_v,max by 40 % and V_l,max by 9 % between the points of otherwise
    #: feasible solutions (``benchmarks/bench_ocp.py``).
    continuous_bounds: bool = True
    #: IPOPT barrier-parameter strategy. ``"adaptive"`` needed ~40 % fewer iterations than IPOPT's
    #: default ``"monotone"`` in the benchmark and, at the paper's tol = 1e-4, stopped at slightly
    #: shorter flight times (0.1-0.5 %).
    mu_strategy: str = "adaptive"
    #: IPOPT iteration limit of one solve (``None``: ``Transcription.ipopt_max_iter``, the paper's 3000).
    #: The deterministic budget: convergence never depends on the machine's speed.
    max_iterations: int | None = None
    #: IPOPT print level.
    print_level: int = 0
    #: Extra IPOPT options as (name, value) pairs, e.g. (("mu_strategy", "adaptive"),).
    ipopt_options: tuple[tuple[str, Any], ...] = ()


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
    #: smaller) plus the end blocks' ``2 * OcpOptions.end_refinement``.
    n_cruise_intervals: int = 0
    #: Whether the selection's ``accept`` test approved the converged solution: ``True`` / ``False``;
    #: ``None`` if the solve did not converge or no test was given.
    accepted: bool | None = None
    #: D-OCP: solves of the circle active-set loop behind this record (its ``iterations``,
    #: ``ipopt_time_s`` and ``build_time_s`` are their totals; the NLP size and the status are the
    #: last solve's); 1 with ``OcpOptions.circle_active_set`` off; 0 for GCS-OCP.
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


def json_safe(value: Any) -> Any:
    """``value`` with non-finite floats (NaN, +-inf) replaced by ``None``, recursively through dicts,
    lists and tuples (tuples become lists); numpy scalars become Python numbers."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A solved trajectory, one entry per node (``N_as + N_cr + N_de + 1`` nodes).

    ``phase[k]`` is the phase of the interval that *starts* at node ``k`` (the last node is
    ``"descent"``); the two phase-change nodes are shared by both phases (see the module docstring).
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


class CandidateLike(Protocol):
    """What :func:`run_gcs_ocp` needs of a :class:`uamlit.planning.gcs.Candidate`."""

    region_ids: Sequence[int]
    path: NDArray[np.float64]


# --------------------------------------------------------------------------------------------------
# Obstacles as circles (D-OCP)
# --------------------------------------------------------------------------------------------------
def circles_from_polygons(polygons: Sequence[shapely.Polygon | shapely.MultiPolygon]) -> NDArray[np.float64]:
    """Circles ``(east, north, radius)`` (k, 3) of the paper's D-OCP: centre = centroid of the buffered
    planform, radius = largest distance from it to the planform's vertices (Section II-D)."""
    rows = []
    for poly in polygons:
        c = poly.centroid
        coords = shapely.get_coordinates(shapely.get_exterior_ring(poly) if isinstance(poly, shapely.Polygon)
                                         else poly.boundary)
        r = float(np.max(np.hypot(coords[:, 0] - c.x, coords[:, 1] - c.y)))
        rows.append((c.x, c.y, r))
    return np.asarray(rows, float).reshape(-1, 3)


# --------------------------------------------------------------------------------------------------
# Initial guess: time-parametrised polyline
# --------------------------------------------------------------------------------------------------
def ground_speed_along(direction: ArrayLike, airspeed_ms: float, wind: Wind) -> float:
    """Ground speed along unit ``direction`` when flying at ``airspeed_ms`` in the wind:
    ``V_g = W.u + sqrt(V^2 - (W x u)^2)`` (requires ``V > |W|``)."""
    u = np.asarray(direction, float)
    w = np.asarray(wind.vector)
    along = float(w @ u)
    cross = float(w[0] * u[1] - w[1] * u[0])
    return along + math.sqrt(max(airspeed_ms**2 - cross**2, 0.0))


@dataclass(frozen=True)
class _PathProfile:
    s_knots: NDArray[np.float64]   # arclength of the polyline vertices
    path: NDArray[np.float64]
    s_grid: NDArray[np.float64]
    t_grid: NDArray[np.float64]
    v_grid: NDArray[np.float64]

    def t_of_s(self, s: ArrayLike) -> NDArray[np.float64]:
        return np.interp(s, self.s_grid, self.t_grid)

    def s_of_t(self, t: ArrayLike) -> NDArray[np.float64]:
        return np.interp(t, self.t_grid, self.s_grid)

    def point(self, s: ArrayLike) -> NDArray[np.float64]:
        return np.column_stack([np.interp(s, self.s_knots, self.path[:, 0]),
                                np.interp(s, self.s_knots, self.path[:, 1])])

    def speed(self, s: ArrayLike) -> NDArray[np.float64]:
        return np.interp(s, self.s_grid, self.v_grid)


def time_parametrise(path: ArrayLike, airspeed_ms: float, accel_ms2: float, wind: Wind,
                     samples: int = 4000) -> _PathProfile:
    """Time along a polyline from rest to rest: ground speed ``min(V_g(piece), sqrt(2 a s),
    sqrt(2 a (L - s)))`` with ``V_g`` from :func:`ground_speed_along`; ``t(s) = int ds / v``."""
    p = np.asarray(path, float)
    seg = np.diff(p, axis=0)
    lengths = np.linalg.norm(seg, axis=1)
    if np.any(lengths <= 0):
        raise ValueError("guess path has repeated points")
    s_knots = np.concatenate([[0.0], np.cumsum(lengths)])
    total = s_knots[-1]
    s = np.linspace(0.0, total, samples + 1)
    mid = 0.5 * (s[1:] + s[:-1])
    piece = np.clip(np.searchsorted(s_knots, mid, side="right") - 1, 0, len(lengths) - 1)
    vg_piece = np.array([ground_speed_along(d / n, airspeed_ms, wind) for d, n in zip(seg, lengths)])
    v_mid = np.minimum.reduce([vg_piece[piece], np.sqrt(2 * accel_ms2 * mid), np.sqrt(2 * accel_ms2 * (total - mid))])
    t = np.concatenate([[0.0], np.cumsum(np.diff(s) / v_mid)])
    v_nodes = np.minimum.reduce([np.concatenate([vg_piece[:1], np.maximum(vg_piece[piece[:-1]], vg_piece[piece[1:]]),
                                                 vg_piece[-1:]]),
                                 np.sqrt(2 * accel_ms2 * s), np.sqrt(2 * accel_ms2 * np.maximum(total - s, 0.0))])
    return _PathProfile(s_knots, p, s, t, v_nodes)


def _allocate(n_total: int, weights: NDArray[np.float64]) -> list[int]:
    """Split ``n_total`` intervals in proportion to ``weights``, at least one each (largest remainder)."""
    k = len(weights)
    if n_total < k:
        raise ValueError(f"{n_total} cruise intervals cannot cover {k} segments")
    w = np.asarray(weights, float) / np.sum(weights)
    base = np.ones(k, int)
    extra = (n_total - k) * w
    add = np.floor(extra).astype(int)
    rem = n_total - k - add.sum()
    order = np.argsort(-(extra - add), kind="stable")
    add[order[:rem]] += 1
    return list((base + add).astype(int))


# --------------------------------------------------------------------------------------------------
# The NLP builder
# --------------------------------------------------------------------------------------------------
class _Nlp:
    """A small helper over ``casadi.nlpsol``: scaled variables with bounds, scaled constraints.

    The variables are ``MX`` symbols, one per vector (not ``SX`` scalars): the transcription is written
    with whole-vector operations, so the expression graph has a few hundred vector nodes instead of
    ~50 000 scalar ones, and building the solver (the symbolic Jacobian and Hessian of the Lagrangian)
    takes 0.1 s instead of 0.3-1 s (GCS-OCP) and 0.3 s instead of 4-5 s (D-OCP, 177 circles). IPOPT's
    iterates are the same; each function evaluation is slightly slower (``benchmarks/bench_ocp.py``).

    ``warm`` maps variable names to (unscaled) values that replace the guesses given to :meth:`var`
    where the sizes agree: the D-OCP active-set loop re-solves from the previous solution."""

    def __init__(self, warm: dict[str, NDArray[np.float64]] | None = None) -> None:
        self.warm = warm or {}
        self.syms: list[ca.MX] = []
        self.lbx: list[NDArray] = []
        self.ubx: list[NDArray] = []
        self.x0: list[NDArray] = []
        self.g: list[ca.MX] = []
        self.lbg: list[NDArray] = []
        self.ubg: list[NDArray] = []
        self.layout: dict[str, tuple[int, tuple[int, int], float]] = {}
        self.nx = 0

    def var(self, name: str, shape: int | tuple[int, int], scale: float, guess: ArrayLike,
            lb: ArrayLike = -np.inf, ub: ArrayLike = np.inf) -> ca.MX:
        shape = (shape, 1) if isinstance(shape, int) else shape
        n = shape[0] * shape[1]
        sym = ca.MX.sym(name, *shape)
        self.syms.append(ca.vec(sym))
        if name in self.warm and np.size(self.warm[name]) == n:
            guess = np.asarray(self.warm[name], float).reshape(shape, order="F")
        def f(a: ArrayLike) -> NDArray[np.float64]:
            arr = np.asarray(a, float)
            if arr.ndim == 1 and shape[1] == 1:
                arr = arr.reshape(shape)
            return np.broadcast_to(arr, shape).reshape(-1, order="F") / scale
        self.lbx.append(f(lb))
        self.ubx.append(f(ub))
        self.x0.append(np.clip(f(guess), self.lbx[-1], self.ubx[-1]))
        self.layout[name] = (self.nx, shape, scale)
        self.nx += n
        return scale * sym

    def constrain(self, expr: ca.MX, lb: ArrayLike, ub: ArrayLike, scale: float = 1.0) -> None:
        e = ca.vec(expr)
        n = e.shape[0]
        if n == 0:
            return
        self.g.append(e / scale)
        self.lbg.append(np.broadcast_to(np.asarray(lb, float) / scale, (n,)).copy() if np.ndim(lb) == 0
                        else np.asarray(lb, float).reshape(-1, order="F") / scale)
        self.ubg.append(np.broadcast_to(np.asarray(ub, float) / scale, (n,)).copy() if np.ndim(ub) == 0
                        else np.asarray(ub, float).reshape(-1, order="F") / scale)

    def eq(self, expr: ca.MX, scale: float = 1.0) -> None:
        self.constrain(expr, 0.0, 0.0, scale)

    @property
    def ng(self) -> int:
        return int(sum(len(b) for b in self.lbg))

    def value(self, x: NDArray[np.float64], name: str) -> NDArray[np.float64]:
        off, shape, scale = self.layout[name]
        n = shape[0] * shape[1]
        v = x[off:off + n] * scale
        return v.reshape(shape, order="F") if shape[1] > 1 else v

    def solve(self, objective: ca.MX, opts: dict[str, Any]) -> tuple[NDArray[np.float64], dict[str, Any]]:
        x = ca.vertcat(*self.syms)
        g = ca.vertcat(*self.g)
        t0 = time.perf_counter()
        solver = ca.nlpsol("ocp", "ipopt", {"x": x, "f": objective, "g": g}, opts)
        create_s = time.perf_counter() - t0
        sol = solver(x0=np.concatenate(self.x0), lbx=np.concatenate(self.lbx), ubx=np.concatenate(self.ubx),
                     lbg=np.concatenate(self.lbg), ubg=np.concatenate(self.ubg))
        return np.asarray(sol["x"], float).ravel(), {**solver.stats(), "create_s": create_s}


def points_per_interval(scheme: str) -> int:
    """Collocation points per interval beyond the left node: 2 for Hermite-Simpson (midpoint + node),
    1 otherwise. A phase of ``n`` intervals has ``points_per_interval * n + 1`` points."""
    if scheme == "hermite-simpson":
        return 2
    if scheme in ("euler", "trapezoid"):
        return 1
    raise ValueError(f"unknown scheme {scheme!r}")


def _hs_indices(npt: int) -> tuple[list[int], list[int], list[int]]:
    """Hermite-Simpson points ``node, midpoint, node, ...`` (``npt = 2 n + 1``): the indices of every
    interval's left node, midpoint and right node."""
    n = (npt - 1) // 2
    return list(range(0, 2 * n, 2)), list(range(1, 2 * n, 2)), list(range(2, 2 * n + 1, 2))


def _quadrature(scheme: str, x: ca.MX, f: ca.MX, dt: ca.MX) -> ca.MX:
    """Dynamics defects over intervals of lengths ``dt`` (one per interval).

    * Euler: ``x_{k+1} - x_k - dt_k f_k``;
    * trapezoid: ``x_{k+1} - x_k - dt_k (f_k + f_{k+1}) / 2``;
    * Hermite-Simpson (separated form; ``x`` holds node, midpoint, node, ...):
      ``x_{k+1} - x_k - dt_k (f_k + 4 f_m + f_{k+1}) / 6`` and
      ``x_m - (x_k + x_{k+1}) / 2 - dt_k (f_k - f_{k+1}) / 8``.
    """
    if scheme == "euler":
        return x[1:] - x[:-1] - dt * f[:-1]
    if scheme == "trapezoid":
        return x[1:] - x[:-1] - dt * 0.5 * (f[:-1] + f[1:])
    if scheme == "hermite-simpson":
        i0, im, i1 = _hs_indices(x.shape[0])
        simpson = x[i1] - x[i0] - dt * (f[i0] + 4 * f[im] + f[i1]) / 6
        hermite = x[im] - 0.5 * (x[i0] + x[i1]) - dt * (f[i0] - f[i1]) / 8
        return ca.vertcat(simpson, hermite)
    raise ValueError(f"unknown scheme {scheme!r}")


@dataclass(frozen=True)
class _CruiseSpec:
    """Cruise layout: nodes per segment, per-segment half-spaces (or None), circles (or None) and the
    initial guess at the cruise nodes."""

    seg_nodes: tuple[int, ...]       # intervals per segment
    regions: tuple[tuple[NDArray[np.float64], NDArray[np.float64]], ...] | None
    circles: NDArray[np.float64] | None
    guess_xy: NDArray[np.float64]   # at every collocation point
    guess_dt: NDArray[np.float64]   # per point-to-point step
    guess_seg_durations: NDArray[np.float64]
    #: Intervals per duration block (``segment_durations="free"``): the segments, with the
    #: ``end_refinement`` extra intervals at each end of the cruise as blocks of their own.
    block_nodes: tuple[int, ...] = ()
    guess_block_durations: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    block_is_end: tuple[bool, ...] = ()
    #: Intervals added by the end blocks (``2 * end_refinement`` or 0).
    n_extra: int = 0
    #: D-OCP: the (piece, circle) index pairs that get a separating direction, circle-major (k, 2);
    #: None: every pair.
    circle_pairs: NDArray[np.int64] | None = None


def _cruise_spec(problem: OcpProblem, path: NDArray[np.float64], n_cruise: int, options: OcpOptions,
                 regions: Sequence[Region] | None, circles: NDArray[np.float64] | None) -> _CruiseSpec:
    lim = problem.limits
    v_air = options.guess_speed_fraction * lim.max_horizontal_speed_ms
    prof = time_parametrise(path, v_air, options.guess_accel_ms2, problem.wind)
    n_seg = len(path) - 1
    t_knots = prof.t_of_s(prof.s_knots)
    seg_t = np.diff(t_knots)
    if options.node_allocation == "equal":
        seg_nodes = _allocate(n_cruise, np.ones(n_seg))
    elif options.node_allocation == "time":
        seg_nodes = _allocate(n_cruise, seg_t)
    else:
        raise ValueError(f"unknown node allocation {options.node_allocation!r}")
    m = points_per_interval(options.scheme)
    hs = None
    if regions is not None:
        if len(regions) != n_seg:
            raise ValueError(f"{len(regions)} regions but the guess path has {n_seg} pieces")
        hs = tuple((np.asarray(r.A, float), np.asarray(r.b, float)) for r in regions)
    # Duration blocks. With free durations and end refinement, ``e`` extra intervals open the first
    # segment and close the last (on top of N_cr), each end block with its own duration.
    e = max(int(options.end_refinement), 0) if options.segment_durations == "free" else 0
    seg_nodes = list(seg_nodes)
    if e:
        seg_nodes[0] += e
        seg_nodes[-1] += e
    blocks: list[int] = []
    block_t: list[float] = []
    is_end: list[bool] = []
    for j, (nj, tj) in enumerate(zip(seg_nodes, seg_t)):
        first, last = bool(e and j == 0), bool(e and j == n_seg - 1)
        n_end = e * (first + last)
        # guess: end intervals as long as the segment's average step, but no longer than the cap
        step_end = min(options.end_step_max_s, tj / nj)
        t_mid = tj - n_end * step_end
        parts = ([(e, True, e * step_end)] if first else []) + [(nj - n_end, False, t_mid)] \
            + ([(e, True, e * step_end)] if last else [])
        for nb, end, tb in parts:
            blocks.append(nb)
            is_end.append(end)
            block_t.append(tb)
    # guessed time of every collocation point: equal steps inside every block
    times = [np.array([0.0])]
    t0 = 0.0
    for nb, tb in zip(blocks, block_t):
        times.append(t0 + np.linspace(0.0, tb, m * nb + 1)[1:])
        t0 += tb
    t_nodes = np.concatenate(times)
    xy = prof.point(prof.s_of_t(t_nodes))
    # Pin the segment ends exactly on the guess path's vertices (they lie in the intersections).
    ends = np.concatenate([[0], np.cumsum(m * np.asarray(seg_nodes))])
    xy[ends] = path
    return _CruiseSpec(tuple(seg_nodes), hs, circles, xy, np.diff(t_nodes), seg_t, tuple(blocks),
                       np.asarray(block_t), tuple(is_end), 2 * e)


def _calm(wind: Wind) -> bool:
    """No wind: the hover heading ``atan2(-W_E, -W_N)`` is undefined, and left free."""
    return wind.speed_ms < 1e-9


def _guess_controls_cruise(xy: NDArray, dt: NDArray, problem: OcpProblem, options: OcpOptions
                           ) -> dict[str, NDArray[np.float64]]:
    """States and controls consistent with the guessed positions (finite differences)."""
    veh, lim, wind = problem.vehicle, problem.limits, problem.wind
    t = np.concatenate([[0.0], np.cumsum(dt)])
    vg = np.gradient(xy, t, axis=0)
    vg[0] = vg[-1] = 0.0
    air = vg - np.asarray(wind.vector)
    vl = np.hypot(air[:, 0], air[:, 1])
    psi = np.arctan2(air[:, 0], air[:, 1])
    if _calm(wind):   # no wind: the hover heading is free; start and end along the path
        psi[0], psi[-1] = psi[1], psi[-2]
        psi = np.unwrap(psi)
    else:
        psi = np.unwrap(psi)
        psi += dyn.hover_heading(wind) - psi[0]
    vl = np.clip(vl, 0.0, lim.max_horizontal_speed_ms)
    omega = np.clip(np.gradient(psi, t), -options.max_turn_rate_rads, options.max_turn_rate_rads)
    acc = np.gradient(vl, t)
    th_max, ph_max = math.radians(lim.max_pitch_deg), math.radians(lim.max_roll_deg)
    theta = np.clip(np.arctan((dyn.drag(vl, 0.0, veh) + veh.mass_kg * acc) / veh.weight_n), -0.9 * th_max, 0.9 * th_max)
    phi = np.clip(np.arctan(vl * omega / G_MS2), -0.9 * ph_max, 0.9 * ph_max)
    phi[0] = phi[-1] = 0.0
    thrust = veh.weight_n / (np.cos(phi) * np.cos(theta))
    vi = dyn.induced_velocity(thrust, theta, vl, 0.0, veh)
    climb = np.maximum(dyn.climb_power_w(thrust, theta, vl, 0.0), 0.0)
    return dict(vl=vl, psi=psi, omega=omega, theta=theta, phi=phi, T=thrust, vi=vi, c=climb)


def vertical_blocks(n: int, options: OcpOptions) -> tuple[int, ...]:
    """Intervals per duration block of a vertical phase of ``n`` intervals: ``(e, n, e)`` with
    ``e = options.vertical_end_refinement`` end intervals for each ramp, or ``(n,)``."""
    e = max(int(options.vertical_end_refinement), 0)
    return (e, n, e) if e else (n,)


def block_steps(durations: ArrayLike, blocks: Sequence[int], m: int) -> NDArray[np.float64]:
    """Point-to-point steps of a phase made of duration blocks (equal steps inside a block)."""
    d = np.atleast_1d(np.asarray(durations, float))
    return np.concatenate([np.full(m * nb, dj / (m * nb)) for dj, nb in zip(d, blocks)])


def _block_steps_mx(dur: ca.MX, blocks: Sequence[int], m: int) -> tuple[ca.MX, ca.MX]:
    """The symbolic steps of :func:`block_steps`: one per interval and one per point-to-point step."""
    dt = ca.vertcat(*[ca.repmat(dur[j] / nb, nb, 1) for j, nb in enumerate(blocks)])
    dt_pt = ca.vertcat(*[ca.repmat(dur[j] / (m * nb), m * nb, 1) for j, nb in enumerate(blocks)])
    return dt, dt_pt


#: Guessed duration of one vertical ramp (rest to V_v,max or back), s.
_GUESS_RAMP_S = 1.0


def _vertical_guess(h_from: float, h_to: float, n: int, problem: OcpProblem, options: OcpOptions
                    ) -> dict[str, Any]:
    """Vertical speed ramping linearly from rest to ``guess_vertical_fraction * V_v,max`` over the first
    end block, constant, and back to rest over the last (without end blocks: zero at both ends and
    constant between); altitudes integrated from it and scaled to end exactly at ``h_to``."""
    veh, wind = problem.vehicle, problem.wind
    m = points_per_interval(options.scheme)
    v = math.copysign(options.guess_vertical_fraction * problem.limits.max_vertical_speed_ms, h_to - h_from)
    blocks = vertical_blocks(n, options)
    dh = abs(h_to - h_from)
    if len(blocks) == 3:
        ramp = _GUESS_RAMP_S
        durs = np.array([ramp, max(dh / abs(v) - ramp, 1.0), ramp])
        t = np.concatenate([[0.0], np.cumsum(block_steps(durs, blocks, m))])
        total = t[-1]
        vv = v * np.clip(np.minimum(t / ramp, (total - t) / ramp), 0.0, 1.0)
    else:
        npts = m * n   # point-to-point steps
        step = dh / ((npts - 1) * abs(v))
        durs = np.array([step * npts])
        t = np.arange(npts + 1) * step
        vv = np.full(npts + 1, v)
        vv[0] = vv[-1] = 0.0
    h_rel = np.concatenate([[0.0], np.cumsum(np.diff(t) * 0.5 * (vv[:-1] + vv[1:]))])
    h = h_from + h_rel * ((h_to - h_from) / h_rel[-1])
    vl = dyn.hover_airspeed(wind)
    thrust, theta = zip(*(dyn.hover_thrust_n(veh, wind, float(x)) for x in vv))
    thrust, theta = np.array(thrust), np.array(theta)
    vi = dyn.induced_velocity(thrust, theta, vl, vv, veh)
    climb = np.maximum(dyn.climb_power_w(thrust, theta, vl, vv), 0.0)
    return dict(h=h, vv=vv, T=thrust, theta=theta, vi=vi, c=climb, blocks=blocks, block_durations=durs,
                duration=float(durs.sum()))


# --------------------------------------------------------------------------------------------------
# Build and solve one OCP
# --------------------------------------------------------------------------------------------------
def _solve(problem: OcpProblem, spec: _CruiseSpec, options: OcpOptions, label: str,
           warm: dict[str, NDArray[np.float64]] | None = None
           ) -> tuple[SolveRecord, Trajectory | None, dict[str, NDArray[np.float64]]]:
    """Build and solve one NLP; the record, the trajectory (None unless converged) and the value of
    every decision variable by name (unscaled; a warm start for :class:`_Nlp`)."""
    t_build = time.perf_counter()
    veh, lim, wind, tr = problem.vehicle, problem.limits, problem.wind, problem.transcription
    scheme = options.scheme
    m = points_per_interval(scheme)
    if options.segment_durations not in ("free", "shared"):
        raise ValueError(f"unknown segment_durations {options.segment_durations!r}")
    na, nd = tr.n_ascent, tr.n_descent
    seg_nodes = spec.seg_nodes
    nc = int(sum(seg_nodes))
    mg = veh.weight_n
    th_max, ph_max = math.radians(lim.max_pitch_deg), math.radians(lim.max_roll_deg)
    thd_max, phd_max = math.radians(lim.max_pitch_rate_degs), math.radians(lim.max_roll_rate_degs)
    vw = 0.0 if _calm(wind) else dyn.hover_airspeed(wind)
    psi_w = dyn.hover_heading(wind)
    p_max = veh.max_power_kw * 1e3
    e_max = veh.max_energy_mj * 1e6
    h0, hf, hc = problem.origin_elevation_m, problem.destination_elevation_m, problem.cruise_altitude_m
    vh_ref = float(dyn.hover_induced_velocity(mg, veh))
    L = 1000.0  # position unit (m)

    ga = _vertical_guess(h0, hc, na, problem, options)
    gd = _vertical_guess(hc, hf, nd, problem, options)
    gc = _guess_controls_cruise(spec.guess_xy, spec.guess_dt, problem, options)
    t_ref = max(ga["duration"] + gd["duration"] + float(np.sum(spec.guess_dt)), 1.0)
    h_scale = max(abs(hc - h0), abs(hc - hf), 1.0)

    nlp = _Nlp(warm)

    def rate_limits(u: ca.MX, rate: float, dt_pt: ca.MX, scale: float) -> None:
        """``|du/dt| <= rate``: by differences of consecutive points; for Hermite-Simpson (optionally)
        on the quadratic control interpolant through node, midpoint, node, whose derivative is linear
        in time and so bounded on the interval iff it is at both ends:
        ``|-3 u_0 + 4 u_m - u_1| <= rate h`` and ``|u_0 - 4 u_m + 3 u_1| <= rate h``."""
        if m == 2 and (options.quadratic_rate_limits or options.continuous_bounds):
            i0, im, i1 = _hs_indices(u.shape[0])
            h = dt_pt[i0] + dt_pt[im]
            for d in (-3 * u[i0] + 4 * u[im] - u[i1], u[i0] - 4 * u[im] + 3 * u[i1]):
                nlp.constrain(d - rate * h, -np.inf, 0.0, scale)
                nlp.constrain(d + rate * h, 0.0, np.inf, scale)
            return
        d = u[1:] - u[:-1]
        nlp.constrain(d - rate * dt_pt, -np.inf, 0.0, scale)
        nlp.constrain(d + rate * dt_pt, 0.0, np.inf, scale)

    hs_continuous = m == 2 and options.continuous_bounds

    def state_hull(x: ca.MX, f: ca.MX, dt: ca.MX, lb: float, ub: float, scale: float) -> None:
        """``lb <= x(t) <= ub`` on the Hermite cubic of every interval (``options.continuous_bounds``)."""
        if not hs_continuous:
            return
        i0, _, i1 = _hs_indices(x.shape[0])
        for b in (x[i0] + dt * f[i0] / 3, x[i1] - dt * f[i1] / 3):
            nlp.constrain(b, lb, ub, scale)

    def control_hull(u: ca.MX, u_max: float) -> None:
        """``|u(t)| <= u_max`` on the quadratic through node, midpoint, node (``options.continuous_bounds``)."""
        if not hs_continuous:
            return
        i0, im, i1 = _hs_indices(u.shape[0])
        nlp.constrain(2 * u[im] - 0.5 * (u[i0] + u[i1]), -u_max, u_max, u_max)

    # Energy as a state, E' = P (with the epigraph power), chained across the phases from E(0) = 0 and
    # bounded by E_max at every point. (A single "sum of P dt <= E_max" row would be dense in all
    # variables and make CasADi's Jacobian construction ~20x slower.)
    e_prev: list[ca.MX] = []
    g_e = [0.0]

    def energy_state(prefix: str, P: ca.MX, dt: ca.MX, npt: int, duration_guess: float) -> None:
        lb = np.zeros(npt)
        ub = np.full(npt, e_max)
        if not e_prev:
            ub[0] = 0.0
        guess = g_e[0] + np.linspace(0.0, duration_guess, npt) * _GUESS_POWER_W
        g_e[0] = float(guess[-1])
        E = nlp.var(f"{prefix}_E", npt, e_max, guess, lb, ub)
        if e_prev:
            nlp.eq(E[0] - e_prev[-1], e_max)
        nlp.eq(_quadrature(scheme, E, P, dt), e_max)
        e_prev.append(E[-1])

    # ---- vertical phases (n intervals, m n + 1 points) -------------------------------------------
    def vertical(prefix: str, g: dict[str, Any], n: int, h_start: float, h_end: float, sign: float):
        blocks = g["blocks"]
        npt = m * sum(blocks) + 1
        vv_lb, vv_ub = (0.0, lim.max_vertical_speed_ms) if sign > 0 else (-lim.max_vertical_speed_ms, 0.0)
        # Interior altitudes need no bounds: the sign of V_v makes h monotone. (Bounding them would put
        # the first Euler node, h_1 = h_0 + dt * 0, on its bound: a degenerate KKT system.)
        h_lb = np.full(npt, -np.inf)
        h_ub = np.full(npt, np.inf)
        h_lb[0] = h_ub[0] = h_start
        h_lb[-1] = h_ub[-1] = h_end
        vv_lbv = np.full(npt, vv_lb)
        vv_ubv = np.full(npt, vv_ub)
        vv_lbv[[0, -1]] = vv_ubv[[0, -1]] = 0.0
        h = nlp.var(f"{prefix}_h", npt, h_scale, g["h"], h_lb, h_ub)
        vv = nlp.var(f"{prefix}_vv", npt, lim.max_vertical_speed_ms, g["vv"], vv_lbv, vv_ubv)
        T = nlp.var(f"{prefix}_T", npt, mg, g["T"], 0.0)
        th = nlp.var(f"{prefix}_theta", npt, th_max, g["theta"], -th_max, th_max)
        vi = nlp.var(f"{prefix}_vi", npt, vh_ref, g["vi"], 0.0)
        c = nlp.var(f"{prefix}_c", npt, p_max, g["c"], 0.0)
        dur = nlp.var(f"{prefix}_dur", len(blocks), t_ref, g["block_durations"], 1e-2 * np.asarray(blocks, float))
        dt, dt_pt = _block_steps_mx(dur, blocks, m)
        vl = vw
        av = dyn.vertical_acceleration(T, th, vl, vv, veh)
        nlp.eq(_quadrature(scheme, h, vv, dt), h_scale)
        nlp.eq(_quadrature(scheme, vv, av, dt), lim.max_vertical_speed_ms)
        nlp.eq(dyn.hover_balance_residual(T, th, vl, vv, veh), 100.0)
        nlp.constrain(av, -lim.max_accel_ms2, lim.max_accel_ms2, lim.max_accel_ms2)
        nlp.eq(dyn.induced_velocity_residual(vi, T, th, vl, vv, veh), vh_ref**4)
        nlp.constrain(c - dyn.climb_power_w(T, th, vl, vv), 0.0, np.inf, p_max)
        P = dyn.power_from_parts_w(T, vi, th, vl, vv, c, veh)
        nlp.constrain(P, -np.inf, p_max, p_max)
        rate_limits(th, thd_max, dt_pt, th_max)
        state_hull(vv, av, dt, vv_lb, vv_ub, lim.max_vertical_speed_ms)
        control_hull(th, th_max)
        energy_state(prefix, P, dt, npt, g["duration"])
        return dict(T=T, th=th, vi=vi, dur=ca.sum1(dur), dt=dt, P=P)

    A = vertical("as", ga, na, h0, hc, +1.0)

    # ---- cruise (nc intervals, m nc + 1 points) ---------------------------------------------------
    npc = m * nc + 1
    xy0 = spec.guess_xy
    e_lb = np.full(npc, -np.inf)
    e_ub = np.full(npc, np.inf)
    n_lb, n_ub = e_lb.copy(), e_ub.copy()
    e_lb[0] = e_ub[0] = problem.origin_xy[0]
    n_lb[0] = n_ub[0] = problem.origin_xy[1]
    e_lb[-1] = e_ub[-1] = problem.destination_xy[0]
    n_lb[-1] = n_ub[-1] = problem.destination_xy[1]
    E = nlp.var("cr_east", npc, L, xy0[:, 0], e_lb, e_ub)
    N = nlp.var("cr_north", npc, L, xy0[:, 1], n_lb, n_ub)
    psi_end = psi_w + 2 * math.pi * round((gc["psi"][-1] - psi_w) / (2 * math.pi))
    psi_lb = np.full(npc, -np.inf)
    psi_ub = np.full(npc, np.inf)
    if not _calm(wind):   # heading into the wind at both ends (free without wind)
        psi_lb[0] = psi_ub[0] = psi_w
        psi_lb[-1] = psi_ub[-1] = psi_end
    psi = nlp.var("cr_psi", npc, 1.0, gc["psi"], psi_lb, psi_ub)
    vl_lb = np.zeros(npc)
    vl_ub = np.full(npc, lim.max_horizontal_speed_ms)
    vl_lb[[0, -1]] = vl_ub[[0, -1]] = vw
    vl = nlp.var("cr_vl", npc, lim.max_horizontal_speed_ms, gc["vl"], vl_lb, vl_ub)
    rho = options.max_airspeed_ratio
    if math.isfinite(rho):
        # mesh-accuracy guard: (V_l + v0) changes by at most the factor rho over one interval
        v0 = options.airspeed_ratio_offset_ms
        a_, b_ = vl[0:npc - 1:m] + v0, vl[m:npc:m] + v0
        nlp.constrain(b_ - rho * a_, -np.inf, 0.0, lim.max_horizontal_speed_ms)
        nlp.constrain(a_ - rho * b_, -np.inf, 0.0, lim.max_horizontal_speed_ms)
    T = nlp.var("cr_T", npc, mg, gc["T"], 0.0)
    th = nlp.var("cr_theta", npc, th_max, gc["theta"], -th_max, th_max)
    ph_lb = np.full(npc, -ph_max)
    ph_ub = np.full(npc, ph_max)
    ph_lb[[0, -1]] = ph_ub[[0, -1]] = 0.0
    ph = nlp.var("cr_phi", npc, ph_max, gc["phi"], ph_lb, ph_ub)
    vi = nlp.var("cr_vi", npc, vh_ref, gc["vi"], 0.0)
    c = nlp.var("cr_c", npc, p_max, gc["c"], 0.0)
    om = nlp.var("cr_omega", npc, options.max_turn_rate_rads, gc["omega"], -options.max_turn_rate_rads,
                 options.max_turn_rate_rads)
    if options.segment_durations == "free":
        blocks = spec.block_nodes
        dur_ub = np.array([options.end_step_max_s * nb if end else np.inf
                           for nb, end in zip(blocks, spec.block_is_end)])
        dur = nlp.var("cr_dur", len(blocks), t_ref, spec.guess_block_durations, 1e-3, dur_ub)
    else:
        blocks = (nc,)
        dur = nlp.var("cr_dur", 1, t_ref, float(np.sum(spec.guess_dt)), 1e-3)
    dt, dt_pt = _block_steps_mx(dur, blocks, m)
    cruise_time = ca.sum1(dur)
    ve, vn = dyn.planar_velocity(vl, psi, wind)
    al = dyn.horizontal_acceleration(T, th, ph, vl, veh)
    nlp.eq(_quadrature(scheme, E, ve, dt), L)
    nlp.eq(_quadrature(scheme, N, vn, dt), L)
    nlp.eq(_quadrature(scheme, psi, om, dt), 1.0)
    nlp.eq(_quadrature(scheme, vl, al, dt), lim.max_horizontal_speed_ms)
    nlp.eq(veh.mass_kg * vl * om - T * ca.sin(ph), mg * 0.1)
    nlp.eq(dyn.level_flight_residual(T, th, ph, veh), mg)
    nlp.constrain(al, -lim.max_accel_ms2, lim.max_accel_ms2, lim.max_accel_ms2)
    nlp.eq(dyn.induced_velocity_residual(vi, T, th, vl, 0.0, veh), vh_ref**4)
    nlp.constrain(c - dyn.climb_power_w(T, th, vl, 0.0), 0.0, np.inf, p_max)
    Pc = dyn.power_from_parts_w(T, vi, th, vl, 0.0, c, veh)
    nlp.constrain(Pc, -np.inf, p_max, p_max)
    rate_limits(th, thd_max, dt_pt, th_max)
    rate_limits(ph, phd_max, dt_pt, ph_max)
    if m == 2:
        guarded = np.repeat(~np.array(spec.block_is_end if options.segment_durations == "free" else (False,)),
                            blocks)
        _quadrature_error_guard(nlp, dict(psi=psi, vl=vl, T=T, ph=ph, om=om, al=al, ve=ve, vn=vn), dt,
                                np.flatnonzero(guarded), problem, options)
    state_hull(vl, al, dt, 0.0, lim.max_horizontal_speed_ms, lim.max_horizontal_speed_ms)
    control_hull(th, th_max)
    control_hull(ph, ph_max)
    energy_state("cr", Pc, dt, npc, float(np.sum(spec.guess_dt)))
    D = vertical("de", gd, nd, hc, hf, -1.0)
    # Phase changes: the states are continuous by the boundary values above; of the controls only the
    # pitch, whose rate is limited, cannot jump. The thrust has no rate limit and may change at the phase
    # change (the paper asks continuity of the states only): forcing it too made dV_v/dt = 0 at the top
    # of the climb and cost ~4 s per ramp.
    for a_, b_ in ((A["th"][-1], th[0]), (th[-1], D["th"][0])):
        nlp.eq(a_ - b_, th_max)
    # obstacles
    curve = _curve_points(nlp, E, N, ve, vn, dt, m, options.continuous_obstacles, xy0, L)
    if spec.regions is not None:
        _region_constraints(nlp, E, N, curve, spec.regions, seg_nodes, m, options.obstacle_margin_m, L)
    if spec.circles is not None and len(spec.circles):
        pairs = spec.circle_pairs if spec.circle_pairs is not None else \
            _all_pairs(_guess_pieces(xy0, m, curve is not None).shape[0], len(spec.circles))
        _circle_constraints(nlp, E, N, curve, spec.circles, pairs, xy0, m, options.obstacle_margin_m, L)
    t_f = A["dur"] + cruise_time + D["dur"]

    max_iter = tr.ipopt_max_iter if options.max_iterations is None else int(options.max_iterations)
    ipopt = {"ipopt.tol": tr.ipopt_tol, "ipopt.max_iter": max_iter,
             "ipopt.print_level": options.print_level, "ipopt.sb": "yes", "print_time": False,
             "ipopt.mu_strategy": options.mu_strategy,
             "record_time": True}
    ipopt.update({f"ipopt.{k}": v for k, v in options.ipopt_options})
    # Control smoothing: the transcribed t_F does not depend on how the controls vary *between* nodes
    # (e.g. thrust alternating about the same mean), so the NLP can have near-free "ringing"
    # directions; a tiny quadratic penalty on consecutive control differences picks the smooth
    # representative (on the real rows the roll ringing cost several hundred metres of re-simulation
    # drift; the penalty ~0.1 % of t_F).
    w = options.control_smoothing
    objective = t_f / t_ref
    if w > 0:
        reg = 0
        n_diffs = 0
        for u_, sc in ((A["T"], mg), (T, mg), (D["T"], mg), (A["th"], th_max), (th, th_max), (D["th"], th_max),
                       (ph, ph_max)):
            d_ = (u_[1:] - u_[:-1]) / sc
            reg += ca.sumsqr(d_)
            n_diffs += d_.shape[0]
        objective = objective + w * reg / n_diffs
    if options.energy_weight > 0:
        objective = objective + options.energy_weight * e_prev[-1] / max(g_e[0], 1.0)
    build_s = time.perf_counter() - t_build
    x, stats = nlp.solve(objective, ipopt)
    build_s += float(stats["create_s"])   # the transcription plus CasADi's derivatives
    status = str(stats.get("return_status", "unknown"))
    converged = status in CONVERGED_STATUSES
    ipopt_s = float(stats.get("t_wall_total", float("nan")))
    eval_s = float(sum(v for k, v in stats.items() if k.startswith("t_wall_nlp_")))
    ft = float(sum(np.sum(nlp.value(x, k)) for k in ("as_dur", "cr_dur", "de_dur")))
    record = SolveRecord(label, nc - spec.n_extra, scheme, status, converged, int(stats.get("iter_count", -1)), ipopt_s, build_s,
                         nlp.nx, nlp.ng, ft if converged else float("nan"), nc, eval_time_s=eval_s)
    values = {k: nlp.value(x, k) for k in nlp.layout}
    if not converged:
        return record, None, values
    return record, _assemble(nlp, x, problem, spec.block_nodes, options), values


#: Abscissae (fractions of an interval) of Boole's rule and its weights (times the interval length).
_BOOLE_S = (0.0, 0.25, 0.5, 0.75, 1.0)
_BOOLE_W = (7 / 90, 32 / 90, 12 / 90, 32 / 90, 7 / 90)


def _quadratic_at(u: ca.MX, i0: list[int], im: list[int], i1: list[int], s: float) -> ca.MX:
    """The quadratic through node, midpoint, node of every interval at fraction ``s`` of it."""
    return (2 * (s - 0.5) * (s - 1) * u[i0] - 4 * s * (s - 1) * u[im] + 2 * s * (s - 0.5) * u[i1])


def _cubic_at(x: ca.MX, f: ca.MX, h: ca.MX, i0: list[int], i1: list[int], s: float) -> ca.MX:
    """The Hermite cubic of a state (values ``x``, slopes ``f`` at the nodes) at fraction ``s``."""
    return ((2 * s**3 - 3 * s**2 + 1) * x[i0] + (s**3 - 2 * s**2 + s) * h * f[i0]
            + (3 * s**2 - 2 * s**3) * x[i1] + (s**3 - s**2) * h * f[i1])


def _quadrature_error_guard(nlp: _Nlp, c: dict[str, ca.MX], dt: ca.MX, intervals: NDArray[np.int64],
                            problem: OcpProblem, options: OcpOptions) -> None:
    """Hermite-Simpson mesh-accuracy guard on the cruise ``intervals``: Simpson's rule (the
    transcription's increment of heading and position over an interval) must agree with Boole's
    five-point rule within ``heading_error_tol_rad`` and ``position_error_tol_m``.

    Boole's two extra points, at 1/4 and 3/4 of the interval, take the thrust and roll on their
    quadratics (what the re-simulation flies), the airspeed and the heading on their Hermite cubics, and
    evaluate the turn rate ``T sin(phi) / (m V_l)`` and the ground velocity there. Simpson's rule
    integrates the quadratic through the node, midpoint and node values: it is exact when the turn rate
    is, and errs where a roll transition and an airspeed change share one long interval (``1 / V_l``
    times a curved roll). The difference of the two rules estimates that error (Boole's is of higher
    order), and, the error being a local one, bounds it where it matters: a heading error persists along
    the rest of the route. The guard costs no flight time where the turns happen in short intervals; it
    moves the roll-out of a turn out of a long interval otherwise."""
    if len(intervals) == 0:
        return
    q = intervals.tolist()
    i0, im, i1 = (2 * intervals).tolist(), (2 * intervals + 1).tolist(), (2 * intervals + 2).tolist()
    h = dt[q]
    mass, wind = problem.vehicle.mass_kg, problem.wind

    def rates(s: float) -> tuple[ca.MX, ca.MX, ca.MX]:
        """(omega, east', north') at fraction ``s`` of every interval."""
        if s == 0.0:
            return c["om"][i0], c["ve"][i0], c["vn"][i0]
        if s == 0.5:
            return c["om"][im], c["ve"][im], c["vn"][im]
        if s == 1.0:
            return c["om"][i1], c["ve"][i1], c["vn"][i1]
        v = _cubic_at(c["vl"], c["al"], h, i0, i1, s)
        psi = _cubic_at(c["psi"], c["om"], h, i0, i1, s)
        omega = _quadratic_at(c["T"], i0, im, i1, s) * ca.sin(_quadratic_at(c["ph"], i0, im, i1, s)) \
            / (mass * ca.fmax(v, 1.0))
        ve, vn = dyn.planar_velocity(v, psi, wind)
        return omega, ve, vn

    r = [rates(s) for s in _BOOLE_S]
    for k, tol in ((0, options.heading_error_tol_rad), (1, options.position_error_tol_m),
                   (2, options.position_error_tol_m)):
        if not math.isfinite(tol):
            continue
        simpson = h * (r[0][k] + 4 * r[2][k] + r[4][k]) / 6
        boole = h * sum(w * ri[k] for w, ri in zip(_BOOLE_W, r))
        nlp.constrain(boole - simpson, -tol, tol, tol)


def _unit_rows(A: NDArray[np.float64], b: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``A x <= b`` with unit-length rows (so that ``b - margin`` shrinks by ``margin`` metres)."""
    norm = np.linalg.norm(A, axis=1)
    return A / norm[:, None], b / norm


def _curve_points(nlp: _Nlp, E: ca.MX, N: ca.MX, ve: ca.MX, vn: ca.MX, dt: ca.MX, m: int, continuous: bool,
                  guess_xy: NDArray[np.float64], L: float) -> tuple[ca.MX, ca.MX, ca.MX, ca.MX] | None:
    """The inner Bernstein control points of every cruise interval's Hermite cubic of position,
    ``x_k + h v_k / 3`` and ``x_{k+1} - h v_{k+1} / 3`` (east and north of each, one row per interval),
    or None (not Hermite-Simpson, or ``continuous`` off). With the interval's end nodes they span a convex
    hull that contains the whole curve, so constraining them keeps the continuous curve in a convex set.

    They are decision variables tied to those expressions by equalities, so that the obstacle rows stay
    linear (regions) or bilinear (circles) in them: written directly in the states, every D-OCP
    separating angle would couple with its block's duration, airspeeds and headings, and CasADi's
    Hessian grew past 4 GB on a 72-circle corridor."""
    if m != 2 or not continuous:
        return None
    i0, _, i1 = _hs_indices(E.shape[0])
    g0, g1 = guess_xy[i0], guess_xy[i1]
    out = []
    for name, x, v, sign, frac in (("cr_b1e", E[i0], ve[i0], 1.0, (2 * g0 + g1) / 3),
                                   ("cr_b1n", N[i0], vn[i0], 1.0, (2 * g0 + g1) / 3),
                                   ("cr_b2e", E[i1], ve[i1], -1.0, (g0 + 2 * g1) / 3),
                                   ("cr_b2n", N[i1], vn[i1], -1.0, (g0 + 2 * g1) / 3)):
        b = nlp.var(name, len(i0), L, frac[:, 0] if name.endswith("e") else frac[:, 1])
        nlp.eq(b - x - sign * dt * v / 3, L)
        out.append(b)
    return tuple(out)  # type: ignore[return-value]


def _region_constraints(nlp: _Nlp, E: ca.MX, N: ca.MX, curve, regions, seg_nodes: Sequence[int], m: int,
                        margin_m: float, L: float) -> None:
    """GCS-OCP (Eq. 28): segment ``j``'s points (both ends included) and, with ``curve``, its intervals'
    inner control points lie in region ``j`` shrunk by ``margin_m``. A transition point gets the rows of
    both regions, without duplicates (IRIS regions share the corridor's sides; a repeated active row would
    make the constraint Jacobian rank-deficient)."""
    k0 = 0
    q0 = 0
    prev: tuple[NDArray, NDArray] | None = None
    for (Aj, bj), nj in zip(regions, seg_nodes):
        Aj, bj = _unit_rows(np.asarray(Aj, float), np.asarray(bj, float))
        bj = bj - margin_m
        first, last = k0, k0 + m * nj
        if prev is not None:
            keep = _rows_not_in(Aj, bj, *prev)
            _inside(nlp, E[k0], N[k0], Aj[keep], bj[keep], L)
            first = k0 + 1
        _inside(nlp, E[first:last + 1], N[first:last + 1], Aj, bj, L)
        if curve is not None:
            for ce, cn in ((curve[0], curve[1]), (curve[2], curve[3])):
                _inside(nlp, ce[q0:q0 + nj], cn[q0:q0 + nj], Aj, bj, L)
        prev = (Aj, bj)
        k0, q0 = last, q0 + nj


def _inside(nlp: _Nlp, e: ca.MX, n: ca.MX, A: NDArray[np.float64], b: NDArray[np.float64], L: float) -> None:
    """Rows ``[e n] A^T <= b^T`` for every point."""
    if A.shape[0] == 0 or e.shape[0] == 0:
        return
    nlp.constrain(ca.mtimes(ca.horzcat(e, n), ca.DM(A.T)) - ca.repmat(ca.DM(b).T, e.shape[0], 1), -np.inf, 0.0, L)


def _circle_constraints(nlp: _Nlp, E: ca.MX, N: ca.MX, curve, circles: NDArray[np.float64],
                        pairs: NDArray[np.int64], xy0: NDArray[np.float64], m: int, margin_m: float,
                        L: float) -> None:
    """D-OCP (Eq. 27): cruise piece ``q`` clears circle ``j`` grown by ``margin_m`` for every pair
    ``(q, j)`` of ``pairs`` (all of them, or the active set of :func:`solve_d_ocp`). A piece is the
    Hermite cubic of one interval (its four Bernstein control points, with ``curve``) or the straight
    segment between consecutive points. Each pair has a separating direction
    ``n = (cos beta, sin beta)``, a decision variable, and every control point ``p`` of the piece has
    ``n.(p - c) >= r``: the hull, hence the piece, lies in that half-plane, so the piece is at least ``r``
    from ``c``; conversely the direction from ``c`` to the closest point of a convex piece is such an ``n``
    (exact for segments, conservative by the hull for cubics). Smooth, unlike the clipped projection.
    The initial ``beta`` points from the centre to the closest point of the guessed piece."""
    if len(pairs) == 0:
        return
    circ = np.asarray(circles, float)
    q, j = pairs[:, 0], pairs[:, 1]
    points = _piece_points(E, N, curve)
    _, beta0 = _hull_proximity(_guess_pieces(xy0, m, curve is not None)[q], circ[j, :2])
    beta = nlp.var("cr_beta", len(q), 1.0, beta0)
    cb, sb = ca.cos(beta), ca.sin(beta)
    cx, cy, r = (ca.DM(v) for v in (circ[j, 0], circ[j, 1], circ[j, 2] + margin_m))
    rows = q.tolist()
    for ee, nn in points:
        nlp.constrain(cb * (ee[rows] - cx) + sb * (nn[rows] - cy) - r, 0.0, np.inf, L)


def _piece_points(E: ca.MX, N: ca.MX, curve) -> list[tuple[ca.MX, ca.MX]]:
    """(east, north) of the control points of every cruise piece, one pair of vectors per control point:
    node, inner, inner, node of each interval (with ``curve``) or the two ends of each point-to-point
    segment."""
    if curve is None:
        return [(E[:-1], N[:-1]), (E[1:], N[1:])]
    i0, _, i1 = _hs_indices(E.shape[0])
    return [(E[i0], N[i0]), (curve[0], curve[1]), (curve[2], curve[3]), (E[i1], N[i1])]


def _guess_pieces(xy0: NDArray[np.float64], m: int, curved: bool) -> NDArray[np.float64]:
    """The guess's cruise pieces as straight segments (pieces, 2, 2): node to node of every interval
    (``curved``: one piece per interval) or point to point."""
    p = xy0[::m] if curved else xy0
    return np.stack([p[:-1], p[1:]], axis=1)


def _solution_pieces(values: dict[str, NDArray[np.float64]], m: int, curved: bool) -> NDArray[np.float64]:
    """The solved cruise pieces' control points (pieces, 4 or 2, 2), as in :func:`_piece_points`."""
    e, n = values["cr_east"], values["cr_north"]
    if not curved:
        return _guess_pieces(np.column_stack([e, n]), 1, False)
    return np.stack([np.column_stack([e[:-1:m], n[:-1:m]]), np.column_stack([values["cr_b1e"], values["cr_b1n"]]),
                     np.column_stack([values["cr_b2e"], values["cr_b2n"]]), np.column_stack([e[m::m], n[m::m]])],
                    axis=1)


def _all_pairs(n_pieces: int, n_circles: int) -> NDArray[np.int64]:
    """Every (piece, circle) index pair, circle-major (the column-major order of a pieces x circles
    matrix)."""
    return _pairs_of(np.ones((n_pieces, n_circles), bool))


def _pairs_of(mask: NDArray[np.bool_]) -> NDArray[np.int64]:
    """The (piece, circle) pairs of a pieces x circles mask, circle-major."""
    return np.argwhere(mask.T)[:, ::-1].astype(np.int64).reshape(-1, 2)


def _hull_proximity(points: NDArray[np.float64], centres: NDArray[np.float64]
                    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Distance from each centre to the convex hull of its piece's control points (0 if inside), and
    the angle of the direction from the centre to the closest point of the hull's boundary
    (perpendicular to the closest edge if the centre is on it). ``points`` (..., K, 2) and ``centres``
    (..., 2) broadcast against each other. For a point outside, the closest point of the hull lies on
    an edge, and every edge is a segment between two of the control points, so the minimum over those
    ``K (K - 1) / 2`` segments is exact; the centre is inside iff it is in one of the triangles of three
    control points (Caratheodory)."""
    pts = np.asarray(points, float)
    c = np.asarray(centres, float)[..., None, :]
    k = pts.shape[-2]
    ia, ib = np.triu_indices(k, 1)
    a, d = pts[..., ia, :], pts[..., ib, :] - pts[..., ia, :]            # (..., S, 2) segments
    dd = np.maximum(np.sum(d * d, axis=-1), 1e-12)
    s = np.clip(np.sum((c - a) * d, axis=-1) / dd, 0.0, 1.0)
    v = a + s[..., None] * d - c                                         # centre to closest point
    dist = np.hypot(v[..., 0], v[..., 1])
    best = np.argmin(dist, axis=-1)[..., None]
    dist = np.take_along_axis(dist, best, axis=-1)[..., 0]
    v = np.take_along_axis(v, best[..., None], axis=-2)[..., 0, :]
    d = np.take_along_axis(np.broadcast_to(d, v.shape[:-1] + d.shape[-2:]), best[..., None], axis=-2)[..., 0, :]
    perp = np.stack([-d[..., 1], d[..., 0]], axis=-1)
    v = np.where((dist < 1e-6)[..., None], perp, v)
    inside = np.zeros(dist.shape, bool)
    for i, j, l in ((0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)) if k == 4 else ((0, 1, 2),) if k == 3 else ():
        p0, p1, p2 = pts[..., i, :] - c[..., 0, :], pts[..., j, :] - c[..., 0, :], pts[..., l, :] - c[..., 0, :]
        s0 = p0[..., 0] * p1[..., 1] - p0[..., 1] * p1[..., 0]
        s1 = p1[..., 0] * p2[..., 1] - p1[..., 1] * p2[..., 0]
        s2 = p2[..., 0] * p0[..., 1] - p2[..., 1] * p0[..., 0]
        same_side = ((s0 >= 0) & (s1 >= 0) & (s2 >= 0)) | ((s0 <= 0) & (s1 <= 0) & (s2 <= 0))
        inside |= same_side & (s0 + s1 + s2 != 0)       # a collinear triple: its segments decide
    return np.where(inside, 0.0, dist), np.arctan2(v[..., 1], v[..., 0])


def _rows_not_in(A: NDArray[np.float64], b: NDArray[np.float64], A_prev: NDArray[np.float64],
                 b_prev: NDArray[np.float64], tol: float = 1e-6) -> NDArray[np.bool_]:
    """Mask of the rows of ``(A, b)`` that are not (numerically) rows of ``(A_prev, b_prev)``."""
    if len(A_prev) == 0:
        return np.ones(len(A), bool)
    da = np.abs(A[:, None, :] - A_prev[None, :, :]).max(axis=-1)
    db = np.abs(b[:, None] - b_prev[None, :]) / np.maximum(1.0, np.abs(b[:, None]))
    return ~np.any((da < tol) & (db < tol), axis=1)


def cumulative_integral(t: NDArray[np.float64], f: NDArray[np.float64], scheme: str) -> NDArray[np.float64]:
    """``int_0^t f`` at every point with the quadrature of ``scheme`` (rectangle, trapezoid, or Simpson
    per node-midpoint-node triple, the midpoints by the quadratic through the triple)."""
    dt = np.diff(t)
    if scheme == "euler":
        return np.concatenate([[0.0], np.cumsum(dt * f[:-1])])
    if scheme == "trapezoid":
        return np.concatenate([[0.0], np.cumsum(dt * 0.5 * (f[:-1] + f[1:]))])
    out = np.zeros_like(f)
    for q in range((len(t) - 1) // 2):
        i = 2 * q
        h = t[i + 2] - t[i]
        f0, fm, f1 = f[i], f[i + 1], f[i + 2]
        out[i + 1] = out[i] + h * (5 * f0 + 8 * fm - f1) / 24
        out[i + 2] = out[i] + h * (f0 + 4 * fm + f1) / 6
    return out


def _assemble(nlp: _Nlp, x: NDArray[np.float64], problem: OcpProblem, seg_nodes: Sequence[int],
              options: OcpOptions) -> Trajectory:
    """Per-point arrays of the solution (nodes, and midpoints for Hermite-Simpson); derived quantities from
    :mod:`uamlit.trajectory.dynamics` (exact ``max`` and root-found ``v_i``, not the NLP's epigraph and decision
    variable)."""
    veh, wind = problem.vehicle, problem.wind
    tr = problem.transcription
    m = points_per_interval(options.scheme)
    val = lambda k: nlp.value(x, k)  # noqa: E731
    vw = 0.0 if _calm(wind) else dyn.hover_airspeed(wind)
    hc = problem.cruise_altitude_m
    dt_c = block_steps(val("cr_dur"), seg_nodes if options.segment_durations == "free" else (int(sum(seg_nodes)),), m)
    dt_a = block_steps(val("as_dur"), vertical_blocks(tr.n_ascent, options), m)
    dt_d = block_steps(val("de_dur"), vertical_blocks(tr.n_descent, options), m)
    na, nc, nd = dt_a.size, dt_c.size, dt_d.size          # point-to-point steps
    t = np.concatenate([[0.0], np.cumsum(np.concatenate([dt_a, dt_c, dt_d]))])
    phase = np.array(["ascent"] * na + ["cruise"] * nc + ["descent"] * (nd + 1))
    # ascent points 0..na-1 | cruise points 0..nc-1 | descent points 0..nd
    alt = np.concatenate([val("as_h")[:-1], np.full(nc, hc), val("de_h")])
    vv = np.concatenate([val("as_vv")[:-1], np.zeros(nc), val("de_vv")])
    east = np.concatenate([np.full(na, problem.origin_xy[0]), val("cr_east")[:-1],
                           np.full(nd + 1, problem.destination_xy[0])])
    north = np.concatenate([np.full(na, problem.origin_xy[1]), val("cr_north")[:-1],
                            np.full(nd + 1, problem.destination_xy[1])])
    psi_end = val("cr_psi")[-1]
    psi_start = val("cr_psi")[0]
    psi = np.concatenate([np.full(na, psi_start), val("cr_psi")[:-1], np.full(nd + 1, psi_end)])
    vl = np.concatenate([np.full(na, vw), val("cr_vl")[:-1], np.full(nd + 1, vw)])
    T = np.concatenate([val("as_T")[:-1], val("cr_T")[:-1], val("de_T")])
    th = np.concatenate([val("as_theta")[:-1], val("cr_theta")[:-1], val("de_theta")])
    ph = np.concatenate([np.zeros(na), val("cr_phi")[:-1], np.zeros(nd + 1)])
    T = np.maximum(T, 0.0)
    vi = dyn.induced_velocity(T, th, vl, vv, veh)
    P = dyn.power_w(T, vi, th, vl, vv, veh)
    e = cumulative_integral(t, P, options.scheme)
    ge, gn = dyn.planar_velocity(vl, psi, wind)
    lat, lon = to_latlon(east, north)
    return Trajectory(
        t_s=t, phase=phase, east_m=east, north_m=north, alt_m=alt, lat=lat, lon=lon,
        heading_deg=np.degrees(psi), airspeed_h_ms=vl, airspeed_v_ms=vv, ground_speed_ms=np.hypot(ge, gn),
        pitch_deg=np.degrees(th), roll_deg=np.degrees(ph), thrust_N=T, power_kW=P / 1e3, energy_MJ=e / 1e6,
        induced_velocity_ms=vi, scheme=options.scheme)


# --------------------------------------------------------------------------------------------------
# Public entry points
# --------------------------------------------------------------------------------------------------
#: An acceptance test on a converged trajectory (e.g. ``lambda tr: verify(tr, ...).passed``).
Accept = Callable[[Trajectory], bool]


def _unconverged_status(records: Sequence[SolveRecord]) -> Literal["dnc", "timeout"]:
    """``timeout`` if any of the (unconverged) solves was stopped by the wall-time safety net."""
    return "timeout" if any(r.status in TIMEOUT_STATUSES for r in records) else "dnc"


def _result(record: SolveRecord, traj: Trajectory | None, label: str) -> OcpResult:
    if traj is None:
        return OcpResult(_unconverged_status((record,)), float("nan"), None, (record,), "")
    return OcpResult("ok", record.flight_time_s, traj, (record,), label)


def solve_gcs_ocp(problem: OcpProblem, regions_in_order: Sequence[Region], guess_path: ArrayLike,
                  n_cruise: int, options: OcpOptions | None = None, label: str = "gcs") -> OcpResult:
    """One GCS-OCP solve: the cruise split into ``len(regions_in_order)`` segments, segment ``j`` inside
    region ``j`` (Eq. 28); the initial guess follows ``guess_path`` (start, transition points, goal;
    ``len(regions) + 1`` rows). ``n_cruise`` is raised to the number of segments if smaller; the
    default end blocks add ``2 * options.end_refinement`` intervals (``SolveRecord.n_cruise`` is the
    N_cr asked for)."""
    options = options or OcpOptions()
    path = np.asarray(guess_path, float).reshape(-1, 2)
    if len(path) != len(regions_in_order) + 1:
        raise ValueError(f"guess path has {len(path)} points; {len(regions_in_order) + 1} expected")
    path = path.copy()
    path[0], path[-1] = problem.origin_xy, problem.destination_xy
    for name, pt, reg in (("origin", path[0], regions_in_order[0]), ("destination", path[-1], regions_in_order[-1])):
        if not reg.contains(pt, tol_m=1e-3):
            raise ValueError(f"the {name} is not inside region {reg.id}, the first/last of the sequence")
    n_cr = max(int(n_cruise), len(regions_in_order))
    spec = _cruise_spec(problem, path, n_cr, options, regions_in_order, None)
    record, traj, _ = _solve(problem, spec, options, label)
    return _result(record, traj, label)


def solve_d_ocp(problem: OcpProblem, circles: ArrayLike, n_cruise: int, options: OcpOptions | None = None,
                label: str = "d-ocp") -> OcpResult:
    """One D-OCP solve: circular obstacles (k, 3) avoided by every cruise piece (Eq. 27); straight-line
    initial guess (the paper's D-OCP has no planner).

    **Active set** (``options.circle_active_set``). A separating direction and four rows for every
    (piece, circle) pair make the NLP grow like ``pieces x circles``; on a dense corridor (100-200
    circles, 100-160 pieces) most pairs are hundreds of metres apart and can never be active. So the
    first solve keeps only the pairs whose grown circle comes within ``circle_reach_m`` of the piece's
    initial guess; each solution is then checked against *every* circle by the exact distance from
    the centre to the piece's control-point hull (:func:`_hull_proximity`), and the pairs that come
    within ``circle_guard_m`` of their grown circle (with the same circle's pairs of the neighbouring
    pieces) are added and the problem re-solved, warm-started from the previous solution, until none
    is added (at most ``circle_max_rounds`` reduced solves, then one with every pair).

    Why the result is the full problem's: the reduced NLP is a *relaxation* of the full one (it drops
    constraints and the ``beta`` variables that appear only in them; the objective does not depend on
    ``beta``). When its local optimum ``x*`` clears every circle, setting each dropped pair's ``beta``
    to the direction from the centre to the closest point of the hull makes it feasible for the full
    NLP (a disc and a convex hull at positive distance have that separating line). Every full-feasible
    point near it projects onto a reduced-feasible point near ``x*``, whose objective is at least
    ``f(x*)``: so ``x*`` is a local optimum of the full NLP too. With ``circle_guard_m > 0`` the
    dropped rows are inactive by that much, so ``x*`` with zero multipliers on them is a KKT point of
    the full NLP, and the flight time equals the full solve's up to IPOPT's tolerance whenever both
    reach the same local optimum. A reduced solve that does not converge ends the loop (its record
    is the result's: ``dnc`` or ``timeout``).

    The single record totals the iterations, IPOPT and build times of all solves (the wall-time
    safety net ``max_wall_time`` of ``options.ipopt_options`` bounds their sum: each solve gets what the
    previous left); ``circle_rounds``, ``circle_pairs`` and ``circle_pairs_all`` say how many solves and
    pairs it took."""
    options = options or OcpOptions()
    circ = np.asarray(circles, float).reshape(-1, 3)
    path = np.array([problem.origin_xy, problem.destination_xy])
    spec = _cruise_spec(problem, path, int(n_cruise), options, None, circ)
    if not len(circ):
        record, traj, _ = _solve(problem, spec, options, label)
        return _result(record, traj, label)
    m = points_per_interval(options.scheme)
    curved = m == 2 and options.continuous_obstacles
    grown = circ[:, 2] + options.obstacle_margin_m
    keep = _initial_circle_mask(spec, circ, options)
    warm: dict[str, NDArray[np.float64]] | None = None
    total = dict(iterations=0, ipopt_time_s=0.0, build_time_s=0.0, eval_time_s=0.0)
    rounds = 0
    while True:
        rounds += 1
        record, traj, values = _solve(problem, replace(spec, circle_pairs=_pairs_of(keep)),
                                      _spend_wall_time(options, total["ipopt_time_s"]), label, warm)
        for k in total:
            total[k] += getattr(record, k)
        if traj is None or keep.all():
            break
        pieces = _solution_pieces(values, m, curved)
        clear, _ = _hull_proximity(pieces[:, None], circ[None, :, :2])
        near = ~keep & (clear - grown[None, :] < options.circle_guard_m)
        if not near.any():
            break                                # clears every circle it was not constrained against
        keep = np.ones_like(keep) if rounds >= options.circle_max_rounds else keep | _with_neighbours(near)
        # re-solve from this solution, each pair's direction towards the closest point of its piece
        q, j = _pairs_of(keep).T
        warm = {**values, "cr_beta": _hull_proximity(pieces[q], circ[j, :2])[1]}
    record = replace(record, **total, circle_rounds=rounds, circle_pairs=int(keep.sum()), circle_pairs_all=keep.size)
    return _result(record, traj, label)


def _initial_circle_mask(spec: _CruiseSpec, circles: NDArray[np.float64], options: OcpOptions
                         ) -> NDArray[np.bool_]:
    """The first solve's pieces x circles mask: the grown circle within ``circle_reach_m`` of the
    piece's guess (every pair with ``circle_active_set`` off)."""
    m = points_per_interval(options.scheme)
    pieces = _guess_pieces(spec.guess_xy, m, m == 2 and options.continuous_obstacles)
    if not options.circle_active_set:
        return np.ones((len(pieces), len(circles)), bool)
    clear, _ = _hull_proximity(pieces[:, None], circles[None, :, :2])
    return clear - (circles[:, 2] + options.obstacle_margin_m)[None, :] <= options.circle_reach_m


def _with_neighbours(mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """A pieces x circles mask with each marked pair's circle marked on the neighbouring pieces too."""
    out = mask.copy()
    out[1:] |= mask[:-1]
    out[:-1] |= mask[1:]
    return out


def _spend_wall_time(options: OcpOptions, spent_s: float) -> OcpOptions:
    """``options`` with IPOPT's ``max_wall_time`` (if set) reduced by ``spent_s`` (at least 1 ms)."""
    if spent_s <= 0 or not any(k == "max_wall_time" for k, _ in options.ipopt_options):
        return options
    opts = tuple((k, max(float(v) - spent_s, 1e-3) if k == "max_wall_time" else v) for k, v in options.ipopt_options)
    return replace(options, ipopt_options=opts)


def _best(results: Sequence[OcpResult], accept: Accept | None = None,
          known: dict[int, bool] | None = None) -> OcpResult:
    """The least flight time among the converged solves of ``results`` that ``accept`` approves (all
    converged solves if ``accept`` is None); "rejected" with the least-time rejected trajectory if the test
    rejected every converged solve, "dnc" if none converged. Every record is kept.

    ``accept`` is called lazily, in order of increasing flight time, until one trajectory passes: the
    selection is the same as testing every solve, at a fraction of the cost (verification re-simulates
    the flight). Records of tested solves are marked ``accepted`` True/False; untested ones stay None.
    Results already "rejected" by an earlier test are not re-tested; ``known`` maps ``id(trajectory)`` to
    verdicts of ``accept`` reached before (counted and recorded even if the loop stops earlier)."""
    n_rejected = sum(res.n_rejected for res in results)
    candidates = sorted((res for res in results if res.trajectory is not None),
                        key=lambda r: r.flight_time_s)
    verdict: dict[int, bool] = {}
    chosen: OcpResult | None = None
    for res in candidates:
        if not res.ok:
            continue
        if accept is None:
            chosen = res
            break
        good = bool(accept(res.trajectory))
        verdict[id(res)] = good
        if good:
            chosen = res
            break
        n_rejected += 1
    for res in candidates:   # earlier rejections of solves the loop did not reach
        if id(res) not in verdict and known is not None and known.get(id(res.trajectory)) is False:
            verdict[id(res)] = False
            n_rejected += 1
    records: list[SolveRecord] = []
    for res in results:
        good = verdict.get(id(res))
        records.extend(replace(r, accepted=good) if good is not None and r.converged and r.label == res.best_label
                       else r for r in res.records)
    if chosen is not None:
        return OcpResult("ok", chosen.flight_time_s, chosen.trajectory, tuple(records), chosen.best_label,
                         n_rejected)
    if candidates:
        b = candidates[0]
        return OcpResult("rejected", b.flight_time_s, b.trajectory, tuple(records), b.best_label, n_rejected)
    return OcpResult(_unconverged_status(records), float("nan"), None, tuple(records), "", n_rejected)


def run_gcs_ocp(problem: OcpProblem, regions: Sequence[Region], candidates: Sequence[CandidateLike],
                n_cruise_set: Sequence[int] | None = None, options: OcpOptions | None = None,
                accept: Accept | None = None) -> OcpResult:
    """Algorithm 1, lines 6-10: every candidate x every N_cr, keep the least flight time among the
    converged solves that ``accept`` approves (every converged solve if ``accept`` is None; e.g.
    ``accept=lambda tr: verify(tr, ...).passed`` keeps the fastest *verified* solution). Every solve is
    recorded (status, iterations, IPOPT time, NLP size, accepted). ``candidate.region_ids`` are
    ``Region.id``. Statuses: see :class:`OcpResult`."""
    by_id = {int(r.id): r for r in regions}
    n_set = tuple(n_cruise_set) if n_cruise_set is not None else problem.transcription.n_cruise
    results = []
    for ci, cand in enumerate(candidates):
        regs = [by_id[int(i)] for i in cand.region_ids]
        for n_cr in n_set:
            results.append(solve_gcs_ocp(problem, regs, cand.path, n_cr, options, label=f"cand{ci}/N{n_cr}"))
    return _best(results, accept)


def run_d_ocp(problem: OcpProblem, circles: ArrayLike, n_cruise_set: Sequence[int] | None = None,
              options: OcpOptions | None = None, accept: Accept | None = None,
              until_accepted: bool = True) -> OcpResult:
    """D-OCP over the N_cr set in increasing order. With ``until_accepted`` (the paper's Section V-B:
    D-OCP is run "over multiple cruise intervals N_cr till convergence") the sweep stops at the first
    converged solve that ``accept`` approves; otherwise every N_cr is solved and the least flight time
    among the approved solves is kept. "rejected" if ``accept`` rejected every converged solve, "dnc" if
    no solve converged (see :class:`OcpResult`)."""
    n_set = sorted(n_cruise_set if n_cruise_set is not None else problem.transcription.n_cruise)
    verdicts: dict[int, bool] = {}

    def approved(trajectory: Trajectory) -> bool:
        # each trajectory is tested once, here or in _best
        if id(trajectory) not in verdicts:
            verdicts[id(trajectory)] = True if accept is None else bool(accept(trajectory))
        return verdicts[id(trajectory)]

    results = []
    for n in n_set:
        res = solve_d_ocp(problem, circles, n, options, label=f"d-ocp/N{n}")
        results.append(res)
        if until_accepted and res.ok and approved(res.trajectory):
            break
    return _best(results, approved if accept is not None else None, verdicts)
