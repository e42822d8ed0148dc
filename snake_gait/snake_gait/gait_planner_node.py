"""gait_planner: streams the joint commands of the chosen gait and runs `locomote` goals.

Topics (relative, namespace /snake by default): publishes joint_commands
(sensor_msgs/JointState, position + velocity, at gait.rate_hz) and gait_state
(snake_msgs/GaitState, at most 50 Hz and on every phase change); subscribes
joint_states for closed-loop
phase sequencing. Action locomote (snake_msgs/action/Locomote), service stop
(std_srvs/Trigger). Parameters: DESIGN.md's robot.*, pipe.*, gait.* plus
snake_gait.params (docs/gait_planner.md). Runs on the node clock, so
use_sim_time works.
"""

from __future__ import annotations

import math
import threading

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from snake_common.node_main import run_node
from snake_common.ros_params import current, declare
from std_srvs.srv import Trigger

from snake_common import params as shared
from snake_gait import conversions
from snake_gait.errors import GaitError
from snake_gait.params import ALL_SPECS, NODE_SPECS
from snake_gait.plan import PATTERNS, GaitPlan, build_plan
from snake_gait.sequencer import ABORTED, CANCELED, RUNNING, SUCCEEDED, Sequencer, Sequencing
from snake_msgs.action import Locomote
from snake_msgs.msg import GaitState

NODE_NAME = "gait_planner"
DEFAULT_NAMESPACE = "/snake"
DURATIONS = "gait.phase_durations"
SPECS = shared.ROBOT + shared.PIPE + shared.GAIT + ALL_SPECS
# Changes that only retime the cycle: taken at the next cycle boundary during a goal.
RETIMING = {"gait.speed_scale", "gait.min_phase_s", DURATIONS}
# Changes that do not touch the plan: taken at once.
IMMEDIATE = {spec.name for spec in NODE_SPECS} | {"supply_voltage"}
COMMAND_QOS = QoSProfile(depth=10)
STATE_RATE_HZ = 50.0


