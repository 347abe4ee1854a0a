"""Chapter 2, the free space in convex pieces: the region set type (``regions``), IRIS and the
corridor's decomposition (``iris``), and the exact shortest path among obstacles (``visibility``)."""
