"""Design studies: many designs over many logs, run on Dask (docs/studies.md)."""
