"""Fuzz the ``.pomdp`` reader (issue 14): a mutated file never hangs, never crashes, never lies.

Random mutations of the shipped ``domains/data/tiger.95.pomdp`` -- lines
deleted, duplicated, swapped or added, numbers replaced by huge, negative,
non-finite or garbage words, counts made huge, the text truncated, random
bytes (UTF-8 or not) inserted -- are

* planned by the command (the contract of ``tests/cli_contract.py``: exit 0
  or 2, one line in our words on stderr when it fails, no traceback, no Python
  exception name, and strict JSON on stdout when it succeeds): a fixed set
  through ``main`` in this process by default, random ones in a subprocess
  with a time and a memory limit in the slow cases, and
* read in-process by :func:`~domains.pomdp_file.read_pomdp`, many more of
  them: each is a problem, or a :class:`~beliefplan.errors.ParseError` with
  the file's path, or an :class:`~beliefplan.errors.InvalidProblem`.

The default suite runs a few of each; ``-m slow`` runs many more.
"""

from __future__ import annotations

import os
import tempfile
from datetime import timedelta
from pathlib import Path

import pytest
from cli_contract import assert_contract, cli, run_main  # the CLI's contract, in one place
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beliefplan.errors import InvalidProblem, ParseError
from domains.pomdp_file import data_path, read_pomdp

TIGER = data_path("tiger.95.pomdp").read_bytes()
LINES = TIGER.split(b"\n")
TIME_LIMIT = 30  # seconds for one run of the command (it gets a 2 GiB address space)

#: Words that replace a number: huge, negative, not finite, not numbers at all.
BAD_NUMBERS = [
    b"1e400", b"-1e400", b"1e308", b"-1e308", b"1e101", b"1e100", b"99999999999999999999999",
    b"inf", b"-inf", b"nan", b"NaN", b"Infinity", b"0x10", b"1_0", b"\xd9\xa3", b"-0", b"1e-400",
    b"2", b"-1", b"-0.000001", b"1.000001", b"0", b"1", b".", b"e5", b"abc", b"*", b":", b"#", b"",
]
#: Counts for ``states:``, ``actions:`` and ``observations:``.
BAD_COUNTS = [
    b"0", b"1", b"2", b"3", b"256", b"257", b"2363", b"5000", b"10000", b"10001", b"20000",
    b"100000000", b"99999999999999999999999", b"9" * 5000, b"-1", b"1.5", b"two",
]
#: Whole lines to insert.
EXTRA_LINES = [
    b"T: * uniform", b"T: * identity", b"O: * uniform", b"O: * : * : * 1e400", b"R: * : * : * : * 1e100",
    b"R: * : * : * : * -1e400", b"R: * : * : * nan nan", b"start: 0.5 0.5", b"start: 1.000005 -0.000005",
    b"start include: tiger-left", b"start exclude: tiger-left tiger-right", b"discount: 1",
    b"values: cost", b"states: 3", b"observations: 256", b"actions: 10000",
    b"T: 99999999999999999999 identity",
    b"T: listen : 0 : " + b"9" * 5000 + b" 1", b"E: 1", b"reset", b"\xff\xfe\x00", b"\xef\xbb\xbf# bom",
]


@st.composite
def mutated_tiger(draw: st.DrawFn) -> bytes:
    """The tiger file with one to four random mutations (bytes: it need not be UTF-8)."""
    lines = list(LINES)
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["delete", "duplicate", "swap", "number", "count", "insert", "bytes",
                                   "truncate"]))
        i = draw(st.integers(0, len(lines) - 1))
        if op == "delete" and len(lines) > 1:
            del lines[i]
        elif op == "duplicate":
            lines.insert(i, lines[i])
        elif op == "swap":
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "number":
            words = lines[i].split(b" ")
            numeric = [k for k, w in enumerate(words) if w[:1].isdigit() or w[:1] in b"-."]
            if numeric:
                words[draw(st.sampled_from(numeric))] = draw(st.sampled_from(BAD_NUMBERS))
                lines[i] = b" ".join(words)
        elif op == "count":
            kind = draw(st.sampled_from([b"states", b"actions", b"observations"]))
            found = [n for n, line in enumerate(lines) if line.startswith(kind + b":")]
            lines[found[0] if found else i] = kind + b": " + draw(st.sampled_from(BAD_COUNTS))
        elif op == "insert":
            lines.insert(i, draw(st.sampled_from(EXTRA_LINES)))
        elif op == "bytes":
            text = lines[i]
            at = draw(st.integers(0, len(text)))
            lines[i] = text[:at] + draw(st.binary(min_size=1, max_size=8)) + text[at:]
        elif op == "truncate":
            data = b"\n".join(lines)
            return data[: draw(st.integers(0, len(data)))]
    return b"\n".join(lines)


def _write(data: bytes, folder: str) -> str:
    path = os.path.join(folder, "mutant.pomdp")
    with open(path, "wb") as f:
        f.write(data)
    return path


def _check_in_process(data: bytes) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = _write(data, folder)
        try:
            read_pomdp(path)
        except ParseError as exc:
            assert exc.path == path and str(exc).startswith(f"{path}:"), str(exc)
            assert "\n" not in str(exc), str(exc)
        except InvalidProblem:
            pass


def _check_command(data: bytes, in_process: bool = False) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = _write(data, folder)
        args = ("plan", path, "--horizon", "2", "--time-budget", "2", "--json")
        if in_process:
            proc = run_main(*args, cwd=Path(folder))
        else:
            proc = cli(*args, timeout=TIME_LIMIT, cwd=Path(folder))
        assert_contract(proc, args)
        if proc.returncode == 2:
            assert path in proc.stderr, proc.stderr


_FAST = settings(deadline=timedelta(seconds=10), suppress_health_check=[HealthCheck.too_slow],
                 print_blob=True)
_SUBPROCESS = settings(deadline=None, suppress_health_check=[HealthCheck.too_slow], print_blob=True)


@settings(_FAST, max_examples=200)
@given(mutated_tiger())
def test_read_pomdp_of_a_mutated_file_is_a_problem_or_a_parse_error(data):
    _check_in_process(data)


# derandomized: the same files every run, safe to plan without the subprocess's memory limit
@settings(_SUBPROCESS, max_examples=10, derandomize=True, database=None)
@given(mutated_tiger())
def test_plan_of_a_mutated_file_exits_0_or_2_with_one_line(data):
    _check_command(data, in_process=True)


@pytest.mark.slow
@settings(_FAST, max_examples=3000)
@given(mutated_tiger())
def test_read_pomdp_of_many_mutated_files(data):
    _check_in_process(data)


@pytest.mark.slow
@settings(_SUBPROCESS, max_examples=150)
@given(mutated_tiger())
def test_plan_of_many_mutated_files(data):
    _check_command(data)

