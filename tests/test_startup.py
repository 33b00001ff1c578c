"""Start-up: what ``import beliefplan`` and the first commands import, and the ``.POMDP`` suffix.

Each check runs a fresh interpreter and reads its :data:`sys.modules`, so that
what other tests imported does not hide an eager import (the light commands run
one after the other in one interpreter, each checked for what it adds).  No
timing is asserted here (see ``benchmarks/bench_startup.py`` for the figures).
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from importlib.metadata import EntryPoint
from pathlib import Path

import numpy as np
import pytest
from cli_contract import run_main

import beliefplan
from beliefplan import InvalidProblem, cli
from beliefplan.beliefs import chi2_gate, discretize_fused_mean, discretize_normal
from beliefplan.registry import DomainSpec, _describe_from_source

#: Modules that the core and its light commands must not import (the sweep extra among them).
HEAVY = ("cv2", "matplotlib", "skimage", "scipy.stats", "dask", "distributed", "pyarrow", "sklearn")
#: The domains that import them (or the stereo package).
HEAVY_DOMAINS = ("domains.two_box.problem", "domains.corridor", "domains.light_dark", "sensors.stereo")

TIGER = Path(__file__).resolve().parents[1] / "domains" / "data" / "tiger.95.pomdp"

_MARK = "@@modules@@"

# Runs the CLI as ``python -m beliefplan.cli ARGS`` does, once for each ARGS in order, and
# prints, for each, its exit code, its output and the watched modules that it imported (those
# not already imported by the runs before it: a module an earlier run imported fails that run).
_RUN_CLI = f"""
import io, json, runpy, sys, warnings
warnings.filterwarnings("ignore", category=RuntimeWarning, module="runpy")  # runs 2, 3, ...
watched = json.loads(sys.argv[1])
results = []
for argv in json.loads(sys.argv[2]):
    before = {{m for m in watched if m in sys.modules}}
    sys.argv = ["beliefplan", *argv]
    out = io.StringIO()
    real = sys.stdout, sys.stderr
    sys.stdout = sys.stderr = out
    try:
        runpy.run_module("beliefplan.cli", run_name="__main__", alter_sys=True)
        code = 0
    except SystemExit as exc:
        code = exc.code
    finally:
        sys.stdout, sys.stderr = real
    results.append({{"code": code, "out": out.getvalue(),
                    "loaded": [m for m in watched if m in sys.modules and m not in before]}})
