"""Anchor stability: displacement of anchored modules from body_state, threshold decides."""

import numpy as np
import pytest
from snake_analysis.recording import BodySeries, GaitSeries, Recording, RecordingError

from snake_analysis import stability

N = 8
RATE = 100.0


def run(slide_m, anchored_modules=(6, 7, 8), slipping=7, window=(2.0, 6.0), free_motion=0.05):
    """Rear modules anchored in `window`; module `slipping` slides linearly by slide_m.

    The front (non-anchored) modules move forward by free_motion meanwhile, which
    must not count.
    """
    t = np.arange(0.0, 8.0, 1.0 / RATE)
    anchored = np.zeros((t.size, N), dtype=bool)
    inside = (t >= window[0]) & (t <= window[1])
    for m in anchored_modules:
        anchored[inside, m - 1] = True
    positions = np.zeros((t.size, N, 3))
    positions[:, :, 0] = -0.13 * (np.arange(N) + 0.5)
    frac = np.clip((t - window[0]) / (window[1] - window[0]), 0, 1)
    positions[:, slipping - 1, 0] += -slide_m * frac
    positions[:, slipping - 1, 1] += 0.01 * frac  # pressing into the wall is lateral
    for m in range(1, N + 1):
        if m not in anchored_modules:
            positions[:, m - 1, 0] += free_motion * frac
    gait = GaitSeries(
        t=t,
        cycle=np.ones(t.size, dtype=int),
        phase=np.ones(t.size, dtype=int),
        phase_count=np.full(t.size, 5),
        phase_progress=frac,
        anchored=anchored,
        predicted=np.full(t.size, 0.1),
    )
    zeros = np.zeros((t.size, N))
    body = BodySeries(t, positions, positions[:, 0, 0] + 0.065, zeros, zeros, zeros)
    return Recording(gait=gait, body=body)


def test_threshold_is_five_percent_of_the_protrusion():
    assert stability.default_threshold(0.05) == pytest.approx(0.0025)


@pytest.mark.parametrize(("slide", "stable"), [(0.0, True), (0.001, True), (0.008, False)])
def test_sliding_anchor_fails_and_holding_anchor_is_stable(slide, stable):
    res = stability.analyse(run(slide), threshold_m=0.0025)
    assert res.stable is stable
    assert res.max_anchor_displacement_m == pytest.approx(slide, abs=1e-9)
    if slide:
        assert res.tracked.module == 7
        assert res.tracked.displacement[-1] == pytest.approx(-slide)


def test_front_motion_and_lateral_pressing_do_not_count():
    res = stability.analyse(run(0.0, free_motion=0.2), threshold_m=0.0025)
    assert res.max_anchor_displacement_m == pytest.approx(0.0, abs=1e-12)


def test_holding_intervals_follow_the_anchored_set():
    t = np.arange(10.0)
    flags = np.zeros((10, 4), dtype=bool)
    flags[0:3, [0, 3]] = True  # front and rear: handover
    flags[3:6, 3] = True  # rear alone
    flags[6:9, 2:] = True  # a different rear set
    assert stability.holding_intervals(t, flags) == [
        ((1, 4), 0.0, 2.0),
        ((4,), 3.0, 5.0),
        ((3, 4), 6.0, 8.0),
    ]
    assert stability.holding_intervals(t, flags, allowed={3, 4}) == [
        ((4,), 3.0, 5.0),
        ((3, 4), 6.0, 8.0),
    ]


def test_no_anchored_interval_is_an_error():
    rec = run(0.0, anchored_modules=())
    with pytest.raises(RecordingError, match="no anchored interval"):
        stability.analyse(rec, threshold_m=0.0025)


def test_threshold_must_be_positive():
    with pytest.raises(ValueError, match="positive"):
        stability.analyse(run(0.0), threshold_m=0.0)


def test_only_phases_with_the_rear_anchored_alone_count():
    # Handover before the push: front and rear anchored while the rear module 8 is
    # turned into the wall (its centre moves 3 mm by the rotation). Not a slip.
    rec = run(0.0)
    t = rec.gait.t
    handover = (t >= 1.0) & (t < 2.0)
    rec.gait.anchored[handover, 0:3] = True
    rec.gait.anchored[handover, 5:8] = True
    rec.body.positions[:, 7, 0] += -0.003 * np.clip(t - 1.0, 0.0, 1.0)
    rear = stability.rear_modules(rec)
    assert rear == {5, 6, 7, 8}
    res = stability.analyse(rec, threshold_m=0.0025, modules=rear)
    assert res.stable is True
    assert res.max_anchor_displacement_m == pytest.approx(0.0, abs=1e-12)
    # Counted without the restriction, the pressing would look like a failure.
    assert stability.analyse(rec, threshold_m=0.0025).stable is False
