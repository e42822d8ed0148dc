"""kinematic_sim as a process on real DDS: topics, commands, rejection, reset, fast mode."""

import math
import threading

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from harness import wait_until
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, Range
from snake_common.params import joint_names
from snake_common.stamps import seconds
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from snake_msgs.msg import BodyState, ModuleState, ModuleStateArray

pytestmark = pytest.mark.integration

NS = "/snake"
NAMES = joint_names(8)


def command(positions, stamp=None):
    msg = JointState(name=list(NAMES), position=[float(p) for p in positions])
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


def pose(lin1=0.0):
    return [0.0] * 7 + [lin1] + [0.0] * 6


def start(graph, **params):
    proc = graph.start("kinematic_sim", params=params)
    proc.wait_for_output(r"kinematic_sim ready", timeout=30)
    graph.wait_for_topic(f"{NS}/joint_states", timeout=20)
    return proc


def diag_value(msg, key):
    for status in msg.status:
        for kv in status.values:
            if kv.key == key:
                return kv.value
    return None


def test_publishes_every_topic_of_the_robot(graph):
    start(graph)
    js = graph.wait_for_message(f"{NS}/joint_states", JointState, timeout=10)
    assert list(js.name) == NAMES and len(js.position) == 14 and len(js.effort) == 14
    ms = graph.wait_for_message(f"{NS}/module_states", ModuleStateArray, timeout=10)
    assert [m.id for m in ms.modules] == list(range(1, 9))
    assert all(m.supply_voltage == pytest.approx(8.0) for m in ms.modules)
    rng = graph.wait_for_message(f"{NS}/head_range", Range, timeout=10)
    assert rng.radiation_type == Range.INFRARED and rng.max_range > rng.min_range
    # The default pipe end at 2 m is beyond the 0.8 m range: nothing detected (REP 117).
    assert math.isinf(rng.range) and rng.range > 0
    body = graph.wait_for_message(f"{NS}/body_state", BodyState, timeout=10)
    assert body.header.frame_id == "pipe" and len(body.module_positions) == 8
    assert body.head_x == pytest.approx(0.0, abs=1e-9)
    markers = graph.wait_for_message(f"{NS}/markers", MarkerArray, timeout=10)
    assert sum(m.ns == "modules" for m in markers.markers) == 8
    assert all(m.header.frame_id == "pipe" for m in markers.markers)
    diag = graph.wait_for_message("/diagnostics", DiagnosticArray, timeout=10)
    assert diag_value(diag, "mode") == "realtime"


def test_another_publisher_of_joint_states_is_named_on_diagnostics_until_it_goes(graph):
    start(graph)
    probe = graph.node.get_fully_qualified_name()
    pub = graph.publisher(JointState, f"{NS}/joint_states", 10)  # a second robot, as it were

    def others_are(value):
        return lambda m: diag_value(m, "other_robot_publishers") == value

    diag = graph.wait_for_message("/diagnostics", DiagnosticArray, others_are(probe), timeout=15)
    status = next(s for s in diag.status if s.name.startswith("kinematic_sim"))
    assert status.level == DiagnosticStatus.WARN
    assert status.message.startswith(f"another node publishes joint_states: {probe}")
    graph.destroy(pub)
    diag = graph.wait_for_message("/diagnostics", DiagnosticArray, others_are(""), timeout=15)
    assert diag.status[0].level == DiagnosticStatus.OK


def test_a_linear_command_moves_the_head_and_range_follows(graph):
    start(graph, **{"sim.obstacle_x": 0.5, "sim.range_noise": 0.0})
    pub = graph.publisher(JointState, f"{NS}/joint_commands", 10)
    graph.wait_for_topic(f"{NS}/joint_commands")
    wait_until(lambda: graph.node.count_subscribers(f"{NS}/joint_commands") > 0, 10, "sub")
    pub.publish(command(pose(0.03)))
    # Dry floor: the head module (1) slides, the seven behind hold; 0.03 m at 17 mm/s.
    body = graph.wait_for_message(
        f"{NS}/body_state", BodyState, lambda m: m.head_x > 0.03 - 1e-9, timeout=15
    )
    assert body.head_x == pytest.approx(0.03, abs=1e-6)
    rng = graph.wait_for_message(
        f"{NS}/head_range", Range, lambda m: abs(m.range - 0.47) < 1e-6, timeout=10
    )
    assert rng.range == pytest.approx(0.5 - 0.03, abs=1e-6)


