"""Build the book: execute the chapter notebooks in order with papermill, then run Jupyter Book.

Chapters 1-5 run for one scenario (default: the paper's Fig. 3 example, origin 5 at 136 m); each chapter
saves its stage's result under ``_out/book/`` for the next one to read.
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

from uamlit.scenarios import table3_scenarios

REPO = Path(__file__).resolve().parents[2]
NOTEBOOKS = REPO / "notebooks"
#: Chapter notebooks, in reading and execution order.
CHAPTERS: tuple[str, ...] = ("01_data", "02_iris", "03_gcs", "04_ocp", "05_baselines", "06_results")
#: Chapters that also read the Table III results table (run after it).
TABLE_CHAPTERS: tuple[str, ...] = ("05_baselines", "06_results")
#: The Table III results table (committed: chapter 6's regression tests read it).
RESULTS_DIR = REPO / "data" / "results"


def _example():
    return next(s for s in table3_scenarios() if s.origin_id == "5" and s.altitude_m == 136.0)


@dataclass(frozen=True)
class BookOptions:
    """The book's scenario and where the chapters exchange their results."""

    origin: tuple[float, float] = (_example().origin_lat, _example().origin_lon)
    origin_elev_m: float = _example().origin_elev_m
    dest: tuple[float, float] = (_example().dest_lat, _example().dest_lon)
    dest_elev_m: float = _example().dest_elev_m
    altitude_m: float = _example().altitude_m
    #: Building file; None means ``$UAMLIT_BUILDINGS``.
    buildings: str | None = None
    #: Folder (relative to the notebooks) where chapters save and load stage results.
    workdir: str = "../_out/book"

    def parameters(self) -> dict:
        d = asdict(self)
        return {
            "origin_lat": d["origin"][0], "origin_lon": d["origin"][1], "origin_elev_m": d["origin_elev_m"],
            "dest_lat": d["dest"][0], "dest_lon": d["dest"][1], "dest_elev_m": d["dest_elev_m"],
            "altitude_m": d["altitude_m"], "buildings": d["buildings"], "workdir": d["workdir"],
        }


def _changed_parameters(notebook: Path, wanted: dict) -> dict:
    """The entries of ``wanted`` that differ from the notebook's own parameters cell (papermill then
    injects only those, so a default run leaves the chapter's source unchanged)."""
    import ast

    import papermill as pm

    defaults = pm.inspect_notebook(str(notebook))
    changed = {}
    for name, value in wanted.items():
        if name not in defaults:
            continue
        try:
            default = ast.literal_eval(defaults[name]["default"])
        except (ValueError, SyntaxError):
            default = object()
        if default != value:
            changed[name] = value
    return changed


def _drop_injected_cells(notebook: Path) -> None:
    import nbformat

    nb = nbformat.read(notebook, as_version=4)
    keep = [c for c in nb.cells if "injected-parameters" not in c.get("metadata", {}).get("tags", [])]
    if len(keep) != len(nb.cells):
        nb.cells = keep
        nbformat.write(nb, notebook)


def execute_chapters(options: BookOptions, chapters: tuple[str, ...] = CHAPTERS,
                     progress: Callable[[str], None] = print) -> None:
    import papermill as pm

    for name in chapters:
        nb = NOTEBOOKS / f"{name}.ipynb"
        progress(f"executing {nb.name}")
        wanted = {**options.parameters(), "results_csv": "../data/results/table3.csv"}
        # the paired .py may be newer (edited as text): bring its edits into the .ipynb first, or
        # writing the executed .ipynb would overwrite them at the sync below
        _sync(nb)
        _drop_injected_cells(nb)
        # executed into a temporary file, moved into place only when every cell ran
        tmp = nb.with_name(f".{nb.stem}.executing.ipynb")
        try:
            pm.execute_notebook(str(nb), str(tmp), parameters=_changed_parameters(nb, wanted), cwd=str(NOTEBOOKS),
                                kernel_name="python3", progress_bar=False)
            os.replace(tmp, nb)
        finally:
            tmp.unlink(missing_ok=True)
        _sync(nb)


def _sync(notebook: Path) -> None:
    """``jupytext --sync``: the .ipynb and its paired .py take the content of the newer one."""
    subprocess.run([sys.executable, "-m", "jupytext", "--sync", "--quiet", str(notebook)], check=True)


def run_table3(buildings: str | None, progress: Callable[[str], None] = print, workers: int = 2) -> Path:
    """Run BL1, D-OCP and GCS-OCP on every Table III row (Dask; cached under ``_out/cache``)."""
    from uamlit.batch import BatchOptions, run_batch, write_table
    from uamlit.buildings import resolve_buildings_path

    df = run_batch(table3_scenarios(), resolve_buildings_path(buildings),
                   BatchOptions(workers=workers, cache_dir=REPO / "_out" / "cache"), progress=progress)
    csv, _ = write_table(df.drop(columns=["cached", "cache_key"], errors="ignore"), RESULTS_DIR, "table3")
    return csv


def build_html(progress: Callable[[str], None] = print) -> Path:
    progress("building the HTML book")
    jb = Path(sys.executable).with_name("jupyter-book")
    subprocess.run([str(jb), "build", str(REPO), "--path-output", str(REPO / "book")], check=True)
    out = REPO / "book" / "_build" / "html" / "index.html"
    progress(f"book: {out}")
    return out


def build_book(options: BookOptions | None = None, *, html: bool = True, table3: bool = True,
               progress: Callable[[str], None] = print) -> None:
    """Chapters 1-4 for the book's scenario, Table III (cached), chapters 5-6 (which also read it), then the HTML."""
    options = options or BookOptions()
    execute_chapters(options, tuple(c for c in CHAPTERS if c not in TABLE_CHAPTERS), progress)
    if table3:
        run_table3(options.buildings, progress)
    execute_chapters(options, TABLE_CHAPTERS, progress)
    if html:
        build_html(progress)
