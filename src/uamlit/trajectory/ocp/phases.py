"""The phases of the OCP and what they share (as openap-top's phases share a ``Base``): the protocol a phase
implements (:class:`Phase`), the constraints added on top of the phases (:class:`Constraint`), the scales
of the NLP (:class:`Scales`), the energy state chained across the phases (:class:`EnergyChain`), the
links between consecutive phases (:func:`link_phases`) and the rows every phase puts between its
points (:func:`_hull_rows`).

A solve (:func:`uamlit.trajectory.ocp.solve._solve`) loops over a sequence of phases, by default
ascent, cruise, descent (:func:`uamlit.trajectory.ocp.solve.default_phases`):

1. **guess**: each phase guesses its states and controls (its duration sets the time unit);
2. **build**: in order, each phase adds its variables and constraints to the NLP and chains its
   energy to the previous phase's, returning its symbols (:class:`PhaseSymbols`);
3. **link**: the controls that cannot jump (:data:`LINKED_CONTROLS`) are continuous from each phase to
   the next; the states are continuous by the phases' pinned boundary values;
4. **constraints**: each :class:`Constraint` (the obstacles of the cruise,
   :class:`uamlit.trajectory.ocp.obstacles.CruiseObstacles`, or a user's) adds its rows;
5. **objective**: the phases' durations (their sum is ``t_F``), the final energy, and the smoothing of
   each phase's :data:`SMOOTHED_CONTROLS`;
6. **record** and **assemble**: the flight time sums the phases' durations, and each phase gives its
   columns of the :class:`~uamlit.trajectory.ocp.problem.Trajectory` (:class:`PhaseColumns`), which
   :func:`uamlit.trajectory.ocp.assemble.assemble` joins (consecutive phases share their boundary point).

So a new phase (a hover hold, a transition) is one subclass of :class:`Phase` and a new constraint (a
required time of arrival) one class with an ``apply``; `tests/test_ocp.py` adds both. The phases of
the paper are :class:`uamlit.trajectory.ocp.vertical.VerticalPhase` and
:class:`uamlit.trajectory.ocp.cruise.CruisePhase`. The variables, the constraints and their order are
described in the package docstring (:mod:`uamlit.trajectory.ocp`).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, Mapping, Protocol, Sequence

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from uamlit.trajectory import dynamics as dyn
from uamlit.trajectory.ocp.guess import _GUESS_POWER_W, CruiseGuess, VerticalGuess
from uamlit.trajectory.ocp.problem import OcpOptions, OcpProblem
from uamlit.trajectory.ocp.transcription import _hs_continuous, _Nlp, _quadrature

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
        energy_j = nlp.var(f"{prefix}_E", npt, self.e_max, guess, lb, ub)
        if self.ends:
            nlp.eq(energy_j[0] - self.ends[-1], self.e_max)
        nlp.eq(_quadrature(scheme, energy_j, P, dt), self.e_max)
        self.ends.append(energy_j[-1])
        return energy_j

    @property
    def final(self) -> ca.MX:
        """E(t_F)."""
        return self.ends[-1]




# --------------------------------------------------------------------------------------------------
# The protocol
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BuildContext:
    """What every phase and constraint builds with: the NLP, the problem, the options, the scales and the
    energy chain."""

    nlp: _Nlp
    problem: OcpProblem
    options: OcpOptions
    scales: Scales
    energy: EnergyChain


class PhaseSymbols(Protocol):
    """What the solve reads of a built phase: its variable prefix, its duration blocks (intervals per
    block), the block durations ``dur`` and their sum ``duration`` (s), and its controls by name
    (``"T"``, ``"theta"``, ``"phi"``: the links and the smoothing read them)."""

    prefix: str
    blocks: tuple[int, ...]
    dur: ca.MX
    duration: ca.MX

    @property
    def controls(self) -> Mapping[str, ca.MX]: ...


@dataclass(frozen=True)
class PhaseColumns:
    """One phase's columns of the :class:`~uamlit.trajectory.ocp.problem.Trajectory`, at each of its points
    (SI units, angles in radians): ``steps_s`` are the point-to-point steps (one fewer than the points).
    ``heading_rad`` is NaN where the phase holds the heading of the phase it links to (a hover without
    wind: the previous phase's last heading, or for the first phase the next one's first)."""

    steps_s: NDArray[np.float64]
    altitude_m: NDArray[np.float64]
    vertical_speed_ms: NDArray[np.float64]
    east_m: NDArray[np.float64]
    north_m: NDArray[np.float64]
    heading_rad: NDArray[np.float64]
    airspeed_ms: NDArray[np.float64]
    wind_east_ms: NDArray[np.float64]
    wind_north_ms: NDArray[np.float64]
    thrust_n: NDArray[np.float64]
    pitch_rad: NDArray[np.float64]
    roll_rad: NDArray[np.float64]


class Phase(ABC):
    """One phase of the flight. A subclass says how to guess it, build it into the NLP and read its
    columns back; the solve does the rest (see the module docstring)."""

    #: The phase's label in :attr:`Trajectory.phase` (``"ascent"``, ``"cruise"``, ...).
    name: str

    @abstractmethod
    def guess(self, problem: OcpProblem, options: OcpOptions) -> Any:
        """The initial guess of the phase's states and controls; it has a ``duration`` (s)."""

    @abstractmethod
    def build(self, ctx: BuildContext, guess: Any) -> PhaseSymbols:
        """Add the phase's variables and constraints (and its energy, ``ctx.energy.add``) to ``ctx.nlp``."""

    @abstractmethod
    def columns(self, symbols: Any, value: Any, problem: OcpProblem, options: OcpOptions) -> PhaseColumns:
        """The phase's columns of the trajectory; ``value(sym)`` is the solved value of a symbol."""


