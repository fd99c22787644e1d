"""What a sweep keeps of one run, and when a record of it can be trusted."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..errors import SeaterBenchError
from .status import RunStatus

# The scenario's schema (pydantic models: a third of a second to import) is imported where a
# record is built or checked, not with this module: a command that only finds a folder wrong
# (check_results_folder) fails before it loads.

# A finished record without these was not written by a sweep: it is not reused.
REQUIRED_METRICS = ("position_error_m", "rotation_error_rad", "reached", "steps", "passed")
# What the tables read of every run (see runs_csv.load_results).
SUMMARY_METRICS = ("fail_reasons", "wall_time_s", "sim_time_s", "solve_time_total_s", "solve_time_max_s")


@dataclass
class RunRecord:
    """What a sweep keeps of one run. Only RunStatus.OK counts as a finished, reusable result."""

    run_id: str
    status: RunStatus
    spec: dict
    metrics: dict = field(default_factory=dict)
    error: str = ""
    case_id: str = ""  # of the spec; filled in when known, else computed by row()
    # The code that computed it: {"code_hash": ..., "git_commit": ...} (provenance.py).
    computed_with: dict = field(default_factory=dict)
    # Whether its batch holds its trajectory (set where the batch is encoded; not in the table).
    trajectory_kept: bool = False

    def row(self) -> dict:
        from ..scenario.spec import RunSpec

        spec = self.spec
        row = {
            "run_id": self.run_id,
            "case_id": self.case_id or RunSpec.model_validate(spec).case_id,
            "scenario": spec["scenario"],
            "dt_s": spec["dt_s"],
            "horizon": spec["horizon"],
            "target_index": spec["target_index"],
            "target_x": spec["target"][0],
            "target_y": spec["target"][1],
            "target_theta": spec["target"][2],
            "seed": spec["seed"],
            "status": self.status,
            "error": self.error,
        }
        plant = spec.get("plant")
        actuator = plant.get("actuator") if isinstance(plant, dict) else None
        return {**row, **world_columns(spec.get("world")), **actuator_columns(actuator), **self.metrics}


def actuator_columns(actuator: object) -> dict:
    """A run's actuator (plant.actuator) as table columns (none for the ideal one): a label of
    every value it sets, and the linear axis's transport delay and lag (Nav2's rules read them)."""
    if not isinstance(actuator, dict):
        return {}
    from ..scenario.actuator_schema import Actuator

    try:
        one = Actuator.model_validate(actuator)
        v, _ = one.axes()
    except ValueError:
        return {}  # not an actuator this version reads: the spec keeps it, the table does not
    return {"actuator": one.label(), "actuator_v_delay_s": v.delay_s, "actuator_v_tau_s": v.tau_s}


def world_columns(world: object) -> dict:
    """A run's world as table columns (none for a run without one): its generator and index, and
    its difficulty under the registry's `world_*` names (WorldInfo.as_metrics)."""
    if not isinstance(world, dict):
        return {}
    from ..scenario.world_config import WorldInfo

    try:
        info = WorldInfo.model_validate(world)
    except ValueError:
        return {}  # not a world this version reads: the spec keeps it, the table does not
    return {"world_generator": info.generator, "world_index": info.index, **info.as_metrics()}


def checked_record(run_id: str, data: object) -> tuple[RunRecord | None, str]:
    """The record in `data` (a record's fields, parsed from JSON) and "", or None and why it
    cannot be trusted: it must have the expected shape, name this run id, and its spec must hash
    to it (a record copied or renamed from another run does not)."""
    if not isinstance(data, dict):
        return None, "not a run record (expected a JSON object)"
    shape = {"run_id": str, "status": str, "spec": dict, "metrics": dict, "error": str}
    wrong = [
        key
        for key, kind in shape.items()
        if not isinstance(data.get(key, "" if key == "error" else None), kind)
    ]
    if wrong:
        return None, f"not a run record (missing or mistyped: {', '.join(wrong)})"
    if data["run_id"] != run_id:
        return None, f"belongs to run {data['run_id']}, not {run_id}"
    if data["status"] not in tuple(RunStatus):
        return None, f"unknown status {data['status']!r}"
    from ..scenario.spec import RunSpec

    try:
        spec = RunSpec.model_validate(data["spec"])
    except ValueError:
        return None, "its spec is not a valid run spec"
    if spec.run_id != run_id:
        return None, f"its spec is that of run {spec.run_id}, not {run_id}"
    metrics = {k: float(v) if v in ("inf", "-inf", "nan") else v for k, v in data["metrics"].items()}
    computed_with = data.get("computed_with")
    record = RunRecord(
        run_id,
        RunStatus(data["status"]),
        data["spec"],
        metrics,
        data.get("error", ""),
        case_id=spec.case_id,
        computed_with=computed_with if isinstance(computed_with, dict) else {},
    )
    return record, ""


class DamagedTrajectory(SeaterBenchError):
    """A trajectory that is there but cannot be used; `reason` says why, in a few words."""

    def __init__(self, path: Path, reason: str):
        super().__init__(f"{path}: damaged trajectory ({reason})")
        self.reason = reason
