"""The run spec a node started by hand runs (from a scenario file and the CLI's options)."""

from __future__ import annotations

from pathlib import Path

from ..control.runnable import RUNNABLE  # CasADi imported once the file passes its schema
from ..errors import SeaterBenchError
from ..scenario.loading import checked_run_spec, load_scenario
from ..scenario.spec import RunSpec


def node_spec(
    config: str | Path,
    dt: float | None = None,
    horizon: int | None = None,
    target: int = 0,
    seed: int | None = None,
    mode: str | None = None,
) -> RunSpec:
    """The scenario's run at (dt, N, target, seed), by default its first grid case and seed;
    mode overrides ros.mode (lockstep or realtime)."""
    if (dt is not None and dt <= 0) or (horizon is not None and horizon < 1):
        raise SeaterBenchError("--dt must be > 0 and --horizon must be >= 1")
    if mode not in (None, "lockstep", "realtime"):
        raise SeaterBenchError(f"--mode {mode}: expected lockstep or realtime")
    spec = checked_run_spec(load_scenario(config, RUNNABLE), dt, horizon, target, seed)
    if mode is not None:
        spec = spec.model_copy(update={"ros": spec.ros.model_copy(update={"mode": mode})})
    return spec
