"""Node processes of an experiment: start with the same parameters, stop with SIGINT.

No rclpy here: this is process plumbing. Each node runs in its own session so a
Ctrl-C in the terminal reaches only the runner, which then stops the nodes in
its own order (gait first, recorder last) and waits for the recorder to close
its bag.
"""

from __future__ import annotations

import fcntl
import math
import os
import shutil
import signal
import subprocess
import tempfile
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

DOMAIN_LOCK_DIR = Path(tempfile.gettempdir()) / "snake-ros-domains"  # shared with tests/harness
DOMAIN_IDS = range(1, 102)
STOP_TIMEOUT_S = 20.0
_held: dict[int, Any] = {}


class ProcessError(RuntimeError):
    """A node could not be started, died early, or did not stop cleanly."""


def claim_domain_id() -> int:
    """A ROS_DOMAIN_ID no other snake session on this machine holds (flock'ed file)."""
    DOMAIN_LOCK_DIR.mkdir(parents=True, exist_ok=True)
    ids = list(DOMAIN_IDS)
    start = (os.getpid() * 7) % len(ids)
    for domain in ids[start:] + ids[:start]:
        if domain in _held:
            continue
        handle = open(DOMAIN_LOCK_DIR / f"{domain}.lock", "w")  # noqa: SIM115 - held open
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        handle.write(str(os.getpid()))
        handle.flush()
        _held[domain] = handle
        return domain
    raise ProcessError("no free ROS_DOMAIN_ID among 1-101")


def release_domain_id(domain: int) -> None:
    handle = _held.pop(domain, None)
    if handle is not None:
        handle.close()


def param_value(value: Any) -> str:
    """A value in the YAML form `-p name:=value` parses back to the same type."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return ".nan"
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(param_value(v) for v in value) + "]"
    if isinstance(value, str):
        return "''" if value == "" else value
    return str(value)


def ros_args(params: Mapping[str, Any], namespace: str, remaps: Iterable[str] = ()) -> list[str]:
    args = ["--ros-args", "-r", f"__ns:={namespace}"]
    for r in remaps:
        args += ["-r", r]
    for name, value in params.items():
        args += ["-p", f"{name}:={param_value(value)}"]
    return args


class NodeProcess:
    def __init__(self, executable: str, args: list[str], env: Mapping[str, str], log: Path):
        path = shutil.which(executable, path=env.get("PATH"))
        if path is None:
            raise ProcessError(f"{executable} is not on PATH (source ros2_ws/setup.sh)")
        self.name = executable
        self.log_path = log
        log.parent.mkdir(parents=True, exist_ok=True)
        self._log = open(log, "wb")  # noqa: SIM115 - closed in stop()
        self.popen = subprocess.Popen(
            [path, *args],
            env=dict(env),
            stdout=self._log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )

    def alive(self) -> bool:
        return self.popen.poll() is None

    def tail(self, lines: int = 5) -> str:
        try:
            text = self.log_path.read_text(errors="replace").strip().splitlines()
        except OSError:
            return ""
        return " | ".join(text[-lines:])

    def check_alive(self) -> None:
        if not self.alive():
            raise ProcessError(
                f"{self.name} exited with code {self.popen.returncode}: {self.tail()}"
            )

    def stop(self, timeout: float = STOP_TIMEOUT_S) -> int:
        """SIGINT, wait; SIGTERM then SIGKILL only if it hangs. Returns the exit code."""
        try:
            if self.alive():
                self.popen.send_signal(signal.SIGINT)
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
