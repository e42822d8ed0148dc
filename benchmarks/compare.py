"""Same-run comparison of `make bench` figures between a base revision and this tree.

Usage: compare.py BASE [NAME_SUBSTRING ...] [--rounds N] [--head REV] [--keep]
                  [--alias OLD => NEW ...] [--ratios] [--markdown]
       compare.py --from bench-compare.json [--alias ...] [--ratios] [--markdown]

BASE is checked out into a git worktree under /tmp/snake-bench-compare/<commit>
and built there with its own `make build` (its own venv and ros2_ws; a tree kept
with --keep from an earlier call for the same commit is reused). The head is this
tree (built with `make build` too), or with --head REV a second worktree. Then the
selected bench modules (run_all.py's NAME_SUBSTRING selection) run alternating
base, head, base, head, ... (--rounds rounds, at least 2), each run a subprocess
in its own tree with that tree's ros2_ws/setup.sh sourced and nothing of the
other tree in its environment. The runs hold /tmp/snake-bench.lock (flock, or
$SNAKE_BENCH_LOCK), so do not wrap this in flock yourself: it would wait for
itself. Builds run before the lock is taken.

Rows are matched by (benchmark, metric); numbers inside a metric's parentheses
are run-dependent counts ("(0 of 4711 lost)") and match any count; --alias OLD => NEW
(repeatable) matches a base benchmark, or 'benchmark :: metric', that the head
renamed; a name that one run gives twice is told apart by its order ("name
[2]"). With --ratios each row's ratio column (the figure against a limit or
another figure of the same run, e.g. step-locked against alone) is compared as
well, as "<metric> [ratio]": a same-run ratio cancels much of what the load and
a changed physics core do to both its figures. A ratio that is its figure times
one constant in every run of either tree (against a fixed limit) says nothing new,
or is not the same ratio as the other tree's, and is left out. Per metric:
median and range (min..max) over the rounds on each side, ratio = head median /
base median, and the verdict (compare_runs):

  within noise  if |ratio - 1| <= noise, where noise is the larger relative range
                (max - min) / |median| of the two sides' repeats: the head differs
                from the base by no more than two runs of the same tree differ
                from each other;
  head higher / head lower  otherwise (whether that is better depends on the
                metric: read its unit);
  only in base / only in head  the metric exists in one tree only.

The table goes to stdout and as Markdown to ros2_ws/log/bench-compare.md, the
rows (with every round's value and the load average around every run) to
ros2_ws/log/bench-compare.json; --from compares such a file's runs again (other
aliases, --ratios) without running anything.
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:  # run_all's table, as when run_all.py runs a bench
    sys.path.insert(0, str(HERE))
from run_all import fmt, table  # noqa: E402

ROOT = HERE.parent
TREES = Path("/tmp/snake-bench-compare")
COLUMNS = ("benchmark", "metric", "unit", "base", "base range", "head", "head range",
           "head/base", "noise", "verdict")  # fmt: skip


class Verdict(StrEnum):
    """What a metric's head figure is against its base figure."""

    WITHIN_NOISE = "within noise"
    HIGHER = "head higher"
    LOWER = "head lower"
    ONLY_BASE = "only in base"
    ONLY_HEAD = "only in head"
    UNIT_CHANGED = "unit changed"
    NO_VALUE = "no finite value"


@dataclass(frozen=True)
class Summary:
    """A metric's repeats on one side: median, range and their count."""

    median: float
    low: float
    high: float
    count: int

    @property
    def spread(self) -> float:
        """Relative range (max - min) / |median|; 0 for equal repeats."""
        if self.high == self.low:
            return 0.0
        return (self.high - self.low) / abs(self.median) if self.median else math.inf


def summarise(values: Sequence[float]) -> Summary | None:
    """Median and range of the finite values (None when there is none)."""
    finite = [float(v) for v in values if v is not None and math.isfinite(v)]
    if not finite:
        return None
    return Summary(statistics.median(finite), min(finite), max(finite), len(finite))


