"""The maximum-area ellipse inscribed in a polygon (:func:`mvie`), IRIS's second step.

In 2-D the inscribed-ellipse problem ``max log det C`` s.t. ``|C a_i| + a_i.d <= b_i`` has five unknowns
``z = (C11, C12, C22, d1, d2)``. It is solved by a barrier method: damped Newton on
``-t log det C - sum_i log((b_i - a_i.d)^2 - |C a_i|^2)``, the self-concordant barrier of the
second-order cones, for ``t = m, 6 m, 36 m, ...`` with a predictor step along the central path between
values of ``t``. On the central path the objective is within ``2 m / t`` of the optimum, so stopping at
``t >= 2 m / tol`` bounds the relative area error by about ``tol``; the ellipse returned is strictly
inside the polygon. The start is the previous IRIS ellipse (shrunk to fit) or, for the first polygon,
the polygon's inertia ellipse ``2 sqrt(cov)`` at its centroid, which is within constant factors of the
optimum wherever the seed is (even on an edge). Intermediate IRIS iterations use a loose tolerance
(``mvie_iteration_tol``); the final ellipse continues the same barrier path to ``mvie_tol``
(:func:`mvie_refine`). :func:`mvie_cvxpy` (CVXPY + Clarabel) is the reference the tests compare against
(areas agree to 1e-4 relative).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg.lapack import dposv

from uamlit.decomposition.halfspaces import halfspace_polygon

__all__ = ["MvieResult", "mvie", "mvie_cvxpy", "mvie_refine", "polygon_moments"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class MvieResult:
    """An ellipse ``{C u + d : |u| <= 1}`` and how it was found."""

    C: FloatArray
    d: FloatArray
    newton_steps: int
    #: Barrier parameter reached (the ellipse is the central point there; 0 for the CVXPY reference).
    t: float = 0.0

    @property
    def area(self) -> float:
        return float(math.pi * np.linalg.det(self.C))


def polygon_moments(vertices: ArrayLike) -> tuple[float, FloatArray, FloatArray]:
    """Area, centroid and covariance matrix (second central moment / area) of a CCW polygon."""
    V = np.asarray(vertices, float)
    ref = V.mean(axis=0)
    P = V - ref
    Q = np.roll(P, -1, axis=0)
    cr = P[:, 0] * Q[:, 1] - P[:, 1] * Q[:, 0]
    area = 0.5 * float(cr.sum())
    if area <= 0:
        raise ValueError("polygon has no interior")
    c = ((P + Q) * cr[:, None]).sum(axis=0) / (6.0 * area)
    x0, y0, x1, y1 = P[:, 0], P[:, 1], Q[:, 0], Q[:, 1]
    ixx = float((cr * (x0 * x0 + x0 * x1 + x1 * x1)).sum()) / 12.0
    iyy = float((cr * (y0 * y0 + y0 * y1 + y1 * y1)).sum()) / 12.0
    ixy = float((cr * (x0 * y1 + 2 * x0 * y0 + 2 * x1 * y1 + x1 * y0)).sum()) / 24.0
    cov = np.array([[ixx, ixy], [ixy, iyy]]) / area - np.outer(c, c)
    return area, ref + c, cov


def _inertia_ellipse(A: FloatArray, b: FloatArray, x0: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The polygon's inertia ellipse ``C = 2 sqrt(cov)`` at its centroid (exact for an ellipse).

    For a convex polygon it is within constant factors of the maximum inscribed ellipse (the centroid is
    deep inside, the covariance has the right shape), which makes it a robust starting point even when
    the seed touches the boundary."""
    _, verts = halfspace_polygon(A, b, x0)
    _, centre, cov = polygon_moments(verts)
    ev, vec = np.linalg.eigh(cov)
    ev = np.maximum(ev, 1e-24 * max(float(ev[-1]), 1e-300))
    return (vec * (2.0 * np.sqrt(ev))) @ vec.T, centre


_JS = np.array([1.0, -1.0, -1.0])


