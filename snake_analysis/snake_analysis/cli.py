"""snake-experiment and snake-analyze (flags fixed by docs/design.md; docs/experiments.md).

Exit codes: 0 success, 1 the run or the analysis failed (one-line reason on
stderr), 2 bad command line, 130 interrupted (Ctrl-C; bags recorded so far are
kept and closed).
"""

from __future__ import annotations

import argparse
import math
import os
import queue
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait
from pathlib import Path

from snake_common.domains import NoFreeDomainError, worker_domains
from snake_common.params import (
    GaitPattern,
    ParameterError,
    joint_names,
    lookup,
    parse_assignment,
    resolve,
)
from snake_common.processes import ProcessError

from snake_analysis import analyses, experiments, report, run_warnings
from snake_analysis import friction as fr
from snake_analysis.domain_guard import DomainInUse
from snake_analysis.preload import Preload
from snake_analysis.recording import RecordingError
from snake_analysis.results import Kind, write_summary
from snake_analysis.runner import Graph, Progress, RunSpec, experiment_params, known_specs

EXIT_OK, EXIT_FAIL, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
KINDS = analyses.KINDS


class UsageError(ValueError):
    """A command line the CLI refuses (exit status EXIT_USAGE)."""


def _floats(text: str) -> list[float]:
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected numbers separated by commas: {text!r}"
        ) from None


def _words(text: str) -> list[str]:
    return [x.strip() for x in text.split(",") if x.strip()]


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        self.exit(EXIT_USAGE, f"{self.prog}: {message}\n")


def experiment_parser() -> argparse.ArgumentParser:
    """The argument parser of snake-experiment."""
    p = _Parser(
        prog="snake-experiment",
        description="Run one of the paper's experiments through the node graph, record, analyse.",
    )
    p.add_argument("kind", choices=KINDS)
    p.add_argument("--param", action="append", default=[], metavar="NAME:=VALUE",
                   help="a docs/design.md parameter, passed to every node")  # fmt: skip
    p.add_argument("--cycles", type=int, default=None, help="locomotion (3) and rectilinear (3)")
    p.add_argument("--out", required=True, type=Path, help="output directory")
    p.add_argument("--workers", "--jobs", dest="workers", type=int, default=None,
                   help="graphs run in parallel, each its own node processes "
                   "(default: one per core)")  # fmt: skip
    p.add_argument("--fresh-graphs", action="store_true",
                   help="new node processes for every run instead of resetting them")  # fmt: skip
    p.add_argument("--timeout", type=float, default=600.0, help="wall seconds per run")
    g = p.add_argument_group("stability sweep (defaults: the paper's conditions)")
    g.add_argument("--curves", type=_words, default=list(experiments.STABILITY_CURVES))
    g.add_argument("--slopes", type=_floats, default=list(experiments.STABILITY_SLOPES))
    g.add_argument("--pipes", type=_words, default=list(experiments.STABILITY_PIPES))
    g.add_argument("--voltages", type=_floats, default=list(experiments.STABILITY_VOLTAGES))
    g.add_argument("--pushes", type=int, default=experiments.STABILITY_PUSHES,
                   help="anchor_test pushes per condition (default %(default)s)")  # fmt: skip
    g.add_argument("--threshold", type=float, default=None,
                   help="stability threshold, m (default 5 %% of gait.linear_protrusion)")  # fmt: skip
    f = p.add_argument_group("friction")
    f.add_argument("--speeds", type=_floats, default=list(experiments.FRICTION_SPEEDS_MM_S),
                   help="head linear joint speeds, mm/s, each run out and back")  # fmt: skip
    f.add_argument("--criterion", choices=fr.CRITERIA, default=fr.Criterion.BIC)
    f.add_argument("--creep-seconds", type=float, default=0.0,
                   help="friction: sim seconds of the creep test after the sweep (the "
                        f"protocol's {experiments.CREEP_PROTOCOL_S:g}; default 0: none)")  # fmt: skip
    f.add_argument("--creep-slope-deg", type=float, default=experiments.CREEP_SLOPE_DEG,
                   help="friction: the creep test's slope, below break-away (default %(default)s)")  # fmt: skip
    f.add_argument("--surfaces", type=_words, default=list(experiments.SURFACES),
                   help="rectilinear: surfaces to run")  # fmt: skip
    run_warnings.add_arguments(p)
    return p


