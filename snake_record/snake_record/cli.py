"""snake-bag: command-line tools for the bags snake_record writes.

    snake-bag info BAG        summary of a bag (files, time span, topics, counts, QoS, losses)
    snake-bag recover BAG     make a bag readable after a crash, regenerate metadata.yaml
    snake-bag check BAG       read every message of every file; exit 1 if any is unreadable

Exit code 0 on success; otherwise non-zero with a one-line reason on stderr.
"""

from __future__ import annotations

import argparse
import sys

from snake_record.bag import bag_files, bag_metadata, read_messages
from snake_record.bag_status import DIAGNOSTICS, recorder_losses
from snake_record.conversions import last_statuses
from snake_record.errors import BagError
from snake_record.recover import recover


def _seconds(ns: int) -> str:
    return f"{ns / 1e9:.3f} s"


def cmd_info(args) -> None:
    """snake-bag info: print a summary of a bag."""
    meta = bag_metadata(args.bag)
    print(f"Bag:          {args.bag}")
    print(f"Storage:      {meta.storage_identifier} (metadata version {meta.version})")
    print(f"Files:        {', '.join(f.path for f in meta.files)}")
    print(f"Duration:     {_seconds(meta.duration_ns)}")
    print(f"Start:        {meta.starting_time_ns} ns since epoch")
    print(f"Messages:     {meta.message_count}")
    print("Topics:")
    for t in meta.topics:
        qos = t.offered_qos_profiles[0] if t.offered_qos_profiles else None
        policy = f"{qos.reliability}/{qos.durability}" if qos else "-"
        print(f"  {t.name}  [{t.type}]  {t.message_count} msgs  {policy}")
    if any(t.name == DIAGNOSTICS for t in meta.topics):
        _print_losses(args.bag)


def _print_losses(bag) -> None:
    """The recorder's own count of lost messages, from its last status in the bag."""
    losses = recorder_losses(last_statuses(bag))
    if not losses:
        print("Lost:         unknown (no recorder status in the bag's /diagnostics)")
    for r in losses:
        detail = ", ".join(f"{t} {n}" for t, n in sorted(r.per_topic.items()))
        print(f"Lost:         {r.total} message(s)" + (f" ({detail})" if detail else ""))


def cmd_recover(args) -> None:
    """snake-bag recover: repair a bag after a crash and say what was recovered."""
    report = recover(args.bag)
    for f in report.files:
        if f.was_complete:
            print(f"{f.path}: complete, {f.messages} messages")
        else:
            print(f"{f.path}: recovered {f.messages} messages (stream ended: {f.stopped_at})")
    print(f"metadata.yaml rewritten: {report.metadata.message_count} messages")


def cmd_check(args) -> None:
    """snake-bag check: read every message of a bag."""
    count = sum(1 for _ in read_messages(args.bag))
    print(f"{len(bag_files(args.bag))} file(s), {count} messages readable")


def main(argv=None) -> int:
    """snake-bag: run a subcommand; return the exit status."""
    parser = argparse.ArgumentParser(prog="snake-bag", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name, func, text in (
        ("info", cmd_info, "print a summary of a bag"),
        ("recover", cmd_recover, "repair a bag after a crash"),
        ("check", cmd_check, "read every message of a bag"),
    ):
        p = sub.add_parser(name, help=text)
        p.add_argument("bag", help="bag directory")
        p.set_defaults(func=func)
    args = parser.parse_args(argv)
    try:
        args.func(args)
    except BagError as exc:
        print(f"snake-bag {args.command}: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