@pytest.mark.parametrize(
    "bad, kind",
    [
        (JointState(name=list(NAMES), position=[math.nan] * 14), "not_finite"),
        (JointState(name=[*NAMES[:-1], "lin_99"], position=[0.0] * 14), "unknown_joint"),
        (JointState(name=NAMES[:-1], position=[0.0] * 13), "missing_joint"),
        (JointState(name=list(NAMES), position=[0.0] * 13), "length_mismatch"),
        (JointState(name=list(NAMES), position=[0.0] * 7 + [0.2] + [0.0] * 6), "beyond_limits"),
        (JointState(name=list(NAMES), position=[2.0] + [0.0] * 13), "beyond_limits"),
    ],
)
def test_bad_commands_are_rejected_counted_and_change_nothing(graph, bad, kind):
    proc = start(graph)
    pub = graph.publisher(JointState, f"{NS}/joint_commands", 10)
    wait_until(lambda: graph.node.count_subscribers(f"{NS}/joint_commands") > 0, 10, "sub")
    pub.publish(command(pose(0.01)))
    graph.wait_for_message(
        f"{NS}/module_states",
        ModuleStateArray,
        lambda m: abs(m.modules[0].linear_setpoint - 0.01) < 1e-12,
        timeout=10,
    )
    pub.publish(bad)
    diag = graph.wait_for_message(
        "/diagnostics",
        DiagnosticArray,
        lambda m: diag_value(m, f"rejected_{kind}") == "1",
        timeout=10,
    )
    assert diag.status[0].level == b"\x01"  # WARN
    proc.wait_for_output(rf"joint_commands rejected \({kind}\)", timeout=5)
    states = graph.collect(f"{NS}/module_states", ModuleStateArray, 3, timeout=10)
    for s in states:
        assert s.modules[0].linear_setpoint == pytest.approx(0.01)
        assert all(m.revolute_setpoint == 0.0 for m in s.modules)


def test_stale_commands_make_the_modules_hold_until_a_new_command(graph):
    """sim.command_timeout: a commander that goes silent leaves the robot holding its
    measured position (WATCHDOG_HOLD, a WARN), warned once; a new command ends it."""
    proc = start(graph, **{"sim.command_timeout": 0.5})
    hold = ModuleState.STATUS_WATCHDOG_HOLD
    pub = graph.publisher(JointState, f"{NS}/joint_commands", 10)
    wait_until(lambda: graph.node.count_subscribers(f"{NS}/joint_commands") > 0, 10, "sub")
    pub.publish(command(pose(0.01)))
    held = graph.wait_for_message(
        f"{NS}/module_states", ModuleStateArray, lambda m: m.modules[0].status & hold, timeout=10
    )
    assert all(m.status & hold for m in held.modules)
    diag = graph.wait_for_message(
        "/diagnostics", DiagnosticArray, lambda m: "stale" in m.status[0].message, timeout=10
    )
    assert diag.status[0].level == b"\x01"  # WARN
    proc.wait_for_output(r"joint_commands older than 0.5 s: holding position", timeout=5)
    pub.publish(command(pose(0.002)))
    graph.wait_for_message(
        f"{NS}/module_states",
        ModuleStateArray,
        lambda m: (
            not m.modules[0].status & hold and abs(m.modules[0].linear_setpoint - 0.002) < 1e-12
        ),
        timeout=10,
    )


def set_params(graph, values):
    req = SetParameters.Request()
    for name, value in values.items():
        if isinstance(value, str):
            v = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
        else:
            v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(value))
        req.parameters.append(Parameter(name=name, value=v))
    return graph.call(f"{NS}/kinematic_sim/set_parameters", SetParameters, req)


def test_reset_restores_the_start_pose_and_applies_pipe_and_surface(graph):
    start(graph)
    pub = graph.publisher(JointState, f"{NS}/joint_commands", 10)
    wait_until(lambda: graph.node.count_subscribers(f"{NS}/joint_commands") > 0, 10, "sub")
    pub.publish(command(pose(0.01)))
    graph.wait_for_message(f"{NS}/body_state", BodyState, lambda m: m.head_x > 0.0099)
    result = set_params(graph, {"pipe.surface": "oil", "pipe.slope_deg": 5.0})
    assert all(r.successful for r in result.results)
    refused = set_params(graph, {"pipe.diameter": 0.05})  # a 0.08 m module cannot fit
    assert not refused.results[0].successful
    response = graph.call(f"{NS}/kinematic_sim/reset", Trigger, timeout=10)
    assert response.success, response.message
    assert "oil" in response.message and "viscous" in response.message
    assert "slope 5.0" in response.message
    body = graph.wait_for_message(f"{NS}/body_state", BodyState, timeout=10)
    # Straight again at the start; the old command is gone, so it stays there.
    graph.collect(f"{NS}/body_state", BodyState, 5)
    body = graph.wait_for_message(f"{NS}/body_state", BodyState, timeout=10)
    assert body.head_x == pytest.approx(0.0, abs=1e-9)


