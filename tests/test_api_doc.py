"""docs/api.md lists every public name once: the top level under its defining module, the rest
under the module it is imported from."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import beliefplan

DOC = Path(__file__).resolve().parents[1] / "docs" / "api.md"
#: At most this many names at the top level (issue 20).
MAX_TOP_LEVEL = 35


def _rows(section: str) -> list[tuple[str, list[str]]]:
    """The (module, names) rows of the table under the heading ``## section``."""
    text = DOC.read_text(encoding="utf-8")
    part = text.split(f"## {section}\n", 1)[1].split("\n## ", 1)[0]
    rows = []
    for line in part.splitlines():
        m = re.match(r"\| `(beliefplan[\w.]*)` \| (.+?) \|", line)
        if m:
            rows.append((m.group(1), re.findall(r"`(\w+)`", m.group(2))))
    return rows


def test_the_top_level_is_small():
    assert len(beliefplan.__all__) <= MAX_TOP_LEVEL


def test_every_top_level_name_is_listed_once():
    listed = [n for _, names in _rows("The top level") for n in names]
    assert sorted(listed) == sorted(beliefplan.__all__)


def test_every_top_level_name_is_listed_under_its_defining_module():
    for module, names in _rows("The top level"):
        for n in names:
            obj = getattr(beliefplan, n)
            assert getattr(importlib.import_module(module), n) is obj, f"{module} has no {n}"
            where = getattr(obj, "__module__", None)  # Pose is a typing alias, defined elsewhere
            if isinstance(where, str) and where.startswith("beliefplan"):
                assert where == module, f"{n} is defined in {where}, listed under {module}"


def test_every_other_name_is_importable_from_its_module_and_not_from_the_top():
    listed = [(module, n) for module, names in _rows("From their modules") for n in names]
    assert listed, "docs/api.md lists no names under their modules"
    assert len({n for _, n in listed}) == len(listed), "a name is listed twice"
    for module, n in listed:
        mod = importlib.import_module(module)
        assert n in getattr(mod, "__all__", ()), f"{module}.__all__ does not export {n}"
        assert n not in beliefplan.__all__, f"{n} is at the top level: list it there"
