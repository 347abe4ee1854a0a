"""Deconfliction: from flight requests to committed flights, separated by proof.

The flights are taken one at a time in priority order (higher ``priority`` first, then the earliest
requested departure, then the id) and each is committed against the flights committed before it:

1. **Pad slots.** A take-off or a landing needs a pad of its vertiport with no other operation within
   ``pad_slot_s`` (60 s, NASA) and with no aircraft above it in the pad's vertical (the ascent or descent
   columns of :class:`uamlit.traffic.routes.Route` do not overlap on one pad). Departures wait for a slot
   at both ends, so most conflicts become ground delay.
2. **Delay, else altitude.** Departures are tried ``delay_step_s`` apart from the requested one, and at
   each the atlas's routes of the pair (one per altitude) fastest first; a candidate is taken when its
   pads are free and the flight, as flown, is separated from every committed flight by the exact check
   (:func:`uamlit.traffic.separation.encounter`). The flight takes the candidate that **arrives
   earliest** (on a tie, the earlier departure): so a short delay at the fastest altitude wins, and
   another altitude is flown only when it arrives before any later departure could. (The committed
   atlas's 200 and 300 m are closer than the vertical minimum of 137.16 m, so one helps the other only
   by its other routes; its 450 m cruises 250 m above 200 m, always separated, and 150 m above 300 m,
   separated when the two tracks' margins add up to less than 12.8 m.) The exact
   checks ask first the committed flights that already blocked this request: a busy neighbour blocks
   many tries in a row.
3. A flight with no slot within ``max_delay_s`` is not flown, and says why.
4. **The other way round.** After that pass, each flight delayed by the separation from a committed
   flight of its own priority forms a group with it: both are taken out and placed again in the other
   order, each checked against every committed flight, and the new pair is kept when it arrives at
   least one delay step earlier in sum (``swap_blocked``, off by default; :func:`_swap_pass`).

Not built: re-planning a flight with a required time of arrival or around the committed flights as
moving obstacles, and orderings of groups of more than two conflicting flights; see the traffic chapter.

Every flight committed is a route of the atlas, verified as flown, at a later time; the global check
of :func:`uamlit.traffic.separation.check_separation` then re-proves the separation of all of them from
their tracks, independently of the incremental checks made here.
"""

from __future__ import annotations

import math
import time
from bisect import bisect_left, insort
from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

import numpy as np
import pandas as pd

from uamlit.traffic.demand import FlightRequest
from uamlit.traffic.routes import Route, RouteLibrary
from uamlit.traffic.separation import SeparationOptions, SpaceTimeIndex, loses_separation, reach_m
from uamlit.trajectory.flown import FlownTrack

__all__ = ["ResolveOptions", "Flight", "Unscheduled", "Resolution", "PadBook", "resolve"]


