"""kinematic_sim's one status on /diagnostics: how bad, the worst reason first, and its values.

Pure (no rclpy): the node passes what it counted and gets the level, message
and key-value pairs its diagnostics carry (docs/kinematic_sim.md, "Diagnostics").
"""

from __future__ import annotations

from collections.abc import Mapping

from snake_common.health import Level
from snake_common.robot_peers import RobotPeers

from snake_sim.model import SimConfig, Snapshot
from snake_sim.solver_health import SolverHealth
from snake_sim.step_lock import Event, StepLock


def model_status(
    runaway: bool,
    solver_failed_steps: int,
    rejected_commands: int,
    stale: bool,
    peers: str = "",
) -> tuple[Level, str]:
    """The level and message of the model's status: the first that holds of another
    node publishing the robot's measurements (peers, RobotPeers.message), a robot
    sliding (friction cannot hold it), failed solver steps, rejected joint commands,
    and stale commands (holding position); else OK, running."""
    if peers:
        return Level.WARN, peers
    if runaway:
        return Level.WARN, "friction cannot hold the robot: sliding"
    if solver_failed_steps:
        return Level.WARN, "statics solver failed steps"
    if rejected_commands:
        return Level.WARN, "joint commands rejected"
    if stale:
        return Level.WARN, "commands stale: holding position"
    return Level.OK, "running"


def real_time_factor(sim_elapsed: float, wall_elapsed: float) -> str:
    """Sim time over wall time since the run began, as diagnostics carry it ("0" before
    any wall time has passed)."""
    return f"{sim_elapsed / wall_elapsed:.3f}" if wall_elapsed > 0 else "0"


def model_report(
    mode: str,
    lock: StepLock,
    rejected: Mapping[str, int],
    snap: Snapshot,
    config: SimConfig,
    solver: SolverHealth,
    stale: bool,
    sim_elapsed: float,
    wall_elapsed: float,
    peers: RobotPeers | None = None,
) -> tuple[Level, str, dict]:
    """The model status (model_status) and its values on /diagnostics: the mode, sim
    time and steps, the real-time factor since the run began, rejected commands (in
    all and per reason), the lock's timeouts, the actuators and walls of this step,
    the configuration's supply, pipe and friction model, and the solver's counts."""
    total = sum(rejected.values())
    peers = peers or RobotPeers("")
    level, message = model_status(snap.runaway, solver.failed_steps, total, stale, peers.message())
    values = {
        "mode": str(mode),
        "sim_time": f"{lock.time:.3f}",
        "steps": lock.steps,
        "real_time_factor": real_time_factor(sim_elapsed, wall_elapsed),
        "rejected_commands": total,
        "lock_timeouts": lock.counts[Event.LOCK_TIMEOUT],
        "consumer_timeouts": lock.counts[Event.CONSUMER_TIMEOUT],
        "first_command_timeouts": lock.counts[Event.FIRST_COMMAND_TIMEOUT],
        **{f"rejected_{kind}": count for kind, count in sorted(rejected.items())},
        "overloaded_actuators": int(snap.overload.sum()),
        "wall_contacts": int(snap.wall_contact.sum()),
        "head_x": f"{snap.head_x:.4f}",
        "supply_voltage": config.limits.voltage,
        "pipe": f"{config.pipe.shape} d={config.pipe.diameter}",
        "friction_model": config.friction.model,
        **solver.values(),
        "other_robot_publishers": peers.value(),
    }
    return level, message, values
