"""Algorithm 1, bound-driven: solve the fewest OCPs that certify the answer.

The paper's Algorithm 1 solves every candidate polygon sequence at every N_cr and keeps the fastest
(:func:`uamlit.trajectory.ocp.run_gcs_ocp`, our ``exhaustive`` search). On the book's flight its 25 solves agree
to 0.3 %, while the lower bound of :mod:`uamlit.trajectory.bounds` is within 0.5 % of the optimum on every row of
Table III: most of those solves cannot change the answer by more than the certificate can resolve.

The bound-driven search uses two bounds:

* the **global bound** ``LB`` (:func:`uamlit.pipeline.scenario_bound`): no flight can be faster;
* a **candidate bound** ``b_c`` per candidate: its exact convex-restriction time (the GCS stage's least
  time through the candidate's regions at ``V_l,max`` in the wind, a lower bound on any cruise that stays
  in them) stretched by the cruise speed envelope (:func:`uamlit.trajectory.bounds.path_cruise_time_s`), plus the
  vertical phases' bounds. No solve of candidate ``c`` can be faster than ``b_c``.

Candidates are taken in increasing ``b_c``. Each is solved at a moderate ``N_cr`` first
(``SearchOptions.n_cruise_first``), moving to the next finer ``N_cr`` while the solve does not pass
the acceptance test (verification as flown) and, after a verified solve, while refining still pays
(the last refinement gained more than ``refine_gain``). The search stops

* ``certified``: the incumbent (the fastest verified solve) is within ``tolerance`` of ``LB`` (for the
  energy objective: the least-energy one within ``energy_tolerance`` of ``E_LB``, see below);
* ``bounds``: no remaining candidate's bound can beat the incumbent by more than ``tolerance``
  (``b_c >= t_inc / (1 + tolerance)``);
* ``calibrated`` (``SearchOptions.calibrated_stop``): no remaining candidate's bound is more than
  ``tolerance`` below the incumbent's own candidate bound (``b_c >= b_inc / (1 + tolerance)``);
* ``exhausted``: every candidate was tried (no verified solve, or none certified);
* ``budget``: ``SearchOptions.max_solves`` solves were made (a count: the same on any machine) and none of
  the rules above fired; the incumbent, if any, is reported with its gap, as after ``exhausted``.

**The calibrated stop.** Among the towers the candidate bounds are loose in the same way for every
candidate: they leave out the turns (the bank and roll-rate limits give a turn radius of 1.4 km at
V_l,max), so a flight exceeds its candidate's bound by 2-3 % and the ``bounds`` rule never fires; the
paper's loop then solved every candidate at every N_cr (13-20 solves, 100-480 s) for flights within
0.1 % of the first. The calibrated stop assumes that a candidate's flight exceeds its own bound at least
by the incumbent's ratio ``t_inc / b_inc``: then candidate ``c`` can beat the incumbent by the
tolerance only if ``b_c < b_inc / (1 + tolerance)``. Since the candidates are taken in increasing
bound, this keeps the first verified candidate -- but only when its ratio is at most
``calibrated_ratio_max`` (1.05): an incumbent far above its own bound is a poor local optimum (one
converged at 2.1 times its bound on Lower Manhattan (b)), and the search goes on. Measured on the
tower-side routes of :mod:`uamlit.studies.dense` (every candidate solved): the ratios of the converged
candidates of one route agreed within 0.05 % (Lower Manhattan (b): 1.0212 and 1.0207; Downtown Brooklyn
(c): 1.0305-1.0310 on four candidates), against the 1 % tolerance. It is an assumption, not a proof, so the stop reason says so, and the gap reported is still the one to
the global bound. It never acts on a certified incumbent (the search has stopped before), so Table III
is unchanged.

**Refinement only where it can certify.** A verified solve is refined to the next finer N_cr (while the
last refinement gained more than ``refine_gain``) only while its gap is within ``refine_reach`` of the
certificate: refinements gained 0.005-0.11 % on the dense routes and Table III, so a flight 3 % above
its bound cannot be certified by refining, and the refinement (10-20 s among the towers) is skipped.

**Energy objective** (``OcpOptions.objective == "energy"``): certified against the energy bound
``E_LB`` (:func:`uamlit.trajectory.bounds.phase_energy_bound`, passed as ``energy_lower_bound_mj``): the
search stops with ``certified`` as soon as the least verified energy is within
``SearchOptions.energy_tolerance`` (5 %) of it. The energy tolerance is wider than the time one because
the energy bound is looser than the time bound (on Table III 0.8-1.2 % below the minimum-energy flights
measured, against 0.05-0.5 % for time): a 1 % tolerance would not certify every row. When the bound cannot certify (or none is
given) the near-ties rule below is the fallback.

**Near-ties** (energy without a certificate, and the cost-index objectives, which keep this rule: a
bound ``T_LB + c E_LB`` on ``t_F + c E`` is valid but the two minima are attained by different flights,
so it is too loose to certify): every candidate whose time bound is within ``tie_tolerance`` (0.1 %)
of the smallest bound (the near-ties, among which the energy ranking may differ from the time ranking)
is solved the same way, and the least objective among the verified solves is kept (stop reason
``near-ties``); if none of them verifies, the next candidates are tried in order until one does.

The reported minimum-time flight is therefore within ``tolerance`` of the best that the remaining candidates could
give, and, when ``certified``, within ``tolerance`` of any flight at all. Everything is deterministic:
the same inputs give the same solves in the same order on any machine.

**The heading guard on demand** (``SearchOptions.guard_on_demand``, :func:`solve_guarded_on_demand`): each
candidate at each N_cr is solved without the heading guard first and, only while the flight fails
verification, again with the heading guard, then with the midpoint guard too, each warm-started from the
last converged solution. The guard's row is
degenerate on a straight, steady cruise and made some solves a hundred times slower (1,752 s for one
atlas pair); the verification it served is applied to every flight either way.

Not done: warm-starting a refinement or the next candidate from the incumbent (each candidate's first
solve starts from its time-parametrised polyline, as in the exhaustive search).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Sequence

from uamlit.trajectory.bounds import path_cruise_time_s, speed_envelope, vertical_phase_bounds_s, wind_slack_ms
from uamlit.trajectory.ocp import (Accept, CandidateLike, OcpOptions, OcpProblem, OcpResult, best_result, objective_key,
                                   solve_gcs_ocp)
from uamlit.trajectory.ocp.solve import solve_gcs_ocp_warm
from uamlit.decomposition.regions import Region
from uamlit.margins import TIME_TIE_S, ranked

STOP_REASONS = ("certified", "bounds", "calibrated", "exhausted", "near-ties", "budget")
#: IPOPT's status of a solve that found the NLP locally infeasible.
INFEASIBLE = "Infeasible_Problem_Detected"


@dataclass(frozen=True)
class SearchOptions:
    """The bound-driven search (defaults as measured on Table III, see the module docstring)."""

    #: Certificate tolerance: stop when the incumbent is within this fraction of the global bound.
    tolerance: float = 0.01
    #: The N_cr of a candidate's first solve (the smallest of the set at or above it).
    n_cruise_first: int = 40
    #: Refine a verified candidate to the next N_cr only while the last refinement gained more than
    #: this fraction of the flight time.
    refine_gain: float = 0.001
    #: Refine a verified, uncertified solve only while its objective is within this fraction above the
    #: certificate (``LB (1 + tolerance)``; for energy ``E_LB (1 + energy_tolerance)``): refinements gained
    #: at most 0.11 % on the dense routes and Table III (module docstring).
    refine_reach: float = 0.01
    #: Stop when no remaining candidate's bound is ``tolerance`` below the incumbent's own candidate bound
    #: (the ``calibrated`` stop of the module docstring; an assumption measured on dense routes, not a
    #: proof). ``False`` keeps only the proven ``bounds`` stop.
    calibrated_stop: bool = True
    #: The calibrated stop acts only on an incumbent within this ratio of its own candidate bound.
    calibrated_ratio_max: float = 1.05
    #: Refine a candidate whose solve IPOPT declared locally infeasible to the next N_cr. Off: on two
    #: tower-side routes (40 solves, 5-30 s each) no finer N_cr converged after an infeasible one; a solve
    #: that stopped at the iteration limit is still refined (on the calm-air row 3/136 of chapter 7 the
    #: first solve stops at GCS-OCP's 400 iterations and the next N_cr converges and certifies; at a
    #: 200-iteration budget the third candidate did, at N_cr = 100, after three such solves). No committed
    #: result of the bound-driven search has an infeasible solve, so none changes.
    refine_infeasible: bool = False
    #: The heading guard (:attr:`uamlit.trajectory.ocp.GuardOptions.heading_error_tol_rad`) on demand: each
    #: candidate at each N_cr is solved without it first and, only while the flight fails verification,
    #: again with it, then with the midpoint guard too, warm-started (see :func:`solve_guarded_on_demand`).
    #: ``False``: every solve carries the guard.
    guard_on_demand: bool = True
    #: The most solves of one search (every N_cr and guard rung counts; a guard ladder once started is
    #: finished, so up to two more); then it stops (``budget``). 10: no
    #: committed result of the bound-driven search needed more than 9 (Table III 3, the dense routes 5,
    #: chapter 7's wind and altitude studies 9), while one atlas pair among the Manhattan towers (the East
    #: 34th Street heliport to Yankee Stadium at 136 m) made 53 solves in 747 s for a flight still 34 %
    #: above its bound. None: no budget.
    max_solves: int | None = 10
    #: The time objective: a verified solve that lies more than ``refine_reach`` above the certificate is
    #: solved again, at the same N_cr and from the same guess, with IPOPT's tolerance at this value
    #: (``label + "/polished"``), and the better verified flight kept. None (default): not done. At the
    #: paper's tolerance (1e-4) IPOPT can declare convergence well above the optimum on long open routes:
    #: LaGuardia to JFK at 450 m stopped after 33 iterations at 1,803 s, 82 % above its bound of 990 s,
    #: and at 1e-6 flies 990.5 s; Coney Island to the Downtown heliport at 300 m 696.5 -> 682.7 s (2.65 ->
    #: 0.61 %). Among the towers it changed nothing measured (Pier 84 to Flushing at 200 m: 4.31 %).
    polish_tol: float | None = None
    #: Energy and cost-index objectives: solve the candidates whose bound is within this fraction of the
    #: smallest (on the open routes the five candidates are the same route within 1 %, and solving all
    #: of them took 10 solves and 34 s on row 1/136, for flights within 0.1 % of each other).
    tie_tolerance: float = 0.001
    #: Energy objective: stop (``certified``) when the incumbent's energy is within this fraction of the
    #: energy bound (5 %: the bound is 0.8-1.2 % below the minimum-energy flights of Table III, 4-5 % on
    #: straight routes in a tail wind; a flight it certifies is within 5 % of any flight's energy).
    energy_tolerance: float = 0.05


@dataclass(frozen=True)
class SearchResult:
    """The search's outcome: the selection (every solve recorded), why it stopped, the bounds used."""

    ocp: OcpResult
    stop_reason: str
    #: The candidate bounds ``b_c`` in the candidates' order, s.
    candidate_bounds_s: tuple[float, ...]
    lower_bound_s: float
    #: The energy bound the energy objective was certified against, MJ (None: not given).
    energy_lower_bound_mj: float | None = None


