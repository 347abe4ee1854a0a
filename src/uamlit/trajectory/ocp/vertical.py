"""The vertical phases of the paper: the ascent and the descent (:class:`VerticalPhase`), rest to rest,
hovering in the wind (of each altitude, with a wind profile); see the package docstring
(:mod:`uamlit.trajectory.ocp`) for their variables and constraints and :mod:`uamlit.trajectory.ocp.phases`
for the protocol.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from uamlit.trajectory import dynamics as dyn
from uamlit.trajectory.ocp.guess import VerticalGuess, _vertical_guess
from uamlit.trajectory.ocp.phases import (ASCENT, DESCENT, BuildContext, Phase, PhaseColumns, Scales, _hull,
                                          _hull_rows, _rows_at_points)
from uamlit.trajectory.ocp.problem import OcpOptions, OcpProblem
from uamlit.trajectory.ocp.transcription import (_block_steps_mx, _cubic_at, _hs_continuous, _hs_indices, _Nlp,
                                                 _quadratic_at, _quadrature, block_steps, control_hull,
                                                 points_per_interval, rate_limits, state_hull)


@dataclass(frozen=True)
class VerticalSymbols:
    """The symbols of an ascent or descent: its decision variables (in SI units), per-block durations
    ``dur`` and their sum ``duration``, the steps, and the vertical acceleration and power."""

    prefix: str
    blocks: tuple[int, ...]
    h: ca.MX
    vv: ca.MX
    T: ca.MX
    th: ca.MX
    vi: ca.MX
    c: ca.MX
    dur: ca.MX
    duration: ca.MX
    dt: ca.MX
    dt_pt: ca.MX
    av: ca.MX
    P: ca.MX

    @property
    def controls(self) -> dict[str, ca.MX]:
        return {"T": self.T, "theta": self.th}


@dataclass(frozen=True)
class VerticalPhase(Phase):
    """A vertical phase from ``h_start_m`` to ``h_end_m`` at the fixed position ``xy`` (``sign`` +1
    climbing, -1 descending) in ``n_intervals`` equal intervals plus the end refinement, hovering in the
    wind, rest to rest; its energy chained to the previous phase's."""

    name: str
    prefix: str
    h_start_m: float
    h_end_m: float
    n_intervals: int
    xy: tuple[float, float]
    sign: float

    @classmethod
    def ascent(cls, problem: OcpProblem) -> "VerticalPhase":
        """From the origin's elevation to the cruise altitude, at the origin."""
        return cls("ascent", ASCENT, problem.origin_elevation_m, problem.cruise_altitude_m,
                   problem.transcription.n_ascent, tuple(problem.origin_xy), +1.0)

    @classmethod
    def descent(cls, problem: OcpProblem) -> "VerticalPhase":
        """From the cruise altitude to the destination's elevation, at the destination."""
        return cls("descent", DESCENT, problem.cruise_altitude_m, problem.destination_elevation_m,
                   problem.transcription.n_descent, tuple(problem.destination_xy), -1.0)

    def guess(self, problem: OcpProblem, options: OcpOptions) -> VerticalGuess:
        return _vertical_guess(self.h_start_m, self.h_end_m, self.n_intervals, problem, options)

    def build(self, ctx: BuildContext, g: VerticalGuess) -> VerticalSymbols:
        nlp, problem, options, scales, energy = ctx.nlp, ctx.problem, ctx.options, ctx.scales, ctx.energy
        prefix, h_start, h_end, sign = self.prefix, self.h_start_m, self.h_end_m, self.sign
        lim, veh = problem.limits, problem.vehicle
        m = points_per_interval(options.transcription.scheme)
        s = scales
        blocks = g.blocks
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
        h = nlp.var(f"{prefix}_h", npt, s.h_scale, g.h, h_lb, h_ub)
        vv = nlp.var(f"{prefix}_vv", npt, lim.max_vertical_speed_ms, g.vv, vv_lbv, vv_ubv)
        T = nlp.var(f"{prefix}_T", npt, s.mg, g.T, 0.0)
        th = nlp.var(f"{prefix}_theta", npt, s.th_max, g.theta, -s.th_max, s.th_max)
        vi = nlp.var(f"{prefix}_vi", npt, s.vh_ref, g.vi, 0.0)
        c = nlp.var(f"{prefix}_c", npt, s.p_max, g.c, 0.0)
        dur = nlp.var(f"{prefix}_dur", len(blocks), s.t_ref, g.block_durations, 1e-2 * np.asarray(blocks, float))
        dt, dt_pt = _block_steps_mx(dur, blocks, m)
        vl = problem.vertical_airspeed_ms(h)   # hover in the wind of each altitude
        av = dyn.vertical_acceleration(T, th, vl, vv, veh)
        nlp.eq(_quadrature(options.transcription.scheme, h, vv, dt), s.h_scale)
        nlp.eq(_quadrature(options.transcription.scheme, vv, av, dt), lim.max_vertical_speed_ms)
        nlp.eq(dyn.hover_balance_residual(T, th, vl, vv, veh), 100.0)
        rows = _rows_at_points(options, npt)
        nlp.constrain(av[rows], -lim.max_accel_ms2, lim.max_accel_ms2, lim.max_accel_ms2)
        nlp.eq(dyn.induced_velocity_residual(vi, T, th, vl, vv, veh), s.vh_ref**4)
        nlp.constrain(c - dyn.climb_power_w(T, th, vl, vv), 0.0, np.inf, s.p_max)
        P = dyn.power_from_parts_w(T, vi, th, vl, vv, c, veh)
        nlp.constrain(P[rows], -np.inf, s.p_max, s.p_max)
        rate_limits(nlp, options, th, s.thd_max, dt_pt, s.th_max)
        state_hull(nlp, options, vv, av, dt, vv_lb, vv_ub, lim.max_vertical_speed_ms)
        control_hull(nlp, options, th, s.th_max)
        if _hs_continuous(options):
            _vertical_between_points(nlp, problem, scales, prefix, (h, vv, T, th, av, dt), g)
        energy.add(nlp, options.transcription.scheme, prefix, P, dt, npt, g.duration)
        return VerticalSymbols(prefix, tuple(blocks), h, vv, T, th, vi, c, dur, ca.sum1(dur), dt, dt_pt, av, P)

    def columns(self, sym: VerticalSymbols, value: Callable[[ca.MX], NDArray[np.float64]], problem: OcpProblem,
                options: OcpOptions) -> PhaseColumns:
        """Hovering at ``xy``: the airspeed and the wind of each altitude (with a profile), the heading
        into that wind, or the linked phase's where the air is calm (always without a profile)."""
        wind = problem.wind
        alt = value(sym.h)
        n = alt.size
        if problem.wind_profile is None:
            vl, we, wn = np.full(n, dyn.hover_airspeed(wind)), np.full(n, wind.east_ms), np.full(n, wind.north_ms)
            psi = np.full(n, np.nan)
        else:
            winds = [problem.wind_profile.at(float(h)) for h in alt]
            vl = np.asarray(problem.vertical_airspeed_ms(alt), float)
            we, wn = np.array([w.east_ms for w in winds]), np.array([w.north_ms for w in winds])
            psi = np.where(vl > dyn.CALM_WIND_MS, [dyn.hover_heading(w) for w in winds], np.nan)
        return PhaseColumns(block_steps(value(sym.dur), sym.blocks, points_per_interval(options.transcription.scheme)), alt,
                            value(sym.vv), np.full(n, self.xy[0]), np.full(n, self.xy[1]), psi, vl, we, wn,
                            value(sym.T), value(sym.th), np.zeros(n))


