"""The harness every integration test uses: real node processes over real DDS.

- claim_domain_id(): a ROS_DOMAIN_ID no other test session on this machine holds
  (an flock'ed file per id, released when the process exits).
- Graph: starts node executables as their own processes, owns an rclpy node on
  a fresh context in the test process, and waits on topics, messages and
  services with timeouts. Every process is stopped with SIGINT at the end and
  must exit with code 0, with no traceback and no exception rclpy reports as
  never retrieved.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

from snake_common.domains import claim_domain_id, release_domain_id
from snake_common.node_args import format_param, ros_arguments
from snake_common.spin_thread import SpinThread

__all__ = [
    "Graph",
    "HarnessError",
    "NodeProcess",
    "claim_domain_id",
    "format_param",
    "release_domain_id",
    "ros_arguments",
    "wait_until",
]


class HarnessError(AssertionError):
    """A wait timed out or a process misbehaved; the message says which."""


def wait_until(
    predicate: Callable[[], Any],
    timeout: float,
    message: str | Callable[[], str] = "condition",
    interval: float = 0.01,
) -> Any:
    """Poll predicate until it returns something truthy; return that value."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() >= deadline:
            text = message() if callable(message) else message
            raise HarnessError(f"timed out after {timeout:.1f} s waiting for {text}")
        time.sleep(interval)


class NodeProcess:
    """One executable running as its own process, output captured to a file."""

    def __init__(self, argv: list[str], env: Mapping[str, str], label: str):
        self.label = label
        self.argv = argv
        self._log = tempfile.NamedTemporaryFile(  # noqa: SIM115 - lives with the process
            prefix=f"{label}-", suffix=".log", delete=False
        )
        self.log_path = Path(self._log.name)
        self.popen = subprocess.Popen(
            argv,
            stdin=subprocess.DEVNULL,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            env=dict(env),
        )
        self.expected_exit: int | None = 0

    @property
    def pid(self) -> int:
        return self.popen.pid

    def running(self) -> bool:
        return self.popen.poll() is None

    def output(self) -> str:
        return self.log_path.read_text(errors="replace")

    def wait_for_output(self, pattern: str, timeout: float = 10.0) -> re.Match:
        regex = re.compile(pattern)

        def found():
            match = regex.search(self.output())
            if match is None and not self.running():
                raise HarnessError(
                    f"{self.label} exited with {self.popen.returncode} before printing "
                    f"{pattern!r}:\n{self.output()}"
                )
            return match

        return wait_until(found, timeout, lambda: f"{self.label} to print {pattern!r}")

    def send_signal(self, sig: int) -> None:
        if self.running():
            self.popen.send_signal(sig)

    def stop(self, timeout: float = 15.0, sig: int = signal.SIGINT) -> int:
        """Stop like Ctrl-C does and return the exit code (killing if it hangs)."""
        self.send_signal(sig)
        try:
            code = self.popen.wait(timeout)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            self.popen.wait()
            raise HarnessError(
                f"{self.label} did not exit within {timeout} s of signal {sig}:\n{self.output()}"
            ) from None
        self._log.close()
        return code

    def assert_clean_exit(self) -> None:
        code = self.popen.returncode
        text = self.output()
        if self.expected_exit is not None and code != self.expected_exit:
            raise HarnessError(f"{self.label} exited with {code}, expected 0:\n{text}")
        if "Traceback (most recent call last)" in text:
            raise HarnessError(f"{self.label} printed a traceback:\n{text}")
        if "exception was never retrieved" in text:  # rclpy's word for a lost callback error
            raise HarnessError(f"{self.label} printed a callback's lost exception:\n{text}")


