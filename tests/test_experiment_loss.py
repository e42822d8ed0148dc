"""A run that loses messages is a failed run: reported in summary.json, refused, --strict.

The loss is real, not mocked: the recorder process is stopped (SIGSTOP) in the middle of
a friction run whose sim waits for it only sim.consumer_timeout = 20 ms per step, so the
sim steps on and its publishers' histories (depth 10) overflow before the recorder runs
again (SIGCONT). The recorder counts the gaps in their sequence numbers.
"""

import contextlib
import json
import os
import signal
import subprocess
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from harness import wait_until
from rosgraph_msgs.msg import Clock

pytestmark = pytest.mark.integration

STALLED_STEPS = 300  # steps past the stopped recorder: more than its transport buffers hold


def child(parent: int, executable: str) -> int:
    """The pid of parent's child process running `executable`."""
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            argv = (entry / "cmdline").read_bytes().split(b"\0")
        except (OSError, IndexError, ValueError):
            continue
        if ppid == parent and any(a.endswith(executable.encode()) for a in argv[:2]):
            return int(entry.name)
    raise AssertionError(f"no {executable} child of {parent}")


def consumer_timeouts(msg) -> int:
    for status in msg.status:
        for kv in status.values:
            if kv.key == "consumer_timeouts":
                return int(kv.value)
    return -1


def run(*args):
    return subprocess.run(list(args), capture_output=True, text=True, timeout=120)


def test_a_run_with_lost_messages_is_reported_refused_and_fails_strict(graph, tmp_path):
    out = tmp_path / "out"
    stderr = tmp_path / "stderr.txt"
    diagnostics = graph.subscribe("/diagnostics", DiagnosticArray)
    clock = graph.subscribe("/clock", Clock)
    with open(stderr, "w") as err:
        proc = subprocess.Popen(
            [
                "snake-experiment",
                "friction",
                "--speeds",  # three levels per direction: the fewest a fit takes
                "6,9,12",
                "--out",
                str(out),
                "--jobs",
                "1",
                "--param",
                "sim.consumer_timeout:=0.02",
            ],
            stdout=subprocess.DEVNULL,
            stderr=err,
        )
    try:
        # The friction run proper, after its no-load calibration run (its own processes).
        wait_until(lambda: "[friction] head linear joint" in stderr.read_text(), 240, "the profile")
        seen = len(clock)
        wait_until(lambda: len(clock) > seen and clock[-1].clock.sec >= 1, 60, "sim time to run")
        recorder = child(proc.pid, "recorder")
        os.kill(recorder, signal.SIGSTOP)
        try:
            wait_until(
                lambda: any(consumer_timeouts(m) >= STALLED_STEPS for m in list(diagnostics)),
                60,
                f"{STALLED_STEPS} steps past the stopped recorder",
            )
        finally:
            with contextlib.suppress(ProcessLookupError):  # the runner gave up on it
                os.kill(recorder, signal.SIGCONT)
        assert proc.wait(timeout=300) == 1
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=60)
    text = stderr.read_text()
    assert "lost messages" in text and "--allow-loss" in text, text[-2000:]

    summary = json.loads((out / "summary.json").read_text())
    assert summary["analysed"] is False
    warnings = [w for w in summary["warnings"] if w["bag"] == "bag"]
    lost = {w["topic"]: w["count"] for w in warnings if w["kind"] == "lost_messages"}
    assert lost.get("/snake/joint_states", 0) > 0, summary["warnings"]
    (timeouts,) = [w["count"] for w in warnings if w["kind"] == "consumer_timeouts"]
    assert timeouts >= STALLED_STEPS

    info = run("snake-bag", "info", str(out / "bag"))
    assert info.returncode == 0
    assert f"/snake/joint_states {lost['/snake/joint_states']}" in info.stdout

    analysed = run("snake-analyze", "friction", str(out / "bag"), "--allow-loss")
    assert analysed.returncode == 0, analysed.stderr
    assert "message(s) lost on /snake/joint_states" in analysed.stderr
    after = json.loads((out / "summary.json").read_text())
    # That bag's warnings: the 20 ms bound may also have cut the calibration run short.
    assert after["best_model"] and after["warnings"] == warnings

    strict = run("snake-analyze", "friction", str(out / "bag"), "--allow-loss", "--strict")
    assert strict.returncode == 1
