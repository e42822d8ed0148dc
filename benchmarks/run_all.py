"""Run every benchmarks/bench_*.py and print one table.

Each module defines run() -> list of rows
{"benchmark", "metric", "value", "unit", "reference", "ratio"}; ratio is the
value against a limit or a reference measured in the same run (None if the
figure has no natural reference). Usage: run_all.py [NAME_SUBSTRING ...]
"""

from __future__ import annotations

import importlib.util
import json
import sys
import time
import traceback
from collections.abc import Sequence
from pathlib import Path

HERE = Path(__file__).resolve().parent
COLUMNS = ("benchmark", "metric", "value", "unit", "ratio", "reference")


def load(path: Path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def fmt(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def table(rows: list[dict], columns: Sequence[str] = COLUMNS) -> str:
    """The rows as a plain-text table of the given columns (compare.py has its own)."""
    cells = [[fmt(row.get(c)) for c in columns] for row in rows]
    widths = [
        max(len(c), *(len(r[i]) for r in cells)) if cells else len(c) for i, c in enumerate(columns)
    ]
    line = "  ".join(c.ljust(w) for c, w in zip(columns, widths, strict=True))
    out = [line, "  ".join("-" * w for w in widths)]
    out += ["  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)) for r in cells]
    return "\n".join(out)


def main(argv: list[str]) -> int:
    sys.path.insert(0, str(HERE))  # benchlib
    selected = [
        p for p in sorted(HERE.glob("bench_*.py")) if not argv or any(a in p.stem for a in argv)
    ]
    rows: list[dict] = []
    failed = []
    for path in selected:
        started = time.monotonic()
        print(f"bench: {path.stem} ...", file=sys.stderr, flush=True)
        try:
            rows += load(path).run()
        except Exception:
            failed.append(path.stem)
            traceback.print_exc()
        print(f"bench: {path.stem} took {time.monotonic() - started:.1f} s", file=sys.stderr)
    if not selected:
        print("no benchmarks found under benchmarks/", file=sys.stderr)
    print(table(rows))
    (HERE.parent / "ros2_ws" / "log").mkdir(parents=True, exist_ok=True)
    (HERE.parent / "ros2_ws" / "log" / "bench.json").write_text(json.dumps(rows, indent=1))
    if failed:
        print(f"failed: {', '.join(failed)}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