def lockstep_run(graph, ramp_s=2.0, total_s=2.5, label="sim"):
    """Fast mode: command lin_1 along a ramp, one command per /clock tick stamped with
    it (the commander the step lock waits for); return body_state head_x per stamp."""
    pub = graph.publisher(JointState, f"{NS}/joint_commands", 10)
    heads: dict[int, float] = {}
    lock = threading.Lock()

    def on_clock(msg):
        t = msg.clock.sec + 1e-9 * msg.clock.nanosec
        pub.publish(command(pose(0.03 * min(t / ramp_s, 1.0)), stamp=msg.clock))

    def on_body(msg):
        with lock:
            heads[msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec] = msg.head_x

    subs = [
        graph.subscription(Clock, "/clock", on_clock, 10),
        graph.subscription(BodyState, f"{NS}/body_state", on_body, 100),
    ]
    # The sim's time stands still until a joint_commands publisher exists (ours).
    graph.start("kinematic_sim", params={"use_sim_time": True}, name=label)
    wait_until(lambda: len(heads) and max(heads) >= total_s * 1e9, 60, "the run to finish")
    for s in subs:
        graph.destroy(s)
    graph.destroy(pub)
    graph.processes[-1].stop()
    with lock:
        return dict(heads)


def test_fast_mode_owns_clock_and_repeats_runs_within_one_percent(graph):
    first = lockstep_run(graph, label="sim_a")
    second = lockstep_run(graph, label="sim_b")
    common = sorted(set(first) & set(second))
    assert len(common) >= 200  # of 250 steps in 2.5 s at 100 Hz, seen in both runs
    # From the very first step: time waits for our first command, so no tick passes
    # before we command (a missed first tick once put the head 0.15 mm apart at 20 ms).
    assert common[0] <= 0.05e9
    for stamp in common:
        a, b = first[stamp], second[stamp]
        assert abs(a - b) <= 0.01 * max(abs(a), 1e-3), stamp
    # The step lock applied each command at its own step: the head followed the ramp
    # (15 mm/s, below the actuator's 17 mm/s at 8 V) to its end, in both runs.
    for run in (first, second):
        assert run[common[-1]] == pytest.approx(0.03, abs=1e-6)


def test_fast_mode_time_waits_for_the_commanders_first_command(graph):
    """A commander that exists but has not commanded holds sim time at one command
    period (where a commander on a sim-time timer first fires), however long it takes;
    its first command then applies from the step it is stamped for."""
    pub = graph.publisher(JointState, f"{NS}/joint_commands", 10)
    clocks = graph.subscribe("/clock", Clock, qos=100)
    heads = graph.subscribe(f"{NS}/body_state", BodyState, qos=100)
    commanding = threading.Event()

    def on_clock(msg):
        if commanding.is_set():
            pub.publish(command(pose(0.01), stamp=msg.clock))

    graph.subscription(Clock, "/clock", on_clock, 10)
    graph.start("kinematic_sim", params={"use_sim_time": True, "sim.hold_until_release": True})
    # The 0.01 s body_state below goes out once. A subscription can meet the sim's
    # publisher before the publisher meets it (DDS discovery is not symmetric), and what
    # is sent meanwhile is lost; only a message heard proves the publisher has met us.
    # So time is held at 0 (its state repeated) until we have heard it.
    wait_until(lambda: len(heads) > 0, 30, "the held start's body_state")
    assert graph.call(f"{NS}/kinematic_sim/release", Trigger, timeout=10).message == "released"
    wait_until(lambda: any(seconds(c.clock) > 0 for c in list(clocks)), 30, "a first step")
    held = len(clocks)
    # The sim repeats the /clock it waits at every 50 ms: 20 repeats are 1 s of wall
    # time, five times sim.lock_timeout, after which it used to step without us.
    wait_until(lambda: len(clocks) >= held + 20, 30, "20 repeated /clock messages")
    assert max(seconds(c.clock) for c in list(clocks)) == pytest.approx(0.01, abs=1e-9)
    commanding.set()
    wait_until(lambda: any(seconds(c.clock) >= 0.5 for c in list(clocks)), 30, "sim time to run")
    by_stamp = {round(seconds(b.header.stamp), 6): b.head_x for b in list(heads)}
    # nothing moved before our first command (the step's interior-point solve leaves
    # numerical dust of ~1e-26 m, far below its 1e-11 m accuracy)
    assert abs(by_stamp[0.01]) < 1e-12
    assert by_stamp[0.02] > 0.0  # which the step from 0.01 s applied


