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
bound holds at them; with ``continuous_bounds`` the thrust's acceleration and power rows sit at the nodes
and at each interval's hull point instead of the midpoint, see below). A phase of ``n`` intervals has
``n + 1`` or ``2 n + 1`` points.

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
``GuardOptions.max_airspeed_ratio = 2`` (see there), so that the free durations cannot put the whole
acceleration from hover into one long interval. A second (Hermite-Simpson): on every cruise interval
outside the end blocks, Simpson's heading increment agrees with Boole's five-point rule on the flown
interpolants within ``GuardOptions.heading_error_tol_rad`` (:func:`_quadrature_error_guard`), so that a
roll-out during an airspeed change cannot sit in one long interval (a persistent heading error).
Algorithm 1's bound-driven search applies it (and the midpoint guard below) only to flights that fail
verification without it (:func:`uamlit.trajectory.algorithm1.solve_guarded_on_demand`).
When the objective weighs energy (``energy``, a cost index > 0) the same guard holds the energy
increment (``GuardOptions.energy_error_tol_j``), the Hermite midpoint stays within
``GuardOptions.midpoint_error_tol_m`` of the flight its acceleration describes, and the controls are
smoothed (``OcpOptions.energy_control_smoothing``): the least-energy cruise is a singular arc, on which
the pitch otherwise chatters between nodes and midpoints, the flight drifts and its energy is
under-counted.

**Phase changes.** The last ascent node and the first cruise node are the *same instant*: the states
are continuous (``h = h_c``, ``V_v = 0`` because cruise is level, ``V_l = |W|`` and ``psi`` into the
wind because the ascent hovers in the wind, position = origin), and so are the pitch ``theta`` (its
rate is limited, so it cannot jump in zero time), the thrust (a rotor's thrust cannot jump, and it makes
the cruise start at the hover pitch, as the lower bound assumes: :func:`uamlit.trajectory.ocp.phases.link_phases`)
and ``phi = 0``. The paper asks continuity of the states only. The same holds at the start of descent. Boundary conditions ``h(0) = h_0``, ``h(t_F) = h_F``, ``V_v(0) = V_v(t_F) = 0``.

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
direction (``CircleOptions.active_set``): a relaxation, re-solved with the pairs its solution comes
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
cubic speed profile overshoots V_l,max and V_v,max between the points. ``TranscriptionOptions.continuous_bounds``
(default) bounds the Hermite cubics and control quadratics on every interval, which removes both, and
imposes the path constraints between the points too (the thrust, acceleration and power limits at the
controls' hull point; between its points the cruise flies the level thrust of its pitch and roll, so its
level balance holds at every instant; the hover balance within 2 N at the quarter points in a strong
wind: :func:`uamlit.trajectory.ocp.phases._cruise_between_points`). The midpoint keeps no
acceleration or power row of its own: on an interval where the thrust sits on its limit the midpoint's
row and the hull point's are the same row, and the degenerate pair drove IPOPT's regularisation to 1e15
(the book's flight, origin 5 at 136 m: 114 s instead of 6 s, and a result that moved with the BLAS
thread count); verification checks the midpoints as every other instant. An
optional quadratic penalty on consecutive control differences (``control_smoothing``, default 0, which
was 1e-3 before) is kept for experiments.

