"""kinematic_sim: the simulated robot behind bus_driver's topics (docs/design.md).

The subscriber only stores the latest joint command; a timer steps the model
with a fixed time step and publishes everything of that step.

realtime mode: a timer on the node's clock at sim.rate_hz, one step per tick.
fast mode (sim.mode fast, or auto with use_sim_time): the node owns /clock.
  A steady-clock timer steps as soon as the graph has caught up (the step lock):
  after publishing /clock = t it waits until a joint_commands stamped >= t has
  arrived when one is due (the commander's period is gait.rate_hz), at most
  sim.lock_timeout of wall time; while it waits it repeats /clock = t every
  CLOCK_REPEAT, so a tick lost on the way (best-effort /clock subscriptions,
  a subscriber matched late) costs a repeat, not the command.
  Start (sim.wait_for_commands): time stands still until a joint_commands
  publisher exists, and then until its first command has arrived. A commander
  on sim time (gait_planner's timer) cannot send before time moves, so time may
  run one command period past the moment the commander appeared; there it waits
  for the first command, at most sim.first_command_timeout of wall time (then it
  warns and runs on without waiting until a command comes). Never when nobody
  publishes joint_commands once time has started. sim.real_time_factor > 0
  caps the pace. Identical inputs give identical runs, from the first step.
"""

from __future__ import annotations

import math
import time
from collections import Counter

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState, Range
from snake_common.node_main import run_node
from snake_common.params import SHARED
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from snake_common import ros_params
from snake_msgs.msg import BodyState, ModuleStateArray
from snake_sim import conversions
from snake_sim.blas import limit_threads
from snake_sim.errors import CommandError, ConfigError
from snake_sim.model import SimConfig, SnakeSim
from snake_sim.settings import SIM

