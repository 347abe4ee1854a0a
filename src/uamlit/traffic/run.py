"""A traffic scenario end to end: requests -> deconflicted flights -> files -> the separation re-proven.

:func:`run_traffic` resolves the requests (:func:`uamlit.traffic.resolve.resolve`), writes the flights and
their tracks as flown, then reads ``tracks.csv`` back, as anyone re-checking it would, and proves the
separation of every pair of flights with the exact check on Dask workers
(:func:`uamlit.traffic.separation.check_separation`). Every file is written in a staging folder and moved
into ``out`` only when all are written (:func:`uamlit.io.staged_dir`): a failed run leaves nothing.

The files:

* ``schedule.csv``: the requests (:func:`uamlit.traffic.demand.write_schedule`);
* ``flights.csv``: one row per request (:data:`FLIGHT_COLUMNS`): requested and actual departure, delay
  and its cause, altitude, flight time, energy, pads, the track's margin, or why it is not flown;
* ``tracks.csv``: every flight as flown, at its track's points (:data:`TRACK_COLUMNS`: flight id, UTC
  time to the millisecond, latitude and longitude to 1e-7 deg, altitude AMSL to the cm), linear in time
  between them; with ``flights.csv``'s ``track_margin_m`` what a re-check needs;
* ``pairs.csv``: per pair of flights that can come near each other, the closest approach in 3D, the
  smallest horizontal distance while vertically within the minimum outside shared terminal areas, and the
  time separation is lost (0 everywhere in a result);
* ``summary.json``: the counts, delays and separation (deterministic); ``timings.json``: run times;
* ``traffic.czml`` (Cesium) and ``traffic_map.html`` (an animated folium map), unless turned off.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import pandas as pd

from uamlit.io import atomic_write_text, json_safe, staged_dir
from uamlit.traffic.demand import FlightRequest, write_schedule
from uamlit.traffic.resolve import Resolution, ResolveOptions, resolve
from uamlit.traffic.routes import RouteLibrary
from uamlit.traffic.separation import SeparationReport, check_separation
from uamlit.trajectory.flown import FlownTrack

__all__ = ["TrafficOptions", "TrafficRun", "FLIGHT_COLUMNS", "TRACK_COLUMNS", "flights_frame", "tracks_frame",
           "read_tracks", "run_traffic", "traffic_summary", "read_traffic", "traffic_dir", "flight_sites",
           "study_point", "capacity_schedules", "capacity_curve", "demand_at_median_delay", "NASA_DELAY_CHANGE_PCT",
           "rule_variants", "rule_sensitivity", "sensitivity_table", "study_row", "study_points",
           "submit_study_points", "gather_study_points", "capacity_table", "traffic_client"]

FLIGHT_COLUMNS: tuple[str, ...] = (
    "flight_id", "origin_id", "dest_id", "priority", "status", "reason", "requested_departure_utc",
    "departure_utc", "arrival_utc", "delay_s", "arrival_delay_s", "cause", "conflict_with", "altitude_m", "altitude_changed",
    "flight_time_s", "energy_MJ", "origin_pad", "dest_pad", "track_margin_m", "certified")
TRACK_COLUMNS: tuple[str, ...] = ("flight_id", "time_utc", "lat", "lon", "alt_amsl_m")


@dataclass(frozen=True)
class TrafficOptions:
    """A traffic run: the deconfliction's options, the pictures, and the Dask workers of the check."""

    resolve: ResolveOptions = field(default_factory=ResolveOptions)
    #: Write ``traffic.czml`` and ``traffic_map.html``.
    pictures: bool = True
    #: The animated map's step, s.
    map_step_s: float = 30.0
    #: Worker processes of the ``LocalCluster`` (ignored with ``scheduler``); 0: no cluster.
    workers: int = 2
    #: Address of a running Dask scheduler, or None.
    scheduler: str | None = None


@dataclass(frozen=True, eq=False)
class TrafficRun:
    resolution: Resolution
    separation: SeparationReport
    summary: dict
    out_dir: Path | None


def _utc(epoch: pd.Timestamp, s: float) -> pd.Timestamp:
    return epoch + pd.to_timedelta(round(float(s) * 1000.0), unit="ms")


