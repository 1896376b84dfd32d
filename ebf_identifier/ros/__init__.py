"""ROS glue: messages to and from core objects, a recorded run decoded with rclpy, the
mapping file of a user's own topics, discovery settings, ``ros2 run`` resolution and the
``ros`` command habits (:mod:`.cli`).

Layer 2: imports the core, the protocols and files and bags; never a node, the graph
runner or an offline tool (docs/architecture.md).
"""
