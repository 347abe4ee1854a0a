"""The book runner's papermill parameters: only values that differ from a chapter's own are injected."""

from __future__ import annotations

from dataclasses import replace

import nbformat
import pytest

from uamlit.book import CHAPTERS, NOTEBOOKS, BookOptions, _changed_parameters, _drop_injected_cells


def _notebook(path, *cells):
    nb = nbformat.v4.new_notebook(metadata={"kernelspec": {"name": "python3", "display_name": "Python 3",
                                                           "language": "python"}})
    for source, tags in cells:
        nb.cells.append(nbformat.v4.new_code_cell(source, metadata={"tags": list(tags)}))
    nbformat.write(nb, path)
    return path


def test_default_book_run_injects_nothing() -> None:
    wanted = BookOptions().parameters()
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


def test_an_unchanged_chapter_is_not_rewritten(tmp_path) -> None:
    """papermill's timings and paths do not count as a change of the executed chapter."""
    from uamlit.book import _normalised

    a = _notebook(tmp_path / "a.ipynb", ("a = 1", ["parameters"]))
    nb = nbformat.read(a, as_version=4)
    nb.metadata["papermill"] = {"duration": 1.0, "output_path": "/x/.a.executing.ipynb"}
    nb.cells[0].metadata["execution"] = {"iopub.execute_input": "2026-12-13T13:31:21Z"}
    nb.cells[0].metadata["papermill"] = {"duration": 0.01}
    b = tmp_path / "b.ipynb"
    nbformat.write(nb, b)
    assert _normalised(a) == _normalised(b)
    nb.cells[0].source = "a = 2"
    nbformat.write(nb, b)
    assert _normalised(a) != _normalised(b)


def test_book_options_other_than_the_default_go_out_of_tree() -> None:
    assert BookOptions().is_default()
    assert replace(BookOptions(), workdir="/elsewhere").is_default()
    for change in ({"altitude_m": 150.0}, {"half_width_m": 500.0}, {"buildings": "/b.parquet"},
                   {"departure": "2027-01-01T00:00:00.000000Z"}, {"dest": (40.77725, -73.87261)}):
        assert not replace(BookOptions(), **change).is_default(), change
    assert BookOptions().slug() == "40.82540_-73.92008-40.63972_-73.77889-136m"


def test_half_width_and_departure_reach_the_chapters_that_use_them(tmp_path) -> None:
    """Read from the chapters' .py sources (as an out-of-tree book copies them): a default run injects
    nothing, a new half-width reaches every chapter that builds the corridor or shows the flight, and
    a new departure every chapter that writes time-stamped plans."""
    from uamlit.book import _copy_chapter

    copies = {name: _copy_chapter(name, tmp_path) for name in CHAPTERS}
    for name, nb in copies.items():
        assert _changed_parameters(nb, BookOptions().parameters()) == {}, name
    other = replace(BookOptions(), half_width_m=800.0, departure="2026-05-01T12:30:00.000000Z",
                    altitude_m=150.0)
    wanted = other.parameters()
    got = {name: _changed_parameters(nb, wanted) for name, nb in copies.items()}
    with_width = {n for n, g in got.items() if g.get("half_width_m") == 800.0}
    assert with_width == {"01_data", "02_iris", "03_gcs", "04_ocp", "05_baselines", "06_results"}
    with_departure = {n for n, g in got.items() if g.get("departure") == "2026-05-01T12:30:00.000000Z"}
    assert with_departure == {"04_ocp", "05_baselines"}
    assert all(g.get("altitude_m") == 150.0 for g in got.values() if "altitude_m" in g)
    assert "altitude_m" in got["06_results"]   # chapter 6 knows the flight, to show it beside Table III


