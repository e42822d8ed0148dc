"""run_node: the shared main() of the node processes, in real processes."""

import os
import signal
import sys
from pathlib import Path

import pytest
from harness import wait_until

NODE = """
import sys, rclpy
from rclpy.node import Node
from snake_common.node_main import run_node
from snake_common.params import ParameterError

class Probe(Node):
    def __init__(self):
        super().__init__("probe")
        if "--bad" in sys.argv:
            raise ParameterError("probe.gain: -1 is below the minimum 0")
        self.done = "--done" in sys.argv
        # Announced from the spinning executor, so a signal after it finds the node built.
        self.create_timer(0.05, lambda: self.get_logger().info("probe up", once=True))

def close(node):
    print("closed", flush=True)
    return 3 if "--fail-close" in sys.argv else 0

run_node("probe", Probe, close=close)
"""


@pytest.mark.integration
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_runs_close_and_exits_0(graph, sig):
    probe = graph.start(sys.executable, "-c", NODE, ros=False)
    probe.wait_for_output("probe up", timeout=20)
    assert probe.stop(sig=sig) == 0
    assert "closed" in probe.output()


@pytest.mark.integration
def test_a_bad_configuration_is_one_line_and_exit_1(graph):
    probe = graph.start(sys.executable, "-c", NODE, "--bad", ros=False)
    wait_until(lambda: not probe.running(), 20, "the probe to exit")
    probe.expected_exit = 1
    assert probe.popen.returncode == 1
    assert "probe: error: probe.gain: -1 is below the minimum 0" in probe.output()


@pytest.mark.integration
def test_done_ends_the_process_and_close_decides_the_code(graph):
    probe = graph.start(sys.executable, "-c", NODE, "--done", "--fail-close", ros=False)
    wait_until(lambda: not probe.running(), 20, "the probe to exit by itself")
    probe.expected_exit = 3
    assert probe.popen.returncode == 3 and "closed" in probe.output()


PARENT = """
import os, subprocess, sys
child = subprocess.Popen(
    [sys.executable, "-c", sys.argv[1]],
    env={**os.environ, "SNAKE_PARENT_PID": str(os.getpid())},
    stdout=open(sys.argv[2], "wb"), stderr=subprocess.STDOUT,
)
print(child.pid, flush=True)
child.wait()
"""


@pytest.mark.integration
def test_a_node_whose_parent_is_killed_closes_and_exits_0(graph, tmp_path):
    log = tmp_path / "probe.log"
    parent = graph.start(sys.executable, "-c", PARENT, NODE, str(log), ros=False)
    pid = int(parent.wait_for_output(r"^(\d+)$", timeout=20).group(1))
    wait_until(lambda: "probe up" in log.read_text(), 20, "the probe to come up")
    parent.expected_exit = -signal.SIGKILL
    parent.send_signal(signal.SIGKILL)

    def gone():
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        # Re-parented to init (or a subreaper) as a zombie until reaped: look at its state.
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1].startswith("Z")

    wait_until(gone, 20, "the orphaned probe to stop")
    text = log.read_text()
    assert "parent process gone" in text and "closed" in text, text
    assert "Traceback" not in text


FLOODED = """
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState
from snake_common.node_main import run_node

class Flooded(Node):
    def __init__(self):
        super().__init__("flooded")
        self.count = 0
        self.create_subscription(JointState, "/flood", self.on_message, 100)

    def on_message(self, _msg):
        self.count += 1
        if self.count == 200:
            print("flooded", flush=True)

run_node("flooded", Flooded)
"""


@pytest.mark.integration
@pytest.mark.parametrize("attempt", range(6))
def test_ctrl_c_while_messages_pour_in_exits_0(graph, attempt):
    """Most of a flooded node's time goes into rclpy converting messages; a Ctrl-C that
    lands there must still be a clean stop (an exception raised into that code came out
    as a RuntimeError and exit 1)."""
    from sensor_msgs.msg import JointState

    publisher = graph.publisher(JointState, "/flood", 100)
    names = [f"joint_{i}" for i in range(200)]
    msg = JointState(name=names, position=[0.1] * 200, velocity=[0.2] * 200)
    probe = graph.start(sys.executable, "-c", FLOODED, ros=False)

    def flood():
        for _ in range(50):
            publisher.publish(msg)
        return "flooded" in probe.output() or not probe.running()

    wait_until(flood, 30, "the flooded node to take 200 messages")
    for _ in range(200):
        publisher.publish(msg)
    probe.send_signal(signal.SIGINT)
    while probe.running():
        publisher.publish(msg)
    probe.assert_clean_exit()
    graph.processes.remove(probe)
