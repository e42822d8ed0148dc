"""Pure cores: no module of a package imports rclpy except its rclpy layer.

The rclpy layer of a package is its *_node.py modules, conversions.py (ROS
messages <-> core types), entry_points.py, and the few helpers listed in
RCLPY_HELPERS; every other module is a core, tested directly without ROS. The
scan reads every import statement, also those inside functions.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("snake_analysis", "snake_common", "snake_driver", "snake_gait", "snake_record",
            "snake_sim", "snake_view")  # fmt: skip
RCLPY_LAYER_NAMES = ("conversions.py", "entry_points.py")
RCLPY_HELPERS = {
    "snake_common/node_main.py": "run_node: init, spin, signals and shutdown of a node process",
    "snake_common/ros_params.py": "ParamSpec tables declared on an rclpy node",
    "snake_common/spin_thread.py": "an executor spun in a thread, pausable (rclpy#255/#1123)",
    "snake_common/rclpy_private.py": "rclpy's private API, guarded, in one place",
    "snake_common/graph.py": "node processes and a probe node for tests and benchmarks",
    "snake_common/step_path.py": "rclpy event callbacks of the topics of every sim step",
    "snake_record/node_support.py": "what the recorder and player nodes share",
}


def modules():
    for package in PACKAGES:
        for path in sorted((ROOT / package / package).glob("*.py")):
            yield f"{package}/{path.name}", path


def imported(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def is_core(name: str) -> bool:
    filename = name.split("/")[1]
    return not (
        filename.endswith("_node.py") or filename in RCLPY_LAYER_NAMES or name in RCLPY_HELPERS
    )


CORES = [(name, path) for name, path in modules() if is_core(name)]


def test_the_helper_list_names_existing_modules():
    known = {name for name, _ in modules()}
    assert set(RCLPY_HELPERS) <= known


@pytest.mark.parametrize(("name", "path"), CORES, ids=[name for name, _ in CORES])
def test_a_core_module_does_not_import_rclpy(name, path):
    ros = sorted(m for m in imported(path) if m == "rclpy" or m.startswith("rclpy."))
    assert not ros, f"{name} is a core but imports {', '.join(ros)}"


PRIVATE = (
    "_state_machine",
    "rclpy._",
    "_rclpy_pybind11",
    "._time_source",
    "._clock_sub",
    '"_time_source"',
    '"_clock_sub"',
    "_make_handler",
    "_executor_event",
    "_work_tracker",
    "_tasks_lock",
    "_executor_triggered",
    "_take_subscription",
    "_sigint_gc",
)


def test_private_rclpy_api_is_used_only_in_rclpy_private():
    """Each private use has a guarded fallback there, with the reason beside it."""
    offenders = [
        f"{name}:{n}"
        for name, path in modules()
        if name != "snake_common/rclpy_private.py"
        for n, line in enumerate(path.read_text().splitlines(), 1)
        if any(word in line for word in PRIVATE)
    ]
    assert offenders == []


def test_a_lifecycle_state_rclpy_does_not_expose_is_none():
    from types import SimpleNamespace

    from snake_common.rclpy_private import lifecycle_state

    machine = SimpleNamespace(current_state=(2, "inactive"))
    assert lifecycle_state(SimpleNamespace(_state_machine=machine)) == "inactive"
    assert lifecycle_state(SimpleNamespace()) is None
    assert lifecycle_state(SimpleNamespace(_state_machine=SimpleNamespace())) is None


def test_dropping_a_clock_subscription_rclpy_does_not_expose_changes_nothing():
    from types import SimpleNamespace

    from snake_common.rclpy_private import drop_clock_subscription

    destroyed = []
    node = SimpleNamespace(destroy_subscription=destroyed.append)
    assert not drop_clock_subscription(node)  # no _time_source
    node._time_source = SimpleNamespace(_clock_sub=None)  # use_sim_time false
    assert not drop_clock_subscription(node) and destroyed == []
    node._time_source._clock_sub = "sub"
    assert drop_clock_subscription(node) and destroyed == ["sub"]
    assert node._time_source._clock_sub is None
