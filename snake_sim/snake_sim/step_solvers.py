"""Backends that solve the step's conic program (quasistatic.conic), chosen by
`sim.solver` and by benchmark (docs/sim.md, "Numerics").

Every step of a simulation poses a program of the same shape: the same number
of contacts, springs and joints, and the same (row, column) entries, only new
values. Clarabel's setup (equilibration, the KKT system's symbolic
factorisation, allocation) and scipy's CSC construction are redone per program
by the reference path (quasistatic.solve); the reusing backend keeps one
solver per sparsity pattern and only hands it the new values. Any new term in
the assembly that changes the pattern builds a new solver, so the backend is
generic over the program.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import clarabel
import numpy as np
from scipy import sparse

from snake_sim import quasistatic
from snake_sim.active_set import ActiveSet
from snake_sim.quasistatic import Conic, StepProblem, StepSolution


class Backend(StrEnum):
    """sim.solver: how the step's program is solved."""

    CLARABEL = "clarabel"  # a new Clarabel solver per program: the reference
    CLARABEL_REUSE = "clarabel_reuse"  # one Clarabel solver per pattern, data updated
    ACTIVE_SET = "active_set"  # verified active-set fast path, clarabel_reuse behind it


@dataclass(frozen=True)
class SolverReport:
    """The last step's solver outcome, for the node's diagnostics."""

    backend: str  # sim.solver
    status: str | None  # Clarabel's status name of the step's last solve ("Solved" when
    # converged); None: the step had no solver
    iterations: int  # interior-point (active_set's fast path: Newton) iterations of the step
    solves: int  # programs solved in the step
    fast_solves: int = 0  # of them, by active_set's verified fast path (the rest fell back)

    @classmethod
    def none(cls, backend: str = "") -> SolverReport:
        """Before the first coupled step (or with the decoupled statics)."""
        return cls(backend, None, 0, 0)


@dataclass(frozen=True)
class CscPattern:
    """Where each (row, col) triplet lands in a CSC matrix's data (duplicates summed),
    so that a new set of values becomes the CSC data by one bincount."""

    rows: np.ndarray
    cols: np.ndarray
    shape: tuple[int, int]
    slot: np.ndarray  # data index of each triplet
    indices: np.ndarray
    indptr: np.ndarray

    @classmethod
    def of(cls, rows, cols, shape) -> CscPattern:
        """The pattern of (row, col) triplets in a matrix of shape."""
        m, ncol = shape
        key = np.asarray(cols, np.int64) * max(m, 1) + np.asarray(rows, np.int64)
        unique, slot = np.unique(key, return_inverse=True)
        indptr = np.searchsorted(unique // max(m, 1), np.arange(ncol + 1))
        return cls(np.array(rows), np.array(cols), shape, slot, unique % max(m, 1), indptr)

    def matches(self, rows, cols, shape) -> bool:
        """Whether triplets and shape are those of this pattern."""
        return (
            shape == self.shape
            and rows.shape == self.rows.shape
            and np.array_equal(rows, self.rows)
            and np.array_equal(cols, self.cols)
        )

    def data(self, vals) -> np.ndarray:
        """The CSC data of the triplets' values."""
        return np.bincount(self.slot, weights=vals, minlength=self.indices.size)

    def matrix(self, vals) -> sparse.csc_matrix:
        """The CSC matrix of the triplets' values."""
        return sparse.csc_matrix((self.data(vals), self.indices, self.indptr), shape=self.shape)


class ReusingClarabel:
    """Clarabel kept across steps: a new solver only when the program's pattern or
    cones change, otherwise its data updated in place (presolve is off, and no
    structural zeros are dropped, as data updates require)."""

    def __init__(self):
        self._p: CscPattern | None = None
        self._a: CscPattern | None = None
        self._cones: tuple[int, int, int] | None = None
        self._solver = None
        self.setups = 0  # solvers built (a benchmark and the tests read it)

    def __call__(self, p: StepProblem) -> StepSolution:
        c = quasistatic.conic(p)
        m, nx = c.shape
        cones = (c.zero, c.nonneg, c.soc)
        if (
            self._solver is None
            or cones != self._cones
            or not self._p.matches(c.p_rows, c.p_cols, (nx, nx))
            or not self._a.matches(c.a_rows, c.a_cols, (m, nx))
        ):
            self._build(c, cones)
        else:
            self._solver.update(P=self._p.data(c.p_vals), q=c.q, A=self._a.data(c.a_vals), b=c.b)
        sol = self._solver.solve()
        return quasistatic.unpack(p, c, sol.x, sol.z, sol.status, sol.iterations)

    def _build(self, c: Conic, cones) -> None:
        m, nx = c.shape
        self._p = CscPattern.of(c.p_rows, c.p_cols, (nx, nx))
        self._a = CscPattern.of(c.a_rows, c.a_cols, (m, nx))
        self._cones = cones
        self._solver = clarabel.DefaultSolver(
            self._p.matrix(c.p_vals), c.q, self._a.matrix(c.a_vals), c.b, c.cones(),
            quasistatic.SETTINGS,
        )  # fmt: skip
        self.setups += 1


def make(backend: Backend | str):
    """A callable StepProblem -> StepSolution for the backend (one per simulation:
    the reusing one holds its solver)."""
    backend = Backend(backend)
    if backend is Backend.CLARABEL:
        return quasistatic.solve
    if backend is Backend.ACTIVE_SET:
        return ActiveSet(ReusingClarabel())
    return ReusingClarabel()
