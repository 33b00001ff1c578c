"""Bad two-box input never hangs and never lies (issue 14).

Sizes are refused before anything is rendered, matched or calibrated, with the
field, the value and the limit (``FILE:LINE:`` from a scenario file); the
geometry is checked; a broken calibration cache is a miss that heals; and a
fuzz test writes scenario files with random, mostly invalid, values and runs
the command on them: in this process by default, and in a subprocess with a time
and a memory limit in the slow cases.
"""

from __future__ import annotations

import json
import math
import re
import resource
import time
from typing import Any

import numpy as np
import pytest
from cli_contract import PYTHON_NAMES, assert_contract, cli, run_main  # the CLI's contract, in one place
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import beliefplan
from beliefplan import InvalidProblem, ParseError
from domains.two_box import TwoBoxProblem, make_two_box
from domains.two_box import calibrate as calibrate_module
from domains.two_box import problem as problem_module
from domains.two_box.calibrate import cache_path, estimated_seconds
from domains.two_box.calibration import DEFAULT_CALIBRATION_PATH, Calibration
from domains.two_box.scenario import (
    LIMITS,
    MAX_DISPARITIES,
    MAX_GRID_POINTS,
    MAX_TEXELS,
    TwoBoxScenario,
    load_scenario,
)


@pytest.fixture
def no_work(monkeypatch):
    """Building fails loudly if it renders, matches or calibrates."""
    def refuse(*args, **kwargs):
        raise AssertionError("the scenario must be refused before any work")

    monkeypatch.setattr(problem_module, "first_view", refuse)
    monkeypatch.setattr(problem_module, "load_calibration", refuse)


# ------------------------------------------------------------------ 1. sizes
@pytest.mark.parametrize("params, needle", [
    ({"outcome_bins": 5000}, r"outcome_bins must be a whole number in \[1, 64\], got 5000"),
    ({"match_rows": 100000}, r"match_rows must be a whole number in \[1, 480\], got 100000"),
    ({"horizon": 50}, r"horizon must be a whole number in \[0, 6\], got 50"),
    ({"search_spacing": 0.007}, r"search_spacing=0.007 gives a search grid of 122,694 points .*"
                                r"the limit is 3,000 points \(a spacing of at least 0.0\d+ m"),
    ({"search_spacing": 5e-324}, r"search_spacing=5e-324 gives a search grid of inf points"),
    ({"texel": 1e-6}, r"texel=1e-06 gives 2,795,000 random texels around the left box; the limit "
                      r"is 4,096"),
    ({"disparity_min": 1, "disparity_max": 1000},
     r"the matcher's disparity range \[1, 1000\] has 1000 disparities; the limit is 256"),
    ({"disparity_min": 600, "disparity_max": 700},
     r"disparity_max must be < rig_image_width \(640\), got 700"),
    ({"rig_image_width": 100000}, r"rig_image_width must be a whole number in \[1, 4096\]"),
    ({"match_rows": 100, "rig_image_height": 50}, r"match_rows must be <= rig_image_height \(50\)"),
    ({"calibration_worlds": 10**6}, r"calibration_worlds must be a whole number in \[0, 256\]"),
    ({"start_x": 1e300}, r"start_x must be a finite number in \[-1000, 1000\], got 1e\+300"),
    ({"time_per_meter": 1e300}, r"time_per_meter must be a finite number in \(0, 1e\+06\]"),
    ({"texture_seed": 10**400}, r"texture_seed must be a whole number in \[0, 1e\+09\], got a "
                                r"number beyond 1e308"),
])
def test_sizes_are_refused_before_any_work(no_work, params, needle):
    t0 = time.perf_counter()
    with pytest.raises(InvalidProblem, match=f"^two-box: {needle}"):
        beliefplan.make("two-box", **params)
    assert time.perf_counter() - t0 < 1.0