def candidate_bounds_s(problem: OcpProblem, candidates: Sequence[CandidateLike]) -> tuple[float, ...]:
    """``b_c`` for every candidate: vertical bounds plus the envelope-stretched convex-restriction time."""
    env = speed_envelope(problem.vehicle, problem.limits, problem.wind)
    up, down = vertical_phase_bounds_s(problem.origin_elevation_m, problem.destination_elevation_m,
                                       problem.cruise_altitude_m, problem.limits)
    s = float(getattr(problem, "planar_scale", 1.0))   # the candidates' times are over planar metres
    eps = wind_slack_ms(problem)
    return tuple(up + down + path_cruise_time_s(float(c.time_s) / s, problem.wind, env, wind_slack_ms=eps)
                 for c in candidates)


def certified(flight_time_s: float, lower_bound_s: float, tolerance: float) -> bool:
    """Whether a flight time is within ``tolerance`` (a fraction) of the lower bound."""
    return flight_time_s <= lower_bound_s * (1.0 + tolerance)


def next_candidate_can_improve(bound_s: float, incumbent_s: float, tolerance: float) -> bool:
    """Whether a candidate with bound ``bound_s`` could beat the incumbent by more than ``tolerance``."""
    return bound_s * (1.0 + tolerance) < incumbent_s


