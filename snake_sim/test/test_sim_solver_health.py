"""snake_sim.solver_health: every step's solver status counted for /diagnostics."""

import pytest
from snake_sim.solver_health import NONE, SolverHealth


def test_solved_steps_are_counted_and_nothing_is_inaccurate_or_failed():
    h = SolverHealth()
    assert h.values() == {
        "solver_status": NONE,
        "solver_steps": 0,
        "solver_inaccurate_steps": 0,
        "solver_failed_steps": 0,
        "solver_iterations": 0,
        "solver_iterations_total": 0,
        "solver_solves_total": 0,
        "solver_fast_path_solves_total": 0,
    }
    for _ in range(3):
        assert not h.record("Solved")
    assert h.values()["solver_status"] == "Solved" and h.values()["solver_steps"] == 3
    assert h.inaccurate_steps == h.failed_steps == 0


def test_inaccurate_and_failed_steps_are_counted_apart_by_status_and_stay_counted():
    h = SolverHealth()
    h.record("Solved")
    assert not h.record("AlmostSolved")  # inaccurate: counted, no warning
    assert not h.record("AlmostSolved")
    assert h.record("MaxIterations")  # the first failure of its kind: the node warns
    assert not h.record("MaxIterations")
    assert h.record("NumericalError")
    h.record("Solved")
    v = h.values()
    assert v["solver_status"] == "Solved"  # the latest; the counts keep the history
    assert v["solver_steps"] == 7
    assert v["solver_inaccurate_steps"] == 2 and v["solver_failed_steps"] == 3
    assert v["solver_AlmostSolved"] == 2 and v["solver_MaxIterations"] == 2
    assert v["solver_NumericalError"] == 1


def test_a_step_without_a_solver_is_not_counted():
    h = SolverHealth()
    assert not h.record(None)  # sim.statics = decoupled
    assert h.steps == 0 and h.latest == NONE
    assert h.values()["solver_iterations_total"] == 0


def test_iterations_are_the_last_steps_and_the_sum_over_the_counted_steps():
    h = SolverHealth()
    for status, iterations in (("Solved", 9), ("AlmostSolved", 14), ("MaxIterations", 50)):
        h.record(status, iterations)
    h.record(None, 0)  # no solver: neither the last step's count nor the sum changes
    v = h.values()
    assert v["solver_iterations"] == 50
    assert v["solver_iterations_total"] == 9 + 14 + 50
    assert v["solver_iterations_total"] / v["solver_steps"] == pytest.approx(73 / 3)


def test_a_negative_iteration_count_is_refused_and_changes_nothing():
    h = SolverHealth()
    h.record("Solved", 7)
    before = h.values()
    with pytest.raises(ValueError, match="iterations"):
        h.record("Solved", -1)
    assert h.values() == before


def test_solves_and_fast_path_solves_are_summed_over_the_counted_steps():
    """Their ratio is the active-set fast path's hit rate (sim.solver = active_set)."""
    h = SolverHealth()
    for solves, fast in ((1, 1), (2, 1), (1, 0)):
        h.record("Solved", 5, solves, fast)
    h.record(None, 0, 3, 3)  # no solver: not counted
    v = h.values()
    assert v["solver_solves_total"] == 4 and v["solver_fast_path_solves_total"] == 2


@pytest.mark.parametrize("solves, fast", [(1, 2), (1, -1)])
def test_more_fast_path_solves_than_solves_are_refused_and_change_nothing(solves, fast):
    h = SolverHealth()
    h.record("Solved", 7, 1, 1)
    before = h.values()
    with pytest.raises(ValueError, match="fast-path solves"):
        h.record("Solved", 3, solves, fast)
    assert h.values() == before
