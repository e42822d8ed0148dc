"""snake_record benchmarks: writer and recorder throughput, player timing.

- core: BagWriter against the raw mcap Writer on the same payloads (same run, same disk).
- recorder: the highest publish rate at which a recorder process keeps every message (zero
  loss), for JointState-sized and 100 kB messages, as a ratio to the raw mcap Writer's rate.
- player: how far message arrival departs from the bag's schedule.
- pace: sim seconds per wall second of the experiment graph (kinematic_sim fast mode,
  gait_planner, recorder with the runner's topics and step topics, the sim paced by the
  recorder's step_received), with the messages it lost (0 by construction), beside
  kinematic_sim alone (fast, no commander, no consumer) and step-locked to gait_planner
  without a recorder, in the same run; and the recorder's intake in that graph against its
  zero-loss rate measured above.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
from benchlib import paced_publish, probe_graph
from mcap.writer import CompressionType, Writer
from snake_common.stamps import NS_PER_S, nanoseconds
from snake_record.bag import read_messages
from snake_record.bag_writer import BagWriter
from snake_record.qos import Qos
from snake_record.schema import DefinitionSource

TRIAL_S = 1.5
SMALL_RATES = [1000, 2000, 4000, 8000, 16000, 32000]
BIG_RATES = [100, 200, 400, 800, 1600]
BIG_BYTES = 100_000


def joint_state(n_joints: int = 14):
    from sensor_msgs.msg import JointState

    names = [f"rev_{i}" for i in range(1, 8)] + [f"lin_{i}" for i in range(1, 8)]
    msg = JointState(name=names[:n_joints], position=[0.1] * n_joints, velocity=[0.2] * n_joints)
    msg.header.frame_id = "pipe"
    return msg


def big_message():
    from std_msgs.msg import UInt8MultiArray

    # Random bytes: compression cannot make this case look cheaper than it is.
    data = np.random.default_rng(1).integers(0, 256, BIG_BYTES, dtype=np.uint8)
    return UInt8MultiArray(data=data.tobytes())


def cdr_size(msg) -> bytes:
    from rclpy.serialization import serialize_message

    return serialize_message(msg)  # size for the core benchmarks (padding does not matter)


def raw_mcap_rate(payload: bytes, count: int, tmp: Path) -> float:
    path = tmp / "raw.mcap"
    started = time.perf_counter()
    with open(path, "wb") as f:
        writer = Writer(f, compression=CompressionType.ZSTD)
        writer.start(profile="ros2")
        schema = writer.register_schema("t", "ros2msg", b"")
        channel = writer.register_channel("/t", "cdr", schema)
        for i in range(count):
            writer.add_message(channel, i, payload, i)
        writer.finish()
    elapsed = time.perf_counter() - started
    path.unlink()
    return count / elapsed


def bag_writer_rate(payload: bytes, count: int, tmp: Path, type_name: str) -> float:
    bag = tmp / "core"
    started = time.perf_counter()
    writer = BagWriter(bag, compression="zstd")
    writer.open()
    writer.add_topic("/t", type_name, DefinitionSource().get(type_name), [Qos()])
    last_flush = started
    for i in range(count):
        writer.write("/t", payload, i, i)
        if time.perf_counter() - last_flush >= 1.0:
            writer.flush()  # as the recorder does once per flush interval (1 s)
            last_flush = time.perf_counter()
    writer.close()
    elapsed = time.perf_counter() - started
    shutil.rmtree(bag)
    return count / elapsed


def _came_true(predicate, timeout: float) -> bool:
    """Whether predicate came true within timeout (a trial that loses messages never does)."""
    from snake_common.processes import ProcessError, wait_until

    try:
        wait_until(predicate, timeout)
    except ProcessError:
        return False
    return True


def call(graph, name: str) -> None:
    """A recorder Trigger service, which must succeed."""
    from std_srvs.srv import Trigger

    response = graph.call(name, Trigger)
    if not response.success:
        raise RuntimeError(f"{name} refused: {response.message}")


def zero_loss_rate(graph, tmp: Path, msg, topic: str, rates: list[int]) -> float:
    """Highest tried rate at which the recorder's bag holds every published message."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from snake_common.graph import wait_until

    out = tmp / topic.strip("/").replace("/", "_")
    recorder = graph.start("recorder", params={
        "recorder.output": str(out), "recorder.topics": [topic],
        "recorder.start_paused": True, "recorder.diagnostics_period_s": 0.1,
    })  # fmt: skip
    written = [0]

    def on_status(array):
        for status in array.status:
            if status.name.startswith("/snake/recorder"):
                values = {v.key: v.value for v in status.values}
                written[0] = int(values.get("messages", 0))

    status_sub = graph.subscription(DiagnosticArray, "/diagnostics", on_status, 10)
    pub = graph.publisher(
        type(msg), topic, QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    )
    wait_until(lambda: pub.get_subscription_count() >= 1, 30, f"the recorder on {topic}")
    best = 0.0
    for k, rate in enumerate(rates):
        # One bag per trial: the first is opened paused, later ones by the start service.
        call(graph, "/snake/recorder/resume" if k == 0 else "/snake/recorder/start")
        bag = out if k == 0 else out.with_name(f"{out.name}_{k + 1}")
        count = int(rate * TRIAL_S)
        achieved = paced_publish(pub, msg, rate, count)
        pub.wait_for_all_acked(Duration(seconds=10))
        _came_true(lambda c=count: written[0] >= c, 10)
        call(graph, "/snake/recorder/stop")
        recorded = sum(1 for _ in read_messages(bag))
        shutil.rmtree(bag, ignore_errors=True)  # up to a few hundred MB per trial
        if recorded < count:
            break  # the recorder lost messages at this rate
        best = achieved
        if achieved < 0.9 * rate:
            break  # this process cannot publish faster: the figure is a lower bound
    graph.destroy(pub, status_sub)
    recorder.stop()  # judged with the others when the graph finishes
    return best