_PARENS = re.compile(r"\(([^()]*)\)")
_NUMBER = re.compile(r"\d+(?:\.\d+)?")


def metric_key(row: dict) -> tuple[str, str]:
    """(benchmark, metric) with the numbers inside parentheses replaced by '#'."""
    try:
        benchmark, metric = row["benchmark"], row["metric"]
    except (KeyError, TypeError) as exc:
        raise ValueError(f"a bench row needs 'benchmark' and 'metric': {row!r}") from exc
    metric = _PARENS.sub(lambda m: "(" + _NUMBER.sub("#", m.group(1)) + ")", metric)
    return str(benchmark), metric


ALIAS_ARROW = "=>"  # not "=": metric names hold "N=8"


def parse_alias(text: str) -> tuple[str, str]:
    """'OLD => NEW' (a benchmark's name, or 'benchmark :: metric') as a pair."""
    old, sep, new = text.partition(ALIAS_ARROW)
    if not sep or not old.strip() or not new.strip() or (" :: " in old) != (" :: " in new):
        raise ValueError(
            f"an alias is OLD => NEW, both a benchmark or both 'benchmark :: metric': {text!r}"
        )
    return old.strip(), new.strip()


def _renamed(key: tuple[str, str], aliases: dict[str, str]) -> tuple[str, str]:
    full = f"{key[0]} :: {key[1]}"
    if full in aliases:
        benchmark, _, metric = aliases[full].partition(" :: ")
        return benchmark, metric
    return aliases.get(key[0], key[0]), key[1]


RATIO_SUFFIX = " [ratio]"


def _collect(
    runs: Sequence[Sequence[dict]], aliases: dict[str, str], ratios: bool
) -> dict[tuple[str, str], dict]:
    out: dict[tuple[str, str], dict] = {}

    def add(key, unit, value, of=None):
        entry = out.setdefault(key, {"unit": unit, "values": [], "factors": []})
        entry["values"].append(None if value is None else float(value))
        if of:  # a ratio row: how it relates to its figure
            entry["factors"].append(float(value) / float(of))

    for rows in runs:
        seen: dict[tuple[str, str], int] = {}
        for row in rows:
            if not isinstance(row, dict) or "value" not in row:
                raise ValueError(f"a bench row needs a 'value': {row!r}")
            key = metric_key(row)
            # a name a run gives twice (bench_gait's "CPU of gait_planner" per rate)
            # is told apart by its order: "name [2]"
            seen[key] = seen.get(key, 0) + 1
            if seen[key] > 1:
                key = (key[0], f"{key[1]} [{seen[key]}]")
            key = _renamed(key, aliases)
            add(key, row.get("unit"), row["value"])
            if ratios and row.get("ratio") is not None:
                add((key[0], key[1] + RATIO_SUFFIX), "ratio", row["ratio"], of=row["value"])
    return out


def verdict(base: Summary | None, head: Summary | None) -> tuple[float | None, float, Verdict]:
    """Ratio head/base, noise (the larger relative range) and the verdict."""
    if base is None or head is None:
        return None, math.nan, Verdict.NO_VALUE
    noise = max(base.spread, head.spread)
    if head.median == base.median:
        return (1.0 if base.median else None), noise, Verdict.WITHIN_NOISE
    if base.median == 0:
        return None, noise, Verdict.HIGHER if head.median > 0 else Verdict.LOWER
    ratio = head.median / base.median
    if abs(ratio - 1.0) <= noise:
        return ratio, noise, Verdict.WITHIN_NOISE
    return ratio, noise, Verdict.HIGHER if head.median > base.median else Verdict.LOWER