def test_the_limits_are_admitted_up_to_the_limit():
    """The largest values the limits admit are accepted (and the documented defaults stay valid)."""
    s = load_scenario(outcome_bins=64, horizon=6, match_rows=480, calibration_worlds=256,
                      disparity_min=1, disparity_max=MAX_DISPARITIES, rig_image_width=4096)
    assert s.disparity_max - s.disparity_min + 1 == MAX_DISPARITIES
    nz, nx = load_scenario(search_spacing=0.046).grid_shape
    assert nz * nx <= MAX_GRID_POINTS < nz * nx * (0.046 / 0.045) ** 2
    box = 2 * ((s.left_box_x_max - s.left_box_x_min) + (s.left_box_z_max - s.left_box_z_min))
    assert load_scenario(texel=box / MAX_TEXELS * 1.0001).texel > 0
    assert set(LIMITS) == {f for f in TwoBoxScenario.__dataclass_fields__}
    assert load_scenario(search_z_max=1e-300).grid_shape == (1, 13)  # one row, however thin


def test_a_size_from_a_file_names_the_file_and_line(tmp_path, no_work):
    f = tmp_path / "big.toml"
    f.write_text("# too fine\n[search]\nx_min = -1.5\nspacing = 0.007\n\n[planning]\n"
                 "outcome_bins = 6\n")
    with pytest.raises(InvalidProblem, match=f"^{re.escape(str(f))}:4: two-box: search_spacing"):
        beliefplan.make("two-box", scenario=str(f))
    f.write_text("[planning]\noutcome_bins = 5000\n")
    with pytest.raises(InvalidProblem, match=r"big.toml:2: two-box: outcome_bins .* got 5000"):
        load_scenario(f)
    # a value given as an override is not the file's: no line
    f.write_text("[robot]\nwidth = 0.61\n")
    with pytest.raises(InvalidProblem, match=r"big.toml: two-box: outcome_bins"):
        load_scenario(f, outcome_bins=5000)
    f.write_text("match_rows = 100000\n")
    with pytest.raises(InvalidProblem, match=r"big.toml:1: two-box: match_rows"):
        load_scenario(f)


def test_a_calibration_too_long_for_a_plan_is_refused_before_any_look(monkeypatch):
    """A new scene with 256 worlds would calibrate for about half an hour: refused, with the way out."""
    def refuse(*args, **kwargs):
        raise AssertionError("no look may run")

    monkeypatch.setattr(calibrate_module, "calibrate", refuse)
    s = load_scenario(stripe_count=2.5, calibration_worlds=256)
    assert estimated_seconds(s, 53, 4, 256, processes=2) > 1800
    with pytest.raises(InvalidProblem, match=r"calibrating the second look at \d+ viewpoints .* "
                                             r"would take about \d+ min .* two-box-calibrate"):
        TwoBoxProblem.from_scenario(s)


# ------------------------------------------------------------------ 2. geometry
@pytest.mark.parametrize("params, needle", [
    ({"destination_x": -0.8, "destination_z": 3.0},
     r"the destination \(destination_x=-0.8, destination_z=3.0\) lies inside or across the left "
     r"box \[-1.3, -0.3025\] x \[2.83, 3.23\]"),
    ({"destination_x": 0.8, "destination_z": 2.9}, r"the destination .* inside or across the right "
                                                   r"box"),
    ({"destination_x": 0.0, "destination_z": 3.0},
     r"the path from the end of the passageway to the destination crosses the left box"),
    ({"start_x": -0.8, "start_z": 3.0}, r"the start \(start_x=-0.8, start_z=3.0\) lies inside"),
    ({"search_z_max": 2.9, "search_x_max": -0.5, "search_x_min": -1.0},
     r"the search area .* lies inside or across the left box"),
    ({"passage_x": -1.0}, r"the passageway .* lies inside or across the left box"),
    ({"passage_x": -1.4}, r"the robot \(robot_width=0.61\) does not fit the passageway at "
                          r"passage_x=-1.4: .* \(<= -1.605 or >= 1.605\)"),
    ({"passage_x": 1.5, "robot_width": 0.5}, r"the robot \(robot_width=0.5\) does not fit the "
                                             r"passageway"),
    ({"passage_z_min": 3.0}, r"the path from the gap to the passageway crosses the left box"),
    ({"passage_x": 2.0, "passage_z_min": 2.0, "passage_z_max": 2.5, "destination_x": 0.8,
      "destination_z": 3.5},
     r"the path from the end of the passageway to the destination crosses the right box"),
    ({"right_box_z_min": 1.9}, r"the search area .* lies inside or across the right box"),
])
def test_impossible_geometry_is_refused(no_work, params, needle):
    with pytest.raises(InvalidProblem, match=f"two-box: {needle}"):
        beliefplan.make("two-box", **params)


