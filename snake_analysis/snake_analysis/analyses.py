"""The four analyses from recordings to summary dicts and figures (no rclpy).

Shared by snake-experiment (after it recorded) and snake-analyze (any bag):
both call analyse(kind, recordings, out_dir).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from enum import StrEnum
from pathlib import Path

import numpy as np
from snake_common.params import names

from snake_analysis import creep, locomotion, measurement, plots, stability
from snake_analysis import friction as fr
from snake_analysis.recording import Recording, RecordingError
from snake_analysis.results import SCHEMA_VERSION, Kind
from snake_analysis.run_parameters import assumed_warnings
from snake_analysis.run_parameters import parameter as _param
from snake_analysis.run_warnings import WarningKind

G = 9.80665  # standard gravity, m/s^2


class Role(StrEnum):
    """A run's role in its experiment besides the measurement itself (the runner's
    condition "role", stored in the bag)."""

    CALIBRATION = "calibration"  # the friction profile without load
    CREEP = "creep"  # every joint held on a slope


KINDS = names(Kind)
# The topics (short names) each analysis reads.
NEEDS = {
    Kind.LOCOMOTION: ("gait_state", "body_state", "head_range", "joint_states", "joint_commands"),
    Kind.FRICTION: ("body_state", "module_states", "joint_states", "joint_commands", "head_range"),
    Kind.RECTILINEAR: ("gait_state", "body_state", "head_range"),
    Kind.STABILITY: ("gait_state", "body_state", "module_states"),
}
# Firgelli L12 (100:1, 6 V class): 42 N at the stall current of 0.46 A; the
# current-to-force estimate of the real robot (docs/experiments.md).
L12_STALL_CURRENT_A = 0.46


def _same(a, b) -> bool:
    both_nan = isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b)
    return both_nan or a == b


def common_parameters(recordings: Sequence[Recording]) -> dict:
    """The parameters every run shares (what differs is in the per-run entries)."""
    if not recordings:
        return {}
    first = recordings[0].parameters
    return {
        k: v
        for k, v in first.items()
        if all(k in r.parameters and _same(r.parameters[k], v) for r in recordings[1:])
    }


def _base(kind: str, recordings: Sequence[Recording]) -> dict:
    return {
        "schema_version": SCHEMA_VERSION,
        "experiment": kind,
        "bags": [r.name for r in recordings],
        "parameters": common_parameters(recordings),
    }


# --- locomotion ---------------------------------------------------------------------------


def analyse_locomotion(recordings: Sequence[Recording], out: Path) -> dict:
    """The locomotion experiment's summary and figures from one bag: advance per cycle against
    the prediction."""
    if len(recordings) != 1:
        raise RecordingError("locomotion analyses one bag")
    rec = recordings[0]
    results = locomotion.analyse(rec)
    summary = _base(Kind.LOCOMOTION, recordings)
    summary.update(locomotion.summarise(results))
    figures = []
    if rec.joint_states is not None or rec.joint_commands is not None:
        figures.append(plots.joint_time_courses(rec, out / "joint_time_courses.png"))
    t, travel, source = locomotion.head_travel(rec)
    figures.append(plots.head_travel(t, travel, summary["cycles"], out / "head_travel.png", source))
    if rec.body is not None and rec.gait is not None:
        figures.append(
            plots.body_snapshots(
                rec,
                out / "body_snapshots.png",
                cycle=results[0].cycle,
                module_length=_param(rec, "robot.module_length"),
                module_width=_param(rec, "robot.module_width"),
                pipe_width=_param(rec, "pipe.diameter"),
            )
        )
    summary["figures"] = [p.name for p in figures]
    return summary


# --- friction -------------------------------------------------------------------------------


def friction_samples(
    rec: Recording, head: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    """(velocity, resistance force along sgn(v), normal force, source) of the head module.

    Simulation (body_state): v and the friction force on the head module; the
    force on a module opposes its motion, so the paper's F_f (signed with v)
    is its negative. The normal force is the floor's support force plus the
    wall normal force, both from body_state (m g cos(slope) for the floor in
    bags recorded before body_state carried support_force).

    Real robot (module_states only): v from the derivative of the head's linear
    joint, the force from the module's current with the L12's force constant,
    F = F_max (I - I_rest) / (I_stall - I_rest) with I_rest the median current
    while the joint is at rest; the normal force is the weight m g cos(slope).
    """
    mass = float(_param(rec, "robot.module_mass"))
    slope = math.radians(float(_param(rec, "pipe.slope_deg")))
    weight = mass * G * math.cos(slope)
    if rec.body is not None:
        b = rec.body
        v = b.velocity[:, head]
        force = -b.friction_force[:, head]
        support = weight if b.support_force is None else b.support_force[:, head]
        normal = support + np.abs(b.normal_force[:, head])
        return v, force, normal, "body_state"
    if rec.modules is None:
        raise RecordingError(f"{rec.name}: neither body_state nor module_states")
    m = rec.modules
    t = m.t
    x = m.linear_position[:, head]
    current = m.current[:, head].astype(float)
    ok = np.isfinite(x) & np.isfinite(current)
    t, x, current = t[ok], x[ok], current[ok]
    if t.size < 5:
        raise RecordingError(f"{rec.name}: too few module_states samples")
    v = np.gradient(x, t)
    at_rest = np.abs(v) < 1e-4
    i_rest = float(np.median(current[at_rest])) if at_rest.any() else float(current.min())
    f_max = float(_param(rec, "robot.linear_force"))
    gain = f_max / max(L12_STALL_CURRENT_A - i_rest, 1e-3)
    force = np.sign(v) * np.maximum(current - i_rest, 0.0) * gain
    return v, force, np.full_like(v, weight), "module_states current"


def friction_title(rec: Recording) -> str:
    """The figure's title: the law the simulator ran, when friction.* overrode the surface's.

    A bag of the real robot (no body_state) has no simulated law: the surface names it.
    """
    surface = str(_param(rec, "pipe.surface"))
    base = "Friction force against velocity"
    if rec.body is None:
        return f"{base} ({surface} surface)"
    from snake_sim.friction import PRESETS, law_from_params

    try:
        law = law_from_params(rec.parameters).model
    except ValueError:  # a bag with values the simulator refuses: say what is known
        return f"{base} ({surface} surface)"
    preset = PRESETS[surface].model if surface in PRESETS else None
    why = "the surface's preset" if law == preset else "set by friction.model"
    return f"{base}\n{surface} surface, simulated {law} law ({why})"


def is_calibration(rec: Recording) -> bool:
    """A no-load calibration run of the friction profile: stored so by snake-experiment
    friction, or a bag recorded elsewhere whose directory name starts with
    "calibration"."""
    return rec.condition.get("role") == Role.CALIBRATION or rec.name.startswith("calibration")


# A sweep level slower than this many creep widths feels the ramp (docs/experiments.md).
CREEP_RAMP_WIDTHS = 3.0


def is_creep(rec: Recording) -> bool:
    """The creep test's run (every joint held on a slope): stored so by snake-experiment
    friction --creep-seconds, or a bag whose directory name starts with "creep"."""
    return rec.condition.get("role") == Role.CREEP or rec.name.startswith("creep")


def analyse_friction(recordings: Sequence[Recording], out: Path, criterion: str = "bic") -> dict:
    """Through the measurement chain (measurement.py) when the bags hold it, the
    calibration run's no-load current subtracted; else body_state samples. A creep
    run among the bags gives the creep width with the sweep's fitted law."""
    creeps = [r for r in recordings if is_creep(r)]
    runs = [r for r in recordings if not is_calibration(r) and not is_creep(r)]
    cals = [r for r in recordings if is_calibration(r)]
    if not runs:
        raise RecordingError("only calibration or creep runs: no friction data")
    if len(creeps) > 1:
        raise RecordingError(f"{len(creeps)} creep runs: analyse one (with its sweep)")
    if all(r.modules is not None and r.joint_states is not None and r.joint_commands is not None
           for r in runs):  # fmt: skip
        summary, best = _friction_chain(recordings, runs, cals[0] if cals else None, out,
                                        criterion)  # fmt: skip
    else:
        summary, best = _friction_samples(runs, out, criterion)
    summary["creep"] = creep_summary(creeps[0], best) if creeps else None
    levels = summary.get("measurement", {}).get("levels")
    if summary["creep"] and summary["creep"].get("detected") and levels is not None:
        # the sweep's fits do not model the ramp: say which of their levels lie on it
        ramp = CREEP_RAMP_WIDTHS * summary["creep"]["creep_width_m_s"]
        summary["creep"]["sweep_levels_in_creep_regime"] = sum(
            abs(x["velocity_m_s"]) < ramp for x in levels
        )
    return summary


