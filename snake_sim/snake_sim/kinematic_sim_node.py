"""kinematic_sim: the simulated robot behind bus_driver's topics (docs/design.md).

The subscriber only stores the latest joint command; a timer steps the model
with a fixed time step and publishes everything of that step.

realtime mode: a timer on the node's clock at sim.rate_hz, one step per tick.
fast mode (sim.mode fast, or auto with use_sim_time): the node owns /clock.
  It steps as soon as the graph has caught up: snake_sim.step_lock decides (the
  commander's command for the current sim time is in, every consumer that
  publishes step_received has taken the current step, the pace cap), this node
  only feeds it what it sees of the graph and publishes what it says. It asks
  the lock when what it waits for arrives, in the command's or the consumer's
  callback, so a step-locked step costs one wake-up here; a steady-clock timer
  asks as well, often (FAST_TICK) while nothing is awaited (running alone, or
  held by the pace cap) and rarely (WAIT_TICK) while a message is, for the
  timeouts and repeats.
  While the lock waits it repeats /clock = t every clock_repeat, so a tick lost
  on the way (best-effort /clock subscriptions, a subscriber matched late) costs a
  repeat, not the command; while a consumer has not reported at all (it subscribed
  after this step's outputs went out) it repeats the outputs too. Identical inputs give identical runs, from the first step.
"""

from __future__ import annotations

import math
import time

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.time import Time as RosTime
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState, Range
from snake_common.node_main import run_node
from snake_common.params import SHARED
from snake_common.rclpy_private import drop_clock_subscription
from snake_common.robot_peers import CHECK_PERIOD_S, ROBOT_TOPIC, RobotPeers
from snake_common.step_path import publisher_events, subscription_events
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from snake_common import ros_params
from snake_msgs.msg import BodyState, ModuleStateArray
from snake_sim import conversions
from snake_sim.blas import limit_threads
from snake_sim.command_watch import CommandWatch
from snake_sim.errors import CommandError, ConfigError
from snake_sim.model import SimConfig, SnakeSim
from snake_sim.model_status import model_report
from snake_sim.run_hold import Idle, RunHold
from snake_sim.settings import SIM, Mode
from snake_sim.solver_health import SolverHealth
from snake_sim.step_lock import CONSUMED, Event, LockSettings, StepLock

NAME = "kinematic_sim"
NAMESPACE = "/snake"
SPECS = SHARED + SIM
MARKER_PERIOD = 0.1  # s of sim time
DIAGNOSTIC_PERIOD = 1.0  # s of sim time
UNPACED_DEPTH = 100  # history of markers and /diagnostics (see where they are made)
FAST_TICK = 0.0005  # s of wall time between checks of the step lock while none awaits a message
# ... and while one does (its callback checks at once): bounds the lock's timeouts'
# resolution and how late a commander or consumer appearing is seen; far below
# step_lock.STALL_S, so these polls never count as the node being stalled.
WAIT_TICK = 0.005


def _config_reason(values: dict) -> str | None:
    try:
        SimConfig.from_params({k: v for k, v in values.items() if k in NAMES})
    except ConfigError as exc:
        return str(exc)
    return None


NAMES = {s.name for s in SPECS}


