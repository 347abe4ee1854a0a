"""Chapter 2, the free space in convex pieces: the set types (``regions``: one region; ``sets``: a corridor's
decomposition, with save/load), IRIS in parts (``pieces``: the obstacles' convex pieces; ``halfspaces``: the
polygon of half-planes and the separating lines; ``ellipse``: the inscribed ellipse; ``growth``: one region;
``decompose``: the corridor's decomposition), gathered by ``iris``; and the exact shortest path among
obstacles (``visibility``)."""
