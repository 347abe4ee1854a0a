"""The time-energy trade-off of one flight: a Pareto front swept by the cost index.

The minimum-time flight (the paper's objective) hovers less but cruises at ``V_l,max``, where the
drag power is large; the minimum-energy flight cruises near the speed of least energy per metre and
takes longer. Between them, minimising ``t_F + c E`` for cost indices ``c`` (s/MJ) from 0 up gives the
front. The route is held fixed: every point is solved on the candidate polygon sequence and the N_cr
of the minimum-time plan, so the front shows the speed and power trade-off along one route, not a
change of route. Each point is verified as flown (:func:`uamlit.trajectory.verify.verify`); a point
that does not verify is solved again at the next finer N_cr of the set, as Algorithm 1 does. The ends
are the minimum-time plan itself and the ``energy`` objective on the same route. Objectives that weigh
energy are transcribed with two more mesh guards and a control smoothing
(:class:`uamlit.trajectory.ocp.OcpOptions`: ``energy_error_tol_j``, ``midpoint_error_tol_m``,
``energy_control_smoothing``): without them the least-energy cruise, a singular arc, chattered between
nodes and midpoints, drifted 11-12 m from its re-simulation and under-counted its energy by up to 1.4 %,
and half of the front failed verification even at N_cr = 100.

For exact optima the front is monotone: a larger ``c`` never gives a shorter time nor a larger
energy. IPOPT returns local optima, so :attr:`ParetoFront.monotone` checks it on the result.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np
import pandas as pd

#: Cost indices of the default sweep, s/MJ (0 is minimum time; the energy end is solved separately).
DEFAULT_COST_INDICES_S_PER_MJ: tuple[float, ...] = (0.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0)


@dataclass(frozen=True)
class ParetoPoint:
    """One flight of the front."""

    #: ``time``, ``cost-index`` or ``energy``.
    objective: str
    #: The cost index, s/MJ (NaN for the ``time`` and ``energy`` ends).
    cost_index_s_per_mj: float
    flight_time_s: float
    energy_mj: float
    #: Passed verification as flown.
    verified: bool
    #: IPOPT converged.
    converged: bool
    #: The N_cr of the point's (first verified, else last) solve.
    n_cruise: int = 0


@dataclass(frozen=True)
class ParetoFront:
    """The points in order: the minimum-time end, the cost-index sweep, the minimum-energy end."""

    points: tuple[ParetoPoint, ...]
    #: The label of the route's solve (``cand<i>/N<n_cr>``) every point was solved on.
    route_label: str

    def table(self) -> pd.DataFrame:
        df = pd.DataFrame([p.__dict__ for p in self.points])
        t0, e0 = self.min_time.flight_time_s, self.min_time.energy_mj
        df["time_pct"] = 100.0 * (df["flight_time_s"] - t0) / t0
        df["energy_pct"] = 100.0 * (df["energy_mj"] - e0) / e0
        return df

    @property
    def min_time(self) -> ParetoPoint:
        return self.points[0]

    @property
    def min_energy(self) -> ParetoPoint:
        return self.points[-1]

    @property
    def all_verified(self) -> bool:
        return all(p.verified for p in self.points)

    def monotone(self, rel_tol: float = 1e-4) -> bool:
        """Times non-decreasing and energies non-increasing along the front (within ``rel_tol``)."""
        t = np.array([p.flight_time_s for p in self.points])
        e = np.array([p.energy_mj for p in self.points])
        return bool(np.all(np.diff(t) >= -rel_tol * t[:-1]) and np.all(np.diff(e) <= rel_tol * e[:-1]))

    def energy_saved_pct(self, extra_time_pct: float) -> float:
        """The largest energy saving (per cent of the minimum-time energy) among the verified points
        that take at most ``extra_time_pct`` per cent more time."""
        df = self.table()
        ok = df[df["verified"] & (df["time_pct"] <= extra_time_pct + 1e-9)]
        return float(-ok["energy_pct"].min()) if len(ok) else 0.0


def front_on_route(problem, regions, path, n_set: Sequence[int], cost_indices: Sequence[float], options=None,
                   accept=None, minimum_time=None) -> tuple[ParetoPoint, ...]:
    """The front of an :class:`uamlit.trajectory.ocp.OcpProblem` on one route (regions in order and the
    guess ``path``): the minimum-time end (``minimum_time``, a trajectory, or solved here), every cost
    index > 0, and the energy end. Each point takes the first N_cr of ``n_set`` whose solve ``accept``
    approves (every converged solve if ``accept`` is None)."""
    from uamlit.trajectory.ocp import OcpOptions, solve_gcs_ocp

    base = options or OcpOptions()
    runs = [("time", float("nan"))] if minimum_time is None else []
    runs += [("cost-index", float(c)) for c in cost_indices if c > 0] + [("energy", float("nan"))]
    points = [] if minimum_time is None else [ParetoPoint("time", float("nan"), minimum_time.flight_time_s,
                                                          float(minimum_time.energy_MJ[-1]), True, True,
                                                          int(n_set[0]))]
    for objective, c in runs:
        opts = replace(base, objective=objective, cost_index_s_per_mj=0.0 if np.isnan(c) else c)
        point = ParetoPoint(objective, c, float("nan"), float("nan"), False, False)
        for n in n_set:
            res = solve_gcs_ocp(problem, regions, path, int(n), opts, label=f"{objective}:{c:g}/N{n}")
            tr = res.trajectory
            if tr is None:
                continue
            ok = bool(res.ok and (accept is None or accept(tr)))
            point = ParetoPoint(objective, c, tr.flight_time_s, float(tr.energy_MJ[-1]), ok, res.ok, int(n))
            if ok:
                break
        points.append(point)
    return tuple(points)


def pareto_front(prepared, decomposition, gcs_result, cost_indices: Sequence[float] = DEFAULT_COST_INDICES_S_PER_MJ,
                 config=None, minimum_time=None) -> ParetoFront:
    """The front of one flight (see the module docstring), verified as flown. ``minimum_time``: the
    minimum-time :class:`uamlit.pipeline.PlanResult` of the same inputs, if already planned (else it is
    planned here)."""
    from uamlit.pipeline import PlanConfig, ocp_problem, trajectory_stage

    config = config or PlanConfig()
    base = minimum_time or trajectory_stage(prepared, decomposition, gcs_result, replace(config, objective="time"))
    if base.status != "ok":
        raise ValueError(f"the minimum-time flight is not verified ({base.status_reason}): no front to sweep")
    label = base.ocp.best_label
    cand, regions, n_cr = base.chosen_candidate, base.chosen_regions, base.chosen_n_cruise
    n_set = sorted(int(n) for n in (config.n_cruise or prepared.params.transcription.n_cruise) if int(n) >= n_cr)
    points = front_on_route(ocp_problem(prepared), regions, cand.path, n_set, cost_indices, config.ocp_options(),
                            lambda tr: bool(prepared.verify(tr).passed), base.trajectory)
    return ParetoFront(points, label)
