"""Pytest fixtures every package's test/ folder shares (its conftest.py imports them).

Here rather than in the repository's tests/ so that `colcon test` on the robot
PC, which runs one package's test/ folder alone, needs nothing outside the
installed packages. Imported by tests only: pytest is a test dependency.
"""

from __future__ import annotations

import pytest
from hypothesis import settings

from snake_common.domains import use_own_domain

# No per-example deadline: speed is the benchmarks' to measure, and on a loaded
# machine (or the first example, which pays for lazy imports) a deadline fails
# tests whose result is right. A test's own @settings still overrides it.
settings.register_profile("snake", deadline=None)
settings.load_profile("snake")


@pytest.fixture(scope="session", autouse=True)
def ros_domain() -> int:
    """One ROS_DOMAIN_ID per test session (and per xdist worker), localhost only.

    A unit test that creates an rclpy node then never meets another session's
    nodes, nor the robot's graph when it runs on the robot PC.
    """
    # Every conftest imports this fixture, and pytest keeps one instance per conftest:
    # use_own_domain claims once per process, so a session over several folders has one.
    return use_own_domain()
