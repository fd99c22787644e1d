"""A sweep's manifest.json: the fields its readers use, checked, and the machine it names."""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import SeaterBenchError
from .provenance import software

if TYPE_CHECKING:
    from ..scenario.schema import Scenario

# Fields of a manifest that its readers use, with the type each must have when present.
MANIFEST_FIELDS: dict[str, type | tuple[type, ...]] = {
    "config": dict,
    "machine": dict,
    "runs": dict,
    "interrupted": bool,
    "config_path": str,
    "scenario": str,
}
CONFIG_FIELDS: dict[str, type | tuple[type, ...]] = {
    "regression": dict,
    "controller": dict,
    "paper_table": (int, type(None)),
    "description": str,
}


def checked_manifest(manifest: object, path: Path) -> dict:
    """`manifest` if it is a JSON object whose known fields have the types readers expect."""
    if not isinstance(manifest, dict):
        raise SeaterBenchError(
            f"{path}: a JSON {type(manifest).__name__}; expected a sweep's manifest (an object)"
        )
    config = manifest.get("config", {})
    for where, fields, values in (("", MANIFEST_FIELDS, manifest), ("config.", CONFIG_FIELDS, config)):
        if not isinstance(values, dict):
            continue  # reported as config's own type, above
        for key, kind in fields.items():
            value = values.get(key)
            # A JSON true is a Python int too: only a bool field may hold one.
            wrong = not isinstance(value, kind) or (isinstance(value, bool) and kind is not bool)
            if key in values and wrong:
                expected = kind.__name__ if isinstance(kind, type) else kind[0].__name__
                raise SeaterBenchError(
                    f"{path}: {where}{key} is a JSON {type(value).__name__}; expected {_json_type(expected)}"
                )
    runs = manifest.get("runs", {})
    total = runs.get("total")
    if total is not None and (not isinstance(total, int) or isinstance(total, bool) or total < 0):
        raise SeaterBenchError(f"{path}: runs.total is {total!r}; expected a whole number >= 0")
    return manifest


def _json_type(python_name: str) -> str:
    return {"dict": "an object", "str": "a string", "bool": "true or false", "int": "a whole number"}.get(
        python_name, python_name
    )


def machine_info() -> dict:
    return {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
    }


def sweep_manifest(scenario: Scenario, config_path: str) -> dict:
    """What a sweep's manifest.json records besides its counts and times: the scenario, and the
    software that computed it (provenance.software)."""
    stack = software()
    return {
        "scenario": scenario.name,
        "config_path": config_path,
        "config": scenario.model_dump(mode="json"),
        # Kept under their earlier names too, which readers of older manifests use.
        "seater_bench_version": stack["seater_bench"],
        "code_hash": stack["code_hash"],
        "casadi_version": stack["packages"]["casadi"],
        "software": stack,
        "created_unix": time.time(),
    }