def compare_runs(
    base_runs: Sequence[Sequence[dict]],
    head_runs: Sequence[Sequence[dict]],
    aliases: dict[str, str] | None = None,
    ratios: bool = False,
) -> list[dict]:
    """One row per metric of either side, base's order first, then the head's new ones.

    base_runs and head_runs are one list of bench rows (run_all.py's format) per
    round. aliases renames the base's benchmarks ("old": "new") or single metrics
    ("old bench :: old metric": "new bench :: new metric", the metric as metric_key
    gives it) to the head's names. With ratios, each row's ratio column (its value
    against a limit or a figure of the same run) is compared too, as the metric
    "<metric> [ratio]". Each result row has benchmark, metric, unit,
    base and head (a Summary's fields plus the round values, or None), ratio, noise
    and verdict (see the module docstring for the rule).
    """
    base = _collect(base_runs, aliases or {}, ratios)
    head = _collect(head_runs, {}, ratios)
    rows = []
    for key in [*base, *(k for k in head if k not in base)]:
        b, h = base.get(key), head.get(key)
        if _fixed_factor(b, h):
            continue
        sb = summarise(b["values"]) if b else None
        sh = summarise(h["values"]) if h else None
        ratio, noise = None, math.nan
        if b is None:
            result = Verdict.ONLY_HEAD
        elif h is None:
            result = Verdict.ONLY_BASE
        elif b["unit"] != h["unit"]:
            result = Verdict.UNIT_CHANGED
        else:
            ratio, noise, result = verdict(sb, sh)
        rows.append({
            "benchmark": key[0],
            "metric": key[1],
            "unit": (h or b)["unit"],
            "base": _side(sb, b),
            "head": _side(sh, h),
            "ratio": ratio,
            "noise": None if math.isnan(noise) else noise,
            "verdict": result.value,
        })  # fmt: skip
    return rows


def _fixed_factor(*entries: dict | None) -> bool:
    """A ratio row that is its figure times one constant in every run of either side.

    Against a fixed limit a ratio repeats its figure's line; and when one tree's
    ratio is against a constant and the other's against a figure of the run (an
    alias to another metric), the two are not the same ratio.
    """
    for entry in entries:
        factors = entry.get("factors", []) if entry else []
        complete = factors and len(factors) == len(entry["values"])
        if complete and max(factors) - min(factors) <= 1e-9 * max(abs(f) for f in factors):
            return True
    return False


def _side(summary: Summary | None, entry: dict | None) -> dict | None:
    if entry is None:
        return None
    fields = {"median": None, "low": None, "high": None, "count": 0}
    if summary is not None:
        fields = {k: getattr(summary, k) for k in fields}
    return {**fields, "values": entry["values"]}


def table_rows(rows: list[dict]) -> list[dict]:
    """compare_runs' rows as the table's cells (run_all.fmt formats the numbers)."""

    def span(side):
        return "-" if not side or side["low"] is None else f"{side['low']:.4g}..{side['high']:.4g}"

    return [
        {
            "benchmark": r["benchmark"],
            "metric": r["metric"],
            "unit": r["unit"],
            "base": r["base"] and r["base"]["median"],
            "base range": span(r["base"]),
            "head": r["head"] and r["head"]["median"],
            "head range": span(r["head"]),
            "head/base": r["ratio"],
            "noise": None if r["noise"] is None else f"±{r['noise']:.1%}",
            "verdict": r["verdict"],
        }
        for r in rows
    ]


def markdown(rows: list[dict], columns: Sequence[str] = COLUMNS) -> str:
    """table_rows' cells as a Markdown table (for the docs pages' bench sections)."""
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(fmt(r.get(c)) for c in columns) + " |" for r in rows]
    return "\n".join(lines)


# --- running the benches in two trees (everything below has side effects) ---


def _git(*args: str, cwd: Path = ROOT) -> str:
    return subprocess.run(
        ["git", *args], cwd=cwd, check=True, capture_output=True, text=True
    ).stdout.strip()


