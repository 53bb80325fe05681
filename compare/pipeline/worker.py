"""What every Dask worker runs as it starts (its own module: it imports ``distributed``,
which the serial road never loads)."""

from __future__ import annotations

from distributed.diagnostics.plugin import WorkerPlugin

from compare import backend

__all__ = ["WorkerSetup"]


class WorkerSetup(WorkerPlugin):
    """Runs in every Dask worker as it starts (restarted ones too): the
    project's Mitsuba variant and libLLVM (:func:`compare.backend.mitsuba`),
    Dr.Jit's thread pool sized ``threads``."""

    name = "lighting-compare-setup"

    def __init__(self, threads: int | None):
        self.threads = threads

    def setup(self, worker=None):
        backend.mitsuba()
        if self.threads:
            import drjit as dr  # noqa: PLC0415 - drjit loads only after backend.mitsuba() has set libLLVM's path

            dr.set_thread_count(int(self.threads))
