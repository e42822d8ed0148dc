"""The laptop commands of README.md and docs/ run as written, so the docs cannot drift.

Shell blocks are fenced ```bash; a marker comment on the line before a block says how:
`<!-- doc-test: skip (reason) -->` not for the laptop (robot PC, docker, the test suite
itself); `<!-- doc-test: until "regex" -->` a long-running node: its first seconds, until
its output matches, then SIGINT (Ctrl-C) to everything the block started, and each must
exit 0. Unmarked blocks run to their end. A file's blocks run in order, as one user in one
terminal would type them: each block in its own bash, after `. ros2_ws/setup.sh` (docs/
pages assume that shell; the README sources it in its own block) and the environment lines
(`. file`, `source file`, `export ...`) of the blocks before it. They run in a scratch directory holding links to the repository's
entries (not its out/), so the README's fixed output paths start empty, on this test
session's own ROS_DOMAIN_ID (conftest.py). Whatever a block leaves running in the
background (the hand-started graph) is stopped with SIGINT, as Ctrl-C would, and must
exit with code 0.
"""

from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

REPO = Path(__file__).resolve().parent.parent
README = REPO / "README.md"
FENCE = re.compile(
    r"(?:<!--\s*doc-test:\s*(?P<marker>.*?)\s*-->\s*\n)?^```(?P<lang>[\w-]*)\n(?P<body>.*?)^```$",
    re.S | re.M,
)
SHELL = {"bash", "sh"}
ENVIRONMENT = re.compile(r"^\s*(\.|source|export)\s")
# After the block: stop its background jobs with SIGINT and require a clean exit of each.
STOP_JOBS = """
__jobs=$(jobs -p)
if [ -n "$__jobs" ]; then
    kill -INT $__jobs 2>/dev/null || true
    for __pid in $__jobs; do
        wait "$__pid" || { echo "doc-test: background job $__pid exited with $?" >&2; exit 97; }
    done
fi
"""
UNTIL = re.compile(r'until "(?P<pattern>.+)"')
UNTIL_TIMEOUT_S = 60.0
DOC_PAGES = sorted((REPO / "docs").glob("*.md"))


@dataclass(frozen=True)
class Block:
    lang: str
    body: str
    marker: str  # "" or the doc-test comment's text
    line: int

    @property
    def laptop(self) -> bool:
        return self.lang in SHELL and not self.marker.startswith("skip")

    @property
    def until(self) -> str | None:
        m = UNTIL.fullmatch(self.marker)
        return m["pattern"] if m else None


def blocks(path: Path) -> list[Block]:
    text = path.read_text()
    return [
        Block(m["lang"], m["body"], m["marker"] or "", text.count("\n", 0, m.start("body")) + 1)
        for m in FENCE.finditer(text)
    ]


def test_every_readme_code_block_is_fenced_with_a_language():
    """An indented block would escape the check below: say what each block is."""
    text = README.read_text()
    inside = False
    for number, line in enumerate(text.splitlines(), start=1):
        if line.startswith("```"):
            inside = not inside
            continue
        assert inside or not line.startswith("    "), f"README.md:{number}: indented code block"
    assert all(b.lang for b in blocks(README)), "a fence without a language"


def test_skips_say_why_and_the_laptop_blocks_are_there():
    found = blocks(README)
    for b in found:
        if b.marker:
            assert re.fullmatch(r"skip \(.+\)", b.marker), f"README.md:{b.line}: {b.marker!r}"
    laptop = [b for b in found if b.laptop]
    joined = "\n".join(b.body for b in laptop)
    for command in ("make demo", ". ros2_ws/setup.sh", "snake-experiment", "recorder",
                    "docs/examples/locomote.py"):  # fmt: skip
        assert command in joined
    assert not any("ros2 run" in b.body or "docker" in b.body for b in laptop)


def scratch_checkout(tmp: Path) -> Path:
    """A directory that looks like the repository (links) without its out/."""
    work = tmp / "checkout"
    work.mkdir()
    for entry in REPO.iterdir():
        if entry.name not in ("out", ".git"):
            (work / entry.name).symlink_to(entry)
    return work


