"""A two-condition stability sweep through the graph: schema, conditions, re-analysis."""

import json
import subprocess

import pytest

pytestmark = pytest.mark.integration


def run(*args, timeout=300):
    res = subprocess.run(list(args), capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, res.stderr[-3000:]
    return res


def test_two_condition_sweep(tmp_path):
    out = tmp_path / "out"
    run("snake-experiment", "stability", "--pipes", "rectangular", "--curves", "cycloid",
        "--voltages", "8", "--slopes", "0,30", "--out", str(out))  # fmt: skip
    s = json.loads((out / "summary.json").read_text())
    conds = s["conditions"]
    assert [(c["pipe"], c["slope_deg"], c["voltage"], c["curve"]) for c in conds] == [
        ("rectangular", 0.0, 8.0, "cycloid"),
        ("rectangular", 30.0, 8.0, "cycloid"),
    ]
    for c in conds:
        assert {"pipe", "slope_deg", "voltage", "curve", "stable",
                "max_anchor_displacement_m"} <= set(c)  # fmt: skip
        assert c["max_anchor_displacement_m"] >= 0.0
        assert c["threshold_m"] == pytest.approx(0.05 * 0.05)
        assert c["stable"] == (c["max_anchor_displacement_m"] <= c["threshold_m"])
    # Level pipe: nothing pulls the anchor down, the front's push is far below its grip.
    assert conds[0]["stable"] is True
    assert "stability_matrix.png" in s["figures"]
    assert "displacement_rectangular_30deg.png" in s["figures"]
    bags = [str(out / c["bag"]) for c in conds]
    run("snake-analyze", "stability", *bags, "--out", str(tmp_path / "again"))
    again = json.loads((tmp_path / "again" / "summary.json").read_text())
    assert again["conditions"] == conds
