"""Bus cycle throughput through the bus_emulator (baud-paced pty) and driver CPU per cycle.

For 8 modules at 1 Mbaud and at 115200 baud: full cycles (setpoint frame +
sync read of every module) per second with the driver's Bus core running as
fast as it can, as a ratio to the wire limit 1 / T_cycle(N, B) computed from
the protocol (snake_driver.timing); and the driver's CPU time per cycle
(process time of this process, which runs the Bus) against the cycle's wire
time. A second figure runs the bus_driver node itself at 100 Hz and reads its
CPU time from /proc against the 10 ms cycle period.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from benchlib import cpu_seconds as _cpu_seconds
from benchlib import probe_graph

N = 8
RUN_S = 3.0


def _start_emulator(tmp: Path, baud: int):
    """A bus_emulator process on a new pty; (the NodeProcess, the pty's link path)."""
    from snake_common.processes import NodeProcess

    link = str(tmp / f"bus{baud}")
    proc = NodeProcess("bus_emulator", ["--baud", str(baud), "--link", link], os.environ)
    try:
        proc.wait_for_output(r"/dev/pts/\d+", timeout=20)
    except BaseException:
        proc.stop()
        raise
    return proc, link


def _stop(proc) -> None:
    proc.stop()
    proc.assert_clean_exit()


def bus_throughput(baud: int) -> list[dict]:
    from snake_driver.bus import Bus
    from snake_driver.driver import open_port
    from snake_driver.framing import BROADCAST_ID
    from snake_driver.timing import BusTiming

    from snake_driver import protocol as p

    timing = BusTiming(baud=baud)
    with tempfile.TemporaryDirectory() as tmp:
        proc, link = _start_emulator(Path(tmp), baud)
        try:
            port = open_port(link, baud)
            bus = Bus(port, timing, reply_margin_s=0.02)
            ids = list(range(1, N + 1))
            for module_id in ids:
                bus.ping(module_id)
            bus.broadcast(p.torque(BROADCAST_ID, True))
            sps = [p.Setpoint(i, 0.1, 1.0, 0.01, 0.013) for i in ids[:-1]] + [p.Setpoint(N)]
            for _ in range(5):
                bus.cycle(sps, ids)
            cycles = 0
            cpu0, wall0 = time.process_time(), time.perf_counter()
            while time.perf_counter() - wall0 < RUN_S:
                bus.cycle(sps, ids)
                cycles += 1
            wall = time.perf_counter() - wall0
            cpu = time.process_time() - cpu0
            stats = bus.stats
            port.close()
        finally:
            _stop(proc)
    limit = timing.max_cycle_rate(N)
    rate = cycles / wall
    label = f"{N} modules @ {baud} baud"
    return [
        {
            "benchmark": "driver bus cycle",
            "metric": f"full cycles/s, {label}",
            "value": rate,
            "unit": "1/s",
            "reference": f"wire limit {limit:.1f}/s = 1/T_cycle(N, B) from the protocol",
            "ratio": rate / limit,
        },
        {
            "benchmark": "driver bus cycle",
            "metric": f"driver CPU per cycle, {label}",
            "value": cpu / cycles * 1e6,
            "unit": "us",
            "reference": f"wire time of one cycle {timing.cycle_time(N) * 1e6:.0f} us",
            "ratio": (cpu / cycles) / timing.cycle_time(N),
        },
        {
            "benchmark": "driver bus cycle",
            "metric": f"round trip (frames out to last reply), {label}",
            "value": stats.rtt_sum / max(stats.rtt_count, 1) * 1e3,
            "unit": "ms",
            "reference": "wire time of one cycle",
            "ratio": stats.rtt_sum / max(stats.rtt_count, 1) / timing.cycle_time(N),
        },
    ]


def node_cpu() -> list[dict]:
    """The bus_driver node at 100 Hz: CPU seconds per cycle from /proc, cycles from /diagnostics."""
    from diagnostic_msgs.msg import DiagnosticArray
    from snake_common.graph import wait_until

    rate_hz = 100.0
    latest: dict = {}

    def on_diag(msg):
        for status in msg.status:
            if status.name == "bus_driver: bus":
                latest.update({kv.key: kv.value for kv in status.values}, _t=time.monotonic())

    with tempfile.TemporaryDirectory() as tmp:
        emulator, link = _start_emulator(Path(tmp), 1_000_000)
        try:
            graph = probe_graph("bench_driver_probe")
            try:
                driver = graph.start("bus_driver", params={
                    "driver.port": link, "driver.autostart": True, "driver.cycle_rate_hz": rate_hz,
                })  # fmt: skip
                graph.subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
                wait_until(lambda: latest.get("active") == "True", 30, "bus_driver to be active")
                first = dict(latest)  # one snapshot: the spin thread updates latest
                cpu0 = _cpu_seconds(driver.pid)
                time.sleep(4.0)  # the measurement window, not a synchronisation
                wait_until(lambda: latest["_t"] != first["_t"], 10, "a later bus diagnostic")
                last = dict(latest)
                cpu = _cpu_seconds(driver.pid) - cpu0
                cycles = int(last["cycles"]) - int(first["cycles"])
            finally:
                graph.finish()
        finally:
            _stop(emulator)
    per_cycle = cpu / max(cycles, 1)
    return [
        {
            "benchmark": "bus_driver node",
            "metric": "node CPU per cycle at 100 Hz (publishing included)",
            "value": per_cycle * 1e3,
            "unit": "ms",
            "reference": "cycle period 10 ms",
            "ratio": per_cycle * rate_hz,
        }
    ]


def run() -> list[dict]:
    rows = bus_throughput(1_000_000) + bus_throughput(115_200)
    rows += node_cpu()
    return rows


if __name__ == "__main__":
    for row in run():
        print(row)
