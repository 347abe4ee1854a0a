"""The initial guess of the OCP (see the package docstring, :mod:`uamlit.trajectory.ocp`): the candidate's
waypoint polyline time-parametrised from hover to hover (:func:`time_parametrise`), the cruise layout
(:class:`_CruiseSpec`: intervals per segment and per duration block, the guessed positions and steps),
the cruise states and controls that follow from finite differences (:class:`CruiseGuess`) and the
vertical phases' ramps (:class:`VerticalGuess`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uamlit.decomposition.regions import Region
from uamlit.params import G_MS2, Wind
from uamlit.trajectory import dynamics as dyn
from uamlit.trajectory.ocp.problem import OcpOptions, OcpProblem, _calm
from uamlit.trajectory.ocp.transcription import block_steps, points_per_interval, vertical_blocks

#: Average battery power assumed by the initial guess of the energy state, W.
_GUESS_POWER_W = 250e3


# --------------------------------------------------------------------------------------------------
# Initial guess: time-parametrised polyline
# --------------------------------------------------------------------------------------------------
def ground_speed_along(direction: ArrayLike, airspeed_ms: float, wind: Wind) -> float:
    """Ground speed along unit ``direction`` when flying at ``airspeed_ms`` in the wind:
    ``V_g = W.u + sqrt(V^2 - (W x u)^2)``, i.e. Eq. 18, :func:`uamlit.planning.gcs.ground_speed` (which
    raises ``ValueError`` unless ``V > |W|``)."""
    # imported here: the planner's module brings cvxpy, which the OCP does not need otherwise (+1.5 s)
    from uamlit.planning.gcs import ground_speed

    return float(ground_speed(np.asarray(direction, float), wind.vector, airspeed_ms))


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
    """The cruise layout and guess along ``path``: ``n_cruise`` intervals allocated to its pieces
    (``options.transcription.node_allocation``), the end blocks, and the guessed position of every point."""
    lim = problem.limits
    v_air = options.guess.speed_fraction * lim.max_horizontal_speed_ms
    prof = time_parametrise(path, v_air, options.guess.accel_ms2, problem.wind)
    n_seg = len(path) - 1
    t_knots = prof.t_of_s(prof.s_knots)
    seg_t = np.diff(t_knots)
    if options.transcription.node_allocation == "equal":
        seg_nodes = _allocate(n_cruise, np.ones(n_seg))
    elif options.transcription.node_allocation == "time":
        seg_nodes = _allocate(n_cruise, seg_t)
    else:
        raise ValueError(f"unknown node allocation {options.transcription.node_allocation!r}")
    m = points_per_interval(options.transcription.scheme)
    hs = None
    if regions is not None:
        if len(regions) != n_seg:
            raise ValueError(f"{len(regions)} regions but the guess path has {n_seg} pieces")
        hs = tuple((np.asarray(r.A, float), np.asarray(r.b, float)) for r in regions)
    # Duration blocks. With free durations and end refinement, ``e`` extra intervals open the first
    # segment and close the last (on top of N_cr), each end block with its own duration.
    e = max(int(options.transcription.end_refinement), 0) if options.transcription.segment_durations == "free" else 0
    seg_nodes = list(seg_nodes)
    if e:
        seg_nodes[0] += e
        seg_nodes[-1] += e
    blocks, block_t, is_end = _duration_blocks(seg_nodes, seg_t, e, options.transcription.end_step_max_s)
    t_nodes = _block_times(blocks, block_t, m)
    xy = prof.point(prof.s_of_t(t_nodes))
    # Pin the segment ends exactly on the guess path's vertices (they lie in the intersections).
    ends = np.concatenate([[0], np.cumsum(m * np.asarray(seg_nodes))])
    xy[ends] = path
    return _CruiseSpec(tuple(seg_nodes), hs, circles, xy, np.diff(t_nodes), seg_t, tuple(blocks),
                       np.asarray(block_t), tuple(is_end), 2 * e)


def _duration_blocks(seg_nodes: Sequence[int], seg_t: NDArray[np.float64], e: int, end_step_max_s: float
                     ) -> tuple[list[int], list[float], list[bool]]:
    """Intervals, guessed duration and end-block flag of every duration block: each segment, with ``e``
    end intervals split off the first and the last as blocks of their own."""
    n_seg = len(seg_nodes)
    blocks: list[int] = []
    block_t: list[float] = []
    is_end: list[bool] = []
    for j, (nj, tj) in enumerate(zip(seg_nodes, seg_t)):
        first, last = bool(e and j == 0), bool(e and j == n_seg - 1)
        n_end = e * (first + last)
        # guess: end intervals as long as the segment's average step, but no longer than the cap
        step_end = min(end_step_max_s, tj / nj)
        t_mid = tj - n_end * step_end
        parts = ([(e, True, e * step_end)] if first else []) + [(nj - n_end, False, t_mid)] \
            + ([(e, True, e * step_end)] if last else [])
        for nb, end, tb in parts:
            blocks.append(nb)
            is_end.append(end)
            block_t.append(tb)
    return blocks, block_t, is_end


def _block_times(blocks: Sequence[int], block_t: Sequence[float], m: int) -> NDArray[np.float64]:
    """Guessed time of every collocation point: equal steps inside every block."""
    times = [np.array([0.0])]
    t0 = 0.0
    for nb, tb in zip(blocks, block_t):
        times.append(t0 + np.linspace(0.0, tb, m * nb + 1)[1:])
        t0 += tb
    return np.concatenate(times)


@dataclass(frozen=True)
class CruiseGuess:
    """Guessed cruise states and controls at every point (:func:`_guess_controls_cruise`)."""

    vl: NDArray[np.float64]
    psi: NDArray[np.float64]
    omega: NDArray[np.float64]
    theta: NDArray[np.float64]
    phi: NDArray[np.float64]
    T: NDArray[np.float64]
    vi: NDArray[np.float64]
    c: NDArray[np.float64]
    #: The guessed cruise duration, s.
    duration: float


def _guess_controls_cruise(xy: NDArray, dt: NDArray, problem: OcpProblem, options: OcpOptions
                           ) -> CruiseGuess:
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
    omega = np.clip(np.gradient(psi, t), -options.guards.max_turn_rate_rads, options.guards.max_turn_rate_rads)
    acc = np.gradient(vl, t)
    th_max, ph_max = math.radians(lim.max_pitch_deg), math.radians(lim.max_roll_deg)
    theta = np.clip(np.arctan((dyn.drag(vl, 0.0, veh) + veh.mass_kg * acc) / veh.weight_n), -0.9 * th_max, 0.9 * th_max)
    phi = np.clip(np.arctan(vl * omega / G_MS2), -0.9 * ph_max, 0.9 * ph_max)
    phi[0] = phi[-1] = 0.0
    thrust = veh.weight_n / (np.cos(phi) * np.cos(theta))
    vi = dyn.induced_velocity(thrust, theta, vl, 0.0, veh)
    climb = np.maximum(dyn.climb_power_w(thrust, theta, vl, 0.0), 0.0)
    return CruiseGuess(vl=vl, psi=psi, omega=omega, theta=theta, phi=phi, T=thrust, vi=vi, c=climb,
                       duration=float(np.sum(dt)))


_GUESS_RAMP_S = 1.0


@dataclass(frozen=True)
class VerticalGuess:
    """Guessed vertical-phase states and controls at every point, its duration blocks and their
    guessed durations (:func:`_vertical_guess`)."""

    h: NDArray[np.float64]
    vv: NDArray[np.float64]
    T: NDArray[np.float64]
    theta: NDArray[np.float64]
    vi: NDArray[np.float64]
    c: NDArray[np.float64]
    blocks: tuple[int, ...]
    block_durations: NDArray[np.float64]
    duration: float


def _vertical_guess(h_from: float, h_to: float, n: int, problem: OcpProblem, options: OcpOptions
                    ) -> VerticalGuess:
    """Vertical speed ramping linearly from rest to ``GuessOptions.vertical_fraction * V_v,max`` over the first
    end block, constant, and back to rest over the last (without end blocks: zero at both ends and
    constant between); altitudes integrated from it and scaled to end exactly at ``h_to``."""
    veh, wind = problem.vehicle, problem.wind
    m = points_per_interval(options.transcription.scheme)
    v = math.copysign(options.guess.vertical_fraction * problem.limits.max_vertical_speed_ms, h_to - h_from)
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
    return VerticalGuess(h=h, vv=vv, T=thrust, theta=theta, vi=vi, c=climb, blocks=blocks,
                         block_durations=durs, duration=float(durs.sum()))
