"""Chapter 2, the free space in convex pieces: IRIS (Section III-A, ``GetConvexPolygons``) and the exact
shortest path among obstacles.

The paper grows one obstacle-free convex polygon from every seed of the corridor grid with the IRIS
algorithm of Deits & Tedrake (2014) and keeps the polygons that are neither inside another polygon nor
near-duplicates. This subpackage is that step for the horizontal cruise plane (EPSG:32118 metres), in parts
(as Drake keeps its sets apart from ``Iris``), one module each; their names are imported from them
(``from uamlit.decomposition.decompose import decompose``):

* :mod:`uamlit.decomposition.pieces` -- the obstacles split exactly into convex pieces
  (:class:`ConvexPieces`: constrained Delaunay triangles merged while convex);
* :mod:`uamlit.decomposition.halfspaces` -- the polygon ``{A x <= b}`` of a set of half-planes
  (:func:`halfspace_polygon`) and the certified separating lines between an ellipse and the pieces,
  visited in Deits & Tedrake's order with one vectorised plane step;
* :mod:`uamlit.decomposition.ellipse` -- the maximum-area inscribed ellipse (:func:`mvie`, a dedicated
  5-variable barrier method; :func:`mvie_cvxpy` is the CVXPY reference);
* :mod:`uamlit.decomposition.growth` -- one IRIS region (:func:`grow_region`) and the settings
  (:class:`IrisOptions`);
* :mod:`uamlit.decomposition.decompose` -- the corridor's decomposition (:func:`decompose`): priority and
  grid seeds, filtering of contained and near-duplicate regions, gap filling, and joining the start to
  the goal (:func:`endpoints_joined`);
* :mod:`uamlit.decomposition.sets` -- the result, :class:`Decomposition`, with its save/load;
* :mod:`uamlit.decomposition.regions` -- the region type shared with GCS and the OCP, :class:`Region`, with
  its save/load.

Every returned region contains its seed, lies in the corridor and overlaps no obstacle; everything is
deterministic. Apart from IRIS, :mod:`uamlit.decomposition.visibility` finds the exact shortest path among
obstacles (:func:`shortest_path`).
"""

__all__ = ["pieces", "halfspaces", "ellipse", "growth", "decompose", "sets", "regions", "visibility"]
