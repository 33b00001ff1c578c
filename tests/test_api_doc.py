"""docs/api.md lists every public name once, under the module that defines it."""

from __future__ import annotations

import re
from pathlib import Path

import beliefplan

DOC = Path(__file__).resolve().parents[1] / "docs" / "api.md"


def _rows() -> dict[str, list[str]]:
    rows = {}
    for line in DOC.read_text(encoding="utf-8").splitlines():
        m = re.match(r"\| `(beliefplan[\w.]*)` \| (.+?) \|", line)
        if m:
            rows[m.group(1)] = re.findall(r"`(\w+)`", m.group(2))
    return rows


def test_every_public_name_is_listed_once():
    listed = [n for names in _rows().values() for n in names]
    assert sorted(listed) == sorted(beliefplan.__all__)


def test_every_name_is_listed_under_its_defining_module():
    for module, names in _rows().items():
        for n in names:
            obj = getattr(beliefplan, n)
            defined = isinstance(obj, type) or callable(obj) and hasattr(obj, "__qualname__")
            where = getattr(obj, "__module__", None) if defined else None  # PASS is an instance
            if n == "testing":
                assert module == "beliefplan.testing"
            elif isinstance(where, str) and where.startswith("beliefplan"):
                assert where == module, f"{n} is defined in {where}, listed under {module}"
