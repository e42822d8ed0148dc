"""A warning's kind is one of run_warnings.WarningKind, and each is documented."""

from __future__ import annotations

import re
from pathlib import Path

from snake_analysis.run_warnings import SIM_COUNTERS, WarningKind

DOCS = Path(__file__).resolve().parents[2] / "docs"


def _kind_row() -> str:
    lines = (DOCS / "results.md").read_text().splitlines()
    return next(line for line in lines if line.startswith("| `kind` |"))


def test_every_warning_kind_is_in_the_docs_table_and_no_other():
    documented = set(re.findall(r"`([a-z_]+)`", _kind_row())) - {"kind"}
    assert documented == set(WarningKind)


def test_the_simulators_counters_are_diagnostics_keys_of_kinematic_sim():
    text = (DOCS / "kinematic_sim.md").read_text()
    for kind in SIM_COUNTERS:
        assert f"`{kind}`" in text, kind
