"""bus_driver and bus_emulator as real processes over a pseudo-terminal and real DDS."""

from __future__ import annotations

import math
import threading
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from harness import wait_until
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from sensor_msgs.msg import JointState, Range
from snake_common.params import joint_names
from snake_driver.emulator_client import EmulatorControl
from std_srvs.srv import Trigger

from snake_driver import protocol as p
from snake_msgs.msg import ModuleStateArray

pytestmark = pytest.mark.integration

N = 8
NAMES = joint_names(N)
NODE = "/snake/bus_driver"
REV_LIMIT, STROKE = 1.5708, 0.05


class Commander:
    """Publishes joint_commands at 50 Hz from a thread; target None pauses."""

    def __init__(self, graph):
        self.pub = graph.publisher(JointState, "/snake/joint_commands", 10)
        self.target = None
        self.sent = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def command(self, rev, lin, names=NAMES):
        msg = JointState()
        msg.name = list(names)
        msg.position = [float(v) for v in (list(rev) + list(lin))]
        return msg

    def send(self, rev, lin):
        self.pub.publish(self.command(rev, lin))
        self.sent += 1

    def _run(self):
        while not self._stop.wait(0.02):
            if self.target is not None:
                self.send(*self.target)

    def stop(self):
        self._stop.set()
        self._thread.join()


class Rig:
    def __init__(self, graph, tmp_path, emulator_args=(), driver_params=None):
        self.graph = graph
        self.link = str(tmp_path / "snake_bus")
        self.control_path = str(tmp_path / "emu.sock")
        self.emulator = graph.start(
            "bus_emulator",
            "--link",
            self.link,
            "--control",
            self.control_path,
            *emulator_args,
            ros=False,
        )
        self.emulator.wait_for_output(r"/dev/pts/\d+", timeout=20)
        self.emu = EmulatorControl(self.control_path)
        # A long command timeout: a loaded machine must not make the test stream stale.
        params = {"driver.port": self.link, "driver.command_timeout_s": 1.0}
        params.update(driver_params or {})
        self.driver = graph.start("bus_driver", params=params)
        graph.wait_for_service(f"{NODE}/change_state", ChangeState, timeout=20)
        self.commander = Commander(graph)

    def transition(self, transition_id: int) -> bool:
        request = ChangeState.Request()
        request.transition.id = transition_id
        return self.graph.call(f"{NODE}/change_state", ChangeState, request, timeout=20).success

    def state(self) -> str:
        return self.graph.call(f"{NODE}/get_state", GetState, timeout=10).current_state.label

    def activate(self):
        assert self.transition(Transition.TRANSITION_CONFIGURE)
        assert self.transition(Transition.TRANSITION_ACTIVATE)
        assert self.state() == "active"

    def module(self, module_id):
        return self.emu.modules()[module_id - 1]

    def bus_diagnostics(self, predicate=lambda values: True, timeout=10.0) -> dict:
        def match(msg):
            for status in msg.status:
                if status.name == "bus_driver: bus":
                    return predicate({kv.key: kv.value for kv in status.values})
            return False

        msg = self.graph.wait_for_message("/diagnostics", DiagnosticArray, match, timeout=timeout)
        status = next(s for s in msg.status if s.name == "bus_driver: bus")
        return {kv.key: kv.value for kv in status.values}

    def close(self):
        self.commander.stop()


@pytest.fixture
def rig_factory(graph, tmp_path):
    rigs = []

    def make(*emulator_args, **driver_params):
        rig = Rig(graph, tmp_path, emulator_args, driver_params)
        rigs.append(rig)
        return rig

    yield make
    for rig in rigs:
        rig.close()


def near(a, b, tol):
    return all(abs(x - y) <= tol for x, y in zip(a, b, strict=True))


