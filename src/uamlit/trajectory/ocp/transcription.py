"""The transcription of the OCP into an NLP (the part Drake's ``MultipleShooting`` base class holds apart
from ``DirectCollocation``): the NLP wrapper :class:`_Nlp`, the quadratures of the dynamics, the
Hermite-Simpson point indices, the duration blocks, the rate limits, the bounds between the points
(state and control hulls) and the interpolants and Boole's rule that the cruise's quadrature error
guard uses (:func:`uamlit.trajectory.ocp.cruise._quadrature_error_guard`). See the package docstring
(:mod:`uamlit.trajectory.ocp`) for the transcription they make up.
"""

from __future__ import annotations

import ctypes
import time
from functools import lru_cache
from pathlib import Path
from typing import Any, Sequence

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from uamlit.trajectory.ocp.problem import OcpOptions


# --------------------------------------------------------------------------------------------------
# The NLP builder
# --------------------------------------------------------------------------------------------------
class _Nlp:
    """A small helper over ``casadi.nlpsol``: scaled variables with bounds, scaled constraints.

    The variables are ``MX`` symbols, one per vector (not ``SX`` scalars): the transcription is written
    with whole-vector operations, so the expression graph has a few hundred vector nodes instead of
    ~50 000 scalar ones, and building the solver (the symbolic Jacobian and Hessian of the Lagrangian)
    takes 0.1 s instead of 0.3-1 s (GCS-OCP) and 0.3 s instead of 4-5 s (D-OCP, 177 circles). IPOPT's
    iterates are the same; each function evaluation is slightly slower (``benchmarks/bench_ocp.py``).

    ``warm`` maps variable names to (unscaled) values that replace the guesses given to :meth:`var`
    where the sizes agree: the D-OCP active-set loop re-solves from the previous solution."""

    def __init__(self, warm: dict[str, NDArray[np.float64]] | None = None) -> None:
        self.warm = warm or {}
        self.syms: list[ca.MX] = []
        self.lbx: list[NDArray] = []
        self.ubx: list[NDArray] = []
        self.x0: list[NDArray] = []
        self.g: list[ca.MX] = []
        self.lbg: list[NDArray] = []
        self.ubg: list[NDArray] = []
        self.layout: dict[str, tuple[int, tuple[int, int], float]] = {}
        self.nx = 0

    def var(self, name: str, shape: int | tuple[int, int], scale: float, guess: ArrayLike,
            lb: ArrayLike = -np.inf, ub: ArrayLike = np.inf) -> ca.MX:
        shape = (shape, 1) if isinstance(shape, int) else shape
        n = shape[0] * shape[1]
        sym = ca.MX.sym(name, *shape)
        self.syms.append(ca.vec(sym))
        if name in self.warm and np.size(self.warm[name]) == n:
            guess = np.asarray(self.warm[name], float).reshape(shape, order="F")
        def f(a: ArrayLike) -> NDArray[np.float64]:
            arr = np.asarray(a, float)
            if arr.ndim == 1 and shape[1] == 1:
                arr = arr.reshape(shape)
            return np.broadcast_to(arr, shape).reshape(-1, order="F") / scale
        self.lbx.append(f(lb))
        self.ubx.append(f(ub))
        self.x0.append(np.clip(f(guess), self.lbx[-1], self.ubx[-1]))
        self.layout[name] = (self.nx, shape, scale)
        self.nx += n
        return scale * sym

    def constrain(self, expr: ca.MX, lb: ArrayLike, ub: ArrayLike, scale: float = 1.0) -> None:
        e = ca.vec(expr)
        n = e.shape[0]
        if n == 0:
            return
        self.g.append(e / scale)
        self.lbg.append(np.broadcast_to(np.asarray(lb, float) / scale, (n,)).copy() if np.ndim(lb) == 0
                        else np.asarray(lb, float).reshape(-1, order="F") / scale)
        self.ubg.append(np.broadcast_to(np.asarray(ub, float) / scale, (n,)).copy() if np.ndim(ub) == 0
                        else np.asarray(ub, float).reshape(-1, order="F") / scale)

    def eq(self, expr: ca.MX, scale: float = 1.0) -> None:
        self.constrain(expr, 0.0, 0.0, scale)

    @property
    def ng(self) -> int:
        return int(sum(len(b) for b in self.lbg))

    def value(self, x: NDArray[np.float64], name: str) -> NDArray[np.float64]:
        off, shape, scale = self.layout[name]
        n = shape[0] * shape[1]
        v = x[off:off + n] * scale
        return v.reshape(shape, order="F") if shape[1] > 1 else v

    def value_of(self, x: NDArray[np.float64], var: ca.MX) -> NDArray[np.float64]:
        """:meth:`value` of a variable as returned by :meth:`var` (its symbol times its scale)."""
        (sym,) = ca.symvar(var)
        return self.value(x, sym.name())

    def solve(self, objective: ca.MX, opts: dict[str, Any]) -> tuple[NDArray[np.float64], dict[str, Any]]:
        _single_threaded_blas()
        x = ca.vertcat(*self.syms)
        g = ca.vertcat(*self.g)
        t0 = time.perf_counter()
        solver = ca.nlpsol("ocp", "ipopt", {"x": x, "f": objective, "g": g}, opts)
        create_s = time.perf_counter() - t0
        sol = solver(x0=np.concatenate(self.x0), lbx=np.concatenate(self.lbx), ubx=np.concatenate(self.ubx),
                     lbg=np.concatenate(self.lbg), ubg=np.concatenate(self.ubg))
        return np.asarray(sol["x"], float).ravel(), {**solver.stats(), "create_s": create_s}