def _cone_maps(A: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The cones' affine maps: ``v = Lf z + c`` stacks every ``v_i = L_i z + (b_i, 0, 0)``, and row ``i``
    of ``K`` is ``K_i = L_i^T J L_i`` (flattened), the constant part of the i-th cone barrier's Hessian."""
    m = len(b)
    a1, a2 = A[:, 0], A[:, 1]
    L3 = np.zeros((m, 3, 5))
    L3[:, 0, 3], L3[:, 0, 4] = -a1, -a2
    L3[:, 1, 0], L3[:, 1, 1] = a1, a2
    L3[:, 2, 1], L3[:, 2, 2] = a1, a2
    Lf = L3.reshape(3 * m, 5)
    K = np.einsum("mki,k,mkj->mij", L3, _JS, L3).reshape(m, 25)
    c = np.zeros(3 * m)
    c[::3] = b
    return Lf, K, c


def _newton_system(z: FloatArray, V: FloatArray, w: FloatArray, Lf: FloatArray, K: FloatArray, t: float,
                   hess: FloatArray, g0: FloatArray) -> FloatArray:
    """Newton system of ``t (-log det C) + sum_i -log(v_i^T J v_i)`` at ``z`` (cone values ``V``, (m, 3),
    and ``w_i = v_i^T J v_i``): fills ``hess`` with the Hessian and ``g0`` with the gradient of
    ``-log det C``, and returns the gradient."""
    m = len(w)
    G = V * _JS / w[:, None]
    h = (G.reshape(3 * m, 1) * Lf).reshape(m, 3, 5).sum(axis=1)  # L_i^T J v_i / w_i
    hess[:] = 4.0 * (h.T @ h) - 2.0 * ((1.0 / w) @ K).reshape(5, 5)
    p, q, r = z[0], z[1], z[2]
    iD = 1.0 / (p * r - q * q)
    e0, e1, e2 = r * iD, -2.0 * q * iD, p * iD  # gradient of log det C over (p, q, r)
    g0[0], g0[1], g0[2] = -e0, -e1, -e2
    hess[:3, :3] += t * np.array([[e0 * e0, e0 * e1, e0 * e2 - iD],
                                  [e1 * e0, e1 * e1 + 2.0 * iD, e1 * e2],
                                  [e2 * e0 - iD, e2 * e1, e2 * e2]])
    return t * g0 - 2.0 * h.sum(axis=0)


def _mvie_barrier(A: FloatArray, b: FloatArray, C0: FloatArray, tol: float, max_newton: int,
                  t_start: float | None = None) -> tuple[FloatArray, FloatArray, int, float]:
    """Barrier method in a normalised frame where the start is (C0, 0); returns (C, d, Newton steps).

    With ``z = (C11, C12, C22, d1, d2)`` each constraint is a second-order cone on the affine image
    ``v_i = (s_i, C a_i) = L_i z + (b_i, 0, 0)``, ``s_i = b_i - a_i.d``, with barrier
    ``-log(v_i^T J v_i)``, ``J = diag(1, -1, -1)``. We minimise ``t (-log det C) + sum_i -log(v^T J v)``
    for ``t = m, 6 m, 36 m, ...`` up to ``2 m / tol``. Each centring is damped Newton (step
    ``1/(1+lambda)`` while the Newton decrement ``lambda >= 1/4``: it stays in the domain of the
    self-concordant barrier; a back-tracking check guards against rounding); between values of ``t`` a
    predictor step follows the central path's tangent, extrapolated linearly in ``1/t``.
    """
    m = len(b)
    Lf, K, c = _cone_maps(A, b)
    z = np.array([C0[0, 0], C0[0, 1], C0[1, 1], 0.0, 0.0])
    v = Lf @ z + c
    V = v.reshape(m, 3)
    w = (V * V) @ _JS
    t = float(m) if t_start is None else float(t_start)
    t_final = max(t, 2.0 * m / tol)
    mu = 6.0
    steps = 0
    g0 = np.zeros(5)
    hess = np.empty((5, 5))

    def move(step: FloatArray, alpha: float) -> bool:
        """Step by the largest of alpha, alpha/2, ... that keeps the iterate strictly feasible."""
        nonlocal z, v, V, w
        dv = Lf @ step
        while alpha > 1e-14:
            zn = z + alpha * step
            vn = v + alpha * dv
            Vn = vn.reshape(m, 3)
            wn = (Vn * Vn) @ _JS
            if zn[0] > 0 and zn[0] * zn[2] > zn[1] * zn[1] and vn[::3].min() > 0 and wn.min() > 0:
                z, v, V, w = zn, vn, Vn, wn
                return True
            alpha *= 0.5
        return False

    while True:
        final = t >= t_final
        eps = 1e-10 if final else 1e-2
        stalled = False
        while True:
            gt = _newton_system(z, V, w, Lf, K, t, hess, g0)
            _, step, info = dposv(hess, -gt)
            if info != 0:
                step = np.linalg.lstsq(hess, -gt, rcond=None)[0]
            lam2 = float(-gt @ step)
            if lam2 <= 2.0 * eps or steps >= max_newton or stalled:
                break
            steps += 1
            stalled = not move(step, 1.0 if lam2 < 0.0625 else 1.0 / (1.0 + math.sqrt(lam2)))
        if final and lam2 <= 2.0 * eps and not stalled:
            # one more full Newton step: converged quadratically, the ellipse no longer depends (beyond
            # rounding) on whether the last test passed one step earlier or later, which rounding decides
            steps += 1
            move(step, 1.0)
        if final or steps >= max_newton:
            break
        t_next = min(t * mu, t_final)
        _, dz, info = dposv(hess, g0)
        if info == 0:
            move(-(1.0 - t / t_next) * t * dz, 1.0)
        t = t_next
    p, q, r, d1, d2 = z
    return np.array([[p, q], [q, r]]), np.array([d1, d2]), steps, t


def mvie(A: ArrayLike, b: ArrayLike, C0: ArrayLike | None = None, d0: ArrayLike | None = None,
         tol: float = 1e-6, max_newton: int = 300) -> MvieResult:
    """Maximum-area ellipse ``{C u + d : |u| <= 1}`` inscribed in the bounded polygon ``{A x <= b}``.

    ``max log det C`` s.t. ``|C a_i| + a_i.d <= b_i``, solved by the dedicated 5-variable barrier method
    of the module docstring. ``(C0, d0)`` is an optional start (e.g. the previous IRIS ellipse, shrunk
    here to fit strictly); without ``C0``, or when ``C0`` barely fits, the polygon's inertia ellipse is
    used, so a start touching the boundary costs nothing extra. ``d0`` alone only fixes the working
    frame. Rows of ``A`` need not be normalised. The area is within about ``tol`` (relative) of the
    optimum and the ellipse is strictly inside the polygon.
    """
    A = np.asarray(A, float)
    b = np.asarray(b, float)
    norms = np.linalg.norm(A, axis=1)
    if np.any(norms == 0):
        raise ValueError("zero row in A")
    A, b = A / norms[:, None], b / norms
    frame = np.zeros(2) if d0 is None else np.asarray(d0, float)
    start: tuple[FloatArray, FloatArray] | None = None
    if C0 is not None and d0 is not None:
        Cs = 0.5 * (np.asarray(C0, float) + np.asarray(C0, float).T)
        s = b - A @ frame
        ev = np.linalg.eigvalsh(Cs)
        if np.all(s > 0) and ev[0] > 0:
            ratio = float(np.min(s / np.linalg.norm(A @ Cs, axis=1)))
            if ratio > 0.1:
                start = (Cs * (0.9 * min(1.0, ratio)), frame)
    if start is None:
        Cs, centre = _inertia_ellipse(A, b, frame)
        s = b - A @ centre
        if not np.all(s > 0):
            raise ValueError("polygon has an empty interior")
        ratio = float(np.min(s / np.linalg.norm(A @ Cs, axis=1)))
        start = (Cs * (0.9 * min(1.0, ratio)), centre)
    Cst, dst = start
    L = math.sqrt(float(np.linalg.det(Cst)))
    if not (L > 0 and math.isfinite(L)):
        raise ValueError("polygon has an empty interior")
    C, d, steps, t = _mvie_barrier(A, (b - A @ dst) / L, Cst / L, tol, max_newton)
    return MvieResult(C * L, dst + d * L, steps, t)


def mvie_refine(A: ArrayLike, b: ArrayLike, previous: MvieResult, tol: float = 1e-6,
                max_newton: int = 300) -> MvieResult:
    """Continue the barrier path of ``previous`` (an :func:`mvie` result for the same polygon, solved
    to a looser tolerance) until the area is accurate to about ``tol``."""
    A = np.asarray(A, float)
    b = np.asarray(b, float)
    norms = np.linalg.norm(A, axis=1)
    A, b = A / norms[:, None], b / norms
    if previous.t <= 0 or previous.t >= 2.0 * len(b) / tol:
        return previous if previous.t > 0 else mvie(A, b, tol=tol, max_newton=max_newton)
    L = math.sqrt(float(np.linalg.det(previous.C)))
    C, d, steps, t = _mvie_barrier(A, (b - A @ previous.d) / L, previous.C / L, tol, max_newton,
                                   t_start=previous.t)
    return MvieResult(C * L, previous.d + d * L, previous.newton_steps + steps, t)


def mvie_cvxpy(A: ArrayLike, b: ArrayLike, solver: str = "CLARABEL") -> MvieResult:
    """Reference: the same inscribed-ellipse problem in CVXPY (``log_det`` + second-order cones)."""
    import cvxpy as cp

    A = np.asarray(A, float)
    b = np.asarray(b, float)
    norms = np.linalg.norm(A, axis=1)
    A, b = A / norms[:, None], b / norms
    _, verts = halfspace_polygon(A, b, np.zeros(2))
    area, x0, _ = polygon_moments(verts)
    scale = math.sqrt(area)  # work in a centred, unit-area frame for the solver's tolerances
    bl = (b - A @ x0) / scale
    C = cp.Variable((2, 2), PSD=True)
    d = cp.Variable(2)
    prob = cp.Problem(cp.Maximize(cp.log_det(C)), [cp.norm(A @ C, axis=1) + A @ d <= bl])
    prob.solve(solver=solver)
    if C.value is None or prob.status not in ("optimal", "optimal_inaccurate"):
        raise RuntimeError(f"CVXPY failed: {prob.status}")
    Cv = 0.5 * (C.value + C.value.T)
    return MvieResult(Cv * scale, x0 + d.value * scale, 0)