@dataclass(frozen=True)
class ResolveOptions:
    """How flights are deconflicted (module docstring), s."""

    separation: SeparationOptions = field(default_factory=SeparationOptions)
    #: The step of the departure times tried.
    delay_step_s: float = 10.0
    #: Largest delay: a flight without a slot by then is not flown.
    max_delay_s: float = 3600.0
    #: After the pass in priority order, try each flight delayed by the separation from a flight of its
    #: own priority the other way round (:func:`_swap_pass`). Off by default: on the committed scenario
    #: (1,002 flights over 21 vertiports) the pass in priority order took 7 minutes and the swap pass had
    #: not finished 7 minutes later (each pair is placed again from its requested departure, through up
    #: to an hour of 10 s steps, beside the capacity studies).
    swap_blocked: bool = False

    def __post_init__(self) -> None:
        for name in ("delay_step_s", "max_delay_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        if not self.delay_step_s > 0:
            raise ValueError("delay_step_s must be > 0")


@dataclass(frozen=True, eq=False)
class Flight:
    """A committed flight. Times are s after the scenario's epoch."""

    request: FlightRequest
    route: Route
    requested_s: float
    departure_s: float
    #: Why it left late: ``none``, ``pad slot``, ``separation`` (the exact check found a loss with a
    #: committed flight: ``conflict_with``) or both, joined by ``+``.
    cause: str
    conflict_with: str
    altitude_changed: bool
    origin_pad: int
    dest_pad: int
    #: The flight time of the pair's fastest route (the one asked for), s.
    fastest_s: float = math.nan

    @property
    def delay_s(self) -> float:
        return self.departure_s - self.requested_s

    @property
    def arrival_s(self) -> float:
        return self.departure_s + self.route.flight_time_s

    @property
    def arrival_delay_s(self) -> float:
        """The arrival after the requested departure plus the fastest route's time: the ground delay and
        the time another altitude costs."""
        return self.arrival_s - (self.requested_s + self.fastest_s)

    @property
    def track(self) -> FlownTrack:
        return self.route.track.shifted(self.departure_s)


@dataclass(frozen=True)
class Unscheduled:
    request: FlightRequest
    reason: str


@dataclass(frozen=True, eq=False)
class Resolution:
    """The outcome of :func:`resolve`: the committed flights in commit order, those not flown, the
    epoch of the times, and counts of the work done."""

    epoch_utc: pd.Timestamp
    flights: tuple[Flight, ...]
    unscheduled: tuple[Unscheduled, ...]
    n_candidates_tried: int
    n_exact_checks: int
    runtime_s: float
    #: The part of ``runtime_s`` spent on departures or altitudes after each flight's first (the
    #: re-planning), s.
    replanning_s: float = 0.0
    #: Pairs of conflicting flights tried the other way round, and those kept so.
    n_swaps_tried: int = 0
    n_swaps_kept: int = 0


class PadBook:
    """The operations booked on each pad of each vertiport: for every pad the sorted operation times and
    the intervals during which an aircraft is above it."""

    def __init__(self, pads: Mapping[str, int], slot_s: float) -> None:
        self.slot_s = float(slot_s)
        self.ops: dict[str, list[list[float]]] = {v: [[] for _ in range(max(int(n), 1))] for v, n in pads.items()}
        self.busy: dict[str, list[list[tuple[float, float]]]] = {v: [[] for _ in range(max(int(n), 1))]
                                                                 for v, n in pads.items()}

    def free_pad(self, site: str, t: float, column: tuple[float, float]) -> int | None:
        """The first pad of ``site`` free for an operation at ``t`` with an aircraft above it during
        ``column``, or None."""
        for p, ops in enumerate(self.ops[site]):
            k = bisect_left(ops, t - self.slot_s)
            if k < len(ops) and ops[k] < t + self.slot_s:
                continue
            if any(a < column[1] and column[0] < b for a, b in self.busy[site][p]):
                continue
            return p
        return None

    def book(self, site: str, pad: int, t: float, column: tuple[float, float]) -> None:
        insort(self.ops[site][pad], t)
        self.busy[site][pad].append(column)

    def unbook(self, site: str, pad: int, t: float, column: tuple[float, float]) -> None:
        """Cancel an operation booked with :meth:`book` (the same time and column)."""
        self.ops[site][pad].remove(t)
        self.busy[site][pad].remove(column)


def _order(requests: Sequence[FlightRequest]) -> list[FlightRequest]:
    return sorted(requests, key=lambda r: (-int(r.priority), r.earliest_departure_utc, r.flight_id))


class _Deconflictor:
    """The committed flights, their pads and their broad-phase index, and how one more request is placed
    against them (:func:`resolve`). Flights keep their slot in ``committed`` (the index's ids); a removed
    flight leaves None there."""

    def __init__(self, library: RouteLibrary, vertiports: Sequence, o: ResolveOptions,
                 epoch_utc: pd.Timestamp) -> None:
        from uamlit.data.geo import to_planar

        self.library, self.o, self.sep, self.epoch_utc = library, o, o.separation, epoch_utc
        self.by_id = {v.id: v for v in vertiports}
        self.site_xy = {}
        for v in vertiports:
            e, n = to_planar(np.array([v.lat]), np.array([v.lon]))
            self.site_xy[v.id] = (float(e[0]), float(n[0]))
        self.pads = PadBook({v.id: v.pads for v in vertiports}, self.sep.pad_slot_s)
        self.index = SpaceTimeIndex(reach_m(self.sep, [r.track.margin_m for r in library.routes.values()]))
        self.key_memo: dict = {}                   # route key -> its broad-phase keys per phase in a bin
        self.committed: list[Flight | None] = []
        self.tracks: list[FlownTrack] = []          # per slot: the flight's track, and its index keys and
        self.keys: list[set] = []                   # pad columns (climb, descent), kept to take it out again
        self.columns: list[tuple[tuple[float, float], tuple[float, float]]] = []
        self.tried = self.checks = 0
        self.replanning = 0.0

    def place(self, req: FlightRequest) -> "tuple | str":
        """The earliest-arriving candidate for ``req`` against the committed flights (module docstring),
        as ``(arrival, route, departure, origin pad, destination pad, keys, climb column, descent
        column, failed tries)``, or the reason it has none."""
        o, sep, library = self.o, self.sep, self.library
        options_ = library.options(req.origin_id, req.dest_id)
        if not options_:
            return "the atlas has no flown route for this pair"
        for site in (req.origin_id, req.dest_id):
            if site not in self.by_id:
                raise ValueError(f"flight {req.flight_id}: vertiport {site!r} is not among the traffic's sites")
        t_req = (req.earliest_departure_utc - self.epoch_utc).total_seconds()
        shared_xy = {req.origin_id: self.site_xy[req.origin_id], req.dest_id: self.site_xy[req.dest_id]}
        chosen = None
        blockers: list[int] = []                        # committed flights that blocked a try, latest first
        failed: list[tuple[float, str, str]] = []       # (arrival, why, the flight it met)
        fastest = options_[0].flight_time_s
        n_steps = int(math.floor(o.max_delay_s / o.delay_step_s + 1e-9))
        for step in range(n_steps + 1):
            t_dep = t_req + step * o.delay_step_s
            if chosen is not None and t_dep + fastest >= chosen[0]:
                break                                   # nothing later can arrive earlier
            for route in options_:                      # fastest first: the first that fits is this delay's best
                t_arr = t_dep + route.flight_time_s
                if chosen is not None and t_arr >= chosen[0]:
                    break
                self.tried += 1
                t_cand = time.perf_counter()
                first = step == 0 and route is options_[0]
                up = (t_dep, t_dep + route.ascent_s)
                down = (t_arr - route.descent_s, t_arr)
                p_o = self.pads.free_pad(req.origin_id, t_dep, up)
                p_d = self.pads.free_pad(req.dest_id, t_arr, down) if p_o is not None else None
                if p_o is None or p_d is None:
                    failed.append((t_arr, "pad slot", ""))
                    self.replanning += 0.0 if first else time.perf_counter() - t_cand
                    continue
                track = route.track.shifted(t_dep)
                keys = self.index.shifted_keys(route.track, t_dep, self.key_memo.setdefault(route.key, {}))
                near = self.index.near(track, keys)
                lost = None
                # the flights that blocked this request before first: a busy neighbour blocks many tries
                order = [j for j in blockers if j in near] + sorted(j for j in near if j not in blockers)
                for j in order:
                    other = self.committed[j]
                    shared = [shared_xy[x] for x in sorted({req.origin_id, req.dest_id}
                                                           & {other.request.origin_id, other.request.dest_id})]
                    self.checks += 1
                    if loses_separation(track, self.tracks[j], sep, shared, near[j]):
                        lost = other.request.flight_id
                        if j not in blockers:
                            blockers.insert(0, j)
                        break
                self.replanning += 0.0 if first else time.perf_counter() - t_cand
                if lost is not None:
                    failed.append((t_arr, "separation", lost))
                    continue
                chosen = (t_arr, route, t_dep, p_o, p_d, keys, up, down)
                break
        if chosen is None:
            return f"no pad slot and separation within {o.max_delay_s:g} s at any altitude"
        return (*chosen, failed)

    def commit(self, req: FlightRequest, placed: tuple) -> int:
        """Commit the candidate ``placed`` of :meth:`place`; returns the flight's slot."""
        t_arr, route, t_dep, p_o, p_d, keys, up, down, failed = placed
        options_ = self.library.options(req.origin_id, req.dest_id)
        earlier = [f for f in failed if f[0] < t_arr]
        cause = "+".join(c for c in ("pad slot", "separation") if any(f[1] == c for f in earlier)) or "none"
        blocker = next((f[2] for f in reversed(earlier) if f[1] == "separation"), "")
        t_req = (req.earliest_departure_utc - self.epoch_utc).total_seconds()
        f = Flight(req, route, t_req, t_dep, cause, blocker, route is not options_[0], p_o, p_d,
                   options_[0].flight_time_s)
        self.pads.book(req.origin_id, p_o, t_dep, up)
        self.pads.book(req.dest_id, p_d, f.arrival_s, down)
        slot = len(self.committed)
        track = f.track
        self.index.add(slot, track, keys)
        self.committed.append(f)
        self.tracks.append(track)
        self.keys.append(keys)
        self.columns.append((up, down))
        return slot

    def remove(self, slot: int) -> Flight:
        """Take the flight of ``slot`` out of the pads and the index (its slot stays, empty)."""
        f = self.committed[slot]
        assert f is not None
        up, down = self.columns[slot]
        self.pads.unbook(f.request.origin_id, f.origin_pad, f.departure_s, up)
        self.pads.unbook(f.request.dest_id, f.dest_pad, f.arrival_s, down)
        self.index.remove(slot, self.keys[slot])
        self.committed[slot] = None
        return f

    def restore(self, slot: int, f: Flight) -> None:
        """Put ``f``, removed from ``slot``, back."""
        up, down = self.columns[slot]
        self.pads.book(f.request.origin_id, f.origin_pad, f.departure_s, up)
        self.pads.book(f.request.dest_id, f.dest_pad, f.arrival_s, down)
        self.index.add(slot, self.tracks[slot], self.keys[slot])
        self.committed[slot] = f


def resolve(requests: Sequence[FlightRequest], library: RouteLibrary, vertiports: Sequence,
            options: ResolveOptions | None = None, epoch_utc: pd.Timestamp | None = None,
            progress: Callable[[int, int], None] | None = None) -> Resolution:
    """Deconflict ``requests`` over the routes of ``library`` (module docstring). ``vertiports``: the
    sites (``id``, ``lat``, ``lon``, ``pads``); ``epoch_utc``: time zero (default the earliest request,
    floored to the hour)."""
    o = options or ResolveOptions()
    t_start = time.perf_counter()
    if epoch_utc is None:
        epoch_utc = min(r.earliest_departure_utc for r in requests).floor("h")
    state = _Deconflictor(library, vertiports, o, epoch_utc)
    sequence: list[int] = []                            # the slots in commit order
    unscheduled = []
    ordered = _order(requests)
    for n_done, req in enumerate(ordered):
        placed = state.place(req)
        if isinstance(placed, str):
            unscheduled.append(Unscheduled(req, placed))
            continue
        sequence.append(state.commit(req, placed))
        if progress is not None:
            progress(n_done + 1, len(ordered))
    swaps = _swap_pass(state, sequence) if o.swap_blocked else (0, 0)
    flights = tuple(state.committed[k] for k in sequence)
    return Resolution(epoch_utc, flights, tuple(unscheduled), state.tried, state.checks,
                      time.perf_counter() - t_start, state.replanning, swaps[0], swaps[1])


def _swap_pass(state: _Deconflictor, sequence: list[int]) -> tuple[int, int]:
    """The search over orderings inside each group of two conflicting flights: a flight delayed by the
    separation from a committed flight of its own priority (``conflict_with``) and that flight are taken
    out and placed again the other way round; the new pair is kept when its summed arrival delay is
    smaller by at least one delay step, else the old pair is put back. Each flight placed is checked
    against every committed flight, before and after it, so the separation holds either way.
    ``sequence`` (the slots in commit order) is updated in place; returns (pairs tried, pairs swapped)."""
    tried = kept = 0
    pos = {state.committed[k].request.flight_id: i for i, k in enumerate(sequence)}
    for i in range(len(sequence)):
        f = state.committed[sequence[i]]
        if f is None or "separation" not in f.cause or f.conflict_with not in pos:
            continue
        j = pos[f.conflict_with]
        b = state.committed[sequence[j]]
        if b is None or b.request.priority != f.request.priority or j >= i:
            continue
        tried += 1
        slot_f, slot_b = sequence[i], sequence[j]
        old_f, old_b = state.remove(slot_f), state.remove(slot_b)
        before = old_f.arrival_delay_s + old_b.arrival_delay_s
        placed_f = state.place(f.request)
        new_f = state.commit(f.request, placed_f) if not isinstance(placed_f, str) else None
        placed_b = state.place(b.request) if new_f is not None else "not tried"
        new_b = state.commit(b.request, placed_b) if not isinstance(placed_b, str) else None
        after = (state.committed[new_f].arrival_delay_s + state.committed[new_b].arrival_delay_s
                 if new_f is not None and new_b is not None else math.inf)
        if after <= before - state.o.delay_step_s + 1e-6:
            kept += 1
            sequence[j], sequence[i] = new_f, new_b          # f now goes first, in b's place
            pos[f.request.flight_id], pos[b.request.flight_id] = j, i
            continue
        for new in (new_b, new_f):
            if new is not None:
                state.remove(new)
        state.restore(slot_b, old_b)
        state.restore(slot_f, old_f)
    return tried, kept
