"""Peer process of the integration tests, publishing from a participant of its own.

- ``python -m tests.integration.peer_publisher`` (test_messages): publish every case of
  msg_cases, latched, then spin until stopped.
- ``python -m tests.integration.peer_publisher stream TOPIC COUNT`` (test_recorder): once a
  subscription has matched, publish ``COUNT`` std_msgs/String ``'peer <i>'`` on ``TOPIC``
  (reliable, volatile, keep last 1000), print ``done``, then spin until stopped.
"""

import sys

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

STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)


def _spin_until_stopped(node) -> None:
    while rclpy.ok():
        rclpy.spin_once(node, timeout_sec=0.1)


def main():
    rclpy.init()
    node = rclpy.create_node('peer_publisher')
    try:
        if sys.argv[1:2] == ['stream']:
            from std_msgs.msg import String
            topic, count = sys.argv[2], int(sys.argv[3])
            pub = node.create_publisher(String, topic, STREAM)
            while rclpy.ok() and pub.get_subscription_count() == 0:
                rclpy.spin_once(node, timeout_sec=0.05)
            for i in range(count):
                pub.publish(String(data=f'peer {i}'))
        else:
            pubs = {t: node.create_publisher(cls, f'/test/{t}', QOS) for t, cls in TYPES.items()}
            for t, pub in pubs.items():
                for v in VARIANTS:
                    pub.publish(build(t, v))
        print('done' if sys.argv[1:2] == ['stream'] else 'published', flush=True)
        _spin_until_stopped(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
