"""Figures of the experiments (matplotlib, Agg, no pyplot state: safe in any process).

Each function takes analysis results and series, writes one PNG and returns its path.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from snake_analysis import friction as fr
from snake_analysis.lengths import displacement_text
from snake_analysis.recording import GaitSeries, JointSeries, Recording

STYLE = {
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "savefig.dpi": 150,
}
PHASE_COLOURS = ("#4c72b0", "#dd8452", "#55a868", "#c44e52", "#8172b3", "#937860", "#da8bc3")
MODEL_COLOURS = {
    "coulomb": "#4c72b0",
    "viscous": "#dd8452",
    "stiction": "#55a868",
    "stribeck": "#c44e52",
}


def _figure(width=6.4, height=4.0, rows=1, cols=1, **kw):
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(width, height), layout="constrained")
        FigureCanvasAgg(fig)
        axes = fig.subplots(rows, cols, squeeze=False, **kw)
    return fig, axes


def save(fig: Figure, path: Path) -> Path:
    """Write a figure made here as PNG; its path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with matplotlib.rc_context(STYLE):
        fig.savefig(path)
    return path


def _phase_spans(gait: GaitSeries):
    """(t0, t1, cycle, phase) for every run of one phase."""
    spans = []
    if gait.t.size == 0:
        return spans
    key = gait.cycle.astype(np.int64) * 256 + gait.phase.astype(np.int64)
    edges = np.flatnonzero(np.diff(key)) + 1
    starts = np.concatenate([[0], edges])
    stops = np.concatenate([edges, [key.size]])
    for a, b in zip(starts, stops, strict=True):
        if gait.phase[a] == 0:
            continue
        t1 = gait.t[b] if b < key.size else gait.t[b - 1]
        spans.append((float(gait.t[a]), float(t1), int(gait.cycle[a]), int(gait.phase[a])))
    return spans


def _mark_phases(ax, gait: GaitSeries | None, label=True):
    """Phase bands: a colour per phase, a line at every boundary and the phase number on
    every band wide enough to carry it (short phases are a sliver at any useful scale)."""
    if gait is None:
        return
    spans = _phase_spans(gait)
    if not spans:
        return
    total = max(spans[-1][1] - spans[0][0], 1e-9)
    seen = set()
    for t0, t1, cycle, phase in spans:
        colour = PHASE_COLOURS[(phase - 1) % len(PHASE_COLOURS)]
        name = f"phase {phase}" if label and phase not in seen else None
        seen.add(phase)
        ax.axvspan(t0, t1, color=colour, alpha=0.22, lw=0, label=name)
        ax.axvline(t0, color=colour, lw=0.8, alpha=0.9)
        if (t1 - t0) / total > 0.025:
            ax.text((t0 + t1) / 2, 0.9, str(phase), transform=ax.get_xaxis_transform(),
                    ha="center", va="top", fontsize=7, color="0.25")  # fmt: skip
        if phase == 1:
            ax.axvline(t0, color="0.3", lw=0.6, ls=":")
            ax.text(
                t0,
                1.0,
                f" cycle {cycle}",
                transform=ax.get_xaxis_transform(),
                va="top",
                ha="left",
                fontsize=7,
                color="0.3",
            )


def _joint_label(names: Sequence[str]) -> str:
    """['lin_1', 'lin_2', 'lin_3', 'lin_5'] -> 'lin_1-3, lin_5'."""
    parts, run = [], []
    for name in names:
        prefix, _, number = name.rpartition("_")
        if run and prefix == run[-1][0] and number.isdigit() and int(number) == run[-1][1] + 1:
            run.append((prefix, int(number)))
            continue
        if run:
            parts.append(run)
        run = [(prefix, int(number))] if number.isdigit() else [(name, -10)]
    if run:
        parts.append(run)
    text = []
    for r in parts:
        if r[0][1] == -10:
            text.append(r[0][0])
        elif len(r) == 1:
            text.append(f"{r[0][0]}_{r[0][1]}")
        else:
            text.append(f"{r[0][0]}_{r[0][1]}-{r[-1][1]}")
    return ", ".join(text)


