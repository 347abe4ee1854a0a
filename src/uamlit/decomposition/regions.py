"""Convex regions: the data type shared by IRIS (which makes them), GCS and the OCP (which use them).

A region is an obstacle-free convex polygon in EPSG:32118 metres, ``{x : A x <= b}``, with the ellipse
``{C u + d : |u| <= 1}`` that IRIS inscribed in it and the seed it grew from.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
import shapely
from numpy.typing import NDArray

from uamlit.margins import CONTAIN_TOL_M, SNAP_NORMAL, SNAP_STEP_M, snapped


@dataclass(frozen=True, eq=False)
class Region:
    """One convex obstacle-free polygon, ``A x <= b`` (rows of ``A`` are unit normals, to 1e-6 once
    :meth:`snapped`)."""

    id: int
    A: NDArray[np.float64]
    b: NDArray[np.float64]
    seed: NDArray[np.float64]
    C: NDArray[np.float64]
    d: NDArray[np.float64]
    iterations: int
    #: Vertices of the polygon, counter-clockwise (m, 2); computed from (A, b) by the maker.
    vertices: NDArray[np.float64] = field(repr=False)

    @classmethod
    def box(cls, rid: int, x0: float, x1: float, y0: float, y1: float) -> "Region":
        """The axis-aligned rectangle ``[x0, x1] x [y0, y1]`` as a region (tests, hand-made examples)."""
        A = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
        v = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)
        return cls(rid, A, np.array([x1, -x0, y1, -y0], float), v.mean(0), np.eye(2), v.mean(0), 1, v)

    @classmethod
    def from_convex_polygon(cls, rid: int, polygon: shapely.Polygon) -> "Region":
        """A convex polygon as a region: unit-normal rows of its edges, counter-clockwise vertices, the
        centroid as seed and ellipse centre (unit ellipse shape). For regions made by construction rather
        than grown (the bridges of :mod:`uamlit.decomposition.decompose`, tests)."""
        poly = shapely.geometry.polygon.orient(shapely.convex_hull(polygon), 1.0)
        v = np.asarray(poly.exterior.coords)[:-1]
        e = np.roll(v, -1, axis=0) - v
        keep = np.linalg.norm(e, axis=1) > 1e-9
        v, e = v[keep], e[keep]
        nrm = np.stack([e[:, 1], -e[:, 0]], 1)
        nrm /= np.linalg.norm(nrm, axis=1)[:, None]
        c = np.asarray(poly.centroid.coords[0])
        return cls(rid, nrm, np.sum(nrm * v, 1), c, np.eye(2), c, 0, v)

    @property
    def polygon(self) -> shapely.Polygon:
        return shapely.Polygon(self.vertices)

    @property
    def area_m2(self) -> float:
        return float(self.polygon.area)

    def contains(self, xy: NDArray[np.float64], tol_m: float = CONTAIN_TOL_M) -> NDArray[np.bool_] | bool:
        """Whether points (..., 2) satisfy ``A x <= b + tol``."""
        xy = np.asarray(xy, float)
        return np.all(xy @ self.A.T <= self.b + tol_m, axis=-1)

    def snapped(self) -> "Region":
        """This region with its rows on a binary grid (:func:`uamlit.margins.snapped`), shrunk to lie
        inside it, so that the same region computed on two machines (rows equal to about 1e-13 in the
        normals and 1e-9 m in the offsets) is the same bits for the solvers that take it (Clarabel and
        IPOPT amplify a last bit into another optimum within their tolerances). Normals go to multiples of
        :data:`~uamlit.margins.SNAP_NORMAL`; the offsets, taken from the ellipse centre rounded to a metre,
        go down to the next multiple of :data:`~uamlit.margins.SNAP_STEP_M` after the largest shift that
        rounding the normal causes over the region (at most a few millimetres), so every point of the
        snapped region is in this one. Snapping a snapped region changes nothing. The vertices are kept
        (:func:`uamlit.decomposition.growth.grow_region` recomputes them)."""
        ref = snapped(self.d, 1.0)
        A = snapped(self.A, SNAP_NORMAL)
        c = self.b - self.A[:, 0] * ref[0] - self.A[:, 1] * ref[1]     # offsets from the reference point
        reach = float(np.max(np.abs(self.vertices - ref).sum(axis=1)))
        steps = (c - np.abs(A - self.A).sum(axis=1) * reach) / SNAP_STEP_M
        c = np.floor(steps + 1e-6) * SNAP_STEP_M     # (an offset already on the grid stays there)
        return Region(self.id, A, c + A[:, 0] * ref[0] + A[:, 1] * ref[1], self.seed, self.C, self.d,
                      self.iterations, self.vertices)

    def to_dict(self) -> dict:
        return {
            "id": int(self.id),
            "A": self.A.tolist(),
            "b": self.b.tolist(),
            "seed": self.seed.tolist(),
            "C": self.C.tolist(),
            "d": self.d.tolist(),
            "iterations": int(self.iterations),
            "vertices": self.vertices.tolist(),
        }

    @classmethod
    def from_dict(cls, d: dict) -> "Region":
        arr = lambda k: np.asarray(d[k], float)  # noqa: E731
        return cls(int(d["id"]), arr("A"), arr("b"), arr("seed"), arr("C"), arr("d"), int(d["iterations"]),
                   arr("vertices"))


def overlaps_joining(overlaps: NDArray, min_area_m2: float, min_radius_m: float = 0.0) -> NDArray[np.bool_]:
    """Which of the ``overlaps`` (intersections of two convex regions, shapely polygons) join their two
    regions: area above ``min_area_m2`` and, with ``min_radius_m`` > 0, holding a disc of that radius
    (a convex polygon does iff its inward offset by the radius is not empty). The one rule of the
    decomposition's connectivity and of the planner's graph."""
    overlaps = np.asarray(overlaps, dtype=object)
    ok = shapely.area(overlaps) > min_area_m2 if len(overlaps) else np.zeros(0, bool)
    if min_radius_m > 0 and ok.any():
        ok &= ~shapely.is_empty(shapely.buffer(overlaps, -min_radius_m, join_style="mitre"))
    return ok


def save_regions(regions: Sequence[Region], path: str | Path, meta: dict | None = None) -> None:
    """Write regions (and optional metadata) as JSON, atomically."""
    from uamlit.io import atomic_write_text

    atomic_write_text(path, json.dumps({"meta": meta or {}, "regions": [r.to_dict() for r in regions]}))


def load_regions(path: str | Path) -> tuple[list[Region], dict]:
    data = json.loads(Path(path).read_text())
    return [Region.from_dict(r) for r in data["regions"]], data.get("meta", {})
