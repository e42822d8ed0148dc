"""bus_driver: the lifecycle node between the ROS graph and the RS422 module bus.

configure  open the port (driver.port), ping modules 1..N, set their watchdog
activate   torque on, start the bus thread at driver.cycle_rate_hz
deactivate stop the bus thread, torque off
cleanup    close the port; shutdown does whatever is still open

The subscription only stores the latest validated command; the bus thread
runs the cycles (driver.BusDriver) and publishes what they read.
"""

from __future__ import annotations

import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.lifecycle import Node as LifecycleNode
from rclpy.lifecycle import State, TransitionCallbackReturn
from sensor_msgs.msg import JointState, Range
from snake_common.diagnostics import diagnostics_msg
from snake_common.node_main import run_node
from snake_common.params import ROBOT, ParameterError
from snake_common.rclpy_private import lifecycle_state
from snake_common.robot_peers import ROBOT_TOPIC, RobotPeers
from snake_common.ros_params import current, declare
from std_srvs.srv import Trigger

from snake_driver import conversions as conv
from snake_driver import health
from snake_driver import protocol as p
from snake_driver.commands import CommandError, JointLimits
from snake_driver.driver import BusDriver, DriverConfig
from snake_driver.driver_params import DRIVER, range_check
from snake_driver.errors import ProtocolError
from snake_msgs.msg import ModuleStateArray

QOS_DEPTH = 10
DIAGNOSTICS_PERIOD_S = 1.0


