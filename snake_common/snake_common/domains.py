"""ROS_DOMAIN_IDs held exclusively by one process on this machine.

Tests, benchmarks and experiment runs each start their own node graph; an
flock'ed file per id keeps two of them from ever sharing a domain, also across
concurrent sessions, and the lock goes away with the process that held it.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from collections.abc import Collection
from pathlib import Path
from typing import IO

LOCK_DIR = Path(tempfile.gettempdir()) / "snake-ros-domains"
# 0 is everyone's default; 101 is the highest id whose DDS ports stay below
# Linux's ephemeral port range.
DOMAIN_IDS = range(1, 102)
_held: dict[int, IO[str]] = {}


class NoFreeDomainError(RuntimeError):
    """Every domain id is held by another process."""


def claim_domain_id(avoid: Collection[int] = ()) -> int:
    """Hold a free ROS_DOMAIN_ID for the life of this process (or until released);
    never one of avoid (a domain in use without a lock: the caller's own
    ROS_DOMAIN_ID, which nobody claimed)."""
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    ids = list(DOMAIN_IDS)
    start = os.getpid() % len(ids)
    for domain in ids[start:] + ids[:start]:
        if domain in _held or domain in avoid:
            continue
        handle = open(LOCK_DIR / f"{domain}.lock", "w")  # noqa: SIM115 - held while claimed
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        handle.write(str(os.getpid()))
        handle.flush()
        _held[domain] = handle
        return domain
    raise NoFreeDomainError(
        f"no free ROS_DOMAIN_ID in {DOMAIN_IDS.start}-{DOMAIN_IDS.stop - 1}: all are held"
    )


def worker_domains(count: int, own: int | None = None) -> list[int]:
    """count distinct domains for graphs run side by side: own first (the caller's
    ROS_DOMAIN_ID) if given, the others claimed. A claim could otherwise hand out
    own itself, which nobody locked, and two graphs would share it."""
    first = own if own is not None else claim_domain_id()
    domains = [first]
    while len(domains) < count:
        domains.append(claim_domain_id(avoid=domains))
    return domains


def release_domain_id(domain: int) -> None:
    """Give back a ROS domain id this process claimed (no-op if it holds none)."""
    handle = _held.pop(domain, None)
    if handle is not None:
        handle.close()


_own: int | None = None  # the domain use_own_domain claimed for this process


def use_own_domain() -> int:
    """Claim a domain once per process and set it, with localhost-only discovery, in
    os.environ: this process's nodes and the ones it starts then meet no other
    session's graph, nor the robot's when run on the robot PC. Returns the id."""
    global _own
    if _own is None:
        _own = claim_domain_id()
    os.environ["ROS_DOMAIN_ID"] = str(_own)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return _own