def test_lifecycle_commands_reach_the_modules_and_states_come_back(rig_factory):
    rig = rig_factory()
    assert rig.state() == "unconfigured"
    assert rig.transition(Transition.TRANSITION_CONFIGURE)
    assert rig.state() == "inactive"
    assert not any(m["torque_on"] for m in rig.emu.modules())
    assert rig.transition(Transition.TRANSITION_ACTIVATE)
    wait_until(lambda: all(m["torque_on"] for m in rig.emu.modules()), 5, "torque on")

    rev = [0.05 * k for k in range(1, N)]
    lin = [0.002 * k for k in range(1, N)]
    rig.commander.target = (rev, lin)
    msg = rig.graph.wait_for_message(
        "/snake/joint_states",
        JointState,
        lambda m: near(m.position, rev + lin, 2e-4),
        timeout=15,
    )
    assert list(msg.name) == NAMES
    # The emulated modules hold exactly the quantized setpoints that were commanded.
    for k in range(1, N):
        m = rig.module(k)
        assert m["revolute_setpoint"] == pytest.approx(round(rev[k - 1] / p.ANGLE) * p.ANGLE)
        assert m["linear_setpoint"] == pytest.approx(round(lin[k - 1] / p.POSITION) * p.POSITION)
    states = rig.graph.wait_for_message("/snake/module_states", ModuleStateArray, timeout=5)
    assert [m.id for m in states.modules] == list(range(1, N + 1))
    assert all(m.status & p.Status.TORQUE_ENABLED for m in states.modules)
    assert all(m.supply_voltage == pytest.approx(8.0) for m in states.modules)
    head = rig.graph.wait_for_message("/snake/head_range", Range, timeout=5)
    assert head.radiation_type == Range.INFRARED and head.range == pytest.approx(0.2)
    values = rig.bus_diagnostics(lambda v: float(v["cycle_rate_hz"]) > 50.0)
    assert values["link"] == "up" and int(values["crc_errors"]) == 0

    assert rig.transition(Transition.TRANSITION_DEACTIVATE)
    wait_until(lambda: not any(m["torque_on"] for m in rig.emu.modules()), 5, "torque off")
    assert rig.transition(Transition.TRANSITION_CLEANUP)
    assert rig.state() == "unconfigured"
    # The port is released: a second configure opens it again (exclusive access).
    assert rig.transition(Transition.TRANSITION_CONFIGURE)
    assert rig.transition(Transition.TRANSITION_INACTIVE_SHUTDOWN)
    assert rig.state() == "finalized"


def test_bad_commands_are_refused_counted_and_never_sent(rig_factory):
    rig = rig_factory()
    rig.activate()
    good = ([0.1] * (N - 1), [0.01] * (N - 1))
    rig.commander.target = good
    wait_until(lambda: rig.module(1)["revolute_setpoint"] == pytest.approx(0.1), 10, "good command")
    # The good stream goes on (else it goes stale and the hold takes over).
    bad = [
        ([2.0] + [0.1] * (N - 2), [0.01] * (N - 1), NAMES),  # beyond the revolute limit
        ([0.1] * (N - 1), [0.06] + [0.01] * (N - 2), NAMES),  # beyond the stroke
        ([math.nan] + [0.1] * (N - 2), [0.01] * (N - 1), NAMES),
        ([0.1] * (N - 1), [0.01] * (N - 1), ["rev_9", *NAMES[1:]]),  # unknown joint
        ([0.1] * (N - 2), [0.01] * (N - 1), NAMES[1:]),  # missing joint
    ]
    for rev, lin, names in bad:
        rig.commander.pub.publish(rig.commander.command(rev, lin, names))
    values = rig.bus_diagnostics(lambda v: int(v["rejected_commands"]) >= len(bad))
    assert int(values["rejected_commands"]) == len(bad)
    assert "joint_commands refused" in rig.driver.output()
    for m in rig.emu.modules():
        assert m["limit_violations"] == 0
        for _, r, lin in m["applied"]:
            assert abs(r) <= REV_LIMIT and 0.0 <= lin <= STROKE
    assert rig.module(1)["revolute_setpoint"] == pytest.approx(0.1)  # nothing changed


def test_stale_commands_hold_the_measured_position(rig_factory):
    rig = rig_factory(**{"driver.command_timeout_s": 0.3})
    rig.activate()
    far = [1.2] * (N - 1)
    rig.commander.target = (far, [0.0] * (N - 1))
    # Revolute speed is 1.047 rad/s: stop commanding half-way.
    wait_until(lambda: rig.module(2)["revolute"] > 0.4, 10, "joint moving")
    rig.commander.target = None

    def at_rest_short_of_the_target():
        m = rig.module(2)
        resting = abs(m["revolute"] - m["revolute_setpoint"]) < 1e-3
        return m if resting and m["revolute_setpoint"] < far[0] - 0.1 else None

    m = wait_until(at_rest_short_of_the_target, 10, "module 2 holding short of the target")
    assert 0.4 < m["revolute"] < 1.1
    values = rig.bus_diagnostics(lambda v: v["holding"] == "True")
    assert values["holding"] == "True"
    # The stream stopped once; a loaded machine may add stalls longer than 0.3 s.
    assert int(values["command_holds"]) >= 1
    # The driver keeps sending the hold (the module's own watchdog stays fed) and
    # never the stale target again.
    rig.emu.request("clear_applied")
    rig.graph.collect("/snake/joint_states", JointState, 30, timeout=10)
    applied = rig.module(2)["applied"]
    assert applied and all(abs(rev - far[0]) > 0.1 for _, rev, _ in applied)


