"""Warnings of an experiment: what makes a run's data less than whole (docs/results.md).

Read from each bag's own /diagnostics (snake_record.bag_status): messages the recorder
lost per topic (sequence gaps of their publishers), the simulator's lock-step breaks
(commands or consumers it stopped waiting for), and conditions that could not be run
or analysed. They go into summary.json's "warnings" list and at the end of the output;
`--strict` makes any of them exit code 1. A bag with lost messages is not analysed
unless `--allow-loss` says to: a fit across a gap would not say it had one.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from enum import StrEnum
from pathlib import Path


class WarningKind(StrEnum):
    """A warning's "kind" in summary.json (docs/results.md)."""

    LOST_MESSAGES = "lost_messages"
    # kinematic_sim's /diagnostics counters of the same names (docs/kinematic_sim.md)
    LOCK_TIMEOUTS = "lock_timeouts"
    CONSUMER_TIMEOUTS = "consumer_timeouts"
    FIRST_COMMAND_TIMEOUTS = "first_command_timeouts"
    SOLVER_FAILED_STEPS = "solver_failed_steps"
    UNANALYSABLE = "unanalysable"
    UNREADABLE_DIAGNOSTICS = "unreadable_diagnostics"
    ASSUMED_PARAMETERS = "assumed_parameters"
    MISSING_ANCHOR_ROLES = "missing_anchor_roles"


SIM_STATUS = "kinematic_sim: model"
# kinematic_sim's diagnostics counters that are warnings, and what each means.
SIM_COUNTERS = {
    WarningKind.LOCK_TIMEOUTS: "steps taken without the commander's command (not lockstep)",
    WarningKind.CONSUMER_TIMEOUTS: (
        "steps taken before a consumer (the recorder) had taken the last one"
    ),
    WarningKind.FIRST_COMMAND_TIMEOUTS: "a commander that sent no first command in time",
    WarningKind.SOLVER_FAILED_STEPS: ("steps whose statics the solver did not solve (unconverged)"),
}


def bag_warnings(bag: Path) -> list[dict]:
    """The warnings one bag's /diagnostics hold (empty when the run was whole)."""
    from snake_record.bag_status import recorder_losses
    from snake_record.conversions import last_statuses
    from snake_record.errors import BagError

    name = Path(bag).name
    try:
        statuses = last_statuses(bag)
    except BagError as exc:
        return [{"kind": WarningKind.UNREADABLE_DIAGNOSTICS, "bag": name, "message": str(exc)}]
    found = []
    for r in recorder_losses(statuses):
        for topic, count in sorted(r.per_topic.items()):
            found.append(
                {
                    "kind": WarningKind.LOST_MESSAGES,
                    "bag": name,
                    "topic": topic,
                    "count": count,
                    "message": f"{count} message(s) lost on {topic}",
                }
            )
        if r.total and not r.per_topic:
            found.append({"kind": WarningKind.LOST_MESSAGES, "bag": name, "count": r.total,
                          "message": f"{r.total} message(s) lost"})  # fmt: skip
    sim = statuses.get(SIM_STATUS, {})
    for key, meaning in SIM_COUNTERS.items():
        count = int(sim.get(key, 0) or 0)
        if count:
            found.append({"kind": key, "bag": name, "count": count,
                          "message": f"{count} {key.replace('_', ' ')}: {meaning}"})  # fmt: skip
    return found


def unanalysable(failed: Iterable[dict]) -> list[dict]:
    """Warnings for conditions that failed to run (the runner's `failed` entries)."""
    return [
        {"kind": WarningKind.UNANALYSABLE, "bag": f.get("bag", ""), "message": f.get("error", "")}
        for f in failed
    ]


def collect(bags: Sequence[Path], failed: Iterable[dict] = (), read=bag_warnings) -> list[dict]:
    """Every warning of a set of bags and failed conditions, bag by bag (read: a
    bag's warnings, bag_warnings or what a preload.Preload read of it)."""
    found = [w for bag in bags for w in read(bag)]
    return found + unanalysable(failed)


def lossy(warnings: Iterable[dict]) -> list[str]:
    """The bags with lost messages, in order."""
    return list(dict.fromkeys(w["bag"] for w in warnings if w["kind"] == WarningKind.LOST_MESSAGES))


def format_warnings(warnings: Sequence[dict]) -> list[str]:
    """The warnings section as lines for a terminal."""
    if not warnings:
        return ["warnings: none"]
    lines = [f"warnings ({len(warnings)}):"]
    lines += [f"  {w['bag']}: {w['message']}" for w in warnings]
    return lines


class LossRefused(ValueError):
    """A bag lost messages and --allow-loss was not given: no fit across the gap."""

    def __init__(self, message: str, warnings: list[dict]):
        super().__init__(message)
        self.warnings = warnings


def add_arguments(parser) -> None:
    """--strict and --allow-loss, the same for snake-experiment and snake-analyze."""
    parser.add_argument("--strict", action="store_true",
                        help="exit 1 when the run has any warning (lost messages, "
                             "lock-step breaks, unanalysable conditions)")  # fmt: skip
    parser.add_argument("--allow-loss", action="store_true",
                        help="analyse bags with lost messages anyway (the loss stays "
                             "a warning)")  # fmt: skip


def gate(bags: Sequence[Path], failed: Iterable[dict], allow_loss: bool,
         read=bag_warnings) -> list[dict]:  # fmt: skip
    """The warnings of a run; LossRefused when a bag lost messages and that is not allowed."""
    found = collect(bags, failed, read)
    refused = lossy(found)
    if refused and not allow_loss:
        raise LossRefused(
            f"not analysed: {', '.join(refused)} lost messages "
            f"({'; '.join(w['message'] for w in found if w['kind'] == WarningKind.LOST_MESSAGES)}); "
            "--allow-loss analyses them anyway",
            found,
        )
    return found


def report(prog: str, warnings: Sequence[dict], strict: bool, stream) -> int:
    """Print the warnings section; 1 when strict and there is any warning, else 0."""
    for line in format_warnings(warnings):
        print(f"{prog}: {line}", file=stream)
    return 1 if strict and warnings else 0
