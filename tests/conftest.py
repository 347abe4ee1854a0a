"""Shared fixtures. Real-data tests read the building file named by ``UAMLIT_BUILDINGS``, else the
embedded default ``data/buildings/nyc_tall_buildings.parquet``."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def buildings_path() -> Path:
    """Path of the real NYC building file, as every command resolves it (``$UAMLIT_BUILDINGS``, else the
    embedded default). In CI (``CI`` set) a missing file is an error, not a skip."""
    from uamlit.data.buildings import BuildingDataError, resolve_buildings_path

    try:
        return resolve_buildings_path(None)
    except BuildingDataError as exc:
        if os.environ.get("CI"):
            pytest.fail(str(exc))
        pytest.skip(f"real building data not available: {exc}")


@pytest.fixture(scope="session")
def buildings(buildings_path):
    """The real buildings as loaded by ``uamlit.data.buildings.load_buildings`` (loaded once per session)."""
    from uamlit.data.buildings import load_buildings

    return load_buildings(buildings_path).buildings


def _frozen(result):
    """``result`` with its trajectory's arrays read-only, so that no test can change a shared solve for
    another (the tests copy what they perturb)."""
    import dataclasses

    import numpy as np

    for f in dataclasses.fields(result.trajectory):
        v = getattr(result.trajectory, f.name)
        if isinstance(v, np.ndarray):
            v.flags.writeable = False
    return result


@pytest.fixture(scope="session")
def dogleg_n20():
    """The dog-leg of ``test_ocp`` (three boxes around two buildings) solved at N_cr = 20 with the default
    options, which test_ocp, test_beyond and test_golden start from: solved once per worker (about 5 s)."""
    from test_ocp import PATH, PROBLEM, REGIONS
    from uamlit.trajectory.ocp import solve_gcs_ocp

    return _frozen(solve_gcs_ocp(PROBLEM, REGIONS, PATH, 20))


@pytest.fixture(scope="session")
def corner_n20():
    """The corner of ``test_verify`` (4 km east, 1 km north) solved at N_cr = 20 with the default options,
    which test_verify and test_flown start from: solved once per worker."""
    from test_verify import PATH, PROBLEM, REGIONS
    from uamlit.trajectory.ocp import solve_gcs_ocp

    return _frozen(solve_gcs_ocp(PROBLEM, REGIONS, PATH, 20))
