"""Studies: sweeps of lighting hypotheses, rendered as jobs on dask.distributed."""

__all__: list[str] = []
