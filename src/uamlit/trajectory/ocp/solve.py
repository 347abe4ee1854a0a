"""Building and solving the OCP (Drake's ``MultipleShooting`` orchestration, openap-top's ``Base``):
:func:`_solve` assembles one NLP from the phase builders of :mod:`uamlit.trajectory.ocp.phases` and the
obstacles of :mod:`uamlit.trajectory.ocp.obstacles` and solves it; :func:`solve_gcs_ocp` and
:func:`solve_d_ocp` pose one GCS-OCP or D-OCP (the latter with its circle active set);
:func:`run_gcs_ocp` and :func:`run_d_ocp` sweep candidates and N_cr and keep the best (:func:`best_result`,
Algorithm 1). See the package docstring (:mod:`uamlit.trajectory.ocp`).
"""

from __future__ import annotations

import operator
import time
from dataclasses import replace
from functools import reduce
from typing import Any, Callable, Literal, Protocol, Sequence

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from uamlit.decomposition.regions import Region
from uamlit.margins import CONTAIN_TOL_M, OBJECTIVE_TIE, SNAP_STEP_M, ranked, snapped
from uamlit.trajectory.ocp.assemble import assemble
from uamlit.trajectory.ocp.cruise import CruisePhase
from uamlit.trajectory.ocp.guess import _cruise_spec, _CruiseSpec
from uamlit.trajectory.ocp.obstacles import (BETA, CruiseObstacles, _hull_proximity, _initial_circle_mask, _pairs_of,
                                             _solution_pieces, _with_neighbours)
from uamlit.trajectory.ocp.phases import (BuildContext, Constraint, EnergyChain, Phase, PhaseSymbols, Scales,
                                          link_phases, smoothing_terms)
from uamlit.trajectory.ocp.problem import (CONVERGED_STATUSES, TIMEOUT_STATUSES, OcpOptions, OcpProblem, OcpResult,
                                           SolveRecord, Trajectory)
from uamlit.trajectory.ocp.transcription import _Nlp, points_per_interval
from uamlit.trajectory.ocp.vertical import VerticalPhase


class CandidateLike(Protocol):
    """What :func:`run_gcs_ocp` needs of a :class:`uamlit.planning.gcs.Candidate`."""

    region_ids: Sequence[int]
    path: NDArray[np.float64]


# --------------------------------------------------------------------------------------------------
# Build and solve one OCP
# --------------------------------------------------------------------------------------------------
#: The phases of one solve, from the problem and the cruise's layout (:func:`default_phases`).
PhasePlan = Callable[[OcpProblem, _CruiseSpec], Sequence[Phase]]


def default_phases(problem: OcpProblem, spec: _CruiseSpec) -> tuple[Phase, ...]:
    """The paper's three phases: vertical ascent, level cruise laid out by ``spec``, vertical descent."""
    return VerticalPhase.ascent(problem), CruisePhase(spec), VerticalPhase.descent(problem)


def _solve(problem: OcpProblem, spec: _CruiseSpec, options: OcpOptions, label: str,
           warm: dict[str, NDArray[np.float64]] | None = None, phases: PhasePlan = default_phases,
           constraints: Sequence[Constraint] = ()
           ) -> tuple[SolveRecord, Trajectory | None, dict[str, NDArray[np.float64]]]:
    """Build and solve one NLP from ``phases`` (see :mod:`uamlit.trajectory.ocp.phases`): guess, build and
    link the phases, add the obstacles of ``spec`` and the other ``constraints``, the objective; the
    record, the trajectory (None unless converged) and the value of every decision variable by name
    (unscaled; a warm start for :class:`_Nlp`)."""
    t_build = time.perf_counter()
    if options.transcription.segment_durations not in ("free", "shared"):
        raise ValueError(f"unknown segment_durations {options.transcription.segment_durations!r}")
    plan = tuple(phases(problem, spec))
    guesses = [p.guess(problem, options) for p in plan]
    scales = Scales.of(problem, _guessed_flight_time_s([g.duration for g in guesses]))
    nlp = _Nlp(warm)
    energy = EnergyChain(scales.e_max)
    ctx = BuildContext(nlp, problem, options, scales, energy)
    symbols = [p.build(ctx, g) for p, g in zip(plan, guesses)]
    link_phases(nlp, symbols, scales)
    for constraint in (CruiseObstacles(spec), *constraints):
        constraint.apply(ctx, symbols)
    objective = _objective(options, scales, energy, symbols)
    build_s = time.perf_counter() - t_build
    x, stats = nlp.solve(objective, options.solver.nlpsol_options(options.objective))
    build_s += float(stats["create_s"])   # the transcription plus CasADi's derivatives
    record = _record(label, spec, options, nlp, x, stats, build_s, symbols)
    values = {k: nlp.value(x, k) for k in nlp.layout}
    if not record.converged:
        return record, None, values
    return record, assemble(nlp, x, problem, options, plan, symbols), values