def analyze_parser() -> argparse.ArgumentParser:
    """The argument parser of snake-analyze."""
    p = _Parser(prog="snake-analyze", description="Analyse recorded bags (simulation or robot).")
    p.add_argument("kind", choices=KINDS)
    p.add_argument("bags", nargs="+", type=Path, metavar="BAG")
    p.add_argument("--out", type=Path, default=None, help="default: the first bag's parent")
    p.add_argument("--threshold", type=float, default=None, help="stability threshold, m")
    p.add_argument("--criterion", choices=fr.CRITERIA, default=fr.Criterion.BIC)
    run_warnings.add_arguments(p)
    return p


def user_params(assignments: Sequence[str]) -> dict:
    """--param NAME:=VALUE list -> validated {name: value} (only what the user set)."""
    raw = dict(parse_assignment(a) for a in assignments)
    values = resolve(raw, known_specs())
    return {name: values[name] for name in raw}


# --- runs -------------------------------------------------------------------------------------


def _locomote_drive(pattern: str, cycles: int, label: str, progress: Progress, timeout: float):
    def drive(client, abort, check):
        def feedback(fb):
            progress.status(label, f"cycle {fb.cycle}/{cycles} phase {fb.phase}: "
                            + report.advance(fb.predicted_distance, fb.measured_distance,
                                             fb.measured_by, fb.cycle - 1))  # fmt: skip

        result = client.locomote(pattern, cycles, timeout, abort, feedback, check)
        progress.status(label, f"{result.cycles_completed} cycles done: "
                        + report.advance(result.predicted_distance, result.measured_distance,
                                         result.measured_by))  # fmt: skip

    return drive


def _stability_drive(label: str, progress: Progress, timeout: float, pushes: int):
    """The anchor_test pattern: the rear anchors, the front pushes `pushes` times."""

    def drive(client, abort, check):
        from snake_analysis.experiment_node import GoalFailed

        def feedback(fb):
            progress.status(label, f"push {fb.cycle}/{pushes} phase {fb.phase}")

        try:
            client.locomote("anchor_test", pushes, timeout, abort, feedback, check)
            progress.status(label, f"{pushes} push(es) done")
        except GoalFailed as exc:
            # An anchor that gives way can stall the gait (a phase never reaches its
            # end): that is a result of the condition, analysed from the bag as it is.
            progress.status(label, f"gait stopped: {exc}")

    return drive


def _friction_drive(profile, names, label, progress, timeout):
    def drive(client, abort, check):
        progress.status(label, f"head linear joint: {len(profile.segments)} segments, "
                        f"{profile.duration:.0f} s sim time")  # fmt: skip
        client.run_profile(profile.position, profile.duration, names, "lin_1", abort, check,
                           timeout)  # fmt: skip

    return drive


def _hold_drive(seconds, names, label, progress, timeout):
    def drive(client, abort, check):
        progress.status(label, f"every joint held, {seconds:g} s sim time on the slope")
        client.run_profile(lambda t: 0.0, seconds, names, "lin_1", abort, check, timeout)

    return drive


# The pattern these kinds run, as parameters are written (a plain string, as in a bag).
RECTILINEAR = GaitPattern.RECTILINEAR.value

# Parameters an experiment sweeps itself, and the flag that sets them instead.
SWEPT = {
    Kind.RECTILINEAR: {"pipe.surface": "--surfaces"},
    Kind.STABILITY: {
        "pipe.shape": "--pipes",
        "pipe.slope_deg": "--slopes",
        "supply_voltage": "--voltages",
        "gait.anchor_curve": "--curves",
    },
}


