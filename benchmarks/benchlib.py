"""What every benchmark module shares: the row format, process CPU time, the probe graph."""

from __future__ import annotations

import os
import time
from pathlib import Path


def row(benchmark, metric, value, unit, reference, ratio) -> dict:
    """One line of the `make bench` table (see run_all.py)."""
    return {
        "benchmark": benchmark,
        "metric": metric,
        "value": float(value),
        "unit": unit,
        "reference": reference,
        "ratio": None if ratio is None else float(ratio),
    }


def cpu_seconds(pid: int) -> float:
    """User + system CPU time a process has used so far (from /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def paced_publish(pub, msg, rate: float, count: int) -> float:
    """Publish msg count times at rate (busy-waiting: a sleep is too coarse at these
    rates); return the rate achieved."""
    started = time.perf_counter()
    for i in range(count):
        due = started + i / rate
        while time.perf_counter() < due:
            pass
        pub.publish(msg)
    return count / (time.perf_counter() - started)


def probe_graph(node_name: str):
    """A snake_common.graph.Graph (node processes and a probe node, as in the tests) on a
    ROS domain of this process's own, localhost only; end it with graph.finish()."""
    from snake_common.domains import use_own_domain
    from snake_common.graph import Graph

    use_own_domain()
    return Graph(node_name=node_name)