def prepare_tree(rev: str) -> Path:
    """A worktree of rev under TREES, built with its own `make build` (reused if kept)."""
    try:
        commit = _git("rev-parse", "--verify", f"{rev}^{{commit}}")
    except subprocess.CalledProcessError as exc:
        raise SystemExit(f"compare: {rev!r} is not a commit of this repository") from exc
    tree = TREES / commit[:12]
    if tree.exists() and not (
        (tree / ".git").exists() and _git("rev-parse", "HEAD", cwd=tree) == commit
    ):
        remove_tree(tree)
    if not tree.exists():
        TREES.mkdir(parents=True, exist_ok=True)
        _git("worktree", "add", "--detach", str(tree), commit)
    build(tree)
    return tree


def build(tree: Path) -> None:
    """`make build` in tree (a no-op when it is built), in an environment of its own."""
    print(f"compare: make build in {tree}", file=sys.stderr, flush=True)
    subprocess.run(["make", "build"], cwd=tree, env=clean_env(), check=True)


def remove_tree(tree: Path) -> None:
    """Remove a worktree made by prepare_tree, its venv and workspace with it."""
    subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT, check=False)
    shutil.rmtree(tree, ignore_errors=True)
    subprocess.run(["git", "worktree", "prune"], cwd=ROOT, check=False)


def clean_env() -> dict[str, str]:
    """This process's environment without any tree's venv, workspace or ROS domain.

    make bench-compare runs with the head's setup.sh sourced; a base run must not
    see the head's packages (nor the head the base's), so every variable that
    setup.sh or the venv sets, and every PATH entry inside a worktree or this tree,
    goes; each run's `. ros2_ws/setup.sh` then sets them for its own tree.
    """
    drop = {"VIRTUAL_ENV", "PYTHONPATH", "AMENT_PREFIX_PATH", "CMAKE_PREFIX_PATH",
            "COLCON_PREFIX_PATH", "LD_LIBRARY_PATH", "SNAKE_WS", "ROS_DOMAIN_ID",
            "PYTHONHOME",
            # the wheels' bootstrapper re-executes Python once with LD_LIBRARY_PATH set
            # and marks it done here; left set, the other tree's Python skips that step
            # and finds no librcl
            "_ROS_WHEELS_BOOTSTRAP_COMPLETE"}  # fmt: skip
    inside = (str(ROOT), str(TREES))
    env = {k: v for k, v in os.environ.items() if k not in drop and not any(p in v for p in inside)}
    path = os.environ.get("PATH", "").split(os.pathsep)
    env["PATH"] = os.pathsep.join(p for p in path if p and not p.startswith(inside))
    return env


def load_average() -> list[float]:
    """The 1, 5 and 15 minute load averages."""
    return [round(x, 2) for x in os.getloadavg()]


