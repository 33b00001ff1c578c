"""Fuzz the ``.pomdpx`` reader (issue 21): a mutated file never hangs, never crashes, never lies.

Random mutations of the shipped ``domains/data/tiger.95.pomdpx`` -- lines
deleted, duplicated, swapped or added (XML fragments, entities, a DTD, other
variables and tables), numbers replaced by huge, negative, non-finite or
garbage words, names replaced by unknown ones, the text truncated, random
bytes inserted -- are

* planned by the real command in a subprocess with a time and a memory limit
  (the contract of ``tests/cli_contract.py``: exit 0 or 2, one line in our
  words on stderr when it fails, naming the file, no traceback), and
* read in-process by :func:`~domains.pomdp_file.read_pomdpx`, many more of
  them: each is a problem, or a :class:`~beliefplan.errors.ParseError` with
  the file's path and a line, or an :class:`~beliefplan.errors.InvalidProblem`.

The default suite runs a few of each; ``-m slow`` runs many more.
"""

from __future__ import annotations

import os
import tempfile
from datetime import timedelta
from pathlib import Path

import pytest
from cli_contract import assert_contract, cli
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beliefplan.errors import InvalidProblem, ParseError
from domains.pomdp_file import data_path, read_pomdpx

TIGER = data_path("tiger.95.pomdpx").read_bytes()
LINES = TIGER.split(b"\n")
TIME_LIMIT = 30

BAD_NUMBERS = [
    b"1e400", b"-1e400", b"1e308", b"1e101", b"inf", b"-inf", b"nan", b"NaN", b"0x10", b"1_0", b"-0",
    b"2", b"-1", b"-0.000001", b"1.000001", b"0", b"1", b".", b"e5", b"abc", b"*", b"-", b"", b"&amp;",
    b"uniform", b"identity", b"99999999999999999999999",
]
BAD_NAMES = [b"tiger_2", b"tiger_0", b"tiger_1", b"act", b"hear", b"payoff", b"null", b"*", b"-",
             b"open-middle", b"listen listen", b"", b"\xff", b"&lt;"]
EXTRA_LINES = [
    b'<!DOCTYPE pomdpx [<!ENTITY a "aaaaaaaaaaaaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;">]>',
    b'<!ENTITY x SYSTEM "file:///etc/passwd">', b"&b;", b"<pomdpx>", b"</pomdpx>", b"<Entry>", b"</Entry>",
    b"<Discount>0.5</Discount>",
    b'<StateVar vnamePrev="y_0" vnameCurr="y_1"><NumValues>3</NumValues></StateVar>',
    b'<StateVar vnamePrev="y_0" vnameCurr="y_1"><NumValues>100000000</NumValues></StateVar>',
    b'<ObsVar vname="z"><ValueEnum>a b</ValueEnum></ObsVar>',
    b'<ActionVar vname="b"><NumValues>2</NumValues></ActionVar>',
    b"<Entry><Instance>* * *</Instance><ProbTable>0.5</ProbTable></Entry>",
    b"<Entry><Instance>- -</Instance><ProbTable>identity</ProbTable></Entry>",
    b"<Entry><Instance>listen - -</Instance><ProbTable>uniform</ProbTable></Entry>",
    b'<Parameter type="DD">', b"<CondProb><Var>tiger_1</Var><Parent>null</Parent></CondProb>",
    b"<Func><Var>payoff</Var><Parent>tiger_1</Parent><Parameter><Entry><Instance>-</Instance>"
    b"<ValueTable>1 2</ValueTable></Entry></Parameter></Func>",
    b"<![CDATA[ 0.5 ]]>", b"<?pi x?>", b"\xef\xbb\xbf", b"\x00",
]


@st.composite
def mutated_tiger(draw: st.DrawFn) -> bytes:
    """The tiger .pomdpx with one to four random mutations."""
    lines = list(LINES)
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["delete", "duplicate", "swap", "number", "name", "insert", "bytes",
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
            words = lines[i].replace(b">", b"> ").replace(b"<", b" <").split(b" ")
            numeric = [k for k, w in enumerate(words) if w[:1].isdigit() or w[:2] == b"-1" or w[:2] == b"0."]
            if numeric:
                words[draw(st.sampled_from(numeric))] = draw(st.sampled_from(BAD_NUMBERS))
                lines[i] = b" ".join(words)
        elif op == "name":
            for name in (b"tiger_0", b"tiger_1", b"listen", b"act", b"hear", b"tiger-left"):
                if name in lines[i]:
                    lines[i] = lines[i].replace(name, draw(st.sampled_from(BAD_NAMES)), 1)
                    break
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
    path = os.path.join(folder, "mutant.pomdpx")
    with open(path, "wb") as f:
        f.write(data)
    return path


def _check_in_process(data: bytes) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = _write(data, folder)
        try:
            read_pomdpx(path)
        except ParseError as exc:
            assert exc.path == path and str(exc).startswith(f"{path}:"), str(exc)
            assert "\n" not in str(exc), str(exc)
        except InvalidProblem:
            pass


def _check_command(data: bytes) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = _write(data, folder)
        args = ("plan", path, "--horizon", "2", "--time-budget", "2", "--json")
        proc = cli(*args, timeout=TIME_LIMIT, cwd=Path(folder))
        assert_contract(proc, args)
        if proc.returncode == 2:
            assert path in proc.stderr, proc.stderr


_FAST = settings(deadline=timedelta(seconds=10), suppress_health_check=[HealthCheck.too_slow],
                 print_blob=True)
_SUBPROCESS = settings(deadline=None, suppress_health_check=[HealthCheck.too_slow], print_blob=True)


@settings(_FAST, max_examples=150)
@given(mutated_tiger())
def test_read_pomdpx_of_a_mutated_file_is_a_problem_or_a_parse_error(data):
    _check_in_process(data)


@settings(_SUBPROCESS, max_examples=3)
@given(mutated_tiger())
def test_plan_of_a_mutated_pomdpx_exits_0_or_2_with_one_line(data):
    _check_command(data)


@pytest.mark.slow
@settings(_FAST, max_examples=3000)
@given(mutated_tiger())
def test_read_pomdpx_of_many_mutated_files(data):
    _check_in_process(data)


@pytest.mark.slow
@settings(_SUBPROCESS, max_examples=100)
@given(mutated_tiger())
def test_plan_of_many_mutated_pomdpx_files(data):
    _check_command(data)
