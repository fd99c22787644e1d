"""Reference paths as scenario kinds (`path:`): Nav2's MPPI latency benchmark's three paths,
compiled into a scenario's `waypoints` (so a run's spec holds them as any waypoint run's).

The geometry is Nav2's own, from nav2_mppi_controller/benchmark/latency_benchmark.cpp in
ros-navigation/navigation2 at commit 1458110e (makePath, makeSwathPath, makeSCurvePath and the
straight path makePath({{10, 0}})): straight segments and arcs from (0, 0) heading 0, a pose every
0.05 m; a straight of length L takes int(L / 0.05) steps of 0.05 m, an arc of radius r and angle a
(positive turns left) int(|a| r / 0.05) (at least 1) chords, each 2 r sin(|a / n| / 2) long in
the direction of its middle. The swath's goal is turned a further pi/2 (a final rotation in
place). Each pose faces the path's heading there (wrapped to (-pi, pi]).

`path:` also carries the controller's delay model as a fraction of the plant's transport delay
(Nav2's delay_model_fraction), compiled into each run's `controller.model_actuator`.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field, ValidationError

from .schema_base import Frozen, NonNegativeFloat, Pose

NAV2_SPACING_M = 0.05  # makePath's spacing
PathKind = Literal["nav2_swath", "nav2_s_curve", "nav2_straight"]

# (length or radius [m], angle [rad]): angle 0 is a straight of that length, else an arc.
Segments = tuple[tuple[float, float], ...]
NAV2_SEGMENTS: dict[str, Segments] = {
    "nav2_swath": (
        (6.0, 0.0),
        (1.0, math.pi),
        (6.0, 0.0),
        (1.0, -math.pi),
        (6.0, 0.0),
        (0.6, math.pi),
        (6.0, 0.0),
    ),  # fmt: skip
    "nav2_s_curve": (
        (1.0, 0.0),
        (1.5, math.pi / 2),
        (1.5, -math.pi / 2),
        (1.0, -math.pi / 2),
        (1.0, math.pi / 2),
        (0.7, math.pi / 2),
        (0.7, -math.pi / 2),
        (0.7, -math.pi / 2),
        (0.7, math.pi / 2),
        (1.0, 0.0),
    ),  # fmt: skip
    "nav2_straight": ((10.0, 0.0),),
}
# Nav2's start yaw of each path (its Scenario's start_yaw): the swath and the straight start
# with a heading error.
NAV2_START_YAW = {"nav2_swath": math.pi / 2, "nav2_s_curve": 0.0, "nav2_straight": 0.35}


def _wrap(angle: float) -> float:
    return math.atan2(math.sin(angle), math.cos(angle))


def make_path(segments: Segments, spacing: float = NAV2_SPACING_M) -> list[Pose]:
    """Nav2's makePath: the poses (x, y, yaw) from (0, 0, 0) along the segments, in its order
    of floating-point operations (the same libm functions), yaw left unwrapped."""
    x = y = yaw = 0.0
    poses: list[Pose] = [(x, y, yaw)]
    for length_or_radius, angle in segments:
        if angle == 0.0:
            for _ in range(int(length_or_radius / spacing)):
                x += spacing * math.cos(yaw)
                y += spacing * math.sin(yaw)
                poses.append((x, y, yaw))
        else:
            r = length_or_radius
            n = max(1, int(abs(angle) * r / spacing))
            dyaw = angle / n
            for _ in range(n):
                chord = 2.0 * r * math.sin(abs(dyaw) / 2.0)
                x += chord * math.cos(yaw + dyaw / 2.0)
                y += chord * math.sin(yaw + dyaw / 2.0)
                yaw += dyaw
                poses.append((x, y, yaw))
    return poses


def nav2_path(kind: str) -> list[Pose]:
    """One of Nav2's paths, start pose included, every yaw wrapped; the swath's goal turned pi/2."""
    poses = [(x, y, _wrap(yaw)) for x, y, yaw in make_path(NAV2_SEGMENTS[kind])]
    if kind == "nav2_swath":
        x, y, yaw = poses[-1]
        poses[-1] = (x, y, _wrap(yaw + math.pi / 2))
    return poses


class ReferencePath(Frozen):
    """A reference path by kind (`path:`), compiled into the scenario's waypoints: every pose of
    the path after its start, the last the goal (docs/nav2-latency.md)."""

    kind: PathKind
    """`nav2_swath`, `nav2_s_curve` or `nav2_straight`: Nav2's latency benchmark's paths."""
    every: Annotated[int, Field(ge=1, le=100)] = 1
    """Keep every n-th pose of the path as a waypoint (the goal always): 1 keeps Nav2's 0.05 m."""
    model_delay_fraction: NonNegativeFloat | None = None
    """The controller's delay model: this fraction of the plant's transport delay, per axis
    (`controller.model_actuator.{v,omega}.delay_s`, no lag), as Nav2's delay_model_fraction;
    omitted: no model from the plant (controller.model_actuator as given)."""
    start_yaw_rad: Annotated[float, Field(ge=-math.pi, le=math.pi)] | None = None
    """The start's heading; omitted: Nav2's for the kind (swath pi/2, S-curve 0, straight 0.35)."""

    def start(self) -> Pose:
        x, y, _ = nav2_path(self.kind)[0]
        return (x, y, NAV2_START_YAW[self.kind] if self.start_yaw_rad is None else self.start_yaw_rad)

    def waypoints(self) -> list[Pose]:
        poses = nav2_path(self.kind)[1:]
        kept = poses[self.every - 1 :: self.every]
        return kept if kept[-1] == poses[-1] else [*kept, poses[-1]]


def compile_path(data: dict[str, object]) -> dict[str, object]:
    """A scenario's raw mapping with its `path:` compiled into `start` and `waypoints` (a
    ValueError if it also gives them otherwise). Data without a path is returned as it is."""
    raw = data.get("path")
    if raw is None:
        return data
    try:
        path = ReferencePath.model_validate(raw)
    except ValidationError:
        return data  # the field's own validation names the key that is wrong
    start, waypoints = path.start(), path.waypoints()
    for key, compiled in (("waypoints", waypoints), ("start", start)):
        given = data.get(key)
        if given is not None and _poses(given) != _poses(compiled):
            raise ValueError(f"path: gives the {key}: leave out {key}")
    controller = data.get("controller")
    given_model = isinstance(controller, dict) and controller.get("model_actuator") is not None
    if path.model_delay_fraction is not None and given_model:
        raise ValueError("path.model_delay_fraction sets controller.model_actuator: give one of them")
    return {**data, "start": start, "waypoints": waypoints}


def _poses(value: object) -> object:
    """Poses (or one pose) as tuples of floats, to compare a dumped scenario's with the compiled."""
    if not isinstance(value, (list, tuple)):
        return value
    try:
        if value and not isinstance(value[0], (list, tuple)):
            return tuple(float(c) for c in value)
        return tuple(tuple(float(c) for c in pose) for pose in value)
    except (TypeError, ValueError):
        return value


def model_delay(fraction: float, v_delay_s: float, omega_delay_s: float) -> dict[str, object] | None:
    """controller.model_actuator for a delay model of `fraction` of the plant's delays (None
    where both are 0: the model would predict nothing)."""
    v, omega = fraction * v_delay_s, fraction * omega_delay_s
    if v == 0.0 and omega == 0.0:
        return None
    return {"v": {"delay_s": v}, "omega": {"delay_s": omega}}
