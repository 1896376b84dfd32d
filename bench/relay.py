"""A bare rclpy relay (subscribe, publish the same message): the baseline of bench_graph."""

from ebf_identifier_msgs.msg import PlantSample
import rclpy
from rclpy.executors import ExternalShutdownException

from ebf_identifier.nodes import qos


def main():
    rclpy.init()
    node = rclpy.create_node('bare_relay')
    pub = node.create_publisher(PlantSample, '/bench/out', qos.STREAM)
    node.create_subscription(PlantSample, '/bench/in', pub.publish, qos.STREAM)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
