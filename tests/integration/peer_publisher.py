"""Peer process of test_messages: publish every case of msg_cases, latched, then wait."""

import sys
import time

import rclpy
from rclpy.qos import DurabilityPolicy
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy

from tests.integration.msg_cases import build
from tests.integration.msg_cases import TYPES
from tests.integration.msg_cases import VARIANTS

QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=len(VARIANTS),
                 reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.TRANSIENT_LOCAL)


def main():
    rclpy.init()
    node = rclpy.create_node('peer_publisher')
    pubs = {t: node.create_publisher(cls, f'/test/{t}', QOS) for t, cls in TYPES.items()}
    for t, pub in pubs.items():
        for v in VARIANTS:
            pub.publish(build(t, v))
    print('published', flush=True)
    deadline = time.monotonic() + float(sys.argv[1])
    while time.monotonic() < deadline and rclpy.ok():
        rclpy.spin_once(node, timeout_sec=0.1)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
