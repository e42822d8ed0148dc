"""What each figure shows, read back from the matplotlib objects the PNG is drawn from."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from snake_analysis.recording import JointSeries, Recording
from test_analysis_friction import TRUTH
from test_analysis_locomotion import CYCLE_S, L
from test_analysis_locomotion import run as locomotion_run
from test_analysis_summaries import friction_recording

from snake_analysis import analyses, locomotion, plots


def line(ax, label):
    (found,) = [ln for ln in ax.get_lines() if ln.get_label() == label]
    return found.get_xdata(), found.get_ydata()


def assert_title_fits(fig):
    """The title is drawn whole inside the figure (not cut off at its edges)."""
    fig.canvas.draw()
    box = fig.axes[0].title.get_window_extent()
    assert box.x0 >= 0 and box.x1 <= fig.bbox.width, (box, fig.bbox.width)


def with_approach(advances, back=0.018):
    """A run whose approach (before cycle 1) moves the head back by `back` m, as the
    gait's approach phase did in the issue's run (the curve started at -18 mm)."""
    gait, body, x = locomotion_run(advances)
    before = gait.cycle == 0
    before[np.argmax(gait.cycle > 0) :] = False
    x = x.copy()
    x[before] = back * (1 - np.linspace(0, 1, before.sum()))
    positions = body.positions.copy()
    positions[:, :, 0] = x[:, None] - L * (np.arange(positions.shape[1]) + 0.5)
    body = dataclasses.replace(body, positions=positions, head_x=x)
    return Recording(name="bag", gait=gait, body=body, parameters={})


def test_head_travel_starts_at_0_and_ends_at_the_tables_total():
    rec = with_approach([0.09, 0.1])
    results = locomotion.analyse(rec)
    summary = locomotion.summarise(results)
    t, travel, source = locomotion.head_travel(rec)
    assert float(np.interp(results[0].t_start, t, travel)) == pytest.approx(-0.018, abs=1e-3)
    fig = plots.head_travel_figure(t, travel, summary["cycles"], source)
    x, y = line(fig.axes[0], "measured (body_state)")
    assert y[0] == 0.0 and x[0] == 0.0
    assert y[-1] == pytest.approx(1e3 * summary["total_advance_m"], abs=1e-9)
    assert x[-1] == pytest.approx(2 * CYCLE_S, abs=0.05)
    _, predicted = line(fig.axes[0], "predicted at cycle ends, eq. (1)/(2)")
    assert predicted[0] == 0.0
    assert predicted[-1] == pytest.approx(1e3 * summary["total_predicted_m"])
    _, ends = line(fig.axes[0], "measured at cycle ends")
    assert ends[-1] == pytest.approx(y[-1])
    assert_title_fits(fig)


def concertina_joints(t):
    """Seven revolute and seven linear joints moving in three groups each, like
    concertina's front anchor, middle and rear anchor."""
    group = np.array([0, 0, 1, 1, 1, 2, 2])
    shapes = np.stack([np.sin(t), np.cos(t) * 0.5, np.zeros_like(t)], axis=1)
    rev = shapes[:, group]
    lin = 0.02 * (1 + shapes[:, group])
    names = [f"rev_{i}" for i in range(1, 8)] + [f"lin_{i}" for i in range(1, 8)]
    pos = np.concatenate([rev, lin], axis=1)
    return JointSeries(t=t, names=names, position=pos, velocity=np.zeros_like(pos))


