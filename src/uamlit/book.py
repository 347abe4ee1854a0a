"""Build the book: execute the chapter notebooks in order with papermill, then run Jupyter Book.

Chapters 1-5 run for one scenario (default: the paper's Fig. 3 example, origin 5 at 136 m); each chapter
saves its stage's result under ``_out/book/`` for the next one to read.

* The default scenario runs the committed chapters in place (``make book``). An executed chapter replaces
  the committed ``.ipynb`` only when its content changed (papermill's run times and paths aside), and
  ``data/results/table3.csv`` is rewritten only when a result other than a run time changed, so a build of an
  unchanged checkout leaves ``git status`` clean (jupytext is pinned in ``pyproject.toml``: it writes its
  version into each paired ``.py``).
* Any other scenario (:meth:`BookOptions.is_default` false) executes *copies* of the chapters, read from
  their paired ``.py`` sources, into an output folder (default ``_out/books/<origin>-<dest>-<alt>/``) and
  builds that book there: ``notebooks/`` is not touched. Such a book reads the committed Table III.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from dataclasses import asdict, dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import Any, Callable

import numpy as np

from uamlit.report.exports import DEFAULT_DEPARTURE, iso_utc
from uamlit.params import CorridorOptions
from uamlit.data.scenarios import Scenario, table3_scenarios

REPO = Path(__file__).resolve().parents[2]
NOTEBOOKS = REPO / "notebooks"
#: Chapter notebooks, in reading and execution order.
CHAPTERS: tuple[str, ...] = ("01_data", "02_iris", "03_gcs", "04_ocp", "05_baselines", "06_results", "07_beyond")
#: Chapters that also read the Table III results table (run after it).
TABLE_CHAPTERS: tuple[str, ...] = ("05_baselines", "06_results", "07_beyond")
#: The Table III results table (committed: chapter 6's regression tests read it).
RESULTS_DIR = REPO / "data" / "results"
#: Where books for other scenarios are built (one folder each; ignored by git).
BOOKS_DIR = REPO / "_out" / "books"
#: Table III columns that are run times: they differ between runs of the same inputs.
TIMING_COLUMNS = ("runtime_s", "ipopt_time_s", "build_time_s", "eval_time_s", "ipopt_s_per_solve",
                  "obstacles_s", "iris_s", "gcs_s", "ocp_s")


class Stages:
    """What the earlier chapters saved in the book's work folder: the obstacles (chapter 1), the regions
    (chapter 2) and the candidates (chapter 3), each loaded when first read (None: not saved yet), so a
    chapter reads only the stages before it."""

    def __init__(self, workdir: str | Path) -> None:
        self.workdir = Path(workdir)

    @cached_property
    def obstacles(self):
        from uamlit.data.obstacles import ObstacleSet

        return self._load("obstacles.json", ObstacleSet.load)

    @cached_property
    def decomposition(self):
        from uamlit.decomposition.iris import Decomposition

        return self._load("regions.json", Decomposition.load)

    @cached_property
    def candidates(self):
        from uamlit.planning.gcs import GcsResult

        return self._load("candidates.json", GcsResult.load)

    @cached_property
    def flight(self) -> Scenario | None:
        """The book's flight as chapter 4 planned it (from its ``gcs-ocp/summary.json``)."""
        def scenario(path: Path) -> Scenario:
            d = json.loads(path.read_text())
            o, t = d["origin"], d["dest"]
            return Scenario(o["lat"], o["lon"], d["altitude_m"], o["elev_m"], t["lat"], t["lon"], t["elev_m"])

        return self._load("gcs-ocp/summary.json", scenario)

    def _load(self, name: str, load: Callable[[Path], Any]) -> Any:
        path = self.workdir / name
        return load(path) if path.exists() else None

    @property
    def start(self):
        """The start of cruise (planar metres), from the obstacles' corridor."""
        return np.asarray(self.obstacles.corridor.start)

    @property
    def goal(self):
        """The end of cruise (planar metres)."""
        return np.asarray(self.obstacles.corridor.goal)