def test_geometry_that_only_touches_a_box_is_accepted():
    """Paths along a box's side and points on the robot-width margin are fine."""
    s = load_scenario()
    assert load_scenario(passage_x=s.left_box_x_min - s.robot_width / 2).passage_x < -1.6
    assert load_scenario(destination_x=-0.8, destination_z=s.left_box_z_max + 0.5).destination_z
    assert load_scenario(search_z_max=2.8).search_z_max == 2.8


# ------------------------------------------------------------------ 3. named errors
def test_texture_seed_minus_one_names_the_field(no_work):
    with pytest.raises(InvalidProblem, match=r"two-box: texture_seed must be a whole number in "
                                             r"\[0, 1e\+09\], got -1"):
        beliefplan.make("two-box", texture_seed=-1)
    for seed in ("render_seed", "calibration_seed"):
        with pytest.raises(InvalidProblem, match=f"two-box: {seed} must be a whole number"):
            load_scenario(**{seed: -1})


def test_a_non_utf8_scenario_is_a_parse_error_naming_file_and_line(tmp_path):
    f = tmp_path / "latin1.toml"
    f.write_bytes("# Sc\u00e9nario\n[robot]\nwidth = 0.6\n".encode("latin-1"))
    with pytest.raises(ParseError, match=f"^{re.escape(str(f))}:1: not UTF-8 text"):
        load_scenario(f)
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * (2 << 20))
    with pytest.raises(ParseError, match="larger than 1,048,576 bytes"):
        load_scenario(big)
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot]\nwidth = 0.6\nheight = \n")
    with pytest.raises(ParseError, match=r"bad.toml:3: invalid TOML"):
        load_scenario(bad)
    bad.write_text("[robot]\nwidth = 0.6\n\n[rig]\nfocal = 600\n")
    with pytest.raises(ParseError, match=r"bad.toml:5: unknown scenario key 'rig_focal'"):
        load_scenario(bad)
    with pytest.raises(ParseError, match="cannot read scenario file"):
        load_scenario(tmp_path)  # a folder


# ------------------------------------------------------------------ 4. the cache heals
_ROW = dict(search_spacing=0.125, search_x_min=-1.0, search_x_max=0.0, search_z_min=0.25,
            search_z_max=0.25)


@pytest.fixture(scope="module")
def row_problem():
    """One row of the 0.125 grid: seven viewpoints, one that the shipped file does not cover."""
    s = load_scenario(**_ROW)
    return TwoBoxProblem.from_scenario(s, calibration=False)


