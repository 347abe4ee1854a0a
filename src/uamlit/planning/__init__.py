"""Chapter 3, the Graph of Convex Sets planner (``gcs``, which gathers the parts): the settings (``options``),
the graph of regions (``graph``), its convex relaxation (``relaxation``, on the stacked sparse half-spaces of
``sparse``), the randomized rounding (``rounding``) and the candidates' exact times and results
(``sequences``). The public API is these modules but ``sparse`` (internal helpers, no public names); names
are imported from them."""

__all__ = ["gcs", "options", "graph", "relaxation", "rounding", "sequences"]
