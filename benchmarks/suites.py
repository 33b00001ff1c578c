"""The suite registry and the context a suite runs in.

A suite is a module ``benchmarks.suite_<name>`` (or ``benchmarks.bench_core``
for ``core``) with ``NAME``, ``TITLE`` and ``run(ctx) -> dict``; the dict holds
``tables`` (title, columns, rows, note), ``plots`` (line-plot specs),
``notes`` and free-form ``data`` (see :mod:`benchmarks.report` for how they are
written).  Suites never assert anything about speed.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType

from benchmarks.profiles import Profile

__all__ = ["SUITES", "Context", "load_suite"]

#: Suite name -> module.
SUITES: dict[str, str] = {
    "core": "benchmarks.bench_core",
    "peers": "benchmarks.suite_peers",
    "variants": "benchmarks.suite_variants",
    "baselines": "benchmarks.suite_baselines",
    "scaling": "benchmarks.suite_scaling",
    "dp": "benchmarks.suite_dp",
    "pomdp-standard": "benchmarks.suite_pomdp_standard",
    "sparse": "benchmarks.bench_sparse",
    "decomposition": "benchmarks.suite_decomposition",
}


@dataclass
class Context:
    """What a suite receives: the profile, the output directory and a progress logger."""

    profile: Profile
    out: Path
    log: Callable[[str], None] = field(default=lambda msg: None)
    seed: int = 20240601


def load_suite(name: str) -> ModuleType:
    """Import the module of the registered suite ``name`` (a ``KeyError`` if there is none)."""
    return importlib.import_module(SUITES[name])
