"""The committed result tables (uamlit.studies.results): read from any folder, rewritten only when a
result changed, and every table a chapter reads is committed."""

from __future__ import annotations

import pandas as pd
import pytest

from uamlit.studies import results


def test_a_table_is_rewritten_only_when_a_result_changed(tmp_path) -> None:
    df = pd.DataFrame({"origin": ["1", "1"], "method": ["bl1", "gcs-ocp"], "flight_time_s": [479.9, 470.2],
                       "runtime_s": [0.04, 9.1], "ipopt_time_s": [None, 7.7]})
    csv = tmp_path / "table3.csv"
    assert not results.same_results(df, csv)
    csv.write_text(df.to_csv(index=False))
    assert results.same_results(df, csv)
    assert results.same_results(df.assign(runtime_s=[0.05, 9.8], ipopt_time_s=[None, 8.0]), csv)   # run times only
    assert not results.same_results(df.assign(flight_time_s=[479.9, 470.3]), csv)


def test_keep_or_write_keeps_an_unchanged_table(tmp_path) -> None:
    said = []
    df = pd.DataFrame({"origin": ["5"], "flight_time_s": [694.4], "runtime_s": [3.1], "cached": [True]})
    path = results.keep_or_write(df, "t", said.append, tmp_path)
    first = path.read_text()
    assert "cached" not in first and (tmp_path / "t.parquet").exists()
    results.keep_or_write(df.assign(runtime_s=[4.0]), "t", said.append, tmp_path)
    assert path.read_text() == first and "unchanged" in said[-1]
    results.keep_or_write(df.assign(flight_time_s=[694.5]), "t", said.append, tmp_path)
    assert path.read_text() != first
    assert results.read("t", tmp_path)["origin"].tolist() == ["5"]   # origins stay text


def test_a_missing_table_names_the_command_that_writes_it(tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match="uamlit results"):
        results.read("table3", tmp_path)
    with pytest.raises(ValueError, match="unknown study"):
        results.run_results(None, ("tables",), folder=tmp_path)


def test_every_table_the_chapters_read_is_committed() -> None:
    names = {"table3", "protocols", "stages", "search", "short_routes", "bounds_between", "schemes",
             "allocation", "end_blocks", "pareto", "wind", "altitudes", "scaling", "dense"}
    for name in names:
        assert len(results.read(name)) > 0, name


@pytest.mark.slow
@pytest.mark.realdata
def test_a_sample_of_the_results_recomputes_to_the_committed_tables(buildings_path, tmp_path) -> None:
    """A sample of ``uamlit results`` recomputed from scratch (its own cache) equals the committed tables:
    Table III's rows 1/163 and 5/136 (the book's flight) by BL1, D-OCP and GCS-OCP, and chapter 4's short
    routes. The committed tables are what the chapters show; a machine that computes them otherwise would
    show another book."""
    from uamlit.batch import TABLE3_METHODS, BatchOptions, run_batch
    from uamlit.data.scenarios import table3_scenarios
    from uamlit.studies.ablations import short_routes_table

    rows = [s for s in table3_scenarios() if (s.origin_id, s.altitude_m) in {("1", 163.0), ("5", 136.0)}]
    ours = run_batch(rows, buildings_path, BatchOptions(methods=TABLE3_METHODS, workers=2, cache_dir=tmp_path))
    committed = results.read("table3").set_index(["origin", "altitude_m", "method"])
    exact = ["status", "status_reason", "stop_reason", "n_solves", "n_obstacles", "n_regions", "nlp_variables",
             "nlp_constraints", "best_solve"]
    close = {"flight_time_s": 1e-3, "lower_bound_s": 1e-3, "gap_pct": 0.01, "energy_MJ": 1e-3,
             "integration_drift_m": 1e-3, "min_clearance_m": 1e-3}
    for _, row in ours.iterrows():
        ref = committed.loc[(str(row["origin"]), float(row["altitude_m"]), row["method"])]
        for c in exact:
            if c in ref.index and pd.notna(ref[c]):
                assert row[c] == ref[c], (row["origin"], row["altitude_m"], row["method"], c)
        for c, tol in close.items():
            if c in ref.index and pd.notna(ref[c]):
                assert abs(float(row[c]) - float(ref[c])) <= tol, (row["origin"], row["altitude_m"], row["method"], c)
    short = short_routes_table()
    pd.testing.assert_frame_equal(short.round(6), results.read("short_routes").round(6), check_dtype=False)
