"""The margins of uamlit's discrete decisions, written once.

Every yes/no decision or ordering that uamlit takes on computed numbers (is a seed inside a region, does
an obstacle piece touch a separating line, which of two candidates is faster, ...) would be decided by
the last bits of a float if it were taken without a margin. The last bits differ between processors and
BLAS kernels (OpenBLAS picks a kernel per processor; with or without fused multiply-add the same sum
rounds differently), and many such decisions are *structural ties*: the two sides are equal in exact
arithmetic (a grid seed on the corridor line its region was cut by, two convex pieces of one building
sharing the vertex a separating line touches, two candidate sequences through the same overlaps with the
same time, the relaxed flow split evenly between two equivalent routes). Decided on the bare float, a tie
goes either way, and one flipped decision early in the decomposition changes every region grown after it
(measured: 2-25 % of a row's regions between two OpenBLAS kernels of one machine, before these margins).

So each decision uses one of the margins below, chosen

* **large against rounding**: the decomposition works in EPSG:32118 metres (|x| < 4e5 m), where a
  double's rounding is about 1e-10 m, and with times of at most an hour, rounded at about 1e-12 s; and
  against the noise of what computed the value (an interior-point solve, a 1e-9 relative perturbation of
  the inputs: 0.3 mm of an EPSG:32118 coordinate);
* **small against what is decided**: the OCP keeps 2 m inside the regions, buildings are buffered by 25 m,
  and a certificate is decided at 1 % of the flight time.

A tie within the margin is then decided the same way on every machine, by a stable key (an index, a
sequence of region ids) where an order is needed (:func:`ranked`). A margin helps only a *tie*; a value
that happens to lie within noise of a margin's edge by coincidence still flips, with a probability of
about (noise / scale of the value): about 1e-9 or less per decision for rounding.

Margins are not enough where a solver takes the numbers: Clarabel and IPOPT turn a last-bit difference of
their inputs into another point of a flat optimum or another stop within their tolerance. So the regions
IRIS returns, and the other inputs of the OCP, are *snapped* to binary grids (:func:`snapped`,
:meth:`uamlit.decomposition.regions.Region.snapped`): values a few last bits apart become the same bits,
and the solvers, which are deterministic, give the same answers on every machine.

These margins never loosen a safety check: verification (:mod:`uamlit.trajectory.verify`) compares the
flight as flown with its own stated limits.
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np

__all__ = ["CONTAIN_TOL_M", "FLOW_TIE", "LENGTH_TIE_M", "OBJECTIVE_TIE", "OBSTACLE_MARGIN_M", "SNAP_BITS", "SNAP_NORMAL",
           "SNAP_STEP_M", "TIME_TIE_S", "ranked", "snapped"]

#: The OCP's safety margin inside its regions, m (``OcpOptions.obstacle_margin_m``): the flown flight
#: differs from the solved curve by the re-simulation's drift and IPOPT's tolerance. Written here because
#: the planner needs it too: an overlap of two regions narrower than twice this is empty for the OCP
#: (``GcsOptions.min_overlap_radius_m``).
OBSTACLE_MARGIN_M = 2.0

#: Two positions closer than this are the same, m: a point on a line (a seed on a region's edge, the
#: start on its region's edge), an obstacle piece touching a separating line (the line is then moved onto
#: it, so the region stays certified). 1e7 times the rounding of EPSG:32118 coordinates, 3 times a 1e-9
#: perturbation of them, 1/2000 of the OCP's 2 m margin.
LENGTH_TIE_M = 1e-3

#: A point is in a region when within this of it, m: the LENGTH_TIE_M a separating line may move onto a
#: touching piece past its seed, and the at most 0.35 mm a region shrinks when it is snapped (every test
#: of "the start is in its region", from the decomposition to the OCP, uses it).
CONTAIN_TOL_M = 2 * LENGTH_TIE_M

#: Two travel times within this are tied, s: candidate sequences and their bounds are ordered by
#: :func:`ranked`, tied ones by a stable key. An interior-point solve of the candidates' times ends within
#: about 1e-8..1e-6 s of its optimum; 1 ms is 3e-6 of a 300 s flight, 3e-4 of the 1 % certificate.
TIME_TIE_S = 1e-3

#: Two solves of Algorithm 1 whose objectives (flight time, energy or cost index) agree to this fraction
#: are tied, and the one solved first (the better-ranked candidate, the coarser N_cr) is kept. IPOPT's
#: answers on one NLP agree to about 1e-9 between machines; 1e-6 of a 700 s flight is 0.7 ms.
OBJECTIVE_TIE = 1e-6

#: Two relaxed flows ``y_e`` (in [0, 1]) within this are tied when the greedy walk ranks the edges of a
#: vertex. Where routes are equivalent the relaxation's optimal face is flat and an interior-point
#: solution splits the flow between them at no particular ratio: the flows differed by up to 6e-4 between
#: two OpenBLAS kernels (measured on row 2/136, regions equal to 5e-10 m); 0.01 is 17 times that.
FLOW_TIE = 1e-2


#: The regions (as IRIS returns them) and the other inputs of the solvers (the guess path, the grid wind,
#: the planar scale) are snapped to binary grids (:func:`snapped`): Clarabel on the GCS relaxation and
#: IPOPT on a nonconvex OCP amplify a last-bit difference of their inputs into another point of a flat
#: optimum or another stop within their tolerance (measured between two BLAS kernels of one machine:
#: transition points 0.75 m and 8.6 m apart, flight times 0.03-0.1 s apart, 45 against 47 and 63 against
#: 55 iterations, a drift of 2.4 against 4.2 m), while the same inputs give the same solves on every
#: machine (Clarabel uses no BLAS, IPOPT's is built for one kernel). Region offsets and points go to a
#: grid of this step, m (0.24 mm: 2e5 times their noise; a region's offsets go down, so it shrinks by at
#: most a step) ...
SNAP_STEP_M = 2.0 ** -12
#: ... region normals to multiples of this (1.5e-8 rad: 1e5 times their noise; it turns an edge by at most
#: 0.1 mm over the 3 km of a region's span, which the offset makes up for) ...
SNAP_NORMAL = 2.0 ** -26
#: ... and other numbers to this many significant bits (relative 1e-9, 1e6 times the noise of a last bit).
SNAP_BITS = 30


def snapped(x, step: float | None = None):
    """``x`` (a number or an array) on a binary grid: multiples of ``step`` (a power of two), or, without
    it, :data:`SNAP_BITS` significant bits. Values a few last bits apart snap to the same value, except
    with a probability of about (their distance / the grid step)."""
    a = np.asarray(x, float)
    if step is not None:
        out = np.round(a / step) * step
    else:
        m, e = np.frexp(a)
        out = np.ldexp(np.round(m * 2.0 ** SNAP_BITS), e - SNAP_BITS)
    return float(out) if np.ndim(x) == 0 else out


def ranked(values: Sequence[float], tie: float, key: Callable[[int], object] | None = None) -> list[int]:
    """The indices of ``values`` in increasing order, with ties decided by ``key`` (default the index).

    Values are grouped in increasing order, a group holding every value within ``tie`` of its smallest;
    inside a group the order is that of ``key``. Two values closer than ``tie`` by much are thus never
    separated by rounding, wherever they lie (unlike a fixed grid of steps, whose edges can fall between
    them). Non-finite values come last, as one group."""
    v = [float(x) if math.isfinite(float(x)) else math.inf for x in values]
    order = sorted(range(len(v)), key=lambda i: (v[i], i))
    key = key or (lambda i: i)
    out: list[int] = []
    i = 0
    while i < len(order):
        first = v[order[i]]
        j = i + 1
        while j < len(order) and (v[order[j]] - first <= tie if math.isfinite(first) else True):
            j += 1
        out += sorted(order[i:j], key=key)
        i = j
    return out
