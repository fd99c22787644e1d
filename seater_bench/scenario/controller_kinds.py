"""`controller.kind` and `controller.params`: which controller closes the loop, and the validated
parameters of each kind (a discriminated union on `kind`).

`nmpc` (the default) is the paper's controller, configured by the other `controller` keys; it
takes no `params`, and a scenario that does not name a kind keeps its run ids. The baselines
(seater_bench/control/baselines/) and `plugin` (a user's controller, docs/extending.md) take
their parameters under `params`. The NMPC keys (solver, weights, ...) are not used by them;
`max_obstacles` is (the obstacles the controller sees).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, Strict, field_validator, model_validator

from .plugin_loader import resolve_plugin
from .schema_base import (
    Acceleration,
    Duration,
    Frozen,
    Length,
    NonNegativeFloat,
    NonNegativeLength,
    Period,
    PositiveFloat,
    Speed,
    sorted_pairs,
)

KINDS = ("nmpc", "mppi", "dwa", "pure_pursuit", "plugin")
ControllerKind = Literal["nmpc", "mppi", "dwa", "pure_pursuit", "plugin"]
Count = Annotated[int, Strict(), Field(ge=1, le=100_000)]


class MppiParams(Frozen):
    """Model predictive path integral control (Williams et al., "Information theoretic MPC for
    model-based reinforcement learning", ICRA 2017): `samples` noisy control sequences rolled
    out on the unicycle, averaged with weights exp(-cost / temperature). Cost terms as Nav2's
    MPPI critics: goal, path, obstacle, smoothness."""

    kind: Literal["mppi"] = "mppi"
    samples: Count = 1000
    """Rollouts per control step."""
    horizon_steps: Annotated[int, Strict(), Field(ge=1, le=500)] | None = None
    """Steps of each rollout; omitted: the run's N (the grid's horizon)."""
    model_dt_s: Period | None = None
    """Step of the rollout model; omitted: the run's dt (the grid's dt_s)."""
    temperature: PositiveFloat = 0.1
    """lambda: lower trusts the best rollouts more."""
    noise_sigma: tuple[PositiveFloat, PositiveFloat] = (0.2, 0.5)
    """Standard deviation of the sampled (v, omega) perturbations."""
    goal_weight: NonNegativeFloat = 5.0
    """On the squared distance to the target position, every rollout step."""
    heading_weight: NonNegativeFloat = 0.1
    """On the squared heading error to the target's heading, every rollout step."""
    path_weight: NonNegativeFloat = 0.5
    """On the squared distance to the segment from the last target (the start) to the target."""
    obstacle_weight: NonNegativeFloat = 50.0
    """On the squared depth inside `obstacle_margin_m` of a keep-out circle."""
    obstacle_margin_m: NonNegativeLength = 0.2
    """Clearance beyond the keep-out radius at which the obstacle cost starts."""
    collision_cost: NonNegativeFloat = 1000.0
    """Added per rollout step inside a keep-out circle."""
    smoothness_weight: NonNegativeFloat = 0.05
    """On squared changes of the control between steps (and from the last command)."""


class DwaParams(Frozen):
    """The dynamic window approach (Fox, Burgard and Thrun, "The dynamic window approach to
    collision avoidance", IEEE RAM 1997): constant (v, omega) samples inside the window the
    acceleration limits reach in one dt, each rolled out for `sim_time_s` and scored on heading,
    clearance and velocity (plus distance to the goal, as Nav2's DWB does)."""

    kind: Literal["dwa"] = "dwa"
    v_samples: Annotated[int, Strict(), Field(ge=2, le=1000)] = 20
    """Linear velocities sampled across the window (its ends included)."""
    omega_samples: Annotated[int, Strict(), Field(ge=2, le=1000)] = 20
    """Angular velocities sampled across the window (its ends included)."""
    v_accel_mps2: Acceleration = 1.0
    """Linear acceleration limit: the window is the previous v +- this * dt."""
    omega_accel_radps2: Acceleration = 3.0
    """Angular acceleration limit: the window is the previous omega +- this * dt."""
    sim_time_s: Duration = 1.0
    """How far ahead each sample is rolled out."""
    sim_steps: Annotated[int, Strict(), Field(ge=1, le=200)] = 10
    """Euler steps of each rollout."""
    heading_weight: NonNegativeFloat = 0.4
    """On the rollout end's heading towards the target (Fox et al.'s alpha)."""
    clearance_weight: NonNegativeFloat = 0.2
    """On the smallest distance to a keep-out edge along the rollout (beta)."""
    velocity_weight: NonNegativeFloat = 0.1
    """On forward speed (gamma)."""
    goal_weight: NonNegativeFloat = 1.0
    """On the rollout end's distance to the target (DWB's GoalDist critic)."""
    clearance_cap_m: Length = 1.0
    """Clearance beyond this scores as this (far obstacles do not matter)."""