def build_runs(args, params: dict, progress: Progress) -> list[RunSpec]:
    """The runs (bag name, parameters, drive) of an experiment kind for the parsed arguments."""
    kind = args.kind
    timeout = args.timeout
    for name, flag in SWEPT.get(kind, {}).items():
        if name in params:
            raise UsageError(f"{kind} sweeps {name}: use {flag} instead of --param {name}")
    if kind == Kind.LOCOMOTION:
        cycles = args.cycles or 3
        p = experiment_params(params, {})
        pattern = lookup(p, "gait.pattern")
        drive = _locomote_drive(pattern, cycles, "locomotion", progress, timeout)
        return [RunSpec("bag", p, drive, label="locomotion")]
    if kind == Kind.RECTILINEAR:
        cycles = args.cycles or 3
        runs = []
        for surface in args.surfaces:
            p = experiment_params(params, {"gait.pattern": RECTILINEAR, "pipe.surface": surface,
                                           "pipe.slope_deg": 0.0,  # the paper's level pipe
                                           "gait.linear_protrusion":
                                           experiments.RECTILINEAR_PROTRUSION})  # fmt: skip
            label = f"bag_{surface}"
            runs.append(RunSpec(label, p, _locomote_drive("rectilinear", cycles, label, progress,
                                                          timeout),
                                condition={"surface": surface}))  # fmt: skip
        return runs
    if kind == Kind.FRICTION:
        # gait_planner idles here; rectilinear is the pattern that fits four modules.
        fixed = {"robot.module_count": experiments.FRICTION_MODULES, "gait.pattern": RECTILINEAR}
        p = experiment_params(params, fixed)
        values = resolve(p, known_specs())
        profile = experiments.FrictionProfile.build(
            [s * 1e-3 for s in args.speeds], values["robot.linear_stroke"]
        )
        names = joint_names(values["robot.module_count"])
        # The runner commands the joints itself: gait_planner runs (its gait_state is
        # recorded) but its command stream goes to a topic nobody follows.
        drive = _friction_drive(profile, names, "friction", progress, timeout)
        remap = ("joint_commands:=gait_joint_commands",)
        # The same profile without contact load first: its current is the actuator's
        # no-load current per segment (docs/experiments.md, "friction").
        cal = {**p, **experiments.NO_LOAD}
        cal_drive = _friction_drive(profile, names, "calibration", progress, timeout)
        runs = [
            RunSpec("calibration", cal, cal_drive, condition={"role": analyses.Role.CALIBRATION.value},
                    gait_remaps=remap, label="calibration"),
            RunSpec("bag", p, drive, gait_remaps=remap, label="friction"),
        ]  # fmt: skip
        if args.creep_seconds > 0:
            # Every joint held where the sim starts: the slope's weight is the only load.
            hold = _hold_drive(args.creep_seconds, names, "creep", progress, timeout)
            creep_p = experiments.creep_params(p, args.creep_slope_deg)
            runs.append(RunSpec("creep", creep_p, hold, condition={"role": analyses.Role.CREEP.value},
                                gait_remaps=remap, label="creep"))  # fmt: skip
        return runs
    if kind == Kind.STABILITY:
        conds = experiments.stability_conditions(args.curves, args.slopes, args.pipes,
                                                 args.voltages)  # fmt: skip
        if not conds:
            raise UsageError("the stability sweep is empty")
        runs = []
        for c in conds:
            p = experiment_params(params, c.params())
            drive = _stability_drive(c.name, progress, timeout, args.pushes)
            runs.append(RunSpec(c.name, p, drive, condition=c.to_dict(), holds=True))
        return runs
    raise UsageError(f"unknown experiment {kind}")


def default_workers() -> int:
    """One worker per core: a worker's graph is one busy sim process and two light ones."""
    return max(1, os.cpu_count() or 1)