class Graph:
    """Node processes plus an in-test rclpy node, all on this session's domain."""

    def __init__(self, node_name: str = "test_probe"):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self._rclpy = rclpy
        self.processes: list[NodeProcess] = []
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(node_name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._spin = SpinThread(self.executor, self.context, name="graph-spin").start()
        self._subscriptions: list[Any] = []

    # entities ------------------------------------------------------------------
    # Created and destroyed only while the spin thread is paused (snake_common.spin_thread).
    def paused(self):
        return self._spin.paused()

    def publisher(self, msg_type: Any, topic: str, qos: Any = 10) -> Any:
        with self.paused():
            return self.node.create_publisher(msg_type, topic, qos)

    def subscription(self, msg_type: Any, topic: str, callback: Callable, qos: Any = 10, **kw):
        with self.paused():
            return self.node.create_subscription(msg_type, topic, callback, qos, **kw)

    def action_client(self, action_type: Any, name: str) -> Any:
        from rclpy.action import ActionClient

        with self.paused():
            return ActionClient(self.node, action_type, name)

    def destroy(self, *entities: Any) -> None:
        """Destroy publishers, subscriptions, clients or action clients of the probe node."""
        from rclpy.action import ActionClient
        from rclpy.client import Client
        from rclpy.publisher import Publisher
        from rclpy.subscription import Subscription

        # node.destroy_* also drops the entity from the lists the executor waits on.
        how = {Publisher: self.node.destroy_publisher, Subscription: self.node.destroy_subscription,
               Client: self.node.destroy_client, ActionClient: ActionClient.destroy}  # fmt: skip
        with self.paused():
            for entity in entities:
                next(f for t, f in how.items() if isinstance(entity, t))(entity)

    # processes -----------------------------------------------------------------
    def start(
        self,
        executable: str,
        *args: str,
        params: Mapping[str, Any] | None = None,
        ros_args: Iterable[str] = (),
        name: str | None = None,
        namespace: str | None = None,
        env: Mapping[str, str] | None = None,
        ros: bool = True,
    ) -> NodeProcess:
        """Start an executable found on PATH; ros=False passes no --ros-args."""
        path = shutil.which(executable)
        if path is None:
            raise HarnessError(f"{executable!r} is not on PATH; source ros2_ws/setup.sh")
        argv = [path, *args]
        if ros:
            argv += ros_arguments(params, ros_args, name, namespace)
        full_env = dict(os.environ)
        full_env.update(env or {})
        full_env.setdefault("PYTHONUNBUFFERED", "1")
        # A node outliving a killed test run stops by itself (snake_common.node_main).
        full_env.setdefault("SNAKE_PARENT_PID", str(os.getpid()))
        # Log lines reach the file as they happen, so wait_for_output can see them.
        full_env.setdefault("RCUTILS_LOGGING_BUFFERED_STREAM", "0")
        process = NodeProcess(argv, full_env, label=name or executable)
        self.processes.append(process)
        return process

    def output(self) -> str:
        return "\n".join(
            f"----- {p.label} (pid {p.pid}, exit {p.popen.poll()}) -----\n{p.output()}"
            for p in self.processes
        )

    # graph waits ---------------------------------------------------------------
    def wait_for_topic(self, topic: str, timeout: float = 10.0, publishers: int = 1) -> None:
        wait_until(
            lambda: self.node.count_publishers(topic) >= publishers,
            timeout,
            f"{publishers} publisher(s) on {topic}",
        )

    def subscribe(self, topic: str, msg_type: Any, qos: Any = 10, raw: bool = False) -> list:
        """Subscribe and return the list the messages are appended to."""
        received: list = []
        lock = threading.Lock()

        def store(msg):
            with lock:
                received.append(msg)

        sub = self.subscription(msg_type, topic, store, qos, raw=raw)
        self._subscriptions.append(sub)
        return received

    def wait_for_message(
        self,
        topic: str,
        msg_type: Any,
        predicate: Callable[[Any], bool] | None = None,
        timeout: float = 10.0,
        qos: Any = 10,
    ) -> Any:
        received = self.subscribe(topic, msg_type, qos)
        test = predicate or (lambda _msg: True)

        def match():
            for msg in list(received):
                if test(msg):
                    return (msg,)
            return None

        try:
            return wait_until(match, timeout, f"a matching message on {topic}")[0]
        finally:
            self.unsubscribe(received)

    def collect(
        self, topic: str, msg_type: Any, count: int, timeout: float = 10.0, qos: Any = 10
    ) -> list:
        received = self.subscribe(topic, msg_type, qos)
        try:
            wait_until(
                lambda: len(received) >= count,
                timeout,
                lambda: f"{count} messages on {topic} (got {len(received)})",
            )
            return list(received[:count])
        finally:
            self.unsubscribe(received)

    def unsubscribe(self, received: list) -> None:
        for sub in list(self._subscriptions):
            callback_list = getattr(sub.callback, "__closure__", None) or ()
            if any(cell.cell_contents is received for cell in callback_list):
                self._subscriptions.remove(sub)
                self.destroy(sub)

    def wait_for_service(self, name: str, srv_type: Any, timeout: float = 10.0) -> Any:
        with self.paused():
            client = self.node.create_client(srv_type, name)
        if not client.wait_for_service(timeout_sec=timeout):
            self.destroy(client)
            raise HarnessError(f"timed out after {timeout:.1f} s waiting for service {name}")
        return client

    def call(self, name: str, srv_type: Any, request: Any = None, timeout: float = 10.0) -> Any:
        client = self.wait_for_service(name, srv_type, timeout)
        try:
            future = client.call_async(request if request is not None else srv_type.Request())
            wait_until(future.done, timeout, f"a response from {name}")
            return future.result()
        finally:
            self.destroy(client)

    # teardown ------------------------------------------------------------------
    def stop_all(self) -> list[str]:
        """SIGINT every process still running; return the problems found."""
        problems = []
        for process in reversed(self.processes):
            try:
                if process.running():
                    process.stop()
                else:
                    process.popen.wait()
                process.assert_clean_exit()
            except HarnessError as exc:
                problems.append(str(exc))
        return problems

    def shutdown(self) -> None:
        try:
            self._spin.stop()
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
        finally:
            if self.context.ok():
                self._rclpy.shutdown(context=self.context)