def run_block(block: Block, environment: list[str], cwd: Path, where: str) -> str:
    """Run one block as doc-test's marker says; its output (stdout + stderr)."""
    script = "set -eo pipefail\n" + "\n".join(environment) + "\n" + block.body + STOP_JOBS
    log = cwd / f".doc-test-{block.line}.log"
    with log.open("w") as out:
        proc = subprocess.Popen(["bash", "-c", script], cwd=cwd, env=dict(os.environ,
                                PYTHONUNBUFFERED="1", RCUTILS_LOGGING_BUFFERED_STREAM="0"), stdout=out, stderr=subprocess.STDOUT,
                                start_new_session=True)  # fmt: skip
    try:
        if block.until is not None:
            pattern = re.compile(block.until)
            deadline = time.monotonic() + UNTIL_TIMEOUT_S
            while not pattern.search(log.read_text()) and proc.poll() is None:
                assert time.monotonic() < deadline, f"{where}: no {block.until!r} within " \
                    f"{UNTIL_TIMEOUT_S:g} s:\n{log.read_text()[-4000:]}"  # fmt: skip
                time.sleep(0.1)
            assert pattern.search(log.read_text()), f"{where}: ended before {block.until!r}"
            os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: to every process of the block
        proc.wait(timeout=900)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    output = log.read_text()
    context = f"{where}:\n{block.body}\n--- output\n{output[-6000:]}"
    assert proc.returncode == 0, context
    assert "Traceback" not in output, context
    return output


def run_file(path: Path, cwd: Path, environment: list[str]) -> int:
    """Every laptop block of one file, in order; the number run."""
    ran = 0
    for block in blocks(path):
        if not block.laptop:
            continue
        run_block(block, environment, cwd, f"{path.relative_to(REPO)}:{block.line}")
        environment += [ln for ln in block.body.splitlines() if ENVIRONMENT.match(ln)]
        ran += 1
    return ran


@pytest.mark.integration
def test_the_readmes_laptop_commands_run_as_written(tmp_path):
    work = scratch_checkout(tmp_path)  # ROS_DOMAIN_ID: this session's (conftest)
    assert run_file(README, work, []) >= 3
    # what the blocks promised is there: the experiment's table, the hand-started bag
    assert (work / "out" / "run1" / "summary.json").exists()
    assert (work / "out" / "again" / "summary.json").exists()
    with AnyReader([work / "out" / "manual_bag"]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    for topic in ("/snake/joint_commands", "/snake/joint_states", "/snake/gait_state"):
        assert counts.get(topic, 0) > 0, counts


def test_doc_markers_are_known_and_docs_have_laptop_blocks():
    for page in [README, *DOC_PAGES]:
        for b in blocks(page):
            assert b.marker == "" or b.until or re.fullmatch(r"skip \(.+\)", b.marker), (
                f"{page.name}:{b.line}: unknown doc-test marker {b.marker!r}"
            )
    pages = {p.name for p in DOC_PAGES if any(b.laptop for b in blocks(p))}
    assert {"recorder.md", "kinematic_sim.md", "bus_driver.md"} <= pages


@pytest.mark.integration
@pytest.mark.parametrize(
    "page", [p for p in DOC_PAGES if any(b.laptop for b in blocks(p))], ids=lambda p: p.name
)
def test_the_laptop_commands_of_docs_pages_run_as_written(tmp_path, page):
    work = scratch_checkout(tmp_path)
    assert run_file(page, work, [". ros2_ws/setup.sh"]) >= 1


def eq1(L=0.13, d=0.12, w=0.08, lp=0.05):
    """Eq. (1) with D = d - w (rectangular pipe, eq. 3), from the paper."""
    D = d - w
    return 2 * L * (1 - math.cos(math.asin(D / L))) + 2 * lp


EXAMPLE = REPO / "docs" / "examples" / "locomote.py"


@pytest.mark.integration
def test_the_locomote_example_prints_feedback_and_the_measured_result(graph):
    """Against kinematic_sim + gait_planner as started by hand (real time, closed loop),
    without the recorder: the run happens, and the example says it is not recorded."""
    graph.start("kinematic_sim").wait_for_output("kinematic_sim ready", timeout=30)
    graph.start("gait_planner").wait_for_output("streaming joint_commands", timeout=30)
    res = subprocess.run([sys.executable, str(EXAMPLE), "--cycles", "1"], capture_output=True,
                         text=True, timeout=180)  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "warning: no recorder in /snake: this run is not recorded" in res.stderr
    phases = re.findall(r"^cycle 1 phase (\d):", res.stdout, re.M)
    assert {"1", "2", "3", "4", "5"} <= set(phases)
    fields = dict(re.findall(r"(\w+)=(\S+)", res.stdout))
    assert fields["success"] == "True" and fields["cycles_completed"] == "1"
    assert float(fields["predicted_distance"]) == pytest.approx(eq1(), abs=1e-4)
    assert fields["measured_by"] == "body_state"
    # the sim's dry anchors hold: the measured advance is the prediction's to a few %
    assert float(fields["measured_distance"]) == pytest.approx(eq1(), rel=0.05)


def test_the_locomote_example_without_gait_planner_exits_1_saying_so():
    res = subprocess.run([sys.executable, str(EXAMPLE), "--server-timeout", "1"],
                         capture_output=True, text=True, timeout=60)  # fmt: skip
    assert res.returncode == 1
    assert "no /snake/locomote action server: is gait_planner running?" in res.stderr
    assert "Traceback" not in res.stderr
