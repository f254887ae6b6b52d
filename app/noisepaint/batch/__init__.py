"""Batch bakes of many meshes, maps, sizes and UDIM tiles on Dask distributed.

:mod:`.jobfile` reads and checks a job file, :mod:`.tasks` is the work a Dask worker runs and
:mod:`.runner` drives it (``noisepaint batch JOBS.toml``). Dask is imported only when a batch
runs.
"""
from .jobfile import Bake, JobFileError, Output, read

__all__ = ["Bake", "JobFileError", "Output", "read", "run"]


def run(job, **options) -> int:
    """Run job file `job` (see :func:`noisepaint.batch.runner.run`)."""
    from .runner import run as _run

    return _run(job, **options)