def _iso(t: pd.Timestamp) -> str:
    return t.strftime("%Y-%m-%dT%H:%M:%S.") + f"{t.microsecond // 1000:03d}Z"


def flights_frame(res: Resolution) -> pd.DataFrame:
    """One row per request (:data:`FLIGHT_COLUMNS`), in flight-id order."""
    rows = []
    for f in res.flights:
        r, q = f.route, f.request
        rows.append({"flight_id": q.flight_id, "origin_id": q.origin_id, "dest_id": q.dest_id,
                     "priority": int(q.priority), "status": "flown", "reason": "",
                     "requested_departure_utc": _iso(_utc(res.epoch_utc, f.requested_s)),
                     "departure_utc": _iso(_utc(res.epoch_utc, f.departure_s)),
                     "arrival_utc": _iso(_utc(res.epoch_utc, f.arrival_s)),
                     "delay_s": round(f.delay_s, 3), "arrival_delay_s": round(f.arrival_delay_s, 3), "cause": f.cause, "conflict_with": f.conflict_with,
                     "altitude_m": r.altitude_m, "altitude_changed": bool(f.altitude_changed),
                     "flight_time_s": round(r.flight_time_s, 3), "energy_MJ": round(r.energy_MJ, 3),
                     "origin_pad": f.origin_pad + 1, "dest_pad": f.dest_pad + 1,
                     "track_margin_m": r.track.margin_m, "certified": bool(r.certified)})
    for u in res.unscheduled:
        q = u.request
        rows.append({"flight_id": q.flight_id, "origin_id": q.origin_id, "dest_id": q.dest_id,
                     "priority": int(q.priority), "status": "not flown", "reason": u.reason,
                     "requested_departure_utc": _iso(q.earliest_departure_utc)})
    return pd.DataFrame(rows, columns=list(FLIGHT_COLUMNS)).sort_values("flight_id", kind="stable") \
        .reset_index(drop=True)


def tracks_frame(res: Resolution) -> pd.DataFrame:
    """Every flight's track as flown at its points (:data:`TRACK_COLUMNS`), by flight id then time."""
    from uamlit.data.geo import to_latlon

    parts = []
    for f in sorted(res.flights, key=lambda f: f.request.flight_id):
        tr = f.track
        lat, lon = to_latlon(tr.east_m, tr.north_m)
        ms = np.round(tr.t_s * 1000.0).astype(np.int64)
        parts.append(pd.DataFrame({
            "flight_id": f.request.flight_id,
            "time_utc": [_iso(res.epoch_utc + pd.to_timedelta(int(x), unit="ms")) for x in ms],
            "lat": np.round(lat, 7), "lon": np.round(lon, 7), "alt_amsl_m": np.round(tr.alt_m, 2)}))
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=list(TRACK_COLUMNS))


def read_tracks(tracks: pd.DataFrame | str | Path, flights: pd.DataFrame | str | Path,
                epoch_utc: pd.Timestamp | None = None) -> tuple[dict[str, FlownTrack], pd.Timestamp]:
    """The tracks of ``tracks.csv`` as :class:`FlownTrack` (EPSG:32118, s after ``epoch_utc``, default
    the first time floored to the hour) with the margins of ``flights.csv``, as a re-check reads them."""
    from uamlit.data.geo import to_planar

    tr = pd.read_csv(tracks) if isinstance(tracks, (str, Path)) else tracks
    fl = pd.read_csv(flights) if isinstance(flights, (str, Path)) else flights
    margin = dict(zip(fl["flight_id"].astype(str), fl["track_margin_m"]))
    times = pd.to_datetime(tr["time_utc"], utc=True)
    if epoch_utc is None:
        epoch_utc = times.min().floor("h")
    t = (times - epoch_utc).dt.total_seconds().to_numpy()
    east, north = to_planar(tr["lat"].to_numpy(float), tr["lon"].to_numpy(float))
    out = {}
    ids = tr["flight_id"].astype(str).to_numpy()
    for fid in pd.unique(ids):
        k = ids == fid
        out[str(fid)] = FlownTrack(t[k], east[k], north[k], tr["alt_amsl_m"].to_numpy(float)[k], float(margin[fid]))
    return out, epoch_utc