def player_timing(graph, tmp: Path) -> tuple[float, float]:
    """(median, 99th percentile) |arrival offset - scheduled offset| in seconds."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    bag = tmp / "timing"
    js = cdr_size(joint_state())
    writer = BagWriter(bag)
    writer.open()
    writer.add_topic("/timing", "sensor_msgs/msg/JointState",
                     DefinitionSource().get("sensor_msgs/msg/JointState"), [Qos()])  # fmt: skip
    period, count = 10_000_000, 200
    for i in range(count):
        writer.write("/timing", js, i * period)
    writer.close()
    arrivals: list[int] = []
    graph.subscription(
        JointState, "/timing", lambda _m, info: arrivals.append(info["received_timestamp"]),
        QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE), raw=True,
    )  # fmt: skip
    proc = graph.start("player", params={"player.bag": str(bag), "player.wait_for_subscribers": 1})
    _came_true(lambda: len(arrivals) >= count or not proc.running(), 30)
    _came_true(lambda: len(arrivals) >= count, 5)
    t = np.array(arrivals[:count], dtype=np.int64)
    # Offsets against the schedule, anchored at their median: the first sample may wait for
    # the reader's side of the DDS match, which is discovery, not the player's timing.
    offsets = t - np.arange(len(t)) * period
    errors = np.abs(offsets - np.median(offsets)) / 1e9
    return float(np.median(errors)), float(np.percentile(errors, 99))


PACE_WINDOW_S = 6.0


def paced_graph(tmp: Path) -> tuple[float, float, int, int]:
    """(sim s per wall s, messages recorded per wall s, messages lost, messages recorded)
    of the experiment graph over PACE_WINDOW_S in steady state."""
    from rosgraph_msgs.msg import Clock
    from snake_analysis.runner import NAMESPACE, RECORDED, SIM_DEFAULTS, SIM_FAST, STEP_TOPICS
    from snake_common.graph import wait_until
    from snake_record.bag_status import recorder_losses
    from snake_record.conversions import last_statuses

    bag = tmp / "paced"
    graph = probe_graph("bench_pace_probe")
    try:
        common = {"use_sim_time": True}
        graph.start("recorder", namespace=NAMESPACE, params={
            **common, "recorder.output": str(bag), "recorder.topics": list(RECORDED),
            "recorder.step_topics": list(STEP_TOPICS)})  # fmt: skip
        graph.start("kinematic_sim", namespace=NAMESPACE,
                    params={**SIM_DEFAULTS, **common, **SIM_FAST})  # fmt: skip
        graph.start("gait_planner", namespace=NAMESPACE, params=common)
        clock = graph.subscribe("/clock", Clock)
        wait_until(lambda: len(clock) > 100, 60, "the paced sim clock to run")
        t0, w0 = clock[-1].clock, time.monotonic()
        time.sleep(PACE_WINDOW_S)
        t1, w1 = clock[-1].clock, time.monotonic()
    finally:
        graph.finish()
    start, end = nanoseconds(t0), nanoseconds(t1)
    sim = (end - start) / NS_PER_S
    total = in_window = 0
    for m in read_messages(bag):
        total += 1
        in_window += start <= m.log_time_ns <= end
    lost = sum(r.total for r in recorder_losses(last_statuses(bag)))
    shutil.rmtree(bag, ignore_errors=True)
    return sim / (w1 - w0), in_window / (w1 - w0), lost, total


def run() -> list[dict]:
    from bench_sim import node_rtf

    rows = []
    tmp = Path(tempfile.mkdtemp(prefix="bench_record-"))
    try:
        small = cdr_size(joint_state())
        big = cdr_size(big_message())
        # Raw and ours alternate, 5 pairs; medians: the machine is shared and load varies.
        pairs = {"small": [], "big": []}
        for _ in range(5):
            pairs["small"].append((
                raw_mcap_rate(small, 50_000, tmp),
                bag_writer_rate(small, 50_000, tmp, "sensor_msgs/msg/JointState"),
            ))  # fmt: skip
            pairs["big"].append((
                raw_mcap_rate(big, 500, tmp),
                bag_writer_rate(big, 500, tmp, "std_msgs/msg/UInt8MultiArray"),
            ))  # fmt: skip
        med = {k: np.median(np.array(v), axis=0) for k, v in pairs.items()}
        (raw_small, core_small), (raw_big, core_big) = med["small"], med["big"]
        ratio = {k: float(np.median([c / r for r, c in v])) for k, v in pairs.items()}
        ref = "raw mcap Writer (zstd), same payload, median of 5 alternating pairs"
        rows += [
            {"benchmark": "record.core", "metric": f"BagWriter JointState ({len(small)} B)",
             "value": float(core_small), "unit": "msg/s", "reference": ref,
             "ratio": ratio["small"]},
            {"benchmark": "record.core", "metric": "BagWriter 100 kB",
             "value": float(core_big), "unit": "msg/s", "reference": ref, "ratio": ratio["big"]},
        ]  # fmt: skip
        graph = probe_graph("bench_record_probe")
        try:
            rec_small = zero_loss_rate(graph, tmp, joint_state(), "/bench/small", SMALL_RATES)
            rec_big = zero_loss_rate(graph, tmp, big_message(), "/bench/big", BIG_RATES)
            median, p99 = player_timing(graph, tmp)
        finally:
            graph.finish()
        alone = node_rtf(with_planner=False)
        locked = node_rtf(with_planner=True)
        pace, intake, lost, recorded = paced_graph(tmp)
        ref_rec = "raw mcap Writer (zstd) rate, same payload, same run; rates tried: "
        rows += [
            {"benchmark": "record.recorder", "metric": "zero-loss rate, JointState",
             "value": rec_small, "unit": "msg/s",
             "reference": ref_rec + ",".join(map(str, SMALL_RATES)),
             "ratio": float(rec_small / raw_small)},
            {"benchmark": "record.recorder", "metric": "zero-loss rate, 100 kB",
             "value": rec_big, "unit": "msg/s",
             "reference": ref_rec + ",".join(map(str, BIG_RATES)), "ratio": float(rec_big / raw_big)},
            {"benchmark": "record.player", "metric": "timing error, median", "value": median * 1e3,
             "unit": "ms", "reference": "10 ms message period (arrival vs schedule)", "ratio": median / 0.01},
            {"benchmark": "record.player", "metric": "timing error, p99", "value": p99 * 1e3,
             "unit": "ms", "reference": "10 ms message period (arrival vs schedule)", "ratio": p99 / 0.01},
            {"benchmark": "record.pace", "metric": "kinematic_sim alone (fast, no consumer)",
             "value": alone, "unit": "sim s/s", "reference": "real time", "ratio": alone},
            {"benchmark": "record.pace", "metric": "kinematic_sim step-locked to gait_planner",
             "value": locked, "unit": "sim s/s", "reference": "kinematic_sim alone, this run",
             "ratio": locked / alone if alone > 0 else None},
            {"benchmark": "record.pace",
             "metric": f"experiment graph, recorder-paced ({lost} of {recorded} lost)",
             "value": pace, "unit": "sim s/s",
             "reference": "kinematic_sim step-locked to gait_planner, no recorder, this run",
             "ratio": pace / locked if locked > 0 else None},
            {"benchmark": "record.pace", "metric": "recorder intake in the paced graph",
             "value": intake, "unit": "msg/s",
             "reference": "recorder zero-loss rate, JointState, this run",
             "ratio": intake / rec_small if rec_small > 0 else None},
        ]  # fmt: skip
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return rows


if __name__ == "__main__":
    for row in run():
        print(row)
