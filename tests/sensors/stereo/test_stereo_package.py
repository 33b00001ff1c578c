"""The layout of :mod:`sensors.stereo`: one public surface, no private name crossing a module."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

import sensors.stereo as stereo

PACKAGE = Path(stereo.__file__).resolve().parent
#: The modules whose public names the package re-exports (plots, cli and validate load lazily).
CORE_MODULES = (
    "covariance", "rig", "distance", "viewpoint_map", "render",
    "match_options", "disparity_histogram", "hypotheses", "ldh", "ambiguity",
)


@pytest.mark.parametrize("name", CORE_MODULES)
def test_every_public_name_is_importable_from_the_package(name):
    module = importlib.import_module(f"sensors.stereo.{name}")
    for public in module.__all__:
        assert getattr(stereo, public) is getattr(module, public), f"{name}.{public}"
        assert public in stereo.__all__, public


@pytest.mark.parametrize("path", sorted(PACKAGE.glob("*.py")), ids=lambda p: p.name)
def test_no_module_imports_a_private_name_of_another(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.level > 0 or (node.module or "").startswith("sensors")):
            private = [a.name for a in node.names if a.name.startswith("_") and a.name != "__future__"]
            assert not private, f"{path.name}:{node.lineno} imports {private} from {node.module}"