def run_bound_driven(problem: OcpProblem, regions: Sequence[Region], candidates: Sequence[CandidateLike],
                     lower_bound_s: float, n_cruise_set: Sequence[int] | None = None,
                     options: OcpOptions | None = None, accept: Accept | None = None,
                     search: SearchOptions | None = None,
                     energy_lower_bound_mj: float | None = None) -> SearchResult:
    """Algorithm 1, bound-driven (see the module docstring). ``accept(trajectory)`` is the acceptance
    test (verification as flown); each trajectory is tested once. ``energy_lower_bound_mj``: the energy
    bound, MJ, that certifies the energy objective (ignored by the others; None: near-ties only)."""
    search = search or SearchOptions()
    by_id = {int(r.id): r for r in regions}
    n_set = sorted(int(n) for n in (n_cruise_set if n_cruise_set is not None else problem.transcription.n_cruise))
    first = next((i for i, n in enumerate(n_set) if n >= search.n_cruise_first), len(n_set) - 1)
    bounds = candidate_bounds_s(problem, candidates)
    verdicts: dict[int, bool] = {}

    def approved(trajectory) -> bool:
        if id(trajectory) not in verdicts:
            verdicts[id(trajectory)] = True if accept is None else bool(accept(trajectory))
        return verdicts[id(trajectory)]

    key = objective_key(options)
    objective = (options or OcpOptions()).objective
    by_objective = objective != "time"   # energy or cost index: the near-ties rule

    # the bound that certifies this objective and its tolerance (none for a cost index)
    certificate = ((lower_bound_s, search.tolerance) if objective == "time" else
                   (energy_lower_bound_mj, search.energy_tolerance)
                   if objective == "energy" and energy_lower_bound_mj is not None else None)

    def done(value: float, reach: float = 0.0) -> bool:   # the incumbent is certified (within 1 + reach of it)
        return certificate is not None and certified(value, certificate[0] * (1.0 + reach), certificate[1])

    ties = min(bounds, default=math.inf) * (1.0 + search.tie_tolerance)
    results: list[OcpResult] = []

    def solve_at(regs, path, n_cr: int, opts, label: str) -> list[OcpResult]:   # one candidate at one N_cr
        if search.guard_on_demand:
            return solve_guarded_on_demand(problem, regs, path, n_cr, opts, label, approved)
        return [solve_gcs_ocp(problem, regs, path, n_cr, opts, label=label)]

    def spent() -> bool:   # the solve budget is used up
        return search.max_solves is not None and len(results) >= search.max_solves

    # the options of a polishing solve (the time objective only: the others have their own tolerance)
    base = options or OcpOptions()
    polish = (None if search.polish_tol is None or objective != "time" else
              replace(base, solver=replace(base.solver, tol=float(search.polish_tol))))
    incumbent = math.inf
    incumbent_bound = math.inf   # the candidate bound of the incumbent's candidate
    reason = "exhausted"
    # bounds within a millisecond (candidates through the same overlaps) keep the candidates' order
    for ci in ranked(bounds, TIME_TIE_S):
        if by_objective and math.isfinite(incumbent) and bounds[ci] > ties:
            reason = "near-ties"
            break
        if not by_objective and math.isfinite(incumbent) and not next_candidate_can_improve(bounds[ci], incumbent,
                                                                                       search.tolerance):
            reason = "bounds"
            break
        if (not by_objective and search.calibrated_stop and incumbent <= search.calibrated_ratio_max * incumbent_bound
                and not next_candidate_can_improve(bounds[ci], incumbent_bound, search.tolerance)):
            reason = "calibrated"
            break
        cand = candidates[int(ci)]
        regs = [by_id[int(i)] for i in cand.region_ids]
        last = math.inf
        for n_cr in n_set[first:]:
            if spent():
                break
            label = f"cand{int(ci)}/N{n_cr}"
            solves = solve_at(regs, cand.path, n_cr, options, label)
            results.extend(solves)
            res = solves[-1]
            if not search.refine_infeasible and _locally_infeasible(res):
                break   # locally infeasible: the finer N_cr were too, wherever measured
            if not (res.ok and approved(res.trajectory)):
                continue
            v = key(res)
            if v < incumbent:
                incumbent, incumbent_bound = v, bounds[ci]
            if done(incumbent) or last - v <= search.refine_gain * abs(v):
                break
            if polish is not None and certificate is not None and not done(v, search.refine_reach) and not spent():
                polished = solve_at(regs, cand.path, n_cr, polish, label + POLISHED)
                results.extend(polished)
                p = polished[-1]
                if p.ok and approved(p.trajectory) and key(p) < v:
                    v = key(p)
                    if v < incumbent:
                        incumbent, incumbent_bound = v, bounds[ci]
                if done(incumbent):
                    break
            if certificate is not None and not done(v, search.refine_reach):
                break   # too far above the certificate for a refinement to reach it
            last = v
        if math.isfinite(incumbent) and done(incumbent):
            reason = "certified"
            break
        if spent():
            reason = "budget"
            break
    if by_objective and reason == "exhausted" and math.isfinite(incumbent):
        reason = "near-ties"
    best = best_result(results, approved if accept is not None else None, verdicts, key=key)
    e_lb = None if energy_lower_bound_mj is None else float(energy_lower_bound_mj)
    return SearchResult(best, reason, bounds, float(lower_bound_s), e_lb)


