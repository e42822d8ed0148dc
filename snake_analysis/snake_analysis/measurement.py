"""Friction through the robot's measurement chain, the same in simulation and on the robot.

What the robot can measure (docs/experiments.md, "friction"):

- velocity: the head linear joint's encoder, joint_states `lin_1` velocity (its
  position's time derivative where no velocity is sent);
- force: the linear actuator's supply current less its no-load current,
  F = k_F (I - I_0), k_F = robot.linear_force / L12_STALL_CURRENT_A (Firgelli
  L12 datasheet: 42 N at 0.46 A; force and current both scale with the supply,
  so k_F does not). I_0 grows with speed (gearbox and motor losses), so it is
  taken per segment from a calibration run of the same profile without contact
  load (the head lifted on the robot, a frictionless surface in simulation),
  matched by commanded speed and direction. Without a calibration, the median
  current at rest is used and flagged: then the speed-dependent no-load current
  shows up as a spurious viscous term. Or the actuator's own force reading,
  joint_states effort, where a driver reports it;
- segments: the runs of constant commanded speed of `lin_1` in joint_commands.

body_state (simulation only) is the ground truth: it is never used for the fit,
only to report how far the chain's force and velocity are from it, and how much
of the fitted parameters' error each one causes (error_decomposition).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from snake_analysis import friction as fr
from snake_analysis.recording import Recording, RecordingError

G = 9.80665  # standard gravity, m/s^2
L12_STALL_CURRENT_A = 0.46  # Firgelli L12 (100:1, 6 V class) at its 42 N maximum
JOINT = "lin_1"
AT_REST_M_S = 1e-4


class ForceSource(StrEnum):
    """What the chain's force is read from."""

    CURRENT = "current"  # the linear actuator's current less its no-load current
    EFFORT = "effort"  # joint_states' effort of lin_1 (a driver that reports force)


@dataclass(frozen=True)
class Samples:
    """Per module_states sample of a run: what the chain measures and the truth."""

    t: np.ndarray
    segment: np.ndarray  # label per sample, -1 outside a constant-speed segment
    keys: list[tuple[int, float, int]]  # per label: (direction, speed m/s, occurrence)
    velocity: np.ndarray  # m/s, encoder
    current: np.ndarray  # A
    effort: np.ndarray | None  # N, joint_states effort
    true_velocity: np.ndarray | None  # m/s, body_state
    true_force: np.ndarray | None  # N, body_state, signed with the motion


def command_segments(rec: Recording, joint: str = JOINT) -> tuple[np.ndarray, np.ndarray, list]:
    """(command times, label per command, keys): runs of one constant commanded speed."""
    rec.require("joint_commands")
    cmd = rec.joint_commands
    col = cmd.column(joint)
    v = cmd.velocity[:, col]
    if not np.isfinite(v).any():
        v = np.gradient(cmd.position[:, col], cmd.t)
    labels = np.full(v.size, -1)
    keys: list[tuple[int, float, int]] = []
    seen: dict[tuple[int, float], int] = {}
    i = 0
    while i < v.size:
        if not (np.isfinite(v[i]) and abs(v[i]) > 1e-9):
            i += 1
            continue
        j = i
        while j + 1 < v.size and np.isfinite(v[j + 1]) and abs(v[j + 1] - v[i]) <= 0.01 * abs(v[i]):
            j += 1
        if j - i >= 4:
            speed = float(f"{abs(np.median(v[i : j + 1])):.3g}")
            key = (int(np.sign(v[i])), speed)
            seen[key] = seen.get(key, -1) + 1
            labels[i : j + 1] = len(keys)
            keys.append((*key, seen[key]))
        i = j + 1
    return cmd.t, labels, keys


def samples(rec: Recording, joint: str = JOINT, head: int = 0) -> Samples:
    """The chain's readings on module_states' time base, labelled by segment."""
    rec.require("modules", "joint_states")
    t = rec.modules.t
    current = rec.modules.current[:, head].astype(float)
    js = rec.joint_states
    col = js.column(joint)
    vel = js.velocity[:, col]
    if not np.isfinite(vel).all():
        vel = np.gradient(js.position[:, col], js.t)
    velocity = np.interp(t, js.t, vel)
    effort = None
    if js.effort is not None and np.isfinite(js.effort[:, col]).all():
        effort = np.interp(t, js.t, js.effort[:, col])
    ct, clabels, keys = command_segments(rec, joint)
    at = np.searchsorted(ct, t, side="right") - 1
    segment = np.where(at >= 0, clabels[np.clip(at, 0, None)], -1)
    true_v = true_f = None
    if rec.body is not None:
        true_v = np.interp(t, rec.body.t, rec.body.velocity[:, head])
        true_f = -np.interp(t, rec.body.t, rec.body.friction_force[:, head])
    return Samples(t, segment, keys, velocity, current, effort, true_v, true_f)


