"""The book runner's papermill parameters: only values that differ from a chapter's own are injected."""

from __future__ import annotations

from dataclasses import replace

import nbformat

from uamlit.book import CHAPTERS, NOTEBOOKS, BookOptions, _changed_parameters, _drop_injected_cells


def _notebook(path, *cells):
    nb = nbformat.v4.new_notebook(metadata={"kernelspec": {"name": "python3", "display_name": "Python 3",
                                                           "language": "python"}})
    for source, tags in cells:
        nb.cells.append(nbformat.v4.new_code_cell(source, metadata={"tags": list(tags)}))
    nbformat.write(nb, path)
    return path


def test_default_book_run_injects_nothing() -> None:
    wanted = {**BookOptions().parameters(), "results_csv": "../data/results/table3.csv"}
    for name in CHAPTERS:
        assert _changed_parameters(NOTEBOOKS / f"{name}.ipynb", wanted) == {}, name


def test_only_changed_and_declared_parameters_are_injected(tmp_path) -> None:
    nb = _notebook(tmp_path / "c.ipynb", ("altitude_m = 136.0\nbuildings = None  # a comment\nname = 'x'",
                                          ["parameters"]))
    wanted = {**BookOptions().parameters(), "name": "x"}
    assert _changed_parameters(nb, wanted) == {}
    other = {**replace(BookOptions(), altitude_m=200.0, buildings="/data/b.geojson").parameters(), "name": "y"}
    assert _changed_parameters(nb, other) == {"altitude_m": 200.0, "buildings": "/data/b.geojson", "name": "y"}


def test_old_injected_cells_are_dropped(tmp_path) -> None:
    nb = _notebook(tmp_path / "c.ipynb", ("a = 1", ["parameters"]), ("a = 2", ["injected-parameters"]),
                   ("print(a)", []))
    _drop_injected_cells(nb)
    cells = nbformat.read(nb, as_version=4).cells
    assert [c.source for c in cells] == ["a = 1", "print(a)"]