print("{_MARK}" + json.dumps(results))
"""


def _run_cli(*argvs: tuple[str, ...], watched: tuple[str, ...] = HEAVY + HEAVY_DOMAINS
             ) -> list[tuple[int, list[str], str]]:
    """Each command line of ``argvs`` in turn in one fresh interpreter: (exit code, modules, output)."""
    proc = subprocess.run(
        [sys.executable, "-c", _RUN_CLI, json.dumps(list(watched)), json.dumps([list(a) for a in argvs])],
        capture_output=True, text=True, timeout=60, check=False,
    )
    out, mark, report = proc.stdout.rpartition(_MARK)
    assert mark, f"no report from the child: stdout {proc.stdout!r}, stderr {proc.stderr!r}"
    assert proc.stderr == "", proc.stderr
    return [(r["code"], r["loaded"], r["out"]) for r in json.loads(report)]


def test_import_beliefplan_loads_no_heavy_module() -> None:
    watched = (*HEAVY, "networkx", "filterpy")
    code = f"import sys, beliefplan; print([m for m in {watched!r} if m in sys.modules])"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                          check=True)
    assert proc.stdout.strip() == "[]"


SUFFIXES = (".POMDP", ".pomdp", ".Pomdp")


@pytest.fixture(scope="module")
def light_runs(tmp_path_factory) -> dict[str, tuple[int, list[str], str]]:
    """The light commands, one after the other in one fresh interpreter (one start-up, not seven)."""
    folder = tmp_path_factory.mktemp("startup")
    argvs = {"domains": ("domains",), "plan tiger": ("plan", "tiger", "--horizon", "2"),
             "--help": ("--help",)}
    for suffix in SUFFIXES:
        path = folder / f"tiger95{suffix}"
        shutil.copyfile(TIGER, path)
        argvs[suffix] = ("plan", str(path), "--horizon", "2", "--json")
    return dict(zip(argvs, _run_cli(*argvs.values())))


def test_domains_imports_no_domain(light_runs) -> None:
    code, loaded, out = light_runs["domains"]
    assert code == 0 and loaded == []
    names = [line.split()[0] for line in out.strip().splitlines()]
    assert {"tiger", "two-box", "light-dark", "pomdp-file"} <= set(names)


def test_plan_tiger_loads_no_heavy_module(light_runs) -> None:
    code, loaded, out = light_runs["plan tiger"]
    assert code == 0 and loaded == [], out
    assert "nodes expanded" in out


@pytest.mark.parametrize("suffix", SUFFIXES)
def test_plan_pomdp_file_in_any_case_loads_no_heavy_module(light_runs, suffix: str) -> None:
    code, loaded, out = light_runs[suffix]
    assert code == 0 and loaded == [], out
    assert json.loads(out.splitlines()[0])["first_action"] == "listen"


def test_help_lists_the_plug_ins_without_importing_them(light_runs) -> None:
    code, loaded, out = light_runs["--help"]
    assert code == 0 and loaded == []
    assert "stereo-match" in out and "two-box-calibrate" in out


@pytest.mark.parametrize(
    ("command", "option"), [("stereo-match", "--disparity-range"), ("two-box-calibrate", "--worlds")]
)
def test_plug_in_commands_still_work(command: str, option: str) -> None:
    proc = run_main(command, "--help")  # (in this process: what is imported is not the question)
    assert proc.returncode == 0
    assert f"usage: beliefplan {command}" in proc.stdout and option in proc.stdout


def test_plug_in_command_parses_its_own_arguments(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["two-box-calibrate", "--worlds", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--worlds" in err and "'0'" in err


def test_upper_case_pomdp_file_plans_as_the_lower_case_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    results = []
    for name in ("tiger.95.POMDP", "tiger.95.pomdp"):
        shutil.copyfile(TIGER, tmp_path / name)
        assert cli.main(["plan", str(tmp_path / name), "--horizon", "3", "--json"]) == 0
        results.append(json.loads(capsys.readouterr().out))
    assert results[0]["expected_cost"] == results[1]["expected_cost"]
    assert cli.main(["plan", str(tmp_path / "missing.POMDP")]) == 2
    assert "'" + str(tmp_path / "missing.POMDP") + "'" in capsys.readouterr().err


def _broken(name: str) -> EntryPoint:
    return EntryPoint(name=name, value="no_such_module_for_beliefplan_tests:add_command",
                      group=cli.COMMAND_GROUP)


def test_broken_command_plug_in_is_named_and_spares_the_others(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(cli, "_command_entry_points", lambda: [_broken("broken-cmd")])
    assert cli.main(["broken-cmd", "--help"]) == 2
    err = capsys.readouterr().err
    assert "'broken-cmd'" in err and "no_such_module_for_beliefplan_tests" in err
    assert cli.main(["domains"]) == 0


def test_entry_point_domain_is_imported_by_make_only() -> None:
    spec = DomainSpec("broken-domain", description="never loads", entry_point=_broken("broken-domain"))
    assert not spec.loaded and spec.description == "never loads"
    with pytest.raises(InvalidProblem, match="'broken-domain'"):
        spec.factory  # noqa: B018 - the property imports
    assert beliefplan.registry()["tiger"].parameters()["accuracy"] == 0.85
    assert beliefplan.registry()["tiger"].loaded


def test_description_is_read_from_the_source() -> None:
    from domains.tiger import make_tiger

    first = (make_tiger.__doc__ or "").strip().splitlines()[0]
    assert _describe_from_source("domains.tiger", "make_tiger") == first
    assert _describe_from_source("domains.tiger", "no_such_factory") is None
    assert _describe_from_source("no_such_module_for_beliefplan_tests", "f") is None


# ---------------------------------------- the scipy.special forms equal scipy.stats
def test_chi2_gate_equals_scipy_stats() -> None:
    from scipy import stats

    for confidence in (1e-9, 0.01, 0.5, 0.9, 0.95, 0.99, 0.999, 1 - 1e-9):
        for dof in (1, 2, 3, 4, 6, 10, 0.5):
            want = float(stats.chi2.ppf(confidence, dof))
            assert chi2_gate(confidence, dof) == pytest.approx(want, rel=1e-15, abs=0.0)
    for bad in (0, -1, float("nan")):
        with pytest.raises(ValueError, match="dof"):
            chi2_gate(0.95, bad)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 7, 16, 33])
def test_discretize_normal_equals_scipy_stats(n: int) -> None:
    from scipy import stats

    probs, reps = discretize_normal(0.3, 1.7, n)
    edges = stats.norm.ppf(np.linspace(0.0, 1.0, n + 1))
    pdf = stats.norm.pdf(edges)
    want = 0.3 + 1.7 * (pdf[:-1] - pdf[1:]) * n if n > 1 else np.array([0.3])
    np.testing.assert_allclose(probs, np.full(n, 1.0 / n), rtol=0, atol=0)
    np.testing.assert_allclose(reps, want, rtol=0, atol=1e-15 * 4)


@pytest.mark.parametrize("n", [1, 2, 5, 8])
def test_discretize_fused_mean_equals_scipy_stats(n: int) -> None:
    from scipy import stats

    from beliefplan.beliefs import bivariate_normal_cdf

    mean, prior, post, t = 0.2, 1.0, np.array([0.2, 0.5, 0.9]), 0.5
    probs, reps, edges = discretize_fused_mean(mean, prior, post, n, threshold=t)
    # the same construction, written with scipy.stats' quantiles
    spread = np.sqrt(prior**2 - post**2)
    e = stats.norm.ppf(np.linspace(0.0, 1.0, n + 1))
    q = np.clip(np.diff(bivariate_normal_cdf(e, (t - mean) / prior, (spread / prior)[:, None]), axis=-1) * n,
                0.0, 1.0)
    tiny = np.finfo(float).tiny
    z = np.where(q < 0.5, stats.norm.isf(np.clip(q, tiny, 1.0)), stats.norm.ppf(np.clip(1.0 - q, tiny, 1.0)))
    np.testing.assert_allclose(reps, t + post[:, None] * z, rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(edges, mean + spread[:, None] * e[1:-1], rtol=1e-15, atol=1e-15)
    assert np.array_equal(probs, np.full(n, 1.0 / n))
    # and the representatives keep P(X >= t) a martingale
    keep = (probs * stats.norm.sf((t - reps) / post[:, None])).sum(axis=-1)
    np.testing.assert_allclose(keep, stats.norm.sf((t - mean) / prior), rtol=0, atol=1e-12)


def test_beliefs_scipy_stats_is_deferred_not_lost() -> None:
    from scipy import stats

    from beliefplan.beliefs import gaussian

    assert gaussian.stats.norm is stats.norm
    assert beliefplan.GaussianBelief([0.0], [[1.0]]).pdf([0.0]) == pytest.approx(stats.norm.pdf(0.0))
