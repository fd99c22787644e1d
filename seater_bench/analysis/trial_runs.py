"""The runs of a recommend study as ordinary sweeps: each seed of a setting is one run_sweep
into one results store (cached, resumable, over a local pool or Dask), on one pool kept for
the whole study instead of one started per seed."""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Executor, Future
from pathlib import Path
from typing import Any

from ..runs.executors import ExecutorFactory, local_pool
from ..runs.run_batch import compile_ahead
from ..runs.store import ResultStore
from ..runs.sweep import run_sweep
from ..scenario.spec import RunSpec


class _Borrowed(Executor):
    """An executor run_sweep may shut down without ending it: the study's pool outlives a sweep."""

    def __init__(self, inner: Executor) -> None:
        self.inner = inner

    def submit(self, fn: Callable, /, *args: Any, **kwargs: Any) -> Future:
        return self.inner.submit(fn, *args, **kwargs)

    def capacity(self) -> int:
        capacity = getattr(self.inner, "capacity", None)
        if callable(capacity):
            return int(capacity())
        return int(getattr(self.inner, "_max_workers", 1) or 1)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        pass  # SweepEvaluator.close ends the pool


class _PoolKeeper:
    """The make_executor run_sweep gets: the study's one pool, made again only if a dying worker
    broke it. max_in_flight is what run_sweep sizes its batches by."""

    def __init__(self, factory: ExecutorFactory) -> None:
        self.factory, self.max_in_flight = factory, factory.max_in_flight
        self.pool: Executor | None = None

    def __call__(self) -> Executor:
        if self.pool is None or getattr(self.pool, "_broken", False):
            self.pool = self.factory()
        return _Borrowed(self.pool)

    def close(self, terminate: bool) -> None:
        if self.pool is None:
            return
        if terminate:  # workers ignore SIGINT: end them rather than leave them running
            for process in list((getattr(self.pool, "_processes", None) or {}).values()):
                if process.is_alive():
                    process.terminate()
        self.pool.shutdown(wait=not terminate, cancel_futures=True)
        self.pool = None


class SweepEvaluator:
    """Evaluator of analysis.recommend: runs specs with run_sweep into `store` and reads back
    each run's metrics (None for a run that failed). Counts the runs it computed and reused."""

    def __init__(
        self,
        store: ResultStore | str | Path,
        make_executor: ExecutorFactory | None = None,
        timeout_s: float | None = None,
        manifest: dict | None = None,
    ) -> None:
        self.store = store if isinstance(store, ResultStore) else ResultStore(store)
        self.pool = _PoolKeeper(make_executor or local_pool())
        self.timeout_s, self.manifest = timeout_s, manifest
        self.computed = self.reused = self.failed = 0
        self.order: dict[str, None] = {}

    def __call__(self, specs: list[RunSpec]) -> list[dict | None]:
        try:
            report = run_sweep(specs, self.store, self.pool, timeout_s=self.timeout_s, manifest=self.manifest)
        except KeyboardInterrupt:
            self.close(terminate=True)
            raise
        self.computed += report.computed
        self.reused += report.reused
        self.failed += report.failed
        results = []
        for spec in specs:
            self.order.setdefault(spec.run_id)
            record = self.store.finished(spec.run_id)
            results.append(None if record is None else record.metrics)
        return results

    def compile_ahead(self, specs: list[RunSpec]) -> list[Future]:
        """Have the pool build the controller of each spec (once per structure): each compiled
        library lands in the code cache, several at once, before the trials that need them
        queue behind. The futures, to wait for; close() cancels those not started."""
        from ..control.ocp import Structure

        pool, seen, futures = self.pool(), set(), []
        for spec in specs:
            structure = Structure.of(spec)
            if structure not in seen:
                seen.add(structure)
                futures.append(pool.submit(compile_ahead, spec))
        return futures

    def close(self, terminate: bool = False) -> None:
        """End the pool; write the store's runs.csv of every run the study used, and its
        manifest's counts for them (each run_sweep wrote those of its own seed only)."""
        self.pool.close(terminate)
        if self.order:
            with self.store.lock():
                self.store.write_table(list(self.order))
                manifest = self.store.manifest()
                counts = {"total": len(self.order), "computed": self.computed, "reused": self.reused}
                manifest["runs"] = {**manifest.get("runs", {}), **counts, "failed": self.failed}
                self.store.write_manifest(manifest)
