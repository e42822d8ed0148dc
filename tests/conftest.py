"""Fixtures shared by every test: an isolated ROS domain and the graph harness."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
# The integration tests here use the packages' unit-test helpers (bag samples, a writer
# with its series): importable whether or not pytest collects those folders in this run.
sys.path.extend(str(d) for d in sorted(Path(__file__).resolve().parent.parent.glob("snake_*/test")))

from harness import Graph
from snake_common.testing import ros_domain  # noqa: F401 - the packages' test/ use it too

REPO = Path(__file__).resolve().parent.parent


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    graph = item.funcargs.get("graph") if hasattr(item, "funcargs") else None
    if graph is not None and report.failed and graph.processes:
        report.sections.append(("node processes", graph.output()))


@pytest.fixture
def graph(request):
    """Start node processes and talk to them; all stopped cleanly at the end."""
    harness = Graph(node_name=f"test_probe_{os.getpid()}")
    try:
        yield harness
    finally:
        harness.finish()


@pytest.fixture
def repo() -> Path:
    return REPO
