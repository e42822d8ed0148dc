"""How long a reliable KEEP_ALL publish blocks on a full history: prints the seconds.

A helper process for tests/test_common_dds_profile.py: its writer's max_blocking_time
is what the process's Fast DDS profile sets (snake_common.dds_profile.apply when
argv[1] is "stack", Fast DDS's own default otherwise). The reader is a child process
stopped with SIGSTOP, so nothing is ever acknowledged and the history fills.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

if sys.argv[1] == "stack":
    from snake_common import dds_profile

    dds_profile.apply()

import rclpy
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_ALL)

rclpy.init()
node = rclpy.create_node("blocked_writer")
if sys.argv[1] == "reader":
    node.create_subscription(String, "blocked_writer", lambda _m: None, QOS)
    rclpy.spin(node)
    sys.exit(0)
pub = node.create_publisher(String, "blocked_writer", QOS)
reader = subprocess.Popen([sys.executable, __file__, "reader"])
try:
    deadline = time.monotonic() + 30.0
    while pub.get_subscription_count() < 1:
        if time.monotonic() > deadline:
            sys.exit("the reader never matched")
        time.sleep(0.05)
    os.kill(reader.pid, signal.SIGSTOP)
    msg = String(data="x" * 1000)
    for _ in range(100000):
        started = time.monotonic()
        try:
            pub.publish(msg)
        except Exception:  # the writer gave up: the history stayed full past its time
            print(f"{time.monotonic() - started:.3f}")
            break
    else:
        sys.exit("the history never filled")
finally:
    reader.kill()