def creep_summary(rec: Recording, best: fr.Fit) -> dict:
    """The creep test's result (snake_analysis.creep): the head's creep speed from the
    head distance sensor, mu0 and mu_v from the sweep's best law; body_state's head
    speed beside it where recorded (never used)."""
    if rec.head_range is None:
        raise RecordingError(f"{rec.name}: the creep test needs head_range")
    hr = rec.head_range
    ok = hr.valid()
    # the sensor sees the pipe's end ahead: the head's x is that end less the range
    velocity = creep.creep_velocity(hr.t[ok], -hr.range[ok])
    mu0, mu_v, cov = creep.law_at_rest(best)
    slope = float(_param(rec, "pipe.slope_deg"))
    try:
        est = creep.creep_width(velocity, slope, mu0, mu_v, cov)
    except creep.CreepError as exc:
        return {"error": str(exc), "bag": rec.name, "model": best.model}
    out = {"bag": rec.name, "model": best.model, "velocity_source": "head_range",
           **est.to_dict()}  # fmt: skip
    if rec.body is not None:
        t = rec.body.t
        late = t >= t.min() + creep.TRIM * np.ptp(t)
        true_v = float(np.polyfit(t[late], rec.body.head_x[late], 1)[0])
        out["true_creep_velocity_m_s"] = -math.copysign(1.0, slope) * true_v
    return out