LINE_REL = 0.01  # a 1.1 pt line on a panel about 160 pt high covers about 1 % of its range
SHARED_FRACTION = 0.99  # two curves are one line when within LINE_REL this much of the time


def distinct_curves(
    names: Sequence[str],
    values: np.ndarray,
    rel_tol: float = LINE_REL,
    fraction: float = SHARED_FRACTION,
):
    """Joints whose curves lie on top of each other, drawn (and labelled) once.

    values: (samples, joints), the samples shown. Two curves are one line when they are
    within rel_tol of the panel's range (about a line width) for `fraction` of the
    samples: in concertina the joints move in groups, and seven legend entries for three
    visible lines mislead; a brief departure (a settling anchor) is not a line of its own.
    Returns [(label, column)] in the order of the first joint of each group.
    """
    values = np.asarray(values, dtype=float)
    if values.ndim != 2 or values.shape[1] != len(names):
        raise ValueError("values must be (samples, len(names))")
    finite = values[np.isfinite(values)]
    span = float(np.ptp(finite)) if finite.size else 0.0
    tol = max(rel_tol * span, 1e-12)
    groups: list[list[int]] = []
    for j in range(len(names)):
        for g in groups:
            diff = np.abs(values[:, j] - values[:, g[0]])
            if np.mean(np.isnan(diff) | (diff <= tol)) >= fraction:
                g.append(j)
                break
        else:
            groups.append([j])
    return [(_joint_label([names[j] for j in g]), g[0]) for g in groups]


def joint_time_courses_figure(rec: Recording) -> Figure:
    """Revolute and linear joints against time, phases shaded (one band colour a phase)."""
    joints: JointSeries | None = rec.joint_states or rec.joint_commands
    fig, axes = _figure(8.0, 5.4, rows=2, sharex=True)
    ax_rev, ax_lin = axes[0, 0], axes[1, 0]
    spans = _phase_spans(rec.gait) if rec.gait is not None else []
    window = (spans[0][0] - 0.5, spans[-1][1] + 0.5) if spans else None
    if joints is not None:
        t = joints.t
        shown = (t >= window[0]) & (t <= window[1]) if window else np.ones(t.size, bool)
        for ax, prefix, scale in ((ax_rev, "rev_", 180.0 / math.pi), (ax_lin, "lin_", 1e3)):
            cols = [i for i, name in enumerate(joints.names) if name.startswith(prefix)]
            names = [joints.names[i] for i in cols]
            y = scale * joints.position[:, cols]
            for label, k in distinct_curves(names, y[shown] if shown.any() else y):
                ax.plot(t, y[:, k], lw=1.1, label=label)
    for ax in (ax_rev, ax_lin):
        _mark_phases(ax, rec.gait, label=ax is ax_lin)
    src = "joint_states" if rec.joint_states is not None else "joint_commands"
    ax_rev.set_ylabel("revolute joint [deg]")
    ax_lin.set_ylabel("linear joint [mm]")
    ax_lin.set_xlabel("time [s]")
    ax_rev.set_title(f"Joint time courses ({src}); joints on one line share it")
    if window:
        ax_lin.set_xlim(*window)
    for ax in (ax_rev, ax_lin):
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    return fig


def joint_time_courses(rec: Recording, path: Path) -> Path:
    """Save the joint time courses figure of a recording to path."""
    return save(joint_time_courses_figure(rec), path)


