"""`ros controller|sim CONFIG` (the ROS nodes) and `bag-metrics BAG` (a recorded bag scored)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Any, Optional

import typer

from .app import app, console, user_errors

ros_app = typer.Typer(
    help="The controller and a simulator as ROS 1 nodes (needs `make ros-deps`).",
    no_args_is_help=True,
    rich_markup_mode=None,
)
ConfigArg = Annotated[Path, typer.Argument(help="Scenario YAML file.", show_default=False)]
NODE_CONTEXT = {"allow_extra_args": True, "ignore_unknown_options": True}
Dt = Annotated[Optional[float], typer.Option(help="Sampling time ΔT [s]; default: first grid case.")]
Horizon = Annotated[Optional[int], typer.Option(help="Prediction horizon N; default: first grid case.")]
Target = Annotated[int, typer.Option(help="Index of the scenario's target, from 0.")]
Seed = Annotated[Optional[int], typer.Option(help="Noise seed (sim); default: the scenario's first.")]
Mode = Annotated[Optional[str], typer.Option(help="lockstep or realtime; default: the scenario's ros.mode.")]
Peers = Annotated[int, typer.Option(help="Wait for this many subscribers before the first message.")]


def _node(
    role: str,
    ctx: typer.Context,
    config: Path,
    dt: float | None,
    horizon: int | None,
    target: int,
    seed: int | None,
    mode: str | None,
    peers: int,
) -> None:
    import os

    from ..ros.env import check_master_uri, require, wait_for_master
    from ..ros.launch import node_spec

    require()
    uri = check_master_uri(os.environ.get("ROS_MASTER_URI"))  # rospy would wait for ever on a bad one
    spec = node_spec(config, dt, horizon, target, seed, mode)
    # The nodes and the closed loop once ROS and the file are found good: a bad one is one line first.
    from ..ros.nodes import run_node
    from ..ros.run import check_watchdog

    check_watchdog(spec)
    wait_for_master(uri)
    raise typer.Exit(run_node(role, spec, list(ctx.args), peers))


def _node_command(role: str, doc: str) -> None:
    def command(
        ctx: typer.Context,
        config: ConfigArg,
        dt: Dt = None,
        horizon: Horizon = None,
        target: Target = 0,
        seed: Seed = None,
        mode: Mode = None,
        peers: Peers = 0,
    ) -> None:
        _node(role, ctx, config, dt, horizon, target, seed, mode, peers)

    command.__doc__ = doc
    ros_app.command(role, context_settings=NODE_CONTEXT)(user_errors(command))


CONTROLLER_DOC = """The NMPC node: odom in, cmd_vel out once per ΔT. Extra arguments are ROS
    remappings (cmd_vel:=/base/cmd_vel) and private parameters (_name:=value)."""
SIM_DOC = """The simulator node: cmd_vel in (control noise, watchdog), odom + TF out (+ /clock in
    lockstep). Extra arguments are ROS remappings."""
_node_command("controller", CONTROLLER_DOC)
_node_command("sim", SIM_DOC)
app.add_typer(ros_app, name="ros")


def _value(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else str(value)
    return value


@app.command("bag-metrics")
@user_errors
def bag_metrics(
    bag: Annotated[Path, typer.Argument(help="A ROS 1 .bag, or a ROS 2 bag (.db3/.mcap or its folder).")],
    scenario: Annotated[Path, typer.Option(help="Scenario YAML: target, waypoints, obstacles.")],
    odom_topic: Annotated[
        Optional[str],
        typer.Option(help="Odometry topic of the path; default ground_truth/odom, else odom."),
    ] = None,
    cmd_topic: Annotated[str, typer.Option(help="Command topic (Twist or TwistStamped).")] = "cmd_vel",
    target: Target = 0,
    dt: Dt = None,
    horizon: Horizon = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the metrics as JSON.")] = False,
) -> None:
    """The paper's metrics from a recorded bag, as seater-bench scores its own runs."""
    from ..ros.launch import node_spec

    spec = node_spec(scenario, dt, horizon, target, None, None)
    from ..ros.bags import bag_metrics as score_bag  # the closed loop's metrics, once the file is good

    metrics = score_bag(bag, spec, odom_topic, cmd_topic)
    if as_json:
        console.print_json(json.dumps({k: _value(v) for k, v in metrics.items()}))
        return
    for name, value in metrics.items():
        console.print(
            f"{name}: {value:.6g}" if isinstance(value, float) else f"{name}: {value}", highlight=False
        )