def flight_sites(flights: pd.DataFrame, vertiports: Sequence) -> dict[str, dict[str, tuple[float, float]]]:
    """Per flown flight of a flights table, its vertiports' EPSG:32118 points by id (what
    :func:`uamlit.traffic.separation.check_separation` takes for the terminal areas)."""
    from uamlit.data.geo import to_planar

    xy = {}
    for v in vertiports:
        e, n = to_planar(np.array([v.lat]), np.array([v.lon]))
        xy[v.id] = (float(e[0]), float(n[0]))
    flown = flights[flights["status"] == "flown"]
    return {str(r.flight_id): {r.origin_id: xy[r.origin_id], r.dest_id: xy[r.dest_id]}
            for r in flown.itertuples(index=False)}


def _pct(x: pd.Series, q: float) -> float | None:
    return None if x.empty else round(float(np.percentile(x.to_numpy(float), q)), 1)


def traffic_summary(flights: pd.DataFrame, sep: SeparationReport, vertiports: Sequence) -> dict[str, Any]:
    """The deterministic summary of a run: counts, delays (s) and their causes, the separation proven."""
    flown = flights[flights["status"] == "flown"]
    d = flown["delay_s"].astype(float)
    pairs = sep.pairs
    return json_safe({
        "flights_requested": int(len(flights)), "flights_flown": int(len(flown)),
        "flights_not_flown": int((flights["status"] != "flown").sum()),
        "vertiports": int(len({*flown["origin_id"], *flown["dest_id"]})),
        "vertiports_in_file": len(vertiports),
        "delay_median_s": _pct(d, 50), "delay_p95_s": _pct(d, 95),
        "delay_max_s": None if d.empty else round(float(d.max()), 1),
        "delay_mean_s": None if d.empty else round(float(d.mean()), 1),
        "delayed_share": None if d.empty else round(float((d > 0).mean()), 4),
        "arrival_delay_median_s": _pct(flown["arrival_delay_s"].astype(float), 50),
        "arrival_delay_p95_s": _pct(flown["arrival_delay_s"].astype(float), 95),
        "causes": {str(k): int(v) for k, v in flown["cause"].value_counts().sort_index().items()},
        "altitude_changed": int(flown["altitude_changed"].astype(bool).sum()),
        "flights_on_certified_routes": int(flown["certified"].astype(bool).sum()),
        "altitudes": {f"{k:g}": int(v) for k, v in flown["altitude_m"].value_counts().sort_index().items()},
        "pairs_overlapping_in_time": sep.n_pairs_overlapping, "pairs_checked_exactly": sep.n_pairs_checked,
        "losses_of_separation": sep.n_losses,
        "min_distance_m": None if pairs.empty else round(float(pairs["min_distance_m"].min()), 1),
        "min_horizontal_en_route_m": None if pairs.empty else round(float(pairs["min_horizontal_m"].min()), 1),
        "track_margin_max_m": None if flown.empty else round(float(flown["track_margin_m"].max()), 2),
        "span_utc": [None if flown.empty else str(flown["departure_utc"].min()),
                     None if flown.empty else str(flown["arrival_utc"].max())],
    })


def traffic_client(options: TrafficOptions):
    """A context manager giving the Dask client of ``options`` (a ``LocalCluster`` of ``workers``
    single-threaded processes, or ``Client(scheduler)``), or None for ``workers`` 0."""
    from contextlib import nullcontext

    if options.scheduler:
        from dask.distributed import Client

        return Client(options.scheduler)
    if options.workers <= 0:
        return nullcontext(None)
    from dask.distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=options.workers, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    return Client(cluster)


