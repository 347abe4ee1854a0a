"""The studies, built on the pipeline, and the committed result tables of the book (``data/results/``,
:mod:`~uamlit.studies.results`, which ``uamlit results`` recomputes): the first stages on every row of
Table III (:mod:`~uamlit.studies.stages`, chapters 1-3), the experiments of chapter 4 on the book's flight
(:mod:`~uamlit.studies.ablations`), the tower-side routes (:mod:`~uamlit.studies.dense`, chapters 4-5) and,
beyond the paper (chapter 7, :mod:`~uamlit.studies.beyond`), the time-energy trade-off of one flight
(:mod:`~uamlit.studies.pareto`) and flights over grids of cruise altitudes and wind profiles on Dask
(:mod:`~uamlit.studies.altitude`). The public API is these modules; names are imported from them."""

__all__ = ["results", "stages", "ablations", "dense", "beyond", "pareto", "altitude", "atlas"]
