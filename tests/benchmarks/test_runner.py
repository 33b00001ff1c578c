"""The benchmark runner: a tiny run writes JSON, Markdown and plots; argument errors exit 2."""

from __future__ import annotations

import gc
import json
import subprocess
import sys

import pytest

from benchmarks import runner
from benchmarks.fitting import fit_exponential, fit_power
from benchmarks.profiles import PROFILES
from benchmarks.suite_peers import reference_values
from benchmarks.timing import measure, paired_ratio


@pytest.fixture
def frozen_gc():
    """The runner calls ``gc.collect()`` before every timed call; inside the whole test session
    each of those walks every object the earlier tests left alive (about half of this file's CPU).
    ``gc.freeze()`` sets those aside for the test, so that a collection sees only the run's own."""
    gc.collect()
    gc.freeze()
    yield
    gc.unfreeze()


def test_tiny_run_writes_json_markdown_and_plots(tmp_path, frozen_gc) -> None:
    code = runner.main(["--suite", "tiny", "--only", "core,variants,scaling", "--out", str(tmp_path),
                        "--quiet"])
    assert code == 0
    report = json.loads((tmp_path / "results.json").read_text())
    assert report["profile"] == "tiny"
    assert {"cpu", "cores_logical", "python", "packages"} <= set(report["machine"])
    names = [s["name"] for s in report["suites"]]
    assert names == ["core", "variants", "scaling"]
    assert all(not s.get("skipped") for s in report["suites"]), report["suites"]
    md = (tmp_path / "results.md").read_text()
    assert "| h |" in md and "Machine:" in md
    assert list((tmp_path / "plots").glob("*.png"))


def test_measure_interleaves_and_reports_spread(frozen_gc) -> None:
    calls: list[str] = []
    t = measure({"a": lambda: calls.append("a"), "b": lambda: calls.append("b")}, repeats=3, memory=False)
    assert calls[2:8] == ["a", "b"] * 3  # after the warm-up: A B A B A B
    assert len(t["a"].samples) == 3 and t["a"].spread[0] <= t["a"].median <= t["a"].spread[1]
    r, lo, hi = paired_ratio(t["a"], t["b"])
    assert lo <= r <= hi


def test_fits() -> None:
    xs = [1, 2, 4, 8]
    assert fit_power(xs, [3 * x**2 for x in xs])["exponent"] == pytest.approx(2.0)
    assert fit_exponential(xs, [2.0**x for x in xs])["growth"] == pytest.approx(2.0)


def test_independent_tiger_reference() -> None:
    v = reference_values(400)
    assert v[1] == pytest.approx(-1.0) and v[2] == pytest.approx(-1.95)
    assert v[3] == pytest.approx(2.3098)
    assert v[400] == pytest.approx(19.371, abs=1e-3)  # the literature's infinite-horizon value


@pytest.mark.parametrize("args, in_process", [
    pytest.param(["--suite", "huge"], True, id="suite"),
    pytest.param(["--only", "nope"], True, id="only"),
    pytest.param(["--bogus"], False, id="bogus-python-m"),  # the real command, once
])
def test_argument_errors_exit_2_with_one_line(args: list[str], in_process: bool, capsys) -> None:
    if in_process:
        from benchmarks.runner import main

        with pytest.raises(SystemExit) as exc:
            main(args)
        returncode, stderr = exc.value.code, capsys.readouterr().err
    else:
        proc = subprocess.run([sys.executable, "-m", "benchmarks", *args], capture_output=True, text=True,
                              timeout=60)
        returncode, stderr = proc.returncode, proc.stderr
    assert returncode == 2
    assert len(stderr.strip().splitlines()) == 1, stderr
    assert "Traceback" not in stderr


def test_peers_skip_cleanly_without_pomdp_py(tmp_path, monkeypatch) -> None:
    import builtins

    real_import = builtins.__import__

    def fake(name, *a, **k):
        if name == "pomdp_py" or name.startswith("pomdp_py."):
            raise ImportError("No module named 'pomdp_py'")
        return real_import(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", fake)
    rep = runner.run_suites(["peers"], PROFILES["tiny"], tmp_path)
    assert "pomdp-py is not installed" in rep["suites"][0]["skipped"]
    assert "Skipped" in (tmp_path / "results.md").read_text()
