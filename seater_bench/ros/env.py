"""Finding ROS 1 and running a private rosmaster on a free loopback port.

ROS 1 comes from Debian's own packages (`make ros-deps`); the project's venv sees them through a
`.pth` file that appends /usr/lib/python3/dist-packages at the END of sys.path, so the venv's own
numpy, yaml, ... always win and only what the venv lacks (rospy, rosbag, the messages) comes
from Debian.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import SeaterBenchError

INSTALL_HINT = (
    "ROS 1 is not installed: run `make ros-deps` (Debian bookworm: apt-get install ros-core "
    "python3-rospy python3-rosbag python3-geometry-msgs python3-nav-msgs python3-tf2-ros)"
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


@dataclass
class Master:
    """A rosmaster of its own: the environment every node of this graph needs."""

    uri: str
    env: dict[str, str]
    home: Path
    process: subprocess.Popen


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
    home = Path(tempfile.mkdtemp(prefix="seater-ros-"))
    for _attempt in range(5):
        port = free_port()
        uri = f"http://127.0.0.1:{port}/"
        env = graph_env(uri, home)
        process = subprocess.Popen(
            ["rosmaster", "--core", "-p", str(port), "-w", "3"],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        if _wait_master(uri, process, timeout_s):
            break
        stop_process(process)
    else:
        shutil.rmtree(home, ignore_errors=True)
        raise RuntimeError("rosmaster did not come up on a free loopback port")
    master = Master(uri, env, home, process)
    try:
        yield master
    finally:
        stop_process(process)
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
        send(9)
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
