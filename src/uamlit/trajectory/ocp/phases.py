"""The phases of the OCP (as openap-top keeps its phases apart from its ``Base``): the ascent and descent
(:func:`vertical_phase`), the cruise (:func:`cruise_phase`), the links between them
(:func:`link_phases`) and the energy state chained across them (:class:`EnergyChain`).

Each builder adds its decision variables and constraints to the :class:`~uamlit.trajectory.ocp.transcription._Nlp`
and returns a small typed record of the symbols it made (:class:`VerticalPhase`, :class:`CruisePhase`),
which the objective, the obstacles and :func:`uamlit.trajectory.ocp.assemble._assemble` read. The
variables, the constraints and their order are described in the package docstring
(:mod:`uamlit.trajectory.ocp`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from uamlit.trajectory import dynamics as dyn
from uamlit.trajectory.ocp.guess import _GUESS_POWER_W, CruiseGuess, VerticalGuess, _CruiseSpec
from uamlit.trajectory.ocp.problem import OcpOptions, OcpProblem, _calm
from uamlit.trajectory.ocp.transcription import (_block_steps_mx, _cubic_at, _hs_continuous, _hs_indices, _Nlp,
                                                 _quadratic_at, _quadrature, _quadrature_error_guard, control_hull,
                                                 points_per_interval, rate_limits, state_hull)

#: Name prefixes of the phases' decision variables (``as_h``, ``cr_east``, ``de_dur``, ...): the keys of
#: :attr:`_Nlp.layout` and of the warm-start values of :func:`uamlit.trajectory.ocp.solve._solve`.
ASCENT, CRUISE, DESCENT = "as", "cr", "de"


@dataclass(frozen=True)
class Scales:
    """The units of the scaled NLP and the limits in radians (see the package docstring)."""

    mg: float            # thrust unit, N
    th_max: float        # pitch limit, rad
    ph_max: float        # roll limit, rad
    thd_max: float       # pitch-rate limit, rad/s
    phd_max: float       # roll-rate limit, rad/s
    vw: float            # hover airspeed in the wind, m/s
    psi_w: float         # hover heading (into the wind), rad
    p_max: float         # power limit, W
    e_max: float         # energy limit, J
    vh_ref: float        # induced velocity of the hover, m/s
    t_ref: float         # time unit: the guessed flight time, s
    h_scale: float       # altitude unit, m
    L: float = 1000.0    # position unit, m

    @classmethod
    def of(cls, problem: OcpProblem, t_ref: float) -> "Scales":
        veh, lim, wind = problem.vehicle, problem.limits, problem.wind
        h0, hf, hc = problem.origin_elevation_m, problem.destination_elevation_m, problem.cruise_altitude_m
        return cls(mg=veh.weight_n, th_max=math.radians(lim.max_pitch_deg), ph_max=math.radians(lim.max_roll_deg),
                   thd_max=math.radians(lim.max_pitch_rate_degs), phd_max=math.radians(lim.max_roll_rate_degs),
                   vw=dyn.hover_airspeed(wind), psi_w=dyn.hover_heading(wind), p_max=veh.max_power_kw * 1e3,
                   e_max=veh.max_energy_mj * 1e6, vh_ref=float(dyn.hover_induced_velocity(veh.weight_n, veh)),
                   t_ref=t_ref, h_scale=max(abs(hc - h0), abs(hc - hf), 1.0))


# --------------------------------------------------------------------------------------------------
# Energy, chained across the phases
# --------------------------------------------------------------------------------------------------
@dataclass
class EnergyChain:
    """Energy as a state, E' = P (with the epigraph power), chained across the phases from E(0) = 0 and
    bounded by E_max at every point. (A single "sum of P dt <= E_max" row would be dense in all
    variables and make CasADi's Jacobian construction ~20x slower.)"""

    e_max: float
    #: The last energy point of every phase added so far.
    ends: list[ca.MX] = field(default_factory=list)
    #: The guessed energy at the end of the last phase added, J.
    guess_end: float = 0.0

    def add(self, nlp: _Nlp, scheme: str, prefix: str, P: ca.MX, dt: ca.MX, npt: int, duration_guess: float
            ) -> ca.MX:
        """The energy variable ``{prefix}_E`` of a phase of ``npt`` points, continuous with the previous
        phase's, integrating the power ``P`` over the steps ``dt``."""
        lb = np.zeros(npt)
        ub = np.full(npt, self.e_max)
        if not self.ends:
            ub[0] = 0.0
        guess = self.guess_end + np.linspace(0.0, duration_guess, npt) * _GUESS_POWER_W
        self.guess_end = float(guess[-1])
        E = nlp.var(f"{prefix}_E", npt, self.e_max, guess, lb, ub)
        if self.ends:
            nlp.eq(E[0] - self.ends[-1], self.e_max)
        nlp.eq(_quadrature(scheme, E, P, dt), self.e_max)
        self.ends.append(E[-1])
        return E

    @property
    def final(self) -> ca.MX:
        """E(t_F)."""
        return self.ends[-1]


# --------------------------------------------------------------------------------------------------
# Vertical phases (n intervals, m n + 1 points)
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class VerticalPhase:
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


def vertical_phase(nlp: _Nlp, problem: OcpProblem, options: OcpOptions, scales: Scales, energy: EnergyChain,
                   prefix: str, g: VerticalGuess, h_start: float, h_end: float, sign: float) -> VerticalPhase:
    """A vertical phase from ``h_start`` to ``h_end`` (``sign`` +1 climbing, -1 descending), hovering in the
    wind, rest to rest; its energy chained to the previous phase's."""
    lim, veh = problem.limits, problem.vehicle
    m = points_per_interval(options.scheme)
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
    nlp.eq(_quadrature(options.scheme, h, vv, dt), s.h_scale)
    nlp.eq(_quadrature(options.scheme, vv, av, dt), lim.max_vertical_speed_ms)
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
    energy.add(nlp, options.scheme, prefix, P, dt, npt, g.duration)
    return VerticalPhase(prefix, tuple(blocks), h, vv, T, th, vi, c, dur, ca.sum1(dur), dt, dt_pt, av, P)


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


def _rows_at_points(options: OcpOptions, npt: int) -> list[int]:
    """The points that carry the acceleration and power rows: all of them, or with the hull rows of
    :func:`_vertical_between_points` only the nodes (the midpoint's row would repeat the hull's where the
    control sits on its limit over an interval, and the degenerate pair stalls IPOPT)."""
    if not _hs_continuous(options):
        return list(range(npt))
    return list(range(0, npt, 2))


def _hull(u: ca.MX, i0: list[int], im: list[int], i1: list[int]) -> ca.MX:
    """The middle Bernstein coefficient ``2 u_m - (u_0 + u_1) / 2`` of every interval's control quadratic:
    the quadratic lies between its smallest and largest of (``u_0``, that, ``u_1``)."""
    return 2 * u[im] - 0.5 * (u[i0] + u[i1])


def _hull_rows(nlp: _Nlp, problem: OcpProblem, scales: Scales, name: str, hull: tuple, accel: ca.MX,
               g: VerticalGuess | CruiseGuess, im: list[int]) -> None:
    """The inequality rows at every interval's hull point ``hull`` = (thrust, pitch, horizontal and
    vertical airspeed; see :func:`_vertical_between_points`): ``T >= 0``, ``|accel| <= a_max`` and
    ``P <= P_max``, with the induced velocity and the epigraph climb power there decision variables
    ``{name}_vi``, ``{name}_c`` (as at the points; guessed from the midpoints', ``im``)."""
    T, th, vl, vv = hull
    veh, a = problem.vehicle, problem.limits.max_accel_ms2
    n = int(T.shape[0])
    nlp.constrain(T, 0.0, np.inf, scales.mg)
    nlp.constrain(accel, -a, a, a)
    vi = nlp.var(f"{name}_vi", n, scales.vh_ref, np.asarray(g.vi)[im], 0.0)
    c = nlp.var(f"{name}_c", n, scales.p_max, np.asarray(g.c)[im], 0.0)
    nlp.eq(dyn.induced_velocity_residual(vi, T, th, vl, vv, veh), scales.vh_ref**4)
    nlp.constrain(c - dyn.climb_power_w(T, th, vl, vv), 0.0, np.inf, scales.p_max)
    nlp.constrain(dyn.power_from_parts_w(T, vi, th, vl, vv, c, veh), -np.inf, scales.p_max, scales.p_max)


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


def _cruise_between_points(nlp: _Nlp, problem: OcpProblem, scales: Scales, cr: "CruisePhase", g: CruiseGuess
                           ) -> None:
    """The cruise's path constraints inside every interval. Between its points the cruise flies its
    pitch and roll on their quadratics and the thrust that keeps it level at them,
    ``T = m g / (cos(theta) cos(phi))`` (:func:`uamlit.trajectory.dynamics.level_thrust`; the NLP's
    thrust equals it at every point, where the level balance is a row), so the balance holds at every
    instant and the thrust is no quadratic of its own there. The along-track acceleration and the power
    are bounded at the controls' hull point (the level thrust of the pitch's and roll's middle Bernstein
    coefficients, with the midpoint's airspeed; see :func:`_vertical_between_points`)."""
    veh = problem.vehicle
    i0, im, i1 = _hs_indices(cr.n_points)
    ths, phs, vls = _hull(cr.th, i0, im, i1), _hull(cr.ph, i0, im, i1), cr.vl[im]
    Ts = dyn.level_thrust(ths, phs, veh)
    _hull_rows(nlp, problem, scales, f"{CRUISE}_hull", (Ts, ths, vls, 0.0),
               dyn.horizontal_acceleration(Ts, ths, phs, vls, veh), g, im)


# --------------------------------------------------------------------------------------------------
# Cruise (nc intervals, m nc + 1 points)
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CruisePhase:
    """The symbols of the cruise: its decision variables (in SI units; positions east, north in m),
    the intervals per duration block ``blocks``, per-block durations ``dur`` and their sum ``duration``,
    the steps, and the ground velocity ``ve, vn``, the along-track acceleration ``al`` and the power."""

    blocks: tuple[int, ...]
    east: ca.MX
    north: ca.MX
    psi: ca.MX
    vl: ca.MX
    T: ca.MX
    th: ca.MX
    ph: ca.MX
    vi: ca.MX
    c: ca.MX
    om: ca.MX
    dur: ca.MX
    duration: ca.MX
    dt: ca.MX
    dt_pt: ca.MX
    ve: ca.MX
    vn: ca.MX
    al: ca.MX
    P: ca.MX

    @property
    def n_points(self) -> int:
        return int(self.east.shape[0])


def _cruise_states(nlp: _Nlp, problem: OcpProblem, spec: _CruiseSpec, scales: Scales, g: CruiseGuess, npc: int
                   ) -> tuple[ca.MX, ca.MX, ca.MX, ca.MX]:
    """East, north (origin to destination), heading (into the wind at both ends; free without wind) and
    airspeed (the hover's at both ends)."""
    lim, wind, s = problem.limits, problem.wind, scales
    xy0 = spec.guess_xy
    e_lb = np.full(npc, -np.inf)
    e_ub = np.full(npc, np.inf)
    n_lb, n_ub = e_lb.copy(), e_ub.copy()
    e_lb[0] = e_ub[0] = problem.origin_xy[0]
    n_lb[0] = n_ub[0] = problem.origin_xy[1]
    e_lb[-1] = e_ub[-1] = problem.destination_xy[0]
    n_lb[-1] = n_ub[-1] = problem.destination_xy[1]
    E = nlp.var(f"{CRUISE}_east", npc, s.L, xy0[:, 0], e_lb, e_ub)
    N = nlp.var(f"{CRUISE}_north", npc, s.L, xy0[:, 1], n_lb, n_ub)
    psi_end = s.psi_w + 2 * math.pi * round((g.psi[-1] - s.psi_w) / (2 * math.pi))
    psi_lb = np.full(npc, -np.inf)
    psi_ub = np.full(npc, np.inf)
    if not _calm(wind):   # heading into the wind at both ends (free without wind)
        psi_lb[0] = psi_ub[0] = s.psi_w
        psi_lb[-1] = psi_ub[-1] = psi_end
    psi = nlp.var(f"{CRUISE}_psi", npc, 1.0, g.psi, psi_lb, psi_ub)
    vl_lb = np.zeros(npc)
    vl_ub = np.full(npc, lim.max_horizontal_speed_ms)
    vl_lb[[0, -1]] = vl_ub[[0, -1]] = s.vw
    vl = nlp.var(f"{CRUISE}_vl", npc, lim.max_horizontal_speed_ms, g.vl, vl_lb, vl_ub)
    return E, N, psi, vl


def _cruise_controls(nlp: _Nlp, options: OcpOptions, scales: Scales, g: CruiseGuess, npc: int
                     ) -> tuple[ca.MX, ca.MX, ca.MX, ca.MX, ca.MX, ca.MX]:
    """Thrust, pitch, roll (level at both ends), induced velocity, epigraph power and turn rate."""
    s = scales
    T = nlp.var(f"{CRUISE}_T", npc, s.mg, g.T, 0.0)
    th = nlp.var(f"{CRUISE}_theta", npc, s.th_max, g.theta, -s.th_max, s.th_max)
    ph_lb = np.full(npc, -s.ph_max)
    ph_ub = np.full(npc, s.ph_max)
    ph_lb[[0, -1]] = ph_ub[[0, -1]] = 0.0
    ph = nlp.var(f"{CRUISE}_phi", npc, s.ph_max, g.phi, ph_lb, ph_ub)
    vi = nlp.var(f"{CRUISE}_vi", npc, s.vh_ref, g.vi, 0.0)
    c = nlp.var(f"{CRUISE}_c", npc, s.p_max, g.c, 0.0)
    om = nlp.var(f"{CRUISE}_omega", npc, options.max_turn_rate_rads, g.omega, -options.max_turn_rate_rads,
                 options.max_turn_rate_rads)
    return T, th, ph, vi, c, om


def _cruise_durations(nlp: _Nlp, options: OcpOptions, spec: _CruiseSpec, scales: Scales
                      ) -> tuple[tuple[int, ...], ca.MX]:
    """The duration blocks and their durations: one per block (``"free"``; the end blocks' steps at most
    ``end_step_max_s``) or one for the whole cruise (``"shared"``)."""
    if options.segment_durations == "free":
        blocks = spec.block_nodes
        dur_ub = np.array([options.end_step_max_s * nb if end else np.inf
                           for nb, end in zip(blocks, spec.block_is_end)])
        return blocks, nlp.var(f"{CRUISE}_dur", len(blocks), scales.t_ref, spec.guess_block_durations, 1e-3, dur_ub)
    nc = int(sum(spec.seg_nodes))
    return (nc,), nlp.var(f"{CRUISE}_dur", 1, scales.t_ref, float(np.sum(spec.guess_dt)), 1e-3)


def cruise_phase(nlp: _Nlp, problem: OcpProblem, options: OcpOptions, scales: Scales, energy: EnergyChain,
                 spec: _CruiseSpec, g: CruiseGuess) -> CruisePhase:
    """The level cruise from origin to destination at the cruise altitude, hover to hover in the wind;
    its energy chained to the ascent's. The obstacles are added apart (:mod:`uamlit.trajectory.ocp.obstacles`)."""
    veh, wind = problem.vehicle, problem.wind
    m = points_per_interval(options.scheme)
    npc = m * int(sum(spec.seg_nodes)) + 1
    E, N, psi, vl = _cruise_states(nlp, problem, spec, scales, g, npc)
    T, th, ph, vi, c, om = _cruise_controls(nlp, options, scales, g, npc)
    blocks, dur = _cruise_durations(nlp, options, spec, scales)
    dt, dt_pt = _block_steps_mx(dur, blocks, m)
    ve, vn = dyn.planar_velocity_turned(vl, psi, wind, problem.wind_turn, E, N)
    if problem.planar_scale != 1.0:   # grid metres per metre flown at the cruise altitude
        ve, vn = ve * problem.planar_scale, vn * problem.planar_scale
    al = dyn.horizontal_acceleration(T, th, ph, vl, veh)
    P = dyn.power_from_parts_w(T, vi, th, vl, 0.0, c, veh)
    cr = CruisePhase(tuple(blocks), E, N, psi, vl, T, th, ph, vi, c, om, dur, ca.sum1(dur), dt, dt_pt, ve, vn, al, P)
    _airspeed_ratio_guard(nlp, problem, options, vl)
    _cruise_constraints(nlp, problem, options, scales, cr)
    if m == 2:
        guarded = np.repeat(~np.array(spec.block_is_end if options.segment_durations == "free" else (False,)),
                            blocks)
        _quadrature_error_guard(nlp, cr, dt, np.flatnonzero(guarded), problem, options)
    state_hull(nlp, options, vl, al, dt, 0.0, problem.limits.max_horizontal_speed_ms,
               problem.limits.max_horizontal_speed_ms)
    control_hull(nlp, options, th, scales.th_max)
    control_hull(nlp, options, ph, scales.ph_max)
    if _hs_continuous(options):
        _cruise_between_points(nlp, problem, scales, cr, g)
    energy.add(nlp, options.scheme, CRUISE, P, dt, npc, float(np.sum(spec.guess_dt)))
    return cr


def _airspeed_ratio_guard(nlp: _Nlp, problem: OcpProblem, options: OcpOptions, vl: ca.MX) -> None:
    """Mesh-accuracy guard: ``(V_l + v0)`` changes by at most the factor ``max_airspeed_ratio`` over one
    interval (``OcpOptions.max_airspeed_ratio``)."""
    rho = options.max_airspeed_ratio
    if not math.isfinite(rho):
        return
    m = points_per_interval(options.scheme)
    npc = vl.shape[0]
    v0 = options.airspeed_ratio_offset_ms
    a_, b_ = vl[0:npc - 1:m] + v0, vl[m:npc:m] + v0
    nlp.constrain(b_ - rho * a_, -np.inf, 0.0, problem.limits.max_horizontal_speed_ms)
    nlp.constrain(a_ - rho * b_, -np.inf, 0.0, problem.limits.max_horizontal_speed_ms)


def _cruise_constraints(nlp: _Nlp, problem: OcpProblem, options: OcpOptions, scales: Scales, cr: CruisePhase
                        ) -> None:
    """The cruise dynamics, the turn-rate definition ``m V_l omega = T sin(phi)``, level flight, the
    acceleration, induced-velocity, epigraph and power rows, and the pitch and roll rate limits."""
    veh, lim, s, scheme = problem.vehicle, problem.limits, scales, options.scheme
    T, th, ph, vl = cr.T, cr.th, cr.ph, cr.vl
    nlp.eq(_quadrature(scheme, cr.east, cr.ve, cr.dt), s.L)
    nlp.eq(_quadrature(scheme, cr.north, cr.vn, cr.dt), s.L)
    nlp.eq(_quadrature(scheme, cr.psi, cr.om, cr.dt), 1.0)
    nlp.eq(_quadrature(scheme, vl, cr.al, cr.dt), lim.max_horizontal_speed_ms)
    nlp.eq(veh.mass_kg * vl * cr.om - T * ca.sin(ph), s.mg * 0.1)
    nlp.eq(dyn.level_flight_residual(T, th, ph, veh), s.mg)
    rows = _rows_at_points(options, cr.n_points)
    nlp.constrain(cr.al[rows], -lim.max_accel_ms2, lim.max_accel_ms2, lim.max_accel_ms2)
    nlp.eq(dyn.induced_velocity_residual(cr.vi, T, th, vl, 0.0, veh), s.vh_ref**4)
    nlp.constrain(cr.c - dyn.climb_power_w(T, th, vl, 0.0), 0.0, np.inf, s.p_max)
    nlp.constrain(cr.P[rows], -np.inf, s.p_max, s.p_max)
    rate_limits(nlp, options, th, s.thd_max, cr.dt_pt, s.th_max)
    rate_limits(nlp, options, ph, s.phd_max, cr.dt_pt, s.ph_max)


# --------------------------------------------------------------------------------------------------
# Phase changes
# --------------------------------------------------------------------------------------------------
def link_phases(nlp: _Nlp, ascent: VerticalPhase, cruise: CruisePhase, descent: VerticalPhase, scales: Scales
                ) -> None:
    """Phase changes: the states are continuous by the boundary values of the phases, and so are the
    thrust and the pitch: a rotor's thrust cannot jump, and the trajectory has one value of each control
    at each instant (the re-simulation flies exactly what the phases solved). Continuity also makes the
    model agree with the lower bound (:mod:`uamlit.trajectory.bounds`): at the top of the climb the
    vehicle hovers (``dV_v/dt = 0``, so ``T cos(theta) = m g``) in the wind (``T sin(theta) = D``), so the
    cruise starts at the hover pitch ``theta_w``. With the thrust free to jump, a braking climb could end
    at ``tan(theta) = k W^2 / (m (g - a_max))``, about 3.4 ``theta_w``, and start the cruise with a pitch
    the bound does not allow (a flight in a 20 m/s head wind then beat the bound by 0.05 s)."""
    for a_, b_ in ((ascent.th[-1], cruise.th[0]), (cruise.th[-1], descent.th[0])):
        nlp.eq(a_ - b_, scales.th_max)
    for a_, b_ in ((ascent.T[-1], cruise.T[0]), (cruise.T[-1], descent.T[0])):
        nlp.eq(a_ - b_, scales.mg)
