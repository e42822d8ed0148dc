"""A locomote action server that succeeds every goal at once (the answer races the request).

Run as its own process by tests/test_common_spin_thread.py.
"""

import rclpy
from rclpy.action import ActionServer
from snake_common.node_main import run_node

from snake_msgs.action import Locomote


def server():
    node = rclpy.create_node("instant_action_server")

    def execute(handle):
        handle.succeed()
        return Locomote.Result(success=True)

    node.server = ActionServer(node, Locomote, "/instant/locomote", execute)
    node.get_logger().info("serving /instant/locomote")
    return node


if __name__ == "__main__":
    run_node("instant_action_server", server)