def run_benches(tree: Path, names: Sequence[str]) -> dict:
    """run_all.py NAMES in tree with its setup.sh sourced; its rows and the load."""
    out = tree / "ros2_ws" / "log" / "bench.json"
    out.unlink(missing_ok=True)  # a stale file must not pass for this run's rows
    before, started = load_average(), time.monotonic()
    proc = subprocess.run(
        ["bash", "-c", '. ros2_ws/setup.sh && exec python benchmarks/run_all.py "$@"', "bash",
         *names],
        cwd=tree, env=clean_env(), stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    rows = json.loads(out.read_text()) if out.exists() else []
    return {
        "tree": str(tree),
        "returncode": proc.returncode,
        "seconds": round(time.monotonic() - started, 1),
        "load_before": before,
        "load_after": load_average(),
        "rows": rows,
    }


@contextlib.contextmanager
def bench_lock():
    """Hold the machine's benchmark lock (the one `flock /tmp/snake-bench.lock` takes)."""
    path = os.environ.get("SNAKE_BENCH_LOCK", "/tmp/snake-bench.lock")
    with open(path, "a") as handle:
        print(f"compare: waiting for {path}", file=sys.stderr, flush=True)
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def measure(args) -> tuple[dict, dict[str, list[dict]]]:
    """Build both trees, run the benches alternating; the commits and every run."""
    made = []
    try:
        base = prepare_tree(args.base)
        made.append(base)
        if args.head:
            head = prepare_tree(args.head)
            made.append(head)
        else:
            head = ROOT
            build(head)
        commits = {
            "base": _git("rev-parse", "HEAD", cwd=base),
            "head": _git("rev-parse", "HEAD", cwd=head),
            # this tree's uncommitted edits to tracked files are part of its runs
            "head_dirty": bool(_git("status", "--porcelain", "--untracked-files=no", cwd=head)),
        }
        runs: dict[str, list[dict]] = {"base": [], "head": []}
        with bench_lock():
            for round_ in range(args.rounds):
                for side, tree in (("base", base), ("head", head)):
                    print(f"compare: round {round_ + 1}/{args.rounds}, {side} ({tree})",
                          file=sys.stderr, flush=True)  # fmt: skip
                    runs[side].append(run_benches(tree, args.names))
    finally:
        if not args.keep:
            for tree in made:
                remove_tree(tree)
    return commits, runs


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("base", nargs="?", help="base revision (a commit, tag or branch)")
    parser.add_argument("names", nargs="*", help="bench module name substrings (run_all.py)")
    parser.add_argument("--rounds", type=int, default=2, help="runs per side, >= 2 (default 2)")
    parser.add_argument("--head", help="head revision (default: this tree as it is)")
    parser.add_argument("--keep", action="store_true", help="keep the built worktrees")
    parser.add_argument(
        "--ratios",
        action="store_true",
        help="compare each row's ratio column (against a same-run figure) too",
    )
    parser.add_argument(
        "--alias",
        action="append",
        default=[],
        metavar="'OLD => NEW'",
        help="a base benchmark (or 'benchmark :: metric') that the head names NEW",
    )
    parser.add_argument(
        "--from",
        dest="source",
        type=Path,
        help="compare the runs of an earlier bench-compare.json again (no bench runs; "
        "its aliases unless --alias is given)",
    )
    parser.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    args = parser.parse_args(argv)
    if args.rounds < 2:
        parser.error("--rounds must be at least 2: one run has no spread to judge noise by")
    if (args.base is None) == (args.source is None):
        parser.error("give either BASE or --from FILE")
    try:
        aliases = dict(parse_alias(a) for a in args.alias)
    except ValueError as exc:
        parser.error(str(exc))
    if args.source:
        try:
            saved = json.loads(args.source.read_text())
            commits, runs = saved["commits"], saved["runs"]
            aliases = aliases or saved.get("aliases", {})  # as measured, unless given anew
        except (OSError, ValueError, KeyError) as exc:
            parser.error(f"{args.source} is not a bench-compare.json: {exc}")
    else:
        commits, runs = measure(args)
    rows = compare_runs(
        [r["rows"] for r in runs["base"]], [r["rows"] for r in runs["head"]], aliases, args.ratios
    )
    cells = table_rows(rows)
    print(markdown(cells) if args.markdown else table(cells, COLUMNS))
    print(f"base {commits['base']}, head {commits['head']}", file=sys.stderr)
    failed = [f"{side} round {i + 1}" for side, rs in runs.items()
              for i, r in enumerate(rs) if r["returncode"]]  # fmt: skip
    for side, rs in runs.items():
        for r in rs:
            print(f"load average {side}: before {r['load_before']}, after {r['load_after']}, "
                  f"{r['seconds']} s", file=sys.stderr)  # fmt: skip
    if not args.source:
        log = ROOT / "ros2_ws" / "log"
        log.mkdir(parents=True, exist_ok=True)
        (log / "bench-compare.md").write_text(markdown(cells) + "\n")
        (log / "bench-compare.json").write_text(
            json.dumps({"commits": commits, "names": args.names, "aliases": aliases,
                        "runs": runs, "rows": rows}, indent=1)
        )  # fmt: skip
    if failed:
        print(f"compare: bench runs failed: {', '.join(failed)}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
