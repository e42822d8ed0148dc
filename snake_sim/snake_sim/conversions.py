"""Every ROS message <-> simulator core conversion of the kinematic_sim node."""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Quaternion
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, Range
from snake_common.diagnostics import diagnostics_msg as diagnostics_msg_of
from snake_common.health import Health, Level
from snake_common.params import PipeShape, split_joints
from snake_common.stamps import NS_PER_S, split_nanoseconds
from snake_common.stamps import seconds as seconds  # the node reads stamps through here
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from snake_msgs.msg import BodyState, ModuleState, ModuleStateArray
from snake_sim.actuators import SERVO_MIN_VOLTAGE
from snake_sim.model import SimConfig, Snapshot

FRAME = "pipe"
SENSOR_FRAME = "head_range"
SENSOR_FOV = math.radians(5.0)  # IR triangulation sensors: a narrow beam


def time_msg(seconds_: float) -> Time:
    sec, nanosec = split_nanoseconds(round(seconds_ * NS_PER_S))
    return Time(sec=sec, nanosec=nanosec)


def clock_msg(seconds_: float) -> Clock:
    return Clock(clock=time_msg(seconds_))


def command_from_msg(msg: JointState) -> tuple[list[str], list[float]]:
    return list(msg.name), [float(p) for p in msg.position]


def joint_state_msg(snap: Snapshot, stamp: Time) -> JointState:
    return JointState(
        header=Header(stamp=stamp, frame_id=""),
        name=list(snap.joint_names),
        position=[float(v) for v in snap.joint_position],
        velocity=[float(v) for v in snap.joint_velocity],
        effort=[float(v) for v in snap.joint_effort],
    )


def module_states_msg(
    snap: Snapshot, cfg: SimConfig, stamp: Time, watchdog_hold: bool = False
) -> ModuleStateArray:
    n = cfg.module_count
    # The tail module carries no joint.
    revolute, linear = split_joints(list(snap.joint_position))
    rev = [*revolute, 0.0]
    lin = [*linear, 0.0]
    rev_sp = [*snap.revolute_setpoint, 0.0]
    lin_sp = [*snap.linear_setpoint, 0.0]
    voltage = cfg.limits.voltage
    modules = []
    for i in range(n):
        status = ModuleState.STATUS_TORQUE_ENABLED
        if snap.moving[i]:
            status |= ModuleState.STATUS_MOVING
        if snap.overload[i]:
            status |= ModuleState.STATUS_OVERLOAD
        if voltage < SERVO_MIN_VOLTAGE:
            status |= ModuleState.STATUS_UNDERVOLTAGE
        if snap.wall_contact[i]:
            status |= ModuleState.STATUS_WALL_CONTACT
        if watchdog_hold:
            status |= ModuleState.STATUS_WATCHDOG_HOLD
        modules.append(
            ModuleState(
                id=i + 1,
                revolute_position=float(rev[i]),
                linear_position=float(lin[i]),
                revolute_setpoint=float(rev_sp[i]),
                linear_setpoint=float(lin_sp[i]),
                current=float(snap.current[i]),
                supply_voltage=float(voltage),
                status=status,
                rx_errors=0,
            )
        )
    return ModuleStateArray(header=Header(stamp=stamp, frame_id=FRAME), modules=modules)


def body_state_msg(snap: Snapshot, stamp: Time) -> BodyState:
    return BodyState(
        header=Header(stamp=stamp, frame_id=FRAME),
        module_positions=[
            Point(x=float(x), y=float(y), z=0.0)
            for x, y in zip(snap.module_x, snap.module_y, strict=True)
        ],
        module_headings=[float(h) for h in snap.heading],
        wall_contact=[bool(c) for c in snap.wall_contact],
        normal_force=[float(f) for f in snap.normal_force],
        support_force=[float(f) for f in snap.support_force],
        friction_force=[float(f) for f in snap.friction_force],
        velocity=[float(v) for v in snap.velocity],
        head_x=float(snap.head_x),
    )