def _guessed_flight_time_s(durations_s: Sequence[float]) -> float:
    """The time unit of the NLP: the phases' guessed durations summed, the first and the last phase first,
    then the others in order (at least 1 s). IPOPT's path depends on the last bit of the unit (a local
    optimum 2 % apart on the small dog-leg of the tests at N_cr = 20 with Euler steps), and this is the
    order in which the three phases of the paper were always summed, so their solutions stay bit for bit
    what they were before the phases became a protocol."""
    d = list(durations_s)
    total = d[0] + d[-1] if len(d) > 1 else d[0]
    for x in d[1:-1]:
        total += x
    return max(total, 1.0)


def _objective(options: OcpOptions, scales: Scales, energy: EnergyChain, phases: Sequence[PhaseSymbols]) -> ca.MX:
    """The scaled objective of ``options.objective``: ``t_F / t_ref`` (time, with the energy tie-break
    ``energy_weight``), ``E(t_F) / E_guess`` (energy) or ``(t_F + c E(t_F)) / t_ref`` (cost index, ``c``
    in s/MJ), plus the control smoothing; ``t_F`` is the sum of the phases' durations.

    Control smoothing: the transcribed t_F does not depend on how the controls vary *between* nodes
    (e.g. thrust alternating about the same mean), so the NLP can have near-free "ringing"
    directions; a tiny quadratic penalty on consecutive control differences picks the smooth
    representative (on the real rows the roll ringing cost several hundred metres of re-simulation
    drift; the penalty ~0.1 % of t_F). Minimising energy, the pitch chatters likewise on the cruise's
    singular arc (``OcpOptions.energy_control_smoothing``)."""
    t_f = reduce(operator.add, [p.duration for p in phases])
    e_ref = max(energy.guess_end, 1.0)
    if options.objective == "energy":
        objective = energy.final / e_ref
    elif options.objective == "cost-index":
        objective = (t_f + options.cost_index_s_per_mj * energy.final / 1e6) / scales.t_ref
    else:
        objective = t_f / scales.t_ref
        if options.energy_weight > 0:
            objective = objective + options.energy_weight * energy.final / e_ref
    w = options.smoothing
    if w > 0:
        reg, n_diffs = smoothing_terms(phases, scales)
        objective = objective + w * reg / n_diffs
    return objective


def _record(label: str, spec: _CruiseSpec, options: OcpOptions, nlp: _Nlp, x: NDArray[np.float64],
            stats: dict[str, Any], build_s: float, phases: Sequence[PhaseSymbols]) -> SolveRecord:
    """The :class:`SolveRecord` of one IPOPT run (its status, times and NLP size)."""
    nc = int(sum(spec.seg_nodes))
    status = str(stats.get("return_status", "unknown"))
    converged = status in CONVERGED_STATUSES
    ipopt_s = float(stats.get("t_wall_total", float("nan")))
    eval_s = float(sum(v for k, v in stats.items() if k.startswith("t_wall_nlp_")))
    ft = float(sum(np.sum(nlp.value_of(x, p.dur)) for p in phases))
    return SolveRecord(label, nc - spec.n_extra, options.transcription.scheme, status, converged, int(stats.get("iter_count", -1)),
                       ipopt_s, build_s, nlp.nx, nlp.ng, ft if converged else float("nan"), nc, eval_time_s=eval_s)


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
                  n_cruise: int, options: OcpOptions | None = None, label: str = "gcs",
                  phases: PhasePlan = default_phases, constraints: Sequence[Constraint] = ()) -> OcpResult:
    """One GCS-OCP solve: the cruise split into ``len(regions_in_order)`` segments, segment ``j`` inside
    region ``j`` (Eq. 28); the initial guess follows ``guess_path`` (start, transition points, goal;
    ``len(regions) + 1`` rows). ``n_cruise`` is raised to the number of segments if smaller; the
    default end blocks add ``2 * options.transcription.end_refinement`` intervals (``SolveRecord.n_cruise`` is the
    N_cr asked for). ``phases`` and ``constraints``: another sequence of phases (the paper's three by
    default) and rows on top of them (:mod:`uamlit.trajectory.ocp.phases`)."""
    return solve_gcs_ocp_warm(problem, regions_in_order, guess_path, n_cruise, options, label, phases, constraints)[0]


