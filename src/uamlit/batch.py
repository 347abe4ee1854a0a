"""Batch runs on Dask: every (scenario, method) pair is one task; results are cached by input hash.

``run_batch`` runs on a ``dask.distributed`` LocalCluster with N single-threaded worker processes by
default, or on any existing cluster given by its scheduler address, so a study of thousands of
origin-destination pairs scales out without code changes. A task that raises is recorded as
``status = "failed"`` with its error; the others go on.

Each result is cached as JSON under ``cache_dir`` by the SHA-256 of its inputs: the scenario, the method,
the planning configuration (every parameter), the building file's content hash and the code version (a
hash of uamlit's source files). A rebuild therefore recomputes only what changed; ``force`` recomputes all.
"""

from __future__ import annotations

import hashlib
import json
import time
import traceback
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path
from typing import Callable, Sequence

import pandas as pd

from uamlit.io import atomic_write_text, json_safe
from uamlit.pipeline import METHODS, PlanConfig, plan
from uamlit.data.scenarios import Scenario

SRC = Path(__file__).resolve().parent


#: The methods of Table III (``data/results/table3.csv``, re-run by ``make book``).
TABLE3_METHODS = ("bl1", "d-ocp", "gcs-ocp")
#: GCS-OCP under the paper's exhaustive Algorithm 1 and with the paper's transcription: run once on the
#: Table III rows for chapter 6's comparisons (``data/results/protocols.csv``, ``uamlit book --protocols``).
PROTOCOL_METHODS = ("gcs-ocp-exhaustive", "gcs-ocp-paper")


@dataclass(frozen=True)
class BatchOptions:
    methods: tuple[str, ...] = ("bl1", "d-ocp", "gcs-ocp")
    #: Local worker processes (ignored with ``scheduler``).
    workers: int = 2
    #: Address of an existing Dask scheduler, e.g. ``tcp://10.0.0.5:8786``.
    scheduler: str | None = None
    cache_dir: Path = Path("_out/cache")
    force: bool = False