def test_estop_latches_torque_off_until_reset(rig_factory):
    rig = rig_factory()
    rig.activate()
    rig.commander.target = ([0.3] * (N - 1), [0.01] * (N - 1))
    wait_until(lambda: rig.module(1)["revolute_setpoint"] == pytest.approx(0.3), 10, "command")
    response = rig.graph.call(f"{NODE}/estop", Trigger)
    assert response.success
    wait_until(lambda: not any(m["torque_on"] for m in rig.emu.modules()), 5, "torque off")
    rig.commander.target = ([0.5] * (N - 1), [0.02] * (N - 1))
    msg = rig.graph.wait_for_message(
        "/snake/module_states",
        ModuleStateArray,
        lambda m: all(s.status & p.Status.ESTOP for s in m.modules),
        timeout=5,
    )
    assert not any(s.status & p.Status.TORQUE_ENABLED for s in msg.modules)
    # Still latched while commands keep coming: no torque, no new setpoint.
    rig.graph.collect("/snake/module_states", ModuleStateArray, 10, timeout=10)
    assert not any(m["torque_on"] for m in rig.emu.modules())
    assert rig.module(1)["revolute_setpoint"] == pytest.approx(0.3)
    rig.commander.target = None
    response = rig.graph.call(f"{NODE}/reset_estop", Trigger)
    assert response.success
    wait_until(lambda: all(m["torque_on"] for m in rig.emu.modules()), 5, "torque back on")
    rig.commander.target = ([0.5] * (N - 1), [0.02] * (N - 1))
    wait_until(lambda: rig.module(1)["revolute_setpoint"] == pytest.approx(0.5), 5, "new command")
    assert not rig.graph.call(f"{NODE}/reset_estop", Trigger).success  # not latched any more


def test_one_percent_corruption_is_counted_and_never_applied(rig_factory):
    rig = rig_factory("--seed", "7")
    rig.activate()
    rig.emu.faults(corrupt_rate=0.01)
    levels = [0.0, 0.1, 0.2, 0.3]
    commanded = {(0.0, 0.0)}
    deadline = time.monotonic() + 4.0
    k = 0
    while time.monotonic() < deadline:
        q = levels[k % len(levels)]
        commanded.add((q, q / 10))
        rig.commander.send([q] * (N - 1), [q / 10] * (N - 1))
        k += 1
        time.sleep(0.02)
    assert rig.driver.running()
    states = rig.graph.collect("/snake/joint_states", JointState, 10, timeout=5)
    assert len(states) == 10
    assert rig.transition(Transition.TRANSITION_DEACTIVATE)
    stats = rig.emu.stats()
    assert stats["corrupted_replies"] > 20 and stats["corrupted_frames_to_modules"] > 5
    values = rig.bus_diagnostics(lambda v: v["active"] == "False")
    timeouts = int(values["timeouts"])
    bad = int(values["crc_errors"]) + int(values["framing_errors"])
    # Each corrupt reply fails its CRC or framing, so its state is missing: a timeout.
    assert timeouts >= stats["corrupted_replies"]
    assert 0 < bad <= stats["corrupted_bytes_to_driver"] + stats["corrupted_replies"]
    # Every module rejects what was corrupted on the way to it (rx_errors).
    for m in rig.emu.modules():
        assert m["rx_errors"] >= stats["corrupted_frames_to_modules"] - 2
        assert m["limit_violations"] == 0
        if m["id"] < N:
            for _, rev, lin in m["applied"]:
                assert any(
                    abs(rev - a) < p.ANGLE and abs(lin - b) < p.POSITION for a, b in commanded
                ), f"module {m['id']} applied a setpoint nobody sent: {rev}, {lin}"


def test_unplug_and_replug_reconnects_and_resumes_from_the_measured_state(rig_factory):
    rig = rig_factory()
    rig.activate()
    a = ([0.2] * (N - 1), [0.005] * (N - 1))
    rig.commander.target = a
    wait_until(lambda: abs(rig.module(1)["revolute"] - 0.2) < 1e-3, 10, "position A")
    rig.commander.target = None
    rig.emu.unplug()
    rig.driver.wait_for_output(r"bus adapter lost", timeout=5)
    # Without setpoints the modules' own watchdog (driver.module_watchdog_s) holds them.
    wait_until(lambda: all(m["watchdog_hold"] for m in rig.emu.modules()), 3, "module watchdogs")
    rig.bus_diagnostics(lambda v: v["link"] == "down")
    # A command while the adapter is out: it must never reach the modules.
    for _ in range(5):
        rig.commander.send([0.9] * (N - 1), [0.03] * (N - 1))
    rig.emu.request("clear_applied")
    replugged = time.monotonic()
    rig.emu.replug()
    rig.driver.wait_for_output(r"reconnected to", timeout=2.0)
    assert time.monotonic() - replugged < 2.0
    rig.graph.collect("/snake/joint_states", JointState, 10, timeout=5)
    for k in range(1, N):
        m = rig.module(k)
        assert m["torque_on"]
        assert m["revolute_setpoint"] == pytest.approx(0.2, abs=2e-3)
        assert all(abs(rev - 0.9) > 0.1 for _, rev, _ in m["applied"])
    rig.commander.target = ([0.4] * (N - 1), [0.01] * (N - 1))
    wait_until(lambda: rig.module(3)["revolute_setpoint"] == pytest.approx(0.4), 5, "new command")
    values = rig.bus_diagnostics(lambda v: v["link"] == "up" and int(v["reconnects"]) >= 1)
    assert int(values["link_losses"]) == 1


