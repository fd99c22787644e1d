"""A disc-list world's file of discs (`world.discs_file`, docs/worlds.md#disc_list): CSV text with the
header `x,y,diameter_m` and one disc a line, in metres; `#` starts a comment line."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import SeaterBenchError
from ..files import read_text
from .world_config import MAX_DISCS

HEADER = ("x", "y", "diameter_m")


def read_disc_file(path: str | Path) -> np.ndarray:
    """The discs of a disc file as rows (x, y, r); one-line SeaterBenchError naming the file, the
    line and the field for anything else."""
    rows: list[tuple[float, float, float]] = []
    header_seen = False
    for number, line in enumerate(read_text(path, "map").splitlines(), start=1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        fields = tuple(field.strip() for field in text.split(","))
        if not header_seen:
            if fields != HEADER:
                raise SeaterBenchError(f"{path}:{number}: header {text[:60]!r}; expected x,y,diameter_m")
            header_seen = True
            continue
        if len(fields) != 3:
            raise SeaterBenchError(f"{path}:{number}: {len(fields)} fields; expected x,y,diameter_m")
        values = [_number(path, number, name, field) for name, field in zip(HEADER, fields)]
        if not values[2] > 0:
            raise SeaterBenchError(f"{path}:{number}: diameter_m: expected > 0, got {fields[2]!r}")
        rows.append((values[0], values[1], values[2] / 2))
        if len(rows) > MAX_DISCS:
            raise SeaterBenchError(
                f"{path}:{number}: more than {MAX_DISCS} discs; expected at most {MAX_DISCS}"
            )
    if not header_seen:
        raise SeaterBenchError(f"{path}:1: no header; expected x,y,diameter_m and a disc a line")
    return np.array(rows, dtype=float).reshape(-1, 3)


def _number(path: str | Path, number: int, name: str, field: str) -> float:
    try:
        value = float(field)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or abs(value) > 1e6:
        raise SeaterBenchError(f"{path}:{number}: {name}: expected a finite number [m], got {field[:40]!r}")
    return value
