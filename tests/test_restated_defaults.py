"""Every default, range and closed set is stated once, in a ParamSpec table or an Enum.

The scan reads every module of every package (not the tests) and fails on the
forms a restated default takes:
- a fallback for a parameter, `values.get("pipe.surface", "dry")`: lookup() reads
  the table's default instead;
- a dict entry giving a parameter its table default, `{"robot.module_length": 0.13}`;
- a config dataclass checked against the table (check_fields) whose field default
  is a literal instead of table_default(), or any class field named as a
  parameter (`servo_torque: float = 0.939`) whose literal default is that
  parameter's (empty strings and False, the neutral values, aside);
- a tuple, list or set spelling out the members of a closed set, an Enum of any
  package (`("dry", "oil", "lubricant")`): names(Surface) instead;
- a (min, max) pair of a parameter's range written out beside its name.

test_no_module_writes_a_closed_set_as_bare_strings reads the same modules for a
closed set of our own written as strings at module level, where an Enum belongs:
`PRESS, TOUCH, RELEASE = "press", "touch", "release"`, `PHASES = ("push",
"return")`, or a run of `NAME = "word"` constants. A word is a lower-case
identifier, so a tuple of topic paths, file names or messages is not one.
Function-level `x in ("a", "b")` tests are not scanned: they mostly check
foreign input (a control request's keys, YAML words), and an Enum there would
be a restatement of its own.
"""

from __future__ import annotations

import ast
import math
import re
from pathlib import Path

import pytest
from snake_common.params import SHARED
from snake_driver.driver_params import DRIVER
from snake_gait.params import ALL_SPECS as GAIT_SPECS
from snake_sim.settings import SIM

from snake_common import params as common
from snake_record import player_node, recorder_settings
from snake_view import live_view_node

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = sorted(p.parent.name for p in ROOT.glob("*/setup.py"))
TABLE = {
    spec.name: spec
    for spec in (
        *SHARED,
        *DRIVER,
        *GAIT_SPECS,
        *SIM,
        *player_node.SPECS,
        *recorder_settings.SPECS,
        *live_view_node.SPECS,
    )
}
BY_LAST_NAME: dict[str, list] = {}
for _spec in TABLE.values():
    BY_LAST_NAME.setdefault(_spec.name.rsplit(".", 1)[-1], []).append(_spec)
# Entries that set a parameter to what happens to be its default, on purpose: a
# condition of an experiment, which must not follow the table if its default moves.
DELIBERATE = {
    ("snake_analysis/experiments.py", "pipe.surface"): "the calibration's surface, mu = 0",
    ("snake_analysis/cli.py", "pipe.slope_deg"): "the paper's rectilinear runs: a level pipe",
}


# Module-level string sets that are not closed sets of ours: vocabularies of a
# foreign format or names of things outside the stack's choice.
FOREIGN_WORDS = {
    ("snake_analysis/conversions.py", "TOPICS"): "topic names (docs/design.md), not a choice",
    ("snake_common/node_args.py", "_YAML_WORDS"): "YAML 1.1's special scalars",
    ("snake_record/schema.py", "_PRIMITIVES"): "the ROS IDL's primitive type names",
    ("snake_sim/blas.py", "_SETTERS"): "C symbols of the OpenBLAS builds",
    ("snake_sim/conversions.py", "FRAME"): "tf frame ids of the messages",
}
WORD = re.compile(r"[a-z][a-z0-9_]*\Z")


def sources():
    for package in PACKAGES:
        for path in sorted((ROOT / package / package).glob("*.py")):
            yield f"{package}/{path.name}", path


SOURCES = list(sources())


def enum_sets(sources) -> dict[str, frozenset[str]]:
    """The string values of every Enum class of the packages (StrEnum, (str, Enum) or an
    Enum of strings), read from the source: module:Class -> its values."""
    found = {}
    for name, path in sources:
        for node in ast.walk(ast.parse(path.read_text())):
            if not (
                isinstance(node, ast.ClassDef)
                and {ast.unparse(b) for b in node.bases} & {"StrEnum", "Enum", "enum.Enum"}
            ):
                continue
            values = [
                item.value.value
                for item in node.body
                if isinstance(item, ast.Assign)
                and isinstance(item.value, ast.Constant)
                and isinstance(item.value.value, str)
            ]
            if len(values) >= 2:
                found[f"{name}:{node.name}"] = frozenset(values)
    return found


CLOSED_SETS = enum_sets(SOURCES)


