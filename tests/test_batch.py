"""The Dask batch runner: real LocalCluster, real solvers, the result cache."""

import pandas as pd
import pytest

from uamlit.batch import BatchOptions, run_batch, write_table
from uamlit.pipeline import PlanConfig
from uamlit.data.scenarios import Scenario, table3_scenarios

pytestmark = [pytest.mark.realdata, pytest.mark.slow]


def _rows():
    s = {(x.origin_id, x.altitude_m): x for x in table3_scenarios()}
    inside_esb = Scenario(40.74844, -73.98566, 136.0, 15.0, origin_id="esb", name="inside an obstacle")
    return [s[("1", 163.0)], s[("2", 194.0)], inside_esb]


def test_batch_on_a_local_cluster_with_cache(buildings_path, tmp_path):
    scenarios = _rows()
    config = PlanConfig(n_cruise=(20,), n_candidates=2)
    opts = BatchOptions(methods=("bl1", "d-ocp"), workers=2, cache_dir=tmp_path / "cache")
    df = run_batch(scenarios, buildings_path, opts, config)
    assert len(df) == 6 and list(df["method"]) == ["bl1", "d-ocp"] * 3
    assert not df["cached"].any()
    # The scenario inside the Empire State Building fails with a clear message; the others go on.
    esb = df[df["origin"] == "esb"]
    assert set(esb["status"]) == {"failed"} and esb["error"].str.contains("inside obstacle").all()
    ok = df[df["origin"] != "esb"]
    assert set(ok["status"]) <= {"ok", "dnc", "failed_verification"}
    assert (ok[ok["method"] == "bl1"]["status"] == "ok").all()
    d = ok[ok["method"] == "d-ocp"]
    assert (d["n_solves"] == 1).all() and d["lower_bound_s"].notna().all()

    # A second run computes nothing again...
    again = run_batch(scenarios, buildings_path, opts, config)
    assert again["cached"].all()
    pd.testing.assert_frame_equal(df.drop(columns="cached"), again.drop(columns="cached"))
    # ... and a changed parameter recomputes the affected results.
    changed = run_batch(scenarios[:1], buildings_path, opts, PlanConfig(n_cruise=(24,), n_candidates=2))
    assert not changed["cached"].any()

    csv, pq = write_table(df, tmp_path / "out")
    back = pd.read_parquet(pq)
    assert len(back) == 6 and set(back["status"]) == set(df["status"])
    assert pd.read_csv(csv)["flight_time_s"].notna().sum() == df["flight_time_s"].notna().sum()


def test_unknown_method_is_rejected(buildings_path, tmp_path):
    with pytest.raises(ValueError, match="unknown method"):
        run_batch(_rows()[:1], buildings_path, BatchOptions(methods=("magic",), cache_dir=tmp_path))