class PurePursuitParams(Frozen):
    """Pure pursuit (Coulter, "Implementation of the pure pursuit path tracking algorithm",
    CMU-RI-TR-92-01, 1992) with the regulations of Regulated Pure Pursuit (Macenski et al.,
    "Regulated pure pursuit for robot path tracking", Autonomous Robots 2023): speed scaled down
    on tight curvature and near the goal, rotation in place to the path and to the goal heading.
    The path: the segment from the last target (the start) to the target, or the world's path."""

    kind: Literal["pure_pursuit"] = "pure_pursuit"
    lookahead_m: Length = 0.4
    """Distance from the robot to the point it steers to."""
    speed_mps: Speed | None = None
    """Desired speed; omitted: the vehicle's v_max."""
    regulated: bool = True
    """Scale speed by curvature (below `min_radius_m`) and by distance to the goal."""
    min_radius_m: Length = 0.9
    """Regulated: below this turning radius, speed scales by radius / min_radius_m."""
    approach_distance_m: Length = 0.6
    """Regulated: within this of the goal, speed scales by distance / approach_distance_m."""
    min_approach_speed_mps: Speed = 0.05
    """Regulated: the approach's lowest speed."""
    rotate_threshold_rad: PositiveFloat = 0.785
    """Rotate in place while the lookahead point is more than this off the heading."""
    goal_radius_m: Length = 0.03
    """Within this of the target position: rotate in place to its heading."""
    heading_gain: PositiveFloat = 2.0
    """omega = gain * heading error when rotating in place (clipped to omega_max)."""


class PluginParams(Frozen):
    """A controller from another package: `factory` is `module:Factory` or a name registered
    under the entry-point group `seater_bench.controllers`; Factory(options) returns the
    controller (seater_bench/control/interface.py). Its version is part of the run id."""

    kind: Literal["plugin"] = "plugin"
    factory: Annotated[str, Field(min_length=1, max_length=300)]
    """`package.module:Factory`, or an entry-point name of group seater_bench.controllers."""
    options: tuple[tuple[str, str | int | float | bool], ...] = ()
    """Passed to the factory as a mapping (kept as sorted pairs: same options, same run id)."""
    version: str = ""
    """Filled in on load, never written: the plugin's distribution version (else its module's
    __version__, else its name) and the sha256 of its package's sources (plugin_loader)."""

    @field_validator("options", mode="before")
    @classmethod
    def _sorted_pairs(cls, options: object) -> object:
        return sorted_pairs(options, "option names")

    @model_validator(mode="before")
    @classmethod
    def _resolved(cls, data: object) -> object:
        # The version is read from the plugin itself, at every validation (run specs too).
        if isinstance(data, dict) and isinstance(data.get("factory"), str):
            options = data.get("options", ())
            pairs = dict(options) if isinstance(options, (list, tuple)) else options
            data = {
                **data,
                "version": resolve_plugin(data["factory"], pairs if isinstance(pairs, dict) else {}),
            }
        return data


ControllerParams = Annotated[
    MppiParams | DwaParams | PurePursuitParams | PluginParams, Field(discriminator="kind")
]


def tag_params(data: object) -> object:
    """Controller's before-validator: copy `kind` into `params` (the union's tag), so a scenario
    writes the kind once; a baseline without params gets its defaults."""
    if not isinstance(data, dict):
        return data
    kind = data.get("kind", "nmpc")
    params = data.get("params")
    if kind == "nmpc" or kind not in KINDS:
        if params is not None and kind == "nmpc":
            raise ValueError("params: kind nmpc takes no params (its options are the controller's own keys)")
        return data
    if params is None:
        params = {}
    if isinstance(params, dict):
        if "kind" in params and params["kind"] != kind:
            raise ValueError(f"params.kind: {params['kind']!r} differs from controller.kind {kind!r}")
        return {**data, "params": {**params, "kind": kind}}
    return data
