r"""The convex relaxation of the shortest path through the graph (:func:`solve_relaxation`, Eqs. 19-26
relaxed), one conic program solved with CVXPY and Clarabel.

Every edge ``e = (u, v)`` carries a flow :math:`y_e \in [0, 1]` (Eq. 26 relaxed), a time
:math:`\beta_e \ge 0` and the perspective points :math:`z_e = y_e x_e`, :math:`z'_e = y_e x'_e`
(Eq. 19). :math:`x_e` is the point where the path *enters* region ``u`` and :math:`x'_e` where it
enters region ``v``; the straight piece :math:`x_e \to x'_e` is flown inside :math:`P_u`:

.. math::
   \min \sum_e \beta_e \quad\text{(Eq. 20)}\quad\text{s.t.}\quad
   \begin{cases}
   \|z'_e - z_e - W\beta_e\| \le V\beta_e & \text{(cost, ``exact``; or Eq. 21: } V_{g,e}\beta_e \ge \|z'_e - z_e\|)\\
   \sum_{e\in\mathrm{out}(s)} y_e = 1,\ \sum_{e\in\mathrm{in}(t)} y_e = 1 & \text{(Eq. 22)}\\
   \sum_{\mathrm{out}(v)} y_e = \sum_{\mathrm{in}(v)} y_e \le 1 & \text{(Eqs. 23, 24)}\\
   \sum_{\mathrm{out}(v)} z_e = \sum_{\mathrm{in}(v)} z'_e & \text{(Eq. 25)}\\
   A_u z_e \le b_u y_e,\ A_u z'_e \le b_u y_e,\ A_v z'_e \le b_v y_e & \text{(Eq. 26, strengthened)}\\
   z_e = z'_e = p_0 y_e \text{ on } s\to i,\quad z'_e = p_J y_e \text{ on } i \to t. &
   \end{cases}

The extra membership :math:`A_u z'_e \le b_u y_e` puts the transition point in :math:`P_u \cap P_v`:
with Eq. 26 alone the piece :math:`x_e \to x'_e` joins a point of :math:`P_u` to a point of
:math:`P_v` and may cut through an obstacle between them; with it, both end points lie in :math:`P_u`
and, by convexity, the whole piece does. For a 0/1 flow this is exactly "the path visits the regions of
the sequence in order and every straight piece lies in one region".

Every family is *one* CVXPY constraint on stacked variables (``y``, ``beta`` of length ``m`` and the
flattened points of length ``2m``) with sparse coefficient matrices: the :math:`A_i` blocks of all edges
are stacked into one sparse matrix. The problem is solved with Clarabel.

``cost_model="exact"`` (default) uses the wind cone; ``"constant"`` is the paper's Eq. 21 with the
constant per-edge :math:`V_{g,e}`. The exact model is the default because (i) it is the true minimum
time of every piece, so the relaxation value is a *lower bound* on the time of every candidate (the
tightness ratio is meaningful), (ii) it does not depend on an arbitrary edge direction, and (iii) it
is no dearer (one 3-dimensional cone per edge either way; measured faster, below).

For conditioning, the conic programs work in a shifted and scaled frame: coordinates relative to the
start-goal midpoint in km, times in units of (1 km) / V, so that the airspeed is 1 (raw EPSG:32118
coordinates, ~3e5 m, made Clarabel stop at inaccurate solutions whose value exceeded the best
candidate's time).

Cost model, measured (wind 1.6 E, 4.9 N m/s, 100 walks): relaxation / best time 0.995 (origin 3) and
0.999 (origin 2) with the exact cone, 0.866 and 0.880 with the constant V_g,e (whose value is not a
bound); best candidates within 0.03 % of each other; relaxation solve 0.2-0.35 s exact vs 0.35-0.5 s
constant.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from uamlit.planning.graph import GcsGraph
from uamlit.planning.options import CostModel, GcsOptions
from uamlit.planning.sparse import _UNIT_M, _point_selector, _selector, _Stacked

__all__ = ["Relaxation", "solve_relaxation"]


@dataclass(frozen=True, eq=False)
class Relaxation:
    """Solution of the convex relaxation (Eqs. 19-25, y in [0, 1])."""

    value_s: float
    status: str
    #: Flow y_e per edge of ``GcsGraph.edges``.
    flow: NDArray[np.float64]
    #: Relaxed time beta_e per edge, s.
    beta_s: NDArray[np.float64]
    #: Transition points x'_e = z'_e / y_e (NaN where y_e <= flow_tol), (m, 2).
    head_points: NDArray[np.float64]
    cost_model: CostModel
    solve_time_s: float
    n_variables: int
    n_constraint_rows: int



def solve_relaxation(graph: GcsGraph, options: GcsOptions | None = None) -> Relaxation:
    """Solve the convex relaxation of the shortest-path program (module docstring) with Clarabel."""
    options = options or GcsOptions()
    n, m = graph.n_regions, len(graph.edges)
    tail, head = graph.edges[:, 0], graph.edges[:, 1]
    is_src = tail == n
    is_snk = head == n + 1
    inner = ~is_src & ~is_snk
    V = graph.max_airspeed_ms
    w = np.asarray(graph.wind) / V                      # scaled: airspeed 1
    origin = 0.5 * (graph.start + graph.goal)
    tau = _UNIT_M / V                                   # time unit, s
    st = _Stacked.of(graph.regions, origin, _UNIT_M)
    p0 = (graph.start - origin) / _UNIT_M
    pJ = (graph.goal - origin) / _UNIT_M
    all_e = np.arange(m)

    y = cp.Variable(m, name="y")
    beta = cp.Variable(m, name="beta")
    z = cp.Variable(2 * m, name="z")        # tail points z_e, flattened
    zp = cp.Variable(2 * m, name="zp")      # head points z'_e, flattened

    cons: list[cp.Constraint] = [y >= 0, y <= 1]
    # Membership (Eq. 26 + transition point in both regions).
    e_tail = all_e[~is_src]
    M1, B1 = st.membership(tail[e_tail], m, e_tail)
    e_in = all_e[inner]
    M2, B2 = st.membership(np.concatenate([head[e_in], tail[e_in]]), m, np.concatenate([e_in, e_in]))
    cons += [M1 @ z <= B1 @ y, M2 @ zp <= B2 @ y]
    # Fixed end points of source and sink edges.
    e_s, e_t = all_e[is_src], all_e[is_snk]
    Ps, Pt = _point_selector(e_s, m), _point_selector(e_t, m)
    Ss, St = _selector(e_s, m), _selector(e_t, m)
    cons += [Ps @ z == sp.kron(Ss, p0.reshape(2, 1), format="csr") @ y,
             Ps @ zp == sp.kron(Ss, p0.reshape(2, 1), format="csr") @ y,
             Pt @ zp == sp.kron(St, pJ.reshape(2, 1), format="csr") @ y]
    # Flow (Eqs. 22-24) and continuity (Eq. 25) on region vertices.
    out_m = sp.csr_matrix((np.ones((~is_src).sum()), (tail[~is_src], e_tail)), shape=(n, m))
    in_m = sp.csr_matrix((np.ones((~is_snk).sum()), (head[~is_snk], all_e[~is_snk])), shape=(n, m))
    cons += [cp.sum(y[e_s]) == 1, cp.sum(y[e_t]) == 1, out_m @ y == in_m @ y, out_m @ y <= 1]
    I2 = sp.identity(2, format="csr")
    cons += [sp.kron(out_m, I2, format="csr") @ z == sp.kron(in_m, I2, format="csr") @ zp]
    # Cost.
    delta = cp.reshape(zp - z, (m, 2), order="C")
    if options.cost_model == "exact":
        air = delta - cp.reshape(sp.kron(sp.identity(m, format="csr"), w.reshape(2, 1), format="csr") @ beta,
                                 (m, 2), order="C")
        cons += [cp.SOC(beta, air, axis=1)]
    else:
        cons += [cp.SOC(cp.multiply(graph.ground_speed_ms / V, beta), delta, axis=1)]
    prob = cp.Problem(cp.Minimize(cp.sum(beta)), cons)
    t0 = time.perf_counter()
    prob.solve(solver=options.solver)
    solve_time = time.perf_counter() - t0
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise RuntimeError(f"GCS relaxation failed: {prob.status}")
    yv = np.clip(np.asarray(y.value, float), 0.0, 1.0)
    zpv = np.asarray(zp.value, float).reshape(m, 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        heads = np.where((yv > options.flow_tol)[:, None], origin + _UNIT_M * zpv / yv[:, None], np.nan)
    n_rows = sum(int(np.prod(c.shape)) if c.shape else 1 for c in cons)
    return Relaxation(tau * float(prob.value), str(prob.status), yv, tau * np.asarray(beta.value, float), heads,
                      options.cost_model, solve_time, 4 * m + 2 * m, n_rows)