def _constant(node):
    try:
        return ast.literal_eval(node)
    except (ValueError, TypeError, SyntaxError, MemoryError, RecursionError):
        return None


def _same(value, default) -> bool:
    if (
        isinstance(default, float)
        and isinstance(value, int | float)
        and not isinstance(value, bool)
    ):
        return value == default or (math.isnan(default) and math.isnan(value))
    return type(value) is type(default) and value == default


def restatements(name: str, tree: ast.AST) -> list[str]:
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
            args = node.args
            if node.func.attr == "get" and len(args) == 2 and _constant(args[0]) in TABLE:
                found.append(f"{name}:{node.lineno}: a fallback for {_constant(args[0])}: lookup()")
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values, strict=True):
                param = _constant(key) if key is not None else None
                literal = _constant(value)
                if isinstance(param, str) and isinstance(literal, tuple) and len(literal) == 2:
                    # a range keyed by the parameter's name or by its last part ("mu_viscous")
                    for spec in TABLE.values():
                        ours = spec.name == param or spec.name.endswith("." + param)
                        if ours and spec.min is not None and literal == (spec.min, spec.max):
                            found.append(f"{name}:{node.lineno}: the range of {spec.name}")
                if param not in TABLE or (name, param) in DELIBERATE:
                    continue
                if literal is not None and _same(literal, TABLE[param].default):
                    found.append(f"{name}:{node.lineno}: {param} = its default {literal!r}")
        if isinstance(node, ast.Tuple | ast.List | ast.Set) and len(node.elts) >= 2:
            values = [_constant(e) for e in node.elts]
            if all(isinstance(v, str) for v in values):
                for closed, members in CLOSED_SETS.items():
                    if frozenset(values) == members:
                        found.append(f"{name}:{node.lineno}: the members of {closed}: names()")
        if isinstance(node, ast.ClassDef):
            checked = "check_fields(" in ast.unparse(node)
            for item in node.body:
                if not (isinstance(item, ast.AnnAssign) and isinstance(item.value, ast.Constant)):
                    continue
                field, literal = ast.unparse(item.target), item.value.value
                neutral = literal is None or literal is False or literal == ""
                named = [s for s in BY_LAST_NAME.get(field, []) if _same(literal, s.default)]
                if checked or (named and not neutral):
                    found.append(
                        f"{name}:{item.lineno}: {node.name}.{field} = {literal!r}: table_default()"
                    )
    return found


@pytest.mark.parametrize(("name", "path"), SOURCES, ids=[name for name, _ in SOURCES])
def test_no_module_restates_the_table(name, path):
    if name == "snake_common/params.py":
        pytest.skip("the table itself")
    found = restatements(name, ast.parse(path.read_text()))
    assert not found, "\n".join(found)


def test_the_scan_lets_overrides_and_subsets_through():
    snippet = (
        'GRAPH = {"gait.closed_loop": False}\n'  # not the default: an override
        'if pattern in ("concertina", "anchor_test"): pass\n'  # some members, not the set
        'value = lookup(values, "pipe.surface")\n'
    )
    assert restatements("x.py", ast.parse(snippet)) == []


def _words(node) -> list[str] | None:
    """The strings of a literal tuple, list or set (or frozenset/set/tuple of one) of two
    or more words; None if it is anything else."""
    if (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id in ("frozenset", "set", "tuple")
        and node.args
    ):
        node = node.args[0]
    if not (isinstance(node, ast.Tuple | ast.List | ast.Set) and len(node.elts) >= 2):
        return None
    values = [_constant(e) for e in node.elts]
    return values if all(isinstance(v, str) and WORD.match(v) for v in values) else None


def bare_closed_sets(name: str, tree: ast.Module) -> list[str]:
    """Module-level closed sets written as strings: unpacked, as a named collection, or
    as a run of two or more consecutive `NAME = "word"` constants."""
    found, run = [], []

    def end_run():
        first = run[0] if run else None
        if len(run) >= 2 and (name, first[1]) not in FOREIGN_WORDS:
            found.append(f"{name}:{first[0]}: {', '.join(n for _, n in run)}: an Enum")
        run.clear()

    for node in tree.body:
        target = (
            node.targets[0] if isinstance(node, ast.Assign) and len(node.targets) == 1 else None
        )
        if isinstance(target, ast.Tuple) and _words(node.value):
            found.append(f"{name}:{node.lineno}: {ast.unparse(target)}: an Enum")
        elif isinstance(target, ast.Name) and target.id.isupper() and _words(node.value):
            if (name, target.id) not in FOREIGN_WORDS:
                found.append(f"{name}:{node.lineno}: {target.id}: an Enum (names() of it)")
        elif (
            isinstance(target, ast.Name)
            and target.id.isupper()
            and isinstance(_constant(node.value), str)
            and WORD.match(_constant(node.value))
        ):
            run.append((node.lineno, target.id))
            continue
        end_run()
    end_run()
    return found


