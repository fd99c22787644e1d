"""The one bounded reader for every file the tool opens that a user can hand it: a regular file
(never a FIFO, device or folder, which could block or never end), at most a size cap per kind,
read once into memory. Anything else is one SeaterBenchError line naming the file and what was
expected, raised before a byte more than the cap is read.
"""

from __future__ import annotations

import errno
import os
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO

from .errors import SeaterBenchError

# Size caps per kind of file, in bytes (docs/hardening.md lists them). Each is far above what the
# tool writes itself: a scenario is a few KB, a run record a few KB, runs.csv about 2 KB per run.
SIZE_LIMITS = {
    "scenario file": 10_000_000,
    "tolerance file": 1_000_000,
    "baseline": 200_000_000,
    "run record": 10_000_000,
    "runs.csv": 2_000_000_000,
    "manifest": 50_000_000,
    "trajectory": 500_000_000,
    "batch": 2_000_000_000,
    "runs table": 2_000_000_000,
    "plot": 20_000_000,
    "investigation notes": 10_000_000,
    "bag": 20_000_000_000,
    "map": 50_000_000,
    "calibrate profile": 1_000_000,
    "margin table": 10_000_000,
}
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _human(size: int) -> str:
    return f"{size / 1e9:g} GB" if size >= 1e9 else f"{size / 1e6:g} MB"


def checked_file(path: str | Path, kind: str) -> Path:
    """`path` if it is a regular file no larger than SIZE_LIMITS[kind]; else SeaterBenchError.

    Symbolic links are followed (what they point at is checked); the size is checked again while
    reading, since a file may grow between the check and the read."""
    path, limit = Path(path), SIZE_LIMITS[kind]
    try:
        info = os.stat(path)
    except OSError as exc:
        raise SeaterBenchError(f"{path}: cannot read {kind}: {exc.strerror}") from None
    except ValueError:  # a NUL byte in the name: no file can have it
        raise SeaterBenchError(f"{path!r}: cannot read {kind}: a NUL byte in its name") from None
    if stat.S_ISDIR(info.st_mode):
        raise SeaterBenchError(f"{path}: is a folder; expected a {kind}")
    if not stat.S_ISREG(info.st_mode):
        raise SeaterBenchError(f"{path}: is not a regular file (a pipe, socket or device); expected a {kind}")
    if info.st_size > limit:
        raise SeaterBenchError(
            f"{path}: {_human(info.st_size)}, larger than {_human(limit)}; expected a {kind}"
        )
    return path


def read_bytes(path: str | Path, kind: str) -> bytes:
    """The whole of a regular file of this kind, at most SIZE_LIMITS[kind] bytes (see checked_file)."""
    path, limit = checked_file(path, kind), SIZE_LIMITS[kind]
    try:
        # O_NONBLOCK: should the path become a FIFO after the check, opening it does not block.
        descriptor = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        with os.fdopen(descriptor, "rb") as handle:
            if not stat.S_ISREG(os.fstat(handle.fileno()).st_mode):
                raise SeaterBenchError(f"{path}: is not a regular file; expected a {kind}")
            data = handle.read(limit + 1)
    except OSError as exc:
        raise SeaterBenchError(f"{path}: cannot read {kind}: {exc.strerror}") from None
    if len(data) > limit:
        raise SeaterBenchError(f"{path}: larger than {_human(limit)}; expected a {kind}")
    return data


def read_text(path: str | Path, kind: str) -> str:
    """read_bytes decoded as UTF-8; bytes that are not give one line with the line they are on."""
    data = read_bytes(path, kind)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise SeaterBenchError(
            f"{path}:{line}: not UTF-8 text (byte {exc.start}); expected a {kind}"
        ) from None


def read_png(path: str | Path) -> bytes:
    """A PNG file's bytes, checked to be one (its signature) and within the plot size cap."""
    data = read_bytes(path, "plot")
    if not data.startswith(PNG_SIGNATURE):
        raise SeaterBenchError(f"{Path(path)}: not a PNG image (no PNG signature); expected a plot")
    return data


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _current_umask()


def atomic_write(path: Path, write: Callable[[IO[bytes]], object]) -> None:
    """Call write(file_object) on a temporary file beside `path`, then rename it over `path`."""
    descriptor, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(descriptor, 0o666 & ~_UMASK)  # as open() would: mkstemp makes it 0600
        with os.fdopen(descriptor, "wb") as handle:
            write(handle)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def check_writable(path: str | Path, kind: str) -> None:
    """Raise SeaterBenchError (one line) if a file cannot be written at `path`: it is a folder,
    or its nearest existing parent is not a folder this process may create files in. Nothing is
    created: for a command that would find out only after minutes of work."""
    path = Path(path)
    if path.is_dir() or path.name == "..":
        raise SeaterBenchError(f"{path}: cannot write {kind}: {os.strerror(errno.EISDIR)}")
    existing = path.parent
    while not os.path.lexists(existing) and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise SeaterBenchError(f"{path}: cannot write {kind}: {os.strerror(errno.ENOTDIR)}")
    if not os.access(existing, os.W_OK | os.X_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise SeaterBenchError(f"{path}: cannot write {kind}: {os.strerror(errno.EACCES)}")
