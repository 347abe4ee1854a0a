"""Shared fixtures. Real-data tests read the building file named by ``UAMLIT_BUILDINGS``."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
_DEFAULT = REPO.parent / "shared" / "data" / "nyc_tall_buildings.geojson"


@pytest.fixture(scope="session")
def buildings_path() -> Path:
    """Path of the real NYC building file. In CI (``CI`` set) a missing file is an error, not a skip."""
    path = Path(os.environ.get("UAMLIT_BUILDINGS", _DEFAULT))
    if not path.exists():
        if os.environ.get("CI"):
            pytest.fail(f"UAMLIT_BUILDINGS={path} does not exist")
        pytest.skip(f"real building data not available at {path}")
    return path


@pytest.fixture(scope="session")
def buildings(buildings_path):
    """The real buildings as loaded by ``uamlit.buildings.load_buildings`` (loaded once per session)."""
    from uamlit.buildings import load_buildings

    return load_buildings(buildings_path).buildings