@lru_cache(maxsize=1)
def _single_threaded_blas() -> bool:
    """Pin CasADi's bundled OpenBLAS, on which IPOPT's linear solver (MUMPS) runs, to one thread, so that
    a solve's iterates do not depend on the thread count: with 2 threads chapter 4's first short route
    flew 226.0682 s, with 1 (as on Dask's workers, which set ``OPENBLAS_NUM_THREADS=1``) 226.0745 s. The
    KKT systems are small; one thread is as fast. Returns whether the library was found."""
    lib = Path(ca.__file__).parent / "libcasadi-tp-openblas.so.0"
    if not lib.exists():
        return False
    ctypes.CDLL(str(lib)).openblas_set_num_threads(1)
    return True


def points_per_interval(scheme: str) -> int:
    """Collocation points per interval beyond the left node: 2 for Hermite-Simpson (midpoint + node),
    1 otherwise. A phase of ``n`` intervals has ``points_per_interval * n + 1`` points."""
    if scheme == "hermite-simpson":
        return 2
    if scheme in ("euler", "trapezoid"):
        return 1
    raise ValueError(f"unknown scheme {scheme!r}")


def _hs_indices(npt: int) -> tuple[list[int], list[int], list[int]]:
    """Hermite-Simpson points ``node, midpoint, node, ...`` (``npt = 2 n + 1``): the indices of every
    interval's left node, midpoint and right node."""
    n = (npt - 1) // 2
    return list(range(0, 2 * n, 2)), list(range(1, 2 * n, 2)), list(range(2, 2 * n + 1, 2))


def _quadrature(scheme: str, x: ca.MX, f: ca.MX, dt: ca.MX) -> ca.MX:
    """Dynamics defects over intervals of lengths ``dt`` (one per interval).

    * Euler: ``x_{k+1} - x_k - dt_k f_k``;
    * trapezoid: ``x_{k+1} - x_k - dt_k (f_k + f_{k+1}) / 2``;
    * Hermite-Simpson (separated form; ``x`` holds node, midpoint, node, ...):
      ``x_{k+1} - x_k - dt_k (f_k + 4 f_m + f_{k+1}) / 6`` and
      ``x_m - (x_k + x_{k+1}) / 2 - dt_k (f_k - f_{k+1}) / 8``.
    """
    if scheme == "euler":
        return x[1:] - x[:-1] - dt * f[:-1]
    if scheme == "trapezoid":
        return x[1:] - x[:-1] - dt * 0.5 * (f[:-1] + f[1:])
    if scheme == "hermite-simpson":
        i0, im, i1 = _hs_indices(x.shape[0])
        simpson = x[i1] - x[i0] - dt * (f[i0] + 4 * f[im] + f[i1]) / 6
        hermite = x[im] - 0.5 * (x[i0] + x[i1]) - dt * (f[i0] - f[i1]) / 8
        return ca.vertcat(simpson, hermite)


def vertical_blocks(n: int, options: OcpOptions) -> tuple[int, ...]:
    """Intervals per duration block of a vertical phase of ``n`` intervals: ``(e, n, e)`` with
    ``e = options.transcription.vertical_end_refinement`` end intervals for each ramp, or ``(n,)``."""
    e = max(int(options.transcription.vertical_end_refinement), 0)
    return (e, n, e) if e else (n,)


def block_steps(durations: ArrayLike, blocks: Sequence[int], m: int) -> NDArray[np.float64]:
    """Point-to-point steps of a phase made of duration blocks (equal steps inside a block)."""
    d = np.atleast_1d(np.asarray(durations, float))
    return np.concatenate([np.full(m * nb, dj / (m * nb)) for dj, nb in zip(d, blocks)])


def _block_steps_mx(dur: ca.MX, blocks: Sequence[int], m: int) -> tuple[ca.MX, ca.MX]:
    """The symbolic steps of :func:`block_steps`: one per interval and one per point-to-point step."""
    dt = ca.vertcat(*[ca.repmat(dur[j] / nb, nb, 1) for j, nb in enumerate(blocks)])
    dt_pt = ca.vertcat(*[ca.repmat(dur[j] / (m * nb), m * nb, 1) for j, nb in enumerate(blocks)])
    return dt, dt_pt


