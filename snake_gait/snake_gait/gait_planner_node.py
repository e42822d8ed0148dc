"""gait_planner: streams the joint commands of the chosen gait and runs `locomote` goals.

Topics (relative, namespace /snake by default): publishes joint_commands
(sensor_msgs/JointState, position + velocity, at gait.rate_hz) and gait_state
(snake_msgs/GaitState, at most 50 Hz and on every phase change); subscribes
joint_states for closed-loop phase sequencing, and body_state and head_range for
the measured travel a goal reports. Action locomote (snake_msgs/action/Locomote),
services stop and ~/reset (std_srvs/Trigger). Parameters: docs/design.md's robot.*, pipe.*, gait.* plus
snake_gait.params (docs/gait_planner.md). Runs on the node clock, so
use_sim_time works; on sim time the stream ticks in a /clock callback, on the
grid a timer would give (snake_gait.ticks), one executor wake-up per step-locked
step instead of two.

One thread: a single-threaded executor runs every callback, and a goal's
execute callback is a coroutine that waits for the tick instead of holding a
thread (why not rclpy's MultiThreadedExecutor: docs/gait_planner.md, "Threads").
"""

from __future__ import annotations

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.task import Future
from rclpy.time import Time
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, Range
from snake_common.node_main import run_node
from snake_common.rclpy_private import drop_clock_subscription, polled_group, take_all
from snake_common.ros_params import current, declare
from snake_common.step_path import publisher_events, subscription_events
from std_srvs.srv import Trigger

from snake_common import params as shared
from snake_gait import changes, conversions
from snake_gait.changes import DURATIONS, read_durations
from snake_gait.errors import GaitError
from snake_gait.odometry import NOT_MEASURED, HeadOdometry
from snake_gait.params import ALL_SPECS
from snake_gait.plan import GaitPlan, build_plan
from snake_gait.sequencer import ABORTED, CANCELED, RUNNING, SUCCEEDED, Sequencer, Sequencing
from snake_gait.stream import CommandStream, GoalProgress, Tick, goal_pattern
from snake_gait.ticks import StartHold, TickSchedule
from snake_msgs.action import Locomote
from snake_msgs.msg import BodyState, GaitState

NODE_NAME = "gait_planner"
DEFAULT_NAMESPACE = "/snake"
SPECS = shared.ROBOT + shared.PIPE + shared.GAIT + ALL_SPECS
COMMAND_QOS = QoSProfile(depth=10)
# The measured inputs, taken at each tick (_take_inputs): sensor data's best effort,
# with room for 50 messages between two ticks (a source 50 times the gait's rate), so
# that the odometry sees every head_range reading, an invalid one included.
POLLED_QOS = QoSProfile(
    depth=50, reliability=qos_profile_sensor_data.reliability,
    durability=qos_profile_sensor_data.durability,
)  # fmt: skip
DRAIN_STEPS = 10  # executor steps after a goal's end at shutdown (its result's tasks)
# As rclpy's own /clock subscription (rclpy.time_source): the latest tick is the one
# that counts, and the simulator repeats the one it waits at.
CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)


