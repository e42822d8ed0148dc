"""benchmarks/compare.py's pure part: matching rows, medians, ranges and the verdict.

No benchmark runs here (a base tree's build alone takes minutes); the rows are
made up in run_all.py's format and every expected figure is computed by hand or
with numpy from the same values.
"""

from __future__ import annotations

import importlib.util
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

_PATH = Path(__file__).resolve().parent.parent / "benchmarks" / "compare.py"
_spec = importlib.util.spec_from_file_location("bench_compare", _PATH)
compare = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = compare  # dataclasses look their module up there
_spec.loader.exec_module(compare)
Verdict = compare.Verdict


def row(value, metric="rate", benchmark="bench", unit="1/s"):
    return {"benchmark": benchmark, "metric": metric, "value": value, "unit": unit,
            "reference": "-", "ratio": None}  # fmt: skip


def runs(*values, metric="rate"):
    """One round per value, each round one row of the metric."""
    return [[row(v, metric)] for v in values]


def only(rows):
    assert len(rows) == 1
    return rows[0]


def test_medians_ranges_and_ratio_from_the_rounds():
    result = only(compare.compare_runs(runs(100.0, 90.0, 110.0), runs(130.0, 120.0, 125.0)))
    assert result["base"]["median"] == 100.0
    assert (result["base"]["low"], result["base"]["high"]) == (90.0, 110.0)
    assert result["head"]["median"] == 125.0
    assert result["ratio"] == pytest.approx(1.25)
    # noise: base's range 20 over 100 against head's 10 over 125
    assert result["noise"] == pytest.approx(0.2)
    assert result["verdict"] == Verdict.HIGHER
    assert result["base"]["values"] == [100.0, 90.0, 110.0]


def test_a_ratio_inside_the_repeats_spread_is_within_noise():
    # base repeats differ by 20 %, the head by 5 %: a 10 % move is noise
    result = only(compare.compare_runs(runs(90.0, 110.0), runs(108.0, 112.0)))
    assert result["ratio"] == pytest.approx(1.1)
    assert result["verdict"] == Verdict.WITHIN_NOISE


def test_a_move_beyond_the_spread_says_which_way():
    lower = only(compare.compare_runs(runs(100.0, 101.0), runs(80.0, 81.0)))
    assert lower["verdict"] == Verdict.LOWER
    assert lower["ratio"] == pytest.approx(80.5 / 100.5)


def test_metrics_in_one_tree_only_are_listed_as_such():
    base = [[row(1.0, "kept"), row(2.0, "gone")]] * 2
    head = [[row(1.0, "kept"), row(3.0, "new")]] * 2
    result = {r["metric"]: r for r in compare.compare_runs(base, head)}
    assert [r["metric"] for r in compare.compare_runs(base, head)] == ["kept", "gone", "new"]
    assert result["kept"]["verdict"] == Verdict.WITHIN_NOISE
    assert result["gone"]["verdict"] == Verdict.ONLY_BASE
    assert result["gone"]["head"] is None and result["gone"]["ratio"] is None
    assert result["new"]["verdict"] == Verdict.ONLY_HEAD
    assert result["new"]["base"] is None


def test_rows_match_by_benchmark_and_metric():
    base = [[row(1.0, "rate", "a"), row(5.0, "rate", "b")]] * 2
    head = [[row(5.0, "rate", "b"), row(1.0, "rate", "a")]] * 2
    result = compare.compare_runs(base, head)
    assert [(r["benchmark"], r["verdict"]) for r in result] == [
        ("a", Verdict.WITHIN_NOISE),
        ("b", Verdict.WITHIN_NOISE),
    ]


def test_counts_in_parentheses_match_any_count():
    base = runs(10.0, 11.0, metric="paced graph (0 of 4711 lost)")
    head = runs(10.5, 10.0, metric="paced graph (2 of 5020 lost)")
    result = only(compare.compare_runs(base, head))
    assert result["metric"] == "paced graph (# of # lost)"
    assert result["verdict"] == Verdict.WITHIN_NOISE
    # a number outside parentheses is part of the metric's name
    assert (
        len(compare.compare_runs(runs(1.0, 1.0, metric="N=8"), runs(1.0, 1.0, metric="N=16"))) == 2
    )


def test_a_changed_unit_is_not_compared():
    base = [[row(1.0, unit="ms")]] * 2
    head = [[row(1000.0, unit="us")]] * 2
    result = only(compare.compare_runs(base, head))
    assert result["verdict"] == Verdict.UNIT_CHANGED and result["ratio"] is None


def test_non_finite_values_are_left_out_of_the_median():
    result = only(compare.compare_runs(runs(math.inf, 4.0, 6.0), runs(5.0, 5.0)))
    assert result["base"]["median"] == 5.0 and result["base"]["count"] == 2
    none = only(compare.compare_runs(runs(math.nan, math.inf), runs(5.0, 5.0)))
    assert none["verdict"] == Verdict.NO_VALUE


