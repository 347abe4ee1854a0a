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
