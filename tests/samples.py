"""One message of every snake_msgs type with every field set to a non-default value.

Shared by the harness proof and the bag round-trip tests, so a new field only
needs adding here.
"""

from __future__ import annotations

from geometry_msgs.msg import Point
from std_msgs.msg import Header

from snake_msgs.action import Locomote
from snake_msgs.msg import BodyState, GaitState, ModuleState, ModuleStateArray


def _header(seq: int) -> Header:
    header = Header(frame_id="pipe")
    header.stamp.sec = 1700000000 + seq
    header.stamp.nanosec = 123456789
    return header


def module_state(module_id: int) -> ModuleState:
    return ModuleState(
        id=module_id,
        revolute_position=0.1 * module_id,
        linear_position=0.001 * module_id,
        revolute_setpoint=-0.2 * module_id,
        linear_setpoint=0.002 * module_id,
        current=0.25 * module_id,
        supply_voltage=7.75,  # exact in float32, so equality holds after the trip
        status=ModuleState.STATUS_TORQUE_ENABLED | ModuleState.STATUS_MOVING,
        rx_errors=3 * module_id,
    )


def sample_messages() -> dict[str, object]:
    """Topic name -> message; one topic per type."""
    n = 8
    return {
        "sample/module_state": module_state(4),
        "sample/module_state_array": ModuleStateArray(
            header=_header(1), modules=[module_state(i) for i in range(1, n + 1)]
        ),
        "sample/gait_state": GaitState(
            header=_header(2),
            pattern="concertina",
            anchor_curve="cycloid",
            cycle=7,
            phase=3,
            phase_count=5,
            phase_progress=0.625,
            anchored=[True, True, True, False, False, True, True, False],
            predicted_cycle_distance=0.1339,
        ),
        "sample/body_state": BodyState(
            header=_header(3),
            module_positions=[Point(x=0.13 * i, y=0.02 * (-1) ** i, z=0.0) for i in range(n)],
            module_headings=[0.3 * (-1) ** i for i in range(n)],
            wall_contact=[i % 2 == 0 for i in range(n)],
            normal_force=[1.5 * i for i in range(n)],
            support_force=[2.6 + 0.1 * i for i in range(n)],
            friction_force=[-0.4 * i for i in range(n)],
            velocity=[0.01 * i for i in range(n)],
            head_x=1.25,
        ),
        "sample/locomote_goal": Locomote.Goal(pattern="rectilinear", cycles=3),
        "sample/locomote_result": Locomote.Result(
            success=True,
            message="3 cycles done",
            cycles_completed=3,
            predicted_distance=0.4,
            measured_distance=0.38,
            measured_by="body_state",
        ),
        "sample/locomote_feedback": Locomote.Feedback(
            cycle=2,
            phase=4,
            predicted_distance=0.2,
            measured_distance=0.19,
            measured_by="body_state",
        ),
    }