def run_all(
    runs: list[RunSpec],
    out: Path,
    workers: int,
    progress: Progress,
    failures: dict[int, str] | None = None,
    reuse: bool = True,
    on_bag: Callable[[Path], None] = lambda bag: None,
) -> list[Path]:
    """Run every spec, up to `workers` at once, each worker with its own graph and domain.

    A worker takes the next spec in order and, with reuse, runs it on the node
    processes it already has (runner.Graph); a run that fails discards them (the
    next starts fresh ones). With a `failures` dict, a run that fails (not an
    interrupt) is noted there by index and the others go on (a sweep);
    otherwise the first failure stops all. on_bag(bag) is called with each bag
    as its run has closed it (from the worker's thread: it must return at once).
    """
    from snake_analysis.experiment_node import ExperimentClient

    workers = max(1, min(workers, len(runs)))
    own = os.environ.get("ROS_DOMAIN_ID")
    domains = worker_domains(workers, int(own) if own and own.strip().isdigit() else None)
    todo: queue.Queue[tuple[int, RunSpec]] = queue.Queue()
    for item in enumerate(runs):
        todo.put(item)
    abort = threading.Event()
    bags: dict[int, Path] = {}
    total = len(runs)
    finished = [0]
    lock = threading.Lock()

    def worker(domain: int) -> None:
        graph = Graph(out, domain, abort, progress, ExperimentClient, reuse=reuse)
        try:
            while not abort.is_set():
                try:
                    i, spec = todo.get_nowait()
                except queue.Empty:
                    return
                try:
                    bags[i] = graph.run(spec)
                    on_bag(bags[i])
                except DomainInUse:
                    raise  # every later run would meet the other graph too
                except ProcessError as exc:
                    graph.close()  # whatever state it is in: the next run starts afresh
                    if failures is None or abort.is_set():
                        raise
                    with lock:
                        failures[i] = str(exc)
                    progress.done(spec.name, f"failed: {exc}")
                    continue
                with lock:
                    finished[0] += 1
                    if total > 1:
                        progress.done(spec.name, f"recorded ({finished[0]}/{total})")
        finally:
            graph.close()

    pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="run")
    futures = [pool.submit(worker, d) for d in domains]
    try:
        # Short waits: a SIGINT that the OS hands to a worker thread only becomes
        # the main thread's KeyboardInterrupt once the main thread runs again.
        pending = set(futures)
        while pending:
            done, pending = wait(pending, timeout=0.2, return_when=FIRST_EXCEPTION)
            for f in done:
                f.result()  # re-raise the first failure
    except BaseException:
        abort.set()  # the other workers stop their graphs in their finally blocks
        raise
    finally:
        for f in futures:
            f.cancel()
        pool.shutdown(wait=True)
    return [bags[i] for i in range(len(runs)) if i in bags]


def _reads(kind: str) -> dict:
    """What the analysis reads of each bag: its warnings, its recording."""
    from snake_analysis.conversions import read_recording

    return {
        "warnings": run_warnings.bag_warnings,
        "recording": lambda bag: read_recording(bag, analyses.NEEDS[kind]),
    }


def _analyse(kind: str, bags, out: Path, args, failed=(), preload: Preload | None = None) -> dict:
    """Analyse the bags (what preload read of them already, if given) into out."""
    kw = {"failed": list(failed)} if failed else {}
    if kind == Kind.STABILITY:
        kw["threshold_m"] = args.threshold
    if kind == Kind.FRICTION:
        kw["criterion"] = args.criterion
    reads = _reads(kind)
    if preload is not None:
        reads = {name: preload.reader(name) for name in reads}
    try:
        warnings = run_warnings.gate(bags, failed, args.allow_loss, reads["warnings"])
    except run_warnings.LossRefused as exc:
        write_summary(out, {"experiment": kind, "analysed": False, "warnings": exc.warnings})
        raise
    summary = analyses.analyse(kind, [reads["recording"](b) for b in bags], out, **kw)
    summary["warnings"] = warnings + summary["warnings"]  # + the defaults assumed
    write_summary(out, summary)
    return summary


def _fail(prog: str, message: str, code: int = EXIT_FAIL) -> int:
    print(f"{prog}: {' '.join(str(message).split())}", file=sys.stderr)
    return code


class Terminated(KeyboardInterrupt):
    """SIGTERM: the same clean stop as Ctrl-C (the nodes run in their own sessions
    and would otherwise outlive the runner)."""


def _on_sigterm(signum, frame):
    raise Terminated()