def _friction_chain(recordings, runs, calibration, out: Path, criterion: str) -> tuple:
    if len(runs) != 1:
        raise RecordingError(f"{len(runs)} friction runs: analyse one run (and its calibration)")
    rec = runs[0]
    chain = measurement.analyse(
        rec,
        calibration,
        mass=float(_param(rec, "robot.module_mass")),
        slope_deg=float(_param(rec, "pipe.slope_deg")),
        linear_force=float(_param(rec, "robot.linear_force")),
        criterion=criterion,
    )
    summary = _base(Kind.FRICTION, recordings)
    summary.update(chain.result.to_dict())
    summary["measurement"] = chain.summary
    summary["force_source"] = [chain.summary["force_source"]]
    summary["normal_force_N"] = chain.summary["normal_force_N"]
    summary["samples"] = int(sum(x.samples for x in chain.levels))
    summary["levels"] = len(chain.levels)
    v = np.array([x.velocity for x in chain.levels])
    f = np.array([x.force for x in chain.levels])
    figure = plots.friction_fits_figure(
        v, f, chain.summary["normal_force_N"], chain.result.fits, chain.result.best.model,
        title=friction_title(rec),
    )  # fmt: skip
    fig = plots.save(figure, out / "friction_fits.png")
    summary["figures"] = [fig.name]
    return summary, chain.result.best


def _friction_samples(recordings: Sequence[Recording], out: Path, criterion: str) -> tuple:
    vs, fs, ns, sources = [], [], [], set()
    for rec in recordings:
        v, f, n, source = friction_samples(rec)
        vs.append(v)
        fs.append(f)
        ns.append(n)
        sources.add(source)
    v, f, n = np.concatenate(vs), np.concatenate(fs), np.concatenate(ns)
    moving = np.abs(v) > 1e-6
    if moving.sum() < 10:
        raise RecordingError("the head module hardly moved: no friction data")
    result = fr.analyse(v[moving], f[moving], n[moving], criterion=criterion)
    summary = _base(Kind.FRICTION, recordings)
    summary.update(result.to_dict())
    summary["force_source"] = sorted(sources)
    summary["normal_force_N"] = float(np.median(n[moving]))
    summary["samples"] = int(moving.sum())
    figure = plots.friction_fits_figure(
        v[moving], f[moving], float(np.median(n[moving])), result.fits, result.best.model,
        title=friction_title(recordings[0]),
    )  # fmt: skip
    fig = plots.save(figure, out / "friction_fits.png")
    summary["figures"] = [fig.name]
    return summary, result.best


# --- rectilinear ------------------------------------------------------------------------------


def analyse_rectilinear(recordings: Sequence[Recording], out: Path) -> dict:
    """The rectilinear experiment's summary and figures: one bag per surface, travel against the
    ideal."""
    summary = _base(Kind.RECTILINEAR, recordings)
    runs, curves, ideal = [], {}, {}
    for rec in recordings:
        surface = str(rec.parameters.get("pipe.surface") or rec.name)
        results = locomotion.analyse(rec)
        s = locomotion.summarise(results)
        runs.append(
            {
                "surface": surface,
                "bag": rec.name,
                "cycles": s["cycles"],
                "distance_m": s["total_advance_m"],
                "ideal_m": s["total_predicted_m"],
                "ratio": s["ratio"],
                "loss_m": s["total_loss_m"],
                "backward_m": s["total_backward_m"],
            }
        )
        t, travel, _ = locomotion.head_travel(rec)
        curves[surface] = (t, travel)
        ideal[surface] = s["total_predicted_m"]
    summary["surfaces"] = runs
    summary["figures"] = [
        plots.travel_per_surface(curves, ideal, out / "head_travel_per_surface.png").name
    ]
    return summary


