"""Publish tests/samples.py's messages (transient local) until interrupted.

Run as its own process by the harness proof test.
"""

import sys
from pathlib import Path

import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from snake_common.node_main import run_node

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from samples import sample_messages

LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


def publisher():
    node = rclpy.create_node("sample_publisher")
    for topic, msg in sample_messages().items():
        node.create_publisher(type(msg), topic, LATCHED).publish(msg)
    node.get_logger().info("published all samples")
    return node


def main() -> None:
    # run_node installs the SIGINT handler explicitly: started from a background
    # job, the process would otherwise inherit SIGINT ignored.
    run_node("sample_publisher", publisher)


if __name__ == "__main__":
    main()
