"""The scenario's `ros:` options (used when `transport: ros`)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]


class RosOptions(BaseModel):
    """How a run over ROS is clocked.

    mode `lockstep`: the simulator node owns /clock (use_sim_time); it publishes the odometry of
    period k, then waits for that period's cmd_vel before it advances the plant by dt, so a run
    reproduces the in-process run of the same spec. mode `realtime`: wall-clock time; the
    simulator integrates the last cmd_vel at `odom_rate_hz` and the controller's ROS timer fires
    every dt, whatever the odometry is doing (a real robot's graph).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    mode: Literal["lockstep", "realtime"] = "lockstep"
    odom_rate_hz: PositiveFloat = 50.0  # realtime: odom and the odom -> base_link TF
    watchdog_s: PositiveFloat = 0.5  # no cmd_vel for this long: the simulator stops the vehicle
    # lockstep: wall-clock time the simulator waits for one period's cmd_vel before it gives up.
    lockstep_timeout_s: PositiveFloat = 30.0
