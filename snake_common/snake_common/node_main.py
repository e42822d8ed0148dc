"""The main() of every snake node process: start, spin, and stop cleanly.

rclpy's own signal handler tears the context down the moment Ctrl-C arrives,
while timers, bus threads or running goals may still publish; here SIGINT and
SIGTERM (docker stop) instead set a flag that the spin loop checks between its
bounded waits, so the node's close() runs first and the process exits 0
without a traceback. A flag, not an exception: a KeyboardInterrupt raised into
whatever Python code the signal lands in escapes as a RuntimeError when that
code is rclpy converting a message for C++ (seen: "Unable to convert call
argument '0' to Python object" from take_message).
A configuration that cannot run (a bad parameter, a missing file) is one line
on stderr and exit code 1.

A process started with SNAKE_PARENT_PID=<its parent's pid> in its environment
(the experiment runner, the test harness) also stops that way when the parent
dies without stopping it (SIGKILL, a crash): it is re-parented, the loop sees
it, close() runs and a bag being recorded is finished instead of left open.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Callable
from typing import NoReturn

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from snake_common import dds_profile
from snake_common.params import ParameterError
from snake_common.rclpy_private import (  # RCLError: Ctrl-C inside node construction raises it
    OneThreadExecutor,
    RCLError,
)

STARTUP_ERRORS: tuple[type[BaseException], ...] = (ParameterError, ParameterException)


def _parent_watch() -> Callable[[], bool]:
    """A check that is False once the parent named by SNAKE_PARENT_PID is gone."""
    try:
        parent = int(os.environ.get("SNAKE_PARENT_PID", ""))
    except ValueError:
        return lambda: True
    return lambda: os.getppid() == parent


def run_node(
    name: str,
    factory: Callable[[], Node],
    args: list[str] | None = None,
    *,
    startup_errors: tuple[type[BaseException], ...] = (),
    executor_factory: Callable[[], Executor] = OneThreadExecutor,
    close: Callable[[Node], int | None] | None = None,
) -> NoReturn:
    """Run factory()'s node until Ctrl-C/SIGTERM, rclpy shutdown, or node.done.

    close(node) runs before the executor and the node go (end goals, stop a
    bus, finish a bag); a non-zero return becomes the exit code. A node may set
    `done` to end the process by itself, and `error` to an exception that then
    decides the exit.
    """
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda _signum, _frame: stop.set())
    signal.signal(signal.SIGTERM, lambda _signum, _frame: stop.set())
    node = None
    executor = None
    code = 0
    try:
        dds_profile.apply()  # before the first participant: Fast DDS reads it then
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        node = None if stop.is_set() else factory()
        if node is not None and not stop.is_set():
            executor = executor_factory()
            executor.add_node(node)
            parent_alive = _parent_watch()
            # Bounded waits: the flag is seen within 0.1 s (plus a running callback).
            while not stop.is_set() and rclpy.ok() and not getattr(node, "done", False):
                executor.spin_once(timeout_sec=0.1)
                if not parent_alive():
                    print(f"{name}: parent process gone: stopping", file=sys.stderr)
                    break
            if getattr(node, "error", None) is not None:
                raise node.error
    except ExternalShutdownException:
        pass
    except STARTUP_ERRORS + tuple(startup_errors) as exc:
        text = str(exc)
        print(text if text.startswith(f"{name}:") else f"{name}: error: {text}", file=sys.stderr)
        code = 1
    except RCLError:
        if rclpy.ok():
            raise
    finally:
        # A second Ctrl-C must not cut close() short (a bag being finished, a bus stopping).
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if node is not None and close is not None:
            code = close(node) or code
        if executor is not None:
            executor.shutdown(timeout_sec=2.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    sys.exit(code)