def load_stages(workdir: str | Path) -> Stages:
    """The stages saved in ``workdir`` by the chapters before (each chapter calls this once)."""
    return Stages(workdir)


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
    half_width_m: float = CorridorOptions().half_width_m
    #: Building file; None means ``$UAMLIT_BUILDINGS``, else the embedded default.
    buildings: str | None = None
    #: Departure time (ISO 8601, UTC) of the time-stamped outputs.
    departure: str = iso_utc(DEFAULT_DEPARTURE)
    #: Folder (relative to the notebooks) where chapters save and load stage results.
    workdir: str = "../_out/book"

    def parameters(self) -> dict:
        """The papermill parameters (a chapter receives those it declares)."""
        d = asdict(self)
        return {
            "origin_lat": d["origin"][0], "origin_lon": d["origin"][1], "origin_elev_m": d["origin_elev_m"],
            "dest_lat": d["dest"][0], "dest_lon": d["dest"][1], "dest_elev_m": d["dest_elev_m"],
            "altitude_m": d["altitude_m"], "half_width_m": d["half_width_m"], "buildings": d["buildings"],
            "departure": d["departure"], "workdir": d["workdir"],
        }

    def scenario(self) -> Scenario:
        return Scenario(self.origin[0], self.origin[1], self.altitude_m, self.origin_elev_m,
                        self.dest[0], self.dest[1], self.dest_elev_m)

    def is_default(self) -> bool:
        """The committed book's scenario (then the chapters run in place)."""
        return replace(self, workdir=BookOptions.workdir) == BookOptions()

    def slug(self) -> str:
        """Folder name of this scenario's book: ``<origin>-<dest>-<alt>``."""
        def point(p):
            return f"{p[0]:.5f}_{p[1]:.5f}"
        return f"{point(self.origin)}-{point(self.dest)}-{self.altitude_m:g}m"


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
                     progress: Callable[[str], None] = print, out_dir: Path | None = None,
                     results_csv: str = "../data/results/table3.csv",
                     protocols_csv: str = "../data/results/protocols.csv") -> None:
    """Execute ``chapters`` in order: in place (``out_dir`` None), or copies under ``out_dir/notebooks``."""
    import papermill as pm

    wanted = {**options.parameters(), "results_csv": results_csv, "protocols_csv": protocols_csv}
    for name in chapters:
        if out_dir is None:
            nb = NOTEBOOKS / f"{name}.ipynb"
            # the paired .py may be newer (edited as text): bring its edits into the .ipynb first, or
            # writing the executed .ipynb would overwrite them at the sync below
            _sync(nb)
            _drop_injected_cells(nb)
        else:
            nb = _copy_chapter(name, out_dir / "notebooks")
        progress(f"executing {nb}")
        # executed into a temporary file, moved into place only when every cell ran (and, in place,
        # only when its content changed)
        tmp = nb.with_name(f".{nb.stem}.executing.ipynb")
        try:
            pm.execute_notebook(str(nb), str(tmp), parameters=_changed_parameters(nb, wanted), cwd=str(nb.parent),
                                kernel_name="python3", progress_bar=False)
            if out_dir is not None or _normalised(tmp) != _normalised(nb):
                os.replace(tmp, nb)
        finally:
            tmp.unlink(missing_ok=True)
        if out_dir is None:
            _sync(nb)


def _copy_chapter(name: str, folder: Path) -> Path:
    """A chapter read from its paired ``.py`` (the text source) written as an unpaired ``.ipynb`` in ``folder``."""
    import jupytext

    nb = jupytext.read(NOTEBOOKS / f"{name}.py")
    nb.metadata.get("jupytext", {}).pop("formats", None)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.ipynb"
    jupytext.write(nb, path)
    return path


