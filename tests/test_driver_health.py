"""bus_driver's pacing and health cores, tested directly (no ROS).

The pacer and the health policy are pure; BusDriver.view() and the command
watchdog count are tested on a driver with a hand-driven clock against a real
bus_emulator on a pty.
"""

from __future__ import annotations

import dataclasses
import logging
import threading

import pytest
from harness import wait_until
from snake_common.robot_peers import RobotPeers
from snake_driver.bus import BusStats
from snake_driver.commands import JointLimits, Target
from snake_driver.driver import BusDriver, DriverConfig
from snake_driver.health import DriverView, Level, report
from snake_driver.pacing import CyclePacer

from snake_driver import protocol as p

N = 4
LIMITS = JointLimits(N, 1.5708, 0.05, 1.0472, 0.013)


# --- the pacer ----------------------------------------------------------------------------
def test_cycles_on_time_wait_out_the_rest_of_their_period():
    pacer = CyclePacer(0.01, now=0.0)
    # A cycle that took 3 ms waits 7 ms; the next, started at 10 ms and taking 1 ms, waits 9.
    assert pacer.step(0.003, produced=True) == pytest.approx(0.007)
    assert pacer.step(0.011, produced=True) == pytest.approx(0.009)
    assert (pacer.cycles, pacer.overruns) == (2, 0)


def test_an_overrun_is_counted_and_the_schedule_restarts_instead_of_bursting():
    pacer = CyclePacer(0.01, now=0.0)
    assert pacer.step(0.035, produced=True) == 0.0  # 25 ms late: one overrun, no catch-up
    assert pacer.overruns == 1
    # The next cycle is due one period after the late one ended, not at 20 ms.
    assert pacer.step(0.036, produced=True) == pytest.approx(0.009)
    assert pacer.overruns == 1


def test_the_rate_counts_only_cycles_that_produced_a_snapshot():
    pacer = CyclePacer(0.01, now=0.0)
    for k in range(1, 101):
        pacer.step(k * 0.01, produced=k % 4 != 0)  # every 4th: link down
    assert pacer.rate(1.0) == pytest.approx(75.0)
    assert pacer.rate(2.0) == 0.0  # nothing since the previous call


def test_a_period_that_is_not_positive_is_refused():
    with pytest.raises(ValueError, match="positive"):
        CyclePacer(0.0, now=0.0)


# --- the health policy --------------------------------------------------------------------
def state(module_id, status=0):
    return p.ModuleState(module_id, 0.0, 0.0, 0.0, 0.0, 0.1, 7.9, status, 0, 0.2)


def view(**changes) -> DriverView:
    base = DriverView(
        port="/dev/snake_bus",
        baud=1_000_000,
        link_up=True,
        active=True,
        estop=False,
        holding=False,
        ids=tuple(range(1, N + 1)),
        silent=frozenset(),
        states={i: state(i) for i in range(1, N + 1)},
        rx_errors={},
        stats=BusStats(),
        rejected_commands=0,
        command_holds=0,
        link_losses=0,
        reconnects=0,
        overruns=0,
        cycle_rate_hz=100.0,
        cycle_rate_target_hz=100.0,
        wire_limit_hz=500.0,
    )
    return dataclasses.replace(base, **changes)


@pytest.mark.parametrize(
    ("changes", "level", "words"),
    [
        ({}, Level.OK, "commanding"),
        ({"holding": True}, Level.OK, "holding"),
        ({"active": False, "holding": True}, Level.OK, "inactive"),
        ({"estop": True, "active": False}, Level.WARN, "e-stop"),
        ({"silent": frozenset({3}), "estop": True}, Level.ERROR, "silent module(s): 3"),
        ({"link_up": False, "silent": frozenset({3})}, Level.ERROR, "bus adapter lost"),
    ],
)
def test_the_bus_status_names_the_worst_condition(changes, level, words):
    bus = report(view(**changes))[0]
    assert bus.name == "bus_driver: bus"
    assert bus.level is level and words in bus.message


def test_another_robot_in_the_graph_is_a_warning_below_the_buss_errors():
    peers = RobotPeers("/snake/bus_driver")
    peers.update([("bus_driver", "/snake"), ("kinematic_sim", "/snake")])
    bus = report(view(estop=True), peers)[0]
    assert bus.level is Level.WARN and bus.message == peers.message()
    assert bus.values["other_robot_publishers"] == "/snake/kinematic_sim"
    assert report(view(silent=frozenset({3})), peers)[0].level is Level.ERROR
    assert report(view())[0].values["other_robot_publishers"] == ""


