"""The player's clock: bag time <-> monotonic wall time under a rate, pauses and steps.

Pure and deterministic: the caller passes `now` (monotonic ns), so tests can drive it.
While running, bag time advances by rate * elapsed wall time from an anchor; pausing freezes
bag time, resuming re-anchors it, so a pause shifts the remaining schedule by its length.
"""

from __future__ import annotations

from snake_record.errors import BagConfigError


class PlaybackClock:
    """The bag time of a wall time at a playback rate, pausable."""

    def __init__(self, start_bag_ns: int, now_ns: int, rate: float = 1.0, paused: bool = False):
        if not rate > 0.0 or rate != rate or rate == float("inf"):
            raise BagConfigError(f"playback rate must be a finite number > 0, not {rate}")
        self.rate = rate
        self._anchor_bag = start_bag_ns
        self._anchor_wall = now_ns
        self._paused = paused

    @property
    def paused(self) -> bool:
        """Whether bag time stands still."""
        return self._paused

    def bag_time(self, now_ns: int) -> int:
        """The bag time that corresponds to wall time now_ns."""
        if self._paused:
            return self._anchor_bag
        return self._anchor_bag + round((now_ns - self._anchor_wall) * self.rate)

    def wall_time(self, bag_ns: int) -> int | None:
        """When (monotonic ns) a message stamped bag_ns is due; None while paused."""
        if self._paused:
            return None
        return self._anchor_wall + round((bag_ns - self._anchor_bag) / self.rate)

    def pause(self, now_ns: int) -> None:
        """Stop bag time at now_ns."""
        if not self._paused:
            self._anchor_bag = self.bag_time(now_ns)
            self._paused = True

    def resume(self, now_ns: int) -> None:
        """Let bag time run on from where it was paused."""
        if self._paused:
            self._anchor_wall = now_ns
            self._paused = False

    def jump(self, bag_ns: int, now_ns: int) -> None:
        """Make bag_ns the current bag time (a step, or the start of another loop)."""
        self._anchor_bag = bag_ns
        self._anchor_wall = now_ns

    def set_rate(self, rate: float, now_ns: int) -> None:
        """Change the rate from now_ns on; BagConfigError if not finite > 0."""
        if not rate > 0.0 or rate == float("inf"):
            raise BagConfigError(f"playback rate must be a finite number > 0, not {rate}")
        self.jump(self.bag_time(now_ns), now_ns)
        self.rate = rate


def parse_remaps(rules: list[str]) -> dict[str, str]:
    """['/a=/b', ...] (or '/a:=/b') -> {'/a': '/b'}; both sides absolute topic names.

    '=' is accepted because `-p player.remap:=[/a:=/b]` is not valid YAML for rcl.
    """
    remaps = {}
    for rule in rules:
        source, sep, target = rule.partition(":=" if ":=" in rule else "=")
        if not sep or not source.startswith("/") or not target.startswith("/"):
            raise BagConfigError(f"remap {rule!r} is not of the form /from=/to")
        remaps[source] = target
    return remaps
