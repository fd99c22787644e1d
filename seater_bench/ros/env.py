"""Finding ROS 1 and running a private rosmaster on a free loopback port.

ROS 1 comes from Debian's own packages (`make ros-deps`); the project's venv sees them through a
`.pth` file that appends /usr/lib/python3/dist-packages at the END of sys.path, so the venv's own
numpy, yaml, ... always win and only what the venv lacks (rospy, rosbag, the messages) comes
from Debian.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any
from urllib.parse import urlsplit

from ..errors import SeaterBenchError

INSTALL_HINT = (
    "ROS 1 is not installed: run `make ros-deps` (Debian bookworm: apt-get install ros-core "
    "python3-rospy python3-rosbag python3-geometry-msgs python3-nav-msgs python3-tf2-ros "
    "python3-visualization-msgs)"
)
DEBIAN_DIST_PACKAGES = "/usr/lib/python3/dist-packages"


def missing() -> str | None:
    """Why ROS cannot be used here (one line), or None if it can."""
    if shutil.which("rosmaster") is None or shutil.which("rosbag") is None:
        return INSTALL_HINT
    try:
        import geometry_msgs.msg  # noqa: F401
        import nav_msgs.msg  # noqa: F401
        import rospy  # noqa: F401
        import tf2_msgs.msg  # noqa: F401
        import visualization_msgs.msg  # noqa: F401 - the sim's obstacle markers
    except ImportError as exc:
        return f"{INSTALL_HINT}; then this Python must see {DEBIAN_DIST_PACKAGES} ({exc})"
    return None


def require() -> None:
    """Raise SeaterBenchError with the install line if ROS is missing."""
    reason = missing()
    if reason:
        raise SeaterBenchError(reason)


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


MASTER_WAIT_S = 10.0  # how long a node started by hand waits for ROS_MASTER_URI to answer


def check_master_uri(uri: str | None) -> str:
    """ROS_MASTER_URI checked: http://HOST:PORT/ (what rospy needs), else SeaterBenchError."""
    if not uri:
        raise SeaterBenchError("ROS_MASTER_URI is not set: expected e.g. http://localhost:11311/")
    try:
        parts = urlsplit(uri.strip())
        wellformed = parts.scheme == "http" and bool(parts.hostname) and 1 <= (parts.port or 0) <= 65535
    except ValueError:  # an unclosed [IPv6 bracket, a port that is not a number or out of range
        wellformed = False
    if not wellformed:
        raise SeaterBenchError(
            f"ROS_MASTER_URI {uri!r}: expected http://HOST:PORT/ with a port in 1-65535, "
            "e.g. http://localhost:11311/"
        )
    return uri.strip()


def wait_for_master(uri: str, timeout_s: float | None = None) -> None:
    """Return once the ROS master at `uri` answers; SeaterBenchError after timeout_s (default
    MASTER_WAIT_S) if none does (rospy itself would wait for ever)."""
    import xmlrpc.client

    timeout_s = MASTER_WAIT_S if timeout_s is None else timeout_s
    deadline = time.monotonic() + timeout_s
    while True:
        left = deadline - time.monotonic()
        try:
            with _socket_timeout(max(0.1, min(left, 2.0))):
                xmlrpc.client.ServerProxy(uri).getPid("/seater_bench")
            return
        except (OSError, xmlrpc.client.Error):
            pass
        if time.monotonic() + 0.2 > deadline:
            raise SeaterBenchError(
                f"no ROS master answers at ROS_MASTER_URI {uri} within {timeout_s:g} s: "
                "start `roscore` first, or point ROS_MASTER_URI at a running one"
            )
        time.sleep(0.2)


@contextmanager
def _socket_timeout(seconds: float) -> Iterator[None]:
    previous = socket.getdefaulttimeout()
    socket.setdefaulttimeout(seconds)
    try:
        yield
    finally:
        socket.setdefaulttimeout(previous)


# The reaper: a small process that outlives us by design. We tell it (over its stdin) the
# process groups of a graph as they start, and the scratch paths the run writes; when its stdin
# reaches EOF, because we closed it or because we died in any way (SIGKILL included), it kills
# every group listed, waits (briefly) for them to go, and removes the paths. A process group,
# not a pid: `rosbag record` is a wrapper around the child that writes the bag.
REAPER_SCRIPT = """
import os, shutil, signal, sys, time
groups, paths = [], []
for line in sys.stdin:
    (groups.append(int(line[1:])) if line[0] == "+" else paths.append(line[1:].rstrip("\\n")))
for pid in groups:
    try:
        os.killpg(pid, signal.SIGKILL)
    except OSError:
        pass
deadline = time.monotonic() + 2.0
while time.monotonic() < deadline and groups:
    try:
        os.killpg(groups[-1], 0)
        time.sleep(0.02)
    except OSError:
        groups.pop()
for path in paths:
    if os.path.isdir(path) and not os.path.islink(path):
        shutil.rmtree(path, ignore_errors=True)
    elif os.path.lexists(path):
        os.unlink(path)
"""


