"""Imported once by a local pool's forkserver before it forks any worker (executors.WORKER_PRELOAD):
computes what every run's record names of the code that computed it (run_batch.computed_with: the
code hash and two `git` calls, cached), so that the workers inherit it instead of each running
git before its first run."""

from __future__ import annotations

from .run_batch import computed_with

computed_with()