class BusDriverNode(LifecycleNode):
    def __init__(self, **kwargs):
        kwargs.setdefault("namespace", "/snake")
        super().__init__("bus_driver", **kwargs)
        self.params = declare(self, ROBOT + DRIVER, extra_check=range_check)
        self.driver: BusDriver | None = None
        self.estop_early = False  # an e-stop before configure, carried into the driver
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._pubs: dict = {}
        self._sub = None
        self._diag_timer = None
        # Another stand-in for the robot here (a sim, a second driver): checked with the
        # diagnostics, so from configure on (snake_common.robot_peers).
        self.peers = RobotPeers(self.get_fully_qualified_name())
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", QOS_DEPTH)
        self.create_service(Trigger, "~/estop", self._on_estop)
        self.create_service(Trigger, "~/reset_estop", self._on_reset_estop)
        self.create_service(Trigger, "~/clear_errors", self._on_clear_errors)
        self._autostart_timer = None
        if self.params["driver.autostart"]:
            self._autostart_timer = self.create_timer(1.0, self._autostart)

    # --- lifecycle ----------------------------------------------------------------------
    def on_configure(self, state: State) -> TransitionCallbackReturn:
        values = current(self, ROBOT + DRIVER)
        try:
            self.limits = JointLimits.from_params(values)
            config = DriverConfig.from_params(values)
            driver = BusDriver(config, self.limits, self.get_logger())
            driver.estop_latched = self.estop_early
            driver.open()
        except (ProtocolError, CommandError, ParameterError) as exc:
            self.get_logger().error(f"configure failed: {exc}")
            return TransitionCallbackReturn.FAILURE
        self.values = values
        self.driver = driver
        self._pubs = {
            "joint_states": self.create_lifecycle_publisher(JointState, "joint_states", QOS_DEPTH),
            "module_states": self.create_lifecycle_publisher(
                ModuleStateArray, "module_states", QOS_DEPTH
            ),
            "head_range": self.create_lifecycle_publisher(Range, "head_range", QOS_DEPTH),
        }
        self._sub = self.create_subscription(
            JointState, "joint_commands", self._on_command, QOS_DEPTH
        )
        self._diag_timer = self.create_timer(DIAGNOSTICS_PERIOD_S, self.publish_diagnostics)
        found = ", ".join(str(i) for i in sorted(driver.identities))
        self.get_logger().info(
            f"configured: {config.port} at {config.baud} baud, modules {found}; "
            f"wire limit {driver.timing.max_cycle_rate(len(driver.ids)):.0f} cycles/s"
        )
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: State) -> TransitionCallbackReturn:
        try:
            self.driver.activate()
        except ProtocolError as exc:
            self.get_logger().error(f"activate failed: {exc}")
            return TransitionCallbackReturn.FAILURE
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="bus", daemon=True)
        self._thread.start()
        self.get_logger().info(f"active: bus cycle at {self.values['driver.cycle_rate_hz']} Hz")
        return super().on_activate(state)

    def on_deactivate(self, state: State) -> TransitionCallbackReturn:
        self._stop_thread()
        self.driver.deactivate()
        self.get_logger().info("inactive: torque off, bus cycle stopped")
        return super().on_deactivate(state)

    def on_cleanup(self, state: State) -> TransitionCallbackReturn:
        self._release()
        self.get_logger().info("cleaned up: port closed")
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: State) -> TransitionCallbackReturn:
        self.shutdown_driver()
        return TransitionCallbackReturn.SUCCESS

    def shutdown_driver(self) -> None:
        """Stop everything from any state (also used on Ctrl-C)."""
        self._stop_thread()
        if self.driver is not None:
            self.driver.deactivate()
        self._release()

    def _release(self) -> None:
        if self.driver is not None:
            self.estop_early = self.driver.estop_latched
            self.driver.close()
            self.driver = None
        for pub in self._pubs.values():
            self.destroy_lifecycle_publisher(pub)
        self._pubs = {}
        if self._sub is not None:
            self.destroy_subscription(self._sub)
            self._sub = None
        if self._diag_timer is not None:
            self.destroy_timer(self._diag_timer)
            self._diag_timer = None

    def _state(self) -> str:
        # Where rclpy hides the label (rclpy_private), else what this node knows itself.
        known = "unconfigured" if self.driver is None else "active" if self._thread else "inactive"
        return lifecycle_state(self) or known

    def _autostart(self) -> None:
        label = self._state()
        if label == "unconfigured":
            self.trigger_configure()
            label = self._state()
        if label == "inactive":
            self.trigger_activate()
            label = self._state()
        if label == "active" or label == "finalized":
            self.destroy_timer(self._autostart_timer)
            self._autostart_timer = None

    # --- the bus thread ------------------------------------------------------------------
    def _run(self) -> None:
        self.driver.start_pacing()
        while not self._stop.is_set():
            snapshot = self.driver.cycle()
            if snapshot is not None:
                self._publish(snapshot)
            self._stop.wait(self.driver.pace(snapshot is not None))

    def _stop_thread(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None

    def _publish(self, snapshot) -> None:
        stamp = self.get_clock().now().to_msg()
        joints = conv.joint_state(stamp, snapshot.states, self.limits)
        if joints is not None:
            self._pubs["joint_states"].publish(joints)
        extra = {}
        for module_id in snapshot.states:
            flags = p.Status.SILENT if module_id in snapshot.silent else 0
            extra[module_id] = flags | (p.Status.ESTOP if snapshot.estop else 0)
        self._pubs["module_states"].publish(
            conv.module_states(stamp, snapshot.states, extra, snapshot.rx_errors)
        )
        head = snapshot.states.get(1)
        if head is not None:
            v = self.values
            self._pubs["head_range"].publish(
                conv.head_range(
                    stamp, head, v["driver.range_fov"], v["driver.range_min"], v["driver.range_max"]
                )
            )

    # --- commands and services --------------------------------------------------------------
    def _on_command(self, msg: JointState) -> None:
        driver = self.driver
        if driver is None:
            return
        try:
            target = conv.command_target(msg, self.limits)
        except CommandError as exc:
            driver.reject_command()
            self.get_logger().warning(
                f"joint_commands refused ({driver.rejected_commands} so far): {exc}",
                throttle_duration_sec=1.0,
            )
            return
        driver.set_command(target, time.monotonic())

    def _on_estop(self, request, response):
        if self.driver is None:
            self.estop_early = True
            response.message = "e-stop latched; no bus is open"
        else:
            response.message = self.driver.estop()
        response.success = True
        self.get_logger().warning(response.message)
        return response

    def _on_reset_estop(self, request, response):
        if self.driver is None:
            response.success = self.estop_early
            response.message = "e-stop reset" if self.estop_early else "e-stop is not latched"
            self.estop_early = False
        else:
            response.success, response.message = self.driver.reset_estop()
        self.get_logger().info(response.message)
        return response

    def _on_clear_errors(self, request, response):
        if self.driver is None:
            response.success, response.message = False, "not configured"
            return response
        response.success, response.message = self.driver.clear_errors()
        return response

    # --- diagnostics ------------------------------------------------------------------------
    def publish_diagnostics(self) -> None:
        driver = self.driver
        if driver is None:
            return
        self.peers.check(self.get_publishers_info_by_topic(ROBOT_TOPIC), self.get_logger())
        stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(diagnostics_msg(stamp, health.report(driver.view(), self.peers)))


def main(args=None) -> None:
    # The bus thread publishes until close() has stopped it and released the port.
    run_node(
        "bus_driver",
        BusDriverNode,
        args,
        startup_errors=(ProtocolError, CommandError),
        close=lambda node: node.shutdown_driver(),
    )
