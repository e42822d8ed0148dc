"""summary.json: strict JSON (no NaN), written atomically; schemas in docs/results.md."""

from __future__ import annotations

import json
import math
import os
import tempfile
from enum import StrEnum
from pathlib import Path
from typing import Any

import numpy as np

SCHEMA_VERSION = 1
SUMMARY_FILE = "summary.json"


class Kind(StrEnum):
    """The experiments, each with its analysis (docs/experiments.md): a summary's
    "experiment"."""

    LOCOMOTION = "locomotion"
    FRICTION = "friction"
    RECTILINEAR = "rectilinear"
    STABILITY = "stability"


def plain(value: Any) -> Any:
    """JSON-ready copy: numpy scalars to Python, NaN and infinities to null."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return [plain(v) for v in value.tolist()]
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer, int)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, Path):
        return str(value)
    return value


def _umask() -> int:
    """The process umask; from /proc on Linux, as os.umask can only read it by setting it
    (a race with threads creating files meanwhile)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except OSError:
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_summary(out_dir: Path, summary: dict) -> Path:
    """DIR/summary.json, replaced in one rename so a reader never sees half a file."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    text = json.dumps(plain(summary), indent=2, allow_nan=False) + "\n"
    path = out_dir / SUMMARY_FILE
    fd, tmp = tempfile.mkstemp(dir=out_dir, prefix=".summary.", suffix=".json")
    try:
        # mkstemp makes the file 0600; a result is meant to be shared like any file
        # the user creates (0644 under the usual umask 022)
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def read_summary(out_dir: Path) -> dict:
    """The summary JSON an experiment wrote to out_dir."""
    return json.loads((Path(out_dir) / SUMMARY_FILE).read_text())