def no_load_current(calibration: Samples | None, run: Samples) -> tuple[np.ndarray, str]:
    """I_0 per sample of `run`: the calibration's mean in the matching segment."""
    if calibration is None:
        rest = np.abs(run.velocity) < AT_REST_M_S
        base = float(np.median(run.current[rest])) if rest.any() else float(run.current.min())
        return np.full(run.t.size, base), "median at rest (no calibration run)"
    means = {}
    for label, key in enumerate(calibration.keys):
        idx = np.flatnonzero(calibration.segment == label)
        idx = idx[int(0.2 * idx.size) :]
        if idx.size:
            means[key] = float(calibration.current[idx].mean())
    out = np.full(run.t.size, np.nan)
    missing = []
    for label, key in enumerate(run.keys):
        if key not in means:
            missing.append(key)
            continue
        out[run.segment == label] = means[key]
    if missing:
        raise RecordingError(
            f"the calibration run lacks {len(missing)} segment(s) of the run, first "
            f"{missing[0][1] * 1e3:g} mm/s direction {missing[0][0]:+d}: record it with the "
            "same --speeds"
        )
    return out, "calibration run without contact load, per segment"


def chain_force(run: Samples, i0: np.ndarray, linear_force: float) -> np.ndarray:
    """F = k_F (I - I_0), signed with the encoder velocity (the friction opposes it)."""
    gain = linear_force / L12_STALL_CURRENT_A
    return np.sign(run.velocity) * gain * (run.current - i0)


@dataclass(frozen=True)
class ChainResult:
    """The friction fit of a chain measurement, its force levels and summary."""

    result: fr.FrictionResult
    levels: list[fr.Level]
    summary: dict


def _levels(run: Samples, v, f, fn) -> list[fr.Level]:
    inside = run.segment >= 0
    v, f = v[inside], f[inside]
    return fr.levels(v, f, np.full(v.size, fn), run.segment[inside])


def analyse(
    rec: Recording,
    calibration: Recording | None,
    *,
    mass: float,
    slope_deg: float,
    linear_force: float,
    criterion: str = "bic",
    force_source: ForceSource = ForceSource.CURRENT,
) -> ChainResult:
    """Fit the laws to the chain's speed levels; report the errors against body_state."""
    run = samples(rec)
    cal = samples(calibration) if calibration is not None else None
    normal = mass * G * math.cos(math.radians(slope_deg))
    force_source = ForceSource(force_source)  # ValueError for any other
    if force_source == ForceSource.EFFORT:
        if run.effort is None:
            raise RecordingError(f"{rec.name}: joint_states carries no effort for {JOINT}")
        force = np.sign(run.velocity) * np.abs(run.effort)
        how = "joint_states effort of lin_1"
    else:
        i0, how_i0 = no_load_current(cal, run)
        force = chain_force(run, i0, linear_force)
        how = f"linear actuator current less its no-load current ({how_i0})"
    found = _levels(run, run.velocity, force, normal)
    result = fr.analyse_levels(found, criterion=criterion)
    summary = {
        "force_source": how,
        "velocity_source": "joint_states lin_1 (encoder)",
        "segments": "joint_commands lin_1 runs of constant speed",
        "normal_force_N": normal,
        "levels": [
            {
                "velocity_m_s": x.velocity,
                "force_N": x.force,
                "stderr_N": x.stderr,
                "samples": x.samples,
            }
            for x in found
        ],
        "force_constant_N_per_A": linear_force / L12_STALL_CURRENT_A,
    }
    if run.true_force is not None:
        summary["measurement_error"] = error_decomposition(
            run, force, normal, result.best.model, criterion
        )
    return ChainResult(result, found, summary)


def error_decomposition(run: Samples, force, normal: float, model: str, criterion: str) -> dict:
    """How far the chain is from body_state, per sample and in the fitted parameters.

    The law `model` is fitted four times: to the truth (body_state v and F), to
    the chain (encoder v, measured F) and to each measured quantity alone with
    the other true; the parameter error splits into a force part, a velocity part
    and their interaction."""
    inside = run.segment >= 0
    fv = np.asarray(force)[inside] - run.true_force[inside]
    vv = run.velocity[inside] - run.true_velocity[inside]
    combos = {
        "ground_truth": (run.true_velocity, run.true_force),
        "chain": (run.velocity, force),
        "force_only": (run.true_velocity, force),
        "velocity_only": (run.velocity, run.true_force),
    }
    fits = {}
    for name, (v, f) in combos.items():
        lv = _levels(run, v, f, normal)
        fits[name] = fr.fit(
            model,
            [x.velocity for x in lv],
            [x.force for x in lv],
            normal,
            sigma=fr.level_sigma(lv),
        ).params
    params = {}
    for p, truth in fits["ground_truth"].items():
        total = fits["chain"][p] - truth
        from_force = fits["force_only"][p] - truth
        from_velocity = fits["velocity_only"][p] - truth
        params[p] = {
            "ground_truth": truth,
            "chain": fits["chain"][p],
            "error": total,
            "relative_error": total / truth if truth else None,
            "from_force": from_force,
            "from_velocity": from_velocity,
            "interaction": total - from_force - from_velocity,
        }
    return {
        "model": model,
        "force_error_mean_N": float(fv.mean()),
        "force_error_rms_N": float(np.sqrt(np.mean(fv**2))),
        "velocity_error_mean_m_s": float(vv.mean()),
        "velocity_error_rms_m_s": float(np.sqrt(np.mean(vv**2))),
        "params": params,
    }
