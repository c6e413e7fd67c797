"""Studies of many runs: sweep files, running them (processes or Dask), their results
and summaries."""
