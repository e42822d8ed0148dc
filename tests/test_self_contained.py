"""The repository stands on its own: it cites its docs/ pages, not notes kept elsewhere.

The research notes, the design brief and the PyPI-wheel notes the project
started from are not in the repository; what a reader needs from them is in
docs/paper.md, docs/design.md and docs/workspace.md.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUTSIDE = re.compile(r"PAPER-NOTES|DESIGN\.md|ros2-jazzy-from-pypi")
LINK = re.compile(r"\]\(([\w.-]+\.md)(#[\w-]*)?\)")


def tracked() -> list[Path]:
    names = subprocess.run(
        ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split()
    return [ROOT / n for n in names if (ROOT / n).is_file()]


def test_nothing_cites_a_file_outside_the_repository():
    me = Path(__file__).resolve()
    offenders = []
    for path in tracked():
        if path == me:
            continue
        try:
            text = path.read_text()
        except UnicodeDecodeError:
            continue
        offenders += [
            f"{path.relative_to(ROOT)}:{n}"
            for n, line in enumerate(text.splitlines(), 1)
            if OUTSIDE.search(line)
        ]
    assert offenders == []


def test_every_link_between_docs_pages_resolves():
    docs = ROOT / "docs"
    broken = [
        f"{page.name} -> {target}"
        for page in sorted(docs.glob("*.md"))
        for target, _ in LINK.findall(page.read_text())
        if not (docs / target).exists()
    ]
    assert broken == []
