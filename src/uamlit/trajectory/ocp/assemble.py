"""The solution as a :class:`~uamlit.trajectory.ocp.problem.Trajectory`: the phases' decision variables
read through the typed phase records of :mod:`uamlit.trajectory.ocp.phases`, one row per point, and the
derived columns from :mod:`uamlit.trajectory.dynamics` (see the package docstring, :mod:`uamlit.trajectory.ocp`).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from uamlit.data.geo import to_latlon
from uamlit.trajectory import dynamics as dyn
from uamlit.trajectory.ocp.phases import CruisePhase, VerticalPhase
from uamlit.trajectory.ocp.problem import OcpOptions, OcpProblem, Trajectory
from uamlit.trajectory.ocp.transcription import _Nlp, block_steps, cumulative_integral, points_per_interval


def _assemble(nlp: _Nlp, x: NDArray[np.float64], problem: OcpProblem, options: OcpOptions,
              ascent: VerticalPhase, cruise: CruisePhase, descent: VerticalPhase) -> Trajectory:
    """Per-point arrays of the solution (nodes, and midpoints for Hermite-Simpson); derived quantities from
    :mod:`uamlit.trajectory.dynamics` (exact ``max`` and root-found ``v_i``, not the NLP's epigraph and decision
    variable)."""
    veh, wind = problem.vehicle, problem.wind
    m = points_per_interval(options.scheme)

    def val(var: ca.MX) -> NDArray[np.float64]:
        return nlp.value_of(x, var)

    vw = dyn.hover_airspeed(wind)
    hc = problem.cruise_altitude_m
    dt_c = block_steps(val(cruise.dur), cruise.blocks, m)
    dt_a = block_steps(val(ascent.dur), ascent.blocks, m)
    dt_d = block_steps(val(descent.dur), descent.blocks, m)
    na, nc, nd = dt_a.size, dt_c.size, dt_d.size          # point-to-point steps
    t = np.concatenate([[0.0], np.cumsum(np.concatenate([dt_a, dt_c, dt_d]))])
    phase = np.array(["ascent"] * na + ["cruise"] * nc + ["descent"] * (nd + 1))
    # ascent points 0..na-1 | cruise points 0..nc-1 | descent points 0..nd
    alt = np.concatenate([val(ascent.h)[:-1], np.full(nc, hc), val(descent.h)])
    vv = np.concatenate([val(ascent.vv)[:-1], np.zeros(nc), val(descent.vv)])
    east = np.concatenate([np.full(na, problem.origin_xy[0]), val(cruise.east)[:-1],
                           np.full(nd + 1, problem.destination_xy[0])])
    north = np.concatenate([np.full(na, problem.origin_xy[1]), val(cruise.north)[:-1],
                            np.full(nd + 1, problem.destination_xy[1])])
    psi_end = val(cruise.psi)[-1]
    psi_start = val(cruise.psi)[0]
    psi = np.concatenate([np.full(na, psi_start), val(cruise.psi)[:-1], np.full(nd + 1, psi_end)])
    vl = np.concatenate([np.full(na, vw), val(cruise.vl)[:-1], np.full(nd + 1, vw)])
    we, wn = np.full(t.size, wind.east_ms), np.full(t.size, wind.north_ms)
    if problem.wind_profile is not None:      # the vertical phases hover in the wind of their altitude
        vert = phase != "cruise"
        winds = [problem.wind_profile.at(float(h)) for h in alt[vert]]
        vl[vert] = problem.vertical_airspeed_ms(alt[vert])
        we[vert], wn[vert] = [w.east_ms for w in winds], [w.north_ms for w in winds]
        psi[vert] = np.where(vl[vert] > dyn.CALM_WIND_MS, [dyn.hover_heading(w) for w in winds], psi[vert])
    T = np.concatenate([val(ascent.T)[:-1], val(cruise.T)[:-1], val(descent.T)])
    th = np.concatenate([val(ascent.th)[:-1], val(cruise.th)[:-1], val(descent.th)])
    ph = np.concatenate([np.zeros(na), val(cruise.ph)[:-1], np.zeros(nd + 1)])
    T = np.maximum(T, 0.0)
    vi = dyn.induced_velocity(T, th, vl, vv, veh)
    P = dyn.power_w(T, vi, th, vl, vv, veh)
    e = cumulative_integral(t, P, options.scheme)
    ge, gn = vl * np.sin(psi) + we, vl * np.cos(psi) + wn
    lat, lon = to_latlon(east, north)
    return Trajectory(
        t_s=t, phase=phase, east_m=east, north_m=north, alt_m=alt, lat=lat, lon=lon,
        heading_deg=np.degrees(psi), airspeed_h_ms=vl, airspeed_v_ms=vv, ground_speed_ms=np.hypot(ge, gn),
        pitch_deg=np.degrees(th), roll_deg=np.degrees(ph), thrust_N=T, power_kW=P / 1e3, energy_MJ=e / 1e6,
        induced_velocity_ms=vi, scheme=options.scheme)

