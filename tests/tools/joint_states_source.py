"""Publish /snake/joint_states at a fixed rate until interrupted: a stand-in robot.

Usage: joint_states_source.py RATE_HZ [MODULES]. The positions are all zero (a
straight robot); what matters to its users (bench_gait, the planner's graph
tests) is a real process loading the subscriber at the rate a bus_driver or
kinematic_sim publishes.
"""

import sys

import rclpy
from sensor_msgs.msg import JointState
from snake_common.node_main import run_node
from snake_common.params import joint_names


def source(rate_hz: float, modules: int):
    node = rclpy.create_node("joint_states_source", namespace="/snake")
    # depth 10, reliable: what bus_driver and kinematic_sim publish it with
    publisher = node.create_publisher(JointState, "joint_states", 10)
    names = joint_names(modules)

    def publish():
        msg = JointState(name=names, position=[0.0] * len(names), velocity=[0.0] * len(names))
        msg.header.stamp = node.get_clock().now().to_msg()
        publisher.publish(msg)

    node.create_timer(1.0 / rate_hz, publish)
    node.get_logger().info(f"publishing joint_states at {rate_hz:g} Hz")
    return node


def main() -> None:
    rate_hz = float(sys.argv[1])
    modules = int(sys.argv[2]) if len(sys.argv) > 2 else 8
    run_node("joint_states_source", lambda: source(rate_hz, modules))


if __name__ == "__main__":
    main()
