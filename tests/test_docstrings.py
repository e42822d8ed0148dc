"""Every module says what it holds, and every public function, class and method of a
core says what it does (docs/design.md: "docstrings on public functions").

A cheap ast scan of the module list of test_core_imports: the module docstring of
every module of every package (nodes included), and the docstring of every public
(not underscored) function and class defined at the top level of a core module and
of every public method and property of those classes. Nested functions and the
underscored helpers are the module's own business.
"""

from __future__ import annotations

import ast

import pytest
from test_core_imports import CORES, modules

MODULES = list(modules())
DEFINITIONS = ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef


def _public(node) -> bool:
    return isinstance(node, DEFINITIONS) and not node.name.startswith("_")


def undocumented(tree: ast.Module) -> list[str]:
    """Public top-level functions and classes of a module, and public methods of those
    classes, without a docstring."""
    missing = []
    for node in filter(_public, tree.body):
        if not ast.get_docstring(node):
            missing.append(f"{node.name} (line {node.lineno})")
        if isinstance(node, ast.ClassDef):
            missing.extend(
                f"{node.name}.{item.name} (line {item.lineno})"
                for item in filter(_public, node.body)
                if not ast.get_docstring(item)
            )
    return missing


@pytest.mark.parametrize(("name", "path"), MODULES, ids=[name for name, _ in MODULES])
def test_every_module_has_a_docstring(name, path):
    assert ast.get_docstring(ast.parse(path.read_text())), f"{name} has no module docstring"


@pytest.mark.parametrize(("name", "path"), CORES, ids=[name for name, _ in CORES])
def test_every_public_function_class_and_method_of_a_core_has_a_docstring(name, path):
    missing = undocumented(ast.parse(path.read_text()))
    assert not missing, f"{name}: no docstring on " + ", ".join(missing)


def test_the_scan_finds_undocumented_functions_classes_and_methods_only():
    tree = ast.parse(
        "def f():\n    pass\n"
        'class C:\n    """Documented."""\n'
        "    def m(self):\n        pass\n"
        "    def _own(self):\n        pass\n"
        "    def __init__(self):\n        pass\n"
        "class D:\n    x = 1\n"
        "def _private():\n    pass\n"
        'def g():\n    """Documented."""\n'
        "    def inner():\n        pass\n"
    )
    assert [entry.split()[0] for entry in undocumented(tree)] == ["f", "C.m", "D"]