def range_msg(reading: float, cfg: SimConfig, stamp: Time) -> Range:
    return Range(
        header=Header(stamp=stamp, frame_id=SENSOR_FRAME),
        radiation_type=Range.INFRARED,
        field_of_view=SENSOR_FOV,
        min_range=float(cfg.sensor.min_range),
        max_range=float(cfg.sensor.max_range),
        range=float(reading),
    )


def _yaw(angle: float) -> Quaternion:
    return Quaternion(z=math.sin(0.5 * angle), w=math.cos(0.5 * angle))


def _color(r, g, b, a=1.0) -> ColorRGBA:
    return ColorRGBA(r=float(r), g=float(g), b=float(b), a=float(a))


def markers_msg(snap: Snapshot, cfg: SimConfig, stamp: Time) -> MarkerArray:
    """Module bodies (cubes, red when touching a wall) and the pipe, frame "pipe"."""
    header = Header(stamp=stamp, frame_id=FRAME)
    height = cfg.pipe.module_height
    width = cfg.pipe.module_width
    length = cfg.module_length
    out = []
    for i in range(cfg.module_count):
        m = Marker(header=header, ns="modules", id=i, type=Marker.CUBE, action=Marker.ADD)
        m.pose.position = Point(
            x=float(snap.module_x[i]), y=float(snap.module_y[i]), z=0.5 * height
        )
        m.pose.orientation = _yaw(float(snap.heading[i]))
        m.scale.x, m.scale.y, m.scale.z = length, width, height
        m.color = _color(0.85, 0.2, 0.2) if snap.wall_contact[i] else _color(0.2, 0.6, 0.85)
        out.append(m)
    rods = Marker(header=header, ns="rods", id=0, type=Marker.LINE_LIST, action=Marker.ADD)
    rods.scale.x = 0.01
    rods.color = _color(0.3, 0.3, 0.3)
    for i in range(cfg.module_count):
        rods.points += [
            Point(
                x=float(snap.contact_x[2 * i + 1]),
                y=float(snap.contact_y[2 * i + 1]),
                z=0.5 * height,
            ),
            Point(x=float(snap.points_x[i + 1]), y=float(snap.points_y[i + 1]), z=0.5 * height),
        ]
    out.append(rods)
    x0 = min(float(snap.points_x[-1]), cfg.start_x - cfg.module_count * length) - 0.5
    x1 = max(cfg.sensor.target_x, float(snap.head_x)) + 0.2
    pipe = Marker(header=header, ns="pipe", id=0, action=Marker.ADD)
    pipe.color = _color(0.6, 0.6, 0.6, 0.25)
    half = 0.5 * cfg.pipe.diameter
    if cfg.pipe.shape == PipeShape.CIRCULAR:
        pipe.type = Marker.CYLINDER
        pipe.pose.position = Point(x=0.5 * (x0 + x1), y=0.0, z=half)
        pipe.pose.orientation = Quaternion(y=math.sin(math.pi / 4), w=math.cos(math.pi / 4))
        pipe.scale.x, pipe.scale.y, pipe.scale.z = 2 * half, 2 * half, x1 - x0
    else:
        pipe.type = Marker.LINE_LIST
        pipe.scale.x = 0.005
        pipe.color = _color(0.5, 0.5, 0.5)
        for y in (-half, half):
            for z in (0.0, height):
                pipe.points += [Point(x=x0, y=y, z=z), Point(x=x1, y=y, z=z)]
    out.append(pipe)
    end = Marker(header=header, ns="pipe", id=1, type=Marker.CUBE, action=Marker.ADD)
    end.pose.position = Point(x=float(cfg.sensor.target_x) + 0.005, y=0.0, z=0.5 * height)
    end.pose.orientation.w = 1.0
    end.scale.x, end.scale.y, end.scale.z = 0.01, cfg.pipe.diameter, height
    end.color = _color(0.9, 0.7, 0.1, 0.8)
    out.append(end)
    return MarkerArray(markers=out)


def diagnostics_msg(stamp: Time, name: str, level: Level, message: str, values: dict):
    """The simulator's one status, through the builder every node shares."""
    return diagnostics_msg_of(stamp, [Health(name, "kinematic_sim", level, message, values)])
