"""The wheel holds what a user imports: beliefplan, sensors and domains with their data, not benchmarks.

The checks read ``pyproject.toml`` and run setuptools' own package finder with
its ``[tool.setuptools.packages.find]`` options, so they see what a build sees
without building (building a wheel takes seconds and writes into the tree).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import pytest

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

setuptools = pytest.importorskip("setuptools")

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = ROOT / "pyproject.toml"
USER_PACKAGES = ("beliefplan", "sensors", "domains")


def _config(path: Path) -> dict[str, Any]:
    with path.open("rb") as f:
        return tomllib.load(f)["tool"]["setuptools"]


def found_packages(find: dict[str, Any], root: Path = ROOT) -> set[str]:
    """The packages setuptools finds under ``root`` with the options of ``[tool.setuptools.packages.find]``.

    In ``pyproject.toml`` the finder looks for namespace packages unless
    ``namespaces = false``; ``where``, ``include`` and ``exclude`` as setuptools
    reads them.
    """
    finder = setuptools.find_namespace_packages if find.get("namespaces", True) else setuptools.find_packages
    include = tuple(find.get("include", ("*",)))
    exclude = tuple(find.get("exclude", ()))
    return {pkg for where in find.get("where", ["."])
            for pkg in finder(where=str(root / where), include=include, exclude=exclude)}


def _is_in(pkg: str, top: str) -> bool:
    return pkg == top or pkg.startswith(top + ".")


def test_the_finder_would_see_benchmarks() -> None:
    """Without the include list ``benchmarks`` is a package: the next test is not passing vacuously."""
    assert "benchmarks" in found_packages({"include": ["*"]})


def test_benchmarks_and_tests_stay_out_of_the_wheel() -> None:
    pkgs = found_packages(_config(PYPROJECT)["packages"]["find"])
    assert not [p for p in pkgs if _is_in(p, "benchmarks") or _is_in(p, "tests")], sorted(pkgs)


@pytest.mark.parametrize("top", USER_PACKAGES)
def test_every_user_package_is_in_the_wheel(top: str) -> None:
    pkgs = found_packages(_config(PYPROJECT)["packages"]["find"])
    on_disk = {".".join(init.parent.relative_to(ROOT).parts) for init in (ROOT / top).rglob("__init__.py")}
    assert on_disk and on_disk <= pkgs, sorted(on_disk - pkgs)


@pytest.mark.parametrize(("package", "folder"), [
    ("domains", "data"), ("domains", "two_box/data"), ("beliefplan", "."),
])
def test_package_data_covers_the_data_files(package: str, folder: str) -> None:
    """Every data file (not Python) in the folder matches one of the package's package-data globs."""
    base = ROOT / package
    globs = _config(PYPROJECT)["package-data"].get(package, [])
    shipped = {p for g in globs for p in base.glob(g) if p.is_file()}
    files = {p for p in (base / folder).iterdir()
             if p.is_file() and p.suffix not in (".py", ".pyc") and not p.name.startswith(".")}
    assert files, f"no data files in {base / folder}"
    assert files <= shipped, sorted(str(p.relative_to(ROOT)) for p in files - shipped)


#: What a study module is called: the scripts that measure a model choice and write the docs'
#: tables live under ``benchmarks/studies/``, not in the packages the wheel ships.
_STUDY_NAMES = ("study", "doc_numbers", "robustness", "validate", "measure_limits", "select_match_options")


def wheel_modules(root: Path = ROOT) -> list[str]:
    """Every module (``a.b.c``) that the wheel's packages hold."""
    pkgs = found_packages(_config(root / "pyproject.toml")["packages"]["find"], root)
    out = []
    for pkg in pkgs:
        folder = root.joinpath(*pkg.split("."))
        out += [f"{pkg}.{f.stem}" for f in folder.glob("*.py") if f.stem != "__init__"]
    return sorted(out)


def test_the_wheel_holds_no_study_module() -> None:
    mods = wheel_modules()
    assert "beliefplan.planner" in mods and "domains.two_box.problem" in mods  # the listing sees the tree
    studies = [m for m in mods if any(s in m.rsplit(".", 1)[1] for s in _STUDY_NAMES)]
    assert not studies, studies


def test_the_study_check_would_see_a_study(tmp_path: Path) -> None:
    """A study module placed in a shipped package is found: the check above is not vacuous."""
    (tmp_path / "pyproject.toml").write_text((PYPROJECT).read_text())
    (tmp_path / "domains" / "two_box").mkdir(parents=True)
    for init in ("domains/__init__.py", "domains/two_box/__init__.py"):
        (tmp_path / init).write_text("")
    (tmp_path / "domains" / "two_box" / "bins_study.py").write_text("")
    assert "domains.two_box.bins_study" in wheel_modules(tmp_path)
