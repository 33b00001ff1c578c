"""``domains/`` and ``sensors/`` reach the core only through its public names.

A plug-in imports from :mod:`beliefplan` itself, from a module that
``docs/api.md`` documents (and the packages that hold them), or from
:mod:`beliefplan.plugins`; each name it imports is in that module's
``__all__``; and no name, module or attribute it uses starts with an
underscore (``GaussianBelief._trusted``).
"""

from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
API = ROOT / "docs" / "api.md"


def public_modules() -> set[str]:
    """``beliefplan``, :mod:`beliefplan.plugins`, the modules of docs/api.md's table and their packages."""
    mods = {"beliefplan", "beliefplan.plugins"}
    for line in API.read_text(encoding="utf-8").splitlines():
        m = re.match(r"\| `(beliefplan[\w.]*)` \|", line)
        if m:
            parts = m.group(1).split(".")
            mods.update(".".join(parts[:i]) for i in range(1, len(parts) + 1))
    return mods


def violations(source: str, where: str, public: set[str]) -> list[str]:
    """Every place in ``source`` that reaches a private or unexported core name."""
    tree = ast.parse(source)
    bad, core_names = [], set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module \
                and node.module.split(".")[0] == "beliefplan":
            mod = node.module
            exported = set(getattr(importlib.import_module(mod), "__all__", ()))
            for alias in node.names:
                core_names.add(alias.asname or alias.name)
                if any(p.startswith("_") for p in (*mod.split("."), alias.name)):
                    bad.append(f"{where}:{node.lineno}: {mod}.{alias.name} is private")
                elif mod not in public:
                    bad.append(f"{where}:{node.lineno}: {mod} is not a public module (docs/api.md)")
                elif alias.name not in exported:
                    bad.append(f"{where}:{node.lineno}: {alias.name} is not in {mod}.__all__")
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "beliefplan" and alias.name not in public:
                    bad.append(f"{where}:{node.lineno}: {alias.name} is not a public module (docs/api.md)")
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) \
                and node.value.id in core_names | {"beliefplan"} \
                and node.attr.startswith("_") and not node.attr.startswith("__"):
            bad.append(f"{where}:{node.lineno}: {node.value.id}.{node.attr} is private")
    return bad


@pytest.mark.parametrize("package", ["domains", "sensors"])
def test_plug_ins_use_only_public_core_names(package: str) -> None:
    public = public_modules()
    bad = []
    for path in sorted((ROOT / package).rglob("*.py")):
        bad += violations(path.read_text(encoding="utf-8"), str(path.relative_to(ROOT)), public)
    assert not bad, "\n".join(bad)


def test_the_check_finds_each_kind_of_reach() -> None:
    public = public_modules()
    source = "\n".join([
        "from beliefplan import GaussianBelief",
        "from beliefplan.beliefs._checks import as_array",    # a private module
        "from beliefplan.cli import main",                   # an unexported module
        "from beliefplan.measurement import _CACHE_LIMIT",   # a private name
        "from beliefplan.plugins import report",             # fine
        "from beliefplan.conditions import Interval",        # not in __all__
        "import beliefplan.progress",                        # an unexported module
        "b = GaussianBelief._trusted([0.0], [[1.0]], 9)",    # a private attribute
    ])
    found = violations(source, "x.py", public)
    assert [f.split(":")[1] for f in found] == ["2", "3", "4", "6", "7", "8"], found
