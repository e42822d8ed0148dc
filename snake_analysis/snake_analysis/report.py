"""The answer a person ran an experiment for, as a short text table (no rclpy).

snake-experiment and snake-analyze end with report.show(summary): locomotion and rectilinear
per cycle or surface (measured, predicted, ratio, backward), friction the best law with its
coefficients and standard errors, stability the matrix as text. Everything comes from the
summary dict that summary.json holds (docs/results.md), so the table and the file agree.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from typing import TextIO

from snake_common.params import BY_NAME

from snake_analysis.lengths import displacement_text
from snake_analysis.results import Kind


def _mm(value) -> str:
    return "-" if value is None else f"{1e3 * value:.1f}"


def _ratio(value) -> str:
    return "-" if value is None else f"{value:.3f}"


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """Right-aligned columns, the first one left-aligned (a name)."""
    cells = [list(header)] + [list(r) for r in rows]
    widths = [max(len(row[k]) for row in cells) for k in range(len(header))]
    lines = []
    for row in cells:
        parts = [row[0].ljust(widths[0])] + [
            c.rjust(w) for c, w in zip(row[1:], widths[1:], strict=True)
        ]
        lines.append("  ".join(parts).rstrip())
    return lines


def advance(
    predicted: float, measured: float | None = None, source: str = "", done: int | None = None
) -> str:
    """'head 0.108 m measured (body_state), 0.113 m predicted' (progress lines).

    done: the cycles the prediction covers, when the measurement runs ahead of it
    (feedback comes at a phase start: the measurement includes the running cycle).
    """
    after = "" if done is None else f" for the {done} cycle{'s' if done != 1 else ''} done"
    if measured is None or not source or not math.isfinite(measured):
        return f"{predicted:.3f} m predicted{after}, nothing measured the head"
    return f"head {measured:.3f} m measured ({source}), {predicted:.3f} m predicted{after}"


def locomotion(summary: dict) -> list[str]:
    """Report lines of a locomotion summary: a table per cycle and the total."""
    cycles = summary.get("cycles", [])
    rows = [
        (
            str(c["cycle"]),
            _mm(c["head_advance_m"]),
            _mm(c["predicted_m"]),
            _ratio(c["ratio"]),
            _mm(c.get("backslide_m")),
        )
        for c in cycles
    ]
    rows.append(
        (
            "total",
            _mm(summary.get("total_advance_m")),
            _mm(summary.get("total_predicted_m")),
            _ratio(summary.get("ratio")),
            "",
        )
    )
    source = summary.get("source") or "no head measurement"
    return [
        f"locomotion: head advance per cycle (measured from {source}, predicted by eq. 1/2)",
        *_table(("cycle", "measured mm", "predicted mm", "ratio", "backward mm"), rows),
    ]


def rectilinear(summary: dict) -> list[str]:
    """Report lines of a rectilinear summary: a row per surface."""
    rows = []
    for s in summary.get("surfaces", []):
        back = [
            c.get("backslide_m") for c in s.get("cycles", []) if c.get("backslide_m") is not None
        ]
        rows.append(
            (
                s["surface"],
                str(len(s.get("cycles", []))),
                _mm(s["distance_m"]),
                _mm(s["ideal_m"]),
                _ratio(s["ratio"]),
                _mm(max(back)) if back else "-",
            )
        )
    return [
        "rectilinear: head advance per surface (backward: largest slide back in a cycle)",
        *_table(("surface", "cycles", "measured mm", "predicted mm", "ratio", "backward mm"), rows),
    ]


def _coefficient(name: str, value, stderr) -> str:
    unit = BY_NAME.get(f"friction.{name}")
    unit = f" {unit.unit}" if unit is not None and unit.unit else ""
    if value is None:
        return f"{name} = -"
    if stderr is None or not math.isfinite(stderr):
        return f"{name} = {value:.4g}{unit} (uncertainty unknown: the data leave it free)"
    return f"{name} = {value:.4g} ± {stderr:.2g}{unit}"


def friction(summary: dict) -> list[str]:
    """Report lines of a friction summary: the selected law and its coefficients."""
    criterion = summary.get("criterion", "bic")
    fits = {f["model"]: f for f in summary.get("fits", [])}
    best = fits.get(summary.get("best_model"))
    if best is None:
        return ["friction: no law could be fitted"]
    lines = [
        f"friction: best law {best['model']} (lowest {criterion.upper()} of {len(fits)} fitted; "
        f"{summary.get('samples', best.get('n'))} samples, normal force "
        f"{summary.get('normal_force_N', float('nan')):.3g} N, rms residual "
        f"{best.get('rms_N', float('nan')):.3g} N)"
    ]
    for name, value in best["params"].items():
        lines.append("  " + _coefficient(name, value, best["stderr"].get(name)))
    own = best.get(criterion)
    others = [
        f"{m} +{f[criterion] - own:.1f}"
        for m, f in sorted(fits.items(), key=lambda kv: kv[1].get(criterion) or math.inf)
        if m != best["model"] and f.get(criterion) is not None and own is not None
    ]
    if others:
        lines.append(f"  other laws, {criterion.upper()} above the best: " + ", ".join(others))
    asym = summary.get("asymmetry")
    if asym:
        word = "symmetric" if asym.get("symmetric") else "NOT symmetric"
        level = asym.get("test_level", 0.05)
        lines.append(
            f"  forward and backward: {word} (likelihood-ratio test of one shared law "
            f"against one per direction, p = {asym.get('p_value', math.nan):.3g}, "
            f"level {level:g})"
        )
    creep = summary.get("creep")
    if creep and "error" in creep:
        lines.append(f"  creep test: {creep['error']}")
    elif creep:
        lo, hi = creep["creep_width_ci95_m_s"]
        lines.append(
            f"  creep test: {creep['creep_velocity_m_s'] * 1e3:.3g} mm/s down "
            f"{creep['slope_deg']:g} deg, creep width "
            + _coefficient("creep_width", creep["creep_width_m_s"], creep["creep_width_stderr_m_s"])
            + f" (95 % [{lo:.3g}, {hi:.3g}]"
            + ("" if creep["detected"] else "; no creep detected")
            + ")"
        )
    return lines


def stability(summary: dict) -> list[str]:
    """Report lines of a stability summary: a table of the conditions."""
    conds = summary.get("conditions", [])
    rows_keys = sorted(
        {(str(c["pipe"]), c["slope_deg"]) for c in conds},
        key=lambda k: (k[0], k[1] if k[1] is not None else -math.inf),
    )
    curves = list(dict.fromkeys(c["curve"] for c in conds))
    volts = sorted({c["voltage"] for c in conds if c["voltage"] is not None})
    cols = [(c, v) for c in curves for v in (volts or [None])]
    cell = {}
    for c in conds:
        d = c.get("max_anchor_displacement_m")
        mark = {True: "ok", False: "FAIL", None: "err"}[c.get("stable")]
        cell[(str(c["pipe"]), c["slope_deg"], c["curve"], c["voltage"])] = (
            mark if d is None else f"{mark} {displacement_text(d)}"
        )
    header = ["pipe, slope"] + [f"{c} {v:g} V" if v is not None else str(c) for c, v in cols]
    rows = []
    for pipe, slope in rows_keys:
        label = f"{pipe} {slope:g} deg" if slope is not None else pipe
        rows.append([label] + [cell.get((pipe, slope, c, v), "") for c, v in cols])
    limits = {c.get("threshold_m") for c in conds if c.get("threshold_m") is not None}
    limit = f"{_mm(min(limits))} mm" if limits else "the threshold"
    stable = sum(1 for c in conds if c.get("stable"))
    return [
        f"stability: {stable} of {len(conds)} conditions stable; each cell: ok/FAIL and the "
        f"largest anchored-module displacement in mm, or in m where marked (stable below "
        f"{limit}; err: not analysed)",
        *_table(header, rows),
    ]


SECTIONS = {
    Kind.LOCOMOTION: locomotion,
    Kind.RECTILINEAR: rectilinear,
    Kind.FRICTION: friction,
    Kind.STABILITY: stability,
}


def text(summary: dict) -> str:
    """The result table of a summary (one of the four experiments)."""
    section = SECTIONS.get(summary.get("experiment"))
    if section is None:
        raise ValueError(f"no report for experiment {summary.get('experiment')!r}")
    return "\n".join(section(summary)) + "\n"


def show(summary: dict, stream: TextIO | None = None) -> None:
    """Print the result table on stdout (the paths and progress go to stderr)."""
    stream = stream or sys.stdout
    stream.write(text(summary))
    stream.flush()
