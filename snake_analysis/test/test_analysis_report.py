"""snake_analysis.report: the result table printed at the end of a run, from its summary."""

from __future__ import annotations

import math
import os
import stat

import pytest
from snake_analysis.recording import Recording
from snake_analysis.results import read_summary, write_summary
from test_analysis_friction import TRUTH
from test_analysis_locomotion import DELTA
from test_analysis_locomotion import run as locomotion_run
from test_analysis_summaries import friction_recording, stability_recordings

from snake_analysis import analyses, report


def rows(text: str, first: str) -> list[list[str]]:
    return [line.split() for line in text.splitlines() if line.split()[:1] == [first]]


def test_locomotion_table_per_cycle_and_total(tmp_path):
    advances = [0.09, 0.1]
    gait, body, _ = locomotion_run(advances)
    rec = Recording(name="bag", gait=gait, body=body, parameters={})
    summary = analyses.analyse("locomotion", [rec], tmp_path)
    text = report.text(summary)
    assert text.startswith("locomotion: head advance per cycle (measured from body_state")
    for k, adv in enumerate(advances, start=1):
        (row,) = rows(text, str(k))
        measured, predicted, ratio = (float(x) for x in row[1:4])
        assert measured == pytest.approx(1e3 * adv, abs=0.05)
        assert predicted == pytest.approx(1e3 * DELTA, abs=0.05)
        assert ratio == pytest.approx(adv / DELTA, abs=5e-4)
    (total,) = rows(text, "total")
    assert float(total[1]) == pytest.approx(1e3 * sum(advances), abs=0.05)
    assert float(total[2]) == pytest.approx(2e3 * DELTA, abs=0.05)


@pytest.mark.parametrize("model", ["coulomb", "stribeck"])
def test_friction_names_the_best_law_with_coefficients_and_uncertainties(tmp_path, model):
    summary = analyses.analyse("friction", [friction_recording(model, TRUTH[model])], tmp_path)
    # as the user's file has it: through summary.json (NaN and inf become null there)
    write_summary(tmp_path, summary)
    text = report.text(read_summary(tmp_path))
    assert text.splitlines()[0].startswith(f"friction: best law {model} (lowest BIC")
    best = next(f for f in summary["fits"] if f["model"] == model)
    for name in TRUTH[model]:
        line = next(x for x in text.splitlines() if x.strip().startswith(f"{name} ="))
        value, _pm, err = line.split("=")[1].split()[:3]
        assert float(value) == pytest.approx(best["params"][name], rel=1e-3)
        assert float(err) == pytest.approx(best["stderr"][name], rel=0.05)
    assert "other laws" in text
    # the report's verdict is summary.json's (it once read a key nobody wrote)
    side = next(x for x in text.splitlines() if "forward and backward" in x)
    symmetric = summary["asymmetry"]["symmetric"]
    assert ("NOT symmetric" in side) is (not symmetric) and "symmetric" in side


def test_stability_matrix_as_text(tmp_path):
    text = report.text(analyses.analyse("stability", stability_recordings(), tmp_path))
    lines = text.splitlines()
    assert lines[0].startswith("stability: 1 of 2 conditions stable")
    assert "stable below 2.5 mm" in lines[0]
    assert lines[1].split()[-3:] == ["cycloid", "8", "V"]
    assert lines[2].split() == ["rectangular", "0", "deg", "ok", "0.0"]
    assert lines[3].split() == ["rectangular", "30", "deg", "FAIL", "10.0"]


def test_a_slide_of_a_metre_or_more_is_shown_in_metres():
    conds = [
        {"pipe": "circular", "slope_deg": 40.0, "curve": "cycloid", "voltage": v,
         "max_anchor_displacement_m": d, "stable": False, "threshold_m": 0.0025}
        for v, d in ((4.0, 248.3363), (8.0, 0.9994))
    ]  # fmt: skip
    lines = report.stability({"conditions": conds})
    assert lines[2].split() == ["circular", "40", "deg", "FAIL", "248.3", "m", "FAIL", "999.4"]
    assert "in mm, or in m where marked" in lines[0]


def test_rectilinear_one_row_per_surface(tmp_path):
    recs = []
    for surface, adv in (("dry", 0.08), ("oil", 0.06)):
        gait, body, _ = locomotion_run([adv] * 3, backslide=0.002)
        recs.append(Recording(name=f"bag_{surface}", gait=gait, body=body,
                              parameters={"pipe.surface": surface}))  # fmt: skip
    text = report.text(analyses.analyse("rectilinear", recs, tmp_path))
    for surface, adv in (("dry", 0.08), ("oil", 0.06)):
        (row,) = rows(text, surface)
        assert row[1] == "3"
        assert float(row[2]) == pytest.approx(3e3 * adv, abs=0.05)
        assert float(row[3]) == pytest.approx(3e3 * DELTA, abs=0.05)
        assert float(row[5]) == pytest.approx(2.0, abs=0.05)  # the 2 mm slide back


def test_progress_wording_says_measured_or_not():
    assert report.advance(0.113, 0.108, "body_state") == (
        "head 0.108 m measured (body_state), 0.113 m predicted"
    )
    assert "nothing measured" in report.advance(0.113, math.nan, "")


def test_summary_json_is_readable_by_everyone_as_any_user_file(tmp_path):
    old = os.umask(0o022)
    try:
        path = write_summary(tmp_path, {"experiment": "locomotion"})
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644
