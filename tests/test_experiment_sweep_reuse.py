"""A stability sweep on one reused graph gives what fresh processes per condition give.

The same conditions run twice through snake-experiment with one worker: once on
one set of node processes reset between conditions (the default), once with
--fresh-graphs (new processes per condition, the reference). The sim is
deterministic (sim.seed; two fresh runs of a condition give bitwise the same
summary). A reset condition starts from the state a fresh graph starts from:
straight at sim.start_x, the gait holding straight, and the sim's time held
from the reset until the goal is accepted (sim.hold_until_release), as a fresh
graph's goal is accepted at time 0. On the 30 deg slope the straight robot
slides from its first step, so a step more or less before the goal would show.
What differs is the absolute sim time (the reused clock goes on across resets).
The gait runs a goal on the time since it began, counted in integer nanoseconds
(snake_gait.stream), so its commands are the fresh graph's bit for bit; before,
float seconds of the absolute time rounded differently (4e-15 rad), and the
contact model grew that to 2 micrometres on the level circular pipe, past this
test's tolerance. What is left (1e-9 m and less, seen) stays well inside TOL_M:
the results must agree to TOL_M, one hundredth of the measurement's resolution
(the paper's 1/6 mm), the verdicts and slip counts exactly, and each bag's
first pose must be the fresh bag's, bit for bit.
"""

import json
import subprocess

import numpy as np
import pytest
from snake_analysis.conversions import read_recording
from snake_analysis.stability import DIC_RESOLUTION_M
from snake_common.params import SHARED, resolve

pytestmark = pytest.mark.integration

# Two pipes x two slopes, one curve: the second condition changes the slope, the third
# the pipe and the slope back, so each reset has to take new sim parameters.
SWEEP = ["--pipes", "rectangular,circular", "--slopes", "0,30", "--voltages", "8",
         "--curves", "cycloid"]  # fmt: skip
TOL_M = 0.01 * DIC_RESOLUTION_M


def sweep(out, *extra):
    res = subprocess.run(
        ["snake-experiment", "stability", *SWEEP, "--workers", "1", "--out", str(out), *extra],
        capture_output=True,
        text=True,
        timeout=1200,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads((out / "summary.json").read_text()), res.stderr


def close(key: str, a, b) -> bool:
    """Equal, or for a displacement (m or mm by its key) within TOL_M."""
    if isinstance(a, bool) or not isinstance(a, float | int) or isinstance(b, bool):
        return a == b
    scale = 1e3 if key.endswith("_mm") or key in ("module_displacement_mm",) else 1.0
    return abs(a - b) <= TOL_M * scale


def assert_same_condition(reused: dict, fresh: dict) -> None:
    assert reused.keys() == fresh.keys()
    for key, value in fresh.items():
        if isinstance(value, dict):
            assert value.keys() == reused[key].keys(), key
            for k, v in value.items():
                assert close(key, reused[key][k], v), (fresh["bag"], key, k, reused[key][k], v)
        elif isinstance(value, list):
            assert len(value) == len(reused[key]), (fresh["bag"], key)
        else:
            assert close(key, reused[key], value), (fresh["bag"], key, reused[key], value)


def first_body(bag):
    rec = read_recording(bag, {"body_state", "gait_state"})
    return rec, rec.body.positions[0], rec.body.t[0]


@pytest.mark.timeout(2400)  # eight runs of 16 s sim time each, on a shared 2-core machine
def test_a_reused_graph_gives_the_fresh_results_and_resets_between_conditions(tmp_path):
    reused, log = sweep(tmp_path / "reused")
    fresh, _ = sweep(tmp_path / "fresh", "--fresh-graphs")
    # One set of processes: every condition after the first was a reset, not a start.
    assert log.count("resetting the graph") == 3 and log.count("starting nodes") == 1
    names = [c["bag"] for c in fresh["conditions"]]
    assert [c["bag"] for c in reused["conditions"]] == names and len(names) == 4
    for r, f in zip(reused["conditions"], fresh["conditions"], strict=True):
        assert_same_condition(r, f)
    # Each bag's own accounting: no loss, no lockstep break, in either way of running.
    assert reused["warnings"] == [] and fresh["warnings"] == []

    # A reset really resets: every reused bag starts as the fresh one does, straight at
    # sim.start_x, with the gait idle, although its sim time goes on from the last bag.
    length = resolve({}, SHARED)["robot.module_length"]
    last_end = -np.inf
    for name in names:
        rec_r, pose_r, t_r = first_body(tmp_path / "reused" / name)
        rec_f, pose_f, t_f = first_body(tmp_path / "fresh" / name)
        np.testing.assert_array_equal(pose_r, pose_f)
        # Straight, the head's front at sim.start_x = 0: centres at -L/2, -3L/2, ...
        assert rec_r.body.head_x[0] == 0.0
        assert np.all(pose_r[:, 1] == 0.0), "not straight"
        centres = -length * (np.arange(len(pose_r)) + 0.5)
        np.testing.assert_allclose(pose_r[:, 0], centres, rtol=0, atol=1e-12)
        assert rec_r.gait.cycle[0] == 0 and not rec_r.gait.anchored[0].any()
        assert t_f < 1.0  # a fresh graph's bag starts at sim time 0
        # The reused clock is monotonic: this bag starts no earlier than the last ended.
        # Equal: the last run ended held (kinematic_sim ~/hold, its final state at the held
        # time in its bag) and the reset state is published at that same time.
        assert t_r >= last_end
        last_end = rec_r.body.t[-1]
        # Its own parameters and condition, as a fresh bag's.
        assert rec_r.parameters == rec_f.parameters
        assert rec_r.condition == rec_f.condition