# --------------------------------------------------------------------------------------------------
# Rate limits and bounds between the points
# --------------------------------------------------------------------------------------------------
def _hs_continuous(options: OcpOptions) -> bool:
    """Whether the bounds hold between the points too (Hermite-Simpson with ``continuous_bounds``)."""
    return points_per_interval(options.transcription.scheme) == 2 and options.transcription.continuous_bounds


def rate_limits(nlp: _Nlp, options: OcpOptions, u: ca.MX, rate: float, dt_pt: ca.MX, scale: float) -> None:
    """``|du/dt| <= rate``: by differences of consecutive points; for Hermite-Simpson (optionally)
    on the quadratic control interpolant through node, midpoint, node, whose derivative is linear
    in time and so bounded on the interval iff it is at both ends:
    ``|-3 u_0 + 4 u_m - u_1| <= rate h`` and ``|u_0 - 4 u_m + 3 u_1| <= rate h``."""
    if points_per_interval(options.transcription.scheme) == 2 and (options.transcription.quadratic_rate_limits or options.transcription.continuous_bounds):
        i0, im, i1 = _hs_indices(u.shape[0])
        h = dt_pt[i0] + dt_pt[im]
        for d in (-3 * u[i0] + 4 * u[im] - u[i1], u[i0] - 4 * u[im] + 3 * u[i1]):
            nlp.constrain(d - rate * h, -np.inf, 0.0, scale)
            nlp.constrain(d + rate * h, 0.0, np.inf, scale)
        return
    d = u[1:] - u[:-1]
    nlp.constrain(d - rate * dt_pt, -np.inf, 0.0, scale)
    nlp.constrain(d + rate * dt_pt, 0.0, np.inf, scale)


def state_hull(nlp: _Nlp, options: OcpOptions, x: ca.MX, f: ca.MX, dt: ca.MX, lb: float, ub: float,
               scale: float) -> None:
    """``lb <= x(t) <= ub`` on the Hermite cubic of every interval (``options.transcription.continuous_bounds``)."""
    if not _hs_continuous(options):
        return
    i0, _, i1 = _hs_indices(x.shape[0])
    for b in (x[i0] + dt * f[i0] / 3, x[i1] - dt * f[i1] / 3):
        nlp.constrain(b, lb, ub, scale)


def control_hull(nlp: _Nlp, options: OcpOptions, u: ca.MX, u_max: float) -> None:
    """``|u(t)| <= u_max`` on the quadratic through node, midpoint, node (``options.transcription.continuous_bounds``)."""
    if not _hs_continuous(options):
        return
    i0, im, i1 = _hs_indices(u.shape[0])
    nlp.constrain(2 * u[im] - 0.5 * (u[i0] + u[i1]), -u_max, u_max, u_max)


# --------------------------------------------------------------------------------------------------
# The quadrature error guard (Hermite-Simpson)
# --------------------------------------------------------------------------------------------------

_BOOLE_S = (0.0, 0.25, 0.5, 0.75, 1.0)
_BOOLE_W = (7 / 90, 32 / 90, 12 / 90, 32 / 90, 7 / 90)


def _quadratic_at(u: ca.MX, i0: list[int], im: list[int], i1: list[int], s: float) -> ca.MX:
    """The quadratic through node, midpoint, node of every interval at fraction ``s`` of it."""
    return (2 * (s - 0.5) * (s - 1) * u[i0] - 4 * s * (s - 1) * u[im] + 2 * s * (s - 0.5) * u[i1])


def _cubic_at(x: ca.MX, f: ca.MX, h: ca.MX, i0: list[int], i1: list[int], s: float) -> ca.MX:
    """The Hermite cubic of a state (values ``x``, slopes ``f`` at the nodes) at fraction ``s``."""
    return ((2 * s**3 - 3 * s**2 + 1) * x[i0] + (s**3 - 2 * s**2 + s) * h * f[i0]
            + (3 * s**2 - 2 * s**3) * x[i1] + (s**3 - s**2) * h * f[i1])


def cumulative_integral(t: NDArray[np.float64], f: NDArray[np.float64], scheme: str) -> NDArray[np.float64]:
    """``int_0^t f`` at every point with the quadrature of ``scheme`` (rectangle, trapezoid, or Simpson
    per node-midpoint-node triple, the midpoints by the quadratic through the triple)."""
    dt = np.diff(t)
    if scheme == "euler":
        return np.concatenate([[0.0], np.cumsum(dt * f[:-1])])
    if scheme == "trapezoid":
        return np.concatenate([[0.0], np.cumsum(dt * 0.5 * (f[:-1] + f[1:]))])
    out = np.zeros_like(f)
    for q in range((len(t) - 1) // 2):
        i = 2 * q
        h = t[i + 2] - t[i]
        f0, fm, f1 = f[i], f[i + 1], f[i + 2]
        out[i + 1] = out[i] + h * (5 * f0 + 8 * fm - f1) / 24
        out[i + 2] = out[i] + h * (f0 + 4 * fm + f1) / 6
    return out