class KinematicSim(Node):
    def __init__(self, **kwargs):
        super().__init__(NAME, namespace=NAMESPACE, **kwargs)
        self._values = ros_params.declare(self, SPECS, extra_check=_config_reason)
        self.model = SnakeSim(self._build_config())
        use_sim_time = bool(self.get_parameter("use_sim_time").value)
        self.mode = Mode(self._values["sim.mode"]).resolve(use_sim_time)
        self.fast = self.mode == Mode.FAST
        self.dt = 1.0 / self._values["sim.rate_hz"]
        self.lock = StepLock(LockSettings.from_params(self._values), time.monotonic())
        self.commands = CommandWatch(
            self._values["sim.command_timeout"], self.fast, time.monotonic()
        )
        self.solver = SolverHealth()
        self.wall_start = time.monotonic()
        self.clock_start = 0.0  # sim time of the last reset (the clock is monotonic across)
        self.last_markers = -math.inf
        self.last_diagnostics = -math.inf
        # Time stands still at the start and after a reset until ~/release, and after ~/hold
        # (snake_sim.run_hold).
        self.run_hold = RunHold(self.fast, self._values["sim.hold_until_release"])

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        # The topics of every step: no QoS event handlers (snake_common.step_path).
        quiet = {"event_callbacks": subscription_events()}
        self.create_subscription(JointState, "joint_commands", self._on_command, reliable, **quiet)
        # Transient local: the latest report of a consumer that started before us. Deep
        # enough that the reports of several consumers arriving together all count.
        latched = QoSProfile(
            depth=100,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self.create_subscription(Header, CONSUMED, self._on_consumed, latched, **quiet)
        quiet = {"event_callbacks": publisher_events()}
        self.pub_joints = self.create_publisher(JointState, "joint_states", reliable, **quiet)
        self.pub_modules = self.create_publisher(
            ModuleStateArray, "module_states", reliable, **quiet
        )
        self.pub_range = self.create_publisher(Range, "head_range", reliable, **quiet)
        self.pub_body = self.create_publisher(BodyState, "body_state", reliable, **quiet)
        # Not paced by the consumers' step_received, and repeated every clock_repeat of
        # wall time while time waits (for a consumer, or for ~/release): a subscriber that
        # stalls for a second missed 22 /diagnostics from a depth of 10 (a fresh-clone run
        # of test_experiment_complete). 100 holds 5 s of those repeats.
        unpaced = QoSProfile(depth=UNPACED_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        self.pub_markers = self.create_publisher(MarkerArray, "markers", unpaced)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", unpaced)
        self.pub_clock = (
            self.create_publisher(ClockMsg, "/clock", reliable, **quiet) if self.fast else None
        )
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(Trigger, "~/release", self._on_release)
        self.create_service(Trigger, "~/hold", self._on_hold)
        # Another stand-in for the robot here, e.g. a second sim or a bus_driver: wall
        # clock, so that it is seen while sim time stands still too.
        self.peers = RobotPeers(self.get_fully_qualified_name())
        self.create_timer(
            CHECK_PERIOD_S, self._check_peers, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
        if self.fast:
            # This node is the clock: it sets its own (for rclpy's users of it) rather
            # than take back every tick it publishes.
            drop_clock_subscription(self)
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self.tick = FAST_TICK
            self.timer = self.create_timer(self.tick, self._fast_tick, clock=steady)
            self._publish_clock()
        else:
            self.timer = self.create_timer(self.dt, self._realtime_tick)
        self.get_logger().info(
            f"kinematic_sim ready: {self.mode} mode, "
            f"{self.model.config.module_count} modules, {self.model.config.pipe.shape} pipe, "
            f"surface {self._values['pipe.surface']}, step {self.dt:.4g} s"
        )

    # configuration ----------------------------------------------------------------
    def _build_config(self) -> SimConfig:
        self._values = ros_params.current(self, SPECS)
        return SimConfig.from_params(self._values)

    def _on_reset(self, request, response):
        try:
            self.model.reset(config=self._build_config())
        except ConfigError as exc:
            response.success, response.message = False, str(exc)
            return response
        held = self.run_hold.reset(self._values["sim.hold_until_release"])
        self.lock.settings = LockSettings.from_params(self._values)
        # A new run, its counters and periods as a fresh node's: a recorder that starts a
        # bag per run (snake-experiment's reused graphs) stores each run's own counts.
        self.lock.restart()
        self.solver = SolverHealth()
        self.commands.restart(self._values["sim.command_timeout"])
        self.last_markers = self.last_diagnostics = -math.inf
        self.wall_start = time.monotonic()
        self.clock_start = self.clock_time
        cfg = self.model.config
        response.success = True
        response.message = (
            f"reset: {cfg.module_count} modules straight at x = {cfg.start_x} m, "
            f"{cfg.pipe.shape} pipe d = {cfg.pipe.diameter} m, slope {cfg.pipe.slope_deg} deg, "
            f"surface {self._values['pipe.surface']} ({cfg.friction.model}), "
            f"supply {cfg.limits.voltage} V"
        )
        response.message += held
        self.get_logger().info(response.message)
        self._publish_outputs(self._stamp())
        return response

    def _on_release(self, request, response):
        release = self.run_hold.release()
        if release.repeat:
            self._publish_outputs(self._stamp(), repeat=True)
            self._publish_clock()
        response.success, response.message = True, release.message
        return response

    def _on_hold(self, request, response):
        """A run's end: time stops here, silently, until ~/reset or ~/release."""
        response.success, response.message = self.run_hold.hold(self.clock_time)
        return response

    # input -------------------------------------------------------------------------
    def _on_command(self, msg: JointState) -> None:
        try:
            self.model.set_command(*conversions.command_from_msg(msg))
        except CommandError as exc:
            self.commands.reject(exc.kind)
            self.get_logger().warning(
                f"joint_commands rejected ({exc.kind}): {exc}; keeping the last setpoint",
                throttle_duration_sec=1.0,
            )
            return
        self.commands.accept(time.monotonic())
        self.lock.command(conversions.seconds(msg.header.stamp))
        if self.fast:
            self._advance()  # the command the lock may wait for: step now, not at a tick

    def _on_consumed(self, msg: Header) -> None:
        self.lock.consumed(msg.frame_id, conversions.seconds(msg.stamp))
        if self.fast:
            self._advance()

    # stepping ----------------------------------------------------------------------
    def _stamp(self):
        if self.fast:
            return conversions.time_msg(self.clock_time)
        return self.get_clock().now().to_msg()

    def _realtime_tick(self) -> None:
        self._step()

    @property
    def clock_time(self) -> float:
        return self.lock.time

    @property
    def steps(self) -> int:
        return self.lock.steps

    def _fast_tick(self) -> None:
        idle = self.run_hold.idle(
            time.monotonic(), self.lock.clock_sent_at, self.lock.settings.clock_repeat
        )
        if idle == Idle.ADVANCE:
            self._advance()
        elif idle == Idle.REPEAT:
            self._publish_outputs(self._stamp(), repeat=True)
            self._publish_clock()

    def _advance(self) -> None:
        """Step if the lock says so, and once more if it then says so again (a step with
        nothing to wait for, e.g. between commands of a slower commander); then time the
        next check by what the lock waits for."""
        if self.run_hold.held:
            return  # time stands still until ~/release or ~/reset
        verdict = self._poll()
        if verdict.step:
            verdict = self._poll()
        tick = FAST_TICK if verdict.step or verdict.paced else WAIT_TICK
        if tick != self.tick:
            # Retimed, not replaced: no entity changes while the executor may be waiting
            # on it (ros2/rclpy#255).
            self.tick = tick
            self.timer.timer_period_ns = round(tick * 1e9)
            self.timer.reset()

    def _poll(self):
        """Ask the step lock and do what it says; return its verdict."""
        verdict = self.lock.poll(
            time.monotonic(),
            self.count_publishers("joint_commands"),
            self.count_publishers(CONSUMED),
        )
        if verdict.event is not None:
            self._warn(verdict.event)
        if verdict.step:
            self._step()
        elif verdict.repeat_outputs:
            self._publish_outputs(self._stamp(), repeat=True)
        if verdict.step or verdict.repeat_clock:
            self._publish_clock()
        return verdict

    def _warn(self, event: Event) -> None:
        self.get_logger().warning(self.lock.describe(event), throttle_duration_sec=5.0)
        # At once, not at the next period: whoever records the run sees the count.
        self.pub_diag.publish(self._diagnostics(self._stamp(), self.model.snapshot))

    def _check_peers(self) -> None:
        found = self.get_publishers_info_by_topic(ROBOT_TOPIC)
        if self.peers.check(found, self.get_logger()):
            self.pub_diag.publish(self._diagnostics(self._stamp(), self.model.snapshot))

    def _publish_clock(self) -> None:
        msg = conversions.clock_msg(self.clock_time)
        self.pub_clock.publish(msg)
        self.lock.clock_sent(time.monotonic())
        self.get_clock().set_ros_time_override(RosTime.from_msg(msg.clock))

    def _step(self) -> None:
        if self.commands.goes_stale(self.lock.command_stamp, self.clock_time, time.monotonic()):
            self.model.hold()
            self.get_logger().warning(self.commands.stale_text(), throttle_duration_sec=5.0)
        snap = self.model.step(self.dt)
        self.lock.advance()  # realtime mode too: it counts the steps and their sim time
        report = snap.solver
        if self.solver.record(report.status, report.iterations, report.solves, report.fast_solves):
            self.get_logger().warning(
                f"statics solver failed a step ({snap.solver.status}) at sim time "
                f"{self.clock_time:.3f} s: the robot moved by an unconverged solution "
                "(counted in /diagnostics solver_failed_steps)"
            )
            # At once, not at the next period (as a lock timeout): the bag has the count.
            self.last_diagnostics = -math.inf
        self._publish_outputs(self._stamp())

    # output ------------------------------------------------------------------------
    def _publish_outputs(self, stamp, repeat: bool = False) -> None:
        """This step's messages; repeat: all of them again, for a consumer that is new."""
        snap = self.model.snapshot
        cfg = self.model.config
        self.pub_joints.publish(conversions.joint_state_msg(snap, stamp))
        self.pub_modules.publish(
            conversions.module_states_msg(snap, cfg, stamp, self.commands.holding)
        )
        self.pub_range.publish(conversions.range_msg(self.model.range_reading(), cfg, stamp))
        self.pub_body.publish(conversions.body_state_msg(snap, stamp))
        t = self.clock_time
        if repeat or t - self.last_markers >= MARKER_PERIOD - 1e-9:
            self.last_markers = t
            self.pub_markers.publish(conversions.markers_msg(snap, cfg, stamp))
        if repeat or t - self.last_diagnostics >= DIAGNOSTIC_PERIOD - 1e-9:
            self.last_diagnostics = t
            self.pub_diag.publish(self._diagnostics(stamp, snap))

    def _diagnostics(self, stamp, snap):
        watch = self.commands
        level, message, values = model_report(
            self.mode, self.lock, watch.rejected, snap, self.model.config, self.solver,
            watch.holding, self.clock_time - self.clock_start, time.monotonic() - self.wall_start,
            self.peers,
        )  # fmt: skip
        return conversions.diagnostics_msg(stamp, f"{NAME}: model", level, message, values)


def main(args=None) -> None:
    limit_threads(1)
    run_node(NAME, KinematicSim, args, startup_errors=(ConfigError,))


if __name__ == "__main__":
    main()
