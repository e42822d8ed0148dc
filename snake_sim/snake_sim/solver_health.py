"""How the statics solver's steps ended, counted for kinematic_sim's /diagnostics.

The coupled step (snake_sim.coupled) hands on Clarabel's status of every step
and the model uses the solution whatever it is. Solved: within the program's
tolerances (1e-12, snake_sim.quasistatic). AlmostSolved: only within
Clarabel's reduced tolerances (its reduced_tol_* settings, 1e-4 to 5e-5 by
default): inaccurate, and common (about two thirds of the steps of a default
run that bends the head joint), so counted but no warning. Anything else
(MaxIterations, NumericalError, InsufficientProgress, an infeasibility, ...)
is a failed step: the robot moved by a solution that did not converge, so the
node warns (log and WARN level) and the experiment's warnings list it. The
decoupled statics (sim.statics = decoupled) has no solver status (None): its
steps are not counted.

The interior-point iterations of the steps are counted too (the last step's and
the total, so total / steps is the mean): a rise says the programs got harder
(stiffer contacts, a bad scaling) before any step fails. So are the programs
solved and, of them, those the active-set fast path solved (sim.solver =
active_set; the rest fell back to Clarabel): their ratio is its hit rate.
"""

from __future__ import annotations

from collections import Counter

SOLVED = "Solved"  # Clarabel's SolverStatus names, as str() gives them
INACCURATE = ("AlmostSolved",)
NONE = "none"  # no coupled step yet (or the decoupled statics)


class SolverHealth:
    """Counts of the statics solver's statuses over the steps of one node's life."""

    def __init__(self):
        self.latest = NONE
        self.steps = 0
        self.by_status: Counter = Counter()  # status other than Solved -> steps
        self.iterations = 0  # the latest step's, over all its solves
        self.total_iterations = 0
        self.solves = 0  # programs over all steps
        self.fast_solves = 0  # of them, by the active-set fast path

    def record(self, status: str | None, iterations: int = 0, solves: int = 0,
               fast_solves: int = 0) -> bool:  # fmt: skip
        """Count one step's status, iterations, programs solved and those of them by
        the fast path (status None: a step without a solver, not counted); True if
        it is the first step to fail with that status (the node warns then)."""
        if status is None:
            return False
        if iterations < 0:
            raise ValueError(f"a step's solver iterations cannot be negative: {iterations}")
        if not 0 <= fast_solves <= solves:
            raise ValueError(f"fast-path solves {fast_solves} not within 0..{solves} solves")
        self.solves += solves
        self.fast_solves += fast_solves
        self.steps += 1
        self.latest = status
        self.iterations = iterations
        self.total_iterations += iterations
        if status == SOLVED:
            return False
        self.by_status[status] += 1
        return status not in INACCURATE and self.by_status[status] == 1

    @property
    def inaccurate_steps(self) -> int:
        """Steps that ended within Clarabel's reduced tolerances only."""
        return sum(self.by_status[s] for s in INACCURATE)

    @property
    def failed_steps(self) -> int:
        """Steps that ended neither solved nor almost solved."""
        return sum(self.by_status.values()) - self.inaccurate_steps

    def values(self) -> dict:
        """The diagnostics key/values: the latest status and the counts."""
        return {
            "solver_status": self.latest,
            "solver_steps": self.steps,
            "solver_inaccurate_steps": self.inaccurate_steps,
            "solver_failed_steps": self.failed_steps,
            "solver_iterations": self.iterations,
            "solver_iterations_total": self.total_iterations,
            "solver_solves_total": self.solves,
            "solver_fast_path_solves_total": self.fast_solves,
            **{f"solver_{status}": n for status, n in sorted(self.by_status.items())},
        }
