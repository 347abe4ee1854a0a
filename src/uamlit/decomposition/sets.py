"""The corridor's decomposition as a set of regions (:class:`Decomposition`), with how it was obtained,
and its save/load (JSON through :func:`uamlit.decomposition.regions.save_regions`).

:mod:`uamlit.decomposition.regions` holds the region type itself; :func:`uamlit.decomposition.decompose.decompose`
makes a :class:`Decomposition`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

from uamlit.data.geo import CorridorGeometry
from uamlit.decomposition.growth import IrisOptions
from uamlit.decomposition.regions import Region, load_regions, save_regions

__all__ = ["Decomposition"]

#: ``meta["kind"]`` of a saved decomposition: a format tag, the path of the module that gathered IRIS's
#: names when the format was fixed (no longer a module; kept so saved files stay the same), and the kinds
#: of earlier versions it still reads (the module path before the stage subpackages).
_KIND = "uamlit.decomposition.iris.Decomposition"
_KINDS_READ = (_KIND, "uamlit.iris.Decomposition")
#: Fields not saved as plain ``meta`` entries.
_SPECIAL = ("regions", "corridor", "options", "region_times_s")


@dataclass(frozen=True, eq=False)
class Decomposition:
    """Convex obstacle-free regions covering a corridor, with how they were obtained."""

    regions: tuple[Region, ...]
    corridor: CorridorGeometry
    options: IrisOptions
    n_obstacles: int
    n_pieces: int
    #: Grid seeds considered (gap-filling seeds are counted separately).
    seeds_tried: int
    #: Seeds grown into a region (grid and gap seeds).
    seeds_used: int
    #: Seeds skipped because they lie inside or on an obstacle.
    seeds_in_obstacle: int
    #: Seeds skipped because they lie in an already grown region.
    seeds_covered: int
    #: Seeds added by the gap-filling pass.
    gap_seeds: int
    #: Regions discarded as contained in another region or near-duplicates.
    regions_discarded: int
    free_area_m2: float
    covered_area_m2: float
    prep_s: float
    growth_s: float
    gap_fill_s: float
    filtering_s: float
    #: Growth time of each kept region, seconds (aligned with ``regions``).
    region_times_s: tuple[float, ...] = field(repr=False)
    #: Priority seeds (start, goal, ...) grown into a region before the grid.
    priority_seeds: int = 0
    #: Seeds added along the exact shortest path to join the start to the goal.
    path_seeds: int = 0
    #: Whether the kept regions' overlap graph joins the first and last priority seed (``None``: not
    #: asked, fewer than two priority seeds or ``connect_priority_seeds`` off).
    endpoints_connected: bool | None = None
    connect_s: float = 0.0

    @property
    def coverage(self) -> float:
        """area(union of regions) / area(corridor minus obstacles)."""
        return self.covered_area_m2 / self.free_area_m2 if self.free_area_m2 > 0 else 1.0

    @property
    def seeds_skipped(self) -> int:
        return self.seeds_in_obstacle + self.seeds_covered

    @property
    def total_s(self) -> float:
        return self.prep_s + self.growth_s + self.gap_fill_s + self.filtering_s + self.connect_s

    @property
    def timings(self) -> dict[str, float]:
        return {"prep": self.prep_s, "growth": self.growth_s, "gap_fill": self.gap_fill_s,
                "filtering": self.filtering_s, "connect": self.connect_s, "total": self.total_s}

    def summary(self) -> str:
        return (f"{len(self.regions)} regions from {self.seeds_used} seeds "
                f"({self.seeds_tried} grid seeds, {self.seeds_in_obstacle} in obstacles, "
                f"{self.seeds_covered} already covered, {self.gap_seeds} gap seeds, "
                f"{self.priority_seeds} priority and {self.path_seeds} path seeds, "
                f"{self.regions_discarded} discarded); coverage {100 * self.coverage:.2f} % "
                f"in {self.total_s:.2f} s")

    def save(self, path: str | Path) -> None:
        """Write the regions and this report as JSON (atomic; :func:`uamlit.decomposition.regions.save_regions`)."""
        c = self.corridor
        meta = {
            "kind": _KIND,
            "corridor": {"start": list(c.start), "goal": list(c.goal), "half_width_m": c.half_width_m,
                         "end_margin_m": c.end_margin_m},
            "options": asdict(self.options),
            "region_times_s": list(self.region_times_s),
        }
        for f in fields(self):
            if f.name not in _SPECIAL:
                meta[f.name] = getattr(self, f.name)
        save_regions(self.regions, path, meta)

    @classmethod
    def load(cls, path: str | Path) -> "Decomposition":
        regions, meta = load_regions(path)
        if meta.get("kind") not in _KINDS_READ:
            raise ValueError(f"{path} is not a saved {_KIND}")
        c = meta["corridor"]
        corridor = CorridorGeometry(tuple(c["start"]), tuple(c["goal"]), float(c["half_width_m"]),
                                    float(c["end_margin_m"]))
        kw = {f.name: meta[f.name] for f in fields(cls)  # files of older versions lack the newer fields
              if f.name not in _SPECIAL and f.name in meta}
        known = {f.name for f in fields(IrisOptions)}
        options = IrisOptions(**{k: v for k, v in meta["options"].items() if k in known})
        return cls(tuple(regions), corridor, options, region_times_s=tuple(
            meta["region_times_s"]), **kw)
