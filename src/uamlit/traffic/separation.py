"""Separation between flights as flown, proven in continuous time.

**The rules** (:class:`SeparationOptions`, each default with its source):

* en route, two aircraft are separated when they are at least ``horizontal_m`` = 0.3 NM (556 m) apart
  horizontally (NASA's UAM strategic deconfliction study) *or* at least ``vertical_m`` = 450 ft (137.16 m)
  apart vertically (the RTCA DO-365 well-clear vertical threshold; no UAM-specific value is published);
* inside the **terminal area** of a vertiport that both use (both within ``terminal_radius_m`` of it,
  horizontally), the pad slots of :mod:`uamlit.traffic.resolve` replace the en-route minima, and the floor
  is the near-mid-air-collision volume: 500 ft (152.4 m) horizontally or 100 ft (30.48 m) vertically. No
  rule lets two aircraft closer than that volume anywhere, and the en-route minima may not be set below
  it;
* both apply to the flights as flown: each track (:class:`uamlit.trajectory.flown.FlownTrack`, linear in
  time between its points) carries a margin within which the re-simulated flight and the solved one stay
  of it, and the two margins are added to every minimum (and taken off the terminal radius, so that an
  aircraft counted inside a terminal area is inside it).

The terminal radius is 600 m: every vertiport of the model is one point, climbed and descended vertically
to the cruise altitude, so every aircraft that uses it passes through the same column, within one
en-route horizontal minimum (556 m) of any other using it; where that holds the en-route minima cannot
apply and the pad slots do. 600 m covers the column and the first and last 556 m of the cruise with the
tracks' margins.

**The exact check** (:func:`encounter`). On the overlap of two flights in time, between the union of their
points, both tracks are linear in time, so the relative position is ``r(s) = r_0 + w s``: the squared
horizontal distance is a quadratic in ``s`` and the vertical distance linear. The instants where a minimum
is lost are found from their roots, never by sampling; so are the terminal areas (a quadratic each) and
the closest approaches (the minimum of a quadratic on an interval).

**The broad phase** (:func:`candidate_pairs`): each flight's track is cut into time bins and each bin's
bounding box, grown by half the largest minimum, is entered in a uniform grid; two flights are checked
exactly only if they share a (bin, cell). Two aircraft closer than the minimum at some instant share one,
so no pair that can lose separation is skipped, and the work grows with the number of flights that are
near each other, not with the square of the count.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass, field
from typing import Iterable, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from uamlit.trajectory.flown import FlownTrack

__all__ = ["SeparationOptions", "Encounter", "encounter", "loses_separation", "candidate_pairs", "SpaceTimeIndex",
           "SeparationReport", "check_separation"]

FT_M = 0.3048
NM_M = 1852.0


@dataclass(frozen=True)
class SeparationOptions:
    """The separation rules (see the module docstring), m and s."""

    #: En-route horizontal minimum: 0.3 NM (NASA, UAM strategic deconfliction study).
    horizontal_m: float = round(0.3 * NM_M, 1)
    #: En-route vertical minimum: 450 ft (RTCA DO-365 well-clear vertical threshold).
    vertical_m: float = 450 * FT_M
    #: The near-mid-air-collision volume: 500 ft horizontally, 100 ft vertically; the floor everywhere.
    nmac_horizontal_m: float = 500 * FT_M
    nmac_vertical_m: float = 100 * FT_M
    #: Radius of a vertiport's terminal area, m (why 600 m: the module docstring).
    terminal_radius_m: float = 600.0
    #: One operation (take-off or landing) per pad per this many seconds (NASA).
    pad_slot_s: float = 60.0

    def __post_init__(self) -> None:
        for name in ("horizontal_m", "vertical_m", "nmac_horizontal_m", "nmac_vertical_m", "terminal_radius_m",
                     "pad_slot_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        if self.horizontal_m < self.nmac_horizontal_m or self.vertical_m < self.nmac_vertical_m:
            raise ValueError(f"the en-route minima ({self.horizontal_m:g} m, {self.vertical_m:g} m) may not be "
                             f"below the NMAC volume ({self.nmac_horizontal_m:g} m, {self.nmac_vertical_m:g} m)")


@dataclass(frozen=True)
class Encounter:
    """Two flights over their overlap in time (:func:`encounter`); times in the tracks' clock, s."""

    #: The closest approach in 3D of the two tracks, m, and its instant.
    min_distance_m: float
    min_distance_t_s: float
    #: The smallest horizontal distance while vertically closer than the vertical minimum plus the
    #: margins and outside a shared terminal area, m (inf if never), and its instant (nan if never).
    min_horizontal_m: float
    min_horizontal_t_s: float
    #: The intervals of lost separation, ``((start, end), ...)``, s; empty when separated throughout.
    losses: tuple[tuple[float, float], ...]
    #: The minima added the two margins, m.
    margin_m: float

    @property
    def separated(self) -> bool:
        return not self.losses


