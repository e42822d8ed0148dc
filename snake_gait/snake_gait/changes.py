"""Which gait_planner parameters may change when, and what an accepted change does.

The rules of docs/gait_planner.md ("Changes while a goal runs"), with no ROS: the
node passes the names that changed, whether a goal runs, and a function that
builds the plan the change would give; it gets back a refusal or an Effect.

- IMMEDIATE (the sequencing parameters, supply_voltage): they do not touch the
  plan; taken at once, during a goal too.
- RETIMING (speed_scale, min_phase_s, phase_durations): they only retime the
  cycle; accepted during a goal and used from its next cycle boundary (the
  Sequencer's plan_for_next_cycle builds from the values then).
- everything else (geometry, pattern, curve, preload, rate): refused during a
  goal, taken at once when idle; a new rate restarts the stream's timer.

Every accepted change that touches the plan has been built once, so a value the
gait cannot use is refused with the builder's reason and nothing changes.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from snake_common.params import ParameterError

from snake_gait.errors import GaitError
from snake_gait.params import NODE_SPECS

DURATIONS = "gait.phase_durations"
RATE = "gait.rate_hz"
IMMEDIATE = frozenset({spec.name for spec in NODE_SPECS} | {"supply_voltage"})
RETIMING = frozenset({"gait.speed_scale", "gait.min_phase_s", DURATIONS})


@dataclass(frozen=True)
class Effect:
    """What the node does with an accepted change."""

    replan: bool  # build the stream's plan again from the new values
    restart_stream: bool  # restart the timer at the new gait.rate_hz


def read_durations(value) -> list[float] | None:
    """The gait.phase_durations value as durations, None when unset or [] (from the limits).

    Raises GaitError (a ValueError) for a duration that is not finite, TypeError or
    ValueError for one that is not a number.
    """
    if value is None or len(value) == 0:
        return None
    durations = [float(v) for v in value]
    if not all(math.isfinite(d) for d in durations):
        raise GaitError(f"{DURATIONS}: every duration must be finite")
    return durations


def refusal(changed: Iterable[str], running: bool, build: Callable[[], object]) -> str | None:
    """Why a change of the named parameters is refused now, or None when it may be taken.

    build() builds the plan the proposed values give (for the running goal's
    pattern during a goal); it is called only when the change touches the plan,
    and a GaitError or ParameterError from it is the refusal. An empty `changed`
    (values set to what they were) is checked by building too.
    """
    changed = set(changed)
    if running:
        fixed = sorted(changed - RETIMING - IMMEDIATE)
        if fixed:
            return (
                f"{', '.join(fixed)} cannot change while a locomote goal runs "
                "(it changes the keyframes or the stream); cancel or stop first"
            )
    if changed and changed <= IMMEDIATE:
        return None
    try:
        build()
    except (GaitError, ParameterError) as exc:
        return str(exc)
    return None


def effect(names: Iterable[str], running: bool) -> Effect:
    """What an accepted change of the named parameters does (see the module docstring)."""
    names = set(names)
    if names <= IMMEDIATE:
        return Effect(replan=False, restart_stream=False)
    return Effect(replan=True, restart_stream=RATE in names and not running)
