"""Batch work over many runs: one executor (a local pool or a Dask cluster) for the campaign and the sweep."""