NAME = "kinematic_sim"
NAMESPACE = "/snake"
SPECS = SHARED + SIM
MARKER_PERIOD = 0.1  # s of sim time
DIAGNOSTIC_PERIOD = 1.0  # s of sim time
FAST_TICK = 0.0005  # s of wall time between checks of the step lock
CLOCK_REPEAT = 0.05  # s of wall time between repeats of the /clock the lock waits at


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
        mode = self._values["sim.mode"]
        use_sim_time = bool(self.get_parameter("use_sim_time").value)
        self.fast = mode == "fast" or (mode == "auto" and use_sim_time)
        self.dt = 1.0 / self._values["sim.rate_hz"]
        self.clock_time = 0.0  # published /clock, monotonic across resets
        self.steps = 0
        self.rejected: Counter = Counter()
        self.command_stamp: float | None = None  # sim time of the latest valid command
        self.command_wall = time.monotonic()
        self.waiting_since: float | None = None
        self.clock_sent = -math.inf  # wall time of the latest /clock
        self.commander_since: float | None = None  # sim time the commander(s) appeared
        self.first_pending = False  # the commander's first command has not come yet
        self.silent = False  # a commander that sent nothing in sim.first_command_timeout
        self.lock_timeouts = 0  # due commands the lock stopped waiting for
        self.wall_start = time.monotonic()
        self.sim_start = 0.0
        self.last_markers = -math.inf
        self.last_diagnostics = -math.inf
        self.holding = False

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(JointState, "joint_commands", self._on_command, reliable)
        self.pub_joints = self.create_publisher(JointState, "joint_states", reliable)
        self.pub_modules = self.create_publisher(ModuleStateArray, "module_states", reliable)
        self.pub_range = self.create_publisher(Range, "head_range", reliable)
        self.pub_body = self.create_publisher(BodyState, "body_state", reliable)
        self.pub_markers = self.create_publisher(MarkerArray, "markers", reliable)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", reliable)
        self.pub_clock = self.create_publisher(ClockMsg, "/clock", reliable) if self.fast else None
        self.create_service(Trigger, "~/reset", self._on_reset)
        if self.fast:
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self.timer = self.create_timer(FAST_TICK, self._fast_tick, clock=steady)
            self._publish_clock()
        else:
            self.timer = self.create_timer(self.dt, self._realtime_tick)
        self.get_logger().info(
            f"kinematic_sim ready: {'fast' if self.fast else 'realtime'} mode, "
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
        self.command_stamp = None
        self.holding = False
        self.commander_since = None  # a new run: wait for the commander's first command again
        cfg = self.model.config
        response.success = True
        response.message = (
            f"reset: {cfg.module_count} modules straight at x = {cfg.start_x} m, "
            f"{cfg.pipe.shape} pipe d = {cfg.pipe.diameter} m, slope {cfg.pipe.slope_deg} deg, "
            f"surface {self._values['pipe.surface']} ({cfg.friction.model}), "
            f"supply {cfg.limits.voltage} V"
        )
        self.get_logger().info(response.message)
        self._publish_outputs(self._stamp())
        return response

    # input -------------------------------------------------------------------------
    def _on_command(self, msg: JointState) -> None:
        try:
            self.model.set_command(*conversions.command_from_msg(msg))
        except CommandError as exc:
            self.rejected[exc.kind] += 1
            self.get_logger().warning(
                f"joint_commands rejected ({exc.kind}): {exc}; keeping the last setpoint",
                throttle_duration_sec=1.0,
            )
            return
        self.holding = False
        self.first_pending = self.silent = False
        self.command_stamp = conversions.seconds(msg.header.stamp)
        self.command_wall = time.monotonic()

    # stepping ----------------------------------------------------------------------
    def _stamp(self):
        if self.fast:
            return conversions.time_msg(self.clock_time)
        return self.get_clock().now().to_msg()

    def _realtime_tick(self) -> None:
        self._step()

    def _fast_tick(self) -> None:
        if not self._lock_released():
            return
        cap = self._values["sim.real_time_factor"]
        if cap > 0:
            wall = time.monotonic() - self.wall_start
            if (self.clock_time + self.dt - self.sim_start) > cap * wall:
                return
        self._step()
        self._publish_clock()

    def _lock_released(self) -> bool:
        """True when the commands for the current sim time are in (or none will come)."""
        if self.count_publishers("joint_commands") == 0:
            self.commander_since = None
            # Before any commander appears, time waits for the graph (sim.wait_for_commands).
            if self.steps == 0 and self._values["sim.wait_for_commands"]:
                return self._wait(math.inf)
            self.waiting_since = None
            return True
        period = 1.0 / self._values["gait.rate_hz"]
        if self.commander_since is None:
            self.commander_since = self.clock_time
            self.first_pending = self._values["sim.wait_for_commands"]
            self.silent = False
            self.waiting_since = None
        if self.first_pending:
            # A commander answering /clock sends at once; one on a sim-time timer first
            # fires one period after it appeared. Past that, nothing but its command moves time.
            if self.clock_time < self.commander_since + period - 1e-9:
                return self._wait(self._values["sim.lock_timeout"])
            bound = self._values["sim.first_command_timeout"]
            if self._wait(bound):
                self.first_pending, self.silent = False, True
                self.get_logger().warning(
                    f"no joint_commands within {bound:g} s of a publisher "
                    f"appearing (sim time {self.clock_time:.3f} s): stepping without waiting "
                    "until the first command arrives"
                )
                return True
            return False
        if self.command_stamp is None or self.silent:
            self.waiting_since = None
            return True  # a commander that does not command: nothing to wait for
        due = self.clock_time >= self.command_stamp + period - 0.5 * self.dt
        fresh = self.command_stamp >= self.clock_time - 1e-9
        if fresh or not due:
            self.waiting_since = None
            return True
        if self._wait(self._values["sim.lock_timeout"]):
            self.lock_timeouts += 1
            self.get_logger().warning(
                f"joint_commands for sim time {self.clock_time:.3f} s not in within "
                f"sim.lock_timeout = {self._values['sim.lock_timeout']:g} s: stepping without "
                "them (this run is not lockstep)",
                throttle_duration_sec=5.0,
            )
            return True
        return False

    def _wait(self, bound: float) -> bool:
        """Wait at this sim time for at most bound wall seconds; True once they are up."""
        now = time.monotonic()
        if self.waiting_since is None:
            self.waiting_since = now
        if now - self.waiting_since >= bound:
            self.waiting_since = None
            return True
        if now - self.clock_sent >= CLOCK_REPEAT:
            self._publish_clock()
        return False

    def _publish_clock(self) -> None:
        self.pub_clock.publish(conversions.clock_msg(self.clock_time))
        self.clock_sent = time.monotonic()

    def _step(self) -> None:
        timeout = self._values["sim.command_timeout"]
        if timeout > 0 and not self.holding and self.command_stamp is not None:
            age = (
                self.clock_time - self.command_stamp
                if self.fast
                else time.monotonic() - self.command_wall
            )
            if age > timeout:
                self.model.hold()
                self.holding = True
                self.get_logger().warning(
                    f"joint_commands older than {timeout} s: holding position",
                    throttle_duration_sec=5.0,
                )
        self.model.step(self.dt)
        self.steps += 1
        self.clock_time += self.dt
        self._publish_outputs(self._stamp())

    # output ------------------------------------------------------------------------
    def _publish_outputs(self, stamp) -> None:
        snap = self.model.snapshot
        cfg = self.model.config
        self.pub_joints.publish(conversions.joint_state_msg(snap, stamp))
        self.pub_modules.publish(conversions.module_states_msg(snap, cfg, stamp, self.holding))
        self.pub_range.publish(conversions.range_msg(self.model.range_reading(), cfg, stamp))
        self.pub_body.publish(conversions.body_state_msg(snap, stamp))
        t = self.clock_time
        if t - self.last_markers >= MARKER_PERIOD - 1e-9:
            self.last_markers = t
            self.pub_markers.publish(conversions.markers_msg(snap, cfg, stamp))
        if t - self.last_diagnostics >= DIAGNOSTIC_PERIOD - 1e-9:
            self.last_diagnostics = t
            self.pub_diag.publish(self._diagnostics(stamp, snap))

    def _diagnostics(self, stamp, snap):
        level, message = DiagnosticStatus.OK, "running"
        if snap.runaway:
            level, message = DiagnosticStatus.WARN, "friction cannot hold the robot: sliding"
        elif sum(self.rejected.values()):
            level, message = DiagnosticStatus.WARN, "joint commands rejected"
        elif self.holding:
            level, message = DiagnosticStatus.WARN, "commands stale: holding position"
        wall = time.monotonic() - self.wall_start
        values = {
            "mode": "fast" if self.fast else "realtime",
            "sim_time": f"{self.clock_time:.3f}",
            "steps": self.steps,
            "real_time_factor": f"{(self.clock_time - self.sim_start) / wall:.3f}"
            if wall > 0
            else "0",
            "rejected_commands": sum(self.rejected.values()),
            "lock_timeouts": self.lock_timeouts,
            **{f"rejected_{kind}": count for kind, count in sorted(self.rejected.items())},
            "overloaded_actuators": int(snap.overload.sum()),
            "wall_contacts": int(snap.wall_contact.sum()),
            "head_x": f"{snap.head_x:.4f}",
            "supply_voltage": self.model.config.limits.voltage,
            "pipe": f"{self.model.config.pipe.shape} d={self.model.config.pipe.diameter}",
            "friction_model": self.model.config.friction.model,
        }
        return conversions.diagnostics_msg(stamp, f"{NAME}: model", level, message, values)


def main(args=None) -> None:
    limit_threads(1)
    run_node(NAME, KinematicSim, args, startup_errors=(ConfigError,))


if __name__ == "__main__":
    main()
