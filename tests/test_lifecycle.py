"""Connecting to what --address names, and the life of a ROS run's processes: every failure ends
in bounded time with one line, and nothing is left behind (no folder, no process, no scratch).
Servers are real and on loopback only: a closed port, a TCP server that says nothing, an HTTP
server; the ROS tests start a real rosmaster and kill real processes."""

from __future__ import annotations

import http.server
import os
import shutil
import signal
import socket
import socketserver
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from typer.testing import CliRunner

from seater_bench.cli import app
from seater_bench.errors import SeaterBenchError
from seater_bench.runs.executors import from_options, scheduler_address
from tests.helpers import ROS_SCENARIO, SMALL, fuzz_settings, lifecycle_spec, write

runner = CliRunner()
MAX_STDERR_LINES = 3


def closed_port() -> int:
    """A loopback port nothing listens on (bound, then released)."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


class _Silent(socketserver.BaseRequestHandler):
    def handle(self) -> None:  # accepts, reads nothing, says nothing, until the test ends
        self.server.done.wait(30)  # type: ignore[attr-defined]


class _Banner(socketserver.BaseRequestHandler):
    def handle(self) -> None:  # greets as an SSH server does, then waits
        self.request.sendall(b"SSH-2.0-OpenSSH_9.6\r\n")
        self.server.done.wait(30)  # type: ignore[attr-defined]


class _Server(socketserver.ThreadingTCPServer):
    daemon_threads = True
    allow_reuse_address = True


@pytest.fixture(scope="module")
def servers() -> Iterator[dict[str, int]]:
    """A TCP server that accepts and says nothing, one that greets as SSH does, and an HTTP
    server, each in a thread."""
    silent = _Server(("127.0.0.1", 0), _Silent)
    silent.done = threading.Event()  # type: ignore[attr-defined]
    banner = _Server(("127.0.0.1", 0), _Banner)
    banner.done = threading.Event()  # type: ignore[attr-defined]
    web = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _QuietHTTP)
    web.daemon_threads = True
    for server in (silent, banner, web):
        threading.Thread(target=server.serve_forever, daemon=True).start()
    yield {
        "silent": silent.server_address[1],
        "banner": banner.server_address[1],
        "http": web.server_address[1],
        "closed": closed_port(),
    }
    silent.done.set()  # type: ignore[attr-defined]
    banner.done.set()  # type: ignore[attr-defined]
    for server in (silent, banner, web):
        server.shutdown()
        server.server_close()


class _QuietHTTP(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: object) -> None:  # noqa: A002 - the base's name
        pass


def sweep_at(tmp_path, address: str, *extra: str):
    """`sweep` of a small config on the scheduler at `address`: (result, seconds, out folder)."""
    config = write(tmp_path, "small.yaml", SMALL)
    out = tmp_path / "out"
    command = ["sweep", str(config), "--out", str(out), "--executor", "dask", "--address", address]
    started = time.monotonic()
    result = runner.invoke(app, command + list(extra))
    return result, time.monotonic() - started, out


def assert_one_line_error(result, *fragments: str) -> None:
    stderr = result.stderr.strip().splitlines()
    assert result.exit_code == 2, result.output
    assert 1 <= len(stderr) <= MAX_STDERR_LINES and "Traceback" not in result.output, result.output
    for fragment in fragments:
        assert fragment in " ".join(result.stderr.split()), result.output


# --- Dask addresses --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("address", "fragment"),
    [
        ("127.0.0.1:99999", "port"),
        ("tcp://127.0.0.1:0", "port 0 is not in 1-65535"),
        ("tcp://127.0.0.1:-1", "port"),
        ("127.0.0.1", "expected HOST:PORT"),
        ("tcp://:8786", "expected HOST:PORT"),
        ("http://127.0.0.1:8786", "tcp:// scheme"),
        ("tls://127.0.0.1:8786", "tcp:// scheme"),
        ("tcp://127.0.0.1:8786/path", "expected HOST:PORT"),
        ("tcp://127.0.0.1:port", "port"),
        ("", "expected HOST:PORT"),
    ],
)
def test_a_malformed_address_is_refused_before_anything_connects(address, fragment):
    started = time.monotonic()
    with pytest.raises(SeaterBenchError, match="--address") as raised:
        from_options("dask", address=address)
    assert fragment in str(raised.value) and "\n" not in str(raised.value)
    assert time.monotonic() - started < 1.0


@pytest.mark.parametrize(
    ("address", "expected"),
    [
        ("127.0.0.1:8786", "tcp://127.0.0.1:8786"),
        ("tcp://localhost:1", "tcp://localhost:1"),
        ("TCP://[::1]:65535", "tcp://[::1]:65535"),
        (" tcp://10.0.0.2:8786 ", "tcp://10.0.0.2:8786"),
    ],
)
def test_a_wellformed_address_is_normalised_to_tcp(address, expected):
    assert scheduler_address(address) == expected


def test_connect_timeout_is_checked(tmp_path):
    for value in ("0", "-1", "nan", "inf"):
        result, _, out = sweep_at(tmp_path, f"tcp://127.0.0.1:{closed_port()}", "--connect-timeout", value)
        assert_one_line_error(result, "--connect-timeout")
        assert not out.exists()
    with pytest.raises(SeaterBenchError, match="needs --address"):
        from_options("dask", connect_timeout_s=5)


@pytest.mark.dask
def test_a_closed_port_is_reported_at_once_and_leaves_no_folder(tmp_path):
    result, seconds, out = sweep_at(tmp_path, f"tcp://127.0.0.1:{closed_port()}")
    assert_one_line_error(result, "cannot connect", "connection refused")
    assert seconds < 3.0, seconds
    assert not out.exists()


@pytest.mark.dask
@pytest.mark.parametrize("kind", ["silent", "http"])
def test_a_server_that_is_not_a_scheduler_is_given_up_on_with_one_line(tmp_path, servers, kind):
    result, seconds, out = sweep_at(tmp_path, f"tcp://127.0.0.1:{servers[kind]}", "--connect-timeout", "1")
    assert_one_line_error(result, "not as a Dask scheduler")
    assert seconds < 5.0, seconds
    assert not out.exists()


@pytest.mark.dask
@pytest.mark.parametrize("kind", ["silent", "http", "banner"])
def test_a_server_that_does_not_greet_as_dask_is_refused_within_2_s(servers, kind):
    factory = from_options("dask", address=f"127.0.0.1:{servers[kind]}")
    started = time.monotonic()
    with pytest.raises(SeaterBenchError) as error:
        factory.start_early()
    assert time.monotonic() - started <= 2.0
    said = "it sent b'SSH-2.0-OpenSSH_')" if kind == "banner" else "it sent nothing within 1 s)"
    assert f"not as a Dask scheduler ({said};" in str(error.value), str(error.value)


def test_the_greeting_of_a_dask_scheduler_is_told_from_others():
    from seater_bench.runs.executors import _greets_as_dask

    # The first 16 bytes a distributed 2024 scheduler sends on accepting: length 58, one frame.
    assert _greets_as_dask(bytes.fromhex("3a000000000000000100000000000000"))
    for other in (b"", b"SSH-2.0-OpenSSH_9.6\r\n", b"HTTP/1.0 400 Bad", bytes(16), b"\xff" * 16):
        assert not _greets_as_dask(other[:16]), other


@pytest.mark.dask
@pytest.mark.slow  # waits the whole default timeout
def test_the_default_connect_timeout_is_at_most_10_s(servers):
    from seater_bench.runs.executors import DEFAULT_CONNECT_TIMEOUT_S

    assert DEFAULT_CONNECT_TIMEOUT_S <= 10.0
    factory = from_options("dask", address=f"127.0.0.1:{servers['silent']}")
    started = time.monotonic()
    with pytest.raises(SeaterBenchError, match="not as a Dask scheduler"):
        factory.start_early()
    assert time.monotonic() - started <= DEFAULT_CONNECT_TIMEOUT_S + 2.0


ADDRESS_TEXT = st.text(st.characters(codec="utf-8"), max_size=40)


@fuzz_settings(200)
@given(ADDRESS_TEXT)
@example("tcp://[::1]:99999")
@example("tcp://[::1")
@example("a:b:c")
@example("tcp://user@host:1")
def test_property_address_parsing_is_a_normal_form_or_one_line_error(text):
    try:
        normal = scheduler_address(text)
    except SeaterBenchError as exc:
        assert "\n" not in str(exc)
        return
    assert normal.startswith("tcp://") and scheduler_address(normal) == normal
    assert 1 <= int(normal.rsplit(":", 1)[1]) <= 65535


@fuzz_settings(12)
@given(
    scheme=st.sampled_from(["", "tcp://", "TCP://", "http://", "inproc://"]),
    host=st.sampled_from(["127.0.0.1", "localhost", "", "127.0.0.1:"]),
    port=st.one_of(st.sampled_from(["closed", "silent", "http"]), st.integers(-5, 200_000).map(str)),
)
def test_property_sweep_on_any_address_ends_quickly_with_one_line(tmp_path, servers, scheme, host, port):
    number = str(servers[port]) if port in servers else port
    if number.lstrip("-").isdigit() and 1 <= int(number) <= 65535 and port not in servers:
        number = str(servers["closed"])  # a port of this machine that may be anyone's: use ours
    result, seconds, out = sweep_at(tmp_path, f"{scheme}{host}:{number}", "--connect-timeout", "1")
    assert result.exit_code == 2, result.output
    assert len(result.stderr.strip().splitlines()) <= MAX_STDERR_LINES, result.stderr
    assert "Traceback" not in result.output
    assert seconds < 5.0
    assert not out.exists()


# --- ROS process lifecycle -------------------------------------------------------------------

SB = [sys.executable, "-m", "seater_bench"]


@pytest.fixture
def ros():
    from seater_bench.ros import env

    reason = env.missing()
    if reason and os.environ.get("CI") == "true":
        pytest.fail(f"CI must run the ROS tests: {reason}")
    if reason:
        pytest.skip(reason)
    return env


def run_cli(args: list[str], uri: str, timeout_s: float) -> tuple[subprocess.CompletedProcess, float]:
    environment = {**os.environ, "ROS_MASTER_URI": uri}
    started = time.monotonic()
    done = subprocess.run(SB + args, env=environment, capture_output=True, text=True, timeout=timeout_s)
    return done, time.monotonic() - started


@pytest.mark.ros
@pytest.mark.parametrize("role", ["controller", "sim"])
def test_ros_node_rejects_a_malformed_master_uri_at_once(tmp_path, ros, role):
    config = write(tmp_path, "lifecycle.yaml", ROS_SCENARIO)
    done, seconds = run_cli(["ros", role, str(config)], "not a uri", 30)
    stderr = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(stderr) == 1 and "ROS_MASTER_URI" in stderr[0], done.stderr
    assert seconds < 8.0  # the interpreter's start and imports; nothing waits
    for uri in ("http://127.0.0.1:99999/", "ftp://127.0.0.1:11311/", "", "http://[::1/"):
        result = runner.invoke(app, ["ros", role, str(config)], env={"ROS_MASTER_URI": uri})
        assert_one_line_error(result, "ROS_MASTER_URI")


@pytest.mark.ros
@pytest.mark.slow  # waits the whole 10 s
@pytest.mark.parametrize("role", ["controller", "sim"])
def test_ros_node_without_a_master_fails_within_10_s_with_one_line(tmp_path, ros, role):
    config = write(tmp_path, "lifecycle.yaml", ROS_SCENARIO)
    done, seconds = run_cli(["ros", role, str(config)], f"http://127.0.0.1:{closed_port()}/", 30)
    stderr = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(stderr) == 1 and "no ROS master answers" in stderr[0], done.stderr
    assert seconds <= 10.0 + 5.0  # the wait, plus the interpreter's start and imports


@pytest.mark.ros
@pytest.mark.slow
def test_a_controller_that_dies_ends_the_run_with_one_crashed_record(tmp_path, ros, monkeypatch):
    from seater_bench.ros import run as ros_run
    from seater_bench.runs.status import RunStatus
    from seater_bench.runs.sweep import execute

    real = ros_run.node_command

    def dying_controller(role, spec_path, peers, ros_args=()):
        command = real(role, spec_path, peers, ros_args)
        if role != "controller":
            return command
        # The real node, killed outright 8 s after it starts, mid-run: 20 m at 0.6 m/s take
        # over 33 s (the 3 m of the other lifecycle runs can be driven before the kill).
        return [
            sys.executable,
            "-c",
            "import os, sys, threading; threading.Timer(8, os.kill, (os.getpid(), 9)).start(); "
            f"sys.argv = {command[2:]!r}; from seater_bench.ros.nodes import main; main()",
        ]

    monkeypatch.setattr(ros_run, "node_command", dying_controller)
    started = time.monotonic()
    record, _ = execute(lifecycle_spec(target_x=20.0), bag_dir=str(tmp_path / "bags"))
    assert time.monotonic() - started < 40.0
    assert record.status == RunStatus.CRASHED and "controller node exited with -9" in (record.error or "")
    assert not list((tmp_path / "bags").glob("*"))  # no bag, and no partial recording either


def graph_pids(owner: int) -> list[int]:
    """Processes of the ROS graph that process `owner` started (their ROS_HOME names it)."""
    mark = f"seater-ros-{owner}-".encode()
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if mark in (entry / "environ").read_bytes():
                    found.append(int(entry.name))
            except OSError:
                pass
    return found


RUNNER = """
import sys
from seater_bench.ros.run import simulate_ros
from tests.helpers import lifecycle_spec
simulate_ros(lifecycle_spec(), bag_path=sys.argv[1])
"""


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM, signal.SIGINT])
def test_a_killed_run_leaves_no_process_no_scratch_and_no_bag(tmp_path, ros, sig):
    bag = tmp_path / "bags" / "run.bag"
    runner_process = subprocess.Popen(
        [sys.executable, "-c", RUNNER, str(bag)], cwd=Path(__file__).resolve().parents[1]
    )
    try:
        deadline = time.monotonic() + 60
        # rosmaster, rosbag (wrapper and recorder), controller, sim: all up, the run under way
        while len(graph_pids(runner_process.pid)) < 5 or not list(bag.parent.glob(".*")):
            assert time.monotonic() < deadline and runner_process.poll() is None, "the run did not start"
            time.sleep(0.2)
        graph = graph_pids(runner_process.pid)
        runner_process.send_signal(sig)
        killed = time.monotonic()
        while [pid for pid in graph if Path(f"/proc/{pid}").exists() and _not_zombie(pid)]:
            assert time.monotonic() - killed < 5.0, f"still running 5 s after {sig!r}"
            time.sleep(0.1)
        runner_process.wait(10)
    finally:
        if runner_process.poll() is None:
            runner_process.kill()
            runner_process.wait()
    assert not bag.exists()
    # The reaper removes the scratch folders and the partial recording once the graph is dead.
    left = lambda: list(Path(tempfile.gettempdir()).glob(f"seater-*-{runner_process.pid}-*"))  # noqa: E731
    wait_until(lambda: not left() and not list(bag.parent.iterdir()), 5.0, "scratch removed")


def wait_until(predicate, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.1)


def test_stale_scratch_and_recordings_of_dead_processes_are_removed_at_start(tmp_path):
    from seater_bench.ros.env import remove_stale_scratch
    from seater_bench.ros.run import remove_stale_recordings

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()  # its pid names no live process now
    alive = os.getpid()
    for name in (
        f"seater-ros-{dead.pid}-x",
        f"seater-run-{dead.pid}-y",
        f"seater-ros-{alive}-z",
        "seater-run-q",
    ):
        (tmp_path / name).mkdir()
    for name in (f".r1.{dead.pid}.recording.bag.active", f".r2.{alive}.recording.bag", "r3.bag"):
        (tmp_path / name).write_bytes(b"partial")
    assert sorted(p.name for p in remove_stale_scratch(tmp_path)) == sorted(
        [f"seater-ros-{dead.pid}-x", f"seater-run-{dead.pid}-y"]
    )
    assert [p.name for p in remove_stale_recordings(tmp_path)] == [f".r1.{dead.pid}.recording.bag.active"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [f"seater-ros-{alive}-z", "seater-run-q", f".r2.{alive}.recording.bag", "r3.bag"]
    )


def _not_zombie(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ", 1)[1][0] != "Z"
    except OSError:
        return False


@fuzz_settings(200)
@given(st.text(st.characters(codec="utf-8"), max_size=40))
@example("http://[::1")
@example("http://localhost:0/")
@example("http://:11311/")
@example("http://localhost:11311/\n")
def test_property_master_uri_is_kept_or_refused_in_one_line(text):
    from urllib.parse import urlsplit

    from seater_bench.ros.env import check_master_uri

    try:
        uri = check_master_uri(text)
    except SeaterBenchError as exc:
        assert "\n" not in str(exc) and "ROS_MASTER_URI" in str(exc)
        return
    parts = urlsplit(uri)
    assert parts.scheme == "http" and parts.hostname and 1 <= (parts.port or 0) <= 65535


@fuzz_settings(10)
@given(
    scheme=st.sampled_from(["http://", "https://", "", "rosmaster://"]),
    host=st.sampled_from(["127.0.0.1", "localhost", "", "[::1]"]),
    port=st.one_of(st.just("closed"), st.integers(-5, 200_000).map(str)),
    role=st.sampled_from(["controller", "sim"]),
)
@example(scheme="http://", host="127.0.0.1", port="closed", role="controller")
@pytest.mark.ros
def test_property_ros_node_on_any_master_uri_ends_quickly_with_one_line(
    tmp_path, ros, monkeypatch, scheme, host, port, role
):
    monkeypatch.setattr(ros, "MASTER_WAIT_S", 1.0)
    if port == "closed" or (port.lstrip("-").isdigit() and 1 <= int(port) <= 65535):
        port = str(closed_port())  # a port of this machine that may be anyone's: use a closed one
    config = write(tmp_path, "lifecycle.yaml", ROS_SCENARIO)
    started = time.monotonic()
    result = runner.invoke(app, ["ros", role, str(config)], env={"ROS_MASTER_URI": f"{scheme}{host}:{port}/"})
    assert result.exit_code == 2, result.output
    assert len(result.stderr.strip().splitlines()) <= MAX_STDERR_LINES and "Traceback" not in result.output
    assert time.monotonic() - started < 5.0


def processes_under(folder: Path) -> list[int]:
    """Live processes whose environment names `folder` (the TMPDIR a sweep was started with)."""
    mark = str(folder).encode()
    return [pid for pid in _all_pids() if mark in _environ(pid) and _not_zombie(pid)]


def _all_pids() -> list[int]:
    return [int(entry.name) for entry in Path("/proc").iterdir() if entry.name.isdigit()]


def _environ(pid: int) -> bytes:
    try:
        return Path(f"/proc/{pid}/environ").read_bytes()
    except OSError:
        return b""


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize("how", ["ctrl-c", "sigterm", "sigkill"])
def test_a_sweep_stopped_any_way_takes_its_ros_graphs_down_within_5_s(tmp_path, ros, how):
    config = write(tmp_path, "lifecycle.yaml", ROS_SCENARIO)
    # short: the sweep's forkserver puts a Unix socket (at most 107 bytes of path) in TMPDIR
    scratch = Path(tempfile.mkdtemp(prefix="sb-lifecycle-"))
    out = tmp_path / "out"
    sweep = subprocess.Popen(
        SB + ["sweep", str(config), "--out", str(out), "--workers", "1"],
        env={**os.environ, "TMPDIR": str(scratch)},  # marks every process of the sweep
        cwd=Path(__file__).resolve().parents[1],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # its own group, as a sweep started at a terminal
    )
    try:
        deadline = time.monotonic() + 90
        while not list((out / "bags").glob(".*.recording.bag*")):
            assert time.monotonic() < deadline and sweep.poll() is None, "the run did not start"
            time.sleep(0.2)
        time.sleep(1.0)
        graph = [pid for pid in processes_under(scratch) if pid != sweep.pid]
        if how == "ctrl-c":
            os.killpg(sweep.pid, signal.SIGINT)  # what the terminal does
        else:
            sweep.send_signal(signal.SIGTERM if how == "sigterm" else signal.SIGKILL)
        stopped = time.monotonic()
        while [pid for pid in graph if _not_zombie(pid)]:
            assert time.monotonic() - stopped < 5.0, f"graph still running 5 s after {how}"
            time.sleep(0.1)
        sweep.wait(20)
    finally:
        if sweep.poll() is None:
            os.killpg(sweep.pid, signal.SIGKILL)
            sweep.wait()
        for pid in processes_under(scratch):  # nothing should be left; if it is, do not leak it
            os.kill(pid, signal.SIGKILL)
        left = processes_under(scratch)
        shutil.rmtree(scratch, ignore_errors=True)
    assert not left
    assert not list((out / "bags").glob("*.bag"))  # no bag under a finished run's name
