"""Where work runs: the process pool (or a Dask cluster), crash-proof workers, progress."""
