"""kinematic_sim's one status on /diagnostics: how bad, and the worst reason first.

Pure (no rclpy): the node passes what it counted and gets the level and message
its diagnostics carry.
"""

from __future__ import annotations

from snake_common.health import Level


def model_status(
    runaway: bool, solver_failed_steps: int, rejected_commands: int, stale: bool
) -> tuple[Level, str]:
    """The level and message of the model's status: the first that holds of a robot
    sliding (friction cannot hold it), failed solver steps, rejected joint commands,
    and stale commands (holding position); else OK, running."""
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