def solve_gcs_ocp_warm(problem: OcpProblem, regions_in_order: Sequence[Region], guess_path: ArrayLike,
                       n_cruise: int, options: OcpOptions | None = None, label: str = "gcs",
                       phases: PhasePlan = default_phases, constraints: Sequence[Constraint] = (),
                       warm: dict[str, NDArray[np.float64]] | None = None
                       ) -> tuple[OcpResult, dict[str, NDArray[np.float64]]]:
    """:func:`solve_gcs_ocp` started from ``warm`` (the decision variables of an earlier solve of the same
    layout by name, the guess where the sizes agree), with this solve's decision variables (a warm start
    for the next)."""
    options = options or OcpOptions()
    path = np.asarray(guess_path, float).reshape(-1, 2)
    if len(path) != len(regions_in_order) + 1:
        raise ValueError(f"guess path has {len(path)} points; {len(regions_in_order) + 1} expected")
    # the solver's inputs on binary grids (uamlit.margins): the same on every machine (a piece shorter
    # than the grid, which snapping would close, keeps the points as they are)
    grid = snapped(path, SNAP_STEP_M)
    path = grid if np.all(np.any(np.diff(grid, axis=0) != 0, axis=1)) else path.copy()
    path[0], path[-1] = problem.origin_xy, problem.destination_xy
    for name, pt, reg in (("origin", path[0], regions_in_order[0]), ("destination", path[-1], regions_in_order[-1])):
        if not reg.contains(pt, tol_m=CONTAIN_TOL_M):
            raise ValueError(f"the {name} is not inside region {reg.id}, the first/last of the sequence")
    regions_in_order = [r.snapped() for r in regions_in_order]
    n_cr = max(int(n_cruise), len(regions_in_order))
    spec = _cruise_spec(problem, path, n_cr, options, regions_in_order, None)
    record, traj, values = _solve(problem, spec, options, label, warm=warm, phases=phases, constraints=constraints)
    return _result(record, traj, label), values


