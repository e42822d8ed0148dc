"""The run hold: when sim time stands still between runs, what the services answer, and the
model status the node reports."""

from __future__ import annotations

import pytest
from snake_common.health import Level
from snake_sim.model import SimConfig, SnakeSim
from snake_sim.model_status import model_report, model_status, real_time_factor
from snake_sim.run_hold import Idle, RunHold
from snake_sim.settings import Mode
from snake_sim.solver_health import SolverHealth
from snake_sim.step_lock import Event, LockSettings, StepLock

REPEAT = 0.05  # s of wall time between repeats of a held state


def test_hold_until_release_holds_the_start_and_repeats_the_held_state():
    hold = RunHold(fast=True, hold_until_release=True)
    assert hold.held and not hold.quiet
    assert hold.idle(now=10.0, clock_sent_at=10.0 - REPEAT / 2, clock_repeat=REPEAT) == Idle.NOTHING
    assert hold.idle(now=10.0, clock_sent_at=10.0 - REPEAT, clock_repeat=REPEAT) == Idle.REPEAT


def test_release_sends_the_held_state_once_more_then_time_moves():
    hold = RunHold(fast=True, hold_until_release=True)
    release = hold.release()
    assert release.message == "released" and release.repeat
    assert not hold.held
    assert hold.idle(10.0, 10.0, REPEAT) == Idle.ADVANCE
    again = hold.release()
    assert again.message == "not held" and not again.repeat


def test_without_hold_until_release_time_moves_at_once():
    hold = RunHold(fast=True, hold_until_release=False)
    assert not hold.held and hold.idle(0.0, 0.0, REPEAT) == Idle.ADVANCE
    assert hold.reset(False) == ""


def test_hold_at_a_runs_end_is_quiet_until_reset_or_release():
    hold = RunHold(fast=True, hold_until_release=False)
    assert hold.hold(12.3456789) == (True, "held at sim time 12.345679 s")
    assert hold.held and hold.quiet
    # quiet: nothing repeated, however long since the last /clock
    assert hold.idle(100.0, 0.0, REPEAT) == Idle.NOTHING
    # released from quiet: nothing sent again (the bag that wanted it is closed)
    release = hold.release()
    assert release == type(release)("released", False)
    hold.hold(1.0)
    # a reset ends the quiet hold; with hold_until_release it waits for ~/release again
    assert hold.reset(True) == "; time held until ~/release"
    assert hold.held and not hold.quiet
    assert hold.idle(100.0, 0.0, REPEAT) == Idle.REPEAT


def test_realtime_mode_is_never_held():
    hold = RunHold(fast=False, hold_until_release=True)
    assert not hold.held
    assert hold.hold(1.0) == (
        False,
        "realtime mode: time follows the wall clock, it cannot be held",
    )
    assert not hold.held and not hold.quiet
    assert hold.reset(True) == "" and not hold.held


@pytest.mark.parametrize(
    ("runaway", "failed", "rejected", "stale", "expected"),
    [
        (False, 0, 0, False, (Level.OK, "running")),
        (False, 0, 0, True, (Level.WARN, "commands stale: holding position")),
        (False, 0, 2, True, (Level.WARN, "joint commands rejected")),
        (False, 1, 2, True, (Level.WARN, "statics solver failed steps")),
        (True, 1, 2, True, (Level.WARN, "friction cannot hold the robot: sliding")),
    ],
)
def test_model_status_names_the_worst_reason(runaway, failed, rejected, stale, expected):
    assert model_status(runaway, failed, rejected, stale) == expected


def test_another_robot_in_the_graph_comes_before_every_other_reason():
    peers = "another node publishes joint_states: /snake/bus_driver (...)"
    assert model_status(True, 1, 2, True, peers) == (Level.WARN, peers)


def test_real_time_factor():
    assert real_time_factor(3.0, 2.0) == "1.500"
    assert real_time_factor(3.0, 0.0) == "0"


def test_model_report_carries_the_counts_the_node_keeps():
    sim = SnakeSim(SimConfig.from_params({}))
    snap = sim.step(0.01)
    lock = StepLock(LockSettings(dt=0.01, command_period=0.01, lock_timeout=1.0,
                                 first_command_timeout=1.0, consumer_timeout=1.0), now=0.0)  # fmt: skip
    lock.advance()
    lock.counts[Event.LOCK_TIMEOUT] = 2
    solver = SolverHealth()
    solver.record(snap.solver.status, snap.solver.iterations)
    level, message, values = model_report(
        Mode.FAST, lock, {"nan": 1, "unknown_joint": 2}, snap, sim.config, solver,
        stale=False, sim_elapsed=0.01, wall_elapsed=0.02,
    )  # fmt: skip
    assert (level, message) == (Level.WARN, "joint commands rejected")
    cfg = sim.config
    assert values["mode"] == "fast" and values["steps"] == 1 and values["sim_time"] == "0.010"
    assert values["real_time_factor"] == "0.500"
    assert values["rejected_commands"] == 3
    assert values["rejected_nan"] == 1 and values["rejected_unknown_joint"] == 2
    assert values["lock_timeouts"] == 2 and values["consumer_timeouts"] == 0
    assert values["pipe"] == f"{cfg.pipe.shape} d={cfg.pipe.diameter}"
    assert values["supply_voltage"] == cfg.limits.voltage
    assert values["wall_contacts"] == int(snap.wall_contact.sum())
    assert values["solver_steps"] == 1
    assert model_report(Mode.FAST, lock, {}, snap, cfg, SolverHealth(), False, 0.0, 0.0)[:2] == (
        Level.OK, "running")  # fmt: skip