def test_fast_mode_runs_on_when_a_commander_never_commands(graph):
    graph.publisher(JointState, f"{NS}/joint_commands", 10)
    clocks = graph.subscribe("/clock", Clock, qos=100)
    proc = graph.start(
        "kinematic_sim", params={"use_sim_time": True, "sim.first_command_timeout": 1.0}
    )
    # The wait for the first command is bounded (sim.first_command_timeout of wall time),
    # then time runs free: the commander sends nothing, so nothing to wait for per step.
    proc.wait_for_output(r"no joint_commands within 1 s of a publisher appearing", 40)
    wait_until(lambda: any(seconds(c.clock) >= 2.0 for c in list(clocks)), 20, "2 s of sim time")


def test_fast_mode_holds_time_from_the_start_and_a_reset_until_released(graph):
    """sim.hold_until_release: at the start and after ~/reset the clock stands still
    (repeated, with the state) however long it takes, until ~/release."""
    pub = graph.publisher(JointState, f"{NS}/joint_commands", 10)
    clocks = graph.subscribe("/clock", Clock, qos=100)
    heads = graph.subscribe(f"{NS}/body_state", BodyState, qos=100)
    graph.subscription(Clock, "/clock", lambda m: pub.publish(command(pose(0.01), m.clock)), 10)
    graph.start("kinematic_sim", params={"use_sim_time": True, "sim.hold_until_release": True})
    wait_until(lambda: len(clocks) >= 20, 30, "20 /clock messages at the start")
    assert {seconds(c.clock) for c in list(clocks)} == {0.0}
    assert graph.call(f"{NS}/kinematic_sim/release", Trigger, timeout=10).message == "released"
    wait_until(lambda: any(seconds(c.clock) >= 0.3 for c in list(clocks)), 60, "sim time to run")
    response = graph.call(f"{NS}/kinematic_sim/reset", Trigger, timeout=10)
    assert response.success and "held until ~/release" in response.message
    seen, seen_heads = len(clocks), len(heads)
    # 20 repeats (every 50 ms): 1 s of wall time, five times sim.lock_timeout.
    wait_until(lambda: len(clocks) >= seen + 20, 30, "20 repeated /clock messages")
    held = {seconds(c.clock) for c in list(clocks)[seen:]}
    assert len(held) == 1, held  # one time, the reset's
    (t_reset,) = held
    # The repeats (the step to t_reset had the old pose): straight at start_x, still.
    after = list(heads)[seen_heads:][-10:]
    assert len(after) == 10
    assert all(b.head_x == 0.0 and seconds(b.header.stamp) == t_reset for b in after)
    released = graph.call(f"{NS}/kinematic_sim/release", Trigger, timeout=10)
    assert released.success and released.message == "released"
    wait_until(lambda: seconds(clocks[-1].clock) >= t_reset + 0.1, 30, "time to move on")


