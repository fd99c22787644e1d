"""No process a plugin starts outlives the command that ran it, even one that left its worker's
process group (a double-forked daemon, `setsid`): the command's process becomes a child
subreaper (Linux prctl PR_SET_CHILD_SUBREAPER), so every orphan among its descendants is
re-parented to it instead of to init, and kill_orphans() kills them all as the command ends.
SIGTERM ends a sweep or a run as Ctrl-C does (terminated_as_interrupt), so that its cleanup runs.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import time
from collections.abc import Iterator
from pathlib import Path

PR_SET_CHILD_SUBREAPER = 36  # linux/prctl.h
PR_SET_PDEATHSIG = 1
# How long kill_orphans keeps killing (an orphan's own children are re-parented to us in turn).
KILL_ROUNDS_S = 2.0


def become_subreaper() -> bool:
    """Make this process the one orphans among its descendants go to; False where the platform
    has no such thing (not Linux)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def die_with_parent() -> bool:
    """Have the kernel SIGKILL this process when its parent ends, however it ends (SIGKILL too:
    no cleanup of the parent's runs then). For helper processes forked to share a command's
    work; False where the platform has no such thing (not Linux)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _children() -> dict[int, bool]:
    """This process's children: pid -> whether it still runs (else a zombie, to be reaped)."""
    ours = os.getpid()
    found = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == ours:
            found[int(entry.name)] = fields[0] not in ("Z", "X")
    return found


def _machinery() -> set[int]:
    """multiprocessing's own helper processes (the forkserver, the resource tracker): they end
    by themselves once this process does, and are not to be killed before."""
    pids = set()
    with contextlib.suppress(Exception):
        from multiprocessing import forkserver, resource_tracker

        for helper in (forkserver._forkserver, resource_tracker._resource_tracker):
            pid = getattr(helper, "_forkserver_pid", None) or getattr(helper, "_pid", None)
            if pid:
                pids.add(pid)
    return pids


def kill_orphans() -> int:
    """SIGKILL (and reap) every child of this process but multiprocessing's helpers, again as
    long as new ones turn up (for at most KILL_ROUNDS_S): what plugins left. How many it killed."""
    if not Path("/proc/self/stat").exists():
        return 0
    spare, killed = _machinery(), 0
    deadline = time.monotonic() + KILL_ROUNDS_S
    while time.monotonic() < deadline:
        left = {pid: running for pid, running in _children().items() if pid not in spare}
        if not left:
            break
        for pid, running in left.items():
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.kill(pid, signal.SIGKILL)
                killed += running
            with contextlib.suppress(ChildProcessError):
                os.waitpid(pid, 0)
    return killed


@contextlib.contextmanager
def terminated_as_interrupt() -> Iterator[None]:
    """In the block, SIGTERM raises KeyboardInterrupt (the command stops as after Ctrl-C, saving
    what it has and killing its workers); the earlier handler is put back after."""

    from ..control.interrupts import interrupt  # counted: a solve that swallows it re-raises it

    try:
        earlier = signal.signal(signal.SIGTERM, interrupt)
    except ValueError:  # not the main thread: signals stay as they are
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, earlier)
