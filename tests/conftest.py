"""Shared pytest configuration: Hypothesis profiles and the ``slow`` marker.

Profiles
--------
``dev`` (the default)
    About 50 examples per property, no deadline: quick enough for every run.
``ci``
    Four times as many examples; select it with ``HYPOTHESIS_PROFILE=ci``.

Tests marked ``@pytest.mark.slow`` are skipped unless ``--runslow`` is given
or the ``-m`` expression mentions ``slow``.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

# ``tests/strategies.py`` is imported as the top-level module ``strategies``.
_TESTS = str(Path(__file__).resolve().parent)
if _TESTS not in sys.path:
    sys.path.insert(0, _TESTS)

_COMMON = dict(
    deadline=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.register_profile("dev", max_examples=50, **_COMMON)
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