def run_traffic(requests: Sequence[FlightRequest], library: RouteLibrary, vertiports: Sequence,
                out_dir: str | Path | None = None, options: TrafficOptions | None = None,
                progress: Callable[[str], None] | None = None, client=None) -> TrafficRun:
    """Resolve, write and re-prove (module docstring). Without ``out_dir`` nothing is written. ``client``:
    the Dask client of the proof (default: :func:`traffic_client` of ``options``)."""
    o = options or TrafficOptions()
    say = progress or (lambda s: None)
    t0 = time.perf_counter()
    step = max(1, len(requests) // 10)

    def tick(i: int, n: int) -> None:
        if i % step == 0 or i == n:
            say(f"deconflicted {i}/{n} flights ({time.perf_counter() - t0:.0f} s)")

    res = resolve(requests, library, vertiports, o.resolve, progress=tick)
    flights = flights_frame(res)
    tracks = tracks_frame(res)
    t1 = time.perf_counter()
    say(f"re-proving the separation of {len(res.flights)} flights from tracks.csv")
    tr, _ = read_tracks(tracks, flights, res.epoch_utc)
    if client is not None:
        sep = check_separation(tr, flight_sites(flights, vertiports), o.resolve.separation, client=client)
    else:
        with traffic_client(o) as own:
            sep = check_separation(tr, flight_sites(flights, vertiports), o.resolve.separation, client=own)
    t2 = time.perf_counter()
    summary = traffic_summary(flights, sep, vertiports)
    summary["pairs_swapped"] = {"tried": res.n_swaps_tried, "kept": res.n_swaps_kept}
    summary["options"] = json_safe(asdict(o.resolve))
    if out_dir is not None:
        with staged_dir(out_dir) as tmp:
            write_schedule(requests, tmp / "schedule.csv")
            flights.to_csv(tmp / "flights.csv", index=False)
            tracks.to_csv(tmp / "tracks.csv", index=False)
            sep.pairs.round(3).to_csv(tmp / "pairs.csv", index=False)
            atomic_write_text(tmp / "summary.json", json.dumps(summary, indent=2) + "\n")
            if o.pictures and len(tracks):
                from uamlit.report.exports import traffic_czml
                from uamlit.report.maps import traffic_map

                tz = tracks.assign(time_utc=pd.to_datetime(tracks["time_utc"], utc=True))
                fz = flights[flights["status"] == "flown"]
                atomic_write_text(tmp / "traffic.czml", traffic_czml(tz, fz))
                traffic_map(tz, vertiports, o.map_step_s, fz).save(str(tmp / "traffic_map.html"))
            timings = {"resolve_s": round(res.runtime_s, 2), "replanning_s": round(res.replanning_s, 2),
                       "check_s": round(t2 - t1, 2),
                       "total_s": round(time.perf_counter() - t0, 2), "candidates_tried": res.n_candidates_tried,
                       "exact_checks_while_resolving": res.n_exact_checks,
                       "per_flight_ms": round(1000.0 * (time.perf_counter() - t0) / max(len(requests), 1), 1)}
            atomic_write_text(tmp / "timings.json", json.dumps(timings, indent=2) + "\n")
    return TrafficRun(res, sep, summary, None if out_dir is None else Path(out_dir))


#: The committed run's folder under the results folder.
TRAFFIC_SUBDIR = "traffic"


def traffic_dir(results_dir: str | Path | None = None) -> Path:
    """The traffic run under a results folder (default the committed ``data/results``)."""
    from uamlit.studies.results import results_dir as base

    return base(results_dir) / TRAFFIC_SUBDIR


def read_traffic(results_dir: str | Path | None = None, folder: str | Path | None = None) -> dict[str, Any]:
    """A run's files: ``flights``, ``tracks``, ``pairs`` (frames), ``summary`` and ``timings`` (dicts),
    from ``folder``, else the traffic folder of ``results_dir`` (default: the committed run)."""
    p = Path(folder) if folder is not None else traffic_dir(results_dir)
    if not (p / "flights.csv").exists():
        raise FileNotFoundError(f"no traffic run at {p}: run `uamlit traffic --generate ... --out {p}` (README)")
    return {"flights": pd.read_csv(p / "flights.csv"), "tracks": pd.read_csv(p / "tracks.csv"),
            "pairs": pd.read_csv(p / "pairs.csv"), "summary": json.loads((p / "summary.json").read_text()),
            "timings": json.loads((p / "timings.json").read_text())}



def study_point(requests: Sequence[FlightRequest], library: RouteLibrary, vertiports: Sequence,
                options: ResolveOptions | None = None) -> dict[str, Any]:
    """One point of a study: ``requests`` deconflicted and the separation of the result proven from its
    tracks as written (as :func:`run_traffic` does, without files): the counts and delays, one row."""
    o = options or ResolveOptions()
    res = resolve(requests, library, vertiports, o)
    fl = flights_frame(res)
    tr, _ = read_tracks(tracks_frame(res), fl, res.epoch_utc)
    return study_row(fl, check_separation(tr, flight_sites(fl, vertiports), o.separation))


def study_row(flights: pd.DataFrame, sep: SeparationReport) -> dict[str, Any]:
    """The row of a study for a deconflicted schedule (``flights_frame``) and its proof."""
    d = flights.loc[flights["status"] == "flown", "delay_s"].astype(float)
    return {"flights": len(flights), "flown": int(len(d)),
            "delay_median_s": _pct(d, 50), "delay_p95_s": _pct(d, 95),
            "delay_mean_s": None if d.empty else round(float(d.mean()), 1),
            "total_delay_s": round(float(d.sum()), 1),
            "delayed_share": None if d.empty else round(float((d > 0).mean()), 4), "losses": sep.n_losses}


def submit_study_points(points: Sequence[tuple], library: RouteLibrary, vertiports: Sequence, client=None):
    """Start :func:`study_point` of each ``(requests, options)`` on the Dask ``client``'s workers (one task
    each: the points are independent) and return at once; :func:`gather_study_points` collects them. With
    no client nothing starts: the points are computed when gathered."""
    if client is None:
        return ("serial", list(points), library, list(vertiports))
    lib, sites = client.scatter([library, list(vertiports)], broadcast=True)
    return ("dask", [client.submit(study_point, r, lib, sites, o, pure=False) for r, o in points], client)


def gather_study_points(pending) -> list[dict]:
    """The rows of :func:`submit_study_points`, in its order."""
    if pending[0] == "serial":
        _, points, library, vertiports = pending
        return [study_point(r, library, vertiports, o) for r, o in points]
    _, futures, client = pending
    return client.gather(futures)


def study_points(points: Sequence[tuple], library: RouteLibrary, vertiports: Sequence, client=None) -> list[dict]:
    """:func:`study_point` of each ``(requests, options)``, on the Dask ``client``'s workers when given."""
    return gather_study_points(submit_study_points(points, library, vertiports, client))


def capacity_schedules(vertiports: Sequence, library: RouteLibrary, rates_per_hour: Sequence[float],
                       hours: float = 1.0, seed: int = 1,
                       start_utc: str = "2026-06-01T12:00:00Z") -> list[list[FlightRequest]]:
    """The schedules of :func:`capacity_curve`: ``hours`` at each rate, drawn with ``seed``."""
    from uamlit.traffic.demand import DemandOptions, generate_schedule

    return [generate_schedule(vertiports, library.pairs(),
                              DemandOptions(flights_per_hour=float(rate), hours=hours, seed=seed, start_utc=start_utc))
            for rate in rates_per_hour]


def capacity_curve(library: RouteLibrary, vertiports: Sequence, rates_per_hour: Sequence[float],
                   hours: float = 1.0, seed: int = 1, options: ResolveOptions | None = None,
                   start_utc: str = "2026-06-01T12:00:00Z", client=None) -> pd.DataFrame:
    """Median and p95 delay against demand: for each rate a schedule of ``hours`` drawn with ``seed``
    (:func:`capacity_schedules`), deconflicted, and the separation of its flights proven (the ``losses``
    column): :func:`study_point`, on ``client``'s workers when given. One row per rate; deterministic."""
    o = options or ResolveOptions()
    schedules = capacity_schedules(vertiports, library, rates_per_hour, hours, seed, start_utc)
    return capacity_table(rates_per_hour, study_points([(r, o) for r in schedules], library, vertiports, client))


def capacity_table(rates_per_hour: Sequence[float], rows: Sequence[dict[str, Any]]) -> pd.DataFrame:
    """The table of :func:`capacity_curve` from the :func:`study_point` row of each rate."""
    return pd.DataFrame([{"flights_per_hour": float(rate), **row} for rate, row in zip(rates_per_hour, rows)])


def demand_at_median_delay(curve: pd.DataFrame, delay_s: float = 300.0) -> float | None:
    """The demand (flights per hour) at which the median delay of ``curve`` first reaches ``delay_s``,
    interpolated linearly between the rates measured; None if it never does."""
    c = curve.sort_values("flights_per_hour")
    x, y = c["flights_per_hour"].to_numpy(float), c["delay_median_s"].to_numpy(float)
    for k in range(len(x)):
        if y[k] >= delay_s:
            if k == 0:
                return float(x[0])
            return float(x[k - 1] + (delay_s - y[k - 1]) * (x[k] - x[k - 1]) / (y[k] - y[k - 1]))
    return None


#: The sensitivity of the total delay to the rules in NASA's UAM study of 20 vertiports around Dallas-Fort
#: Worth over two hours (C. S. Bosson and T. A. Lauderdale, "Simulation Evaluations of an Autonomous Urban
#: Air Mobility Network Management and Separation Service", AIAA Aviation Forum, 2018, its abstract): the
#: change of the total delay, %, when the horizontal separation goes from 0.3 to 0.1 NM and when the
#: vertiport's temporal separation goes from 60 to 45 s. It reports no loss of separation.
NASA_DELAY_CHANGE_PCT: dict[str, float] = {"horizontal 0.3 -> 0.1 NM": -7.3, "pad slot 60 -> 45 s": -28.4}


def rule_variants(options: ResolveOptions | None = None) -> dict[str, ResolveOptions]:
    """The rules of :func:`rule_sensitivity`: the given ones (``baseline``) and each change of
    :data:`NASA_DELAY_CHANGE_PCT`."""
    from dataclasses import replace

    o = options or ResolveOptions()
    return {"baseline": o,
            "horizontal 0.3 -> 0.1 NM": replace(o, separation=replace(o.separation, horizontal_m=round(0.1 * 1852.0, 1))),
            "pad slot 60 -> 45 s": replace(o, separation=replace(o.separation, pad_slot_s=45.0))}


def rule_sensitivity(requests: Sequence[FlightRequest], library: RouteLibrary, vertiports: Sequence,
                     options: ResolveOptions | None = None, client=None,
                     baseline: dict[str, Any] | None = None) -> pd.DataFrame:
    """The total delay of ``requests`` under the rules of :func:`rule_variants` (the same schedule
    deconflicted again and its separation proven: :func:`study_point`, on ``client``'s workers when
    given), with the change in % beside NASA's (:func:`sensitivity_table`). ``baseline``: the
    :func:`study_row` of the given rules when already computed (a run's own), else it is computed too."""
    variants = rule_variants(options)
    todo = [(n, v) for n, v in variants.items() if not (n == "baseline" and baseline is not None)]
    rows = dict(zip([n for n, _ in todo], study_points([(requests, v) for _, v in todo], library, vertiports, client)))
    return sensitivity_table({"baseline": baseline, **rows} if baseline is not None else rows)


def sensitivity_table(rows: dict[str, dict[str, Any]]) -> pd.DataFrame:
    """The :func:`study_row` of each rule of :func:`rule_variants` (by name, ``baseline`` first) as the
    table of :func:`rule_sensitivity`: total delay, its change in % and NASA's."""
    names = ["baseline"] + [n for n in rows if n != "baseline"]
    keys = ("flights", "flown", "total_delay_s", "delay_median_s", "losses")
    df = pd.DataFrame([{"rules": n, **{k: rows[n][k] for k in keys}} for n in names])
    base = float(df.loc[0, "total_delay_s"])
    df["change_pct"] = [None if k == 0 or base == 0 else round(100.0 * (x - base) / base, 1)
                        for k, x in enumerate(df["total_delay_s"])]
    df["nasa_change_pct"] = [NASA_DELAY_CHANGE_PCT.get(n) for n in df["rules"]]
    return df
