"""preload.Preload: each bag read in the background as it is added, the analysis
given what was read, and a read that failed done again where the analysis asks."""

from __future__ import annotations

import threading
from pathlib import Path

import pytest
from snake_analysis.preload import Preload


class Reads:
    """A read that records where and how often it ran; it fails for bags named bad*."""

    def __init__(self):
        self.calls: list[tuple[Path, str]] = []
        self.seen = threading.Event()

    def __call__(self, bag: Path):
        self.calls.append((bag, threading.current_thread().name))
        self.seen.set()
        if bag.name.startswith("bad"):
            raise ValueError(f"{bag.name} does not read")
        return {"bag": bag.name}


def test_a_bag_is_read_in_the_background_once_and_given_to_the_analysis():
    reads = Reads()
    preload = Preload({"recording": reads})
    preload.add(Path("/runs/a"))
    assert reads.seen.wait(10), "the bag was not read after add()"
    assert reads.calls == [(Path("/runs/a"), "preload")]
    assert preload.get("recording", Path("/runs/a")) == {"bag": "a"}
    assert len(reads.calls) == 1  # not read again


def test_every_named_read_of_every_bag_added_is_kept():
    first, second = Reads(), Reads()
    preload = Preload({"warnings": first, "recording": second})
    bags = [Path(f"/runs/{n}") for n in "abc"]
    for bag in bags:
        preload.add(bag)
    read = preload.reader("warnings")
    assert [read(b)["bag"] for b in bags] == ["a", "b", "c"]  # finish() waited for all
    assert [b for b, _ in first.calls] == bags and [b for b, _ in second.calls] == bags
    assert {t for _, t in first.calls + second.calls} == {"preload"}


def test_a_read_that_failed_is_done_again_and_raises_where_the_analysis_asks():
    reads = Reads()
    preload = Preload({"recording": reads})
    preload.add(Path("/runs/bad"))
    with pytest.raises(ValueError, match="bad does not read"):
        preload.get("recording", Path("/runs/bad"))
    assert [t for _, t in reads.calls] == ["preload", threading.current_thread().name]


def test_a_bag_never_added_is_read_when_asked():
    reads = Reads()
    preload = Preload({"recording": reads})
    assert preload.get("recording", Path("/runs/late")) == {"bag": "late"}
    assert [t for _, t in reads.calls] == [threading.current_thread().name]
