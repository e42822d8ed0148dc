"""What the recorder and player processes share: the main() skeleton and a safe logger."""

from __future__ import annotations

import sys
from collections.abc import Callable

import rclpy
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from snake_common.params import ParameterError

from snake_record.errors import BagError

# Errors that mean "this configuration cannot run": one line on stderr, exit code 1.
STARTUP_ERRORS = (BagError, ParameterError, ParameterException, NameValidationException)


def logger(node: Node):
    """The node's logger, or a console-only one once the context is shut down (Ctrl-C):
    the node's own would try to publish to /rosout and complain."""
    return node.get_logger() if node.context.ok() else rclpy.logging.get_logger("snake_record")


def run_node(name: str, factory: Callable[[], Node], args=None) -> None:
    """init, build the node, node.spin_until_done(), node.finish() -> exit code, shutdown."""
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = factory()
        node.spin_until_done()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except STARTUP_ERRORS as exc:
        print(f"{name}: error: {exc}", file=sys.stderr, flush=True)
        code = 1
    finally:
        if node is not None:
            code = node.finish() or code
            node.destroy_node()
        rclpy.try_shutdown()
    sys.exit(code)