**Initial guess.** The candidate's waypoint polyline, time-parametrised from hover to hover with
``GuessOptions.speed_fraction * V_l,max`` airspeed in the wind and ``GuessOptions.accel_ms2`` at both ends
(:func:`time_parametrise`); headings, airspeeds, pitch and roll follow from finite differences.
D-OCP starts from the straight line (the paper's D-OCP has no planner).

**The package** (as Drake's ``MultipleShooting`` base apart from ``DirectCollocation``, and openap-top's
phases on a shared ``Base``), each module importing only the ones above it:

* :mod:`~uamlit.trajectory.ocp.problem`: the problem and result types (:class:`OcpProblem`,
  :class:`OcpOptions` with its groups :class:`TranscriptionOptions`, :class:`GuardOptions`,
  :class:`CircleOptions`, :class:`GuessOptions`; :class:`SolveRecord`, :class:`Trajectory`,
  :class:`OcpResult`);
* :mod:`~uamlit.trajectory.ocp.transcription`: the NLP wrapper, the quadratures, the duration blocks,
  the rate limits, the bounds between the points and the interpolants;
* :mod:`~uamlit.trajectory.ocp.guess`: the initial guess (:func:`time_parametrise`, the cruise layout);
* :mod:`~uamlit.trajectory.ocp.phases`: the phase protocol (:class:`Phase`, :class:`Constraint`), the
  scales, the energy chained across the phases, the links and the rows every phase shares;
* :mod:`~uamlit.trajectory.ocp.vertical` and :mod:`~uamlit.trajectory.ocp.cruise`: the paper's phases
  (:class:`VerticalPhase` for the ascent and the descent, :class:`CruisePhase` with its guards);
* :mod:`~uamlit.trajectory.ocp.obstacles`: the regions (GCS-OCP) and circles (D-OCP) on the cruise, a
  :class:`Constraint` (:class:`CruiseObstacles`);
* :mod:`~uamlit.trajectory.ocp.assemble`: the :class:`Trajectory` of a solution, from the phases' columns;
* :mod:`~uamlit.trajectory.ocp.solve`: one NLP from a sequence of phases (:func:`_solve`, by default
  :func:`default_phases`), the GCS-OCP and D-OCP solves and the sweeps of Algorithm 1
  (:func:`run_gcs_ocp`, :func:`run_d_ocp`).

**Adding a phase or a constraint.** A hover hold, a transition or a required time of arrival is one
class: a :class:`Phase` (``guess``, ``build``, ``columns``) passed in ``solve_gcs_ocp(..., phases=...)``,
or a :class:`Constraint` (``apply``) in ``constraints=...``; ``tests/test_ocp.py`` adds both.

``__all__`` below is the public API (``from uamlit.trajectory.ocp import X``, ``from uamlit import ocp;
ocp.X``); tests of the internals import them from their modules.
"""

from __future__ import annotations

from uamlit.trajectory.ocp.cruise import CruisePhase, CruiseSymbols
from uamlit.trajectory.ocp.guess import CruiseGuess, VerticalGuess, ground_speed_along, time_parametrise
from uamlit.trajectory.ocp.obstacles import CruiseObstacles, HalfSpaces, circles_from_polygons
from uamlit.trajectory.ocp.phases import (BuildContext, Constraint, EnergyChain, Phase, PhaseColumns, PhaseSymbols,
                                          Scales)
from uamlit.trajectory.ocp.problem import (CONVERGED_STATUSES, OBJECTIVES, TIMEOUT_STATUSES, CircleOptions,
                                           GuardOptions, GuessOptions, NodeAllocation, Objective, OcpOptions,
                                           OcpProblem, TranscriptionOptions, OcpResult, Scheme, SegmentDurations, SolveRecord,
                                           Trajectory, check_objective)
from uamlit.trajectory.ocp.solve import (Accept, CandidateLike, PhasePlan, best_result, default_phases, objective_key, run_d_ocp,
                                         run_gcs_ocp, solve_d_ocp, solve_gcs_ocp)
from uamlit.trajectory.ocp.transcription import cumulative_integral
from uamlit.trajectory.ocp.vertical import VerticalPhase, VerticalSymbols

__all__ = [
    # problem and results
    "OcpProblem", "OcpOptions", "TranscriptionOptions", "GuardOptions", "CircleOptions", "GuessOptions", "SolveRecord", "OcpResult", "Trajectory", "Scheme", "NodeAllocation",
    "SegmentDurations", "CONVERGED_STATUSES", "TIMEOUT_STATUSES", "OBJECTIVES", "Objective", "objective_key",
    "check_objective",
    # the guess
    "time_parametrise", "ground_speed_along", "CruiseGuess", "VerticalGuess",
    # the phases and their protocol
    "Phase", "PhaseSymbols", "PhaseColumns", "Constraint", "BuildContext", "Scales", "EnergyChain", "VerticalPhase",
    "VerticalSymbols", "CruisePhase", "CruiseSymbols", "PhasePlan", "default_phases",
    # obstacles
    "circles_from_polygons", "CruiseObstacles", "HalfSpaces",
    # the trajectory's energy
    "cumulative_integral",
    # solves
    "Accept", "CandidateLike", "best_result", "solve_gcs_ocp", "solve_d_ocp", "run_gcs_ocp", "run_d_ocp",
]
