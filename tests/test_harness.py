"""The harness itself, proven with real processes over real DDS."""

import math
import os
import signal
import sys
from pathlib import Path

import pytest
from harness import ProcessError, claim_domain_id, format_param, ros_arguments, wait_until
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from samples import sample_messages

PUBLISHER = str(Path(__file__).parent / "tools" / "publish_samples.py")
LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


def test_session_has_its_own_localhost_domain(ros_domain):
    assert os.environ["ROS_DOMAIN_ID"] == str(ros_domain)
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    # A second claim in the same process gets a different id: ids are exclusive.
    assert claim_domain_id() != ros_domain


def test_ros_arguments_format_parameters_as_rcl_parses_them():
    argv = ros_arguments({"a.b": 1.5, "flag": True, "s": "", "n": 3, "l": [1, 2]}, name="x")
    assert argv == [
        "--ros-args", "-p", "a.b:=1.5", "-p", "flag:=true", "-p", 's:=""',
        "-p", "n:=3", "-p", "l:=[1,2]", "-r", "__node:=x",
    ]  # fmt: skip
    assert format_param("8") == '"8"'  # stays a string, not an int


def test_rcl_reads_formatted_parameters_back_as_the_values_given():
    """rcl's own parser (not a YAML stand-in) on the awkward cases of format_param."""
    import rclpy
    from rclpy.node import Node

    values = {"dash": "-", "word": "on", "mixed": "it's \"q\"\x01é𐀀", "empty": "", "digits": "8",
              "f": 1e16, "i": -3, "b": False, "nan": float("nan")}  # fmt: skip
    context = rclpy.Context()
    rclpy.init(args=ros_arguments(values), context=context)
    try:
        node = Node("fmt", context=context, automatically_declare_parameters_from_overrides=True)
        for key, value in values.items():
            got = node.get_parameter(key).value
            if key == "nan":
                assert math.isnan(got)
            else:
                assert got == value and type(got) is type(value), key
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


@pytest.mark.integration
def test_every_snake_msgs_type_crosses_processes_intact(graph):
    publisher = graph.start(sys.executable, PUBLISHER, ros=False)
    publisher.wait_for_output("published all samples", timeout=20)
    for topic, sent in sample_messages().items():
        received = graph.wait_for_message(topic, type(sent), timeout=10, qos=LATCHED)
        assert received == sent, topic


@pytest.mark.integration
def test_a_crashing_process_is_reported_with_its_output(graph):
    crasher = graph.start(sys.executable, "-c", "raise SystemExit('boom 42')", ros=False)
    wait_until(lambda: not crasher.running(), 10, "the process to exit")
    graph.processes.remove(crasher)  # judged here, not at teardown
    with pytest.raises(ProcessError, match="boom 42"):
        crasher.assert_clean_exit()


@pytest.mark.integration
def test_stop_sends_sigint_and_reads_the_exit_code(graph):
    code = "import signal,sys,time\nsignal.signal(signal.SIGINT, lambda *a: sys.exit(0))\nprint('ready', flush=True)\ntime.sleep(60)"
    sleeper = graph.start(sys.executable, "-c", code, ros=False)
    sleeper.wait_for_output("ready")
    assert sleeper.stop(sig=signal.SIGINT) == 0


def test_wait_until_times_out_with_the_reason():
    with pytest.raises(ProcessError, match="the moon"):
        wait_until(lambda: False, 0.05, "the moon")


def test_nobody_calls_the_apis_spunnode_wraps():
    """rclpy#255: an entity created or destroyed while the spin thread waits races it;
    rclpy#1123: an action answer handled before send_goal_async / get_result_async /
    cancel_goal_async has filed its request is dropped, and its future never completes
    (a fresh-clone run hung that way). SpunNode's methods pause around each, so the
    only code that calls these APIs on a spun node is spin_thread.py, and its own
    test (test_common_spin_thread.py, which exercises SpinThread.paused directly)."""
    import re

    raw = re.compile(
        r"\.(send_goal|get_result|cancel_goal)_async\(|\.paused\(\)"
        r"|graph\.node\.(create_|destroy_)|ActionClient\(graph\.node"
    )
    here = Path(__file__).parent
    root = here.parent
    files = [*here.glob("*.py"), *root.glob("benchmarks/*.py"), *root.glob("snake_*/snake_*/*.py")]
    exempt = {
        root / "snake_common/snake_common/spin_thread.py",
        here / "test_common_spin_thread.py",
    }
    offenders = [
        f"{path.relative_to(root)}:{n}"
        for path in sorted(set(files) - exempt)
        for n, line in enumerate(path.read_text().splitlines(), 1)
        if raw.search(line) and path != Path(__file__)
    ]
    assert offenders == []
