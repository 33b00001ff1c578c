"""Bad input never hangs and never lies (issue 14): strict JSON, one line in our words, exit 2.

The fuzz tests run the command, through ``main`` in this process by default
(a fixed set of examples) and in a subprocess with a time and a memory limit in
the slow cases: every run must exit 0 or 2, print at most one line on stderr
when it fails, and never a traceback or the name of a Python exception.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from cli_contract import PYTHON_NAMES, ROOT, TIGER_FILE, assert_contract, cli, run_main, strict_json
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beliefplan.cli import main


@pytest.mark.parametrize("args", [
    ("simulate", "tiger", "--episodes", "1", "--seed", "1", "--json"),
    ("simulate", "tiger-reset", "--horizon", "1000", "--time-budget", "0.01",
     "--episodes", "3", "--seed", "1", "--json"),
    ("plan", "tiger-reset", "--horizon", "1000", "--time-budget", "0.05", "--json"),
    ("plan", "tiger", "--horizon", "3", "--node-budget", "2", "--json"),
    ("plan", "corridor", "--json"),
    ("plan", str(TIGER_FILE), "--horizon", "3", "--json"),
])
def test_every_json_output_is_strict_json(capsys, args):
    assert main(list(args)) == 0
    out = strict_json(capsys.readouterr().out)
    assert isinstance(out, dict)


def test_non_finite_numbers_follow_the_documented_convention(capsys):
    assert main(["simulate", "tiger", "--episodes", "1", "--seed", "1", "--json"]) == 0
    out = strict_json(capsys.readouterr().out)
    assert out["stderr"] == "inf" and out["ci95"] == ["-inf", "inf"]


@pytest.mark.parametrize("args, says", [
    (("plan", "tiger", "--horizon", "100000000000"), "horizon must be at most 10000"),
    (("plan", "tiger", "--param", "accuracy=high"), "accuracy must be a finite number in [0, 1], got 'high'"),
    (("plan", "tiger", "--param", "accuracy=[1,2]"), "accuracy must be a finite number"),
    (("plan", "tiger", "--param", "accuracy=null"), "accuracy must be a finite number"),
    (("plan", "tiger-reset", "--param", "tiger_reward=abc"), "tiger_reward must be a finite number"),
    (("plan", "tiger", "--plot", "x.docx"), "unknown picture format 'docx'"),
    (("plan", "no-such-domain"), "unknown domain 'no-such-domain'"),
    (("plan", "tiger", "--param", "nonsense"), "--param expects key=value"),
    (("simulate", "tiger", "--episodes", "0", "--seed", "1"), "expected a whole number >= 1, got '0'"),
])
def test_bad_arguments_give_one_line_in_our_words(capsys, args, says):
    assert main(list(args)) == 2
    out, err = capsys.readouterr()
    assert err.count("\n") == 1 and says in err, err
    assert not PYTHON_NAMES.search(err), err


def test_a_folder_named_like_a_pomdp_file_is_named_as_a_folder(capsys, tmp_path):
    folder = tmp_path / "model.pomdp"
    folder.mkdir()
    assert main(["plan", str(folder)]) == 2
    assert "is a folder, not a .pomdp file" in capsys.readouterr().err


def test_an_unexpected_exception_is_reported_without_its_class_name():
    from beliefplan.cli import error_message

    assert "ZeroDivisionError" not in error_message(ZeroDivisionError("division by zero"))
    assert error_message(MemoryError()).startswith("error: out of memory")
    assert error_message(RecursionError("deep")).startswith("error: the plan is nested too deeply")


def test_a_deep_plan_is_written_as_parseable_json():
    proc = cli("plan", "tiger-reset", "--horizon", "3000", "--time-budget", "1", "--json")
    assert_contract(proc, ("plan", "--json"))
    assert proc.returncode == 0
    strict_json(proc.stdout)


def _wait_for_the_handler(pid: int, timeout: float = 30.0) -> None:
    """Wait until process ``pid`` catches SIGTERM (its ``SigCgt`` mask in /proc: ``main`` has begun)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("SigCgt:") and int(line.split()[1], 16) >> (signal.SIGTERM - 1) & 1:
                return
        time.sleep(0.02)
    raise AssertionError(f"process {pid} did not install its SIGTERM handler within {timeout} s")


def test_sigterm_is_handled_like_ctrl_c_and_leaves_no_temporary_file(tmp_path):
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT)}
    # a search long enough to be interrupted while it runs, then the picture
    proc = subprocess.Popen([sys.executable, "-m", "beliefplan.cli", "plan", "corridor", "--horizon", "6",
                             "--plot", str(tmp_path / "plan.png")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    _wait_for_the_handler(proc.pid)
    time.sleep(1.0)  # the corridor is built in milliseconds: by now the search runs
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2, (proc.returncode, err)
    assert err.strip() == "beliefplan: terminated"
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- fuzz
WORDS = st.sampled_from([
    "plan", "simulate", "domains", "tiger", "tiger-reset", "corridor", "light-dark", "two-box", "nope",
    str(TIGER_FILE), "missing.pomdp", "--horizon", "--prune", "--no-memo", "--hill-climb", "--no-bnb",
    "--time-budget", "--node-budget", "--param", "--json", "--episodes", "--seed", "--plot", "--depth",
    "--scenario", "0", "1", "2", "-1", "1e300", "nan", "inf", "0.5", "abc", "[1,2]", "null", "x.docx",
    "accuracy=high", "accuracy=0.9", "bins=0", "bins=3", "spacing=0", "delta=0.7", "robot_width=-1",
    "tiger_reward=abc", "discount=2", "n_outcomes=0", "gap_std=0", "=", "a=b=c", "--", "-h",
])
FAST = ("--time-budget", "2")


def _fuzz_once(folder, words, run=cli) -> None:
    """One fuzzed command line through ``run``: a subprocess (:func:`cli`) or :func:`run_main`."""
    args = tuple(words)
    if args[0] in ("plan", "simulate") and "--time-budget" not in args:
        args = args + FAST  # bound the search itself: the fuzz is about the input, not the planner
    if "two-box" in args:
        return  # building two-box renders and matches stereo pairs: covered by its own fuzz test
    proc = run(*args, cwd=folder)
    assert_contract(proc, args)


# derandomized: the same examples every run, safe to run without the subprocess's memory limit
@settings(max_examples=int(os.environ.get("FUZZ_EXAMPLES", "12")), deadline=None, derandomize=True,
          database=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(WORDS, min_size=1, max_size=7))
def test_fuzz_random_command_lines(tmp_path_factory, words):
    _fuzz_once(tmp_path_factory.mktemp("fuzz"), words, run=run_main)


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(WORDS, min_size=1, max_size=9))
def test_fuzz_random_command_lines_many(tmp_path_factory, words):
    _fuzz_once(tmp_path_factory.mktemp("fuzz"), words)


@pytest.mark.parametrize("args", [
    ("evaluate", "tiger", "--", "--"),  # the slow fuzzer's find: an internal error
    ("evaluate", "--", "--"),
    ("plan", "--", "--"),
    ("rules", "show", "--", "--"),
    ("two-box", "figures", "--", "--"),
], ids=lambda a: " ".join(a))
def test_a_second_double_dash_is_a_usage_error(args):
    """argparse fills a positional with ``[]`` on ``-- --``: one usage line and exit 2, never a crash."""
    proc = run_main(*args)
    assert_contract(proc, args)
    assert proc.returncode == 2 and "internal error" not in proc.stderr
