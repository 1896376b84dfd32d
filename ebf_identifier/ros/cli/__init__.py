"""The ros2cli habits without ros2cli: graph, topic and parameter tools behind ``ebf_identifier ros``.

:mod:`.text` is ROS-free (message YAML, rate statistics); :mod:`.graph` and :mod:`.params`
use rclpy's graph API and the ``rcl_interfaces`` parameter services directly.
"""