def test_zero_base_has_no_ratio():
    same = only(compare.compare_runs(runs(0.0, 0.0), runs(0.0, 0.0)))
    assert same["verdict"] == Verdict.WITHIN_NOISE and same["ratio"] is None
    up = only(compare.compare_runs(runs(0.0, 0.0), runs(2.0, 2.0)))
    assert up["verdict"] == Verdict.HIGHER and up["ratio"] is None


@pytest.mark.parametrize(
    "bad", [[{"metric": "m", "value": 1.0}], [{"benchmark": "b", "metric": "m"}], [3.0]]
)
def test_a_malformed_row_is_a_clear_error(bad):
    with pytest.raises(ValueError, match="bench row needs"):
        compare.compare_runs([bad], [[row(1.0)]])


values = st.lists(st.floats(0.01, 1e6), min_size=2, max_size=6)


@given(values, values)
def test_summary_and_noise_as_numpy_computes_them(base, head):
    result = only(compare.compare_runs(runs(*base), runs(*head)))
    for side, xs in (("base", base), ("head", head)):
        assert result[side]["median"] == pytest.approx(float(np.median(xs)))
        assert result[side]["low"] == min(xs) and result[side]["high"] == max(xs)
    spread = [(max(xs) - min(xs)) / np.median(xs) for xs in (base, head)]
    assert result["noise"] == pytest.approx(max(spread))
    ratio = np.median(head) / np.median(base)
    if result["ratio"] is not None:
        assert result["ratio"] == pytest.approx(ratio)
    inside = abs(ratio - 1) <= max(spread) * (1 + 1e-9)
    outside = abs(ratio - 1) >= max(spread) * (1 - 1e-9)
    if result["verdict"] == Verdict.WITHIN_NOISE:
        assert inside
    else:
        assert outside
        assert result["verdict"] == (Verdict.HIGHER if ratio > 1 else Verdict.LOWER)


@given(values, st.permutations(range(6)))
def test_the_same_figures_in_another_order_are_within_noise(base, order):
    head = [base[i] for i in order if i < len(base)]
    result = only(compare.compare_runs(runs(*base), runs(*head)))
    assert result["verdict"] == Verdict.WITHIN_NOISE


@given(values, values)
def test_swapping_base_and_head_swaps_the_verdict(base, head):
    forward = only(compare.compare_runs(runs(*base), runs(*head)))
    backward = only(compare.compare_runs(runs(*head), runs(*base)))
    swap = {Verdict.HIGHER: Verdict.LOWER, Verdict.LOWER: Verdict.HIGHER}
    if forward["verdict"] in swap and backward["verdict"] != Verdict.WITHIN_NOISE:
        assert backward["verdict"] == swap[forward["verdict"]]


def test_the_table_has_one_line_per_metric():
    result = compare.compare_runs(runs(1.0, 2.0), runs(1.5, 1.5))
    cells = only(compare.table_rows(result))
    assert cells["base range"] == "1..2" and cells["noise"] == "±66.7%"
    assert cells["verdict"] == "within noise"


def test_clean_env_drops_the_trees_and_the_domain(monkeypatch):
    monkeypatch.setenv("VIRTUAL_ENV", str(compare.ROOT / ".venv"))
    monkeypatch.setenv("ROS_DOMAIN_ID", "7")
    monkeypatch.setenv("_ROS_WHEELS_BOOTSTRAP_COMPLETE", "1")
    monkeypatch.setenv("SOMETHING_ELSE", "kept")
    monkeypatch.setenv("PATH", f"{compare.ROOT}/.venv/bin:{compare.TREES}/x/bin:/usr/bin")
    env = compare.clean_env()
    assert "VIRTUAL_ENV" not in env and "ROS_DOMAIN_ID" not in env
    assert "_ROS_WHEELS_BOOTSTRAP_COMPLETE" not in env
    assert env["SOMETHING_ELSE"] == "kept"
    assert env["PATH"] == "/usr/bin"


def test_an_alias_matches_a_renamed_benchmark_or_metric():
    base = [[row(100.0, "rate", "stream"), row(5.0, "CPU idle", "stream")]] * 2
    head = [[row(101.0, "rate", "stream, alone"), row(5.0, "CPU of node", "stream, alone")]] * 2
    aliases = dict(
        map(compare.parse_alias, ["stream => stream, alone",
                                  "stream :: CPU idle => stream, alone :: CPU of node",
                                  "core :: N=8 => core :: N=8, v1"])
    )  # fmt: skip
    assert aliases["core :: N=8"] == "core :: N=8, v1"  # an '=' in a name is no separator
    result = compare.compare_runs(base, head, aliases)
    assert [(r["benchmark"], r["metric"], r["verdict"]) for r in result] == [
        ("stream, alone", "rate", Verdict.HIGHER),
        ("stream, alone", "CPU of node", Verdict.WITHIN_NOISE),
    ]
    # without the aliases the same rows are four metrics, each in one tree
    assert {r["verdict"] for r in compare.compare_runs(base, head)} == {
        Verdict.ONLY_BASE,
        Verdict.ONLY_HEAD,
    }


