"""Node processes of an experiment: start with the same parameters, stop with SIGINT.

No rclpy here: this is process plumbing. Each node runs in its own session so a
Ctrl-C in the terminal reaches only the runner, which then stops the nodes in
its own order (gait first, recorder last) and waits for the recorder to close
its bag.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from collections.abc import Mapping
from pathlib import Path

STOP_TIMEOUT_S = 20.0


class ProcessError(RuntimeError):
    """A node could not be started, died early, or did not stop cleanly."""


class NodeProcess:
    """A node executable started as a child process, its output logged to a file."""

    def __init__(self, executable: str, args: list[str], env: Mapping[str, str], log: Path):
        path = shutil.which(executable, path=env.get("PATH"))
        if path is None:
            raise ProcessError(f"{executable} is not on PATH (source ros2_ws/setup.sh)")
        self.name = executable
        self._interrupted = False
        self.log_path = log
        log.parent.mkdir(parents=True, exist_ok=True)
        self._log = open(log, "wb")  # noqa: SIM115 - closed in stop()
        self.popen = subprocess.Popen(
            [path, *args],
            # run_node stops the node cleanly should this runner die without stopping it.
            env={**env, "SNAKE_PARENT_PID": str(os.getpid())},
            stdout=self._log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )

    def alive(self) -> bool:
        """Whether the process still runs."""
        return self.popen.poll() is None

    def tail(self, lines: int = 5) -> str:
        """The last lines of its log, joined on one line (for an error message)."""
        try:
            text = self.log_path.read_text(errors="replace").strip().splitlines()
        except OSError:
            return ""
        return " | ".join(text[-lines:])

    def check_alive(self) -> None:
        """ProcessError with its exit code and log tail if it has exited."""
        if not self.alive():
            raise ProcessError(
                f"{self.name} exited with code {self.popen.returncode}: {self.tail()}"
            )

    def interrupt(self) -> None:
        """SIGINT once, without waiting (stop() waits); a second SIGINT could cut a
        node's own shutdown short (the recorder closing its bag)."""
        if self.alive() and not self._interrupted:
            self._interrupted = True
            self.popen.send_signal(signal.SIGINT)

    def stop(self, timeout: float = STOP_TIMEOUT_S) -> int:
        """SIGINT, wait; SIGTERM then SIGKILL only if it hangs. Returns the exit code."""
        try:
            if self.alive():
                self.interrupt()
                try:
                    self.popen.wait(timeout)
                except subprocess.TimeoutExpired:
                    self.popen.terminate()
                    try:
                        self.popen.wait(5.0)
                    except subprocess.TimeoutExpired:
                        self.popen.kill()
                        self.popen.wait()
            return self.popen.returncode
        finally:
            self._log.close()


def wait_for(predicate, timeout: float, what: str, processes=(), interval: float = 0.02):
    """Poll predicate until truthy; fail early when one of the processes died."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        for p in processes:
            p.check_alive()
        if time.monotonic() >= deadline:
            raise ProcessError(f"timed out after {timeout:.0f} s waiting for {what}")
        time.sleep(interval)
