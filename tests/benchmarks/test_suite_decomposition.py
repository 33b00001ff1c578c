"""The decomposition suite under the tiny profile: every table, the plots, the exactness it reports."""

from __future__ import annotations

import pytest

from benchmarks.profiles import PROFILES
from benchmarks.suite_decomposition import Settings, run
from benchmarks.suites import SUITES, Context

#: The cheapest run that still fills every table.
SMALLEST = Settings(sizes=(20,), instances=1, worlds=2, exact_seeds=1, exact_gaps=(1,), scale_instances=0,
                    scale_worlds=0, mono_budget=1.0, mono_gaps=(1,))


def test_the_smallest_run_reports_every_table(tmp_path):
    assert SUITES["decomposition"] == "benchmarks.suite_decomposition"
    _check(run(Context(profile=PROFILES["tiny"], out=tmp_path), SMALLEST))


@pytest.mark.slow
def test_the_tiny_suite_reports_every_table(tmp_path):
    _check(run(Context(profile=PROFILES["tiny"], out=tmp_path)))


def _check(res):
    titles = [t["title"] for t in res["tables"]]
    assert titles[0].startswith("Exactness") and titles[1].startswith("Quality")
    assert any(t.startswith("Where the monolithic planner stops") for t in titles)
    exact = res["data"]["exactness"]
    assert exact and all(d["inside"] for d in exact)
    series = [d for d in exact if d["layout"] == "series"]
    assert all(abs(d["difference"]) <= 1e-9 * max(1.0, d["monolithic"]) for d in series)
    assert {p["id"] for p in res["plots"]} == {"relative-series", "relative-parallel", "relative-delaunay"}
    for q in res["data"]["quality"]:
        assert q["hindsight"]["mean"] <= q["decomposed"]["mean"] + 1e-9
