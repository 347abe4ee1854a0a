"""The atlas (issue 23): every ordered pair of vertiports at every cruise altitude, planned with GCS-OCP
on Dask, as one GeoParquet route library.

**Tasks.** :func:`atlas_tasks` lists every ordered pair of distinct vertiports at every altitude in a
deterministic order -- altitude first, then origin, then destination, each in the order given -- and
each task has a stable key ``<altitude>/<origin id>/<destination id>`` (e.g. ``136/jfk/laguardia``).
:func:`atlas_chunks` cuts the list into chunks of ``chunk_size`` consecutive tasks (so a chunk holds one
altitude as far as possible); a chunk's key is its index and a hash of its tasks, the planning
configuration, the building file's content and the code version (:func:`uamlit.batch.code_version`): a
change of any of them plans the chunk again.

**Workers.** :func:`plan_chunk` runs on a worker: it takes the building data from the per-process cache
of :mod:`uamlit.batch` (loaded once per worker process) and plans each pair with
``pipeline.plan(scenario, buildings, "gcs-ocp", config)`` -- verified as flown and certified as any
flight. A pair that cannot be flown is a row with its reason (:func:`reason_of`: ``outside the data``,
``inside an obstacle``, ``enclosed``, ``cut off``, ``narrow passage``, ...; the solver's ``dnc: ...``),
never a gap. *Shared between pairs*: the imports and the building data, per worker process (measured
by ``benchmarks/bench_atlas.py``: 1.6x against a fresh process per flight on short harbour routes).
Sharing more was measured too: the obstacles of one altitude over the whole data
(``footprints_at_altitude``) cost about 14 ms per flight and a corridor's obstacles about 20 ms, 0.1 %
of the median flight (5-13 s), so they are not shared: the plans stay exactly those of ``uamlit plan``.

**Runs.** :func:`run_atlas` submits the chunks that are not yet in ``out_dir/parts/`` to Dask (a
``LocalCluster`` of single-threaded worker processes, or ``Client(scheduler)``); the client writes each
finished chunk atomically to ``out_dir/parts/<key>.parquet``, so a rerun (after an interruption, a lost
worker, a deleted part) plans only what is missing. A lost worker's chunk is rerun by Dask on another
worker. At the end it writes, each atomically:

* ``routes.parquet``: GeoParquet (EPSG:4326), one row per task in task order (:data:`ROUTE_COLUMNS`),
  the geometry the 4D track as flown (a LineString Z of lon, lat, altitude AMSL in m: the re-simulated
  flight of :func:`uamlit.trajectory.flown.flown_track`, linear in time between its points, simplified in
  time to ``simplify_m``) with its times (``track_t_s``, s after departure) and ``track_margin_m``, the
  distance within which the flight as flown and the solved one stay of the track at every instant (the
  traffic's separation adds it). **Deterministic**: it holds no
  run time, and the same inputs give the same file, byte for byte;
* ``summary.csv``: per altitude, the counts of ``ok`` and of each reason a pair is not flown, the median
  and p95 of the flight time (deterministic too);
* ``timings.csv``: what varies between runs, one row per task (:data:`TIMING_COLUMNS`: run time, CPU
  time, the stage times, IPOPT time, the worker).

If a chunk fails on the cluster (e.g. every worker that tried it was lost) nothing but the finished parts
is written and :class:`AtlasIncomplete` says so; a rerun resumes.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import socket
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np
import pandas as pd

#: The default cruise altitudes of the atlas, m AMSL: the committed atlas's (``data/results/atlas``), three
#: of the vertiport file's check columns (:data:`uamlit.data.vertiports.ATLAS_ALTITUDES_M`). 200 and 300 m
#: leave most of Manhattan's towers below the 50 m clearance; 450 m is the lowest of the checked levels
#: separated from both by the vertical minimum (137.16 m, :class:`uamlit.traffic.separation.SeparationOptions`),
#: the second traffic layer, with only the supertall towers as obstacles. 136 and 150 m are left out:
#: among Manhattan's towers a pair there can take minutes (East 34th Street to Yankee Stadium at 136 m: 53
#: solves, 747 s, before the solve budget).
DEFAULT_ALTITUDES_M: tuple[float, ...] = (200.0, 300.0, 450.0)

#: The columns of ``routes.parquet`` (besides ``geometry``) and their dtypes, in order.
ROUTE_COLUMNS: dict[str, str] = {
    "key": "string", "altitude_m": "float64", "origin_id": "string", "dest_id": "string",
    "origin_lat": "float64", "origin_lon": "float64", "origin_elev_m": "float64",
    "dest_lat": "float64", "dest_lon": "float64", "dest_elev_m": "float64",
    "status": "string", "reason": "string", "message": "string", "objective": "string",
    "flight_time_s": "float64", "energy_MJ": "float64", "lower_bound_s": "float64", "gap_pct": "float64",
    "energy_lower_bound_MJ": "float64", "straight_km": "float64", "flown_km": "float64",
    "n_solves": "Int64", "stop_reason": "string", "verified": "boolean", "certified": "boolean",
    "n_obstacles": "Int64", "n_regions": "Int64", "min_clearance_m": "float64", "n_track_points": "Int64",
    "track_margin_m": "float64", "track_t_s": "object",
}
#: The columns of ``timings.csv``: what varies between runs.
TIMING_COLUMNS: tuple[str, ...] = ("key", "runtime_s", "cpu_s", "obstacles_s", "iris_s", "gcs_s", "ocp_s",
                                   "ipopt_time_s", "worker")
#: Reasons a pair is not flown, by a phrase of its one-line message (first match wins).
_REASONS: tuple[tuple[str, str], ...] = (
    ("outside the building data", "outside the data"),
    ("outside the New York City area", "outside NYC"),
    ("lies inside obstacle", "inside an obstacle"),
    ("m from the buffered planform", "too close to an obstacle"),
    ("is enclosed by buildings", "enclosed"),
    ("is cut off from", "cut off"),
    ("only through a passage", "narrow passage"),
    ("do not join", "regions do not join"),
    ("does not join", "not joined"),
    ("elevation", "elevation"),
)


class AtlasIncomplete(RuntimeError):
    """Some chunks failed on the cluster: their parts are missing, no routes file was written."""


@dataclass(frozen=True)
class AtlasOptions:
    """How an atlas is run. ``objective`` and ``cost_index_s_per_mj`` as :class:`uamlit.pipeline.PlanConfig`
    takes them; ``workers``: local Dask worker processes (ignored with ``scheduler``, a Dask scheduler
    address such as ``tcp://10.0.0.5:8786``); ``simplify_m``: the tolerance of the tracks written, m."""

    altitudes_m: tuple[float, ...] = DEFAULT_ALTITUDES_M
    objective: str = "time"
    cost_index_s_per_mj: float = 0.0
    chunk_size: int = 8
    workers: int = 2
    scheduler: str | None = None
    simplify_m: float = 2.0
    #: The iteration budget of every GCS-OCP solve; None (default): ``uamlit plan``'s
    #: (:data:`uamlit.pipeline.GCS_OCP_MAX_ITERATIONS`, 400), as the committed atlas
    #: (``data/results/atlas``) was planned.
    max_iterations: int | None = None
    #: The heading guard on demand (:attr:`uamlit.pipeline.PlanConfig.guard_on_demand`), as ``uamlit plan``
    #: and the committed atlas; False (``uamlit atlas --guard-always``) keeps the guard on every solve.
    guard_on_demand: bool = True
    #: The search's solve budget per flight (:attr:`uamlit.pipeline.PlanConfig.max_solves`). Default 6,
    #: below ``uamlit plan``'s 10: among the Manhattan towers a pair can stay 5-30 % above its bound at
    #: every candidate (the bound leaves out the turns), and its 7th to 11th solves, 20-30 s each, changed
    #: nothing measured (the East 34th Street to the West 30th Street heliport at 136 m: 11 solves, 326 s).
    max_solves: int | None = 6
    #: The search's polishing tolerance (:attr:`uamlit.pipeline.PlanConfig.polish_tol`, ``uamlit atlas
    #: --polish-tol``); None (default, as the committed atlas): not done.
    polish_tol: float | None = None

    def __post_init__(self) -> None:
        from uamlit.params import Limits

        alts = tuple(float(h) for h in self.altitudes_m)
        if not alts:
            raise ValueError("the atlas needs at least one altitude")
        if len(set(alts)) != len(alts):
            raise ValueError(f"repeated altitude in {', '.join(f'{h:g}' for h in alts)}")
        for h in alts:
            Limits().check_altitude(h)
        object.__setattr__(self, "altitudes_m", alts)
        if int(self.chunk_size) < 1:
            raise ValueError(f"chunk size must be at least 1, got {self.chunk_size}")
        if self.scheduler is None and int(self.workers) < 1:
            raise ValueError(f"workers must be at least 1, got {self.workers}")
        if self.max_iterations is not None and int(self.max_iterations) < 1:
            raise ValueError(f"the iteration budget must be at least 1, got {self.max_iterations}")
        if self.max_solves is not None and int(self.max_solves) < 1:
            raise ValueError(f"the solve budget must be at least 1, got {self.max_solves}")
        if not (self.simplify_m >= 0 and math.isfinite(self.simplify_m)):
            raise ValueError(f"simplify_m must be a finite number >= 0, got {self.simplify_m}")
        self.plan_config()  # checks the objective and the cost index

    def plan_config(self, base=None):
        """The :class:`uamlit.pipeline.PlanConfig` of every flight: ``base`` (default: the defaults of
        ``uamlit plan``) with this objective and GCS-OCP budget."""
        from uamlit.pipeline import PlanConfig

        config = replace(base or PlanConfig(), objective=self.objective,
                         cost_index_s_per_mj=float(self.cost_index_s_per_mj), guard_on_demand=bool(self.guard_on_demand),
                         max_solves=self.max_solves, polish_tol=self.polish_tol)
        return config if self.max_iterations is None else replace(config, gcs_max_iterations=int(self.max_iterations))


@dataclass(frozen=True)
class AtlasTask:
    """One flight of the atlas: an ordered pair of vertiports at one cruise altitude."""

    altitude_m: float
    origin_id: str
    origin_lat: float
    origin_lon: float
    origin_elev_m: float
    dest_id: str
    dest_lat: float
    dest_lon: float
    dest_elev_m: float

    @property
    def key(self) -> str:
        return f"{self.altitude_m:g}/{self.origin_id}/{self.dest_id}"

    def scenario(self):
        from uamlit.data.scenarios import Scenario

        return Scenario(origin_lat=self.origin_lat, origin_lon=self.origin_lon, altitude_m=self.altitude_m,
                        origin_elev_m=self.origin_elev_m, dest_lat=self.dest_lat, dest_lon=self.dest_lon,
                        dest_elev_m=self.dest_elev_m, origin_id=self.origin_id, name=self.key)


@dataclass(frozen=True)
class AtlasChunk:
    index: int
    key: str
    tasks: tuple[AtlasTask, ...]


def atlas_tasks(vertiports: Sequence[Any], altitudes_m: Iterable[float]) -> list[AtlasTask]:
    """Every ordered pair of distinct vertiports at every altitude: altitude first, then origin, then
    destination, in the given orders. ``vertiports``: objects with ``id``, ``lat``, ``lon`` and
    ``ground_elev_m`` (:class:`uamlit.data.vertiports.Vertiport`)."""
    vs = list(vertiports)
    ids = [str(v.id) for v in vs]
    if len(set(ids)) != len(ids):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        raise ValueError(f"repeated vertiport id(s) {', '.join(dup)}")
    if len(vs) < 2:
        raise ValueError(f"the atlas needs at least 2 vertiports, got {len(vs)}")
    return [AtlasTask(float(h), str(o.id), float(o.lat), float(o.lon), float(o.ground_elev_m),
                      str(d.id), float(d.lat), float(d.lon), float(d.ground_elev_m))
            for h in altitudes_m for o in vs for d in vs if o.id != d.id]


def _digest(payload: Any) -> str:
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()[:16]


def atlas_chunks(tasks: Sequence[AtlasTask], chunk_size: int, config, buildings_path: str | Path,
                 simplify_m: float = AtlasOptions.simplify_m) -> list[AtlasChunk]:
    """``tasks`` in chunks of ``chunk_size`` consecutive tasks, each with its key
    ``<index>-<hash of its tasks, the config, the building file, the code and simplify_m>``."""
    from uamlit.batch import code_version, file_hash
    from uamlit.io import json_safe

    common = {"config": json_safe(asdict(config)), "buildings": file_hash(buildings_path), "code": code_version(),
              "simplify_m": float(simplify_m)}
    out = []
    for i, start in enumerate(range(0, len(tasks), int(chunk_size))):
        chunk = tuple(tasks[start:start + int(chunk_size)])
        key = f"{i:05d}-{_digest({**common, 'tasks': [asdict(t) for t in chunk]})}"
        out.append(AtlasChunk(i, key, chunk))
    return out


# --------------------------------------------------------------------------------------------------
# On a worker
# --------------------------------------------------------------------------------------------------
def plan_chunk(tasks: Sequence[AtlasTask], buildings_path: str | Path, config, simplify_m: float = 2.0) -> list[dict]:
    """Plan every task of a chunk (on a worker): one row per task (:func:`plan_task`), the building data
    loaded once per worker process."""
    from uamlit.batch import cached_buildings

    data = cached_buildings(buildings_path)
    return [plan_task(t, data, config, simplify_m) for t in tasks]


def reason_of(message: str) -> str:
    """The short reason of a one-line planning error (:data:`_REASONS`), else ``planning error``."""
    for phrase, reason in _REASONS:
        if phrase in message:
            return reason
    return "planning error"


def _track(res, simplify_m: float) -> tuple[bytes, list[float], float, float]:
    """The track as flown (:func:`uamlit.trajectory.flown.flown_track`: the re-simulated flight, linear in
    time between its points), simplified in time to ``simplify_m``: (WKB of a LineString Z lon/lat/alt
    AMSL, times in s, flown km of the solved flight, the track's margin in m: the flight as flown and
    the solved one stay within it of the track at every instant, the rounding of the file included)."""
    import shapely
    from pyproj import Geod

    from uamlit.data.geo import to_latlon
    from uamlit.trajectory.flown import flown_track

    traj = res.trajectory
    flown_km = round(float(Geod(ellps="WGS84").line_length(np.asarray(traj.lon, float),
                                                            np.asarray(traj.lat, float))) / 1000.0, 4)
    track = flown_track(traj, res.verification.resimulation, res.prepared.params.vehicle,
                        res.verification).simplified(simplify_m)
    lat, lon = to_latlon(track.east_m, track.north_m)
    coords = np.column_stack([np.round(lon, 7), np.round(lat, 7), np.round(track.alt_m, 2)])
    times = np.round(track.t_s, 2)
    # what rounding the file's numbers adds: 1e-7 deg is at most 1.1 cm, the altitude 5 mm, and the
    # times 5 ms at the flight's top speed
    speed = float(np.max(np.linalg.norm(np.diff(track.xyz, axis=0), axis=1) / np.diff(track.t_s)))
    rounding = 0.011 * math.sqrt(2.0) + 0.005 + 0.005 * speed
    margin = math.ceil((track.margin_m + rounding) * 100.0) / 100.0
    return shapely.to_wkb(shapely.LineString(coords)), [float(x) for x in times], flown_km, margin


def _empty_row(task: AtlasTask, config) -> dict:
    from uamlit.data.geo import geodesic_distance_m
    from uamlit.pipeline import config_objective

    row: dict[str, Any] = {c: None for c in ROUTE_COLUMNS}
    row.update({c: getattr(task, c) for c in ("altitude_m", "origin_id", "origin_lat", "origin_lon", "origin_elev_m",
                                               "dest_id", "dest_lat", "dest_lon", "dest_elev_m")})
    row["key"] = task.key
    row["objective"] = config_objective(config)
    row["straight_km"] = round(geodesic_distance_m(task.origin_lat, task.origin_lon, task.dest_lat,
                                                   task.dest_lon) / 1000.0, 4)
    row.update({c: None for c in TIMING_COLUMNS if c != "key"})
    row["track_wkb"] = None
    return row


def plan_task(task: AtlasTask, buildings, config, simplify_m: float = 2.0) -> dict:
    """One row of the atlas: the pair planned with ``pipeline.plan(..., "gcs-ocp", config)``; a pair that
    cannot be planned is a row with ``status`` ``not_flyable`` (a one-line :class:`PlanningError` or
    ``ValueError``: ``reason`` short, ``message`` the line) or ``error`` (anything else)."""
    from uamlit.pipeline import plan
    from uamlit.trajectory.algorithm1 import certified

    t0, c0 = time.perf_counter(), time.process_time()
    row = _empty_row(task, config)
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    try:
        res = plan(task.scenario(), buildings, "gcs-ocp", config)
    except ValueError as exc:          # PlanningError and the scenario's own checks: one line
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        row.update(status="not_flyable", reason=reason_of(msg), message=msg)
    except Exception as exc:  # noqa: BLE001 - recorded as a row, the atlas goes on
        row.update(status="error", reason=type(exc).__name__, message=f"{type(exc).__name__}: {exc}".splitlines()[0])
    else:
        r = res.row()
        ok = res.status == "ok"
        row.update({k: r.get(k) for k in ("flight_time_s", "energy_MJ", "lower_bound_s", "gap_pct",
                                          "energy_lower_bound_MJ", "n_solves", "n_obstacles", "n_regions",
                                          "min_clearance_m", "ipopt_time_s", "obstacles_s", "iris_s", "gcs_s",
                                          "ocp_s")})
        row.update(status=res.status, reason="ok" if ok else res.status_reason,
                   message=None if ok else res.status_reason, stop_reason=res.stop_reason,
                   verified=None if res.verification is None else bool(res.verification.passed),
                   certified=bool(ok and res.lower_bound_s is not None
                                  and certified(res.flight_time_s, res.lower_bound_s, config.certificate_tolerance)))
        if res.trajectory is not None and res.verification is not None:
            wkb, times, flown, margin = _track(res, simplify_m)
            row.update(track_wkb=wkb, track_t_s=times, flown_km=flown, n_track_points=len(times),
                       track_margin_m=margin)
    row["runtime_s"] = time.perf_counter() - t0
    row["cpu_s"] = time.process_time() - c0
    return row


# --------------------------------------------------------------------------------------------------
# The run
# --------------------------------------------------------------------------------------------------
def _fmt_s(s: float) -> str:
    s = max(0, int(round(s)))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


class ProgressBar:
    """A text bar of flights done out of the total, with the time elapsed and an estimate of the time
    left (from the rate of the flights planned in this run; skipped chunks count as done)."""

    def __init__(self, total: int, skipped: int = 0, width: int = 30):
        self.total, self.skipped, self.width = int(total), int(skipped), width
        self.done = int(skipped)
        self.t0 = time.perf_counter()

    def update(self, n: int) -> str:
        self.done += int(n)
        return self.line()

    def line(self) -> str:
        frac = self.done / self.total if self.total else 1.0
        fill = int(round(frac * self.width))
        elapsed = time.perf_counter() - self.t0
        planned = self.done - self.skipped
        left = self.total - self.done
        eta = "~" + _fmt_s(elapsed / planned * left) if planned and left else ("0:00" if not left else "?")
        skipped = f", {self.skipped} skipped" if self.skipped else ""
        return (f"[{'#' * fill}{'.' * (self.width - fill)}] {self.done}/{self.total} flights{skipped}, "
                f"{_fmt_s(elapsed)} elapsed, {eta} left")


def _part_frame(rows: list[dict]) -> pd.DataFrame:
    cols = [c for c in ROUTE_COLUMNS] + ["track_wkb"] + [c for c in TIMING_COLUMNS if c != "key"]
    df = pd.DataFrame([{c: r.get(c) for c in cols} for r in rows], columns=cols)
    return _typed(df)


def _typed(df: pd.DataFrame) -> pd.DataFrame:
    types = {**ROUTE_COLUMNS, "track_wkb": "object", "runtime_s": "float64", "cpu_s": "float64",
             "obstacles_s": "float64", "iris_s": "float64", "gcs_s": "float64", "ocp_s": "float64",
             "ipopt_time_s": "float64", "worker": "string"}
    out = df.copy()
    for c, t in types.items():
        if c in out.columns and t != "object":
            out[c] = out[c].astype(t)
    if "track_t_s" in out.columns:
        out["track_t_s"] = [None if v is None or (not isinstance(v, (list, np.ndarray)) and pd.isna(v))
                            else [float(x) for x in v] for v in out["track_t_s"]]
    return out


def write_part(path: Path, rows: list[dict]) -> None:
    from uamlit.io import atomic_write_bytes

    atomic_write_bytes(path, routes_parquet_bytes(_part_frame(rows)))


def read_part(path: Path) -> pd.DataFrame:
    return _typed(pd.read_parquet(path))


def routes_frame(parts: Sequence[pd.DataFrame]):
    """The routes GeoDataFrame (EPSG:4326) of the parts, in their order, without the timing columns."""
    import geopandas as gpd
    import shapely

    df = pd.concat(parts, ignore_index=True) if parts else _part_frame([])
    geom = [None if b is None or (isinstance(b, float) and math.isnan(b)) else shapely.from_wkb(b)
            for b in df["track_wkb"]]
    return gpd.GeoDataFrame(_typed(df[list(ROUTE_COLUMNS)]).reset_index(drop=True), geometry=geom, crs="EPSG:4326")


def timings_frame(parts: Sequence[pd.DataFrame]) -> pd.DataFrame:
    df = pd.concat(parts, ignore_index=True) if parts else _part_frame([])
    return df[list(TIMING_COLUMNS)].reset_index(drop=True)


def _slug(reason: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in str(reason).lower()).strip("_")


def summary_frame(routes: pd.DataFrame) -> pd.DataFrame:
    """Per altitude: pairs, ``ok``, not flown, one count per kind (``n_<kind>``: the reason of a pair that
    is not flyable, the status of one that failed otherwise, e.g. ``n_failed_verification``), and the
    median and p95 of the flight time of the ``ok`` pairs (s). Deterministic (no run time)."""
    kind = routes["reason"].where(routes["status"] == "not_flyable", routes["status"]).astype(str)
    kinds = sorted(set(kind[routes["status"] != "ok"]))
    rows = []
    for h, g in routes.groupby("altitude_m", sort=False):
        ok = g[g["status"] == "ok"]
        t = ok["flight_time_s"].astype(float).to_numpy()
        row = {"altitude_m": float(h), "pairs": len(g), "ok": len(ok), "not_ok": len(g) - len(ok),
               "certified": int(ok["certified"].fillna(False).astype(bool).sum())}
        for r in kinds:
            row[f"n_{_slug(r)}"] = int((kind[g.index][g["status"] != "ok"] == r).sum())
        row["flight_time_median_s"] = round(float(np.median(t)), 3) if t.size else None
        row["flight_time_p95_s"] = round(float(np.percentile(t, 95)), 3) if t.size else None
        e = ok["energy_MJ"].astype(float).to_numpy()
        row["energy_median_MJ"] = round(float(np.median(e)), 3) if e.size else None
        rows.append(row)
    return pd.DataFrame(rows)


@dataclass(frozen=True, eq=False)
class AtlasResult:
    routes: Any              # GeoDataFrame
    summary: pd.DataFrame
    timings: pd.DataFrame
    out_dir: Path
    n_tasks: int
    n_chunks: int
    #: Chunks planned in this run, and chunks found in ``out_dir/parts`` and skipped.
    planned_chunks: tuple[str, ...]
    skipped_chunks: tuple[str, ...]
    wall_s: float


def _validate_buildings(buildings_path) -> Path:
    from uamlit.data.buildings import resolve_buildings_path

    return resolve_buildings_path(buildings_path).resolve()


def run_atlas(vertiports: Sequence[Any], buildings_path: str | Path | None, options: AtlasOptions | None = None,
              out_dir: str | Path = "atlas", progress: Callable[[str], None] | None = None,
              config=None) -> AtlasResult:
    """Plan the atlas of ``vertiports`` on Dask and write ``out_dir`` (see the module docstring); chunks
    already in ``out_dir/parts`` are skipped. ``config``: the base :class:`uamlit.pipeline.PlanConfig`
    (default: ``uamlit plan``'s), with ``options``' objective. Every input is checked before anything
    is written or any worker is started."""
    options = options or AtlasOptions()
    config = options.plan_config(config)
    path = _validate_buildings(buildings_path)
    tasks = atlas_tasks(vertiports, options.altitudes_m)
    chunks = atlas_chunks(tasks, options.chunk_size, config, path, options.simplify_m)
    out = Path(out_dir)
    parts_dir = out / "parts"
    part_path = {c.key: parts_dir / f"{c.key}.parquet" for c in chunks}
    done = {c.key for c in chunks if part_path[c.key].is_file()}
    todo = [c for c in chunks if c.key not in done]
    bar = ProgressBar(len(tasks), sum(len(c.tasks) for c in chunks if c.key in done))
    say = progress or (lambda _line: None)
    say(bar.line())
    t0 = time.perf_counter()
    failures: list[str] = []
    if todo:
        failures = _run_chunks(todo, str(path), config, options, part_path, bar, say)
    if failures:
        raise AtlasIncomplete(f"{len(failures)} of {len(chunks)} chunks failed ({failures[0]}); the "
                              f"{len(chunks) - len(failures)} finished are in {parts_dir}: rerun to plan the rest")
    parts = [read_part(part_path[c.key]) for c in chunks]
    routes = routes_frame(parts)
    timings = timings_frame(parts)
    summary = summary_frame(routes)
    from uamlit.io import atomic_write_bytes, atomic_write_text

    atomic_write_bytes(out / "routes.parquet", routes_parquet_bytes(routes))
    atomic_write_text(out / "summary.csv", summary.to_csv(index=False, lineterminator="\n"))
    atomic_write_text(out / "timings.csv", timings.to_csv(index=False, lineterminator="\n"))
    return AtlasResult(routes, summary, timings, out, len(tasks), len(chunks), tuple(c.key for c in todo),
                       tuple(sorted(done)), time.perf_counter() - t0)


def routes_parquet_bytes(routes) -> bytes:
    """A (Geo)DataFrame as Parquet bytes (a part, or the routes file)."""
    buf = io.BytesIO()
    routes.to_parquet(buf, index=False)
    return buf.getvalue()


def _run_chunks(todo: list[AtlasChunk], path: str, config, options: AtlasOptions, part_path: dict,
                bar: ProgressBar, say: Callable[[str], None]) -> list[str]:
    from dask.distributed import Client, LocalCluster, as_completed

    if options.scheduler:
        cluster, client = None, Client(options.scheduler)
    else:
        # no per-worker memory limit: the largest NLPs (a 14 km Manhattan route through 549 regions at
        # N_cr = 100) need several GB for a few seconds, above Dask's default share of the machine per
        # worker, which would restart the worker and replan its chunk
        cluster = LocalCluster(n_workers=int(options.workers), threads_per_worker=1, processes=True,
                               dashboard_address=None, memory_limit=0)
        client = Client(cluster)
    failures: list[str] = []
    try:
        futures = {client.submit(plan_chunk, c.tasks, path, config, options.simplify_m,
                                 key=f"atlas-{c.key}", pure=False, priority=-c.index): c for c in todo}
        for fut in as_completed(futures):
            c = futures[fut]
            try:
                rows = fut.result()
            except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker: the part stays missing
                failures.append(f"chunk {c.key}: {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}")
                say(f"chunk {c.key} failed: {failures[-1]}")
                continue
            write_part(part_path[c.key], rows)
            say(bar.update(len(c.tasks)))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return failures


def read_routes(path: str | Path):
    """``routes.parquet`` as a GeoDataFrame."""
    import geopandas as gpd

    return gpd.read_parquet(path)


# --------------------------------------------------------------------------------------------------
# What the chapter shows: pair tables and the best altitude per pair
# --------------------------------------------------------------------------------------------------
def vertical_rates(route) -> tuple[float, float]:
    """The mean climb and descent rates of a route as flown, m/s: from its published track (a row of
    ``routes.parquet``), the height climbed over the time from take-off to the first point at cruise
    altitude (within 0.5 m), and the same for the descent from the last point at cruise altitude."""
    z = np.asarray(route.geometry.coords, float)[:, 2]
    t = np.asarray(route["track_t_s"], float)
    level = np.flatnonzero(np.abs(z - float(route["altitude_m"])) <= 0.5)
    if len(level) == 0 or len(t) != len(z):
        raise ValueError(f"route {route['key']}: no track at its cruise altitude")
    top, last = int(level[0]), int(level[-1])
    return float((z[top] - z[0]) / (t[top] - t[0])), float((z[last] - z[-1]) / (t[-1] - t[last]))


def pair_matrix(routes: pd.DataFrame, altitude_m: float, value: str = "flight_time_s") -> pd.DataFrame:
    """Origin x destination table of ``value`` at one altitude (NaN where the pair was not flown), rows
    and columns in the vertiports' order of the routes."""
    order = list(dict.fromkeys(list(routes["origin_id"]) + list(routes["dest_id"])))
    at = routes[(routes["altitude_m"] == float(altitude_m)) & (routes["status"] == "ok")]
    m = at.pivot(index="origin_id", columns="dest_id", values=value).astype(float)
    return m.reindex(index=order, columns=order)


def best_altitudes(routes: pd.DataFrame, reference_m: float | None = None) -> pd.DataFrame:
    """Per ordered pair flown at the reference altitude (default: the lowest of the atlas), the verified
    altitude of least flight time and the time it saves against the reference, s and %. Ties within
    :data:`uamlit.margins.TIME_TIE_S` keep the lower altitude."""
    from uamlit.margins import TIME_TIE_S

    ok = routes[routes["status"] == "ok"]
    ref = float(ok["altitude_m"].min()) if reference_m is None else float(reference_m)
    rows = []
    for (o, d), g in ok.groupby(["origin_id", "dest_id"], sort=False):
        base = g[g["altitude_m"] == ref]
        if base.empty:
            continue
        g = g.sort_values("altitude_m")
        t = g["flight_time_s"].astype(float).to_numpy()
        best = int(np.flatnonzero(t <= t.min() + TIME_TIE_S)[0])
        t_ref = float(base["flight_time_s"].iloc[0])
        rows.append({"origin_id": o, "dest_id": d, "reference_m": ref, "reference_s": t_ref,
                     "best_altitude_m": float(g["altitude_m"].iloc[best]), "best_s": float(t[best]),
                     "saved_s": t_ref - float(t[best]), "saved_pct": 100.0 * (t_ref - float(t[best])) / t_ref})
    return pd.DataFrame(rows)


#: Where the committed atlas lives, under the results folder (``uamlit atlas ... --out data/results/atlas``).
ATLAS_SUBDIR = "atlas"


def read_atlas(folder: str | Path | None = None):
    """The committed atlas: its routes (GeoDataFrame) and its per-altitude summary, from
    ``<results>/atlas/`` (``folder``, or the committed ``data/results``)."""
    from uamlit.studies.results import results_dir

    base = results_dir(folder) / ATLAS_SUBDIR
    path = base / "routes.parquet"
    if not path.exists():
        raise FileNotFoundError(f"atlas {path} is missing: run `uamlit atlas --out {base}` (see the README)")
    return read_routes(path), pd.read_csv(base / "summary.csv")


def read_timings(folder: str | Path | None = None) -> pd.DataFrame:
    """The committed atlas's run times (``<results>/atlas/timings.csv``): what the machine decided."""
    from uamlit.studies.results import results_dir

    return pd.read_csv(results_dir(folder) / ATLAS_SUBDIR / "timings.csv")
