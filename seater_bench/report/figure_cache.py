"""The report's figures cached by the content hash of their inputs, outside the results folder
(readers change nothing in it): a second report of the same folder draws nothing again.

A figure's key hashes what it is drawn from: the kind of figure, its inputs (the rows of runs it
draws or the table, as frame_digest: their columns, types and pandas' hash of each row), the
names of the folder's batches (each carries the CRC-32 of its bytes, so the set of names stands
for what the trajectories hold), and the code that draws it (the package's code hash and
matplotlib's version). The cache is $SEATER_BENCH_FIGURE_CACHE, else
$XDG_CACHE_HOME/seater-bench/figures, else ~/.cache/seater-bench/figures; `off` turns it off. A
cache that cannot be written only costs time.

cached_pngs draws the figures the cache lacks in parallel, in $SEATER_BENCH_FIGURE_WORKERS forked
processes (default: one a core; 1: one after the other, in this process): matplotlib draws a
figure on one core, and a report's figures (some 0.25 s each of ticks, text and PNG encoding) are
most of its time.
"""

from __future__ import annotations

import contextlib
import hashlib
import multiprocessing
import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import TYPE_CHECKING, cast

from ..errors import SeaterBenchError
from ..files import PNG_SIGNATURE, atomic_write

if TYPE_CHECKING:
    import pandas as pd

ENV = "SEATER_BENCH_FIGURE_CACHE"
WORKERS_ENV = "SEATER_BENCH_FIGURE_WORKERS"


def cache_dir() -> Path | None:
    """Where figures are cached, or None when the cache is off."""
    configured = os.environ.get(ENV)
    if configured == "off":
        return None
    if configured:
        return Path(configured)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "seater-bench" / "figures"


def figure_key(kind: str, inputs: Iterable[str]) -> str:
    """The content hash of one figure's inputs (see the module docstring)."""
    import matplotlib

    from ..runs.provenance import code_hash

    digest = hashlib.sha256(f"{kind}\0{code_hash()}\0{matplotlib.__version__}".encode())
    for text in inputs:
        digest.update(b"\0" + text.encode())
    return digest.hexdigest()[:32]


def frame_digest(frame: pd.DataFrame) -> str:
    """A table as a figure's input: the SHA-256 of its columns, their types and pandas' hash of
    each row, in order. (Its CSV took 6.2 s for 100,020 runs, this 0.28 s: the keys of a report
    of 10^5 runs cost 12 s of its 21 s with every figure cached.)"""
    import pandas as pd

    digest = hashlib.sha256("\0".join(f"{name}:{kind}" for name, kind in frame.dtypes.items()).encode())
    digest.update(pd.util.hash_pandas_object(frame, index=False).to_numpy().tobytes())
    return digest.hexdigest()


Draw = Callable[[], bytes]


def cached_png(key: str, draw: Draw) -> bytes:
    """The PNG cached under `key`, else draw() (and keep it)."""
    return cached_pngs([(key, draw)])[0]


def figure_workers() -> int:
    """How many processes draw a report's figures ($SEATER_BENCH_FIGURE_WORKERS, else one a core)."""
    configured = os.environ.get(WORKERS_ENV, "").strip()
    if not configured:
        return os.cpu_count() or 1
    if not configured.isdigit() or int(configured) < 1:
        raise SeaterBenchError(f"${WORKERS_ENV}: expected a number of processes >= 1, got {configured!r}")
    return int(configured)


def cached_pngs(figures: Sequence[tuple[str, Draw]]) -> list[bytes]:
    """cached_png of each (key, draw); those not cached drawn on figure_workers() processes."""
    folder = cache_dir()
    found = [_read(folder, key) for key, _ in figures]
    missing = [index for index, png in enumerate(found) if png is None]
    drawn = _draw_all([figures[index][1] for index in missing], figure_workers())
    for index, png in zip(missing, drawn):
        found[index] = png
        _keep(folder, figures[index][0], png)
    return cast("list[bytes]", found)  # each missing one drawn now


def _read(folder: Path | None, key: str) -> bytes | None:
    if folder is None:
        return None
    with contextlib.suppress(OSError):
        data = (folder / f"{key}.png").read_bytes()
        if data.startswith(PNG_SIGNATURE):
            return data
    return None


def _keep(folder: Path | None, key: str, data: bytes) -> None:
    if folder is None:
        return
    with contextlib.suppress(OSError):
        folder.mkdir(parents=True, exist_ok=True)
        atomic_write(folder / f"{key}.png", lambda f: f.write(data))


# The draws of the figures being drawn in parallel: a forked process inherits them (a draw is a
# closure over loaded runs, which pickling would copy to each process).
_DRAWS: list[Draw] = []


def _draw_one(index: int) -> bytes:
    return _DRAWS[index]()


def _draw_all(draws: list[Draw], workers: int) -> list[bytes]:
    workers = min(workers, len(draws))
    if workers < 2 or "fork" not in multiprocessing.get_all_start_methods():
        return [draw() for draw in draws]
    from ..runs.orphans import die_with_parent

    global _DRAWS
    _DRAWS = draws
    try:
        # A process that dies breaks the pool (BrokenProcessPool), where multiprocessing.Pool
        # would wait for it for ever; each dies with this one, however it ends.
        context = multiprocessing.get_context("fork")
        with ProcessPoolExecutor(workers, mp_context=context, initializer=die_with_parent) as pool:
            return list(pool.map(_draw_one, range(len(draws))))
    finally:
        _DRAWS = []
