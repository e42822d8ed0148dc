"""Each bag read for its analysis as soon as its run has closed it, while others run.

A sweep's analysis reads every bag (its warnings and its recording) and used to
start only after the last run: about a quarter of a second per bag on one
core while the other stood idle, 15 s at the end of the 60-condition sweep.
A Preload reads each bag in a thread of its own as snake-experiment's workers
hand it over; the analysis then takes what was read. The reads are the same
functions on the same closed files, so the results are those of reading at the
end; a read that failed is done again there and fails there as before.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

_DONE = None  # what finish() queues: no more bags


class Preload:
    """Each named read of every bag added, in one background thread, kept by bag."""

    def __init__(self, reads: Mapping[str, Callable[[Path], Any]]):
        self._reads = dict(reads)
        self._todo: queue.Queue[Path | None] = queue.Queue()
        self._kept: dict[tuple[str, Path], Any] = {}
        self._thread = threading.Thread(target=self._run, name="preload", daemon=True)
        self._thread.start()

    def add(self, bag: Path) -> None:
        """Read this closed bag when the thread gets to it (returns at once)."""
        self._todo.put(Path(bag))

    def _run(self) -> None:
        while (bag := self._todo.get()) is not _DONE:
            for name, read in self._reads.items():
                try:
                    self._kept[name, bag] = read(bag)
                except Exception:  # get() reads it again and raises it there
                    continue

    def finish(self) -> None:
        """Wait until every bag added so far has been read (or failed to)."""
        if self._thread.is_alive():
            self._todo.put(_DONE)
            self._thread.join()

    def get(self, name: str, bag: Path) -> Any:
        """What the named read gave for bag; read now if it was not read, or failed."""
        self.finish()
        bag = Path(bag)
        key = (name, bag)
        return self._kept[key] if key in self._kept else self._reads[name](bag)

    def reader(self, name: str) -> Callable[[Path], Any]:
        """get() of one read, as a function of the bag."""
        return lambda bag: self.get(name, bag)
