"""The level cruise of the paper (:class:`CruisePhase`): from origin to destination at the cruise altitude,
hover to hover in the wind, its layout (segments and duration blocks) given by a
:class:`~uamlit.trajectory.ocp.guess._CruiseSpec`; with its mesh-accuracy guards (the airspeed ratio,
the quadrature error guard) and its rows between the points. See the package docstring
(:mod:`uamlit.trajectory.ocp`) for the variables and constraints and :mod:`uamlit.trajectory.ocp.phases`
for the protocol. The obstacles are a :class:`~uamlit.trajectory.ocp.phases.Constraint` of their own
(:mod:`uamlit.trajectory.ocp.obstacles`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from uamlit.trajectory import dynamics as dyn
from uamlit.trajectory.ocp.guess import CruiseGuess, _CruiseSpec, _guess_controls_cruise
from uamlit.trajectory.ocp.phases import CRUISE, BuildContext, Phase, PhaseColumns, Scales, _hull, _hull_rows, _rows_at_points
from uamlit.trajectory.ocp.problem import OcpOptions, OcpProblem, _calm
from uamlit.trajectory.ocp.transcription import (_BOOLE_S, _BOOLE_W, _block_steps_mx, _cubic_at, _hs_continuous,
                                                 _hs_indices, _Nlp, _quadratic_at, _quadrature, block_steps,
                                                 control_hull, points_per_interval, rate_limits, state_hull)


# --------------------------------------------------------------------------------------------------
# Cruise (nc intervals, m nc + 1 points)
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CruiseSymbols:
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

    prefix: str = CRUISE

    @property
    def controls(self) -> dict[str, ca.MX]:
        return {"T": self.T, "theta": self.th, "phi": self.ph}

    @property
    def n_points(self) -> int:
        return int(self.east.shape[0])


@dataclass(frozen=True)
class CruisePhase(Phase):
    """The level cruise laid out by ``spec`` (its segments, duration blocks and guessed positions)."""

    spec: _CruiseSpec
    name: str = "cruise"

    def guess(self, problem: OcpProblem, options: OcpOptions) -> CruiseGuess:
        return _guess_controls_cruise(self.spec.guess_xy, self.spec.guess_dt, problem, options)

    def build(self, ctx: BuildContext, g: CruiseGuess) -> CruiseSymbols:
        """The cruise's variables, dynamics, path constraints, guards and energy, chained to the previous
        phase's."""
        nlp, problem, options, scales, energy = ctx.nlp, ctx.problem, ctx.options, ctx.scales, ctx.energy
        spec = self.spec
        veh, wind = problem.vehicle, problem.wind
        m = points_per_interval(options.transcription.scheme)
        npc = m * int(sum(spec.seg_nodes)) + 1
        east, north, psi, vl = _cruise_states(nlp, problem, spec, scales, g, npc)
        T, th, ph, vi, c, om = _cruise_controls(nlp, options, scales, g, npc)
        blocks, dur = _cruise_durations(nlp, options, spec, scales)
        dt, dt_pt = _block_steps_mx(dur, blocks, m)
        ve, vn = dyn.planar_velocity_turned(vl, psi, wind, problem.wind_turn, east, north)
        if problem.planar_scale != 1.0:   # grid metres per metre flown at the cruise altitude
            ve, vn = ve * problem.planar_scale, vn * problem.planar_scale
        al = dyn.horizontal_acceleration(T, th, ph, vl, veh)
        P = dyn.power_from_parts_w(T, vi, th, vl, 0.0, c, veh)
        cr = CruiseSymbols(tuple(blocks), east, north, psi, vl, T, th, ph, vi, c, om, dur, ca.sum1(dur), dt, dt_pt, ve, vn, al, P)
        _airspeed_ratio_guard(nlp, problem, options, vl)
        _cruise_constraints(nlp, problem, options, scales, cr)
        if m == 2:
            guarded = np.repeat(~np.array(spec.block_is_end if options.transcription.segment_durations == "free" else (False,)),
                                blocks)
            _quadrature_error_guard(nlp, cr, dt, np.flatnonzero(guarded), problem, options)
        state_hull(nlp, options, vl, al, dt, 0.0, problem.limits.max_horizontal_speed_ms,
                   problem.limits.max_horizontal_speed_ms)
        control_hull(nlp, options, th, scales.th_max)
        control_hull(nlp, options, ph, scales.ph_max)
        if _hs_continuous(options):
            _cruise_between_points(nlp, problem, scales, cr, g)
        energy.add(nlp, options.transcription.scheme, CRUISE, P, dt, npc, g.duration)
        return cr

    def columns(self, sym: CruiseSymbols, value: Callable[[ca.MX], NDArray[np.float64]], problem: OcpProblem,
                options: OcpOptions) -> PhaseColumns:
        wind = problem.wind
        n = sym.n_points
        return PhaseColumns(block_steps(value(sym.dur), sym.blocks, points_per_interval(options.transcription.scheme)),
                            np.full(n, problem.cruise_altitude_m), np.zeros(n), value(sym.east), value(sym.north),
                            value(sym.psi), value(sym.vl), np.full(n, wind.east_ms), np.full(n, wind.north_ms),
                            value(sym.T), value(sym.th), value(sym.ph))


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
    east = nlp.var(f"{CRUISE}_east", npc, s.L, xy0[:, 0], e_lb, e_ub)
    north = nlp.var(f"{CRUISE}_north", npc, s.L, xy0[:, 1], n_lb, n_ub)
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
    return east, north, psi, vl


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
    om = nlp.var(f"{CRUISE}_omega", npc, options.guards.max_turn_rate_rads, g.omega, -options.guards.max_turn_rate_rads,
                 options.guards.max_turn_rate_rads)
    return T, th, ph, vi, c, om


