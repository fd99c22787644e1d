"""Moving obstacles over ROS (docs/moving-obstacles.md): the sim publishes every obstacle's true
centre each period, the controller node feeds what it receives to its prediction.

Topic `obstacles`, std_msgs/Float64MultiArray, data = [t, x_0, y_0, d_0, x_1, y_1, d_1, ...]:
t the time of the centres [s] (lockstep: sim time k dt, as the odometry's stamp), then per
obstacle its centre [m] and diameter [m]. In lockstep the controller waits for the centres of its
odometry's time before it solves, so a run equals the in-process one (the same float64 centres
reach the same prediction). The `oracle` prediction still reads the true future from the spec.

For RViz, topic `obstacle_markers`, visualization_msgs/MarkerArray (latched): one CYLINDER per
obstacle (namespace `obstacles`, id = its index in the scenario, frame `odom` as the odometry's,
stamped with the centres' time, diameter its diameter_m, MARKER_HEIGHT_M tall), sent each period
with moving obstacles, once in a scene without them. The controller does not read it.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from ..scenario.motion import any_moving
from ..scenario.spec import RunSpec
from ..scenario.tracks import positions

OBSTACLES_TOPIC = "obstacles"
MARKERS_TOPIC = "obstacle_markers"
MARKER_HEIGHT_M = 0.5
MARKER_RGBA = (0.9, 0.4, 0.1, 0.8)


# --- message-independent: both transports' nodes (nodes.py, ros2_nodes.py) use these ---------


def centres_data(spec: RunSpec, t: float) -> list[float]:
    """The OBSTACLES_TOPIC message's data at t: [t, x_0, y_0, d_0, ...]."""
    centres = positions(spec.obstacles, np.array([t]))[:, 0]
    diameters = np.array([o.diameter_m for o in spec.obstacles], dtype=float)
    return [t, *np.column_stack([centres, diameters]).reshape(-1).tolist()]


def parse_centres(data: Any) -> tuple[float, np.ndarray] | None:
    """(t, centres (n, 2)) of an OBSTACLES_TOPIC message's data; None if it is not that layout."""
    values = np.asarray(data, dtype=float)
    if len(values) < 1 or (len(values) - 1) % 3 or not np.all(np.isfinite(values)):
        return None
    return float(values[0]), values[1:].reshape(-1, 3)[:, :2].copy()


def fill_marker(marker: Any, index: int, diameter_m: float, cylinder: int, add: int) -> Any:
    """One obstacle's visualization_msgs/Marker (its place: place_markers)."""
    marker.ns, marker.id, marker.type, marker.action = "obstacles", index, cylinder, add
    marker.header.frame_id = "odom"
    marker.pose.position.z, marker.pose.orientation.w = MARKER_HEIGHT_M / 2, 1.0
    marker.scale.x = marker.scale.y = float(diameter_m)
    marker.scale.z = MARKER_HEIGHT_M
    marker.color.r, marker.color.g, marker.color.b, marker.color.a = MARKER_RGBA
    return marker


def place_markers(markers: list[Any], spec: RunSpec, t: float, stamp: Any) -> None:
    """Every obstacle's marker at its centre at time t, stamped `stamp`."""
    centres = positions(spec.obstacles, np.array([t]))[:, 0]
    for marker, (x, y) in zip(markers, centres.tolist()):
        marker.header.stamp = stamp
        marker.pose.position.x, marker.pose.position.y = x, y


# --- ROS 1 (rospy) ----------------------------------------------------------------------------


class ObstaclePublisher:
    """The sim's side: one message per period, before that period's odometry."""

    def __init__(self, spec: RunSpec):
        import rospy
        from std_msgs.msg import Float64MultiArray

        self.spec, self._message = spec, Float64MultiArray
        self.publisher = rospy.Publisher(OBSTACLES_TOPIC, Float64MultiArray, queue_size=100)

    def publish(self, t: float) -> None:
        self.publisher.publish(self._message(data=centres_data(self.spec, t)))


class ObstacleMarkers:
    """The sim's MarkerArray of every obstacle, for RViz (see the module docstring)."""

    def __init__(self, spec: RunSpec):
        import rospy
        from visualization_msgs.msg import Marker, MarkerArray

        self.spec, self.moving, self.sent = spec, any_moving(spec.obstacles), False
        self.publisher = rospy.Publisher(MARKERS_TOPIC, MarkerArray, queue_size=10, latch=True)
        markers = [
            fill_marker(Marker(), index, obstacle.diameter_m, Marker.CYLINDER, Marker.ADD)
            for index, obstacle in enumerate(spec.obstacles)
        ]
        self.message = MarkerArray(markers=markers)

    def publish(self, t: float, stamp: Any) -> None:
        if self.sent and not self.moving:
            return  # latched: a static scene's markers once
        place_markers(self.message.markers, self.spec, t, stamp)
        self.publisher.publish(self.message)  # serialised now: the next period may reuse it
        self.sent = True


class ObstacleListener:
    """The controller's side: the newest centres, and a wait for those of a given time."""

    def __init__(self) -> None:
        import rospy
        from std_msgs.msg import Float64MultiArray

        self._ready = threading.Condition()
        self.latest: tuple[float, np.ndarray] | None = None
        rospy.Subscriber(OBSTACLES_TOPIC, Float64MultiArray, self.on_message, queue_size=100)

    def on_message(self, msg: Any) -> None:
        parsed = parse_centres(msg.data)
        if parsed is None:
            return  # not this layout: ignored, the prediction keeps the centres it had
        with self._ready:
            self.latest = parsed
            self._ready.notify_all()

    def centres_at(self, t: float, timeout_s: float) -> np.ndarray | None:
        """The centres stamped t or later (None if none came within timeout_s)."""
        with self._ready:
            self._ready.wait_for(lambda: self.latest is not None and self.latest[0] >= t - 1e-9, timeout_s)
            return None if self.latest is None else self.latest[1]
