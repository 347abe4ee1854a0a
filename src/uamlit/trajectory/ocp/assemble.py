"""The solution as a :class:`~uamlit.trajectory.ocp.problem.Trajectory`: each phase's columns
(:meth:`uamlit.trajectory.ocp.phases.Phase.columns`) joined in order, one row per point (consecutive phases
share their boundary point, which the later phase keeps), and the derived columns from
:mod:`uamlit.trajectory.dynamics` (see the package docstring, :mod:`uamlit.trajectory.ocp`).
"""

from __future__ import annotations

from typing import Sequence

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from uamlit.data.geo import to_latlon
from uamlit.trajectory import dynamics as dyn
from uamlit.trajectory.ocp.phases import Phase, PhaseColumns, PhaseSymbols
from uamlit.trajectory.ocp.problem import OcpOptions, OcpProblem, Trajectory
from uamlit.trajectory.ocp.transcription import _Nlp, cumulative_integral


def _linked_headings(columns: Sequence[PhaseColumns]) -> list[NDArray[np.float64]]:
    """Each phase's headings with its NaNs (a phase that holds the heading of the one it links to) set to
    the previous phase's last heading, or for the first phase to the next one's first."""
    psi = [c.heading_rad.copy() for c in columns]
    for i in [*range(1, len(psi)), 0]:
        gap = np.isnan(psi[i])
        if gap.any() and (i > 0 or len(psi) > 1):
            psi[i][gap] = psi[i - 1][-1] if i > 0 else psi[1][0]
    return psi


def assemble(nlp: _Nlp, x: NDArray[np.float64], problem: OcpProblem, options: OcpOptions,
             phases: Sequence[Phase], symbols: Sequence[PhaseSymbols]) -> Trajectory:
    """Per-point arrays of the solution (nodes, and midpoints for Hermite-Simpson); derived quantities from
    :mod:`uamlit.trajectory.dynamics` (exact ``max`` and root-found ``v_i``, not the NLP's epigraph and decision
    variable)."""
    veh = problem.vehicle

    def val(var: ca.MX) -> NDArray[np.float64]:
        return nlp.value_of(x, var)

    cols = [p.columns(s, val, problem, options) for p, s in zip(phases, symbols)]
    last = len(cols) - 1

    def joined(arrays: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
        return np.concatenate([a if i == last else a[:-1] for i, a in enumerate(arrays)])

    def column(name: str) -> NDArray[np.float64]:
        return joined([getattr(c, name) for c in cols])

    t = np.concatenate([[0.0], np.cumsum(np.concatenate([c.steps_s for c in cols]))])
    phase = joined([np.full(c.altitude_m.size, p.name) for p, c in zip(phases, cols)])
    alt, vv, east, north = column("altitude_m"), column("vertical_speed_ms"), column("east_m"), column("north_m")
    psi, vl = joined(_linked_headings(cols)), column("airspeed_ms")
    we, wn = column("wind_east_ms"), column("wind_north_ms")
    T, th, ph = np.maximum(column("thrust_n"), 0.0), column("pitch_rad"), column("roll_rad")
    vi = dyn.induced_velocity(T, th, vl, vv, veh)
    P = dyn.power_w(T, vi, th, vl, vv, veh)
    e = cumulative_integral(t, P, options.transcription.scheme)
    ge, gn = vl * np.sin(psi) + we, vl * np.cos(psi) + wn
    lat, lon = to_latlon(east, north)
    return Trajectory(
        t_s=t, phase=phase, east_m=east, north_m=north, alt_m=alt, lat=lat, lon=lon,
        heading_deg=np.degrees(psi), airspeed_h_ms=vl, airspeed_v_ms=vv, ground_speed_ms=np.hypot(ge, gn),
        pitch_deg=np.degrees(th), roll_deg=np.degrees(ph), thrust_N=T, power_kW=P / 1e3, energy_MJ=e / 1e6,
        induced_velocity_ms=vi, scheme=options.transcription.scheme)