def _cruise_durations(nlp: _Nlp, options: OcpOptions, spec: _CruiseSpec, scales: Scales
                      ) -> tuple[tuple[int, ...], ca.MX]:
    """The duration blocks and their durations: one per block (``"free"``; the end blocks' steps at most
    ``end_step_max_s``) or one for the whole cruise (``"shared"``)."""
    if options.transcription.segment_durations == "free":
        blocks = spec.block_nodes
        dur_ub = np.array([options.transcription.end_step_max_s * nb if end else np.inf
                           for nb, end in zip(blocks, spec.block_is_end)])
        return blocks, nlp.var(f"{CRUISE}_dur", len(blocks), scales.t_ref, spec.guess_block_durations, 1e-3, dur_ub)
    nc = int(sum(spec.seg_nodes))
    return (nc,), nlp.var(f"{CRUISE}_dur", 1, scales.t_ref, float(np.sum(spec.guess_dt)), 1e-3)


def _airspeed_ratio_guard(nlp: _Nlp, problem: OcpProblem, options: OcpOptions, vl: ca.MX) -> None:
    """Mesh-accuracy guard: ``(V_l + v0)`` changes by at most the factor ``max_airspeed_ratio`` over one
    interval (``GuardOptions.max_airspeed_ratio``)."""
    rho = options.guards.max_airspeed_ratio
    if not math.isfinite(rho):
        return
    m = points_per_interval(options.transcription.scheme)
    npc = vl.shape[0]
    v0 = options.guards.airspeed_ratio_offset_ms
    a_, b_ = vl[0:npc - 1:m] + v0, vl[m:npc:m] + v0
    nlp.constrain(b_ - rho * a_, -np.inf, 0.0, problem.limits.max_horizontal_speed_ms)
    nlp.constrain(a_ - rho * b_, -np.inf, 0.0, problem.limits.max_horizontal_speed_ms)


def _cruise_constraints(nlp: _Nlp, problem: OcpProblem, options: OcpOptions, scales: Scales, cr: CruiseSymbols
                        ) -> None:
    """The cruise dynamics, the turn-rate definition ``m V_l omega = T sin(phi)``, level flight, the
    acceleration, induced-velocity, epigraph and power rows, and the pitch and roll rate limits."""
    veh, lim, s, scheme = problem.vehicle, problem.limits, scales, options.transcription.scheme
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


