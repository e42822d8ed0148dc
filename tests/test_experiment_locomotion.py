"""snake-experiment locomotion through the real graph: bag, summary, figures, re-analysis, Ctrl-C."""

import json
import math
import os
import signal
import stat
import subprocess

import pytest
from harness import wait_until
from rosbags.highlevel import AnyReader

pytestmark = pytest.mark.integration

TABLE_TOPICS = {
    "/snake/joint_commands",
    "/snake/joint_states",
    "/snake/module_states",
    "/snake/head_range",
    "/snake/gait_state",
    "/snake/body_state",
    "/snake/markers",
    "/clock",
}


def eq1(L=0.13, d=0.12, w=0.08, lp=0.05):
    """Eq. (1) with eq. (3)'s D = d - w, computed here from the paper."""
    D = d - w
    return 2 * L * (1 - math.cos(math.asin(D / L))) + 2 * lp


def run(*args, timeout=240):
    res = subprocess.run(list(args), capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, res.stderr[-3000:]
    return res


OBSTACLE_X = 0.7  # m: the pipe end within the head sensor's 0.8 m over both cycles
RANGE_NOISE = 0.002  # m, the sim's default sensor noise


@pytest.fixture(scope="module")
def locomotion_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("loco") / "out"
    res = run("snake-experiment", "locomotion", "--cycles", "2", "--out", str(out),
              f"--param=sim.obstacle_x:={OBSTACLE_X}")  # fmt: skip
    return out, res


def test_summary_has_the_documented_schema(locomotion_run):
    out, _ = locomotion_run
    s = json.loads((out / "summary.json").read_text())
    assert s["experiment"] == "locomotion"
    assert [c["cycle"] for c in s["cycles"]] == [1, 2]
    for c in s["cycles"]:
        assert {"cycle", "head_advance_m", "predicted_m", "ratio", "source"} <= set(c)
        assert c["source"] == "body_state"
        assert c["predicted_m"] == pytest.approx(eq1(), rel=1e-6)
        # The head moves forward, and by no more than the ideal anchoring allows.
        assert 0.0 < c["head_advance_m"] <= 1.02 * c["predicted_m"]
    assert isinstance(s["parameters"], dict)
    for name in ("joint_time_courses.png", "head_travel.png", "body_snapshots.png"):
        assert name in s["figures"]
        assert (out / name).read_bytes()[:4] == b"\x89PNG"


def test_bag_holds_every_topic_and_opens_in_an_independent_reader(locomotion_run):
    out, _ = locomotion_run
    bag = out / "bag"
    assert (bag / "metadata.yaml").exists()
    with AnyReader([bag]) as reader:
        topics = {c.topic for c in reader.connections}
        assert topics >= TABLE_TOPICS
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert all(counts[t] > 0 for t in TABLE_TOPICS - {"/snake/markers"})


def test_progress_is_shown_on_stderr(locomotion_run):
    _, res = locomotion_run
    assert "cycle 1/2" in res.stderr
    assert "cycle 2/2" in res.stderr


def test_the_run_ends_with_the_per_cycle_table_and_says_what_was_measured(locomotion_run):
    out, res = locomotion_run
    s = json.loads((out / "summary.json").read_text())
    lines = res.stdout.splitlines()
    assert lines[0].startswith("locomotion: head advance per cycle (measured from body_state")
    (total,) = [line.split() for line in lines if line.startswith("total")]
    assert float(total[1]) == pytest.approx(1e3 * s["total_advance_m"], abs=0.05)
    assert float(total[2]) == pytest.approx(2e3 * eq1(), abs=0.05)
    # the progress lines carry the planner's own measurement beside the prediction
    assert "m measured (body_state), " in res.stderr and "done, predicted" not in res.stderr


def test_result_files_are_readable_like_any_file_the_user_makes(locomotion_run):
    out, _ = locomotion_run
    mask = os.umask(0)
    os.umask(mask)
    for name in ["summary.json", *json.loads((out / "summary.json").read_text())["figures"]]:
        assert stat.S_IMODE((out / name).stat().st_mode) == 0o666 & ~mask, name


def test_analysing_the_bag_twice_gives_the_same_result(locomotion_run, tmp_path):
    out, _ = locomotion_run
    bag = out / "bag"
    first = run("snake-analyze", "locomotion", str(bag), "--out", str(tmp_path / "a"))
    run("snake-analyze", "locomotion", str(bag), "--out", str(tmp_path / "b"))
    assert first.stdout == locomotion_run[1].stdout  # the same table as the experiment's
    a = (tmp_path / "a" / "summary.json").read_text()
    assert a == (tmp_path / "b" / "summary.json").read_text()
    # ... and the same as the experiment's own analysis, parameters included.
    assert json.loads(a) == json.loads((out / "summary.json").read_text())


def test_driver_topics_alone_give_the_advance_from_head_range(locomotion_run):
    # The real robot's bag has no body_state: the same bag read without it.
    from snake_analysis.conversions import read_recording

    from snake_analysis import locomotion

    out, _ = locomotion_run
    truth = locomotion.analyse(read_recording(out / "bag"))
    robot = locomotion.analyse(read_recording(out / "bag", ("gait_state", "head_range")))
    assert [r.source for r in robot] == ["head_range", "head_range"]
    # docs/experiments.md: about 1.8 sigma / sqrt(n) per cycle (n readings per
    # +-0.1 s window at 100 Hz); 4 times that as the bound.
    n = 2 * locomotion.RANGE_WINDOW_S * 100 + 1
    bound = 4 * 1.8 * RANGE_NOISE / math.sqrt(n)
    for r, t in zip(robot, truth, strict=True):
        assert abs(r.head_advance_m - t.head_advance_m) < bound


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_stops_the_nodes_and_keeps_the_bag(tmp_path, sig):
    out = tmp_path / "out"
    log = tmp_path / "stderr.txt"
    with open(log, "w") as err:
        proc = subprocess.Popen(
            ["snake-experiment", "locomotion", "--cycles", "5", "--out", str(out)],
            stderr=err,
            stdout=subprocess.DEVNULL,
        )
        try:
            wait_until(lambda: "cycle 1/5" in log.read_text(), 120, "the first cycle")
            proc.send_signal(sig)
            code = proc.wait(60)
        finally:
            if proc.poll() is None:
                proc.kill()
    text = log.read_text()
    assert code == 130, text
    assert ("interrupted" if sig == signal.SIGINT else "terminated") in text.splitlines()[-1]
    assert "Traceback" not in text
    bag = out / "bag"
    with AnyReader([bag]) as reader:
        assert sum(c.msgcount for c in reader.connections if c.topic == "/snake/gait_state") > 0
    for node in ("recorder", "kinematic_sim", "gait_planner"):
        node_log = (out / "logs" / "bag" / f"{node}.log").read_text()
        assert "Traceback" not in node_log, node_log
    # no node outlives the runner (they run in their own sessions)
    ps = subprocess.run(["ps", "-eo", "args"], capture_output=True, text=True).stdout
    assert str(out / "bag") not in ps
