"""Runs of the graph: kinematic_sim, gait_planner and recorder as processes, a bag per run.

Every node gets the same `-p name:=value` list (the user's --param plus the
experiment's own), use_sim_time true, and the sim in fast mode. The recorder
starts first and the gait only once the recorder subscribes to every topic, so
the bag holds the whole run; on the way out (normal end, error or Ctrl-C) the
nodes get SIGINT in the order gait_planner, kinematic_sim, recorder, and the
runner waits for the recorder to close the bag.

A Graph keeps its processes for the next run when the nodes can take its
parameters (a sweep's conditions): the run's bag is closed with the recorder's
~/stop, the sim and the gait get the changed parameters and a ~/reset, and the
recorder starts the next bag (docs/experiments.md, "Reused graphs").
"""

from __future__ import annotations

import contextlib
import os
import shutil
import sys
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from snake_common.node_args import ros_arguments
from snake_common.params import SHARED, resolve
from snake_common.processes import NodeProcess, ProcessError, wait_until
from snake_common.stamps import seconds
from snake_record.selection import STACK_TOPICS

from snake_analysis.domain_guard import (
    DISCOVERY_S,
    DomainInUse,
    StackNode,
    foreign_nodes,
    refusal,
)

NAMESPACE = "/snake"
# docs/design.md's topic table: what every bag holds (the hand-started recorder's default too).
RECORDED = STACK_TOPICS
# The topics the analyses need; the gait starts once the recorder has them all.
REQUIRED = ("joint_commands", "joint_states", "module_states", "head_range", "gait_state",
            "body_state", "/clock")  # fmt: skip
# kinematic_sim's topics stamped once per step: the recorder acknowledges them on
# step_received and the fast-mode sim steps no further (docs/recorder.md, backpressure).
STEP_TOPICS = ("joint_states", "module_states", "head_range", "body_state", "/clock")
# Node-specific parameters (names from the packages' docs).
# The sim owns /clock and steps in lockstep with the commands and with the recorder
# (its one consumer: time starts once it is there).
SIM_FAST = {"sim.mode": "fast"}
SIM_DEFAULTS = {"sim.consumers": 1}  # a --param may name more (a test's own probe)
# The nodes a Graph starts, in order.
OURS = (StackNode.RECORDER, StackNode.KINEMATIC_SIM, StackNode.GAIT_PLANNER)
STARTUP_TIMEOUT_S = 60.0
POLL_S = 0.02  # how often the runner's waits look (its client's state, the nodes' exits)


@dataclass
class RunSpec:
    """One run of an experiment: its bag, parameters, drive and condition."""

    name: str  # bag directory name
    params: dict[str, Any]  # docs/design.md parameters for every node
    drive: Callable[[Any, threading.Event, Callable[[], None]], None]
    condition: dict[str, Any] = field(default_factory=dict)
    gait_remaps: tuple[str, ...] = ()  # ros remap rules for gait_planner only
    label: str = ""  # progress label (default: name)
    # The drive starts with a locomote goal: the sim holds its time at the start (and
    # after a reset) until the goal is accepted (sim.hold_until_release), so every run
    # begins with the same state at the goal's start, however long the way there took.
    holds: bool = False


class Progress:
    """One line per change on stderr; a carriage-return status line on a terminal."""

    def __init__(self, stream=None):
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self._lock = threading.Lock()
        self._last: dict[str, str] = {}

    def status(self, label: str, text: str) -> None:
        """Show a run's current status (once per change)."""
        with self._lock:
            if self._last.get(label) == text:
                return
            self._last[label] = text
            line = f"[{label}] {text}"
            if self.tty:
                self.stream.write("\r\033[K" + line)
            else:
                self.stream.write(line + "\n")
            self.stream.flush()

    def done(self, label: str, text: str) -> None:
        """Print a run's final line."""
        with self._lock:
            self._last.pop(label, None)
            self.stream.write(("\r\033[K" if self.tty else "") + f"[{label}] {text}\n")
            self.stream.flush()


def known_specs() -> tuple:
    """docs/design.md's table plus the gait's and the sim's own parameters (gait.*, sim.*)."""
    from snake_gait.params import ALL_SPECS as GAIT_SPECS
    from snake_sim.settings import SIM as SIM_SPECS

    names = {s.name for s in SHARED}
    extra = [s for s in (*GAIT_SPECS, *SIM_SPECS) if s.name not in names]
    return (*SHARED, *extra)