@pytest.mark.parametrize("content", [
    pytest.param(b"", id="empty"),
    pytest.param(b'{"version": 1, "fingerprint": "bd', id="truncated"),
    pytest.param(b"garbage\n", id="garbage"),
    pytest.param(b"\xff\xfe\x00{", id="not-utf8"),
    pytest.param(b"[" * 100_000, id="nested"),
    pytest.param(b'{"version": 1}', id="incomplete"),
    pytest.param(b'{"version": 1, "labels": [[], []], "points": [], "counts": [[], []], '
                 b'"spacing": 1e999, "worlds_per_combination": 16, "seed": 0, '
                 b'"fingerprint": "x"}', id="infinite-spacing"),
    pytest.param(b"[]", id="a-list"),
])
def test_a_broken_cache_file_is_a_miss_recomputed_and_replaced(row_problem, tmp_path, monkeypatch,
                                                               capsys, quick_calibrate, content):
    monkeypatch.setenv("BELIEFPLAN_CACHE", str(tmp_path))
    s = row_problem.scenario
    path = cache_path(s, row_problem.viewpoints, s.calibration_worlds, s.calibration_seed)
    path.parent.mkdir(parents=True)
    path.write_bytes(content)
    p = TwoBoxProblem.from_scenario(s, view=row_problem.view, progress=lambda d, n: None)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(path) in err[0] and "ignoring the calibration cache" in err[0], err
    assert not PYTHON_NAMES.search(err[0]), err
    assert quick_calibrate, "the calibration was computed again"
    assert p.calibration.covers(p.viewpoints.points)
    healed = Calibration.load(path)  # replaced by a whole file
    assert np.array_equal(healed.counts[0], p.calibration.counts[0])
    assert not [f for f in path.parent.iterdir() if f != path], "no temporary file left"
    # healed: the next build reads it, silently, and computes nothing
    quick_calibrate.clear()
    again = TwoBoxProblem.from_scenario(s, view=row_problem.view)
    assert capsys.readouterr().err == "" and not quick_calibrate
    assert np.array_equal(again.calibration.counts[1], p.calibration.counts[1])


def test_a_cache_file_of_another_calibration_is_a_miss(row_problem, tmp_path, monkeypatch, capsys,
                                                       quick_calibrate):
    monkeypatch.setenv("BELIEFPLAN_CACHE", str(tmp_path))
    s = row_problem.scenario
    path = cache_path(s, row_problem.viewpoints, s.calibration_worlds, s.calibration_seed)
    path.parent.mkdir(parents=True)
    other = json.loads(DEFAULT_CALIBRATION_PATH.read_text())
    other["seed"] = 7
    path.write_text(json.dumps(other))
    TwoBoxProblem.from_scenario(s, view=row_problem.view, progress=lambda d, n: None)
    err = capsys.readouterr().err
    assert "another scenario's calibration" in err and err.count("\n") == 1
    assert Calibration.load(path).seed == 0


def test_the_shipped_calibration_comes_before_a_broken_cache(tmp_path, monkeypatch, capsys):
    """The default scenario never reads the cache: a bad file there cannot block the main job."""
    monkeypatch.setenv("BELIEFPLAN_CACHE", str(tmp_path))
    ideal = make_two_box(calibration_worlds=0)
    s = load_scenario()
    path = cache_path(s, ideal.viewpoints, s.calibration_worlds, s.calibration_seed)
    path.parent.mkdir(parents=True)
    path.write_bytes(b"\xff garbage")
    p = TwoBoxProblem.from_scenario(s, view=ideal.view,
                                    progress=lambda d, n: pytest.fail("calibrated"))
    assert capsys.readouterr().err == ""
    assert p.calibration.fingerprint == Calibration.load(DEFAULT_CALIBRATION_PATH).fingerprint
    assert path.read_bytes() == b"\xff garbage"  # not even read
    plan = beliefplan.plan(p, horizon=s.horizon)
    # the default plan over every accepted cluster with 24 bins, the exact gap and the decision
    # cuts (7.8965700306123425 without the cuts; the paper's Fig. 12, 7.8409822956194954, with
    # max_hypotheses=2, outcome_bins=6, exact_gap=0, decision_cuts=0: test_two_box.py)
    assert math.isclose(plan.expected_cost, 7.89162448660547, rel_tol=1e-12)
    assert plan.notes == ()


def test_a_cache_that_cannot_be_written_is_one_warning(row_problem, tmp_path, monkeypatch, capsys,
                                                       quick_calibrate):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("BELIEFPLAN_CACHE", str(blocker))
    s = row_problem.scenario
    p = TwoBoxProblem.from_scenario(s, view=row_problem.view, progress=lambda d, n: None)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "could not cache the calibration" in err[0], err
    assert p.calibration.covers(p.viewpoints.points)


