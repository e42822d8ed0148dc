"""Publish tests/samples.py's messages (transient local) until interrupted.

Run as its own process by the harness proof test.
"""

import sys
from pathlib import Path

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from samples import sample_messages

LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


def main() -> None:
    rclpy.init()
    node = rclpy.create_node("sample_publisher")
    try:
        for topic, msg in sample_messages().items():
            node.create_publisher(type(msg), topic, LATCHED).publish(msg)
        node.get_logger().info("published all samples")
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
