"""The runner's rclpy side: drives /snake/locomote, watches gait_state, checks the recorder.

One ExperimentClient per condition, on its own rclpy context (so two conditions
can run in one process on two ROS domains), spun in a background thread. The
runner process keeps Python's own SIGINT handling (KeyboardInterrupt), so a
Ctrl-C reaches the runner's try/finally, not rclpy's shutdown.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Iterable

from action_msgs.msg import GoalStatus
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from snake_common.processes import ProcessError, wait_until
from snake_common.spin_thread import SpunNode
from snake_common.stamps import seconds
from std_srvs.srv import Trigger

from snake_analysis.conversions import parameter_msgs
from snake_msgs.action import Locomote
from snake_msgs.msg import GaitState


class Aborted(Exception):
    """The run was asked to stop (Ctrl-C or another condition failed)."""


class GoalFailed(ProcessError):
    """gait_planner rejected or aborted the locomote goal (its message says why)."""


class _Stopped(Exception):
    """stop_when said the experiment has what it needs."""


def _until(done, timeout, what, abort=None, check=None, stop_when=None) -> None:
    """Poll done(): Aborted once abort is set, whatever check() raises (a node died),
    _Stopped once stop_when() says so, ProcessError after timeout seconds."""

    def finished() -> bool:
        if done():
            return True
        if abort is not None and abort.is_set():
            raise Aborted(what)
        if check is not None:
            check()
        if stop_when is not None and stop_when():
            raise _Stopped(what)
        return False

    wait_until(finished, timeout, what, interval=0.02)


class ExperimentClient:
    def __init__(self, domain_id: int, namespace: str = "/snake", name: str = "snake_experiment"):
        # No rosout: two clients in one process would register the same logger name.
        # Entities and action requests go through the SpunNode, which pauses its spin.
        self.spun = SpunNode(
            name, namespace, domain_id, enable_rosout=False, thread_name="experiment-spin"
        )
        self.node = self.spun.node
        self.namespace = namespace.rstrip("/")
        self.gait: GaitState | None = None
        self._gait_lock = threading.Lock()
        # How many joint_commands have been heard: the runner waits for them to cease
        # once it has held the sim at a run's end (runner.Graph.run).
        self.commands_heard = 0
        self._watching: tuple = ()  # the run-end subscriptions, while watch_end() holds
        self.action = self.spun.action_client(Locomote, "locomote")
        self.commands = None  # created by run_profile only: the sim locks to commanders
        self._clients: dict[str, object] = {}  # service name -> client, made on first call
        self.after_accept: Callable[[], None] | None = None  # see goal_accepted

    def watch_end(self) -> None:
        """Subscribe to gait_state and joint_commands, which the runner reads only at a
        run's end (runner._settle, runner._quiet). Not during the run: both come every
        step, and a reader costs the gait's publish and this process a wake-up each."""
        if self._watching:
            return
        with self._gait_lock:
            self.gait = None
        self.commands_heard = 0
        self._watching = (
            self.spun.subscription(GaitState, "gait_state", self._on_gait, 10),
            self.spun.subscription(
                JointState, "joint_commands", self._on_command, qos_profile_sensor_data, raw=True
            ),
        )

    def unwatch_end(self) -> None:
        """Drop watch_end's subscriptions."""
        watching, self._watching = self._watching, ()
        if watching:
            self.spun.destroy(*watching)

    def _on_gait(self, msg: GaitState) -> None:
        with self._gait_lock:
            self.gait = msg

    def _on_command(self, _raw: bytes) -> None:
        self.commands_heard += 1

    def latest_gait(self) -> GaitState | None:
        with self._gait_lock:
            return self.gait

    def topic(self, name: str) -> str:
        return name if name.startswith("/") else f"{self.namespace}/{name}"

    def recorder_subscribed(self, topics: Iterable[str], recorder: str = "recorder") -> list[str]:
        """The topics that the recorder node does not subscribe to yet."""
        missing = []
        for t in topics:
            infos = self.node.get_subscriptions_info_by_topic(self.topic(t))
            if not any(i.node_name == recorder for i in infos):
                missing.append(t)
        return missing

    def node_names(self) -> list[tuple[str, str]]:
        """(name, namespace) of every node discovered on the client's domain."""
        return self.node.get_node_names_and_namespaces()

    def publishers_of(self, topic: str) -> int:
        return len(self.node.get_publishers_info_by_topic(self.topic(topic)))

    def locomote(
        self,
        pattern: str,
        cycles: int,
        timeout: float,
        abort: threading.Event,
        on_feedback: Callable[[object], None] | None = None,
        check: Callable[[], None] | None = None,
        stop_when: Callable[[], bool] | None = None,
    ):
        """Run cycles through the action; returns its result. Cancels on abort.

        With stop_when, the goal is cancelled as soon as it returns True (then the
        result is None): an experiment that needs only part of a cycle.
        """
        if not self.action.wait_for_server(timeout_sec=30.0):
            raise ProcessError("the /snake/locomote action server did not appear within 30 s")
        goal = Locomote.Goal(pattern=pattern, cycles=cycles)

        def feedback(msg):
            if on_feedback is not None:
                on_feedback(msg.feedback)

        send = self.spun.send_goal(self.action, goal, feedback)
        handle = self._wait(send, 30.0, "the goal to be accepted", abort, check)
        if not handle.accepted:
            raise GoalFailed("gait_planner rejected the locomote goal")
        self.goal_accepted()
        result_future = self.spun.get_result(handle)
        try:
            result = self._wait(
                result_future, timeout, f"{cycles} gait cycles", abort, check, stop_when
            )
        except BaseException as exc:
            self.spun.cancel_goal(handle)
            with contextlib.suppress(ProcessError):  # the goal's end is gait_planner's to report
                wait_until(result_future.done, 5.0, "the cancelled goal's result", interval=0.02)
            if isinstance(exc, _Stopped):
                return None
            raise

        if result.status != GoalStatus.STATUS_SUCCEEDED or not result.result.success:
            raise ProcessError(
                f"locomote did not succeed: {result.result.message or result.status}"
            )
        return result.result

    def goal_accepted(self) -> None:
        """Run (once) what waits for the goal: a held sim's release (runner.Graph)."""
        hook, self.after_accept = self.after_accept, None
        if hook is not None:
            hook()

    def _wait(self, future, timeout, what, abort: threading.Event | None = None, check=None,
              stop_when=None):  # fmt: skip
        """future's result once it is done (see _until for the ways out)."""
        _until(future.done, timeout, what, abort, check, stop_when)
        return future.result()

    def command_publisher(self):
        """The runner's own joint_commands publisher (only when it is the commander)."""
        if self.commands is None:
            qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
            self.commands = self.spun.publisher(JointState, "joint_commands", qos)
        return self.commands

    def run_profile(
        self,
        position: Callable[[float], float],
        duration: float,
        joint_names: list[str],
        joint: str,
        abort: threading.Event,
        check: Callable[[], None] | None = None,
        timeout: float = 600.0,
    ) -> None:
        """Command one joint along position(t) (t: sim seconds from the first /clock).

        Every other joint is held at 0. The command is published once per /clock
        tick, stamped with that tick, which is what the fast-mode sim waits for
        before it steps (lockstep).
        """
        index = joint_names.index(joint)
        commands = self.command_publisher()
        state = {"t0": None}
        done = threading.Event()

        def on_clock(msg: Clock) -> None:
            t = seconds(msg.clock)
            if state["t0"] is None:
                state["t0"] = t
            s = t - state["t0"]
            dt = 1e-3
            pos = [0.0] * len(joint_names)
            vel = [0.0] * len(joint_names)
            pos[index] = position(s)
            vel[index] = (position(s + dt) - position(max(s - dt, 0.0))) / (
                s + dt - max(s - dt, 0.0)
            )
            cmd = JointState(name=list(joint_names), position=pos, velocity=vel)
            cmd.header.stamp = msg.clock
            commands.publish(cmd)
            if s > duration:
                done.set()

        sub = self.spun.subscription(Clock, "/clock", on_clock, qos_profile_sensor_data)
        try:
            _until(done.is_set, timeout, f"the friction profile of {joint}", abort, check)
        finally:
            # Without a joint_commands publisher the fast-mode sim steps freely again,
            # instead of waiting sim.lock_timeout per step for commands that stopped.
            self.spun.destroy(sub, self.commands)
            self.commands = None

    def call(self, srv_type, name: str, request, timeout: float = 30.0):
        """One service request; its response, or ProcessError when the service is not
        there or does not answer within timeout."""
        client = self._clients.get(name)
        if client is None:
            client = self._clients[name] = self.spun.client(srv_type, self.topic(name))
        if not client.wait_for_service(timeout_sec=timeout):
            raise ProcessError(
                f"the service {self.topic(name)} did not appear within {timeout:g} s"
            )
        return self._wait(self.spun.request(client, request), timeout,
                          f"an answer from {self.topic(name)}")  # fmt: skip

    def trigger(self, name: str, timeout: float = 30.0) -> str:
        """Call a std_srvs/Trigger service; its message, or ProcessError with its refusal."""
        response = self.call(Trigger, name, Trigger.Request(), timeout)
        if not response.success:
            raise ProcessError(f"{self.topic(name)} refused: {response.message}")
        return response.message

    def set_parameters(self, node: str, values: dict, timeout: float = 30.0) -> None:
        """Set a node's parameters (all or none: SetParametersAtomically)."""
        if not values:
            return
        request = SetParametersAtomically.Request(parameters=parameter_msgs(values))
        response = self.call(SetParametersAtomically, f"{node}/set_parameters_atomically",
                             request, timeout)  # fmt: skip
        if not response.result.successful:
            raise ProcessError(
                f"{node} refused {', '.join(sorted(values))}: {response.result.reason}"
            )

    def close(self) -> None:
        self.spun.close()
