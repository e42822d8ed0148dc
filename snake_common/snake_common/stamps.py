"""builtin_interfaces/Time stamps as numbers, without rclpy.

A stamp is anything with integer `sec` and `nanosec` fields (a message's
header.stamp, rosgraph_msgs/Clock.clock); these helpers are duck-typed so the
cores can use them without importing a message package.
"""

from __future__ import annotations

from typing import Any

NS_PER_S = 1_000_000_000


def seconds(stamp: Any) -> float:
    """The stamp in seconds (float: about 0.2 us resolution at today's epoch)."""
    return stamp.sec + 1e-9 * stamp.nanosec


def nanoseconds(stamp: Any) -> int:
    """The stamp in integer nanoseconds (exact)."""
    return stamp.sec * NS_PER_S + stamp.nanosec


def split_nanoseconds(ns: int) -> tuple[int, int]:
    """(sec, nanosec) of an integer nanosecond time, as a stamp holds them (nanosec < 1e9)."""
    return divmod(int(ns), NS_PER_S)