def experiment_main(argv: Sequence[str] | None = None) -> int:
    """snake-experiment: run an experiment's graphs, record, analyse; return the exit status."""
    args = experiment_parser().parse_args(argv)
    prog = "snake-experiment"
    if threading.current_thread() is threading.main_thread():
        # Explicitly, as rclpy nodes do: a process started from a non-interactive
        # shell's background job inherits SIGINT ignored, and Python then leaves
        # it ignored, so Ctrl-C/SIGINT from a supervisor would never stop the run.
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        params = user_params(args.param)
        if args.cycles is not None and args.cycles < 1:
            raise UsageError("--cycles must be at least 1")
        if args.workers is not None and args.workers < 1:
            raise UsageError("--workers must be at least 1")
        if args.threshold is not None and not args.threshold > 0:
            raise UsageError("--threshold must be positive")
        if args.pushes < 1:
            raise UsageError("--pushes must be at least 1")
        if not (math.isfinite(args.creep_seconds) and args.creep_seconds >= 0):
            raise UsageError("--creep-seconds must be >= 0")
        progress = Progress()
        runs = build_runs(args, params, progress)
    except (ParameterError, UsageError, ValueError) as exc:
        return _fail(prog, exc, EXIT_USAGE)
    out = args.out
    try:
        out.mkdir(parents=True, exist_ok=True)
        failures: dict[int, str] | None = {} if args.kind == Kind.STABILITY else None
        # friction: the calibration, then the run (each commands every tick itself)
        workers = 1 if args.kind == Kind.FRICTION else (args.workers or default_workers())
        # Only the sweep reuses its graphs (its conditions differ in parameters that
        # the sim and the gait take on reset); the other experiments run few graphs.
        reuse = args.kind == Kind.STABILITY and not args.fresh_graphs
        # Each bag is read for the analysis as its run ends, while the others run.
        preload = Preload(_reads(args.kind))
        bags = run_all(runs, out, workers, progress, failures, reuse, preload.add)
        failed = [
            {**runs[i].condition, "bag": runs[i].name, "error": msg}
            for i, msg in sorted((failures or {}).items())
        ]
        if not bags:
            raise ProcessError(f"every condition failed, first: {failed[0]['error']}")
        progress.done(args.kind, f"recorded {len(bags)} bag(s); analysing")
        summary = _analyse(args.kind, bags, out, args, failed, preload)
    except KeyboardInterrupt as exc:
        how = "terminated" if isinstance(exc, Terminated) else "interrupted"
        return _fail(prog, f"{how}; nodes stopped, bags so far kept in {out}",
                     EXIT_INTERRUPTED)  # fmt: skip
    except run_warnings.LossRefused as exc:
        run_warnings.report(prog, exc.warnings, False, sys.stderr)
        return _fail(prog, exc)
    except (ProcessError, NoFreeDomainError, RecordingError, OSError, ValueError) as exc:
        return _fail(prog, exc)
    print(f"{prog}: {args.kind}: summary {out / 'summary.json'}", file=sys.stderr)
    for name in summary.get("figures", []):
        print(f"{prog}: figure {out / name}", file=sys.stderr)
    report.show(summary)
    strict = run_warnings.report(prog, summary["warnings"], args.strict, sys.stderr)
    if failed:
        first = failed[0]
        return _fail(prog, f"{len(failed)} of {len(runs)} conditions failed (errors in "
                     f"summary.json), first {first['bag']}: {first['error']}")  # fmt: skip
    return EXIT_FAIL if strict else EXIT_OK


def analyze_main(argv: Sequence[str] | None = None) -> int:
    """snake-analyze: analyse recorded bags; return the exit status."""
    args = analyze_parser().parse_args(argv)
    prog = "snake-analyze"
    out = args.out or args.bags[0].resolve().parent
    try:
        if args.threshold is not None and not args.threshold > 0:
            raise UsageError("--threshold must be positive")
        for b in args.bags:
            if not b.exists():
                raise RecordingError(f"no bag at {b}")
        summary = _analyse(args.kind, args.bags, out, args)
    except UsageError as exc:
        return _fail(prog, exc, EXIT_USAGE)
    except KeyboardInterrupt:
        return _fail(prog, "interrupted", EXIT_INTERRUPTED)
    except run_warnings.LossRefused as exc:
        run_warnings.report(prog, exc.warnings, False, sys.stderr)
        return _fail(prog, exc)
    except (RecordingError, OSError, ValueError) as exc:
        return _fail(prog, exc)
    print(f"{prog}: {args.kind}: summary {out / 'summary.json'}", file=sys.stderr)
    report.show(summary)
    strict = run_warnings.report(prog, summary["warnings"], args.strict, sys.stderr)
    return EXIT_FAIL if strict else EXIT_OK


def experiment_entry() -> None:
    """Console entry point of snake-experiment."""
    sys.exit(experiment_main())


def analyze_entry() -> None:
    """Console entry point of snake-analyze."""
    sys.exit(analyze_main())
