"""Named places: NYC heliports, airports and the Table III origins, so a flight can be given as
``--origin downtown-heliport --dest jfk`` as well as by ``LAT,LON``.

``data/places.csv`` holds one row per place: ``id``, ``aliases`` (``;``-separated), ``name``, ``lat``,
``lon`` (degrees, WGS84), ``elev_m`` (ground or pad elevation, m above mean sea level) and ``source`` (where
the coordinates and elevation come from: the FAA airport reference point or 5010 record of an airport or
heliport, or ``data/scenarios.csv`` for the Table III origins). Names match case-insensitively, with
spaces and underscores read as hyphens.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import pandas as pd

from uamlit.data.geo import parse_latlon
from uamlit.data.scenarios import DATA_DIR

PLACES_CSV = DATA_DIR / "places.csv"


@dataclass(frozen=True)
class Place:
    """A point of a flight: a named place (with its elevation) or plain coordinates (``id`` None)."""

    lat: float
    lon: float
    elev_m: float | None = None
    id: str | None = None
    name: str = ""
    source: str = ""

    @property
    def latlon(self) -> tuple[float, float]:
        return self.lat, self.lon


def _key(text: str) -> str:
    return "-".join(str(text).strip().lower().replace("_", " ").split())


@lru_cache(maxsize=1)
def load_places() -> dict[str, Place]:
    """Every place of ``data/places.csv`` by id and by each alias (normalised, see the module doc)."""
    df = pd.read_csv(PLACES_CSV, dtype={"aliases": str}, keep_default_na=False)
    out: dict[str, Place] = {}
    for r in df.itertuples():
        place = Place(float(r.lat), float(r.lon), float(r.elev_m), str(r.id), str(r.name), str(r.source))
        for name in [r.id, *filter(None, str(r.aliases).split(";"))]:
            out[_key(name)] = place
    return out


def resolve_point(text: str) -> Place:
    """``LAT,LON`` in degrees, or the id or alias of a place of ``data/places.csv``. Raises ``ValueError``
    with one line naming the accepted forms."""
    if "," in str(text):
        lat, lon = parse_latlon(text)
        return Place(lat, lon)
    place = load_places().get(_key(text))
    if place is None:
        ids = sorted({p.id for p in load_places().values()})
        raise ValueError(f"cannot parse coordinate or place {text!r}: expected LAT,LON in degrees or one of "
                         f"{', '.join(ids)} (data/places.csv)")
    return place