def _below(a: NDArray, b: NDArray, c: NDArray, length: NDArray) -> tuple[NDArray, NDArray]:
    """Per piece, the interval of ``s`` in ``[0, L]`` where ``a s^2 + b s + c < 0`` (``a >= 0``), as
    ``(lo, hi)``; empty where ``lo >= hi``."""
    lo, hi = np.zeros_like(length), length.copy()
    quad = a > 0
    disc = b * b - 4.0 * a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        root = np.sqrt(np.where(quad & (disc > 0), disc, 0.0))
        s1 = np.where(quad, (-b - root) / (2.0 * np.where(quad, a, 1.0)), 0.0)
        s2 = np.where(quad, (-b + root) / (2.0 * np.where(quad, a, 1.0)), 0.0)
    lo = np.where(quad, np.maximum(lo, s1), lo)
    hi = np.where(quad, np.minimum(hi, s2), hi)
    empty_q = quad & ~(disc > 0)
    # linear pieces (a == 0): b s + c < 0
    lin = ~quad & (b != 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.where(lin, -c / np.where(lin, b, 1.0), 0.0)
    lo = np.where(lin & (b < 0), np.maximum(lo, r), lo)
    hi = np.where(lin & (b > 0), np.minimum(hi, r), hi)
    const = ~quad & (b == 0)
    empty = empty_q | (const & ~(c < 0))
    return np.where(empty, 0.0, lo), np.where(empty, -1.0, hi)


def _abs_below(z0: NDArray, wz: NDArray, bound: float, length: NDArray) -> tuple[NDArray, NDArray]:
    """Per piece, the interval of ``s`` in ``[0, L]`` where ``|z0 + wz s| < bound``."""
    return _below(wz * wz, 2.0 * z0 * wz, z0 * z0 - bound * bound, length)


def _horizontal_below(r0: NDArray, w: NDArray, bound: float, length: NDArray) -> tuple[NDArray, NDArray]:
    """Per piece, where ``|r0 + w s|`` (horizontal) ``< bound``."""
    return _below(np.sum(w * w, axis=1), 2.0 * np.sum(r0 * w, axis=1), np.sum(r0 * r0, axis=1) - bound * bound,
                  length)


def _min_quadratic(a: NDArray, b: NDArray, c: NDArray, lo: NDArray, hi: NDArray) -> tuple[NDArray, NDArray]:
    """Per piece, the minimum of ``a s^2 + b s + c`` (``a >= 0``) over ``[lo, hi]`` and where."""
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(a > 0, -b / (2.0 * np.where(a > 0, a, 1.0)), np.where(b > 0, lo, hi))
    s = np.clip(s, lo, hi)
    return a * s * s + b * s + c, s


def _minus(lo: NDArray, hi: NDArray, h_lo: NDArray, h_hi: NDArray) -> list[tuple[NDArray, NDArray]]:
    """Per piece, ``[lo, hi]`` without the hole ``[h_lo, h_hi]`` (empty where ``h_lo >= h_hi``): the parts
    before and after it."""
    hole = h_hi > h_lo
    left = (lo, np.where(hole, np.minimum(hi, h_lo), hi))
    right = (np.where(hole, np.maximum(lo, h_hi), 0.0), np.where(hole, hi, -1.0))
    return [left, right]


def _without(lo: NDArray, hi: NDArray, holes: Sequence[tuple[NDArray, NDArray]]) -> list[tuple[NDArray, NDArray]]:
    parts = [(lo, hi)]
    for h_lo, h_hi in holes:
        parts = [q for p0, p1 in parts for q in _minus(p0, p1, h_lo, h_hi)]
    return parts


def _merge(ivs: Iterable[tuple[float, float]]) -> tuple[tuple[float, float], ...]:
    out: list[list[float]] = []
    for a0, a1 in sorted(ivs):
        if out and a0 <= out[-1][1]:
            out[-1][1] = max(out[-1][1], a1)
        else:
            out.append([a0, a1])
    return tuple((float(a), float(b)) for a, b in out)


def _relative(a: FlownTrack, b: FlownTrack, window: tuple[float, float] | None):
    """The merged breakpoints ``tb`` of ``a`` and ``b`` over their common time (within ``window``), both
    positions there, and on each piece the relative position ``r0`` at its start, its rate ``w`` and its
    length; None if they do not overlap in time."""
    t0, t1 = max(a.t_s[0], b.t_s[0]), min(a.t_s[-1], b.t_s[-1])
    if window is not None:
        t0, t1 = max(t0, window[0]), min(t1, window[1])
    if not t1 > t0:
        return None
    inner = np.concatenate([a.t_s[(a.t_s > t0) & (a.t_s < t1)], b.t_s[(b.t_s > t0) & (b.t_s < t1)]])
    tb = np.unique(np.concatenate([[t0, t1], inner]))
    pa, pb = a.at(tb), b.at(tb)
    r = pb - pa
    length = np.diff(tb)
    return tb, pa, pb, r[:-1], np.diff(r, axis=0) / length[:, None], length


def _pieces(a: FlownTrack, b: FlownTrack, o: SeparationOptions, shared_sites: Sequence[tuple[float, float]],
            window: tuple[float, float] | None):
    """The merged breakpoints of ``a`` and ``b`` over their common time (within ``window``), the relative
    position on each piece, and the lost intervals of every piece; None if they do not overlap in time."""
    rel = _relative(a, b, window)
    if rel is None:
        return None
    tb, pa, pb, r0, w, length = rel
    m = a.margin_m + b.margin_m
    rh, wh = r0[:, :2], w[:, :2]
    h_lo, h_hi = _horizontal_below(rh, wh, o.horizontal_m + m, length)
    v_lo, v_hi = _abs_below(r0[:, 2], w[:, 2], o.vertical_m + m, length)
    e_lo, e_hi = np.maximum(h_lo, v_lo), np.minimum(h_hi, v_hi)
    # the shared terminal areas (each aircraft's track within the radius less its margin)
    holes = []
    for c in shared_sites:
        c2 = np.asarray(c, float)
        ta = _horizontal_below(pa[:-1, :2] - c2, np.diff(pa[:, :2], axis=0) / length[:, None],
                               o.terminal_radius_m - a.margin_m, length)
        tbb = _horizontal_below(pb[:-1, :2] - c2, np.diff(pb[:, :2], axis=0) / length[:, None],
                                o.terminal_radius_m - b.margin_m, length)
        holes.append((np.maximum(ta[0], tbb[0]), np.minimum(ta[1], tbb[1])))
    lost = _without(e_lo, e_hi, holes)
    if holes:
        # inside the terminal areas the NMAC floor still holds
        nh = _horizontal_below(rh, wh, o.nmac_horizontal_m + m, length)
        nv = _abs_below(r0[:, 2], w[:, 2], o.nmac_vertical_m + m, length)
        lost.append((np.maximum(nh[0], nv[0]), np.minimum(nh[1], nv[1])))
    return tb, r0, w, length, m, (v_lo, v_hi), holes, lost


def loses_separation(a: FlownTrack, b: FlownTrack, options: SeparationOptions | None = None,
                     shared_sites: Sequence[tuple[float, float]] = (),
                     window: tuple[float, float] | None = None) -> bool:
    """Whether :func:`encounter` would find a loss of separation (the same exact test, without the
    closest approaches): the deconfliction's question, asked many times."""
    o = options or SeparationOptions()
    rel = _relative(a, b, window)
    if rel is None:
        return False
    _, _, _, r0, w, length = rel
    m = a.margin_m + b.margin_m
    # every loss (the NMAC floor included: its minima are smaller) lies where both en-route minima are
    # lost: the pieces vertically close, then horizontally close; most pairs stop here
    v_lo, v_hi = _abs_below(r0[:, 2], w[:, 2], o.vertical_m + m, length)
    k = np.flatnonzero(v_hi > v_lo)
    if not k.size:
        return False
    h_lo, h_hi = _horizontal_below(r0[k, :2], w[k, :2], o.horizontal_m + m, length[k])
    if not np.any(np.minimum(h_hi, v_hi[k]) > np.maximum(h_lo, v_lo[k])):
        return False
    if not shared_sites:
        return True
    p = _pieces(a, b, o, shared_sites, window)
    return any(bool(np.any(hi > lo)) for lo, hi in p[-1])


def encounter(a: FlownTrack, b: FlownTrack, options: SeparationOptions | None = None,
              shared_sites: Sequence[tuple[float, float]] = (), window: tuple[float, float] | None = None
              ) -> Encounter | None:
    """The exact encounter of two tracks (module docstring), or None if they do not overlap in time.
    ``shared_sites``: EPSG:32118 (east, north) of the vertiports both flights use, whose terminal areas
    replace the en-route minima by the NMAC floor; ``window``: only this time interval (default all)."""
    p = _pieces(a, b, options or SeparationOptions(), shared_sites, window)
    if p is None:
        return None
    tb, r0, w, length, m, (v_lo, v_hi), holes, lost = p
    losses = [(float(tb[k] + lo[k]), float(tb[k] + hi[k])) for lo, hi in lost for k in np.flatnonzero(hi > lo)]
    # the closest approach in 3D, and horizontally while vertically close outside the terminal areas
    rh, wh = r0[:, :2], w[:, :2]
    zero = np.zeros_like(length)
    d2, s3 = _min_quadratic(np.sum(w * w, axis=1), 2.0 * np.sum(r0 * w, axis=1), np.sum(r0 * r0, axis=1),
                            zero, length)
    k3 = int(np.argmin(d2))
    # the distance at the minimiser from the relative position itself (the quadratic's value cancels)
    d3 = float(np.linalg.norm(r0[k3] + w[k3] * s3[k3]))
    ah, bh, ch = np.sum(wh * wh, axis=1), 2.0 * np.sum(rh * wh, axis=1), np.sum(rh * rh, axis=1)
    best, best_t, best_h = math.inf, math.nan, math.inf
    for lo, hi in _without(v_lo, v_hi, holes):
        ok = hi > lo
        if ok.any():
            q, s = _min_quadratic(ah[ok], bh[ok], ch[ok], lo[ok], hi[ok])
            k = int(np.argmin(q))
            if q[k] < best:
                kk = int(np.flatnonzero(ok)[k])
                best, best_t = float(q[k]), float(tb[kk] + s[k])
                best_h = float(np.hypot(*(rh[kk] + wh[kk] * s[k])))
    return Encounter(
        min_distance_m=d3, min_distance_t_s=float(tb[k3] + s3[k3]),
        min_horizontal_m=best_h if math.isfinite(best) else math.inf,
        min_horizontal_t_s=best_t, losses=_merge(losses), margin_m=float(m))


# --------------------------------------------------------------------------------------------------
# The broad phase
# --------------------------------------------------------------------------------------------------
def _bin_boxes(track: FlownTrack, bin_s: float) -> list[tuple[int, float, float, float, float]]:
    """Per time bin the track overlaps, ``(bin, east_min, north_min, east_max, north_max)`` of the track
    over the bin (its points inside and its positions at the bin's edges: it is linear between)."""
    b0, b1 = int(math.floor(track.t_s[0] / bin_s)), int(math.floor(track.t_s[-1] / bin_s))
    edges = np.arange(b0, b1 + 2) * bin_s
    tt = np.unique(np.concatenate([track.t_s, np.clip(edges, track.t_s[0], track.t_s[-1])]))
    xy = track.at(tt)[:, :2]
    out = []
    for k in range(b0, b1 + 1):
        lo, hi = k * bin_s, (k + 1) * bin_s
        sel = (tt >= lo) & (tt <= hi)
        if not sel.any():
            continue
        p = xy[sel]
        out.append((k, float(p[:, 0].min()), float(p[:, 1].min()), float(p[:, 0].max()), float(p[:, 1].max())))
    return out


@dataclass
class SpaceTimeIndex:
    """Flights entered by (time bin, grid cell) of their grown bounding boxes (module docstring): who
    can come within ``reach_m`` of whom. ``reach_m`` is the largest horizontal minimum with margins."""

    reach_m: float
    bin_s: float = 60.0
    cells: dict[tuple[int, int, int], set[int]] = field(default_factory=lambda: defaultdict(set))

    def keys(self, track: FlownTrack) -> set[tuple[int, int, int]]:
        g, half = self.reach_m, self.reach_m / 2.0
        out = set()
        for k, x0, y0, x1, y1 in _bin_boxes(track, self.bin_s):
            for cx in range(int(math.floor((x0 - half) / g)), int(math.floor((x1 + half) / g)) + 1):
                for cy in range(int(math.floor((y0 - half) / g)), int(math.floor((y1 + half) / g)) + 1):
                    out.add((k, cx, cy))
        return out

    def shifted_keys(self, track: FlownTrack, dt_s: float, memo: dict) -> set[tuple[int, int, int]]:
        """:meth:`keys` of ``track.shifted(dt_s)``, from ``memo`` (a dict owned by the caller, one per
        ``track``): the keys of ``track`` shifted by ``dt_s`` modulo the bin, with the bins moved by the
        whole bins of ``dt_s``. A deconfliction tries each route at many departures; this computes each
        route's boxes once per phase in the bin."""
        whole = math.floor(dt_s / self.bin_s)
        phase = round(dt_s - whole * self.bin_s, 6)
        base = memo.get(phase)
        if base is None:
            base = memo[phase] = frozenset(self.keys(track.shifted(phase)))
        return {(k + whole, cx, cy) for k, cx, cy in base}

    def add(self, i: int, track: FlownTrack, keys: set | None = None) -> None:
        for key in self.keys(track) if keys is None else keys:
            self.cells[key].add(i)

    def remove(self, i: int, keys: set) -> None:
        """Take flight ``i``, entered with ``keys``, out again."""
        for key in keys:
            self.cells[key].discard(i)

    def near(self, track: FlownTrack, keys: set | None = None) -> dict[int, tuple[float, float]]:
        """The flights entered that share a (bin, cell) with ``track``, each with the time window of the
        bins they share: a loss of separation between the two can only be there."""
        out: dict[int, list[int]] = {}
        for key in self.keys(track) if keys is None else keys:
            for j in self.cells.get(key, ()):
                lo_hi = out.setdefault(j, [key[0], key[0]])
                lo_hi[0], lo_hi[1] = min(lo_hi[0], key[0]), max(lo_hi[1], key[0])
        return {j: (b0 * self.bin_s, (b1 + 1) * self.bin_s) for j, (b0, b1) in out.items()}


def candidate_pairs(tracks: Sequence[FlownTrack], reach_m: float, bin_s: float = 60.0) -> list[tuple[int, int]]:
    """The pairs ``(i, j)``, ``i < j``, that share a (time bin, grid cell): every pair that can come within
    ``reach_m`` horizontally at one instant is among them."""
    index = SpaceTimeIndex(reach_m, bin_s)
    for i, t in enumerate(tracks):
        index.add(i, t)
    pairs = set()
    for members in index.cells.values():
        ms = sorted(members)
        for x in range(len(ms)):
            for y in range(x + 1, len(ms)):
                pairs.add((ms[x], ms[y]))
    return sorted(pairs)


def reach_m(options: SeparationOptions, margins: Iterable[float]) -> float:
    """The broad phase's reach: the en-route horizontal minimum plus twice the largest margin."""
    return options.horizontal_m + 2.0 * max(list(margins) or [0.0])


# --------------------------------------------------------------------------------------------------
# The global check
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SeparationReport:
    """The separation of a set of flights (:func:`check_separation`): one row per pair checked exactly
    (``flight_a``, ``flight_b``, ``min_distance_m``, ``min_horizontal_m``, ``lost_s``: how long
    separation is lost, ``first_loss_t_s``) and the counts."""

    pairs: "object"          # pandas.DataFrame
    n_flights: int
    n_pairs_overlapping: int
    n_pairs_checked: int

    @property
    def losses(self):
        return self.pairs[self.pairs["lost_s"] > 0]

    @property
    def n_losses(self) -> int:
        return int(len(self.losses))


def _check_pairs(pairs: Sequence[tuple[str, str]], tracks: Mapping[str, FlownTrack],
                 sites: Mapping[str, Mapping[str, tuple[float, float]]], options: SeparationOptions) -> list[dict]:
    rows = []
    for fa, fb in pairs:
        shared = [sites[fa][k] for k in sorted(set(sites[fa]) & set(sites[fb]))]
        enc = encounter(tracks[fa], tracks[fb], options, shared)
        if enc is None:
            continue
        rows.append({"flight_a": fa, "flight_b": fb, "min_distance_m": enc.min_distance_m,
                     "min_distance_t_s": enc.min_distance_t_s, "min_horizontal_m": enc.min_horizontal_m,
                     "min_horizontal_t_s": enc.min_horizontal_t_s, "margin_m": enc.margin_m,
                     "lost_s": float(sum(e - s for s, e in enc.losses)),
                     "first_loss_t_s": enc.losses[0][0] if enc.losses else math.nan})
    return rows


def check_separation(tracks: Mapping[str, FlownTrack], sites: Mapping[str, Mapping[str, tuple[float, float]]],
                     options: SeparationOptions | None = None, client=None, chunk_size: int = 2000
                     ) -> SeparationReport:
    """Every pair of flights that can come near each other (:func:`candidate_pairs`), checked exactly
    (:func:`encounter`). ``tracks``: flight id -> track (one clock for all); ``sites``: flight id ->
    {vertiport id: its EPSG:32118 (east, north)} of the vertiports it uses (origin, destination). With a Dask ``client`` the exact
    checks run on its workers in chunks of ``chunk_size`` pairs."""
    import pandas as pd

    o = options or SeparationOptions()
    ids = sorted(tracks)
    tr = [tracks[i] for i in ids]
    cand = candidate_pairs(tr, reach_m(o, (t.margin_m for t in tr)))
    pairs = [(ids[i], ids[j]) for i, j in cand]
    starts = np.array([t.t_s[0] for t in tr])
    ends = np.array([t.t_s[-1] for t in tr])
    order = np.argsort(starts, kind="stable")
    overlapping = 0
    for x, i in enumerate(order):
        overlapping += int(np.searchsorted(starts[order], ends[i], side="left") - x - 1)
    if client is None or len(pairs) <= chunk_size:
        rows = _check_pairs(pairs, tracks, sites, o)
    else:
        chunks = [pairs[k:k + chunk_size] for k in range(0, len(pairs), chunk_size)]
        tr_f, sites_f = client.scatter([dict(tracks), dict(sites)], broadcast=True)
        futures = [client.submit(_check_pairs, c, tr_f, sites_f, o, pure=False) for c in chunks]
        rows = [r for f in futures for r in f.result()]
    cols = ["flight_a", "flight_b", "min_distance_m", "min_distance_t_s", "min_horizontal_m", "min_horizontal_t_s",
            "margin_m", "lost_s", "first_loss_t_s"]
    df = pd.DataFrame(rows, columns=cols).sort_values(["flight_a", "flight_b"], kind="stable").reset_index(drop=True)
    return SeparationReport(df, len(ids), int(overlapping), len(df))
