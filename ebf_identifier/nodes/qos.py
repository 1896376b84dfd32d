"""QoS profiles of the node graph, defined once.

- Samples and estimates (100 Hz streams): RELIABLE, KEEP_LAST 1000, VOLATILE. Reliable
  rather than the sensor-data convention because an identifier must not lose samples; a
  depth of 1000 (10 s at 100 Hz) lets any subscriber fall up to 10 s behind without loss.
  Fast mode bounds the lag far below that with its acknowledgement window.
- Subscriptions that must keep every message of a run even when their process falls far
  behind (the recorder, the orchestrator's monitor): the same, with a reader-side depth of
  20000 (200 s at 100 Hz). A reliable reader acknowledges a sample once it is in its own
  history, so the writer's depth does not limit it; only its own depth does.
- Description and status: RELIABLE, KEEP_LAST 1, TRANSIENT_LOCAL ("latched"): a node that
  joins late still gets the last one.
- Diagnostics: the ROS default (RELIABLE, KEEP_LAST 10, VOLATILE), as diagnostic_updater.
"""

from rclpy.qos import DurabilityPolicy
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy

STREAM_DEPTH = 1000

STREAM = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)

#: reader-side depth of subscriptions that must not lose anything (recorder, monitor)
KEEP_EVERYTHING_DEPTH = 20000

STREAM_DEEP = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=KEEP_EVERYTHING_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)

LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)

DIAGNOSTICS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
