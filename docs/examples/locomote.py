#!/usr/bin/env python3
"""Drive the /snake/locomote action from rclpy: send a goal, print feedback and the result.

    . ros2_ws/setup.sh
    kinematic_sim & gait_planner & recorder --ros-args -p recorder.output:=out/manual_bag &
    python docs/examples/locomote.py --cycles 2

Action type snake_msgs/action/Locomote (docs/gait_planner.md explains every field):
  goal      pattern ("" = gait.pattern), cycles (>= 1)
  feedback  cycle, phase, predicted_distance, measured_distance, measured_by
  result    success, message, cycles_completed, predicted_distance, measured_distance,
            measured_by ("body_state" in simulation, "head_range" on the robot, "" = none)

Before sending, it checks the graph: no action server is an error (exit 1); no recorder
or nothing publishing joint_states is a warning, since a node started with `&` that
failed at start-up has only printed its error somewhere above. Ctrl-C cancels the goal
(the robot holds its pose) and exits with 130.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import rclpy
from rclpy.action import ActionClient
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from snake_msgs.action import Locomote


def fail(message: str, code: int = 1) -> int:
    print(f"locomote.py: {message}", file=sys.stderr)
    return code


def measured(distance: float, source: str) -> str:
    return f"{distance:.3f} m ({source})" if source and math.isfinite(distance) else "not measured"


def check_graph(node: Node, namespace: str, settle_s: float = 2.0) -> None:
    """Warn about nodes the README starts but that are not there (give discovery a moment)."""
    deadline = time.monotonic() + settle_s
    names: set[tuple[str, str]] = set()
    joints = 0
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
        names = set(node.get_node_names_and_namespaces())
        joints = node.count_publishers(f"{namespace}/joint_states")
        if ("recorder", namespace) in names and joints:
            return
    if ("recorder", namespace) not in names:
        print(
            f"locomote.py: warning: no recorder in {namespace}: this run is not recorded "
            "(did `recorder ... &` exit at start-up? see its error above, or `jobs`)",
            file=sys.stderr,
        )
    if not joints:
        print(
            f"locomote.py: warning: nothing publishes {namespace}/joint_states "
            "(start kinematic_sim, or bus_driver on the robot); the gait will wait for it",
            file=sys.stderr,
        )


def run(args: argparse.Namespace, node: Node) -> int:
    client = ActionClient(node, Locomote, f"{args.namespace}/locomote")
    if not client.wait_for_server(timeout_sec=args.server_timeout):
        return fail(f"no {args.namespace}/locomote action server: is gait_planner running?")
    check_graph(node, args.namespace)

    def on_feedback(msg) -> None:
        fb = msg.feedback
        print(
            f"cycle {fb.cycle} phase {fb.phase}: predicted {fb.predicted_distance:.3f} m, "
            f"measured {measured(fb.measured_distance, fb.measured_by)}",
            flush=True,
        )

    goal = Locomote.Goal(pattern=args.pattern, cycles=args.cycles)
    sent = client.send_goal_async(goal, feedback_callback=on_feedback)
    rclpy.spin_until_future_complete(node, sent, timeout_sec=10.0)
    handle = sent.result()
    if handle is None or not handle.accepted:
        return fail("the goal was rejected (another goal running?)")
    done = handle.get_result_async()
    try:
        rclpy.spin_until_future_complete(node, done, timeout_sec=args.timeout)
    except KeyboardInterrupt:
        cancel = handle.cancel_goal_async()
        rclpy.spin_until_future_complete(node, cancel, timeout_sec=5.0)
        return fail("interrupted: goal canceled, the robot holds its pose", 130)
    if not done.done():
        cancel = handle.cancel_goal_async()
        rclpy.spin_until_future_complete(node, cancel, timeout_sec=5.0)
        return fail(f"no result within {args.timeout:g} s: goal canceled")
    result = done.result().result
    print(
        f"result: success={result.success} cycles_completed={result.cycles_completed} "
        f"predicted_distance={result.predicted_distance:.4f} m "
        f"measured_distance={result.measured_distance:.4f} m "
        f"measured_by={result.measured_by or '(none)'}\n  message: {result.message}"
    )
    return 0 if result.success else 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=1)
    parser.add_argument(
        "--pattern", default="", help="concertina or rectilinear; '' = gait.pattern"
    )
    parser.add_argument("--namespace", default="/snake")
    parser.add_argument("--timeout", type=float, default=300.0, help="seconds for the result")
    parser.add_argument("--server-timeout", type=float, default=20.0,
                        help="seconds to wait for gait_planner's action server")  # fmt: skip
    args = parser.parse_args(argv)
    # No rclpy signal handler: Ctrl-C is a KeyboardInterrupt while the context still
    # works, so the goal can be canceled before exiting.
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = Node("locomote_example")
    try:
        return run(args, node)
    except KeyboardInterrupt:
        return fail("interrupted", 130)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