def test_an_adapter_replugged_while_inactive_is_reopened_at_activate(rig_factory):
    rig = rig_factory()
    assert rig.transition(Transition.TRANSITION_CONFIGURE)
    rig.emu.unplug()
    assert not rig.transition(Transition.TRANSITION_ACTIVATE)  # nothing to open
    assert rig.state() == "inactive"
    rig.emu.replug()
    assert rig.transition(Transition.TRANSITION_ACTIVATE)
    wait_until(lambda: all(m["torque_on"] for m in rig.emu.modules()), 5, "torque on")
    rig.graph.wait_for_message("/snake/joint_states", JointState, timeout=10)


def test_a_silent_module_is_reported_and_the_others_keep_cycling(rig_factory):
    rig = rig_factory()
    rig.activate()
    rig.emu.faults(silent=[5])

    def module5_error(msg):
        return any(
            s.name == "bus_driver: module 5" and s.level == DiagnosticStatus.ERROR
            for s in msg.status
        )

    rig.graph.wait_for_message("/diagnostics", DiagnosticArray, module5_error, timeout=10)
    rig.commander.target = ([0.25] * (N - 1), [0.0] * (N - 1))
    msg = rig.graph.wait_for_message(
        "/snake/joint_states",
        JointState,
        lambda m: abs(m.position[2] - 0.25) < 1e-3 and abs(m.position[6] - 0.25) < 1e-3,
        timeout=10,
    )
    assert msg is not None
    states = rig.graph.wait_for_message("/snake/module_states", ModuleStateArray, timeout=5)
    flags = {m.id: m.status for m in states.modules}
    assert flags[5] & p.Status.SILENT and not flags[4] & p.Status.SILENT
    values = rig.bus_diagnostics(lambda v: float(v["cycle_rate_hz"]) > 50.0)
    assert float(values["cycle_rate_hz"]) > 50.0
    rig.emu.faults(silent=[])
    rig.graph.wait_for_message(
        "/diagnostics",
        DiagnosticArray,
        lambda m: any(
            s.name == "bus_driver: module 5" and s.level == DiagnosticStatus.OK for s in m.status
        ),
        timeout=10,
    )


@pytest.mark.parametrize("modules", [6, 9])
def test_configure_fails_when_the_bus_does_not_hold_n_modules(rig_factory, modules):
    rig = rig_factory("--param", f"robot.module_count:={modules}")
    assert not rig.transition(Transition.TRANSITION_CONFIGURE)
    assert rig.state() == "unconfigured"
    rig.driver.wait_for_output(r"configure failed: expected modules 1..8", timeout=5)


def test_autostart_comes_up_active_and_bad_parameters_are_refused(rig_factory):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    rig = rig_factory(**{"driver.autostart": True})
    wait_until(lambda: rig.state() == "active", 15, "autostart to reach active")
    rig.graph.wait_for_message("/snake/joint_states", JointState, timeout=10)

    def set_double(name, value):
        request = SetParameters.Request()
        kind = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
        request.parameters = [Parameter(name=name, value=kind)]
        return rig.graph.call(f"{NODE}/set_parameters", SetParameters, request).results[0]

    assert not set_double("driver.range_min", 0.5).successful  # above driver.range_max
    assert not set_double("driver.cycle_rate_hz", -1.0).successful
    assert set_double("driver.cycle_rate_hz", 50.0).successful


def test_a_driver_and_a_sim_in_one_namespace_each_name_the_other(rig_factory):
    # the hand-started graph's mistake: the robot's driver and the simulator side by side
    rig = rig_factory()
    rig.activate()
    sim = rig.graph.start("kinematic_sim")
    sim.wait_for_output(r"kinematic_sim ready", timeout=30)
    values = rig.bus_diagnostics(
        lambda v: v.get("other_robot_publishers") == "/snake/kinematic_sim", timeout=15
    )
    assert values["other_robot_publishers"] == "/snake/kinematic_sim"
    sim.wait_for_output(r"another node publishes joint_states: /snake/bus_driver", timeout=15)
    sim.stop()
    rig.bus_diagnostics(lambda v: v.get("other_robot_publishers") == "", timeout=15)