def test_each_module_reports_silence_or_its_alert_bits():
    states = {i: state(i) for i in range(1, N + 1)}
    states[2] = state(2, p.Status.TORQUE_ENABLED | p.Status.OVERLOAD | p.Status.WATCHDOG_HOLD)
    statuses = report(view(states=states, silent=frozenset({4})))
    modules = {s.name: s for s in statuses[1:]}
    assert list(modules) == [f"bus_driver: module {i}" for i in range(1, N + 1)]
    m2 = modules["bus_driver: module 2"]
    assert m2.level is Level.WARN
    assert set(m2.message.split(", ")) == {"OVERLOAD", "WATCHDOG_HOLD"}  # not TORQUE_ENABLED
    assert modules["bus_driver: module 4"].level is Level.ERROR
    assert modules["bus_driver: module 1"].level is Level.OK
    assert m2.values["supply_voltage"] == 7.9


def test_the_bus_figures_are_the_views():
    stats = BusStats(rtt_sum=0.006, rtt_count=3, rtt_max=0.004, crc_errors=2)
    values = report(view(stats=stats, command_holds=5, overruns=7, rejected_commands=1))[0].values
    assert values["rtt_mean_ms"] == pytest.approx(2.0)
    assert values["rtt_max_ms"] == pytest.approx(4.0)
    assert (values["command_holds"], values["overruns"], values["crc_errors"]) == (5, 7, 2)
    assert values["rejected_commands"] == 1


# --- the driver: view() under the lock, the command watchdog count --------------------------
class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_view_waits_for_the_lock_a_cycle_holds():
    driver = BusDriver(DriverConfig(), LIMITS, logging.getLogger("test"))
    holding, release, seen = threading.Event(), threading.Event(), []

    def cycle_in_progress():
        with driver.lock:
            holding.set()
            release.wait(10)

    owner = threading.Thread(target=cycle_in_progress)
    owner.start()
    holding.wait(10)
    reader = threading.Thread(target=lambda: seen.append(driver.view()))
    reader.start()
    reader.join(0.3)
    assert not seen, "view() read the driver while another thread held its lock"
    release.set()
    owner.join()
    reader.join(10)
    assert seen and seen[0].link_up is False and seen[0].ids == tuple(range(1, N + 1))


@pytest.fixture
def emulated_driver(graph, tmp_path):
    link = str(tmp_path / "bus")
    graph.start("bus_emulator", "--link", link, "--param", f"robot.module_count:={N}", ros=False)
    wait_until(lambda: (tmp_path / "bus").exists(), 20, "the emulator's pty")
    clock = Clock()
    config = DriverConfig(port=link, command_timeout_s=0.5, reply_timeout_s=0.05)
    driver = BusDriver(config, LIMITS, logging.getLogger("test"), clock=clock)
    driver.open()
    driver.activate()
    try:
        yield driver, clock
    finally:
        driver.deactivate()
        driver.close()


@pytest.mark.integration
def test_a_stream_that_goes_stale_counts_one_command_hold(emulated_driver):
    driver, clock = emulated_driver
    target = Target((0.1,) * (N - 1), (0.0,) * (N - 1))
    clock.now = 1.0
    driver.set_command(target, received=1.0)
    assert driver.cycle().holding is False
    clock.now = 1.4  # within command_timeout_s
    assert driver.cycle().holding is False
    clock.now = 1.6  # 0.6 s after the last command: stale
    assert driver.cycle().holding is True
    clock.now = 2.0
    assert driver.cycle().holding is True  # still the same hold
    assert driver.view().command_holds == 1
    driver.set_command(target, received=2.1)
    clock.now = 2.1
    assert driver.cycle().holding is False
    clock.now = 3.0
    assert driver.cycle().holding is True
    assert driver.view().command_holds == 2


@pytest.mark.integration
def test_a_hold_after_activation_is_not_a_command_hold(emulated_driver):
    driver, clock = emulated_driver
    clock.now = 1.0
    assert driver.cycle().holding is True  # no command yet
    driver.set_command(Target((0.1,) * (N - 1), (0.0,) * (N - 1)), received=1.0)
    driver.cycle()
    clock.now = 1.1
    driver.estop()
    driver.reset_estop()  # a restart: the old command is never sent again
    assert driver.cycle().holding is True
    assert driver.view().command_holds == 0
