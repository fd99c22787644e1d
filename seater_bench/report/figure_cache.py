"""The report's figures cached by the content hash of their inputs, outside the results folder
(readers change nothing in it): a second report of the same folder draws nothing again.

A figure's key hashes what it is drawn from: the kind of figure, its inputs as text (the rows of
runs it draws, the table), the names of the folder's batches (each carries the CRC-32 of its
bytes, so the set of names stands for what the trajectories hold), and the code that draws it
(the package's code hash and matplotlib's version). The cache is $SEATER_BENCH_FIGURE_CACHE, else
$XDG_CACHE_HOME/seater-bench/figures, else ~/.cache/seater-bench/figures; `off` turns it off. A
cache that cannot be written only costs time.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
from collections.abc import Callable, Iterable
from pathlib import Path

from ..files import PNG_SIGNATURE, atomic_write

ENV = "SEATER_BENCH_FIGURE_CACHE"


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


def cached_png(key: str, draw: Callable[[], bytes]) -> bytes:
    """The PNG cached under `key`, else draw() (and keep it)."""
    folder = cache_dir()
    if folder is None:
        return draw()
    path = folder / f"{key}.png"
    with contextlib.suppress(OSError):
        data = path.read_bytes()
        if data.startswith(PNG_SIGNATURE):
            return data
    data = draw()
    with contextlib.suppress(OSError):
        folder.mkdir(parents=True, exist_ok=True)
        atomic_write(path, lambda f: f.write(data))
    return data
