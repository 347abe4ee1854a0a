"""The committed result tables of the book (``data/results/``): where they live, how a chapter reads them,
and how ``uamlit results`` (``make results``) recomputes them.

The chapters stay thin: what takes minutes (Table III on Dask, the exhaustive Algorithm 1 on the book's
flight, the transcription ablations, chapter 7's grids) is a *study* whose table is committed, and the
chapter reads and discusses it. Every table is written by :func:`run_results` and rewritten only when a
result changed (run times aside), so ``make results`` on an unchanged checkout leaves ``git status``
clean. A chapter finds the tables through :func:`read` from any working directory (a book for another
flight runs its copies of the chapters elsewhere).

The tables, by the study that writes them (:data:`STUDIES`):

* ``table3``: BL1, D-OCP and GCS-OCP on every Table III row (chapters 5-7; :mod:`uamlit.batch`, cached);
* ``stages``: the obstacles, IRIS regions and GCS graph of every Table III row (chapters 2-3;
  :mod:`uamlit.studies.stages`);
* ``search``, ``short_routes``, ``bounds_between``, ``schemes``, ``allocation``, ``end_blocks``: the
  experiments of chapter 4 on the book's flight (:mod:`uamlit.studies.ablations`);
* ``pareto``, ``wind``, ``altitudes``: chapter 7 (:mod:`uamlit.studies.beyond`, cached);
* ``protocols``: GCS-OCP exhaustive and with the paper's transcription on every row (chapter 6; only
  with ``--protocols``, about 30 minutes);
* ``dense``: GCS-OCP from tower-side origins in Lower Manhattan, Midtown and Downtown Brooklyn, with
  which side of each gap is loose (chapters 4-5; :mod:`uamlit.studies.dense`; only with ``--studies dense``,
  about 20 minutes);
* ``scaling``: the stage times on denser corridors (``benchmarks/bench_scaling.py --out``; measured, so
  never recomputed here).
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Callable, Sequence

import pandas as pd

from uamlit.data.scenarios import DATA_DIR

#: The committed result tables.
RESULTS_DIR = DATA_DIR / "results"
#: The cache of the batch results (one JSON per task, keyed by its inputs and the code; ignored by git).
CACHE_DIR = DATA_DIR.parent / "_out" / "cache"
#: Result columns that are run times (or depend on them): they differ between runs of the same inputs and
#: never decide whether a table changed.
TIMING_COLUMNS = ("runtime_s", "ipopt_time_s", "build_time_s", "eval_time_s", "ipopt_s_per_solve", "ipopt_s_max_solve",
                  "obstacles_s", "iris_s", "gcs_s", "ocp_s", "median_ms_per_region", "ipopt_s")

Progress = Callable[[str], None]


def results_dir(folder: str | Path | None = None) -> Path:
    """``folder``, or the committed :data:`RESULTS_DIR` when None."""
    return RESULTS_DIR if folder is None else Path(folder)


def read(name: str, folder: str | Path | None = None) -> pd.DataFrame:
    """The result table ``name`` (``data/results/<name>.csv``, or in ``folder``), origins as text."""
    path = results_dir(folder) / f"{name}.csv"
    if not path.exists():
        raise FileNotFoundError(f"result table {path} is missing: run `uamlit results` (make results)")
    return pd.read_csv(path, dtype={"origin": str})


def same_results(df: pd.DataFrame, csv: Path) -> bool:
    """Whether the table ``df`` equals the one in ``csv`` in every column but the run times."""
    if not csv.exists():
        return False
    new = df.to_csv(index=False)
    if new == csv.read_text():
        return True
    a, b = pd.read_csv(io.StringIO(new)), pd.read_csv(csv)
    if list(a.columns) != list(b.columns):
        return False
    keep = [c for c in a.columns if c not in TIMING_COLUMNS]
    return a[keep].equals(b[keep])


def keep_or_write(df: pd.DataFrame, stem: str, progress: Progress = print, folder: str | Path | None = None) -> Path:
    """Write ``<folder>/<stem>.csv`` (and .parquet) unless it holds the same results (run times aside)."""
    from uamlit.batch import write_table

    out = results_dir(folder)
    df = df.drop(columns=["cached", "cache_key"], errors="ignore")
    csv = out / f"{stem}.csv"
    if same_results(df, csv):
        progress(f"{stem} unchanged (run times aside): {csv} kept")
        return csv
    progress(f"{stem} written: {csv}")
    return write_table(df, out, stem)[0]


def _table3(buildings, progress: Progress, workers: int, methods: Sequence[str] | None = None) -> pd.DataFrame:
    from uamlit.batch import TABLE3_METHODS, BatchOptions, run_batch
    from uamlit.data.buildings import resolve_buildings_path
    from uamlit.data.scenarios import table3_scenarios

    return run_batch(table3_scenarios(), resolve_buildings_path(buildings),
                     BatchOptions(methods=tuple(methods or TABLE3_METHODS), workers=workers,
                                  cache_dir=CACHE_DIR), progress=progress)


def _protocols(buildings, progress: Progress, workers: int) -> pd.DataFrame:
    from uamlit.batch import PROTOCOL_METHODS

    return _table3(buildings, progress, workers, PROTOCOL_METHODS)


def _beyond(buildings, progress: Progress, workers: int) -> dict[str, pd.DataFrame]:
    from uamlit.batch import BatchOptions
    from uamlit.data.buildings import load_buildings, resolve_buildings_path
    from uamlit.studies import beyond

    path = resolve_buildings_path(buildings)
    data = load_buildings(path)
    opts = BatchOptions(workers=workers, cache_dir=CACHE_DIR)
    return {"wind": beyond.wind_table(path, opts, progress),
            "altitudes": beyond.altitude_table(path, data, opts, progress=progress),
            "pareto": beyond.pareto_table(data, progress=progress)}


def _stages(buildings, progress: Progress, workers: int) -> dict[str, pd.DataFrame]:
    from uamlit.data.buildings import load_buildings
    from uamlit.data.scenarios import table3_scenarios
    from uamlit.studies.stages import stages_table

    return {"stages": stages_table(table3_scenarios(), load_buildings(buildings), progress=progress)}


def _ablations(buildings, progress: Progress, workers: int) -> dict[str, pd.DataFrame]:
    from uamlit.data.buildings import load_buildings
    from uamlit.studies.ablations import book_flight_studies

    return book_flight_studies(load_buildings(buildings), progress=progress)


def _dense(buildings, progress: Progress, workers: int) -> dict[str, pd.DataFrame]:
    from uamlit.data.buildings import load_buildings
    from uamlit.studies.dense import dense_table

    return {"dense": dense_table(load_buildings(buildings).buildings, progress=progress)}


#: The studies of ``uamlit results``, by name: each returns its tables by name.
STUDIES: dict[str, Callable[..., dict[str, pd.DataFrame]]] = {
    "table3": lambda b, p, w: {"table3": _table3(b, p, w)},
    "stages": _stages,
    "ablations": _ablations,
    "beyond": _beyond,
    "protocols": lambda b, p, w: {"protocols": _protocols(b, p, w)},
    "dense": _dense,
}
#: The studies ``uamlit results`` runs by default (``protocols`` takes about 30 minutes more, ``dense``
#: about 20: ``--studies dense``).
DEFAULT_STUDIES = ("table3", "stages", "ablations", "beyond")


def run_results(buildings: str | Path | None = None, studies: Sequence[str] = DEFAULT_STUDIES,
                progress: Progress = print, workers: int = 2, folder: str | Path | None = None) -> list[Path]:
    """Run ``studies`` (names of :data:`STUDIES`) and write their tables into ``folder`` (default the
    committed :data:`RESULTS_DIR`), each only when a result changed. Returns the tables' paths."""
    unknown = [s for s in studies if s not in STUDIES]
    if unknown:
        raise ValueError(f"unknown stud{'ies' if len(unknown) > 1 else 'y'} {', '.join(unknown)}: "
                         f"choose from {', '.join(STUDIES)}")
    paths = []
    for name in studies:
        progress(f"study {name}")
        for stem, df in STUDIES[name](buildings, progress, workers).items():
            paths.append(keep_or_write(df, stem, progress, folder))
    return paths