def head_travel_figure(
    t: np.ndarray, travel: np.ndarray, cycles: Sequence[dict], source: str
) -> Figure:
    """Head travel from the start of cycle 1 to the end of the last, against the prediction.

    The curve is zeroed where the table's first cycle starts and stops where its last one
    ends, so it starts at 0 and ends at the table's total (the approach before cycle 1
    and the hold after the last are not travel of the gait).
    """
    fig, axes = _figure(6.4, 3.8)
    ax = axes[0, 0]
    t = np.asarray(t, dtype=float)
    travel = np.asarray(travel, dtype=float)
    if cycles and t.size:
        t_a, t_b = float(cycles[0]["t_start"]), float(cycles[-1]["t_end"])
        inside = (t > t_a) & (t < t_b)
        tt = np.concatenate([[t_a], t[inside], [t_b]])
        yy = np.interp(tt, t, travel) - float(np.interp(t_a, t, travel))
        t0 = t_a
    else:
        tt, yy = t, travel - (travel[0] if travel.size else 0.0)
        t0 = t[0] if t.size else 0.0
    ax.plot(tt - t0, 1e3 * yy, color="#4c72b0", lw=1.2, label=f"measured ({source})")
    if cycles:
        ends = np.asarray([cycles[0]["t_start"]] + [c["t_end"] for c in cycles]) - t0
        predicted = np.concatenate([[0.0], np.cumsum([c["predicted_m"] for c in cycles])])
        measured = np.concatenate([[0.0], np.cumsum([c["head_advance_m"] for c in cycles])])
        ax.plot(ends, 1e3 * predicted, "s--", color="#c44e52", ms=4, lw=1.0,
                label="predicted at cycle ends, eq. (1)/(2)")  # fmt: skip
        ax.plot(ends, 1e3 * measured, "o", color="#4c72b0", ms=4, label="measured at cycle ends")
        for c, x in zip(cycles, ends[1:], strict=True):
            ax.axvline(x, color="0.6", lw=0.5, ls=":")
            ax.text(x, 0.02, f"{c['cycle']}", transform=ax.get_xaxis_transform(), ha="right",
                    fontsize=7, color="0.4")  # fmt: skip
        ax.set_xlabel("time since cycle 1 started [s]")
    else:
        ax.set_xlabel("time [s]")
    ax.set_ylabel("head travel [mm]")
    ax.set_title("Head travel against the prediction")
    ax.legend(loc="upper left")
    return fig


def head_travel(
    t: np.ndarray, travel: np.ndarray, cycles: Sequence[dict], path: Path, source: str
) -> Path:
    """Save the head travel figure (with its cycles) to path."""
    return save(head_travel_figure(t, travel, cycles, source), path)


def _module_outline(x, y, heading, length, width):
    c, s = math.cos(heading), math.sin(heading)
    hl, hw = length / 2, width / 2
    corners = [(hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw)]
    return [(x + c * a - s * b, y + s * a + c * b) for a, b in corners]


def body_snapshots(
    rec: Recording,
    path: Path,
    cycle: int,
    module_length: float,
    module_width: float,
    pipe_width: float,
) -> Path:
    """The body in the pipe at the start of each phase of one cycle (and its end)."""
    rec.require("body", "gait")
    body, gait = rec.body, rec.gait
    times = [t0 for t0, _, c, _ in _phase_spans(gait) if c == cycle]
    spans = [s for s in _phase_spans(gait) if s[2] == cycle]
    if spans:
        times.append(spans[-1][1])
    labels = [f"phase {s[3]} start" for s in spans] + ["cycle end"]
    n = max(len(times), 1)
    fig, axes = _figure(7.0, 1.05 * n + 0.6, rows=n, sharex=True)
    headings = body.headings
    in_cycle = (body.t >= (times[0] if times else 0.0)) & (body.t <= (times[-1] if times else 0.0))
    xs = body.positions[in_cycle, :, 0] if in_cycle.any() else body.positions[:, :, 0]
    x_lo, x_hi = float(xs.min()) - module_length, float(xs.max()) + module_length
    for k, (ax, at) in enumerate(zip(axes[:, 0], times, strict=False)):
        i = int(np.clip(np.searchsorted(body.t, at), 0, body.t.size - 1))
        pos = body.positions[i]
        for m in range(pos.shape[0]):
            h = float(headings[i, m]) if headings is not None else 0.0
            anchored = (
                bool(gait.anchored[min(np.searchsorted(gait.t, at), gait.t.size - 1), m])
                if gait.anchored.shape[1] > m
                else False
            )
            poly = Polygon(
                _module_outline(pos[m, 0], pos[m, 1], h, module_length, module_width),
                closed=True,
                fc="#c44e52" if anchored else "#8da0cb",
                ec="0.2",
                lw=0.6,
            )
            ax.add_patch(poly)
        ax.plot(pos[:, 0], pos[:, 1], "-", color="0.2", lw=0.6)
        ax.plot(pos[0, 0], pos[0, 1], "k>", ms=3)
        for wall in (-pipe_width / 2, pipe_width / 2):
            ax.axhline(wall, color="0.35", lw=1.5)
        ax.set_xlim(x_lo, x_hi)
        ax.set_ylim(-0.75 * pipe_width, 0.75 * pipe_width)
        ax.set_aspect("equal", adjustable="box")
        ax.set_ylabel("y [m]")
        ax.text(
            1.0,
            0.5,
            f" {labels[k] if k < len(labels) else ''}\n t = {at:.1f} s",
            transform=ax.transAxes,
            va="center",
            ha="left",
            fontsize=7,
        )
        ax.grid(False)
    axes[-1, 0].set_xlabel("x along the pipe [m]")
    axes[0, 0].set_title(f"Body in the pipe through cycle {cycle} (red: anchored)")
    return save(fig, path)


