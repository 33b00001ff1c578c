"""No function of the shipped packages is over 80 lines (issue 20), but a grammar's parser.

A function's length runs from its ``def`` line to its last line, docstring
included (decorators are not counted); nested functions and methods count on
their own.  A long numpydoc Notes section belongs in the module docstring or the
docs.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("beliefplan", "domains", "sensors")
MAX_LINES = 80

#: A grammar's parser may read as one long function of its productions; name each here
#: (``path: function``).  None is that long today.
PARSERS: frozenset[str] = frozenset()

#: Today's long functions in domains/ and sensors/ (issue 20 part 4), still to be split; the
#: list may only shrink.
KNOWN_DOMAIN_AND_SENSOR_OFFENDERS: frozenset[str] = frozenset()


def long_functions(root: Path = ROOT, limit: int = MAX_LINES) -> dict[str, int]:
    """``{"path: function": lines}`` for every function over ``limit`` lines in the packages."""
    found = {}
    for package in PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
            for node in ast.walk(tree):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    lines = (node.end_lineno or node.lineno) - node.lineno + 1
                    if lines > limit:
                        found[f"{path.relative_to(root).as_posix()}: {node.name}"] = lines
    return found


def test_no_function_is_over_80_lines_but_a_parser():
    allowed = PARSERS | KNOWN_DOMAIN_AND_SENSOR_OFFENDERS
    over = {name: n for name, n in long_functions().items() if name not in allowed}
    assert not over, f"functions over {MAX_LINES} lines (split them, or move a long Notes section): {over}"


def test_the_core_has_no_exception():
    assert not [name for name in KNOWN_DOMAIN_AND_SENSOR_OFFENDERS if name.startswith("beliefplan/")]
    assert not [name for name in PARSERS if name.startswith("beliefplan/")]


@pytest.mark.parametrize("body, counted", [(78, False), (79, True)])
def test_the_scan_counts_from_the_def_line_to_the_last(tmp_path, body, counted):
    """A function of ``body + 2`` lines (def line, docstring, ``body`` statements), under a decorator."""
    pkg = tmp_path / "beliefplan"
    pkg.mkdir()
    lines = ["import functools", "", "", "@functools.cache", "def f():", '    """Doc."""']
    lines += [f"    x{i} = {i}" for i in range(body)]
    (pkg / "m.py").write_text("\n".join(lines) + "\n", encoding="utf-8")
    for other in PACKAGES[1:]:
        (tmp_path / other).mkdir()
    assert ("beliefplan/m.py: f" in long_functions(tmp_path)) is counted


def test_the_known_offenders_are_still_long():
    """An offender that was shortened leaves the list (so the list only shrinks)."""
    long = long_functions()
    assert not [name for name in KNOWN_DOMAIN_AND_SENSOR_OFFENDERS if name not in long]
