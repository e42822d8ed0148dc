"""Counting lost messages from the publisher's sequence numbers.

Every DDS writer numbers its samples 1, 2, 3, ...; a reader that sees 7 after 4 has missed two.
This only identifies losses when one publisher feeds the topic (rclpy does not tell which
writer a sample came from), so the recorder asks only then; a number that goes backwards means a
new publisher, and counting starts again from it.
"""

from __future__ import annotations


class SequenceGaps:
    """Messages lost on a topic, from the gaps in their sequence numbers."""

    def __init__(self):
        self.lost = 0
        self._last: int | None = None

    def observe(self, sequence: int) -> int:
        """Take the next received sequence number; return how many were skipped before it."""
        last, self._last = self._last, sequence
        if last is None or sequence <= last:
            return 0
        gap = sequence - last - 1
        self.lost += gap
        return gap

    def restart(self) -> None:
        """The set of publishers changed: the next number starts a new run."""
        self._last = None