# --------------------------------------------------------------------------------------------------
# Path constraints between the points (Hermite-Simpson with continuous_bounds)
# --------------------------------------------------------------------------------------------------
#: The vertical phases' horizontal balance ``T sin(theta) = D cos(gamma)`` holds within this at the
#: quarter points where the hover's drag is large (:data:`HOVER_BAND_DRAG_N`), N (verification allows
#: 5 N at every instant, :class:`uamlit.trajectory.verify.VerifyOptions`). (The cruise needs no such
#: band: between its points it flies the level thrust of its pitch and roll, see
#: :func:`_cruise_between_points`. A band on its level balance, 2 N at the quarter points, was
#: degenerate with the balance at the points and the rate and hull rows of a roll reversal: IPOPT's
#: iterations then cost up to 0.7 s instead of 0.04 s, Table III's origin 4 at 220 m took 100 s
#: instead of 5 s.)
BAND_N = 2.0
#: The NLP scale of those band rows, N: with the band's own 2 N IPOPT failed in its step computation on a
#: free grid without end blocks (tests/test_ocp.py), with m g it needed twice the time per iteration.
BAND_SCALE_N = 10.0


#: The hover's horizontal drag above which the vertical phases keep their horizontal balance
#: ``T sin(theta) = D cos(gamma)`` within :data:`BAND_N` at the quarter points, N. The pitch's
#: quadratic cannot follow ``D / T`` through the thrust ramps, and the error grows with the drag: 1.5 N
#: between the points in the paper's 5.15 m/s wind (19.5 N of drag), 12.7 N in a 20 m/s wind (294 N).
#: Below this drag (|W| < 5.8 m/s) the balance holds within half its 5 N tolerance without the rows,
#: which cost IPOPT up to 5 times the time (Table III origin 3 at 136 m: 43 s instead of 6 s with
#: their scale at 2 N); with a wind profile the largest drag over the phases' altitudes decides.
HOVER_BAND_DRAG_N = 25.0