def node_env(domain_id: int) -> dict[str, str]:
    """The environment of a graph's node processes on ROS domain domain_id."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env["PYTHONUNBUFFERED"] = "1"
    return env


def node_parameter_names() -> dict[str, frozenset[str]]:
    """The parameters kinematic_sim and gait_planner declare (what set_parameters takes)."""
    from snake_common.params import GAIT, PIPE, ROBOT
    from snake_gait.params import ALL_SPECS as GAIT_SPECS
    from snake_sim.settings import SIM as SIM_SPECS

    return {
        "kinematic_sim": frozenset(s.name for s in (*SHARED, *SIM_SPECS)) - SIM_AT_START,
        "gait_planner": frozenset(s.name for s in (*ROBOT, *PIPE, *GAIT, *GAIT_SPECS)),
    }


# kinematic_sim reads these once, when it starts (its step, its mode); a condition that
# changes them needs new processes. Every other parameter is re-read by ~/reset.
SIM_AT_START = frozenset({"sim.mode", "sim.rate_hz"})


def changed_parameters(before: Mapping[str, Any], after: Mapping[str, Any]) -> dict[str, Any]:
    """The resolved parameters whose values differ (NaN, a preset, equals NaN)."""

    def same(a, b):
        if isinstance(a, float) and isinstance(b, float) and a != a and b != b:
            return True
        return a == b

    keys = set(before) | set(after)
    return {k: after.get(k) for k in sorted(keys) if not same(before.get(k), after.get(k))}


class Graph:
    """One set of node processes on one ROS domain, kept for the runs given to it.

    The first run starts kinematic_sim, gait_planner and the recorder with its
    parameters, recording its bag. A later run whose parameters the nodes can
    take without a restart (can_take) reuses them: its changed parameters are
    set on the sim and the gait, both reset (gait first, then the sim: straight
    at sim.start_x), and the recorder starts its bag (recorder.output, ~/start).
    reuse=False (--fresh-graphs) stops the processes after every run instead,
    which is how every run of a sweep was made before (the reference).
    """

    def __init__(self, out_dir: Path, domain_id: int, abort: threading.Event,
                 progress: Progress, client_factory: Callable[[int], Any],
                 reuse: bool = True):  # fmt: skip
        self.out_dir = Path(out_dir)
        self.domain_id = domain_id
        self.abort = abort
        self.progress = progress
        self.client_factory = client_factory
        self.reuse = reuse
        self.procs: dict[str, NodeProcess] = {}
        self.client = None
        self.values: dict[str, Any] = {}  # resolved parameters the nodes run with now
        self.kept: tuple = ()  # (gait remaps, holds) the processes were started with
        self.names = node_parameter_names()
        self.tails: dict[str, str] = {}  # the last log lines of nodes that exited badly

    @property
    def running(self) -> bool:
        """Whether the graph's node processes are started."""
        return bool(self.procs)

    def can_take(self, spec: RunSpec) -> bool:
        """Whether spec can run on the running processes (after a reset)."""
        if not (self.reuse and self.running) or (spec.gait_remaps, spec.holds) != self.kept:
            return False
        changed = changed_parameters(self.values, resolve(spec.params, known_specs()))
        settable = self.names["kinematic_sim"] | self.names["gait_planner"]
        return set(changed) <= settable

    def run(self, spec: RunSpec) -> Path:
        """Record spec's run; return its closed bag with its parameters stored."""
        from snake_analysis.conversions import store_parameters

        bag = self.out_dir / spec.name
        if bag.exists():
            raise ProcessError(f"{bag} exists already; choose another --out")
        label = spec.label or spec.name
        if self.can_take(spec):
            self.progress.status(label, "resetting the graph")
            self._reset(spec, bag)
        else:
            self.close()
            self.progress.status(label, "starting nodes")
            try:
                self._start(spec, bag)
            except DomainInUse:
                # Refused once our nodes were up: their bag holds no run, only what the
                # two graphs sent while starting. The refusal changes nothing.
                self.close()
                shutil.rmtree(bag, ignore_errors=True)
                raise
        self.progress.status(label, "graph up, recording")
        if spec.holds:
            client = self.client
            client.after_accept = lambda: client.trigger("kinematic_sim/release")
        spec.drive(self.client, self.abort, self._check)
        self.client.goal_accepted()  # a drive that sent no goal: release the sim anyway
        self._require_own_domain(OURS, "during this run")
        client = self.client
        client.watch_end()  # (before the processes stop: closing the graph closes the client)
        try:
            _settle(client, list(self.procs.values()))
            # The run ends with sim time held: nothing is stepped after this, so the gait
            # (on sim time) sends nothing more either, and the bag closed next holds every
            # message of the run. Without it a reused graph's sim stepped on after the
            # recorder's ~/stop (the recorder and any other consumer still acknowledge
            # steps), and those messages were in no bag (docs/experiments.md, "Reused
            # graphs").
            client.trigger("kinematic_sim/hold")
            _quiet(client, list(self.procs.values()))
        finally:
            client.unwatch_end()
        if self.reuse:
            self.client.trigger("recorder/stop")  # answers once the bag is closed
        else:
            self._stop_processes(spec.name)  # the recorder closes the bag as it exits
        if not (bag / "metadata.yaml").exists():
            raise ProcessError(f"{spec.name}: the recorder left no bag at {bag}")
        # The full parameter set of the run (defaults included), not only what was set.
        store_parameters(bag, resolve(spec.params, known_specs()), spec.condition or None)
        return bag

    def _check(self) -> None:
        if self.abort.is_set():
            raise ProcessError("aborted")
        for p in self.procs.values():
            p.check_running()

    def _foreign(self, ours) -> list[str]:
        return foreign_nodes(self.client.node_names(), NAMESPACE, ours)

    def _require_own_domain(self, ours, when: str) -> None:
        """DomainInUse if the domain has stack nodes beyond one of each of ours."""
        found = self._foreign(ours)
        if found:
            raise refusal(self.domain_id, found, when)

    def _start(self, spec: RunSpec, bag: Path) -> None:
        logs = self.out_dir / "logs" / spec.name
        # The client first: it looks for another graph before any node of this one
        # publishes (the first it finds ends the look; none found costs DISCOVERY_S).
        self.client = self.client_factory(self.domain_id)
        with contextlib.suppress(ProcessError):  # nothing found in the window: the normal case
            wait_until(lambda: self._foreign(()), DISCOVERY_S, "", interval=POLL_S)
        self._require_own_domain((), "before this graph started")
        env = node_env(self.domain_id)
        common = {**spec.params, "use_sim_time": True}
        recorder_params = {
            **common,
            "recorder.output": str(bag),
            "recorder.topics": list(RECORDED),
            "recorder.step_topics": list(STEP_TOPICS),
        }
        self.values = resolve(spec.params, known_specs())
        self.kept = (spec.gait_remaps, spec.holds)
        hold = {"sim.hold_until_release": spec.holds}
        for name, params, remaps in (  # OURS, in order
            ("recorder", recorder_params, ()),
            ("kinematic_sim", {**SIM_DEFAULTS, **common, **SIM_FAST, **hold}, ()),
            ("gait_planner", common, spec.gait_remaps),
        ):
            args = ros_arguments(params, namespace=NAMESPACE, remaps=remaps)
            self.procs[name] = NodeProcess(name, args, env, log=logs / f"{name}.log",
                                           new_session=True)  # fmt: skip
        if spec.gait_remaps:
            self.client.command_publisher()  # the runner commands: its topic must be recorded
        wait_until(
            lambda: not self.client.recorder_subscribed(REQUIRED),
            STARTUP_TIMEOUT_S,
            "the recorder to subscribe to " + ", ".join(REQUIRED),
            processes=self.procs.values(),
            interval=POLL_S,
        )
        self._require_own_domain(OURS, "beside this graph's nodes")

    def _reset(self, spec: RunSpec, bag: Path) -> None:
        values = resolve(spec.params, known_specs())
        changed = changed_parameters(self.values, values)
        client = self.client
        # The gait first: it holds straight from now on, so the sim, reset next,
        # receives no command of the last run's pose (docs/gait_planner.md, ~/reset).
        for node in ("gait_planner", "kinematic_sim"):
            client.set_parameters(node, {k: v for k, v in changed.items() if k in self.names[node]})
        self.values = values
        client.set_parameters("recorder", {"recorder.output": str(bag)})
        client.trigger("gait_planner/reset")
        # With spec.holds the sim holds its time from the reset until the goal is
        # accepted: the bag starts with the reset state and the goal at the reset's
        # time, as a fresh graph's bag and goal start at time 0.
        client.trigger("kinematic_sim/reset")
        client.trigger("recorder/start")

    def _stop_processes(self, name: str) -> None:
        codes = self.close()
        bad = {n: c for n, c in codes.items() if c not in (0, None)}
        detail = "; ".join(f"{n} exit {c}: {self.tails.get(n, '')}" for n, c in bad.items())
        if "recorder" in bad:
            # Without the recorder's own success there is no bag worth analysing.
            raise ProcessError(f"{name}: the recorder did not stop cleanly ({detail})")
        if bad:
            # The drive had finished and the recorder closed the bag: the data is whole.
            # Say so loudly, but analyse it.
            self.progress.done(name, f"warning: nodes did not stop cleanly ({detail})")

    def close(self) -> dict[str, int | None]:
        """Stop the processes (SIGINT: gait and sim together, the recorder last, so it
        sees the end and closes an open bag); their exit codes."""
        codes: dict[str, int | None] = {}
        if self.client is not None:
            self.client.close()
            self.client = None
        tails = {}
        for group in (("gait_planner", "kinematic_sim"), ("recorder",)):
            running = [self.procs[n] for n in group if n in self.procs]
            for p in running:
                p.interrupt()
            for p in running:
                codes[p.label] = p.stop()
                if codes[p.label] not in (0, None):
                    tails[p.label] = p.tail(3)
        self.procs = {}
        self.tails = tails
        return codes