def friction_fits_figure(
    velocity: np.ndarray,
    force_n: np.ndarray,
    normal_force: float,
    fits: Sequence[fr.Fit],
    best: str,
    title: str = "Friction force against velocity",
) -> Figure:
    """Friction force against velocity: the samples and every fitted law, the best marked."""
    fig, axes = _figure(6.4, 4.2)
    ax = axes[0, 0]
    ax.plot(
        1e3 * np.asarray(velocity),
        force_n,
        ".",
        ms=2.5,
        color="0.45",
        alpha=0.6,
        label="measured",
        rasterized=True,
    )
    vmax = float(np.max(np.abs(velocity))) if len(velocity) else 0.013
    grid = np.concatenate([np.linspace(-vmax, -1e-7, 400), np.linspace(1e-7, vmax, 400)])
    for f in fits:
        lw = 2.0 if f.model == best else 1.0
        label = f"{f.model}{' (best)' if f.model == best else ''}  BIC {f.bic:.0f}"
        y = fr.force(f.model, grid, normal_force, f.params)
        ax.plot(1e3 * grid[grid < 0], y[grid < 0], color=MODEL_COLOURS[f.model], lw=lw, label=label)
        ax.plot(1e3 * grid[grid > 0], y[grid > 0], color=MODEL_COLOURS[f.model], lw=lw)
    ax.axhline(0, color="0.5", lw=0.5)
    ax.axvline(0, color="0.5", lw=0.5)
    ax.set_xlabel("velocity of the head module [mm/s]")
    ax.set_ylabel("friction force [N]")
    ax.set_title(title)
    ax.legend(loc="upper left")
    return fig


def travel_per_surface(
    curves: Mapping[str, tuple[np.ndarray, np.ndarray]],
    ideal: Mapping[str, float],
    path: Path,
) -> Path:
    """Save the travel of each surface's run, with its ideal, to path."""
    fig, axes = _figure(6.4, 3.8)
    ax = axes[0, 0]
    colours = {"dry": "#4c72b0", "oil": "#dd8452", "lubricant": "#55a868"}
    for name, (t, travel) in curves.items():
        colour = colours.get(name)
        ax.plot(t - t[0], 1e3 * travel, lw=1.2, color=colour, label=f"{name}")
        if name in ideal:
            ax.axhline(1e3 * ideal[name], color=colour or "0.3", ls="--", lw=0.8)
    ax.plot([], [], "k--", lw=0.8, label="ideal (3 cycles)")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("head travel [mm]")
    ax.set_title("Rectilinear locomotion: head travel per surface")
    ax.legend(loc="upper left")
    return save(fig, path)


