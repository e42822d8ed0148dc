"""snake_view benchmark: what forwarding to a Foxglove client costs, against a bare subscriber.

A publisher in this process sends JointState messages (14 joints, the robot's) at rising rates;
each rate is one trial for each of two receivers, one after the other, in the same run:
- reference: a bare raw rclpy subscription in its own process (view_peers.py bare);
- live view: a live_view process forwarding to one Foxglove WebSocket client in another
  process (view_peers.py client), which counts what arrives.
Figures: the highest tried rate with no message lost, for both, as a ratio; and the CPU time
per message of the live_view process against the bare subscriber's, at the highest rate both
kept up with (the forwarding overhead: raw take + the SDK's log and send). Medians of SWEEPS
alternating sweeps: the machine is shared and its load varies.
"""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from bench_record import joint_state
from benchlib import cpu_seconds, paced_publish, probe_graph, row

TOPIC = "/bench/joint_states"
RATES = [500, 1000, 2000, 4000, 8000]
TRIAL_S = 1.5
SWEEPS = 3
PEERS = Path(__file__).resolve().parent / "view_peers.py"


class Peer:
    """A view_peers.py process: ready once it listens, asked for its count over stdin."""

    def __init__(self, *args: str):
        self.proc = subprocess.Popen(
            [sys.executable, str(PEERS), *args],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        line = self.proc.stdout.readline().strip()
        if line != "ready":
            raise RuntimeError(f"view_peers.py {args[0]} did not start: {line!r}")

    def count(self) -> int:
        self.proc.stdin.write("\n")
        self.proc.stdin.flush()
        return int(self.proc.stdout.readline())

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.send_signal(signal.SIGINT)
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


def trial(graph, pub, peer: Peer, rate: int, cpu_pid: int) -> tuple[bool, float, float]:
    """(all arrived, achieved rate, CPU seconds of cpu_pid per message) for one rate."""
    from rclpy.duration import Duration

    msg = joint_state()
    count = int(rate * TRIAL_S)
    before_count = peer.count()
    before_cpu = cpu_seconds(cpu_pid)
    achieved = paced_publish(pub, msg, rate, count)
    pub.wait_for_all_acked(Duration(seconds=10))
    deadline = time.monotonic() + 10
    got = peer.count() - before_count
    last_change, last = time.monotonic(), got
    while got < count and time.monotonic() < deadline and time.monotonic() - last_change < 2:
        time.sleep(0.05)  # waiting for the tail: the peer's count is the condition
        got = peer.count() - before_count
        if got != last:
            last_change, last = time.monotonic(), got
    cpu = cpu_seconds(cpu_pid) - before_cpu
    return got >= count, achieved, cpu / max(got, 1)


def sweep(graph, pub, peer: Peer, cpu_pid: int, subscribers: int):
    """(highest lossless rate, CPU s/msg per lossless rate, what ended the sweep) over RATES."""
    from snake_common.processes import wait_until

    wait_until(
        lambda: pub.get_subscription_count() >= subscribers, 30, f"{subscribers} receiver(s)"
    )
    best, cpu = 0.0, {}
    for rate in RATES:
        ok, achieved, per_msg = trial(graph, pub, peer, rate, cpu_pid)
        if not ok:
            return best, cpu, f"loss at {rate}"
        best, cpu[rate] = achieved, per_msg
        if achieved < 0.9 * rate:
            # this process cannot publish faster: the figure is a lower bound
            return best, cpu, f"publisher at {rate}"
    return best, cpu, "none"


def run() -> list[dict]:
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from snake_common.processes import wait_until

    graph = probe_graph("bench_view_probe")
    bare_rates, view_rates, cpu_ratios = [], [], []
    stops: dict[str, list[str]] = {"bare": [], "client": []}
    try:
        pub = graph.publisher(
            JointState, TOPIC, QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        )
        port = free_port()
        view = graph.start("live_view", params={
            "live_view.port": port, "live_view.topics": [TOPIC],
            "live_view.discovery_interval_s": 0.1,
        })  # fmt: skip
        # Bare and live view alternate, SWEEPS each; medians: the machine is shared.
        for _ in range(SWEEPS):
            for kind in ("bare", "client"):
                peer = (
                    Peer("bare", TOPIC)
                    if kind == "bare"
                    else Peer("client", f"ws://127.0.0.1:{port}", TOPIC)
                )
                try:
                    pid = peer.proc.pid if kind == "bare" else view.pid
                    rate, cpu, stop = sweep(graph, pub, peer, pid, subscribers=1)
                    stops[kind].append(stop)
                finally:
                    peer.close()
                # the next receiver alone: the bare one gone, the view's lazy subscription too
                wait_until(lambda: pub.get_subscription_count() == 0, 10, "no receiver left")
                (bare_rates if kind == "bare" else view_rates).append((rate, cpu))
            (bare_rate, bare_cpu), (view_rate, view_cpu) = bare_rates[-1], view_rates[-1]
            common = [r for r in RATES if r in bare_cpu and r in view_cpu]
            if common:
                cpu_ratios.append((view_cpu[max(common)], bare_cpu[max(common)]))
    finally:
        graph.finish()
    bare_rate = float(np.median([r for r, _ in bare_rates]))
    view_rate = float(np.median([r for r, _ in view_rates]))
    rates = ",".join(map(str, RATES))
    ref = f"bare raw rclpy subscription, same run, median of {SWEEPS} alternating sweeps"
    rows = [
        row("view.forward", "zero-loss JointState rate, live_view -> 1 client", view_rate,
            "msg/s", f"{ref} (rates tried: {rates}; limit: {', '.join(stops['client'])})",
            view_rate / bare_rate if bare_rate else None),
        row("view.forward", "zero-loss JointState rate, bare raw subscription", bare_rate,
            "msg/s", f"rates tried: {rates}; limit: {', '.join(stops['bare'])}", None),
    ]  # fmt: skip
    if cpu_ratios:
        view_us = 1e6 * float(np.median([v for v, _ in cpu_ratios]))
        bare_us = 1e6 * float(np.median([b for _, b in cpu_ratios]))
        rows.append(
            row("view.forward", "CPU per forwarded message, live_view", view_us, "us",
                f"{ref}: {bare_us:.1f} us per message, at the highest rate both kept up with",
                float(np.median([v / b for v, b in cpu_ratios])))
        )  # fmt: skip
    return rows


def free_port() -> int:
    """A port nothing listens on now (graph.start keeps no log to read port 0's choice from)."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


if __name__ == "__main__":
    for r in run():
        print(r)