def run_graph(
    spec: RunSpec,
    out_dir: Path,
    domain_id: int,
    abort: threading.Event,
    progress: Progress,
    client_factory: Callable[[int], Any],
) -> Path:
    """Run spec.drive against a fresh graph; return the closed bag's directory."""
    graph = Graph(out_dir, domain_id, abort, progress, client_factory, reuse=False)
    try:
        return graph.run(spec)
    finally:
        graph.close()


def _settle(client, procs, sim_seconds: float = 0.3, timeout: float = 10.0) -> None:
    """Let the recorder see the gait's final idle state: sim time moves on a bit more.
    The client subscribed to gait_state and joint_commands just now (watch_end): the
    first of each heard also means the hold's quiet (_quiet) can be heard."""
    try:
        wait_until(
            lambda: client.latest_gait() is not None and client.commands_heard > 0,
            timeout, "gait_state and joint_commands after the drive", POLL_S, procs,
        )  # fmt: skip
    except ProcessError:
        if client.latest_gait() is None:
            return  # a gait_planner that stopped publishing: nothing to settle
    first = client.latest_gait()
    start = seconds(first.header.stamp)

    def later():
        g = client.latest_gait()
        return g is not None and seconds(g.header.stamp) >= start + sim_seconds

    try:
        wait_until(later, timeout, "sim time to advance after the gait", POLL_S, procs)
    except ProcessError:
        time.sleep(0.2)  # a gait_planner that stops publishing when idle: give DDS a moment


def _quiet(client, procs, quiet_s: float = 0.25, timeout: float = 10.0) -> None:
    """Wait until joint_commands have ceased: the gait's answer to the last /clock sent
    before the hold is on its way to the recorder too, and belongs in the bag."""
    heard = [client.commands_heard, time.monotonic()]

    def ceased():
        now = client.commands_heard
        if now != heard[0]:
            heard[:] = [now, time.monotonic()]
        return time.monotonic() - heard[1] >= quiet_s

    wait_until(ceased, timeout, "joint_commands to cease after the sim was held", POLL_S, procs)


# Settings every experiment starts the graph with (the user's --param overrides).
# gait.closed_loop off: timed phases, as the paper's MATLAB runs. With the closed
# loop, a phase starts only when every joint reached the previous one's end; an
# anchor that slips (the stability experiment's very subject) then stalls the gait
# until gait.phase_timeout_s instead of being observed slipping.
GRAPH_DEFAULTS: dict[str, Any] = {"gait.closed_loop": False}


def experiment_params(user: Mapping[str, Any], fixed: Mapping[str, Any]) -> dict[str, Any]:
    """The graph defaults, the experiment's own settings, the user's --param on top."""
    return {**GRAPH_DEFAULTS, **fixed, **user}