def _locally_infeasible(res: OcpResult) -> bool:
    """Whether IPOPT found the last solve of ``res`` locally infeasible."""
    return bool(res.records) and res.records[-1].status == INFEASIBLE


#: The label suffix of the guarded re-solve of :func:`solve_guarded_on_demand`.
GUARDED = "/guarded"
#: The label suffix of the re-solve with the midpoint guard too.
MIDPOINT = "/midpoint"
#: The label suffix of a solve polished to :attr:`SearchOptions.polish_tol`.
POLISHED = "/polished"


def n_cruise_of_label(label: str) -> int:
    """The N_cr of a solve's label (``cand<i>/N<n>``, optionally followed by :data:`POLISHED`,
    :data:`GUARDED` or :data:`MIDPOINT`)."""
    return int(label.split("/N")[1].split("/")[0])


def solve_guarded_on_demand(problem: OcpProblem, regions_in_order: Sequence[Region], guess_path, n_cruise: int,
                            options: OcpOptions | None, label: str, accept) -> list[OcpResult]:
    """One candidate at one N_cr with the mesh-accuracy guards on demand: the solves made, in order.

    The heading guard (:func:`uamlit.trajectory.ocp.cruise._quadrature_error_guard`) keeps Simpson's
    heading increment of every interior interval within ``heading_error_tol_rad`` of Boole's, so that the
    flight as flown does not drift from the plan. Its row is, up to a factor, the fourth difference of the
    turn rate over the interval, whose gradient vanishes on a straight, steady cruise: where it binds
    there, IPOPT's multipliers grow, its Hessian needs a regularisation of up to 1e18 (``lg(rg)`` 18 in
    IPOPT's log) and an iteration costs 0.3 s instead of 0.03 s. Measured on the atlas's pairs:
    200/flushing/laguardia (3.6 km, no obstacle) took 172 iterations and 54 s with the guard, 31 iterations
    and 0.8 s without it, for a flight 0.12 s shorter that passes verification;
    300/west-30th-street-heliport/laguardia took 6 solves and 1,752 s for a flight of 662.76 s, on demand
    2 solves and 16 s for 655.65 s.

    So the guard is a repair, not a default. The candidate is solved without it (``label``); a flight that
    passes ``accept`` (verification as flown, its drift included) is kept: the guard only ever served
    that test. A flight that fails it is solved again with the heading guard (``label + "/guarded"``),
    started from the first solution, and, if that one fails too, with the midpoint guard as well
    (``label + "/midpoint"``, :attr:`~uamlit.trajectory.ocp.GuardOptions.midpoint_guard_always`, otherwise
    only for the objectives that weigh energy), started from the last converged solution. The drift of a
    flight the heading guard does not repair is born at the midpoint of one long interval where the
    acceleration out of the end block and a roll reversal share it (Table III row 5/136 at N_cr = 40:
    16.6 m without the guards, 33 m with the heading guard, 1.8 m with both). A solve that does not
    converge passes its rung on without a warm start; a locally infeasible one ends the ladder (the guards
    only add rows). Deterministic: the same solves in the same order on any machine.
    """
    opts = options or OcpOptions()
    if not math.isfinite(opts.guards.heading_error_tol_rad):
        return [solve_gcs_ocp(problem, regions_in_order, guess_path, n_cruise, opts, label=label)]
    ladder = ((label, replace(opts, guards=replace(opts.guards, heading_error_tol_rad=math.inf))),
              (label + GUARDED, opts),
              (label + MIDPOINT, replace(opts, guards=replace(opts.guards, midpoint_guard_always=True))))
    solves: list[OcpResult] = []
    warm = None
    for name, rung in ladder:
        res, values = solve_gcs_ocp_warm(problem, regions_in_order, guess_path, n_cruise, rung, name, warm=warm)
        solves.append(res)
        if (res.ok and accept(res.trajectory)) or _locally_infeasible(res):
            break
        if res.ok:
            warm = values
    return solves
