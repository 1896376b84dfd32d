"""Files, bags and wire formats, ROS-free: scenario and results files, MCAP bags in rosbag2's
layout, the CDR bytes of the per-sample messages, topic names, fresh paths and atomic writes.

Layer 1: imports the core (:mod:`ebf_identifier.core`) and nothing above it
(docs/architecture.md).
"""