def test_diagnostics_count_the_solvers_inaccurate_steps_by_status(graph):
    """Clarabel ends many steps of a bending head joint AlmostSolved (within its
    reduced tolerances only, not the program's 1e-12): each is counted, by status."""
    start(graph)
    diag = graph.wait_for_message("/diagnostics", DiagnosticArray, timeout=10)
    assert diag_value(diag, "solver_steps") is not None  # the keys are there from the start
    pub = graph.publisher(JointState, f"{NS}/joint_commands", 10)
    wait_until(lambda: graph.node.count_subscribers(f"{NS}/joint_commands") > 0, 10, "sub")
    pub.publish(command([0.5] + [0.0] * 6 + [0.03] + [0.0] * 6))

    def counted(m):
        inaccurate = int(diag_value(m, "solver_inaccurate_steps") or 0)
        return inaccurate > 0 and diag_value(m, "solver_AlmostSolved") == str(inaccurate)

    diag = graph.wait_for_message("/diagnostics", DiagnosticArray, counted, timeout=30)
    steps = int(diag_value(diag, "solver_steps"))
    assert 0 < int(diag_value(diag, "solver_inaccurate_steps")) <= steps
    # inaccurate is not failed: no warning level for it
    assert diag_value(diag, "solver_failed_steps") == "0"
    assert diag.status[0].level == b"\x00"
    later = graph.wait_for_message(
        "/diagnostics",
        DiagnosticArray,
        lambda m: int(diag_value(m, "solver_steps")) > steps,
        timeout=10,
    )
    # counts of the node's run: they only grow ...
    assert int(diag_value(later, "solver_AlmostSolved")) >= int(
        diag_value(diag, "solver_AlmostSolved")
    )
    # every counted step took interior-point iterations (>= 1 per solve), and the total
    # grows with the steps
    assert int(diag_value(later, "solver_iterations")) > 0
    assert int(diag_value(later, "solver_iterations_total")) >= int(
        diag_value(later, "solver_steps")
    )
    assert int(diag_value(later, "solver_iterations_total")) > int(
        diag_value(diag, "solver_iterations_total")
    )
    # ... until ~/reset starts a new one (a reused graph's next bag counts its own)
    assert graph.call(f"{NS}/kinematic_sim/reset", Trigger, timeout=10).success
    before = int(diag_value(later, "solver_steps"))
    before_iterations = int(diag_value(later, "solver_iterations_total"))
    restarted = graph.wait_for_message(
        "/diagnostics",
        DiagnosticArray,
        lambda m: int(diag_value(m, "solver_steps") or 0) < before,
        timeout=10,
    )
    # the iterations restart with the steps: no more than the new steps can have taken
    # if the old total had carried over, it would be at least before_iterations
    assert int(diag_value(restarted, "solver_iterations_total")) < before_iterations


def test_diagnostics_count_the_active_set_fast_paths_solves(graph):
    """sim.solver = active_set on the node: /diagnostics counts the programs solved
    and those the verified fast path solved; a head bend held still keeps its
    modes, so the fast path takes some of them (the rest fell back to Clarabel)."""
    start(graph, **{"sim.solver": "active_set"})
    pub = graph.publisher(JointState, f"{NS}/joint_commands", 10)
    wait_until(lambda: graph.node.count_subscribers(f"{NS}/joint_commands") > 0, 10, "sub")
    pub.publish(command([0.5] + [0.0] * 13))

    def counted(m):
        return int(diag_value(m, "solver_fast_path_solves_total") or 0) > 0

    diag = graph.wait_for_message("/diagnostics", DiagnosticArray, counted, timeout=30)
    solves = int(diag_value(diag, "solver_solves_total"))
    assert 0 < int(diag_value(diag, "solver_fast_path_solves_total")) <= solves
    assert solves >= int(diag_value(diag, "solver_steps"))  # >= 1 program per step
    assert diag_value(diag, "solver_failed_steps") == "0"


def test_fast_mode_hold_stops_time_silently_until_a_reset(graph):
    """~/hold (a run's end): no step and no repeat after it, so the gait on sim time falls
    silent too and a bag closed now holds everything; ~/reset lets time move on again."""
    pub = graph.publisher(JointState, f"{NS}/joint_commands", 10)
    clocks = graph.subscribe("/clock", Clock, qos=100)
    joints = graph.subscribe(f"{NS}/joint_states", JointState, qos=100)
    graph.subscription(Clock, "/clock", lambda m: pub.publish(command(pose(0.01), m.clock)), 10)
    graph.start("kinematic_sim", params={"use_sim_time": True})
    wait_until(lambda: any(seconds(c.clock) >= 0.3 for c in list(clocks)), 60, "sim time to run")
    response = graph.call(f"{NS}/kinematic_sim/hold", Trigger, timeout=10)
    assert response.success, response.message
    t_held = float(response.message.split("sim time ")[1].split()[0])
    seen_clocks, seen_joints = len(clocks), len(joints)

    def quiet():
        quiet.counts.append(len(clocks) + len(joints))
        return len(quiet.counts) > 25 and quiet.counts[-25] == quiet.counts[-1]

    quiet.counts = []
    # 0.5 s unchanged: ten of the 50 ms repeats a start hold would have sent meanwhile.
    wait_until(quiet, 30, "the sim to fall silent", interval=0.02)
    after = list(clocks)[seen_clocks:]
    assert all(seconds(c.clock) <= t_held for c in after)
    assert len(after) <= 2 and len(joints) - seen_joints <= 2  # only what was on its way
    assert max(seconds(c.clock) for c in clocks) == pytest.approx(t_held, abs=1e-6)
    assert graph.call(f"{NS}/kinematic_sim/reset", Trigger, timeout=10).success
    wait_until(lambda: seconds(clocks[-1].clock) >= t_held + 0.1, 30, "time to move on")
