"""Ctrl-C while a node is still importing (its first second) ends it quietly with 0.

The entry points are snake_common.entry.lazy_main: a quiet handler first, then
the import of the node's module, then run_node's handlers. The signal is sent
at moments seen from outside the process: once rclpy's extension is mapped
(the node module is being imported) and once the node has built its ROS
context (run_node has taken over). Without lazy_main the first is a
KeyboardInterrupt traceback out of an import.
"""

import signal
from pathlib import Path

import pytest
from harness import wait_until

NODES = {
    "gait_planner": {},
    "kinematic_sim": {},
    "bus_driver": {},
    "recorder": {"recorder.output": "bag", "recorder.all": True},
}
# Shared objects whose mapping marks a moment of the start-up, in order.
MOMENTS = {
    "importing": "_rclpy_pybind11",
    "initialising rclpy": "librmw_fastrtps_cpp",
}


def mapped(pid: int, library: str) -> bool:
    try:
        return library in Path(f"/proc/{pid}/maps").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return False


@pytest.mark.integration
@pytest.mark.parametrize("moment", list(MOMENTS))
@pytest.mark.parametrize("executable", list(NODES))
def test_ctrl_c_during_start_up_exits_0_without_a_traceback(graph, tmp_path, executable, moment):
    params = {
        k: str(tmp_path / v) if k.endswith("output") else v for k, v in NODES[executable].items()
    }
    proc = graph.start(executable, params=params)
    library = MOMENTS[moment]
    wait_until(
        lambda: mapped(proc.pid, library) or not proc.running(),
        30,
        f"{executable} to load {library}",
    )
    assert proc.running(), proc.output()
    assert proc.stop(sig=signal.SIGINT) == 0, proc.output()
    assert "Traceback" not in proc.output() and "KeyboardInterrupt" not in proc.output()