def _normalised(notebook: Path) -> str:
    """A notebook without what changes from run to run of the same content: papermill's and Jupyter's
    timings, paths and the ids papermill may add, and the outputs of the cells tagged
    ``nbval-ignore-output`` (run times and interactive maps: the cells the notebook tests also skip),
    and the memory addresses in object reprs. Consecutive stream outputs of one stream are joined: how a
    cell's prints are split into messages depends on the kernel's timing (measured: a fresh ``make book``
    beside the test suite split one of chapter 6's print loops in two)."""
    nb = json.loads(notebook.read_text())
    nb.get("metadata", {}).pop("papermill", None)
    for cell in nb.get("cells", []):
        for key in ("papermill", "execution"):
            cell.get("metadata", {}).pop(key, None)
        if "nbval-ignore-output" in cell.get("metadata", {}).get("tags", []):
            cell["outputs"] = []
        if "outputs" in cell:
            cell["outputs"] = _joined_streams(cell["outputs"])
    # object reprs carry memory addresses ("<...Styler at 0x7f0f...>"), which are not content
    return _ADDRESS.sub(" at 0x", json.dumps(nb, sort_keys=True))


_ADDRESS = re.compile(r" at 0x[0-9a-f]+")


def _joined_streams(outputs: list) -> list:
    """``outputs`` with each run of consecutive stream outputs of the same stream as one output."""
    joined: list = []
    for out in outputs:
        if (out.get("output_type") == "stream" and joined and joined[-1].get("output_type") == "stream"
                and joined[-1].get("name") == out.get("name")):
            prev = joined[-1]
            text = "".join(prev["text"]) if isinstance(prev["text"], list) else prev["text"]
            more = "".join(out["text"]) if isinstance(out["text"], list) else out["text"]
            joined[-1] = {**prev, "text": text + more}
        else:
            joined.append({**out, "text": "".join(out["text"])} if out.get("output_type") == "stream"
                          and isinstance(out.get("text"), list) else out)
    return joined


def _sync(notebook: Path) -> None:
    """``jupytext --sync``: the .ipynb and its paired .py take the content of the newer one."""
    subprocess.run([sys.executable, "-m", "jupytext", "--sync", "--quiet", str(notebook)], check=True)


def run_table3(buildings: str | None, progress: Callable[[str], None] = print, workers: int = 2,
               methods: tuple[str, ...] | None = None, stem: str = "table3") -> Path:
    """Run ``methods`` (default :data:`uamlit.batch.TABLE3_METHODS`) on every Table III row (Dask; cached
    under ``_out/cache``) into ``data/results/<stem>.csv`` (rewritten only when a result changed)."""
    from uamlit.batch import TABLE3_METHODS, BatchOptions, run_batch
    from uamlit.data.buildings import resolve_buildings_path

    df = run_batch(table3_scenarios(), resolve_buildings_path(buildings),
                   BatchOptions(methods=methods or TABLE3_METHODS, workers=workers,
                                cache_dir=REPO / "_out" / "cache"), progress=progress)
    return _keep_or_write(df.drop(columns=["cached", "cache_key"], errors="ignore"), stem, progress)


def run_protocols(buildings: str | None, progress: Callable[[str], None] = print, workers: int = 2) -> Path:
    """GCS-OCP exhaustive and with the paper's transcription on every Table III row
    (:data:`uamlit.batch.PROTOCOL_METHODS`) into ``data/results/protocols.csv``."""
    from uamlit.batch import PROTOCOL_METHODS

    return run_table3(buildings, progress, workers, PROTOCOL_METHODS, "protocols")


def run_beyond(buildings: str | None, progress: Callable[[str], None] = print, workers: int = 2) -> tuple[Path, ...]:
    """The studies of chapter 7 (:mod:`uamlit.studies.beyond`; Dask, cached under ``_out/cache``) into
    ``data/results/pareto.csv``, ``wind.csv`` and ``altitudes.csv`` (each rewritten only when a result
    changed)."""
    from uamlit.batch import BatchOptions
    from uamlit.data.buildings import load_buildings, resolve_buildings_path
    from uamlit.studies import beyond

    path = resolve_buildings_path(buildings)
    data = load_buildings(path)
    opts = BatchOptions(workers=workers, cache_dir=REPO / "_out" / "cache")
    tables = {"wind": beyond.wind_table(path, opts, progress),
              "altitudes": beyond.altitude_table(path, data, opts, progress=progress),
              "pareto": beyond.pareto_table(data, progress=progress)}
    return tuple(_keep_or_write(df.drop(columns=["cached", "cache_key"], errors="ignore"), stem, progress)
                 for stem, df in tables.items())