# --- stability ---------------------------------------------------------------------------------


def condition_of(rec: Recording) -> dict:
    """pipe, slope, voltage and curve of a run: stored parameters, else the messages."""
    p = rec.parameters
    curve = p.get("gait.anchor_curve")
    if not curve and rec.gait is not None:
        curve = next((c for c in rec.gait.anchor_curve if c), None)
    voltage = p.get("supply_voltage")
    if voltage is None and rec.modules is not None:
        voltage = float(np.nanmedian(rec.modules.supply_voltage))
    return {
        "pipe": p.get("pipe.shape"),
        "slope_deg": p.get("pipe.slope_deg"),
        "voltage": voltage,
        "curve": curve,
    }


def analyse_stability(
    recordings: Sequence[Recording],
    out: Path,
    threshold_m: float | None = None,
    failed: Sequence[dict] = (),
) -> dict:
    """failed: conditions whose run broke off ({pipe, slope_deg, voltage, curve, error})."""
    summary = _base(Kind.STABILITY, recordings)
    conditions, traces, notes = [], {}, []
    for cond in failed:
        conditions.append({**cond, "stable": None, "max_anchor_displacement_m": None})
    for rec in recordings:
        cond = condition_of(rec)
        limit = threshold_m or stability.default_threshold(
            float(_param(rec, "gait.linear_protrusion"))
        )
        cond["bag"] = rec.name
        try:
            rear, guessed = stability.rear_modules(rec)
            if guessed:
                notes.append(
                    {"kind": WarningKind.MISSING_ANCHOR_ROLES, "bag": rec.name, "message": guessed}
                )
            res = stability.analyse(rec, limit, rear)
        except RecordingError as exc:
            # One condition without a holding interval does not void the sweep.
            cond.update(stable=None, max_anchor_displacement_m=None, threshold_m=limit,
                        error=str(exc))  # fmt: skip
            conditions.append(cond)
            continue
        cond.update(res.to_dict())
        conditions.append(cond)
        if res.tracked is not None:
            key = (cond["pipe"], cond["slope_deg"])
            label = (
                f"{cond['curve']} {cond['voltage']:g} V"
                if cond["voltage"] is not None
                else str(cond["curve"])
            )
            traces.setdefault(key, {})[label] = (res.tracked.t, res.tracked.displacement)
    summary["conditions"] = conditions
    summary["warnings"] = notes  # the analysis' own; the runner adds the bags' before them
    summary["threshold_rule"] = (
        "stable when no anchored module moves more than the threshold (default "
        f"{stability.THRESHOLD_FRACTION:.0%} of gait.linear_protrusion) along the pipe axis "
        "over its whole anchored run, every phase of every push"
    )
    summary["noise_floor_mm"] = 1e3 * stability.DIC_RESOLUTION_M
    if all(c["stable"] is None for c in conditions):
        raise RecordingError("no condition could be analysed: " + conditions[0]["error"])
    figures = [plots.stability_matrix(conditions, out / "stability_matrix.png")]
    limit = min(c["threshold_m"] for c in conditions if c.get("threshold_m") is not None)
    for (pipe, slope), group in sorted(
        traces.items(), key=lambda kv: (str(kv[0][0]), kv[0][1] or 0)
    ):
        name = (
            f"displacement_{pipe}_{slope:g}deg.png"
            if slope is not None
            else f"displacement_{pipe}.png"
        )
        figures.append(
            plots.displacement_traces(
                group, limit, out / name, f"Anchored module, {pipe} pipe, {slope} deg"
            )
        )
    summary["figures"] = [p.name for p in figures]
    return summary


def analyse(kind: str, recordings: Sequence[Recording], out: Path, **kw) -> dict:
    """Run the analysis of `kind` on recordings, writing its figures and summary under
    out; return the summary."""
    if kind not in KINDS:
        raise ValueError(f"unknown analysis {kind!r} (one of {', '.join(KINDS)})")
    if not recordings:
        raise RecordingError("no recording to analyse")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for rec in recordings:  # this analysis' assumptions only, however often a recording is used
        rec.assumed.clear()
    summary = {
        Kind.LOCOMOTION: analyse_locomotion,
        Kind.FRICTION: analyse_friction,
        Kind.RECTILINEAR: analyse_rectilinear,
        Kind.STABILITY: analyse_stability,
    }[kind](recordings, out, **kw)
    # The run's other warnings (lost messages, lock-step breaks) are the caller's to add.
    summary["warnings"] = assumed_warnings(recordings)
    return summary