def test_run_time_outputs_do_not_count_as_a_change(tmp_path) -> None:
    """Outputs of cells tagged nbval-ignore-output (run times, maps) are machine-dependent: a chapter
    whose only changes are there is not rewritten; a change anywhere else is one."""
    from uamlit.book import _normalised

    a = _notebook(tmp_path / "a.ipynb", ("print(1)", ["nbval-ignore-output"]), ("print(2)", []))
    nb = nbformat.read(a, as_version=4)
    nb.cells[0].outputs = [nbformat.v4.new_output("stream", name="stdout", text="run 1.23 s\n")]
    b = tmp_path / "b.ipynb"
    nbformat.write(nb, b)
    assert _normalised(a) == _normalised(b)
    nb.cells[1].outputs = [nbformat.v4.new_output("stream", name="stdout", text="2\n")]
    nbformat.write(nb, b)
    assert _normalised(a) != _normalised(b)


def test_memory_addresses_in_reprs_do_not_count_as_a_change(tmp_path) -> None:
    from uamlit.book import _normalised

    a = _notebook(tmp_path / "a.ipynb", ("t", []))
    nb = nbformat.read(a, as_version=4)
    out = nbformat.v4.new_output("execute_result", data={"text/plain": "<Styler at 0x7f0fcc3b9950>"},
                                 execution_count=1)
    nb.cells[0].outputs = [out]
    nbformat.write(nb, a)
    nb.cells[0].outputs[0]["data"]["text/plain"] = "<Styler at 0x7fa982ac5250>"
    b = tmp_path / "b.ipynb"
    nbformat.write(nb, b)
    assert _normalised(a) == _normalised(b)


def test_a_print_split_into_two_stream_messages_is_no_change(tmp_path) -> None:
    """How a cell's prints are split into stream messages depends on the kernel's timing, not on content."""
    from uamlit.book import _normalised

    a = _notebook(tmp_path / "a.ipynb", ("t", []))
    nb = nbformat.read(a, as_version=4)
    nb.cells[0].outputs = [nbformat.v4.new_output("stream", name="stdout", text="one\ntwo\n")]
    nbformat.write(nb, a)
    nb.cells[0].outputs = [nbformat.v4.new_output("stream", name="stdout", text="one\n"),
                           nbformat.v4.new_output("stream", name="stdout", text="two\n")]
    b = tmp_path / "b.ipynb"
    nbformat.write(nb, b)
    assert _normalised(a) == _normalised(b)
    nb.cells[0].outputs = [nbformat.v4.new_output("stream", name="stdout", text="one\n"),
                           nbformat.v4.new_output("stream", name="stderr", text="two\n")]
    nbformat.write(nb, b)
    assert _normalised(a) != _normalised(b)
    nb.cells[0].outputs = [nbformat.v4.new_output("stream", name="stdout", text="one\nthree\n")]
    nbformat.write(nb, b)
    assert _normalised(a) != _normalised(b)


def test_every_chapter_reads_the_results_through_the_package(tmp_path) -> None:
    """A chapter finds the committed result tables from any working folder (a book for another flight
    runs copies of the chapters elsewhere): no chapter names a path relative to its folder, and every
    chapter that reads a table declares the ``results_dir`` parameter (None: the committed tables)."""
    import ast

    import papermill as pm

    for name in CHAPTERS:
        source = (NOTEBOOKS / f"{name}.py").read_text()
        assert '"../data' not in source and "'../data" not in source, name
        if "results.read(" in source or "read(\"" in source:
            params = pm.inspect_notebook(str(NOTEBOOKS / f"{name}.ipynb"))
            assert ast.literal_eval(params["results_dir"]["default"]) is None, name


@pytest.mark.slow
@pytest.mark.realdata
def test_the_book_for_a_named_flight_builds_every_chapter(tmp_path) -> None:
    """``uamlit book`` for a flight between named places runs every chapter in its own folder (reading the
    committed result tables through the package) and builds the HTML."""
    from uamlit.cli import main

    out = tmp_path / "book"
    assert main(["book", "--origin", "downtown-heliport", "--dest", "laguardia", "--altitude", "150",
                 "--out", str(out)]) == 0
    for name in CHAPTERS:
        nb = nbformat.read(out / "notebooks" / f"{name}.ipynb", as_version=4)
        errors = [o for c in nb.cells for o in c.get("outputs", []) if o.get("output_type") == "error"]
        code = [c for c in nb.cells if c.cell_type == "code"]
        assert not errors and all(c.get("execution_count") is not None for c in code), name
    assert (out / "_build" / "html" / "index.html").exists()
