"""run_node: the shared main() of the node processes, in real processes."""

import signal
import sys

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