class GaitPlannerNode(Node):
    def __init__(self):
        super().__init__(NODE_NAME, namespace=DEFAULT_NAMESPACE)
        self._stream = CommandStream()  # its plan is set once the parameters are read
        self._timer = None
        self._ticks: TickSchedule | None = None  # on sim time: the stream's ticks
        self._start = StartHold()  # on sim time: whether time still stands at its start
        # Decided once: a stream on sim time has no timer to retime, and the other way round.
        self._sim_time = bool(self.get_parameter("use_sim_time").value)
        self._changed: Future | None = None  # what a goal's execute coroutine awaits
        self._idle = Future()  # done while no execute coroutine runs
        self._idle.set_result(None)

        self.declare_parameter(
            DURATIONS,
            Parameter.Type.DOUBLE_ARRAY,
            ParameterDescriptor(
                description="phase durations [s] of gait.pattern's cycle; unset or [] = from "
                "the speed limits (each must be at least that)"
            ),
        )
        self._values = declare(self, SPECS, extra_check=self._refusal)
        self._durations = read_durations(self._durations_value())
        self.add_on_set_parameters_callback(self._check_durations)
        self.add_post_set_parameters_callback(self._apply)
        self._plan = self._build(self._values, self._values["gait.pattern"], self._durations)
        self._stream.replan(self._plan)

        # The topics of every step: no QoS event handlers (snake_common.step_path).
        self._commands = self.create_publisher(
            JointState, "joint_commands", COMMAND_QOS, event_callbacks=publisher_events()
        )
        self._state = self.create_publisher(GaitState, "gait_state", COMMAND_QOS)
        # The measured inputs are only read at a tick (and by a goal's reports), so they
        # do not wake the node per message: their subscriptions are polled (taken from
        # in _take_inputs), which leaves one wake-up per step, the tick's, instead of
        # four (docs/gait_planner.md "Threads"). Without rclpy support: callbacks.
        self._polled = polled_group()
        # What the goal result reports as measured travel (snake_gait.odometry). Raw: the
        # sim publishes body_state at every step; only a goal's start and its reports read it.
        self._odometry = HeadOdometry()
        self._body: bytes | None = None
        self._inputs = [
            (
                self.create_subscription(
                    kind,
                    topic,
                    callback,
                    POLLED_QOS,
                    raw=raw,
                    event_callbacks=subscription_events(),
                    callback_group=self._polled,
                ),
                callback,
            )
            for kind, topic, callback, raw in (
                (JointState, "joint_states", self._on_joint_states, False),
                (BodyState, "body_state", self._on_body_state, True),
                (Range, "head_range", self._on_head_range, True),
            )
        ]
        self._action = ActionServer(
            self,
            Locomote,
            "locomote",
            self._execute,
            goal_callback=self._on_goal,
            cancel_callback=self._on_cancel,
        )
        self.create_service(Trigger, "stop", self._on_stop)
        self.create_service(Trigger, "~/reset", self._on_reset)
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

    def _refusal(self, proposed: dict) -> str | None:
        """Why a change of declared parameters is refused, or None (see docs/gait_planner.md)."""
        before = getattr(self, "_values", None)
        changed = set() if before is None else {k for k in proposed if proposed[k] != before[k]}
        return self._check(proposed, changed, getattr(self, "_durations", None))

    def _check(self, proposed: dict, changed: set, durations) -> str | None:
        running = self._stream.running
        pattern = self._stream.run_pattern if running else proposed["gait.pattern"]
        return changes.refusal(changed, running, lambda: self._build(proposed, pattern, durations))

    def _check_durations(self, params: list[Parameter]) -> SetParametersResult:
        for param in params:
            if param.name != DURATIONS:
                continue
            try:
                durations = read_durations(param.value)
            except (TypeError, ValueError) as exc:
                return SetParametersResult(successful=False, reason=f"{DURATIONS}: {exc}")
            reason = self._check(self._values, {DURATIONS}, durations)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _apply(self, params: list[Parameter]) -> None:
        """Take accepted changes: a new plan now when idle, at the next cycle during a goal."""
        names = {p.name for p in params}
        self._values = current(self, SPECS)
        if DURATIONS in names:
            self._durations = read_durations(self._durations_value())
        if self._stream.run is not None:
            self._stream.run.sequencing = self._sequencing()  # tolerances and timeout: at once
        effect = changes.effect(names, self._stream.running)
        if not effect.replan:
            return
        self._plan = self._build(self._values, self._values["gait.pattern"], self._durations)
        self._stream.replan(self._plan)
        if effect.restart_stream:
            self._start_timer()

    def _start_timer(self) -> None:
        period = 1.0 / float(self._values["gait.rate_hz"])
        if self._sim_time:
            # The tick that moves time is the one the stream answers, in its callback.
            now = self.get_clock().now().nanoseconds
            if self._ticks is None:
                self._ticks = TickSchedule(round(period * 1e9), now)
                # One /clock subscription, ours: it sets the node clock as rclpy's would.
                drop_clock_subscription(self)
                self.create_subscription(
                    Clock,
                    "/clock",
                    self._on_clock,
                    CLOCK_QOS,
                    event_callbacks=subscription_events(),
                )
            else:
                self._ticks.retime(round(period * 1e9), now)
            return
        if self._timer is None:
            self._timer = self.create_timer(period, self._tick)
            return
        # Retimed, not replaced: the stream never stops, and no entity changes while
        # the executor may be waiting on it (ros2/rclpy#255).
        self._timer.timer_period_ns = round(period * 1e9)
        self._timer.reset()

    def _sequencing(self) -> Sequencing:
        return Sequencing.from_params(self._values)

    # stream -----------------------------------------------------------------------
    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _take_inputs(self) -> None:
        """Hand every measured input that arrived since the last call to its callback."""
        if self._polled is None:
            return  # the executor runs the callbacks as the messages come
        for sub, callback in self._inputs:
            for msg in take_all(sub):
                callback(msg)

    def _on_joint_states(self, msg: JointState) -> None:
        self._stream.on_measured(conversions.measured_positions(msg, self._plan.joint_names))

    def _on_body_state(self, raw: bytes) -> None:
        self._body = raw  # read by _odometry_now()

    def _on_head_range(self, raw: bytes) -> None:
        self._odometry.range(*conversions.range_reading(raw))

    def _odometry_now(self) -> HeadOdometry:
        """The odometry with the latest body_state in it."""
        self._take_inputs()
        if self._body is not None:
            self._odometry.body(conversions.head_x(self._body))
        return self._odometry

    def _on_clock(self, msg: Clock) -> None:
        at = Time.from_msg(msg.clock)
        self.get_clock().set_ros_time_override(at)  # what rclpy.time_source would do
        self._take_inputs()  # the sim sent this step's states before its /clock
        holding = self._start.holding(at.nanoseconds)
        if self._ticks.step(at.nanoseconds):
            self._tick(at)
        elif holding:
            # Until time moves, every /clock (the sim repeats it while it waits) is
            # answered, so a subscriber that waits to hear us before time starts does.
            start = self._stream.at_start()
            if start is not None:
                self._publish(start, at.to_msg())

    def _tick(self, at: Time | None = None) -> None:
        """One command of the stream, at the node clock's now or at sim time `at`."""
        if at is None:  # the timer's tick (with sim time, _on_clock took the inputs)
            self._take_inputs()
            at = self.get_clock().now()
        tick = self._stream.tick(at.nanoseconds)
        if tick.cycle_one_started:
            self._odometry_now().start()
        if tick.changed:
            self._notify()
        self._publish(tick, at.to_msg())

    def _publish(self, tick: Tick, stamp) -> None:
        plan = tick.plan
        self._commands.publish(conversions.joint_command(plan.joint_names, tick.q, tick.qd, stamp))
        if tick.state is not None:
            state = tick.state
            self._state.publish(
                conversions.gait_state(
                    stamp,
                    state.pattern,
                    plan.anchor_curve,
                    state.cycle,
                    state.phase,
                    len(plan.phases),
                    state.progress,
                    state.anchored,
                    plan.predicted_cycle_distance,
                    plan.anchor_roles if state.pattern else (),
                )
            )

    # action and service ----------------------------------------------------------------
    def _notify(self) -> None:
        """Wake a goal's execute coroutine: the goal moved on, a cancel came, or it ends."""
        if self._changed is not None and not self._changed.done():
            self._changed.set_result(None)

    def _on_goal(self, goal: Locomote.Goal) -> GoalResponse:
        if self._stream.running:
            self.get_logger().warn("locomote goal rejected: a goal is already running")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    async def _execute(self, goal_handle) -> Locomote.Result:
        # A coroutine: between its steps the executor's one thread runs the tick, the
        # subscriptions and the services; it holds no thread while the goal runs.
        idle = self._idle = Future()
        try:
            return await self._execute_goal(goal_handle)
        finally:
            idle.set_result(None)

    async def _execute_goal(self, goal_handle) -> Locomote.Result:
        goal = goal_handle.request
        try:
            pattern = goal_pattern(goal.pattern, self._values["gait.pattern"], goal.cycles)
            plan = self._build(self._values, pattern, self._durations)
        except (GaitError, shared.ParameterError) as exc:
            goal_handle.abort()
            self.get_logger().error(f"locomote refused: {exc}")
            return conversions.result(False, f"refused: {exc}", 0, 0.0, NOT_MEASURED)
        run = self._stream.begin(
            Sequencer(
                plan,
                goal.cycles,
                self._stream.hold,
                0.0,  # the stream runs it on the time since now (CommandStream.run_time)
                self._sequencing(),
                plan_for_next_cycle=lambda: self._build(self._values, pattern, self._durations),
            ),
            pattern,
            self._now_ns(),
        )
        self._odometry_now().start()  # again when cycle 1 begins: the approach is no travel
        self.get_logger().info(f"locomote: {goal.cycles} cycle(s) of {pattern}")
        progress, changed = GoalProgress(), None
        while self.context.ok():
            if goal_handle.is_cancel_requested:
                run.cancel("canceled by the client")
            where = progress.due(run.cycle, run.phase, run.distance)
            if where is not None:
                goal_handle.publish_feedback(
                    conversions.feedback(*where, self._odometry_now().travel())
                )
            if run.status != RUNNING:
                break
            changed = self._changed = Future()
            await changed
        # A goal accepted once this run ended may already wait on a future of its own.
        if self._changed is changed:
            self._changed = None
        if run.status == RUNNING:
            run.cancel("gait_planner shut down", status=ABORTED)
        result = conversions.result(
            run.status == SUCCEEDED,
            run.message,
            run.cycles_completed,
            run.distance,
            self._odometry_now().travel(),
        )
        if not self.context.ok():
            return result  # shut down under us: no goal status can be sent any more
        if run.status == SUCCEEDED:
            goal_handle.succeed()
        elif run.status == CANCELED:
            goal_handle.canceled()
        else:
            goal_handle.abort()
        # One call site per severity: rclpy refuses a call site whose severity changes
        # ("Logger severity cannot be changed between calls"), which had killed the goal
        # after a cancelled one before it could report.
        if run.status == SUCCEEDED:
            self.get_logger().info(f"locomote {run.status}: {result.message}")
        else:
            self.get_logger().warning(f"locomote {run.status}: {result.message}")
        return result

    def end_goals(self, timeout: float = 2.0) -> None:
        """Abort a running goal and spin until its coroutine has reported it (before shutdown).

        Runs after run_node's spin loop has stopped, on the same thread: the coroutine
        and the action server only get to report while something spins the executor.
        """
        self._stream.abort("gait_planner shut down")
        self._notify()
        if self._idle.done() or self.executor is None:
            return
        self.executor.spin_until_future_complete(self._idle, timeout_sec=timeout)
        # The action server answers the client's result request in tasks it creates
        # once the coroutine has returned: run those too (they need no waiting).
        for _ in range(DRAIN_STEPS):
            self.executor.spin_once(timeout_sec=0.0)

    def _on_cancel(self, _goal_handle) -> CancelResponse:
        self._notify()
        return CancelResponse.ACCEPT

    def _on_stop(self, _request, response: Trigger.Response) -> Trigger.Response:
        self._take_inputs()  # held where the robot is now
        stopped, response.message = self._stream.stop(self._now_ns())
        if stopped:
            self._notify()
        response.success = True
        return response

    def _on_reset(self, _request, response: Trigger.Response) -> Trigger.Response:
        """A new run, as a fresh node would start it; goes with kinematic_sim's ~/reset."""
        self._take_inputs()  # what the last run sent stays the last run's
        response.success, response.message = self._stream.reset()
        if response.success:
            self._odometry = HeadOdometry()
            self._body = None
            self.get_logger().info(response.message)
        return response

    def destroy_node(self) -> None:
        self._stream.abort("gait_planner shut down")
        super().destroy_node()


def main(args=None) -> None:
    # The goal still running at Ctrl-C is reported as aborted before the context goes.
    run_node(
        NODE_NAME,
        GaitPlannerNode,
        args,
        startup_errors=(GaitError,),
        # run_node's default, a single-threaded executor (docs/gait_planner.md, "Threads").
        close=lambda node: node.end_goals(),
    )


if __name__ == "__main__":
    main()