class Reaper:
    """Kills the listed process groups when this process dies, however it dies (see above)."""

    def __init__(self) -> None:
        self.process = subprocess.Popen(
            [sys.executable, "-I", "-c", REAPER_SCRIPT],
            stdin=subprocess.PIPE,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,  # Ctrl-C at the terminal must not take it down before us
        )
        self._pipe: IO[bytes] = self.process.stdin  # type: ignore[assignment]

    def _send(self, line: str) -> None:
        try:
            self._pipe.write(line.encode())
            self._pipe.flush()
        except (BrokenPipeError, ValueError):  # the reaper is gone or closed: nothing to tell
            pass

    def watch(self, process: subprocess.Popen) -> None:
        self._send(f"+{process.pid}\n")

    def remove_at_exit(self, path: Path) -> None:
        """Have `path` (a scratch folder or a partial file) removed once the graph is dead."""
        if "\n" not in str(path):
            self._send(f"-{path}\n")

    def close(self) -> None:
        """Stop the reaper; it kills whatever group is still listed and removes the paths."""
        try:
            self._pipe.close()
        except BrokenPipeError:
            pass
        self.process.wait(10)


def start_group(reaper: Reaper, command: list[str], **popen: Any) -> subprocess.Popen:
    """Popen `command` as the leader of a new process group that `reaper` kills if we die."""
    process = subprocess.Popen(command, start_new_session=True, **popen)
    reaper.watch(process)
    return process


# Scratch folders of a run are named with the pid of the process that made them, so that a later
# run removes those whose maker is gone (killed before its own cleanup could run).
SCRATCH_PREFIXES = ("seater-ros-", "seater-run-")


def scratch_folder(prefix: str) -> Path:
    """A new temporary folder named prefix + our pid; removes stale ones of dead processes first."""
    remove_stale_scratch()
    return Path(tempfile.mkdtemp(prefix=f"{prefix}{os.getpid()}-"))


def remove_stale_scratch(root: Path | None = None) -> list[Path]:
    """Remove the scratch folders (SCRATCH_PREFIXES) whose making process is no longer alive."""
    removed = []
    root = Path(tempfile.gettempdir()) if root is None else root
    for prefix in SCRATCH_PREFIXES:
        for folder in root.glob(f"{prefix}*-*"):
            owner = folder.name[len(prefix) :].split("-", 1)[0]
            if owner.isdigit() and not pid_alive(int(owner)) and folder.is_dir():
                shutil.rmtree(folder, ignore_errors=True)
                removed.append(folder)
    return removed


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


@dataclass
class Master:
    """A rosmaster of its own: the environment every node of this graph needs, and the reaper
    that kills the graph's processes if we die."""

    uri: str
    env: dict[str, str]
    home: Path
    process: subprocess.Popen
    reaper: Reaper


def graph_env(uri: str, home: Path) -> dict[str, str]:
    env = dict(os.environ)
    env.update(
        ROS_MASTER_URI=uri,
        ROS_IP="127.0.0.1",
        ROS_HOME=str(home),
        ROS_LOG_DIR=str(home / "log"),
        PYTHONUNBUFFERED="1",
    )
    env.pop("ROS_HOSTNAME", None)
    return env


@contextmanager
def private_master(timeout_s: float = 20.0) -> Iterator[Master]:
    """Start `rosmaster --core` on a free 127.0.0.1 port, yield a Master, stop it afterwards.

    Each run gets its own master (and ROS_HOME for logs), so runs in parallel on different
    workers never share a graph."""
    require()
    home = scratch_folder("seater-ros-")
    reaper = Reaper()
    reaper.remove_at_exit(home)
    try:
        for _attempt in range(5):
            port = free_port()
            uri = f"http://127.0.0.1:{port}/"
            env = graph_env(uri, home)
            process = start_group(
                reaper,
                ["rosmaster", "--core", "-p", str(port), "-w", "3"],
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
            if _wait_master(uri, process, timeout_s):
                break
            stop_process(process)
        else:
            raise RuntimeError("rosmaster did not come up on a free loopback port")
        try:
            yield Master(uri, env, home, process, reaper)
        finally:
            stop_process(process)
    finally:
        reaper.close()
        shutil.rmtree(home, ignore_errors=True)


def _wait_master(uri: str, process: subprocess.Popen, timeout_s: float) -> bool:
    import xmlrpc.client

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if process.poll() is not None:
            return False
        try:
            reply: Any = xmlrpc.client.ServerProxy(uri).getPid("/seater_bench")
            # Ours, not another graph's: two runs starting at once can be handed the same free
            # port, and the one whose master cannot bind it would join the other's graph.
            if reply[0] == 1:
                return bool(reply[2] == process.pid)
        except OSError:
            pass
        time.sleep(0.05)
    return False


def stop_process(process: subprocess.Popen, signal_first: int = 2, grace_s: float = 5.0) -> None:
    """SIGINT (ROS nodes and rosbag shut down cleanly on it), then SIGKILL after grace_s. To the
    process group when the process leads one (started with start_new_session): `rosbag record`
    is a wrapper around a child that writes the bag."""
    if process.poll() is not None:
        return
    group = os.getpgid(process.pid) == process.pid

    def send(sig: int) -> None:
        try:
            os.killpg(process.pid, sig) if group else process.send_signal(sig)
        except ProcessLookupError:
            pass

    send(signal_first)
    try:
        process.wait(grace_s)
    except subprocess.TimeoutExpired:
        send(signal.SIGKILL)
        process.wait(5)


def stop_recorder(process: subprocess.Popen, bag: Path, timeout_s: float = 15.0) -> None:
    """Stop `rosbag record` and wait until it has closed the bag (renamed from .bag.active)."""
    stop_process(process, grace_s=timeout_s)
    active = bag.with_name(bag.name + ".active")
    deadline = time.monotonic() + timeout_s
    while (active.exists() or not bag.exists()) and time.monotonic() < deadline:
        time.sleep(0.05)
    if not bag.exists():
        raise RuntimeError(f"rosbag record did not close {bag}")