class Constraint(Protocol):
    """Rows added on the built phases after their links (the cruise's obstacles, a time of arrival)."""

    def apply(self, ctx: BuildContext, phases: Sequence[PhaseSymbols]) -> None: ...


# --------------------------------------------------------------------------------------------------
# Links and the controls the objective smooths
# --------------------------------------------------------------------------------------------------
#: The controls that are continuous at every phase change, with the scale of their rows' (a
#: :class:`Scales` attribute): the pitch (its rate is limited, it cannot jump in zero time) and the
#: thrust (a rotor's thrust cannot jump); the pitch first, at every link, then the thrust.
LINKED_CONTROLS = (("theta", "th_max"), ("T", "mg"))
#: The controls whose consecutive differences ``OcpOptions.smoothing`` penalises, with their scales.
SMOOTHED_CONTROLS = (("T", "mg"), ("theta", "th_max"), ("phi", "ph_max"))


def link_phases(nlp: _Nlp, phases: Sequence[PhaseSymbols], scales: Scales) -> None:
    """Phase changes: the states are continuous by the boundary values of the phases, and so are the
    :data:`LINKED_CONTROLS` that both phases of a link have: the trajectory has one value of each control
    at each instant (the re-simulation flies exactly what the phases solved). Continuity also makes the
    model agree with the lower bound (:mod:`uamlit.trajectory.bounds`): at the top of the climb the
    vehicle hovers (``dV_v/dt = 0``, so ``T cos(theta) = m g``) in the wind (``T sin(theta) = D``), so the
    cruise starts at the hover pitch ``theta_w``. With the thrust free to jump, a braking climb could end
    at ``tan(theta) = k W^2 / (m (g - a_max))``, about 3.4 ``theta_w``, and start the cruise with a pitch
    the bound does not allow (a flight in a 20 m/s head wind then beat the bound by 0.05 s)."""
    for name, unit in LINKED_CONTROLS:
        for a, b in zip(phases[:-1], phases[1:]):
            if name in a.controls and name in b.controls:
                nlp.eq(a.controls[name][-1] - b.controls[name][0], getattr(scales, unit))


def smoothing_terms(phases: Sequence[PhaseSymbols], scales: Scales) -> tuple[ca.MX, int]:
    """The sum of the squared consecutive differences of the :data:`SMOOTHED_CONTROLS` of every phase, in
    units of their limits, and how many differences it sums."""
    reg = 0
    n_diffs = 0
    for name, unit in SMOOTHED_CONTROLS:
        for p in phases:
            if name in p.controls:
                u_ = p.controls[name]
                d_ = (u_[1:] - u_[:-1]) / getattr(scales, unit)
                reg += ca.sumsqr(d_)
                n_diffs += d_.shape[0]
    return reg, n_diffs


# --------------------------------------------------------------------------------------------------
# Rows between the points that every phase shares (Hermite-Simpson with continuous_bounds)
# --------------------------------------------------------------------------------------------------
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