@pytest.mark.parametrize(("name", "path"), SOURCES, ids=[name for name, _ in SOURCES])
def test_no_module_writes_a_closed_set_as_bare_strings(name, path):
    found = bare_closed_sets(name, ast.parse(path.read_text()))
    assert not found, "\n".join(found)


# (scan, a snippet it must flag)
FORMS = [
    (restatements, 'surface = values.get("pipe.surface", "dry")'),
    (restatements, 'DEFAULTS = {"robot.module_length": 0.13}'),
    (restatements, 'MODELS = ("coulomb", "viscous", "stiction", "stribeck")'),
    (restatements, 'BOUNDS = {"mu_viscous": (0.0, 1000.0)}'),
    (
        restatements,
        "@dataclass\nclass C:\n    x: float = 0.5\n    def __post_init__(self):\n"
        '        check_fields(self, "", ())',
    ),
    (restatements, "@dataclass\nclass Limits:\n    servo_torque: float = 0.939"),
    (restatements, 'CHOICES = ("coupled", "decoupled")'),  # snake_sim's Statics
    (restatements, 'GRIPS = {"press", "touch", "release"}'),  # an Enum, not a StrEnum
    (bare_closed_sets, 'PRESS, TOUCH, RELEASE = "press", "touch", "release"'),
    (bare_closed_sets, 'PHASES = ("push", "return")'),
    (bare_closed_sets, 'HISTORY = frozenset({"keep_last", "keep_all"})'),
    (bare_closed_sets, 'COUPLED = "coupled"\nDECOUPLED = "decoupled"'),
]


@pytest.mark.parametrize(
    ("scan", "snippet"), FORMS, ids=[f"{s.__name__}-{i}" for i, (s, _) in enumerate(FORMS)]
)
def test_each_scan_finds_each_form(scan, snippet):
    assert scan("x.py", ast.parse(snippet))


def test_the_closed_set_scan_lets_single_names_paths_and_listed_vocabularies_through():
    snippet = (
        'FRAME = "pipe"\n'  # one name is no set
        "DEPTH = 10\n"
        'TOPICS = ("/snake/joint_states", "/clock")\n'  # paths, not words
        'MESSAGES = ("no bag", "not yaml")\n'
        'class Grip(StrEnum):\n    PRESS = "press"\n    TOUCH = "touch"\n'  # the Enum itself
    )
    assert bare_closed_sets("x.py", ast.parse(snippet)) == []
    listed = 'FRAME = "pipe"\nSENSOR_FRAME = "head_range"'
    assert bare_closed_sets("snake_sim/conversions.py", ast.parse(listed)) == []


def test_every_foreign_vocabulary_listed_is_still_there():
    """An entry whose module no longer has the name would let a new set through unseen."""
    by_name = dict(SOURCES)
    for module, constant in FOREIGN_WORDS:
        names_ = {
            t.id
            for node in ast.parse(by_name[module].read_text()).body
            if isinstance(node, ast.Assign)
            for t in node.targets
            if isinstance(t, ast.Name)
        }
        assert constant in names_, f"{module} has no {constant}"


def test_the_closed_sets_are_the_enums_of_every_package():
    assert CLOSED_SETS["snake_common/params.py:Surface"] == {"dry", "oil", "lubricant"}
    assert CLOSED_SETS["snake_sim/settings.py:Statics"] == {"coupled", "decoupled"}
    assert CLOSED_SETS["snake_record/qos.py:Durability"] >= {"volatile", "transient_local"}
    assert CLOSED_SETS["snake_gait/concertina.py:Grip"] == {"press", "touch", "release"}


def test_every_parameter_has_one_table():
    tables = (SHARED, DRIVER, GAIT_SPECS, SIM, player_node.SPECS, recorder_settings.SPECS,
              live_view_node.SPECS)  # fmt: skip
    shared = {s.name for s in SHARED}
    seen: dict[str, int] = {}
    for i, table in enumerate(tables):
        for spec in table:
            if spec.name in shared and table is not SHARED:
                assert spec is common.BY_NAME[spec.name], f"{spec.name} redefined, not shared"
                continue
            assert seen.setdefault(spec.name, i) == i, f"{spec.name} defined in two tables"