def solve_d_ocp(problem: OcpProblem, circles: ArrayLike, n_cruise: int, options: OcpOptions | None = None,
                label: str = "d-ocp") -> OcpResult:
    """One D-OCP solve: circular obstacles (k, 3) avoided by every cruise piece (Eq. 27); straight-line
    initial guess (the paper's D-OCP has no planner).

    **Active set** (``options.circles.active_set``). A separating direction and four rows for every
    (piece, circle) pair make the NLP grow like ``pieces x circles``; on a dense corridor (100-200
    circles, 100-160 pieces) most pairs are hundreds of metres apart and can never be active. So the
    first solve keeps only the pairs whose grown circle comes within ``CircleOptions.reach_m`` of the piece's
    initial guess; each solution is then checked against *every* circle by the exact distance from
    the centre to the piece's control-point hull (:func:`_hull_proximity`), and the pairs that come
    within ``CircleOptions.guard_m`` of their grown circle (with the same circle's pairs of the neighbouring
    pieces) are added and the problem re-solved, warm-started from the previous solution, until none
    is added (at most ``CircleOptions.max_rounds`` reduced solves, then one with every pair).

    Why the result is the full problem's: the reduced NLP is a *relaxation* of the full one (it drops
    constraints and the ``beta`` variables that appear only in them; the objective does not depend on
    ``beta``). When its local optimum ``x*`` clears every circle, setting each dropped pair's ``beta``
    to the direction from the centre to the closest point of the hull makes it feasible for the full
    NLP (a disc and a convex hull at positive distance have that separating line). Every full-feasible
    point near it projects onto a reduced-feasible point near ``x*``, whose objective is at least
    ``f(x*)``: so ``x*`` is a local optimum of the full NLP too. With ``CircleOptions.guard_m > 0`` the
    dropped rows are inactive by that much, so ``x*`` with zero multipliers on them is a KKT point of
    the full NLP, and the flight time equals the full solve's up to IPOPT's tolerance whenever both
    reach the same local optimum. A reduced solve that does not converge ends the loop (its record
    is the result's: ``dnc`` or ``timeout``).

    The single record totals the iterations, IPOPT and build times of all solves (the wall-time
    safety net ``options.solver.max_wall_time_s`` bounds their sum: each solve gets what the
    previous left); ``circle_rounds``, ``circle_pairs`` and ``circle_pairs_all`` say how many solves and
    pairs it took."""
    options = options or OcpOptions()
    circ = np.asarray(circles, float).reshape(-1, 3)
    path = np.array([problem.origin_xy, problem.destination_xy])
    spec = _cruise_spec(problem, path, int(n_cruise), options, None, circ)
    if not len(circ):
        record, traj, _ = _solve(problem, spec, options, label)
        return _result(record, traj, label)
    m = points_per_interval(options.transcription.scheme)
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
        near = ~keep & (clear - grown[None, :] < options.circles.guard_m)
        if not near.any():
            break                                # clears every circle it was not constrained against
        keep = np.ones_like(keep) if rounds >= options.circles.max_rounds else keep | _with_neighbours(near)
        # re-solve from this solution, each pair's direction towards the closest point of its piece
        q, j = _pairs_of(keep).T
        warm = {**values, BETA: _hull_proximity(pieces[q], circ[j, :2])[1]}
    record = replace(record, **total, circle_rounds=rounds, circle_pairs=int(keep.sum()), circle_pairs_all=keep.size)
    return _result(record, traj, label)


def _spend_wall_time(options: OcpOptions, spent_s: float) -> OcpOptions:
    """``options`` with ``spent_s`` taken off the solver's wall-time safety net."""
    return replace(options, solver=options.solver.spend(spent_s))


def objective_key(options: OcpOptions | None) -> Callable[[OcpResult], float]:
    """A result's value under ``options.objective`` (its flight time for the paper's minimum time)."""
    o = options or OcpOptions()
    if o.objective == "time":
        return lambda r: r.flight_time_s
    return lambda r: o.objective_value(r.flight_time_s, float(r.trajectory.energy_MJ[-1]))


def best_result(results: Sequence[OcpResult], accept: Accept | None = None,
          known: dict[int, bool] | None = None, key: Callable[[OcpResult], float] | None = None) -> OcpResult:
    """The least objective (``key``; default the flight time) among the converged solves of ``results`` that ``accept`` approves (all
    converged solves if ``accept`` is None); "rejected" with the least-time rejected trajectory if the test
    rejected every converged solve, "dnc" if none converged. Every record is kept.

    ``accept`` is called lazily, in order of increasing flight time, until one trajectory passes: the
    selection is the same as testing every solve, at a fraction of the cost (verification re-simulates
    the flight). Records of tested solves are marked ``accepted`` True/False; untested ones stay None.
    Results already "rejected" by an earlier test are not re-tested; ``known`` maps ``id(trajectory)`` to
    verdicts of ``accept`` reached before (counted and recorded even if the loop stops earlier)."""
    n_rejected = sum(res.n_rejected for res in results)
    solved = [res for res in results if res.trajectory is not None]
    values = [(key or (lambda r: r.flight_time_s))(res) for res in solved]
    # objectives within OBJECTIVE_TIE of each other: the solve made first (results are in solving order)
    tie = OBJECTIVE_TIE * max((abs(v) for v in values if np.isfinite(v)), default=0.0)
    candidates = [solved[i] for i in ranked(values, tie)]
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
    return best_result(results, accept, key=objective_key(options))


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
        # each trajectory is tested once, here or in best_result
        if id(trajectory) not in verdicts:
            verdicts[id(trajectory)] = True if accept is None else bool(accept(trajectory))
        return verdicts[id(trajectory)]

    results = []
    for n in n_set:
        res = solve_d_ocp(problem, circles, n, options, label=f"d-ocp/N{n}")
        results.append(res)
        if until_accepted and res.ok and approved(res.trajectory):
            break
    return best_result(results, approved if accept is not None else None, verdicts, key=objective_key(options))
