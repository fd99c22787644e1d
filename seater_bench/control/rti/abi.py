"""The compiled RTI's C ABI from Python: ctypes mirrors of rti_common.h's argument structs, field
for field, and the check that the library agrees with them (rti_layout) before any call."""

from __future__ import annotations

import ctypes
from pathlib import Path
from typing import Any

import numpy as np

DOUBLE_P = ctypes.POINTER(ctypes.c_double)
INT_P = ctypes.POINTER(ctypes.c_int)


# ctypes mirrors of rti_common.h's argument structs, field for field (checked at load: _check_layout).
class SolveInputs(ctypes.Structure):
    _fields_ = [
        *((name, DOUBLE_P) for name in ("w0", "p", "lbw", "ubw", "lam_w0", "lam_g0", "alt_w0", "alt_g0")),
        ("feasibility_tol", ctypes.c_double),
        ("tol", ctypes.c_double),
        ("max_iter", ctypes.c_int),
    ]


class SolveOutputs(ctypes.Structure):
    _fields_ = [
        *((name, DOUBLE_P) for name in ("w", "lam_w", "lam_g")),
        *((name, ctypes.c_double) for name in ("cost", "step", "violation", "linearisation_s", "qp_s")),
        *((name, ctypes.c_int) for name in ("sqp_iterations", "qp_iterations", "qp_exitflag")),
    ]


class SolveCall(ctypes.Structure):
    _fields_ = [("inputs", SolveInputs), ("outputs", SolveOutputs)]


class LoopInputs(ctypes.Structure):
    _fields_ = [
        *((name, DOUBLE_P) for name in ("start", "target", "obstacles", "parked", "lbw", "ubw")),
        ("shift_w", INT_P),
        ("shift_g", INT_P),
        ("loc_noise", DOUBLE_P),
        ("ctrl_noise", DOUBLE_P),
        *(
            (name, ctypes.c_double)
            for name in (
                "localisation_sigma",
                "control_noise_rel",
                "dt",
                "goal_position_tol",
                "goal_rotation_tol",
                "sqp_tol",
                "timeout_s",
                "feasibility_tol",
            )
        ),
        *(
            (name, ctypes.c_int)
            for name in (
                "max_steps",
                "rk4",
                "warm_start",
                "warm_start_duals",
                "sqp_max_iter",
                "n_obstacles",
                "choose_obstacles",
            )
        ),
    ]


class LoopOutputs(ctypes.Structure):
    _fields_ = [
        *(
            (name, DOUBLE_P)
            for name in ("true_states", "measured_states", "commanded", "applied", "solve_times", "cpu_times")
        ),
        ("phases", DOUBLE_P),
        *((name, INT_P) for name in ("sqp_iterations", "qp_iterations", "success")),
        *((name, DOUBLE_P) for name in ("step_times", "prev_plans", "prev_duals", "prev_earlier")),
        ("prev_flags", INT_P),
        ("obstacle_slots", INT_P),
        *((name, ctypes.c_int) for name in ("steps", "reached", "timed_out")),
    ]


class LoopCall(ctypes.Structure):
    _fields_ = [("inputs", LoopInputs), ("outputs", LoopOutputs)]


def layout(struct: type[ctypes.Structure]) -> list[int]:
    """sizeof and the offset of every leaf field in declaration order: what rti_layout returns."""

    def offsets(kind: Any, base: int) -> list[int]:
        found: list[int] = []
        for name, field_type, *_ in kind._fields_:
            offset = base + getattr(kind, name).offset
            is_struct = isinstance(field_type, type) and issubclass(field_type, ctypes.Structure)
            found += offsets(field_type, offset) if is_struct else [offset]
        return found

    return [ctypes.sizeof(struct), *offsets(struct, 0)]


def check_layout(library: ctypes.CDLL, path: Path, structs: tuple[type[ctypes.Structure], ...]) -> None:
    """A struct whose C and ctypes layouts differ is an error here, not a mis-read later.
    structs: (SolveCall, LoopCall), the order rti_layout numbers them."""
    library.rti_layout.restype = ctypes.c_int
    library.rti_layout.argtypes = [ctypes.c_int, ctypes.POINTER(ctypes.c_size_t), ctypes.c_int]
    for which, struct in enumerate(structs):
        expected = layout(struct)
        found = (ctypes.c_size_t * len(expected))()
        count = library.rti_layout(which, found, len(expected))
        if count != len(expected) or list(found) != expected:
            raise RuntimeError(
                f"{path.name}: the C layout of {struct.__name__} (sizeof, offsets: {list(found)[:count]}) "
                f"differs from its ctypes mirror ({expected}): rti_common.h and rti/abi.py disagree"
            )


def pointer(array: np.ndarray, kind: Any = None) -> Any:
    """The array's data as a C pointer (double* unless kind says otherwise)."""
    return array.ctypes.data_as(kind or DOUBLE_P)
