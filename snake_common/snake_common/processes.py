"""Node processes: start one with its output in a log file, wait on conditions, stop it.

No rclpy here: this is process plumbing, shared by the test and benchmark graph
(snake_common.graph) and the experiment runner (snake_analysis.runner).

- NodeProcess: one executable as its own process. It gets SNAKE_PARENT_PID (the
  node stops by itself should its starter die: snake_common.node_main), stops
  like Ctrl-C (SIGINT once, then SIGTERM and SIGKILL only if it hangs), and
  judges its own exit (assert_clean_exit).
- wait_until(): poll a condition with a timeout (never a bare sleep), failing
  early with the log tail when one of the given processes died.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import tempfile
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

# Long enough for the recorder to close a large bag as it exits.
STOP_TIMEOUT_S = 20.0
# After SIGTERM, how long a hung process gets before SIGKILL.
TERMINATE_TIMEOUT_S = 5.0


class ProcessError(RuntimeError):
    """A process could not start, died early or did not stop cleanly, or a wait timed out."""


def wait_until(
    predicate: Callable[[], Any],
    timeout: float,
    message: str | Callable[[], str] = "condition",
    interval: float = 0.01,
    processes: Iterable[NodeProcess] = (),
) -> Any:
    """Poll predicate until it returns something truthy; return that value.

    ProcessError when timeout seconds pass first, or as soon as one of processes
    has exited (its exit code and last log lines in the message).
    """
    deadline = time.monotonic() + timeout
    watched = tuple(processes)
    while True:
        value = predicate()
        if value:
            return value
        for process in watched:
            process.check_running()
        if time.monotonic() >= deadline:
            text = message() if callable(message) else message
            raise ProcessError(f"timed out after {timeout:.1f} s waiting for {text}")
        time.sleep(interval)


class NodeProcess:
    """One executable running as its own process, stdout and stderr in a log file.

    executable is looked up on env's PATH. log=None writes a temporary file
    (kept after the process ends, for a failing test's report). new_session=True
    puts the process in its own session, so a Ctrl-C in the terminal reaches
    only its starter, which then stops it in its own order (the experiment runner).
    """

    def __init__(
        self,
        executable: str,
        args: Sequence[str],
        env: Mapping[str, str],
        label: str | None = None,
        log: Path | None = None,
        new_session: bool = False,
    ):
        path = shutil.which(executable, path=env.get("PATH"))
        if path is None:
            raise ProcessError(f"{executable!r} is not on PATH; source ros2_ws/setup.sh")
        self.label = label or executable
        self.argv = [path, *args]
        if log is None:
            self._log = tempfile.NamedTemporaryFile(  # noqa: SIM115 - closed in stop()
                prefix=f"{Path(self.label).name}-", suffix=".log", delete=False
            )
            self.log_path = Path(self._log.name)
        else:
            log.parent.mkdir(parents=True, exist_ok=True)
            self.log_path = log
            self._log = open(log, "wb")  # noqa: SIM115 - closed in stop()
        full_env = {
            "PYTHONUNBUFFERED": "1",
            # Log lines reach the file as they happen, so wait_for_output can see them.
            "RCUTILS_LOGGING_BUFFERED_STREAM": "0",
            **env,
            # A node outliving its starter (a killed test run or runner) stops by itself;
            # always this process, not one named in an inherited environment.
            "SNAKE_PARENT_PID": str(os.getpid()),
        }
        self._interrupted = False
        self._hung: float | None = None  # the stop timeout it overran, if it did
        self.expected_exit: int | None = 0
        try:
            self.popen = subprocess.Popen(
                self.argv,
                stdin=subprocess.DEVNULL,
                stdout=self._log,
                stderr=subprocess.STDOUT,
                env=full_env,
                start_new_session=new_session,
            )
        except BaseException:
            self._log.close()
            raise

    @property
    def pid(self) -> int:
        """The child process id."""
        return self.popen.pid

    def running(self) -> bool:
        """Whether the process has not exited yet."""
        return self.popen.poll() is None

    def output(self) -> str:
        """The whole log so far ('' when it cannot be read)."""
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def tail(self, lines: int = 5) -> str:
        """The last lines of the log on one line, for an error message."""
        return " | ".join(self.output().strip().splitlines()[-lines:])

    def check_running(self) -> None:
        """ProcessError with the exit code and the log's tail if the process has exited."""
        if not self.running():
            raise ProcessError(
                f"{self.label} exited with code {self.popen.returncode}: {self.tail()}"
            )

    def wait_for_output(self, pattern: str, timeout: float = 10.0) -> re.Match:
        """The first match of pattern in the log; ProcessError if the process exits first."""
        regex = re.compile(pattern)

        def found():
            match = regex.search(self.output())
            if match is None and not self.running():
                raise ProcessError(
                    f"{self.label} exited with {self.popen.returncode} before printing "
                    f"{pattern!r}:\n{self.output()}"
                )
            return match

        return wait_until(found, timeout, lambda: f"{self.label} to print {pattern!r}")

    def send_signal(self, sig: int) -> None:
        """Signal the process if it still runs; SIGINT is sent at most once (interrupt)."""
        if sig == signal.SIGINT:
            self.interrupt()
        elif self.running():
            self.popen.send_signal(sig)

    def interrupt(self) -> None:
        """SIGINT once, without waiting (stop() waits): a second SIGINT could cut a
        node's own shutdown short (the recorder closing its bag)."""
        if self.running() and not self._interrupted:
            self._interrupted = True
            self.popen.send_signal(signal.SIGINT)

    def stop(self, timeout: float = STOP_TIMEOUT_S, sig: int = signal.SIGINT) -> int:
        """Stop like Ctrl-C does (sig) and wait; SIGTERM, then SIGKILL, only if it
        hangs past timeout (assert_clean_exit then says so). Returns the exit code."""
        try:
            if self.running():
                self.send_signal(sig)
                try:
                    self.popen.wait(timeout)
                except subprocess.TimeoutExpired:
                    self._hung = timeout
                    self.popen.terminate()
                    try:
                        self.popen.wait(TERMINATE_TIMEOUT_S)
                    except subprocess.TimeoutExpired:
                        self.popen.kill()
                        self.popen.wait()
            return self.popen.wait()
        finally:
            self._log.close()

    def assert_clean_exit(self) -> None:
        """ProcessError unless the process stopped in time with expected_exit
        (None: any code) and printed no traceback or lost callback exception."""
        code = self.popen.returncode
        text = self.output()
        if self._hung is not None:
            raise ProcessError(
                f"{self.label} did not exit within {self._hung} s of being stopped "
                f"(exit {code} after SIGTERM/SIGKILL):\n{text}"
            )
        if self.expected_exit is not None and code != self.expected_exit:
            raise ProcessError(
                f"{self.label} exited with {code}, expected {self.expected_exit}:\n{text}"
            )
        if "Traceback (most recent call last)" in text:
            raise ProcessError(f"{self.label} printed a traceback:\n{text}")
        if "exception was never retrieved" in text:  # rclpy's word for a lost callback error
            raise ProcessError(f"{self.label} printed a callback's lost exception:\n{text}")
