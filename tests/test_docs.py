"""The README and the docs say what works: their code runs, and every name they use resolves."""

from __future__ import annotations

import importlib
import pkgutil
import re
from pathlib import Path

import pytest

import beliefplan

ROOT = Path(__file__).resolve().parents[1]
DOCS = sorted((ROOT / "docs").glob("*.md"))
TEXTS = [ROOT / "README.md", *DOCS]
# names in the docs that are not Python: the entry-point groups
NOT_PYTHON = {"beliefplan.domains", "beliefplan.commands"}
# names that the docs give with their module on purpose (``beliefplan.testing.check_domain``),
# or that are internal and named only to explain the design
MODULE_SCOPED = {"check_domain", "ConformanceError", "ConformanceReport", "solve"}


def _unregister(name: str) -> None:
    importlib.import_module("beliefplan.registry")._REGISTRY.pop(name, None)


def python_blocks(path: Path) -> list[str]:
    return re.findall(r"```python\n(.*?)```", path.read_text(encoding="utf-8"), flags=re.S)


def _run_tutorial(tmp_path, monkeypatch, *, checks: bool) -> None:
    """docs/new-domain.md, block after block in one namespace (its 40,000-episode checks if ``checks``)."""
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "tutorial"}
    blocks = python_blocks(ROOT / "docs" / "new-domain.md")
    assert len(blocks) >= 5
    try:
        for block in blocks:
            if checks or "episodes=40000" not in block:
                exec(compile(block, "docs/new-domain.md", "exec"), namespace)
            elif "gap" not in namespace:
                namespace["gap"] = namespace["Gap"]()  # what the first check's block makes
    finally:
        _unregister("gap")
    assert (tmp_path / "gap-plan.png").stat().st_size > 0


def test_new_domain_tutorial_runs(tmp_path, monkeypatch):
    """docs/new-domain.md as a reader would paste it, but for its two conformance checks of 40,000
    simulated episodes each (about 13 s): the slow twin below runs every block."""
    _run_tutorial(tmp_path, monkeypatch, checks=False)


@pytest.mark.slow
def test_new_domain_tutorial_runs_with_its_conformance_checks(tmp_path, monkeypatch, capsys):
    """docs/new-domain.md, every block in one namespace, as a reader would paste it."""
    _run_tutorial(tmp_path, monkeypatch, checks=True)
    out = capsys.readouterr().out
    assert "FAIL  simulation" in out and "plan against simulation" in out


def test_readme_blocks_run(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    blocks = python_blocks(ROOT / "README.md")
    assert any("belief.update(likelihood)" in b for b in blocks)
    try:
        for block in blocks:
            exec(compile(block, "README.md", "exec"), {"__name__": "readme"})
    finally:
        _unregister("boxes")


def test_plans_doc_blocks_run(tmp_path, monkeypatch, capsys):
    """docs/plans.md, block after block, and what its comments say the blocks print."""
    monkeypatch.chdir(tmp_path)
    blocks = python_blocks(ROOT / "docs" / "plans.md")
    assert len(blocks) >= 4
    for block in blocks:
        exec(compile(block, "docs/plans.md", "exec"), {"__name__": "plans"})
    out = capsys.readouterr().out
    assert "{'tree_nodes': 945, 'plan_nodes': 55, 'graph_nodes': 44}" in out
    assert "pass ['0.8842 <= w < 0.9651 m', '0.9398 <= w < 0.9701 m']" in out
    assert "'hear-a-cat' after 'listen' is outside every branch" in out


def test_the_belief_contract_example_covers_every_belief_type():
    block = next(b for b in python_blocks(ROOT / "README.md") if "belief.update(likelihood)" in b)
    for name in ("DiscreteBelief", "GridBelief", "GaussianBelief", "GaussianMixtureBelief"):
        assert f"({name}(" in block, name


def _resolve(dotted: str) -> object:
    parts = dotted.split(".")
    obj: object = importlib.import_module(parts[0])
    for i, part in enumerate(parts[1:], start=1):
        if hasattr(obj, part):
            obj = getattr(obj, part)
        else:
            obj = importlib.import_module(".".join(parts[: i + 1]))
    return obj


@pytest.mark.parametrize("path", TEXTS, ids=lambda p: p.name)
def test_every_dotted_beliefplan_name_resolves(path):
    names = set(re.findall(r"\bbeliefplan(?:\.[A-Za-z_]\w*)+", path.read_text(encoding="utf-8")))
    for dotted in sorted(names - NOT_PYTHON):
        try:
            _resolve(dotted.rstrip("."))
        except (ImportError, AttributeError) as exc:
            pytest.fail(f"{path.name} names {dotted}, which does not resolve: {exc}")


def _core_public_names() -> dict[str, str]:
    """Public names of the core's modules (not ``beliefplan.sweeps``, the sweep extra, used by module)."""
    owner: dict[str, str] = {}
    for info in pkgutil.walk_packages(beliefplan.__path__, "beliefplan."):
        if info.name.startswith("beliefplan.sweeps"):
            continue
        module = importlib.import_module(info.name)
        for name in getattr(module, "__all__", ()):
            owner.setdefault(name, info.name)
    return owner


def test_every_core_name_the_docs_use_is_in_the_api_page():
    """A core name the docs use is importable from beliefplan or listed in docs/api.md under its module."""
    owner = _core_public_names()
    text = "".join(p.read_text(encoding="utf-8") for p in TEXTS)
    used = set(re.findall(r"`([A-Za-z_]\w*)(?:\(|`)", text))
    api = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    missing = sorted(n for n in used if n in owner and n not in MODULE_SCOPED
                     and not hasattr(beliefplan, n) and f"`{n}`" not in api)
    where = [owner[n] for n in missing]
    assert not missing, f"the docs use {missing}, in neither beliefplan nor docs/api.md (they are in {where})"


def test_all_is_sorted_complete_and_resolves():
    names = beliefplan.__all__
    assert names == sorted(names)
    assert len(set(names)) == len(names)
    for name in names:
        assert getattr(beliefplan, name) is not None
    public = {n for n, v in vars(beliefplan).items()
              if not n.startswith("_") and not isinstance(v, type(beliefplan)) and n != "annotations"}
    assert public - set(names) == set(), "public names missing from __all__"
