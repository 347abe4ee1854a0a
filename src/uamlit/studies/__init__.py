"""Studies beyond the paper (chapter 7), built on the pipeline: the time-energy trade-off of one flight
(:mod:`~uamlit.studies.pareto`), and flights over grids of cruise altitudes and wind profiles on Dask
(:mod:`~uamlit.studies.altitude`)."""
