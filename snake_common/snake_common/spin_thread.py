"""An executor spun in a background thread that other threads can pause.

rclpy entities are not safe to create or destroy from one thread while another
waits on them (ros2/rclpy#255, #260): a subscription destroyed while the
executor's wait set holds it crashed a test run with a segmentation fault in
`_wait_for_ready_callbacks`. Every entity change from outside the spin thread
therefore goes through `paused()`, which returns once no spin_once is running
and keeps the next one from starting until the block ends.

The same pause covers rclpy 7.1's ActionClient requests (send_goal_async,
get_result_async, cancel_goal_async): each files its request only after sending
it (ros2/rclpy#1123), so an answer the spin thread handles in between is
dropped and the future never completes.

Each spin is `spin_once_until_future_complete` on a future of its own, which
paused() completes: that ends a spin blocked in wait at once. `Executor.wake()`
alone would not, it only makes the executor rebuild its wait set and wait on.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Iterator
from typing import Any


class SpinThread:
    """Spins `executor` until stop(); `paused()` holds it between two spin_once."""

    def __init__(self, executor: Any, context: Any, period_s: float = 0.05, name: str = "spin"):
        self.executor = executor
        self._context = context
        self._period_s = period_s
        self._cv = threading.Condition()
        self._spinning = False
        self._pauses = 0
        self._interrupt: Any = None
        self._stopped = False
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    def start(self) -> SpinThread:
        self._thread.start()
        return self

    def _run(self) -> None:
        from rclpy.executors import ExternalShutdownException, ShutdownException
        from rclpy.task import Future

        with contextlib.suppress(ExternalShutdownException, ShutdownException):
            while True:
                with self._cv:
                    self._cv.wait_for(lambda: self._pauses == 0 or self._stopped)
                    if self._stopped or not self._context.ok():
                        return
                    self._spinning = True
                    self._interrupt = interrupt = Future()
                try:
                    self.executor.spin_once_until_future_complete(interrupt, self._period_s)
                finally:
                    with self._cv:
                        self._spinning = False
                        self._cv.notify_all()

    @contextlib.contextmanager
    def paused(self) -> Iterator[None]:
        """Hold the executor idle for the block; a no-op inside one of its callbacks."""
        if threading.current_thread() is self._thread:
            yield
            return
        with self._cv:
            self._pauses += 1
            self._end_spin()
        try:
            with self._cv:
                self._cv.wait_for(lambda: not self._spinning)
            yield
        finally:
            with self._cv:
                self._pauses -= 1
                self._cv.notify_all()

    def stop(self, timeout: float = 2.0) -> None:
        """End the loop and join it; safe to call twice."""
        with self._cv:
            self._stopped = True
            self._end_spin()
            self._cv.notify_all()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    def _end_spin(self) -> None:
        """Complete the running spin's future (called with the condition held)."""
        if self._spinning and self._interrupt is not None and not self._interrupt.done():
            self._interrupt.set_result(None)
