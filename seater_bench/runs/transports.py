"""How a run reaches its plant and controller: a registry of transports, by the name a scenario's
`transport:` gives.

`inprocess` is the one closed loop (sim.closed_loop.simulate). Any other transport plugs in from
a higher layer: runs imports none of them. Those shipped with the package are named in BUILT_IN
as "module:function" strings, imported (importlib) the first time a run asks for one, in the
process that runs it; another is added with register_transport. The import graph reads the
BUILT_IN strings as imports (seater_bench.architecture), so the code hash covers what a run over
each transport executes.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

from ..errors import SeaterBenchError
from ..scenario.spec import RunSpec

if TYPE_CHECKING:
    from ..sim.trajectory import RunResult


class Transport(Protocol):
    """Run one spec: raise RunTimeout past timeout_s, RunCrashed if a process of the run died;
    a transport that records the run (a ROS bag) keeps the recording at bag_path if given."""

    def __call__(
        self, spec: RunSpec, timeout_s: float | None = None, bag_path: Path | None = None
    ) -> RunResult: ...


def _inprocess(spec: RunSpec, timeout_s: float | None = None, bag_path: Path | None = None) -> RunResult:
    # Imported here, in the worker that runs it: a sweep's parent never loads the closed loop.
    from ..sim.closed_loop import simulate

    return simulate(spec, timeout_s=timeout_s)  # records nothing but its own result


# The transports shipped in higher layers: name -> "module:function", imported when first used.
BUILT_IN = {"ros": "seater_bench.ros.run:simulate_ros", "ros2": "seater_bench.ros.ros2_run:simulate_ros2"}

# What a BUILT_IN transport needs before a sweep starts: "module:function", raising
# SeaterBenchError (one line: how to install it) when it cannot run here.
REQUIREMENTS = {"ros2": "seater_bench.ros.ros2_run:require"}


def check_transports(names: set[str]) -> None:
    """Raise SeaterBenchError if a transport of `names` cannot run in this environment."""
    for name in sorted(names & REQUIREMENTS.keys()):
        module, _, function = REQUIREMENTS[name].partition(":")
        getattr(importlib.import_module(module), function)()


# Transports by name: inprocess, and each one registered or loaded from BUILT_IN so far (in this
# process). The only registry of the package, filled once per name.
_TRANSPORTS: dict[str, Transport] = {"inprocess": _inprocess}


def register_transport(name: str, simulate_fn: Transport) -> None:
    """Make `transport: name` runs go through simulate_fn (in this process; a worker process
    registers its own, e.g. when importing the plug-in's module)."""
    _TRANSPORTS[name] = simulate_fn


def transport(name: str) -> Transport:
    """The transport registered under `name`, importing a BUILT_IN one on first use."""
    if name not in _TRANSPORTS and name in BUILT_IN:
        module, _, function = BUILT_IN[name].partition(":")
        register_transport(name, getattr(importlib.import_module(module), function))
    if name not in _TRANSPORTS:
        known = ", ".join(sorted({*_TRANSPORTS, *BUILT_IN}))
        raise SeaterBenchError(f"transport {name!r} is not registered; expected one of {known}")
    return _TRANSPORTS[name]