# ------------------------------------------------------------------ 5. progress
def test_a_calibrating_plan_shows_progress_on_stderr(tmp_path, monkeypatch, capsys, quick_calibrate):
    """The CLI's progress lines, the cache and the quiet ``--json``, with the look stood in for.

    The same on the real matcher (about 4 s a look): the slow twin below.
    """
    _calibrating_plan_shows_progress(tmp_path, monkeypatch, capsys, "--horizon=1")
    assert [len(c) for c in quick_calibrate] == [1, 1]  # the plan, then the --json plan in a new cache


@pytest.mark.slow
def test_a_calibrating_plan_shows_progress_on_stderr_on_the_real_matcher(tmp_path, monkeypatch, capsys):
    _calibrating_plan_shows_progress(tmp_path, monkeypatch, capsys)


def _calibrating_plan_shows_progress(tmp_path, monkeypatch, capsys, *extra: str) -> None:
    from beliefplan.cli import main

    monkeypatch.setenv("BELIEFPLAN_CACHE", str(tmp_path / "shown"))
    args = ["plan", "two-box", *extra] + [f"--param={k}={v}" for k, v in _ROW.items()]
    assert main(args) == 0
    err = capsys.readouterr().err
    assert re.search(r"calibrating the second look on the real matcher: 1/1 viewpoints", err), err
    assert main(args) == 0  # cached: nothing to report
    assert capsys.readouterr().err == ""
    # with --json the output is for programs: no progress lines (beliefplan.progress.quiet)
    monkeypatch.setenv("BELIEFPLAN_CACHE", str(tmp_path / "quiet"))
    assert main(args + ["--json"]) == 0
    assert capsys.readouterr().err == ""


# ------------------------------------------------------------------ 7. the fuzz test
_FIELDS = sorted(LIMITS)
_DEFAULTS = {f: getattr(TwoBoxScenario(), f) for f in _FIELDS}


