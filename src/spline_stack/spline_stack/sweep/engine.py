"""Where the runs of a sweep execute: in this process, or on Dask distributed.

Both engines yield ``(run, row)`` pairs as runs complete (in any order); the caller writes them.

- :class:`LocalEngine`: a plain loop, no dependency (``--workers 0``, or Dask not installed).
- :class:`DaskEngine`: a ``distributed.Client``, either on an embedded ``LocalCluster`` of ``N``
  single-threaded worker processes (``--workers N``) or on an existing cluster
  (``--scheduler tcp://host:port``). Workers receive the spec itself (the scenario's parsed
  YAML included), so a remote worker needs this package installed but no scenario files.
"""
from __future__ import annotations

import os
import uuid
from collections.abc import Iterable, Iterator
from typing import Any

from ..errors import StackError
from .runs import run_one
from .spec import SweepSpec

__all__ = ["SweepEngineError", "LocalEngine", "DaskEngine", "make_engine", "dask_available"]


class SweepEngineError(StackError):
    """The engine cannot start (Dask missing, scheduler unreachable)."""


def dask_available() -> bool:
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


class LocalEngine:
    """Runs in this process, in run order."""

    name = "local"
    workers = 0

    def __enter__(self) -> LocalEngine:
        return self

    def __exit__(self, *exc: Any) -> None:
        pass

    def map(self, spec: SweepSpec, runs: Iterable[int], metrics: list[str]) -> Iterator[tuple[int, dict[str, Any]]]:
        for r in runs:
            yield r, run_one(spec, r, metrics)


def _dask_runs(spec: SweepSpec, runs: list[int], metrics: list[str]) -> list[tuple[int, dict[str, Any]]]:
    return [(r, run_one(spec, r, metrics)) for r in runs]


def chunk_size(n_runs: int, workers: int) -> int:
    """Runs per Dask task: about 16 tasks per worker, at most 64 runs each. Short runs (a
    compiled scalar loop takes milliseconds) then do not pay the scheduler's few milliseconds
    per task each, and an interrupted sweep still loses at most one task's runs per worker."""
    return max(1, min(64, n_runs // max(1, 16 * workers)))


def _pin_threads() -> None:
    """One BLAS/OpenMP thread per worker process: the workers are the parallelism."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        os.environ.setdefault(var, "1")


class DaskEngine:
    """Runs on Dask distributed: an embedded ``LocalCluster`` or the cluster at ``scheduler``."""

    name = "dask"

    def __init__(self, workers: int | None = None, scheduler: str | None = None) -> None:
        if not dask_available():
            raise SweepEngineError("Dask distributed is not installed (pip install dask distributed), "
                                   "or run with --workers 0")
        self.requested = workers
        self.scheduler = scheduler
        self._cluster = None
        self._client = None
        self.workers = 0

    def __enter__(self) -> DaskEngine:
        try:
            from distributed import Client, LocalCluster
        except ImportError as exc:  # checked in __init__; a broken install still gets one line
            raise SweepEngineError(f"Dask distributed cannot be imported ({exc})") from None

        if self.scheduler:
            try:
                self._client = Client(self.scheduler, timeout="10s")
            except (OSError, TimeoutError) as exc:
                raise SweepEngineError(f"--scheduler {self.scheduler}: cannot connect ({exc})") from None
        else:
            _pin_threads()
            n = self.requested or os.cpu_count() or 1
            self._cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                         dashboard_address=None, silence_logs=40)
            self._client = Client(self._cluster)
        self.workers = len(self._client.scheduler_info().get("workers", {}))
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()

    def map(self, spec: SweepSpec, runs: Iterable[int], metrics: list[str]) -> Iterator[tuple[int, dict[str, Any]]]:
        try:
            from distributed import as_completed
        except ImportError as exc:
            raise SweepEngineError(f"Dask distributed cannot be imported ({exc})") from None

        assert self._client is not None, "use the engine as a context manager"
        runs = list(runs)
        size = chunk_size(len(runs), max(1, self.workers))
        batch = uuid.uuid4().hex[:12]  # fresh task keys for every call: a second map never meets the first's
        spec_f = self._client.scatter(spec, broadcast=True, hash=False)
        futures = [self._client.submit(_dask_runs, spec_f, runs[i:i + size], metrics,
                                       key=f"sweep-{batch}-runs-{runs[i]}", pure=False)
                   for i in range(0, len(runs), size)]
        try:
            for fut in as_completed(futures):
                yield from fut.result()
        finally:
            for fut in futures:
                fut.cancel()


def make_engine(workers: int | None, scheduler: str | None) -> LocalEngine | DaskEngine:
    """``--workers 0`` or no Dask: :class:`LocalEngine`; else :class:`DaskEngine`."""
    if scheduler:
        return DaskEngine(scheduler=scheduler)
    if workers == 0 or not dask_available():
        return LocalEngine()
    return DaskEngine(workers=workers)
