"""The snake-in-pipe simulator core: state, one quasi-static step, outputs. No rclpy."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from snake_common.params import (
    SHARED,
    join_joints,
    joint_names,
    resolve,
    split_joints,
    table_default,
)

from snake_sim import actuators, chain, commands, coupled, step_solvers
from snake_sim.balance import solve_balance
from snake_sim.contact import solve_lateral
from snake_sim.errors import ConfigError
from snake_sim.friction import FrictionLaw, law_from_params
from snake_sim.pipe import Pipe
from snake_sim.sensor import RangeSensor
from snake_sim.settings import SIM, Statics
from snake_sim.tube import TubeModel

GRAVITY = coupled.GRAVITY
ALL_SPECS = SHARED + SIM
STALL_ITERATIONS = 10
RUNAWAY_SPEED = 0.1  # m/s: modules this fast (8x the actuators' speed) are falling, not walking


@dataclass(frozen=True)
class SimConfig:
    """Everything the simulation needs, built from the parameters (from_params)."""

    module_count: int
    module_length: float
    module_mass: float
    stroke: float
    revolute_limit: float
    limits: actuators.Limits
    pipe: Pipe
    friction: FrictionLaw
    sensor: RangeSensor
    servo_band: float
    start_x: float
    seed: int
    statics: str = table_default(SIM, "sim.statics")  # settings.Statics
    solver: str = table_default(SIM, "sim.solver")  # step_solvers.Backend
    linear_stiffness: float = table_default(SIM, "sim.linear_stiffness")  # N/m, 0 = rigid
    linear_backlash: float = table_default(SIM, "sim.linear_backlash")  # m, total play
    wall_friction: str = table_default(SIM, "sim.wall_friction")  # settings.WallFriction

    @classmethod
    def from_params(cls, overrides: dict | None = None) -> SimConfig:
        """From docs/design.md / sim.* parameter values (defaults for what is not given)."""
        try:
            v = resolve(overrides or {}, ALL_SPECS)
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        if v["sim.range_max"] <= v["sim.range_min"]:
            raise ConfigError("sim.range_max must be above sim.range_min")
        law = law_from_params(v, v["sim.friction_backward_scale"])
        if law.creep_width > 0 and v["sim.statics"] != Statics.COUPLED:
            raise ConfigError("friction.creep_width needs sim.statics coupled (docs/sim.md, Creep)")
        return cls(
            module_count=v["robot.module_count"],
            module_length=v["robot.module_length"],
            module_mass=v["robot.module_mass"],
            stroke=v["robot.linear_stroke"],
            revolute_limit=v["robot.revolute_limit"],
            limits=actuators.limits(
                v["supply_voltage"],
                v["robot.servo_torque"],
                v["robot.revolute_speed"],
                v["robot.linear_force"],
                v["robot.linear_speed"],
                v["sim.linear_rated_voltage"],
                v["linear_supply_voltage"],
            ),
            pipe=Pipe(
                v["pipe.shape"],
                v["pipe.diameter"],
                v["pipe.slope_deg"],
                v["robot.module_width"],
                v["robot.module_height"],
                v["sim.tube_model"] if v["sim.statics"] == Statics.COUPLED else TubeModel.WEDGE,
            ),
            friction=law,
            sensor=RangeSensor(
                v["sim.obstacle_x"], v["sim.range_min"], v["sim.range_max"], v["sim.range_noise"]
            ),
            servo_band=v["sim.servo_band"],
            start_x=v["sim.start_x"],
            seed=v["sim.seed"],
            statics=v["sim.statics"],
            solver=v["sim.solver"],
            linear_stiffness=v["sim.linear_stiffness"],
            linear_backlash=v["sim.linear_backlash"],
            wall_friction=v["sim.wall_friction"],
        )

    @property
    def joint_names(self) -> list[str]:
        """The joint names, revolute block then linear block."""
        return joint_names(self.module_count)

    @property
    def stiffness(self) -> float:
        """Servo spring rate: stall torque reached at a position error of servo_band."""
        return max(self.limits.tau_max, 1e-9) / self.servo_band


@dataclass
class Snapshot:
    """What the node publishes, in SI and pipe-frame terms (head first)."""

    time: float
    joint_names: list[str]
    joint_position: np.ndarray
    joint_velocity: np.ndarray
    joint_effort: np.ndarray
    revolute_setpoint: np.ndarray
    linear_setpoint: np.ndarray
    module_x: np.ndarray
    module_y: np.ndarray
    heading: np.ndarray
    wall_contact: np.ndarray
    normal_force: np.ndarray  # wall normal per module
    support_force: np.ndarray  # floor (support) normal per module
    friction_force: np.ndarray
    velocity: np.ndarray
    head_x: float
    points_x: np.ndarray
    points_y: np.ndarray
    point_force: np.ndarray  # lateral wall force lambda at F_1, B_1, .., F_N, B_N
    point_side: np.ndarray  # +1 on the +D/2 wall, -1 on the -D/2 wall, 0 free
    contact_x: np.ndarray  # F_1, B_1, .., F_N, B_N (module bodies' ends)
    contact_y: np.ndarray
    current: np.ndarray
    overload: np.ndarray
    moving: np.ndarray
    runaway: bool
    roll: np.ndarray | None = None  # per module about the pipe axis, rad (+ towards +y)
    solver: step_solvers.SolverReport = field(default_factory=step_solvers.SolverReport.none)


@dataclass
class _State:
    time: float = 0.0
    head: np.ndarray = field(default_factory=lambda: np.zeros(2))
    theta0: float = 0.0
    q: np.ndarray = field(default_factory=lambda: np.zeros(0))
    s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rev_ref: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cmd_rev: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cmd_lin: np.ndarray = field(default_factory=lambda: np.zeros(0))
    active: list = field(default_factory=list)
    nut: np.ndarray = field(default_factory=lambda: np.zeros(0))  # linear actuators' nuts
    torque: np.ndarray = field(default_factory=lambda: np.zeros(0))  # last step's efforts
    force: np.ndarray = field(default_factory=lambda: np.zeros(0))
    memory: coupled.Memory | None = None


class SnakeSim:
    """N modules in a pipe. set_command() stores setpoints; step(dt) advances."""

    def __init__(self, config: SimConfig):
        self.config = config
        self.reset()

    # inputs --------------------------------------------------------------------
    def reset(
        self,
        revolute: np.ndarray | None = None,
        linear: np.ndarray | None = None,
        config: SimConfig | None = None,
        head_y: float = 0.0,
        heading: float = 0.0,
    ) -> None:
        """Straight (or the given joint positions) with the head's front at sim.start_x.

        A start shape that does not fit the pipe is pushed into it by the walls
        in the first step, as the robot would be.
        """
        if config is not None:
            self.config = config
        cfg = self.config
        n = cfg.module_count - 1
        rev = np.zeros(n) if revolute is None else np.asarray(revolute, float).copy()
        lin = np.zeros(n) if linear is None else np.asarray(linear, float).copy()
        if rev.shape != (n,) or lin.shape != (n,):
            raise ConfigError(f"a start pose needs {n} revolute and {n} linear positions")
        self._state = _State(
            time=0.0,
            head=np.array([cfg.start_x, float(head_y)]),
            theta0=float(heading),
            q=rev.copy(),
            s=lin.copy(),
            rev_ref=rev.copy(),
            cmd_rev=rev.copy(),
            cmd_lin=lin.copy(),
            nut=lin.copy(),
            torque=np.zeros(n),
            force=np.zeros(n),
            memory=coupled.Memory.fresh(cfg.module_count),
        )
        self._rng = np.random.default_rng(cfg.seed)
        self._last = None
        self._solve = step_solvers.make(cfg.solver)
        self._snapshot = self._make_snapshot(
            np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), None, np.zeros(n, bool), False
        )

    def set_command(self, names, positions) -> None:
        """Validate and store setpoints; CommandError leaves the old ones."""
        cfg = self.config
        rev, lin = commands.validate(
            names, positions, cfg.joint_names, cfg.revolute_limit, cfg.stroke
        )
        self._state.cmd_rev = rev
        self._state.cmd_lin = lin

    def hold(self) -> None:
        """Watchdog: take the measured positions as setpoints."""
        st = self._state
        st.cmd_rev, st.cmd_lin, st.rev_ref = st.q.copy(), st.s.copy(), st.q.copy()
        st.nut = st.s.copy()

    @property
    def time(self) -> float:
        """Sim time of the model, s."""
        return self._state.time

    @property
    def snapshot(self) -> Snapshot:
        """The state after the last step."""
        return self._snapshot

    def range_reading(self) -> float:
        """A head range reading for the current pose, noise drawn."""
        return self.config.sensor.measure(self._snapshot.head_x, self._rng)

    # the step ------------------------------------------------------------------
    def step(self, dt: float) -> Snapshot:
        """Advance by dt: the servos' references and the linear nuts move at their
        DC-motor speeds for last step's loads, then the statics of the new shape."""
        if not (dt > 0 and math.isfinite(dt)):
            raise ConfigError(f"time step must be positive, got {dt}")
        if self.config.statics == Statics.COUPLED:
            return self._step_coupled(dt)
        return self._step_decoupled(dt)

    def _step_coupled(self, dt: float) -> Snapshot:
        cfg, st = self.config, self._state
        lim = cfg.limits
        st.rev_ref = _drive(st.rev_ref, st.cmd_rev, st.torque, lim.omega_max, lim.tau_max, dt)
        st.nut = _drive(st.nut, st.cmd_lin, st.force, lim.speed_max, lim.force_max, dt)
        out = coupled.step(
            cfg, st.head, st.theta0, st.q, st.s, st.rev_ref, st.nut, st.memory, dt, self._solve
        )
        dz = out.dz
        dq, ds = split_joints(dz[3:])  # dz: head x, y, theta0, then the joint vector
        st.head = st.head + dz[:2]
        st.theta0 += dz[2]
        st.q, st.s = st.q + dq, st.s + ds
        st.torque, st.force, st.memory = out.torque, out.linear_force, out.memory
        st.time += dt
        stalled = (np.abs(st.cmd_lin - st.nut) > 1e-9) & (
            np.sign(st.cmd_lin - st.nut) * out.linear_force >= lim.force_max * (1 - 1e-6)
        )
        forces = _Forces(
            out.lam, out.side, out.wall_normal, out.support, out.friction_x, out.velocity_x
        )
        runaway = bool(np.abs(out.velocity_x).mean() > RUNAWAY_SPEED)
        self._snapshot = self._make_snapshot(
            dq / dt, ds / dt, out.torque, out.linear_force, forces, stalled, runaway
        )
        self._snapshot.solver = step_solvers.SolverReport(
            cfg.solver, out.status, out.iterations, out.solves, out.fast_solves
        )
        return self._snapshot

    def _step_decoupled(self, dt: float) -> Snapshot:
        cfg, st = self.config, self._state
        lim = cfg.limits
        st.rev_ref = st.rev_ref + np.clip(
            st.cmd_rev - st.rev_ref, -lim.omega_max * dt, lim.omega_max * dt
        )
        ds_cmd = np.clip(st.cmd_lin - st.s, -lim.speed_max * dt, lim.speed_max * dt)
        s_try = st.s + ds_cmd
        lat = solve_lateral(
            st.head[1],
            st.theta0,
            st.q,
            s_try,
            st.rev_ref,
            cfg.module_length,
            0.5 * cfg.pipe.clearance,
            cfg.stiffness,
            lim.tau_max,
            st.active,
        )
        support, wall_point = self._normals(lat.lam)
        old_px, old_cx = self._relative_x(st.theta0, st.q, st.s)
        gravity = -cfg.module_mass * GRAVITY * math.sin(cfg.pipe.slope)

        def balance_for(s_new):
            px, cx = self._relative_x(lat.theta0, lat.q, s_new)
            u = np.concatenate((cx - old_cx, px - old_px))
            normal = np.concatenate((support, wall_point))
            return solve_balance(u, normal, cfg.friction, gravity * cfg.module_count, dt)

        scale = np.ones_like(ds_cmd)
        bal = balance_for(s_try)
        forces = self._linear_forces(bal.force, gravity)
        for _ in range(ds_cmd.size):
            over = np.where(ds_cmd != 0, np.abs(forces) - lim.force_max, -np.inf)
            j = int(np.argmax(over))
            if over[j] <= 1e-9:
                break
            lo, hi = 0.0, scale[j]
            for _ in range(STALL_ITERATIONS):
                scale[j] = 0.5 * (lo + hi)
                bal = balance_for(st.s + scale * ds_cmd)
                forces = self._linear_forces(bal.force, gravity)
                if abs(forces[j]) > lim.force_max:
                    hi = scale[j]
                else:
                    lo = scale[j]
            scale[j] = lo
            bal = balance_for(st.s + scale * ds_cmd)
            forces = self._linear_forces(bal.force, gravity)
        s_new = st.s + scale * ds_cmd
        rev_speed = (lat.q - st.q) / dt
        lin_speed = (s_new - st.s) / dt
        st.head = np.array([st.head[0] + bal.shift, lat.y0])
        st.theta0, st.q, st.s, st.active = lat.theta0, lat.q, s_new, lat.active
        st.time += dt
        linear_overload = scale < 1.0 - 1e-9
        st.nut = s_new.copy()
        n = cfg.module_count
        wall_f = bal.force[n:]
        out = _Forces(
            lat.lam,
            lat.side,
            wall_point[0::2] + wall_point[1::2],
            support,
            bal.force[:n] + wall_f[0::2] + wall_f[1::2],
            bal.velocity[:n],
        )
        self._snapshot = self._make_snapshot(
            rev_speed, lin_speed, lat.torque, forces, out, linear_overload, bal.runaway
        )
        return self._snapshot

    def follow(self, names, positions_at, duration: float, dt: float, on_step=None) -> Snapshot:
        """Command positions_at(t) at every step for t in (0, duration]; a trajectory
        sampler (a gait plan's phase, a key-pose drive) driving the sim directly."""
        t = 0.0
        while t < duration - 1e-9:
            t = min(t + dt, duration)
            self.set_command(names, [float(v) for v in np.ravel(positions_at(t))])
            snap = self.step(dt)
            if on_step is not None:
                on_step(snap)
        return self.snapshot

    # pieces ----------------------------------------------------------------------
    def _relative_x(self, theta0, q, s):
        """x of the contact points and of the module centres, head front at 0."""
        length = self.config.module_length
        px, py = chain.points((0.0, 0.0), theta0, q, s, length)
        cx, _ = chain.centres(px, py, chain.headings(theta0, q), length)
        contact_x, _ = chain.contact_points((0.0, 0.0), theta0, q, s, length)
        return contact_x, cx

    def _normals(self, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Support normal per module and wall normal per contact point (pipe.py's model)."""
        cfg = self.config
        n = cfg.module_count
        weight = np.full(n, cfg.module_mass * GRAVITY * math.cos(cfg.pipe.slope))
        lateral = lam[0::2] + lam[1::2]
        support, wall = cfg.pipe.normal_forces(weight, lateral)
        ratio = np.divide(wall, lateral, out=np.ones(n), where=lateral > 0)
        return support, lam * np.repeat(ratio, 2)

    def _linear_forces(self, contact_force: np.ndarray, gravity: float) -> np.ndarray:
        """Force each linear actuator carries: the external x-forces on the module
        bodies ahead of it (floor and wall friction of modules 1..j, their weight)."""
        n = self.config.module_count
        floor, wall = contact_force[:n], contact_force[n:]
        per_module = floor + wall[0::2] + wall[1::2]
        return -(np.cumsum(per_module)[:-1] + gravity * np.arange(1, n))

    def _make_snapshot(self, rev_speed, lin_speed, torque, lin_force, solved, lin_over, runaway):
        cfg, st = self.config, self._state
        n = cfg.module_count
        length = cfg.module_length
        px, py = chain.points(tuple(st.head), st.theta0, st.q, st.s, length)
        theta = chain.headings(st.theta0, st.q)
        cx, cy = chain.centres(px, py, theta, length)
        kx, ky = chain.contact_points(tuple(st.head), st.theta0, st.q, st.s, length)
        if solved is None:
            zeros = np.zeros(n)
            contact, wall_n, support_n, friction, velocity = (
                np.zeros(n, bool),
                zeros,
                zeros,
                zeros,
                zeros,
            )
            lam, side = np.zeros(2 * n), np.zeros(2 * n, int)
        else:
            lam, side = solved.lam, solved.side
            touching = np.abs(ky) >= _wall_half(cfg.pipe) - 1e-6
            point_contact = (lam > 1e-9) | touching
            contact = point_contact[0::2] | point_contact[1::2]
            wall_n, support_n = solved.wall_normal, solved.support
            friction, velocity = solved.friction, solved.velocity
        lim = cfg.limits
        over = (np.abs(torque) >= lim.tau_max * (1 - 1e-6)) | lin_over
        overload = np.concatenate((over, [False]))
        move = (np.abs(st.cmd_rev - st.q) > 1e-3) | (np.abs(st.cmd_lin - st.s) > 1e-4)
        moving = np.concatenate((move, [False]))
        return Snapshot(
            time=st.time,
            joint_names=cfg.joint_names,
            joint_position=np.array(join_joints(st.q, st.s)),
            joint_velocity=np.array(join_joints(rev_speed, lin_speed)),
            joint_effort=np.array(join_joints(torque, lin_force)),
            revolute_setpoint=st.cmd_rev.copy(),
            linear_setpoint=st.cmd_lin.copy(),
            module_x=cx,
            module_y=cy,
            heading=theta,
            wall_contact=contact,
            normal_force=wall_n,
            support_force=support_n,
            friction_force=friction,
            velocity=velocity,
            head_x=float(px[0]),
            points_x=px,
            points_y=py,
            point_force=lam,
            point_side=side,
            contact_x=kx,
            contact_y=ky,
            current=actuators.module_currents(lim, torque, rev_speed, lin_force, lin_speed),
            overload=overload,
            moving=moving,
            runaway=runaway,
            roll=cfg.pipe.section.roll(cy) if cfg.pipe.rolls else np.zeros(n),
        )


def _wall_half(pipe) -> float:
    """Lateral reach of the chain's points: the clearance, or in the rolling tube
    the section on its side (tube.py)."""
    return pipe.section.rho if pipe.rolls else 0.5 * pipe.clearance


@dataclass
class _Forces:
    lam: np.ndarray  # lateral wall force per body end
    side: np.ndarray
    wall_normal: np.ndarray  # per module
    support: np.ndarray
    friction: np.ndarray
    velocity: np.ndarray


def _drive(ref, cmd, effort, no_load, stall, dt):
    """Move each motor's position towards its command at its DC-motor speed for the
    effort it delivered in the last step (actuators.motor_speed)."""
    direction = np.sign(cmd - ref)
    speed = actuators.motor_speed(no_load, stall, direction * effort)
    return ref + np.clip(cmd - ref, -speed * dt, speed * dt)
