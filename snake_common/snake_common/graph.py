"""Node processes over real DDS and a probe node to watch them: the integration tests'
harness (tests/harness.py) and the benchmarks' graph.

Graph starts node executables as their own processes (snake_common.processes.
NodeProcess, which the experiment runner uses too), owns an rclpy node on a fresh
context in this process (a SpunNode), and waits on topics, messages and services
with timeouts (processes.wait_until). Every process is stopped with SIGINT at the
end and must exit with code 0 and no traceback.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from snake_common.node_args import ros_arguments
from snake_common.processes import NodeProcess, ProcessError, wait_until
from snake_common.spin_thread import SpunNode

__all__ = ["Graph", "NodeProcess", "ProcessError", "wait_until"]


class Graph(SpunNode):
    """Node processes plus an in-test rclpy node, all on this session's domain.

    The probe node's entities change, and its action requests go out, only
    through SpunNode's methods, which pause its spin thread (rclpy#255/#1123).
    """

    def __init__(self, node_name: str = "test_probe"):
        super().__init__(node_name, thread_name="graph-spin")
        self.processes: list[NodeProcess] = []
        self._subscriptions: list[Any] = []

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
        argv = list(args)
        if ros:
            argv += ros_arguments(params, ros_args, name, namespace)
        process = NodeProcess(executable, argv, {**os.environ, **(env or {})}, label=name)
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
        client = self.client(srv_type, name)
        if not client.wait_for_service(timeout_sec=timeout):
            self.destroy(client)
            raise ProcessError(f"timed out after {timeout:.1f} s waiting for service {name}")
        return client

    def call(self, name: str, srv_type: Any, request: Any = None, timeout: float = 10.0) -> Any:
        client = self.wait_for_service(name, srv_type, timeout)
        try:
            future = self.request(client, request if request is not None else srv_type.Request())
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
                process.stop()
                process.assert_clean_exit()
            except ProcessError as exc:
                problems.append(str(exc))
        return problems

    def shutdown(self) -> None:
        self.close()

    def finish(self) -> None:
        """The one teardown: stop_all, then shutdown; ProcessError with every problem found."""
        try:
            problems = self.stop_all()
        finally:
            self.shutdown()
        if problems:
            raise ProcessError("\n\n".join(problems))
