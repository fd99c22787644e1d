"""Hostile plugins for the tests: a module that does one hostile thing at import, in its
factory, in start or in compute, and a way to run a command on it in a child process and see
what it left behind."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

from tests.helpers import MINIMAL_YAML

# What each hostile action does, as Python source (one statement block).
ACTIONS = {
    "raise": "raise RuntimeError('hostile')",
    "sys_exit": "sys.exit(3)",
    "keyboard_interrupt": "raise KeyboardInterrupt",
    "base_exception": "raise Hostile('hostile')",
    "os_exit": "os._exit(7)",
    "segfault": "import ctypes\nctypes.string_at(0)",
    "sleep": "time.sleep(10**6)",
    "spin": "while True:\n    pass",
    "fork": (
        "for _ in range(3):\n"
        "    child = os.fork()\n"
        "    if child == 0:\n"
        "        time.sleep(10**6)\n"
        "        os._exit(0)\n"
        "    with open(os.environ['HOSTILE_PIDS'], 'a') as pids:\n"
        "        pids.write(f'{child}\\n')\n"
    ),
}
PLACES = ("import", "factory", "start", "compute")

TEMPLATE = """\
import os, sys, time
import numpy as np
from seater_bench.control.interface import timed


class Hostile(BaseException):
    pass


def hostile():
{action}


if {at_import}:
    hostile()


class Plugin:
    def start(self, spec):
        if {at_start}:
            hostile()
        return 0

    def compute(self, observation, state):
        if {at_compute}:
            hostile()

        def law(obs, steps):
            dx = obs.target[0] - obs.measured[0]
            return np.array([min(0.5, dx), 0.0]), steps + 1, None, abs(dx)

        return timed(law, observation, state)


def Factory(options):
    if {at_factory}:
        hostile()
    return Plugin()
"""


def hostile_source(action: str, place: str) -> str:
    flags = {f"at_{p}": p == place for p in PLACES}
    return TEMPLATE.format(action=textwrap.indent(ACTIONS[action], "    "), **flags)


def hostile_config(folder: Path, action: str, place: str) -> Path:
    """A plugin module `hostile_<action>_<place>` in folder and a one-run scenario using it."""
    name = f"hostile_{action}_{place}"
    (folder / f"{name}.py").write_text(hostile_source(action, place))
    config = folder / f"{name}.yaml"
    config.write_text(
        MINIMAL_YAML + f"controller:\n  kind: plugin\n  params: {{factory: '{name}:Factory'}}\n"
    )
    return config


@dataclass
class Outcome:
    returncode: int
    stdout: str
    stderr: str
    elapsed_s: float
    leftovers: list[int]  # processes of the command still alive after it ended (now killed)
    children: list[int]  # the pids a forking plugin recorded
    timed_out: bool  # the command, or a process holding its output open, outlived timeout_s


def _tagged(tag: str) -> list[int]:
    """Live processes whose environment holds `tag` (every descendant of the command inherits it)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if tag.encode() not in (entry / "environ").read_bytes():
                continue
            state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state not in ("Z", "X"):
            found.append(int(entry.name))
    return found


def run_command(folder: Path, *arguments: str, timeout_s: float = 60.0, **env: str) -> Outcome:
    """`python -m seater_bench ARGUMENTS` in folder, with the plugin importable; killed (and
    recorded as taking timeout_s) if it runs longer. Every process it left is killed after."""
    tag = f"HOSTILE_TAG_{uuid.uuid4().hex}"
    pids_file = folder / "hostile-pids.txt"
    environment = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(folder), *sys.path]),
        "HOSTILE_PIDS": str(pids_file),
        tag: "1",
        **env,
    }
    started = time.monotonic()
    process = subprocess.Popen(
        [sys.executable, "-m", "seater_bench", *arguments],
        cwd=folder,
        env=environment,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    timed_out = False
    try:
        stdout, stderr = process.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        timed_out = True
        leftover = _tagged(tag)  # the command and what it left, while they hold its output open
        os.killpg(process.pid, signal.SIGKILL)
        for pid in leftover:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        stdout, stderr = process.communicate(timeout=10)
    elapsed = time.monotonic() - started
    time.sleep(0.2)  # let a worker killed as the command ended go
    leftovers = _tagged(tag)
    for pid in leftovers:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    children = [int(line) for line in pids_file.read_text().split()] if pids_file.exists() else []
    for pid in children:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return Outcome(process.returncode, stdout, stderr, elapsed, leftovers, children, timed_out)
