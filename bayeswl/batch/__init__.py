"""Batch studies: run specs, tasks and seeds, executors (local pool, Dask), the run store."""