def test_joint_legends_name_each_visible_curve_once_and_phases_are_bands():
    t = np.linspace(0.0, 20.0, 2001)
    gait, _, _ = locomotion_run([0.09, 0.1])
    rec = Recording(name="bag", gait=gait, joint_states=concertina_joints(t))
    fig = plots.joint_time_courses_figure(rec)
    rev, lin = fig.axes[:2]
    for ax, prefix in ((rev, "rev"), (lin, "lin")):
        curves = [ln.get_label() for ln in ax.get_lines() if not ln.get_label().startswith("_")]
        assert curves == [f"{prefix}_1-2", f"{prefix}_3-5", f"{prefix}_6-7"]
        legend = [tx.get_text() for tx in ax.get_legend().get_texts()]
        assert [x for x in legend if x.startswith(prefix)] == curves
    # one band per phase run: 2 cycles x 5 phases, each as wide as its phase (2 s)
    widths = [p.get_width() for p in lin.patches]
    assert len(widths) == 10 and widths == pytest.approx([CYCLE_S / 5] * 10, abs=0.05)
    assert all(p.get_alpha() >= 0.2 for p in lin.patches)  # bands that read on a screen
    numbers = [tx.get_text() for tx in lin.texts if tx.get_text().isdigit()]
    assert numbers == [str(p) for _ in range(2) for p in range(1, 6)]  # each band says its phase
    assert_title_fits(fig)
    phase_labels = [
        x for x in (tx.get_text() for tx in lin.get_legend().get_texts()) if "phase" in x
    ]
    assert len(phase_labels) == 5


def test_distinct_curves_keeps_curves_that_differ_by_more_than_a_line_width():
    y = np.array([[0.0, 0.0, 0.0], [1.0, 1.0005, 1.1]])
    assert plots.distinct_curves(["a_1", "a_2", "a_3"], y) == [("a_1-2", 0), ("a_3", 2)]


@pytest.mark.parametrize(
    ("params", "law", "overridden"),
    [({}, "coulomb", False), ({"friction.model": "stribeck"}, "stribeck", True)],
)
def test_friction_figure_is_titled_by_the_simulated_law(tmp_path, params, law, overridden):
    rec = friction_recording("coulomb", TRUTH["coulomb"])
    rec.parameters.update({"pipe.surface": "dry", **params})
    title = analyses.friction_title(rec)
    assert f"dry surface, simulated {law} law" in title
    assert ("friction.model" in title) == overridden
    summary = analyses.analyse("friction", [rec], tmp_path)
    assert summary["figures"] == ["friction_fits.png"]
    from snake_analysis import friction as fr

    v = np.linspace(-0.01, 0.01, 50)
    fits = fr.fit_all(v, 0.4 * np.sign(v) * 2.66, 2.66)
    fig = plots.friction_fits_figure(v, 0.4 * np.sign(v) * 2.66, 2.66, fits, "coulomb", title)
    assert fig.axes[0].get_title() == title
    assert_title_fits(fig)


def test_a_robot_bag_is_titled_by_its_surface():
    rec = friction_recording("coulomb", TRUTH["coulomb"])
    rec.body = None
    rec.parameters["pipe.surface"] = "oil"
    assert analyses.friction_title(rec) == "Friction force against velocity (oil surface)"


def test_displacement_axis_stays_linear_while_anchors_hold_and_turns_log_for_a_slide():
    t = np.linspace(0.0, 14.0, 200)
    threshold = 2.5e-3
    held = {"triangular 8 V": (t, 0.3e-3 * np.sin(t))}  # gives 0.3 mm and recovers
    fig = plots.displacement_figure(held, threshold, "held")
    assert fig.axes[0].get_yscale() == "linear"
    # 0.5 (g sin 40 deg - mu g cos 40 deg) t^2 with mu = 0.4: the 250 m of the run
    g, a = 9.81, np.radians(40.0)
    slid = 0.5 * g * (np.sin(a) - 0.4 * np.cos(a)) * t**2
    fig = plots.displacement_figure({**held, "cycloid 4 V": (t, -slid)}, threshold, "slid")
    ax = fig.axes[0]
    assert ax.get_yscale() == "symlog"
    assert ax.yaxis.get_transform().linthresh == pytest.approx(1e3 * threshold)
    # The held trace keeps a visible share of the axis: on a linear one it would span
    # 0.6 mm of ~300 000 (invisible); here within the threshold band the scale is linear.
    lo, hi = ax.get_ylim()
    span = ax.transData.transform([[0, hi]])[0, 1] - ax.transData.transform([[0, lo]])[0, 1]
    _, y = line(ax, "triangular 8 V")
    pix = np.ptp(ax.transData.transform(np.c_[np.zeros_like(y), y])[:, 1])
    assert pix / span > 0.01
    assert_title_fits(fig)