@lru_cache(maxsize=1)
def code_version() -> str:
    """Hash of every uamlit source file: a change of code invalidates cached results."""
    h = hashlib.sha256()
    for p in sorted(SRC.rglob("*.py")):
        h.update(p.relative_to(SRC).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


@lru_cache(maxsize=8)
def _file_hash(path: str, size: int, mtime_ns: int) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()[:16]


def file_hash(path: str | Path) -> str:
    st = Path(path).stat()
    return _file_hash(str(Path(path).resolve()), st.st_size, st.st_mtime_ns)


def cache_key(scenario: Scenario, method: str, config: PlanConfig, buildings_path: str | Path) -> str:
    payload = {
        "scenario": asdict(scenario), "method": method, "config": json_safe(asdict(config)),
        "buildings": file_hash(buildings_path), "code": code_version(),
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()[:24]


@lru_cache(maxsize=2)
def _buildings(path: str, size: int, mtime_ns: int):
    from uamlit.data.buildings import load_buildings

    return load_buildings(path)


def cached_buildings(buildings_path: str | Path):
    """The building data of ``buildings_path``, loaded once per process (per file, size and mtime): what
    every task a worker runs shares."""
    p = Path(buildings_path).resolve()
    st = p.stat()
    return _buildings(str(p), st.st_size, st.st_mtime_ns)


def run_task(scenario: Scenario, method: str, config: PlanConfig, buildings_path: str,
             cache_dir: str, force: bool) -> dict:
    """One (scenario, method) result row, from the cache when its inputs are unchanged."""
    key = cache_key(scenario, method, config, buildings_path)
    cached = Path(cache_dir) / f"{key}.json"
    if cached.exists() and not force:
        row = json.loads(cached.read_text())
        row["cached"] = True
        return row
    t0 = time.perf_counter()
    base = {"origin": scenario.origin_id, "name": scenario.name, "altitude_m": scenario.altitude_m,
            "origin_lat": scenario.origin_lat, "origin_lon": scenario.origin_lon, "method": method}
    try:
        result = plan(scenario, cached_buildings(buildings_path), method, config)
        row = {**base, **result.row()}
    except Exception as exc:  # noqa: BLE001 - a failed scenario is recorded, the batch goes on
        row = {**base, "status": "failed", "error": f"{type(exc).__name__}: {exc}",
               "traceback": traceback.format_exc(limit=3), "runtime_s": time.perf_counter() - t0}
    row["cache_key"] = key
    atomic_write_text(cached, json.dumps(row, default=float))
    row["cached"] = False
    return row


#: Dask priorities by method: the expected run time's order (higher runs first).
_PRIORITY = {"d-ocp": 3, "gcs-ocp-exhaustive": 2, "gcs-ocp-paper": 1, "gcs-ocp": 1, "bl1": 0}


def run_batch(scenarios: Sequence[Scenario], buildings_path: str | Path, options: BatchOptions | None = None,
              config: PlanConfig | None = None, progress: Callable[[str], None] | None = None) -> pd.DataFrame:
    """Run every method on every scenario on Dask and return one tidy table (one row per pair)."""
    from dask.distributed import Client, LocalCluster, as_completed

    options = options or BatchOptions()
    config = config or PlanConfig()
    unknown = set(options.methods) - set(METHODS)
    if unknown:
        raise ValueError(f"unknown method(s) {', '.join(sorted(unknown))}; choose from {', '.join(METHODS)}")
    cache_dir = Path(options.cache_dir).resolve()
    cache_dir.mkdir(parents=True, exist_ok=True)
    path = str(Path(buildings_path).resolve())
    if options.scheduler:
        cluster, client = None, Client(options.scheduler)
    else:
        cluster = LocalCluster(n_workers=options.workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    try:
        futures = {}
        for i, s in enumerate(scenarios):
            for m in options.methods:
                # longest tasks first (D-OCP, then GCS-OCP, then BL1), so no long task starts last
                f = client.submit(run_task, s, m, config, path, str(cache_dir), options.force,
                                  key=f"{m}-{i}-{cache_key(s, m, config, path)}", pure=False,
                                  priority=_PRIORITY.get(m, 0))
                futures[f] = (i, m)
        rows: dict[tuple[int, str], dict] = {}
        for n, fut in enumerate(as_completed(futures), 1):
            i, m = futures[fut]
            try:
                row = fut.result()
            except Exception as exc:  # noqa: BLE001 - worker lost etc.
                s = scenarios[i]
                row = {"origin": s.origin_id, "name": s.name, "altitude_m": s.altitude_m, "method": m,
                       "status": "failed", "error": f"{type(exc).__name__}: {exc}", "cached": False}
            rows[(i, m)] = row
            if progress:
                progress(f"[{n}/{len(futures)}] {m} origin {row['origin']} at {row['altitude_m']:g} m: "
                         f"{row.get('status')}{' (cached)' if row.get('cached') else ''}")
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    ordered = [rows[(i, m)] for i in range(len(scenarios)) for m in options.methods]
    df = pd.DataFrame(ordered)
    return df.drop(columns=[c for c in ("traceback",) if c in df.columns])


def write_table(df: pd.DataFrame, out_dir: str | Path, stem: str = "results") -> tuple[Path, Path]:
    """Write the results table as CSV and Parquet (atomically)."""
    import io

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv, pq = out / f"{stem}.csv", out / f"{stem}.parquet"
    atomic_write_text(csv, df.to_csv(index=False))
    buf = io.BytesIO()
    df.astype({c: "string" for c in df.columns if df[c].dtype == object}).to_parquet(buf, index=False)
    from uamlit.io import atomic_write_bytes

    atomic_write_bytes(pq, buf.getvalue())
    return csv, pq
