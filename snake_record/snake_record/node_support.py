"""What the recorder and player processes share: the main() skeleton and a safe logger."""

from __future__ import annotations

from collections.abc import Callable

import rclpy
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.node import Node
from snake_common.node_main import run_node as common_run_node
from snake_common.params import ParameterError

from snake_record.errors import BagError

# Errors that mean "this configuration cannot run": one line on stderr, exit code 1.
STARTUP_ERRORS = (BagError, ParameterError, ParameterException, NameValidationException)


def logger(node: Node):
    """The node's logger, or a console-only one once the context is shut down (Ctrl-C):
    the node's own would try to publish to /rosout and complain."""
    return node.get_logger() if node.context.ok() else rclpy.logging.get_logger("snake_record")


def run_node(name: str, factory: Callable[[], Node], args=None) -> None:
    """snake_common's run_node with the bag errors as start-up errors and finish() on exit."""
    common_run_node(
        name, factory, args, startup_errors=STARTUP_ERRORS, close=lambda node: node.finish()
    )