def stability_matrix(conditions: Sequence[dict], path: Path) -> Path:
    """Rows: pipe x slope; columns: curve x voltage; green stable, red failed."""
    pipes = sorted({c["pipe"] for c in conditions})
    slopes = sorted({c["slope_deg"] for c in conditions})
    curves = list(dict.fromkeys(c["curve"] for c in conditions))
    volts = sorted({c["voltage"] for c in conditions})
    rows = [(p, s) for p in pipes for s in slopes]
    cols = [(c, v) for c in curves for v in volts]
    grid = np.full((len(rows), len(cols)), np.nan)
    text = {}
    for c in conditions:
        r = rows.index((c["pipe"], c["slope_deg"]))
        k = cols.index((c["curve"], c["voltage"]))
        grid[r, k] = np.nan if c["stable"] is None else float(c["stable"])
        d = c.get("max_anchor_displacement_m")
        floor_mm = c.get("noise_floor_mm", 1.0 / 6.0)
        if d is None:
            text[(r, k)] = "err"
        else:
            slips = c.get("slip_count")
            # every cell's displacement; "(< res)" below the DIC resolution
            below = "\n(< res)" if 1e3 * d <= floor_mm else ""
            text[(r, k)] = displacement_text(d, 2) + below + (f"\n{slips} slip" if slips else "")
    fig, axes = _figure(max(4.5, 1.6 + 0.75 * len(cols)), 1.3 + 0.32 * len(rows))
    ax = axes[0, 0]
    from matplotlib.colors import ListedColormap

    ax.imshow(grid, cmap=ListedColormap(["#e8a0a0", "#9fd49f"]), vmin=0, vmax=1, aspect="auto")
    for (r, k), s in text.items():
        ax.text(k, r, s, ha="center", va="center", fontsize=6)
    ax.set_xticks(range(len(cols)), [f"{c}\n{v:g} V" for c, v in cols], fontsize=7)
    ax.set_yticks(range(len(rows)), [f"{p} {s:g}°" for p, s in rows], fontsize=7)
    ax.grid(False)
    ax.set_title("Anchor stability")
    ax.set_xlabel(
        "green: stable, red: failed, white: not analysed\n"
        "max anchor displacement [mm, or m where marked] over the run; (< res): below 1/6 mm; "
        "n slip: phases",
        fontsize=7,
    )
    return save(fig, path)


# Beyond this many thresholds a trace is a slide, not an anchor's give: a linear axis
# would flatten every holding trace into the threshold band.
SLIDE_SPAN = 10.0


def displacement_figure(
    traces: Mapping[str, tuple[np.ndarray, np.ndarray]], threshold_m: float, title: str
) -> Figure:
    """The anchor displacement traces with the threshold band.

    When a trace leaves the band by more than SLIDE_SPAN thresholds (a robot that lost
    its anchor slides on for metres), the axis is linear within the band and
    logarithmic beyond it, so the traces that held stay readable beside the slides.
    """
    fig, axes = _figure(6.0, 3.4)
    ax = axes[0, 0]
    styles = ("-", "--", ":", "-.")
    for k, (label, (t, d)) in enumerate(traces.items()):
        # line styles too: conditions that behave alike draw the same line
        ax.plot(t, 1e3 * d, lw=1.2, ls=styles[k % len(styles)], label=label)
    for sign in (-1, 1):
        ax.axhline(sign * 1e3 * threshold_m, color="0.3", ls="--", lw=0.8)
    ax.plot([], [], "k--", lw=0.8, label=f"threshold ±{1e3 * threshold_m:.1f} mm")
    widest = max((float(np.max(np.abs(d))) for _, d in traces.values() if len(d)), default=0.0)
    ylabel = "anchored module displacement [mm]"
    if threshold_m > 0 and widest > SLIDE_SPAN * threshold_m:
        ax.set_yscale("symlog", linthresh=1e3 * threshold_m)
        ylabel += "\n(linear within the threshold, log beyond)"
    ax.set_xlabel("time since anchoring [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=7, ncol=2)
    return fig


def displacement_traces(
    traces: Mapping[str, tuple[np.ndarray, np.ndarray]],
    threshold_m: float,
    path: Path,
    title: str,
) -> Path:
    """Save the anchor displacement figure to path."""
    return save(displacement_figure(traces, threshold_m, title), path)
