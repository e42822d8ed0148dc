"""The simulator's own parameters (sim.*) next to the shared docs/design.md table."""

from __future__ import annotations

from enum import StrEnum

from snake_common.params import ParamSpec, names

from snake_sim.step_solvers import Backend
from snake_sim.tube import TubeModel


class Mode(StrEnum):
    """sim.mode: what paces the steps (AUTO picks FAST or REALTIME from use_sim_time)."""

    AUTO = "auto"
    REALTIME = "realtime"
    FAST = "fast"

    def resolve(self, use_sim_time: bool) -> Mode:
        """The mode the node runs in: AUTO is FAST on sim time, REALTIME otherwise."""
        if self is Mode.AUTO:
            return Mode.FAST if use_sim_time else Mode.REALTIME
        return self


class WallFriction(StrEnum):
    """sim.wall_friction: how the coupled step's wall contacts take friction."""

    RELAXED = "relaxed"  # Anitescu's cone: a sliding contact lifts off by mu per slip
    LAGGED = "lagged"  # exact Coulomb disc on the last step's normal force


class Statics(StrEnum):
    """sim.statics: how a step's forces and motion are found."""

    COUPLED = "coupled"  # one convex program per step (snake_sim.coupled)
    DECOUPLED = "decoupled"  # v1's lateral-then-axial pair (contact, balance)


SIM = (
    ParamSpec(
        "sim.mode",
        Mode.AUTO.value,
        "realtime: wall-clock timer; fast: owns /clock, steps as fast as the graph keeps up; "
        "auto: fast when use_sim_time is true",
        choices=names(Mode),
    ),
    ParamSpec(
        "sim.rate_hz", 100.0, "model steps per second of (sim) time", "Hz", min=1.0, max=2000.0
    ),
    ParamSpec(
        "sim.real_time_factor",
        0.0,
        "fast mode: maximum sim time per wall time, 0 = as fast as the graph keeps up",
        min=0.0,
        max=1e6,
    ),
    ParamSpec(
        "sim.lock_timeout",
        0.2,
        "fast mode: wall time to wait for joint_commands "
        "of the current sim time before stepping anyway",
        "s",
        min=0.0,
        max=10.0,
    ),
    ParamSpec(
        "sim.hold_until_release",
        False,
        "fast mode: at the start and after ~/reset, sim time stands still (the state "
        "repeated) until ~/release",
    ),
    ParamSpec(
        "sim.wait_for_commands",
        True,
        "fast mode: sim time starts only once a joint_commands publisher exists, and "
        "goes no further than one command period until its first command arrives",
    ),
    ParamSpec(
        "sim.first_command_timeout",
        10.0,
        "fast mode: wall time a new commander may take for its first command before "
        "sim time runs on without it",
        "s",
        min=0.0,
        max=3600.0,
    ),
    # Backpressure (docs/kinematic_sim.md "Step lock"): consumers that publish
    # step_received set the pace; a consumer that does not report within this bound
    # is stepped past, counted (diagnostics consumer_timeouts) and warned about.
    ParamSpec(
        "sim.consumer_timeout",
        2.0,
        "fast mode: wall time to wait for every registered consumer (a step_received "
        "publisher, e.g. the recorder) to take the current step before stepping anyway",
        "s",
        min=0.0,
        max=60.0,
    ),
    ParamSpec(
        "sim.consumers",
        0,
        "fast mode: sim time starts only once this many consumers publish step_received "
        "and have reported (the experiment runner: 1, its recorder)",
        min=0,
        max=100,
        integer=True,
    ),
    ParamSpec("sim.start_x", 0.0, "x of the head's front at reset", "m", min=-100.0, max=100.0),
    ParamSpec(
        "sim.obstacle_x",
        2.0,
        "x of the pipe end or obstacle the head sensor sees",
        "m",
        min=-100.0,
        max=1000.0,
    ),
    ParamSpec("sim.range_min", 0.10, "head sensor minimum range", "m", min=0.0, max=10.0),
    ParamSpec("sim.range_max", 0.80, "head sensor maximum range", "m", min=0.01, max=100.0),
    ParamSpec(
        "sim.range_noise", 0.002, "head sensor noise (standard deviation)", "m", min=0.0, max=1.0
    ),
    ParamSpec("sim.seed", 0, "seed of the sensor noise", min=0, max=2**31 - 1, integer=True),
    ParamSpec(
        "sim.servo_band",
        0.05,
        "servo position error at which it reaches its stall torque (proportional band)",
        "rad",
        min=1e-4,
        max=1.0,
    ),
    ParamSpec(
        "sim.statics",
        Statics.COUPLED.value,
        "coupled: one convex program per step (joints, floor and walls together, friction "
        "in the joint torques); decoupled: the v1 lateral-then-axial pair (rigid limit)",
        choices=names(Statics),
    ),
    ParamSpec(
        "sim.tube_model",
        TubeModel.WEDGE.value,
        "circular tube, coupled statics: wedge = v1's fixed-height side contact with the "
        "lagged wedge; roll = each support section rolls on its two lower corners about the "
        "pipe axis, gravity restoring (docs/sim.md, Roll in the tube)",
        choices=names(TubeModel),
    ),
    ParamSpec(
        "sim.wall_friction",
        WallFriction.LAGGED.value,
        "coupled statics: relaxed = Anitescu's cone (a sliding wall contact moves off the "
        "wall by mu times its slip per step, which makes a slipping anchor's slide depend "
        "on the step); lagged = exact Coulomb on the last step's wall normal force "
        "(docs/sim.md, Wall friction)",
        choices=names(WallFriction),
    ),
    ParamSpec(
        "sim.solver",
        Backend.CLARABEL_REUSE.value,
        "backend of the coupled step's program (docs/sim.md Numerics): clarabel_reuse: "
        "one Clarabel solver per sparsity pattern, its data updated each step; "
        "clarabel: a new Clarabel solver per program (the reference); active_set: the "
        "program restricted to the modes of the last solution, solved by Newton and "
        "verified against the full program's optimality conditions, clarabel_reuse "
        "when the check fails",
        choices=names(Backend),
    ),
    ParamSpec(
        "sim.linear_stiffness",
        0.0,
        "axial stiffness of a linear joint beyond its play (gear train, lead-screw nut, "
        "mount); 0 = rigid (default: no measured value; 2e4 is an engineering estimate)",
        "N/m",
        min=0.0,
        max=1e9,
    ),
    ParamSpec(
        "sim.linear_backlash",
        0.0,
        "total axial play of a compliant linear joint (L12 datasheet: 0.00025, 0.25 mm "
        "mechanical backlash; default 0, see docs/sim.md Joints)",
        "m",
        min=0.0,
        max=0.01,
    ),
    ParamSpec(
        "sim.linear_rated_voltage",
        6.0,
        "voltage the linear actuator's force/speed "
        "are rated at; 0 = not scaled with linear_supply_voltage",
        "V",
        min=0.0,
        max=48.0,
    ),
    ParamSpec(
        "sim.friction_backward_scale",
        1.0,
        "friction for motion towards -x relative to +x (1 = symmetric)",
        min=0.0,
        max=10.0,
    ),
    ParamSpec(
        "sim.command_timeout",
        0.0,
        "hold (log) when joint_commands are older than this; 0 = never stale",
        "s",
        min=0.0,
        max=60.0,
    ),
)