def _keep_or_write(df, stem: str, progress: Callable[[str], None]) -> Path:
    """Write ``data/results/<stem>.csv`` (and .parquet) unless it holds the same results (run times aside)."""
    from uamlit.batch import write_table

    csv = RESULTS_DIR / f"{stem}.csv"
    if _same_results(df, csv):
        progress(f"{stem} unchanged (run times aside): {csv} kept")
        return csv
    return write_table(df, RESULTS_DIR, stem)[0]


def _same_results(df, csv: Path) -> bool:
    """Whether the results table ``df`` equals the one in ``csv`` in every column but the run times."""
    import io

    import pandas as pd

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


def build_html(progress: Callable[[str], None] = print, root: Path = REPO, output: Path = REPO / "book") -> Path:
    progress("building the HTML book")
    jb = Path(sys.executable).with_name("jupyter-book")
    subprocess.run([str(jb), "build", str(root), "--path-output", str(output)], check=True)
    out = output / "_build" / "html" / "index.html"
    progress(f"book: {out}")
    return out


def _book_skeleton(out_dir: Path, chapters: tuple[str, ...]) -> None:
    """The Jupyter Book around copied chapters: ``_config.yml``, ``book/`` and a ``_toc.yml`` of ``chapters``."""
    import yaml

    out_dir.mkdir(parents=True, exist_ok=True)
    shutil.copy2(REPO / "_config.yml", out_dir / "_config.yml")
    shutil.copytree(REPO / "book", out_dir / "book", dirs_exist_ok=True,
                    ignore=shutil.ignore_patterns("_build"))
    toc = yaml.safe_load((REPO / "_toc.yml").read_text())
    wanted = {f"notebooks/{c}" for c in chapters}
    for part in toc.get("parts", []):
        part["chapters"] = [c for c in part["chapters"]
                            if not c["file"].startswith("notebooks/") or c["file"] in wanted]
    toc["parts"] = [p for p in toc.get("parts", []) if p["chapters"]]
    (out_dir / "_toc.yml").write_text(yaml.safe_dump(toc, sort_keys=False))


def build_book(options: BookOptions | None = None, *, html: bool = True, table3: bool = True,
               progress: Callable[[str], None] = print, out_dir: Path | None = None,
               chapters: tuple[str, ...] = CHAPTERS, protocols: bool = False) -> Path | None:
    """Chapters 1-4 for the book's scenario, Table III (cached), chapters 5-6 (which also read it), then the
    HTML. The default scenario runs in place; any other one (or a given ``out_dir``) in ``out_dir``
    (default ``_out/books/<slug>``), which never re-runs Table III. Returns the folder of a copied book."""
    options = options or BookOptions()
    unknown = [c for c in chapters if c not in CHAPTERS]
    if unknown:
        raise ValueError(f"unknown chapter(s) {', '.join(unknown)}: choose from {', '.join(CHAPTERS)}")
    chapters = tuple(c for c in CHAPTERS if c in chapters)
    first = tuple(c for c in chapters if c not in TABLE_CHAPTERS)
    last = tuple(c for c in chapters if c in TABLE_CHAPTERS)
    if out_dir is None and options.is_default():
        execute_chapters(options, first, progress)
        if table3 and last:
            run_table3(options.buildings, progress)
            if "07_beyond" in last:
                run_beyond(options.buildings, progress)
        if protocols and last:
            run_protocols(options.buildings, progress)
        execute_chapters(options, last, progress)
        if html:
            build_html(progress)
        return None
    out_dir = Path(out_dir or BOOKS_DIR / options.slug()).resolve()
    options = replace(options, workdir=str(out_dir / "_work"))
    progress(f"book for {options.slug()} in {out_dir} (chapters read the committed Table III)")
    execute_chapters(options, first + last, progress, out_dir, str(RESULTS_DIR / "table3.csv"),
                     str(RESULTS_DIR / "protocols.csv"))
    _book_skeleton(out_dir, chapters)
    if html:
        build_html(progress, out_dir, out_dir)
    return out_dir
