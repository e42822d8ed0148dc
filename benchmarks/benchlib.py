"""What every benchmark module shares: the row format and process CPU time."""

from __future__ import annotations

import os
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
