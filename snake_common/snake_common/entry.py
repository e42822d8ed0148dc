"""Console-script entry points that load their node lazily.

Importing a node (rclpy, numpy, the messages) takes about a second, and a
Ctrl-C in that second would otherwise end in a KeyboardInterrupt traceback
from deep inside an import. An entry point made here installs a quiet handler
first (this module imports only the standard library), then imports the
node's module and hands over to its main(), which installs its own handlers
(snake_common.node_main.run_node). A signal while importing ends the process
with the exit code a Ctrl-C gives a running node: 0.
"""

from __future__ import annotations

import importlib
import signal
from collections.abc import Callable


def _leave(_signum, _frame) -> None:
    raise SystemExit(0)


def lazy_main(target: str) -> Callable[[], object]:
    """An entry point for "package.module:function" that survives an early Ctrl-C."""
    module_name, _, attr = target.partition(":")

    def main():
        signal.signal(signal.SIGINT, _leave)
        signal.signal(signal.SIGTERM, _leave)
        function = getattr(importlib.import_module(module_name), attr or "main")
        # What the target expects when it does not install handlers of its own.
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        return function()

    main.__doc__ = f"Run {target} (imported on call)."
    return main