def _hover_band(problem: OcpProblem) -> bool:
    """Whether the vertical phases keep their horizontal balance at the quarter points too: where the
    hover's drag exceeds :data:`HOVER_BAND_DRAG_N` at some altitude of the vertical phases (a wind
    profile sampled at 200 heights; the band's rows only add constraints, and verification checks the
    balance at every instant either way)."""
    lo = min(problem.origin_elevation_m, problem.destination_elevation_m)
    speeds = np.atleast_1d(np.asarray(problem.vertical_airspeed_ms(np.linspace(lo, problem.cruise_altitude_m, 200)),
                                      float))
    return float(np.max(dyn.drag_horizontal(speeds, 0.0, problem.vehicle))) > HOVER_BAND_DRAG_N


def _vertical_between_points(nlp: _Nlp, problem: OcpProblem, scales: Scales, prefix: str, sym: tuple,
                             g: VerticalGuess) -> None:
    """The vertical phase's inequality path constraints (thrust, vertical acceleration, power) inside
    every interval, at the controls' hull point (the middle Bernstein coefficients of the thrust's and
    the pitch's quadratics, with the midpoint's states): the thrust's quadratic lies between its node
    values and that coefficient, and the acceleration and the power increase with the thrust, so their
    bounds then hold on the whole interval up to the change of the states over it (small: these are the
    short end intervals). The thrust has no rate limit, so the ramps of the climb and the flare are
    bang-bang within short intervals, where a quadratic through three points on a limit bulges past it
    between them: on Table III's origin 3 at 136 m by 0.87 m/s^2 of vertical acceleration and 27 kW of
    power (+5.5 %) before these rows."""
    h, vv, T, th, av, dt = sym
    veh = problem.vehicle
    i0, im, i1 = _hs_indices(int(T.shape[0]))

    def hover_balance(frac: float) -> ca.MX:
        Tq, thq = _quadratic_at(T, i0, im, i1, frac), _quadratic_at(th, i0, im, i1, frac)
        hq, vvq = _cubic_at(h, vv, dt, i0, i1, frac), _cubic_at(vv, av, dt, i0, i1, frac)
        return dyn.hover_balance_residual(Tq, thq, problem.vertical_airspeed_ms(hq), vvq, veh)

    for frac in (0.25, 0.75) if _hover_band(problem) else ():
        nlp.constrain(hover_balance(frac), -BAND_N, BAND_N, BAND_SCALE_N)
    Ts, ths, vvs = _hull(T, i0, im, i1), _hull(th, i0, im, i1), vv[im]
    vls = problem.vertical_airspeed_ms(h[im])
    _hull_rows(nlp, problem, scales, f"{prefix}_hull", (Ts, ths, vls, vvs),
               dyn.vertical_acceleration(Ts, ths, vls, vvs, veh), g, im)