class GaitPlannerNode(Node):
    def __init__(self):
        super().__init__(NODE_NAME, namespace=DEFAULT_NAMESPACE)
        self._lock = threading.RLock()
        self._run: Sequencer | None = None
        self._run_pattern = ""
        self._measured: np.ndarray | None = None
        self._hold_latched = False
        self._timer = None
        self._idle = threading.Event()
        self._changed = threading.Event()  # the running goal moved on, or a cancel came
        self._idle.set()
        self._state_key: tuple = ()
        self._state_time = -float("inf")

        self.declare_parameter(
            DURATIONS,
            Parameter.Type.DOUBLE_ARRAY,
            ParameterDescriptor(
                description="phase durations [s] of gait.pattern's cycle; unset or [] = from "
                "the speed limits (each must be at least that)"
            ),
        )
        self._values = declare(self, SPECS, extra_check=self._refusal)
        self._durations = self._read_durations(self._durations_value())
        self.add_on_set_parameters_callback(self._check_durations)
        self.add_post_set_parameters_callback(self._apply)
        self._plan = self._build(self._values, self._values["gait.pattern"], self._durations)
        self._hold = np.clip(
            np.zeros(len(self._plan.joint_names)), self._plan.lower, self._plan.upper
        )

        self._commands = self.create_publisher(JointState, "joint_commands", COMMAND_QOS)
        self._state = self.create_publisher(GaitState, "gait_state", COMMAND_QOS)
        self._tick_group = MutuallyExclusiveCallbackGroup()
        self._actions = ReentrantCallbackGroup()
        self.create_subscription(
            JointState,
            "joint_states",
            self._on_joint_states,
            qos_profile_sensor_data,
            callback_group=self._tick_group,
        )
        self._action = ActionServer(
            self,
            Locomote,
            "locomote",
            self._execute,
            goal_callback=self._on_goal,
            cancel_callback=self._on_cancel,
            callback_group=self._actions,
        )
        self.create_service(Trigger, "stop", self._on_stop, callback_group=self._actions)
        self._start_timer()
        self.get_logger().info(
            f"streaming joint_commands at {self._values['gait.rate_hz']:g} Hz "
            f"({self._plan.pattern}, {self._plan.anchor_curve}, predicted "
            f"{self._plan.predicted_cycle_distance:.4f} m per cycle, anchor fit error "
            f"{self._plan.fit_error * 1e3:.1f} mm, "
            f"{'closed' if self._values['gait.closed_loop'] else 'open'} loop)"
        )

    # parameters -------------------------------------------------------------------
    def _build(self, values: dict, pattern: str, durations) -> GaitPlan:
        chosen = dict(values, **{"gait.pattern": pattern})
        use = durations if pattern == values["gait.pattern"] else None
        return build_plan(chosen, use)

    def _durations_value(self):
        # declared with a type but no value: get_parameter() would raise until it is set
        return self.get_parameter_or(DURATIONS, Parameter(DURATIONS, value=None)).value

    @staticmethod
    def _read_durations(value) -> list[float] | None:
        if value is None or len(value) == 0:
            return None
        return [float(v) for v in value]

    def _refusal(self, proposed: dict) -> str | None:
        """Why a change of declared parameters is refused, or None (see docs/gait_planner.md)."""
        before = getattr(self, "_values", None)
        changed = set() if before is None else {k for k in proposed if proposed[k] != before[k]}
        return self._check(proposed, changed, getattr(self, "_durations", None))

    def _check(self, proposed: dict, changed: set, durations) -> str | None:
        with self._lock:
            running = self._run is not None and self._run.status == RUNNING
            pattern = self._run_pattern if running else proposed["gait.pattern"]
        if running:
            fixed = sorted(changed - RETIMING - IMMEDIATE)
            if fixed:
                return (
                    f"{', '.join(fixed)} cannot change while a locomote goal runs "
                    "(it changes the keyframes or the stream); cancel or stop first"
                )
        if changed and changed <= IMMEDIATE:
            return None
        try:
            self._build(proposed, pattern, durations)
        except (GaitError, shared.ParameterError) as exc:
            return str(exc)
        return None

    def _check_durations(self, params: list[Parameter]) -> SetParametersResult:
        for param in params:
            if param.name != DURATIONS:
                continue
            try:
                durations = self._read_durations(param.value)
                if durations is not None and not all(math.isfinite(d) for d in durations):
                    raise GaitError(f"{DURATIONS}: every duration must be finite")
            except (TypeError, ValueError) as exc:
                return SetParametersResult(successful=False, reason=f"{DURATIONS}: {exc}")
            reason = self._check(self._values, {DURATIONS}, durations)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _apply(self, params: list[Parameter]) -> None:
        """Take accepted changes: a new plan now when idle, at the next cycle during a goal."""
        names = {p.name for p in params}
        with self._lock:
            self._values = current(self, SPECS)
            if DURATIONS in names:
                self._durations = self._read_durations(self._durations_value())
            if self._run is not None:
                self._run.sequencing = self._sequencing()  # tolerances and timeout: at once
            if names <= IMMEDIATE:
                return
            running = self._run is not None and self._run.status == RUNNING
            self._plan = self._build(self._values, self._values["gait.pattern"], self._durations)
            if self._hold.size != len(self._plan.joint_names):
                self._hold = np.zeros(len(self._plan.joint_names))  # a new module count
            self._hold = np.clip(self._hold, self._plan.lower, self._plan.upper)
        if "gait.rate_hz" in names and not running:
            self._start_timer()

    def _start_timer(self) -> None:
        period = 1.0 / float(self._values["gait.rate_hz"])
        if self._timer is None:
            self._timer = self.create_timer(period, self._tick, callback_group=self._tick_group)
            return
        # Retimed, not replaced: this runs in a parameter callback on one executor
        # thread while another may be waiting on the timer, and destroying an entity
        # under a concurrent wait is not safe in rclpy (ros2/rclpy#255).
        self._timer.timer_period_ns = round(period * 1e9)
        self._timer.reset()

    def _sequencing(self) -> Sequencing:
        v = self._values
        return Sequencing(
            closed_loop=bool(v["gait.closed_loop"]),
            tolerance_rad=float(v["gait.phase_tolerance_rad"]),
            tolerance_m=float(v["gait.phase_tolerance_m"]),
            timeout_s=float(v["gait.phase_timeout_s"]),
        )

    # stream -----------------------------------------------------------------------
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_joint_states(self, msg: JointState) -> None:
        with self._lock:
            self._measured = conversions.measured_positions(msg, self._plan.joint_names)
            if not self._hold_latched and self._run is None and np.all(np.isfinite(self._measured)):
                # before the first goal, hold where the robot is
                self._hold = np.clip(self._measured, self._plan.lower, self._plan.upper)

    def _tick(self) -> None:
        now = self._now()
        stamp = self.get_clock().now().to_msg()
        with self._lock:
            run = self._run
            if run is not None:
                step = run.step(now, self._measured)
                q, qd = step.q, step.qd
                if step.started or run.status != RUNNING:
                    self._changed.set()
                if run.status != RUNNING:
                    self._hold, self._run = run.hold.copy(), None  # the goal thread keeps its own
            plan = self._plan if self._run is None else self._run.plan
            if self._run is None:
                q, qd = self._hold, np.zeros_like(self._hold)
                fields = ("", 0, GaitState.PHASE_IDLE, 0.0, (False,) * plan.geometry.module_count)
            else:
                fields = (plan.pattern, step.cycle, step.phase, step.progress, step.anchored)
        q = np.clip(q, plan.lower, plan.upper)  # last guard: never a setpoint outside the limits
        self._commands.publish(conversions.joint_command(plan.joint_names, q, qd, stamp))
        # gait_state at most STATE_RATE_HZ, and at once when the phase or cycle changes
        key = (*fields[:3], plan.anchor_curve)
        period = 1.0 / STATE_RATE_HZ
        if key != self._state_key or not 0.0 <= now - self._state_time < period:
            self._state_key, self._state_time = key, now
            pattern, cycle, phase, progress, anchored = fields
            self._state.publish(
                conversions.gait_state(
                    stamp,
                    pattern,
                    plan.anchor_curve,
                    cycle,
                    phase,
                    len(plan.phases),
                    progress,
                    anchored,
                    plan.predicted_cycle_distance,
                )
            )

    # action and service ----------------------------------------------------------------
    def _on_goal(self, goal: Locomote.Goal) -> GoalResponse:
        with self._lock:
            busy = self._run is not None and self._run.status == RUNNING
        if busy:
            self.get_logger().warn("locomote goal rejected: a goal is already running")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _execute(self, goal_handle) -> Locomote.Result:
        self._idle.clear()
        try:
            return self._execute_goal(goal_handle)
        finally:
            self._idle.set()

    def _execute_goal(self, goal_handle) -> Locomote.Result:
        goal = goal_handle.request
        pattern = goal.pattern or self._values["gait.pattern"]
        with self._lock:
            try:
                if pattern not in PATTERNS:
                    raise GaitError(f"pattern {goal.pattern!r} is not one of {', '.join(PATTERNS)}")
                if goal.cycles < 1:
                    raise GaitError("cycles must be at least 1")
                plan = self._build(self._values, pattern, self._durations)
            except (GaitError, shared.ParameterError) as exc:
                goal_handle.abort()
                self.get_logger().error(f"locomote refused: {exc}")
                return conversions.result(False, f"refused: {exc}", 0, 0.0)
            self._run_pattern = pattern
            self._run = Sequencer(
                plan,
                goal.cycles,
                self._hold,
                self._now(),
                self._sequencing(),
                plan_for_next_cycle=lambda: self._build(self._values, pattern, self._durations),
            )
            run = self._run
            self._hold_latched = True
        self.get_logger().info(f"locomote: {goal.cycles} cycle(s) of {pattern}")
        reported = None
        while self.context.ok():
            with self._lock:
                if goal_handle.is_cancel_requested:
                    run.cancel("canceled by the client")
                status, where = run.status, (run.cycle, run.phase, run.distance)
            if where[0] > 0 and where != reported:
                reported = where
                goal_handle.publish_feedback(conversions.feedback(*where))
            if status != RUNNING:
                break
            self._changed.wait(0.5)
            self._changed.clear()
        if run.status == RUNNING:
            run.cancel("gait_planner shut down", status=ABORTED)
        result = conversions.result(
            run.status == SUCCEEDED, run.message, run.cycles_completed, run.distance
        )
        if not self.context.ok():
            return result  # shut down under us: no goal status can be sent any more
        if run.status == SUCCEEDED:
            goal_handle.succeed()
        elif run.status == CANCELED:
            goal_handle.canceled()
        else:
            goal_handle.abort()
        level = self.get_logger().info if run.status == SUCCEEDED else self.get_logger().warn
        level(f"locomote {run.status}: {result.message}")
        return result

    def end_goals(self, timeout: float = 2.0) -> None:
        """Abort a running goal and wait for its callback to report it (before shutdown)."""
        with self._lock:
            if self._run is not None:
                self._run.cancel("gait_planner shut down", status=ABORTED)
        self._changed.set()
        self._idle.wait(timeout)

    def _on_cancel(self, _goal_handle) -> CancelResponse:
        self._changed.set()
        return CancelResponse.ACCEPT

    def _on_stop(self, _request, response: Trigger.Response) -> Trigger.Response:
        with self._lock:
            run = self._run
            if run is not None and run.status == RUNNING:
                run.cancel("stopped by the stop service", status=ABORTED)
                run.step(self._now(), self._measured)
                self._hold = run.hold.copy()
                self._changed.set()
                response.message = "stopped; holding the last commanded pose"
            else:
                response.message = "idle; holding the current pose"
            self._hold_latched = True
        response.success = True
        return response

    def destroy_node(self) -> None:
        with self._lock:
            if self._run is not None:
                self._run.cancel("gait_planner shut down", status=ABORTED)
        super().destroy_node()


def main(args=None) -> None:
    # The goal still running at Ctrl-C is reported as aborted before the context goes.
    run_node(
        NODE_NAME,
        GaitPlannerNode,
        args,
        startup_errors=(GaitError,),
        # A goal's execute loop holds one thread for the whole goal; the tick, /clock,
        # joint_states and the action plumbing need threads of their own whatever the
        # CPU count (the default pool is os.cpu_count(): 1 on a one-core robot PC).
        executor_factory=lambda: MultiThreadedExecutor(num_threads=4),
        close=lambda node: node.end_goals(),
    )


if __name__ == "__main__":
    main()
