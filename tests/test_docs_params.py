"""Every parameter table in docs/ says what the code's ParamSpec tables say.

A row names one parameter (or several: `a / b` with defaults `x / y`), its
default and, where it gives one, its unit; each must be the table's. Each
node's doc lists every parameter of its own table, so a parameter added in
code without its documentation fails here.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
from snake_common.params import SHARED
from snake_driver.driver_params import DRIVER
from snake_gait.params import ALL_SPECS as GAIT_SPECS
from snake_sim.settings import SIM

from snake_record import player_node, recorder_node
from snake_view import live_view_node

DOCS = Path(__file__).resolve().parent.parent / "docs"
TABLE = {spec.name: spec for spec in (*SHARED, *DRIVER, *GAIT_SPECS, *SIM)}
TABLE.update({s.name: s for s in (*recorder_node.SPECS, *player_node.SPECS, *live_view_node.SPECS)})
# Arrays are declared outside the ParamSpec tables: the recorder's and player's
# string arrays, and gait_planner's gait.phase_durations (double array, unset).
ARRAYS = {
    **recorder_node.ARRAYS,
    **player_node.ARRAYS,
    **live_view_node.ARRAYS,
    "gait.phase_durations": "double[]",
}
# The doc where a user looks for each table (its node's page; design.md for the shared one).
HOME = {
    "design.md": SHARED,
    "bus_driver.md": DRIVER,
    "kinematic_sim.md": SIM,
    "gait_planner.md": [s for s in GAIT_SPECS if s.name not in {x.name for x in SHARED}],
    "recorder.md": [*recorder_node.SPECS, *player_node.SPECS],
    "live_view.md": live_view_node.SPECS,
}
UNESCAPED_BAR = re.compile(r"(?<!\\)\|")  # a cell's `a \| b` is one cell
UNIT_WORDS = {"string", "float", "int", "bool", "string[]"}  # type words of recorder.md's rows


def parameter_rows(path: Path):
    """(line, [names], default cell, the row's other cells) of every `name | default` table."""
    in_table = False
    for number, line in enumerate(path.read_text().splitlines(), 1):
        if not line.startswith("|"):
            in_table = False
            continue
        cells = [c.strip().replace("\\|", "|") for c in UNESCAPED_BAR.split(line.strip()[1:-1])]
        if cells[0] == "name" and len(cells) >= 3 and "default" in cells[1]:
            in_table = True
            continue
        if not in_table or set(cells[0]) <= set("-: "):
            continue
        first = cells[0].replace("`", "")
        names = [n.strip() for n in first.split("/")]
        prefix = names[0].rsplit(".", 1)[0] + "." if "." in names[0] else ""
        names = [n if "." in n else prefix + n for n in names]
        yield number, names, cells[1].replace("`", ""), " ".join(cells[1:])


def split_default(name: str, cell: str) -> tuple[str, str]:
    """(value, unit) of one default cell: `0.08 rad`, `float s, 1.0`, `(preset)`."""
    unit = ""
    if ", " in cell:  # recorder.md: "type [unit], default"
        kind, cell = cell.rsplit(", ", 1)
        words = kind.split()
        unit = " ".join(w for w in words if w not in UNIT_WORDS and "|" not in kind)
    elif name in TABLE and TABLE[name].unit and cell.endswith(" " + TABLE[name].unit):
        cell, unit = cell[: -len(TABLE[name].unit) - 1], TABLE[name].unit
    elif " " in cell and re.match(r"^-?[\d.]+ ", cell):
        cell, unit = cell.split(" ", 1)
    return cell.strip(), unit.strip()


def same_default(spec, text: str) -> bool:
    default = spec.default
    if text in ("(preset)",):
        return (isinstance(default, float) and math.isnan(default)) or default == ""
    if isinstance(default, bool):
        return text.lower() == str(default).lower()
    if isinstance(default, int | float):
        try:
            return float(text) == float(default)
        except ValueError:
            return False
    return text.strip('"') == default or (text == '""' and default == "")


ROWS = [
    (path.name, number, names, cell, line)
    for path in sorted(DOCS.glob("*.md"))
    for number, names, cell, line in parameter_rows(path)
]


def test_the_docs_have_parameter_tables():
    assert {doc for doc, *_ in ROWS} >= set(HOME)


@pytest.mark.parametrize(("doc", "number", "names", "cell", "line"), ROWS)
def test_a_documented_parameter_is_the_tables(doc, number, names, cell, line):
    where = f"docs/{doc}:{number}"
    defaults = [c.strip() for c in cell.split(" / ")] if len(names) > 1 else [cell]
    assert len(defaults) == len(names), f"{where}: {len(names)} names, {len(defaults)} defaults"
    for name, text in zip(names, defaults, strict=True):
        if name in ARRAYS:
            assert split_default(name, text)[0] in ("[]", "unset"), f"{where}: {name} is empty"
            continue
        assert name in TABLE, f"{where}: {name} is documented but no node declares it"
        spec = TABLE[name]
        if "(required)" in text or text == "unset":
            continue
        value, unit = split_default(name, text)
        assert same_default(spec, value), f"{where}: {name} default {value!r} != {spec.default!r}"
        if unit:
            assert unit == spec.unit, f"{where}: {name} in {unit!r}, the table says {spec.unit!r}"
        elif spec.unit:
            words = re.split(r"[,;:()\s]+", line)
            assert spec.unit.split()[0] in words, f"{where}: {name} does not say its unit"


@pytest.mark.parametrize("doc", sorted(HOME))
def test_each_node_doc_lists_every_parameter_of_its_table(doc):
    documented = {name for d, _, names, _, _ in ROWS if d == doc for name in names}
    missing = [spec.name for spec in HOME[doc] if spec.name not in documented]
    assert not missing, f"docs/{doc} does not document {', '.join(missing)}"
