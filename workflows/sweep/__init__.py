"""Layer 4, sweep: sweep files, the resume state of a sweep directory, the driver, the
executors (local pool, Dask) and the yade-batch export (docs/architecture.md, docs/sweeps.md).
"""