def _toml(value) -> str:
    """``value`` as a TOML value (floats may be inf and nan, as TOML allows)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else "inf" if value == math.inf else \
            "-inf" if value == -math.inf else repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + "}"
    return str(value)


def _near(default):
    """A value around the default: often valid, sometimes just past a limit."""
    if isinstance(default, int):
        return st.integers(min_value=-3, max_value=max(3 * default, 8))
    return st.floats(min_value=-abs(default) * 3 - 1, max_value=abs(default) * 3 + 1,
                     allow_nan=False)


#: Values around the size limits (grid points, bins, band, disparities, texels).
_SIZES = {
    "search_spacing": st.sampled_from([0.007, 0.03, 0.046, 0.1, 0.125, 0.5, 1.0]),
    "outcome_bins": st.integers(1, 80),
    "horizon": st.integers(0, 8),
    "match_rows": st.sampled_from([1, 2, 24, 100, 480, 481, 100000]),
    "disparity_min": st.integers(1, 60),
    "disparity_max": st.sampled_from([60, 90, 120, 256, 257, 639, 640]),
    "texel": st.sampled_from([1e-6, 0.0006, 0.001, 0.03, 1.0]),
    "rig_image_width": st.sampled_from([1, 200, 640, 4096, 4097]),
    "rig_image_height": st.sampled_from([1, 24, 480, 4096, 4097]),
}
_EXTREME = st.sampled_from([0, -1, 1, 2**31, 2**63 - 1, -(2**63), 0.0, -0.0, 1e-300, 5e-324,
                            1e300, -1e300, math.inf, -math.inf, math.nan, 1e-9, 0.5, 1e6])
_WRONG_TYPE = st.one_of(st.text(max_size=8), st.booleans(), st.lists(st.integers(), max_size=3),
                        st.just({"x": 1}), st.just("1979-05-27"))


@st.composite
def scenario_files(draw):
    """A scenario TOML text (bytes): a few fields with random values, mostly invalid ones.

    ``calibration_worlds`` is 0 unless it is drawn invalid, so that a valid
    scenario plans at once with the ideal sensor instead of calibrating for minutes.
    """
    names = draw(st.lists(st.sampled_from(_FIELDS), min_size=1, max_size=4, unique=True))
    values = {}
    for name in names:
        kind = draw(st.sampled_from(["near"] * 5 + ["size"] * 2 + ["extreme"] * 2 + ["type"]))
        strategy = {"near": _near(_DEFAULTS[name]), "extreme": _EXTREME, "type": _WRONG_TYPE,
                    "size": _SIZES.get(name, _near(_DEFAULTS[name]))}[kind]
        values[name] = draw(strategy)
    worlds = values.get("calibration_worlds")
    if isinstance(worlds, int) and not isinstance(worlds, bool) and 0 <= worlds <= 256:
        values["calibration_worlds"] = 0
    values.setdefault("calibration_worlds", 0)
    text = "".join(f"{k} = {_toml(v)}\n" for k, v in values.items())
    damage = draw(st.sampled_from(["none"] * 12 + ["junk", "latin-1", "unknown"]))
    if damage == "junk":
        text += draw(st.sampled_from(["[robot\n", "x = \n", "= 1\n", "[[a]]\nb = 1\n",
                                      "[a.b.c]\nd = 1\n"]))
    elif damage == "unknown":
        text += "no_such_field = 1\n"
    data = text.encode("utf-8")
    if damage == "latin-1":
        data = "# \u00e9t\u00e9\n".encode("latin-1") + data
    return data


def _cpu_seconds() -> float:
    """CPU seconds of this process and of its finished children."""
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + kids.ru_utime + kids.ru_stime


def _run_fuzz(data: bytes, tmp_path, monkeypatch, run=cli) -> None:
    """``plan two-box`` on the scenario ``data``: the CLI's contract, refusals within 10 s of CPU,
    no noise.

    ``run`` is :func:`cli_contract.cli` (a subprocess) or :func:`cli_contract.run_main`.
    """
    f = tmp_path / "fuzz.toml"
    f.write_bytes(data)
    monkeypatch.setenv("BELIEFPLAN_CACHE", str(tmp_path / "cache"))
    args = ("plan", "two-box", "--scenario", str(f), "--json", "--time-budget", "5")
    t0 = _cpu_seconds()
    proc = run(*args)
    seconds = _cpu_seconds() - t0  # CPU, ours and the child's: wall time is the machine's load
    assert_contract(proc, args)
    where = f"scenario {data!r}"
    if proc.returncode == 2:
        assert proc.stderr.startswith("beliefplan: error: "), f"{where}: {proc.stderr!r}"
        assert seconds < 10, f"{where}: refused after {seconds:.1f} s of CPU"
    else:  # calibration_worlds = 0: nothing to calibrate, so nothing to report
        assert proc.stderr == "", f"{where}: {proc.stderr!r}"
        assert json.loads(proc.stdout)["problem"] == "two-box"


_FUZZ: dict[str, Any] = dict(deadline=None, derandomize=True, database=None,
             suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


@settings(max_examples=4, **_FUZZ)
@given(data=scenario_files())
def test_fuzz_scenario_files(tmp_path, monkeypatch, data):
    """4 random scenario files through ``main`` in this process (a refusal takes 10 ms, a plan 1 s)."""
    _run_fuzz(data, tmp_path, monkeypatch, run=run_main)


@pytest.mark.slow
@settings(max_examples=120, **_FUZZ)
@given(data=scenario_files())
def test_fuzz_scenario_files_more(tmp_path, monkeypatch, data):
    """120 more, each in a subprocess with a time and a memory limit (a few minutes)."""
    _run_fuzz(data, tmp_path, monkeypatch)
