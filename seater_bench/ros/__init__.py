"""The controller on a real ROS 1 graph: a controller node, a simulator node, runs over a rosmaster.

Nothing here imports rospy at import time: `seater_bench.ros.env` says whether ROS is installed,
the nodes (`nodes.py`) import it when they start.
"""