def _cruise_between_points(nlp: _Nlp, problem: OcpProblem, scales: Scales, cr: CruiseSymbols, g: CruiseGuess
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


def _quadrature_error_guard(nlp: _Nlp, c: CruiseSymbols, dt: ca.MX, intervals: NDArray[np.int64],
                            problem: OcpProblem, options: OcpOptions) -> None:
    """Hermite-Simpson mesh-accuracy guard on the cruise ``intervals``: Simpson's rule (the
    transcription's increment of heading, position and (when the objective weighs energy) energy over
    an interval) must agree with Boole's five-point rule within ``heading_error_tol_rad``,
    ``position_error_tol_m`` and ``energy_error_tol_j``.

    Boole's two extra points, at 1/4 and 3/4 of the interval, take the pitch and roll on their quadratics
    and the level thrust there (what the re-simulation flies), the airspeed and the heading on their
    Hermite cubics and the induced velocity on its quadratic, and evaluate the turn rate
    ``T sin(phi) / (m V_l)``, the ground velocity and the power there. Simpson's rule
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
    vehicle, wind = problem.vehicle, problem.wind

    def power(v: ca.MX, th: ca.MX, ph: ca.MX, vi: ca.MX) -> ca.MX:
        """The power at the level thrust, the climb term's ``max(., 0)`` smoothed (by at most 50 W, the
        same at all five points, so that the rules' difference does not see it)."""
        thrust = dyn.level_thrust(th, ph, vehicle)
        climb = dyn.climb_power_w(thrust, th, v, 0.0)
        return dyn.power_from_parts_w(thrust, vi, th, v, 0.0, 0.5 * (climb + ca.sqrt(climb**2 + 1e4)), vehicle)

    def at(s: float) -> tuple[tuple[ca.MX, ...], tuple[ca.MX, ...]]:
        """At fraction ``s`` of every interval: (V_l, theta, phi, v_i), and the rates (omega, east',
        north'); the variables at the points, the interpolants between them."""
        if s in (0.0, 0.5, 1.0):
            i = {0.0: i0, 0.5: im, 1.0: i1}[s]
            return (c.vl[i], c.th[i], c.ph[i], c.vi[i]), (c.om[i], c.ve[i], c.vn[i])
        v = _cubic_at(c.vl, c.al, h, i0, i1, s)
        psi = _cubic_at(c.psi, c.om, h, i0, i1, s)
        th, ph = _quadratic_at(c.th, i0, im, i1, s), _quadratic_at(c.ph, i0, im, i1, s)
        omega = dyn.level_thrust(th, ph, vehicle) * ca.sin(ph) / (vehicle.mass_kg * ca.fmax(v, 1.0))
        return (v, th, ph, _quadratic_at(c.vi, i0, im, i1, s)), (omega, *dyn.planar_velocity(v, psi, wind))

    points = [at(s) for s in _BOOLE_S]
    r = [rates for _, rates in points]
    checks = [(k, tol) for k, tol in ((0, options.guards.heading_error_tol_rad), (1, options.guards.position_error_tol_m),
                                      (2, options.guards.position_error_tol_m)) if math.isfinite(tol)]
    if options.weighs_energy or options.guards.midpoint_guard_always:
        if math.isfinite(options.guards.midpoint_error_tol_m):   # the Hermite midpoint's error, along and across the path
            tol = options.guards.midpoint_error_tol_m
            for acc in (c.al, c.vl * c.om):
                nlp.constrain(h**2 * (acc[i0] - 2 * acc[im] + acc[i1]) / 96, -tol, tol, tol)
    if options.weighs_energy:
        if math.isfinite(options.guards.energy_error_tol_j):     # the energy increment (the power is built only here)
            r = [ri + (power(*state),) for ri, (state, _) in zip(r, points)]
            checks.append((3, options.guards.energy_error_tol_j))
    for k, tol in checks:
        simpson = h * (r[0][k] + 4 * r[2][k] + r[4][k]) / 6
        boole = h * sum(w * ri[k] for w, ri in zip(_BOOLE_W, r))
        nlp.constrain(boole - simpson, -tol, tol, tol)
