"""Shared pytest configuration: Hypothesis profiles and the ``slow`` marker.

Profiles
--------
``dev`` (the default)
    25 examples per property, no deadline: quick enough for every run (the
    default suite's 90 s on two cores).
``ci``
    200 examples per property; select it with ``HYPOTHESIS_PROFILE=ci`` (CI does).
    Properties that set their own count in proportion (``settings.default.max_examples
    // 2``) grow with it.

Tests marked ``@pytest.mark.slow`` are skipped unless ``--runslow`` is given
or the ``-m`` expression mentions ``slow``.

Shared fixtures
---------------
``two_box`` and ``two_box_plan``
    The default two-box problem (the shipped calibration) and its plan at the
    scenario's horizon (7.89162), built once per test process: a second of
    planning that about ten modules read and none changes.
``two_box_runs``
    What ``beliefplan plan two-box`` prints, as text and JSON, compressed and
    expanded (four runs of the CLI in this process, one plan).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, settings

# ``tests/strategies.py`` is imported as the top-level module ``strategies``.
_TESTS = str(Path(__file__).resolve().parent)
if _TESTS not in sys.path:
    sys.path.insert(0, _TESTS)

_COMMON: dict[str, Any] = dict(
    deadline=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.register_profile("dev", max_examples=25, **_COMMON)
settings.register_profile("ci", max_examples=200, **_COMMON)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "dev"))


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--runslow", action="store_true", default=False, help="run tests marked slow")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--runslow") or "slow" in (config.getoption("-m") or ""):
        return
    skip = pytest.mark.skip(reason="slow: use --runslow (or -m slow) to run")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def two_box():
    """The default two-box problem, ``make_two_box()``: read it, never change it."""
    from domains.two_box import make_two_box

    return make_two_box()


@pytest.fixture(scope="session")
def two_box_plan(two_box):
    """``beliefplan.plan`` of :func:`two_box` at the scenario's horizon."""
    import beliefplan

    return beliefplan.plan(two_box, horizon=two_box.scenario.horizon)


@pytest.fixture(scope="session")
def two_box_runs():
    """``plan two-box`` as text and as JSON, compressed and expanded: four runs in this process.

    The four print one plan, so the planning step of ``plan`` (``cli._plan``) is
    memoized on its arguments for them: the plan is computed once, and each run
    builds the problem, compresses, prints and writes as it always does.
    """
    from cli_contract import assert_contract, run_main

    from beliefplan import cli as cli_module

    plans: dict[tuple, object] = {}
    planned = cli_module._plan

    def memo(args, problem):
        key = (args.domain, tuple(args.param or ()), args.horizon, args.prune, args.no_memo,
               args.hill_climb, args.no_bnb, args.time_budget, args.node_budget)
        if key not in plans:
            plans[key] = planned(args, problem)
        return plans[key]

    out = {}
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(cli_module, "_plan", memo)
        for name, extra in (("text", ()), ("text-expanded", ("--expand",)), ("compressed", ("--json",)),
                            ("expanded", ("--json", "--expand"))):
            proc = run_main("plan", "two-box", *extra)
            assert_contract(proc, ("plan", "two-box", *extra))
            assert proc.returncode == 0, proc.stderr
            out[name] = proc.stdout
    assert len(plans) == 1
    return out