@pytest.mark.parametrize("bad", ["no-arrow", "N=8", "=> new", "a :: m => b", "old =>"])
def test_a_malformed_alias_is_a_clear_error(bad):
    with pytest.raises(ValueError, match="an alias is OLD => NEW"):
        compare.parse_alias(bad)


def test_ratios_compare_the_rows_ratio_column_as_a_metric_of_its_own():
    def rows(value, ratio):
        return [{**row(value, "step-locked"), "ratio": ratio}, row(1.0, "no ratio")]

    # the figure itself doubled (a faster core), its same-run ratio did not move
    base, head = [rows(10.0, 0.5), rows(10.2, 0.49)], [rows(20.0, 0.505), rows(20.4, 0.5)]
    result = {r["metric"]: r for r in compare.compare_runs(base, head, ratios=True)}
    assert list(result) == ["step-locked", "step-locked [ratio]", "no ratio"]
    assert result["step-locked"]["verdict"] == Verdict.HIGHER
    assert result["step-locked [ratio]"]["verdict"] == Verdict.WITHIN_NOISE
    assert result["step-locked [ratio]"]["unit"] == "ratio"
    assert len(compare.compare_runs(base, head)) == 2


def test_a_ratio_against_a_fixed_limit_is_left_out():
    def rows(value):  # the ratio is the value over a 200/s wire limit in every run
        return [{**row(value, "cycles/s"), "ratio": value / 200.0}]

    base, head = [rows(150.0), rows(170.0)], [rows(160.0), rows(180.0)]
    result = compare.compare_runs(base, head, ratios=True)
    assert [r["metric"] for r in result] == ["cycles/s"]
    # one side against a constant, the other against a figure of its run: not one ratio
    other = [[{**row(v, "cycles/s"), "ratio": r}] for v, r in ((160.0, 0.5), (180.0, 0.7))]
    assert len(compare.compare_runs(base, other, ratios=True)) == 1


def test_a_name_given_twice_in_a_run_is_told_apart_by_its_order():
    both = [[row(1.0, "CPU"), row(9.0, "CPU")]] * 2
    result = compare.compare_runs(both, both)
    assert [(r["metric"], r["base"]["median"]) for r in result] == [("CPU", 1.0), ("CPU [2]", 9.0)]
    assert {r["verdict"] for r in result} == {Verdict.WITHIN_NOISE}


def test_the_markdown_table_has_a_header_and_one_line_per_metric():
    result = compare.compare_runs(runs(1.0, 2.0), runs(3.0, 3.0))
    lines = compare.markdown(compare.table_rows(result)).splitlines()
    assert lines[0].startswith("| benchmark | metric |") and lines[1].startswith("|---|")
    assert lines[2].split(" | ")[-1] == "head higher |"
    assert len(lines) == 3


def saved_comparison(path, base_values, head_values, aliases=None):
    """A bench-compare.json as main writes it, with made-up runs."""

    def run(value):
        return {"returncode": 0, "seconds": 1.0, "load_before": [1.0, 1.0, 1.0],
                "load_after": [1.0, 1.0, 1.0], "rows": [row(value)]}  # fmt: skip

    path.write_text(json.dumps({
        "commits": {"base": "a" * 40, "head": "b" * 40, "head_dirty": False},
        "aliases": aliases or {},
        "runs": {"base": [run(v) for v in base_values], "head": [run(v) for v in head_values]},
    }))  # fmt: skip
    return path


def test_from_reads_a_saved_comparison_again_without_running_anything(tmp_path, capsys):
    saved = saved_comparison(tmp_path / "saved.json", [100.0, 110.0], [150.0, 160.0])
    assert compare.main(["--from", str(saved), "--markdown"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[2] == (
        "| bench | rate | 1/s | 105 | 100..110 | 155 | 150..160 | 1.476 | ±9.5% | head higher |"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["saved.json"]  # nothing written


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["HEAD", "--rounds", "1"], "at least 2"),
        ([], "either BASE or --from"),
        (["--from", "/nonexistent/bench-compare.json"], "not a bench-compare.json"),
        (["HEAD", "--alias", "no arrow"], "an alias is OLD => NEW"),
    ],
)
def test_bad_arguments_are_refused_before_anything_is_built(argv, message, capsys):
    with pytest.raises(SystemExit) as exit_:
        compare.main(argv)
    assert exit_.value.code == 2
    assert message in capsys.readouterr().err
