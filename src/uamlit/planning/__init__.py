"""Chapter 3, the Graph of Convex Sets planner (``gcs``): the graph of regions, its convex relaxation,
the randomized rounding and the candidates' exact times."""
