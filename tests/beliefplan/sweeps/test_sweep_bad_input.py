"""Bad input to ``sweep`` and ``rules``, and bad paths everywhere, refused up front (issue 23).

Each case runs the command line through ``main`` in this process (the CLI
contract of ``tests/cli_contract.py``: exit 0 or 2, one line on stderr in our
words, strict JSON with ``--json``) and checks what the one line says, and
that nothing was written; the fuzz tests run random command lines and mutated
scenario, rules and rows files, a few by default and many in the slow twins
(in a subprocess with a time and a memory limit).
"""

from __future__ import annotations

import json
import os
import random
import threading
import time

import pytest
from cli_contract import assert_contract, cli, run_main
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beliefplan.errors import BeliefPlanError, InvalidProblem, ParseError

TIGER = ("--param", "accuracy=0.6:0.9:0.1", "--param", "listen_cost=1,2", "--horizon", "2")


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """A small tiger sweep (8 situations), its rules, and a FIFO, built once."""
    d = tmp_path_factory.mktemp("made")
    assert run_main("sweep", "tiger", *TIGER, "--out", str(d / "s"), "--workers", "0").returncode == 0
    assert run_main("rules", "fit", str(d / "s"), "--out", str(d / "r.json")).returncode == 0
    (d / "bad.toml").write_text("not toml [[[\n")
    os.mkfifo(d / "fifo")
    os.symlink(d / "fifo", d / "fifo.pomdp")
    os.symlink(d / "fifo", d / "fifo.json")
    return d


def _refused(args, says, cwd):
    proc = run_main(*args, cwd=cwd)
    assert_contract(proc, args)
    assert proc.returncode == 2, (args, proc.stdout[-500:])
    assert says in proc.stderr, (args, proc.stderr)
    return proc


def _unblock(fifo, after=15.0):
    """If a run opens ``fifo`` to read it (the defect), end it after ``after`` s instead of a hang."""
    def run():
        time.sleep(after)
        try:
            fd = os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
            os.close(fd)
        except OSError:
            pass  # nobody reads it: the run was refused without opening it

    threading.Thread(target=run, daemon=True).start()


# ---------------------------------------------- 1. sweep's checks before the first situation
SWEEP_CASES = [
    # (arguments after "sweep", what the one line says)
    (("two-box", "--param", "no_such_param=1,2"), "has no parameter 'no_such_param'"),
    (("tiger", "--param", "accuracy=0.7,0.8", "--horizon", "100001"), "horizon must be at most 10000"),
    (("two-box", "--param", "robot_width=0.5,0.6", "--scenario", "{d}/bad.toml"), "invalid TOML"),
    (("two-box", "--param", "robot_width=0.5,0.6", "--scenario", "/dev/zero"), "is a device"),
    (("two-box", "--param", "robot_width=0.5,0.6", "--scenario", "{d}/fifo"), "is a named pipe"),
    (("tiger", "--param", "accuracy=0.7", "--workers", "100000"), "a whole number in [0, "),
    (("tiger", "--param", "accuracy=0.7", "--workers", "12345678901234567890"), "a whole number in [0, "),
    (("tiger", "--param", "accuracy=0.7", "--scheduler", "not an address"), "expected [tcp://]HOST:PORT"),
    (("tiger", "--param", "accuracy=0.7", "--scheduler", "127.0.0.1:99999"), "port 99999 is outside"),
    (("tiger", "--param", "accuracy=0.7", "--scheduler", "127.0.0.1:0"), "outside 1..65535"),
    (("tiger", "--param", "accuracy=0.7", "--scheduler", "gopher://h:1"), "unknown scheme 'gopher'"),
    (("tiger", "--param", "accuracy=0.7", "--out", ""), "empty path"),
    (("tiger", "--param", "accuracy=0.7", "--out", "/proc/sweep"), "cannot create a file in the folder"),
    (("tiger", "--param", "accuracy=0.7", "--out", "/dev/null"), "is a file"),
]


@pytest.mark.parametrize("args, says", SWEEP_CASES, ids=[f"sweep-{i}" for i in range(len(SWEEP_CASES))])
def test_sweep_refuses_before_the_first_situation(made, tmp_path, args, says):
    args = tuple(a.format(d=made) for a in args)
    if "--out" not in args:
        args += ("--out", str(tmp_path / "s"), "--workers", "0") if "--workers" not in args \
            and "--scheduler" not in args else ("--out", str(tmp_path / "s"))
    _unblock(made / "fifo")
    _refused(("sweep", *args), says, tmp_path)
    assert not (tmp_path / "s").exists()  # nothing written


def test_a_value_one_situation_fails_on_stays_an_error_row(tmp_path):
    proc = run_main("sweep", "tiger", "--param", "accuracy=2,0.8", "--horizon", "2",
                    "--out", str(tmp_path / "s"), "--workers", "0", "--json")
    assert proc.returncode == 0
    assert json.loads(proc.stdout)["errors"] == 1


def test_a_refused_scheduler_fails_fast_in_one_line(tmp_path):
    start = time.monotonic()
    _refused(("sweep", "tiger", "--param", "accuracy=0.7", "--out", str(tmp_path / "s"), "--scheduler",
              "127.0.0.1:1"), "cannot connect to 127.0.0.1:1", tmp_path)
    assert time.monotonic() - start < 5
    assert not (tmp_path / "s").exists()


def test_a_folder_of_rows_without_sweep_json_is_not_added_to(made, tmp_path):
    out = tmp_path / "other"
    out.mkdir()
    rows = (made / "s" / "rows.jsonl").read_bytes()
    (out / "rows.jsonl").write_bytes(rows)
    _refused(("sweep", "corridor", "--param", "spacing=1,2", "--out", str(out), "--workers", "0"),
             "holds rows.jsonl but no sweep.json", tmp_path)
    assert (out / "rows.jsonl").read_bytes() == rows


def _copy_sweep(made, to):
    to.mkdir()
    for f in ("sweep.json", "rows.jsonl"):
        (to / f).write_bytes((made / "s" / f).read_bytes())
    return to


ROW_EDITS = [
    ("seconds", "x", "field 'seconds' must be a number >= 0"),
    ("status", "done", "field 'status' must be"),
    ("params", [1], "field 'params' must be an object"),
    ("nodes", 1.5, "field 'nodes' must be a whole number"),
    ("plan", None, "needs its field 'plan'"),
    ("id", "0" * 40, "the row's id does not match its parameters"),
]


@pytest.mark.parametrize("field, value, says", ROW_EDITS, ids=[e[0] for e in ROW_EDITS])
def test_a_resumed_wrong_row_is_refused_at_the_start(made, tmp_path, field, value, says):
    out = _copy_sweep(made, tmp_path / "s")
    lines = (out / "rows.jsonl").read_text().splitlines()
    row = json.loads(lines[3])
    row[field] = value
    lines[3] = json.dumps(row)
    (out / "rows.jsonl").write_text("\n".join(lines) + "\n")
    before = (out / "rows.jsonl").read_bytes()
    proc = _refused(("sweep", "tiger", *TIGER, "--out", str(out), "--workers", "0"), says, tmp_path)
    assert "rows.jsonl:4:" in proc.stderr
    assert (out / "rows.jsonl").read_bytes() == before and not (out / "rows.parquet").exists()


# ---------------------------------------------- 3. paths, for every command
def path_cases(d):
    s, r = str(d / "s"), str(d / "r.json")
    return [
        (("rules", "fit", s, "--out", ""), "empty path"),
        (("rules", "fit", s, "--out", "/proc/r.json"), "cannot create a file in the folder '/proc'"),
        (("rules", "fit", s, "--out", str(d)), "is a folder"),
        (("rules", "plot", s, "--x", "accuracy", "--out", "/proc/x.png"), "cannot create a file"),
        (("rules", "plot", s, "--x", "accuracy", "--out", ""), "empty path"),
        (("plan", "tiger", "--horizon", "1", "--graph", "/proc/g.dot"), "cannot create a file"),
        (("plan", "tiger", "--horizon", "1", "--plot", "/proc/p.png"), "cannot create a file"),
        # never a real device as an output here: a regression would replace it for the whole machine
        (("rules", "fit", s, "--out", str(d / "fifo")), "is not a regular file"),
        (("plan", str(d / "fifo.pomdp")), "is a named pipe"),
        (("evaluate", "tiger", "/dev/zero"), "is a device"),
        (("evaluate", "tiger", str(d / "fifo.json")), "is a named pipe"),
        (("rules", "show", "/dev/zero"), "is a device"),
        (("rules", "show", str(d / "fifo.json")), "is a named pipe"),
        (("rules", "fit", str(d / "fifo.json"), "--out", str(d / "x.json")), "sweep"),
        (("plan", "two-box", "--scenario", str(d / "fifo")), "is a named pipe"),
        (("rules", "apply", r, "--param", "accuracy=2", "--param", "listen_cost=1"),
         "accuracy must be a finite number in [0, 1]"),
        (("rules", "apply", r, "--param", "accuracy=0.7", "--param", "listen_cost=1", "--param", "nope=1"),
         "the rules know no parameter 'nope'"),
    ]


N_PATH_CASES = 17


@pytest.mark.parametrize("i", range(N_PATH_CASES), ids=[f"path-{i}" for i in range(N_PATH_CASES)])
def test_paths_are_checked_before_the_work(made, tmp_path, i):
    cases = path_cases(made)
    assert len(cases) == N_PATH_CASES
    args, says = cases[i]
    _unblock(made / "fifo")
    _refused(args, says, tmp_path)
    assert not (made / "x.json").exists()


def test_a_late_write_failure_names_the_users_path(tmp_path, monkeypatch):
    from beliefplan.errors import OutputError
    from beliefplan.plotting import write_atomically

    def full(tmp):
        raise OSError(28, "No space left on device", tmp)

    with pytest.raises(OutputError) as err:
        write_atomically(tmp_path / "plan.json", full)
    assert str(err.value) == f"cannot write {str(tmp_path / 'plan.json')!r}: No space left on device"
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------- 4. rules files that parse but are wrong
def _rules_edits():
    def pop(k):
        return lambda d: d.pop(k)

    def put(path, v):
        def edit(d):
            *head, last = path
            for k in head:
                d = d[k]
            d[last] = v
        return edit

    return [
        ("tree", pop("tree"), "no field 'tree'"),
        ("ranges", put(("ranges",), {}), "field 'ranges.accuracy'"),
        ("patterns", put(("patterns",), [1]), "field 'patterns[0]'"),
        ("pattern-example", put(("patterns", 0, "example"), "x"), "field 'patterns[0].example'"),
        ("accuracy", put(("accuracy", "train"), "high"), "field 'accuracy.train'"),
        ("regret", put(("regret", "situations"), None), "field 'regret.situations'"),
        ("regret-rows", put(("regret", "rows"), [{}]), "no field 'regret.rows[0].id'"),
        ("situations", put(("situations",), [[]]), "field 'situations[0]'"),
        ("timing", put(("timing",), {"lookup_median": "fast"}), "field 'timing.lookup_median'"),
        ("parameters", put(("parameters",), [1]), "field 'parameters[0]'"),
        ("domain", put(("domain",), 7), "field 'domain'"),
    ]


RULES_EDITS = _rules_edits()


@pytest.mark.parametrize("i", range(len(RULES_EDITS)), ids=[e[0] for e in RULES_EDITS])
def test_a_rules_file_with_wrong_fields_names_the_field(made, tmp_path, i):
    _, edit, says = RULES_EDITS[i]
    d = json.loads((made / "r.json").read_text())
    edit(d)
    (tmp_path / "bad.json").write_text(json.dumps(d))
    for action in (("show",), ("apply",)):
        args = ("rules", *action, str(tmp_path / "bad.json"))
        if action == ("apply",):
            args += ("--param", "accuracy=0.7", "--param", "listen_cost=1")
        _refused(args, says, tmp_path)


# ---------------------------------------------- 5. sweep rows keep types
def test_a_list_of_numbers_is_a_numeric_parquet_column(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    from beliefplan.sweeps.run import sweep

    r = sweep("tiger", ["accuracy=0.7,1,0.9", "listen_cost=1:2:1"], horizon=1, out=tmp_path / "s", workers=0)
    schema = pq.read_schema(r.parquet_path)
    assert schema.field("param.accuracy").type == pa.float64()
    assert schema.field("param.listen_cost").type == pa.int64()
    assert [row["params"]["accuracy"] for row in r.rows[::2]] == [0.7, 1.0, 0.9]


# ---------------------------------------------- 6. the Python API's misuse
def _api_cases(d):
    from beliefplan.sweeps.rules import Rules, fit_rules, read_sweep
    from beliefplan.sweeps.run import sweep

    rows, meta = read_sweep(d / "s")
    out = str(d / "never")
    return [
        ("out", lambda: sweep("tiger", ["accuracy=0.7"], out=None, workers=0), "out must be"),
        ("domain", lambda: sweep(7, ["accuracy=0.7"], out=out, workers=0), "domain must be"),
        ("params", lambda: sweep("tiger", 5, out=out, workers=0), "params must be"),
        ("workers", lambda: sweep("tiger", ["accuracy=0.7"], out=out, workers=10**20), "--workers"),
        ("scheduler", lambda: sweep("tiger", ["accuracy=0.7"], out=out, scheduler="x y"), "--scheduler"),
        ("seed", lambda: fit_rules(rows, meta, seed=-1), "seed must be"),
        ("seed-big", lambda: fit_rules(rows, meta, seed=2**40), "seed must be"),
        ("seed-str", lambda: fit_rules(rows, meta, seed="0"), "seed must be"),
        ("rows", lambda: fit_rules(None, meta), "rows must be"),
        ("row", lambda: fit_rules([1], meta), "rows[0]"),
        ("read_sweep", lambda: read_sweep(None), "path must be"),
        ("load", lambda: Rules.load(None), "path must be"),
    ]


N_API = 12


@pytest.mark.parametrize("i", range(N_API), ids=[f"api-{i}" for i in range(N_API)])
def test_python_api_misuse_raises_our_errors_naming_the_argument(made, i):
    cases = _api_cases(made)
    assert len(cases) == N_API
    _, call, says = cases[i]
    with pytest.raises(BeliefPlanError, match=None) as err:
        call()
    assert says in str(err.value)
    assert isinstance(err.value, (InvalidProblem, ParseError))
    assert not (made / "never").exists()


# ---------------------------------------------- 7. fuzz: random command lines, mutated files
WORDS = st.sampled_from([
    "sweep", "rules", "fit", "show", "apply", "plot", "tiger", "two-box", "corridor", "nope",
    "--param", "--out", "--scenario", "--horizon", "--samples", "--seed", "--workers", "--scheduler",
    "--json",
    "--x", "--y", "--at", "--rules", "--max-depth", "--test-fraction", "--evaluate", "--depth",
    "accuracy=0.6:0.9:0.1", "accuracy=0.5:1", "accuracy=2", "accuracy=0.7,0.8", "listen_cost=1,2",
    "accuracy=nan", "x=1:0:1", "=", "a=b=c", "0", "1", "-1", "100001", "1e308", "nan", "",
    "/proc/x", "127.0.0.1:1", "{d}/s", "{d}/r.json", "{d}/bad.toml", "{d}/fifo", "{t}/new", "{t}/r.png",
    "accuracy", "listen_cost", "-h", "--",
])


def _fuzz_args(words, d, t):
    args = tuple(w.format(d=d, t=t) for w in words)
    if args[0] == "sweep" and "--workers" not in args and "--scheduler" not in args:
        args += ("--workers", "0")  # a cluster's start-up is not what is fuzzed
    if args[0] == "sweep" and "--horizon" not in args:
        args += ("--horizon", "1")
    if "two-box" in args:
        args = tuple("tiger" if a == "two-box" else a for a in args)  # two-box renders: its own tests
    return args


def _fuzz_line(made, folder, words, run):
    args = _fuzz_args(words, made, folder)
    _unblock(made / "fifo", after=20.0)
    assert_contract(run(*args, cwd=folder), args)


@settings(max_examples=int(os.environ.get("FUZZ_EXAMPLES", "10")), deadline=None, derandomize=True,
          database=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.tuples(st.sampled_from(["sweep", "rules"]), st.lists(WORDS, max_size=7)))
def test_fuzz_sweep_and_rules_command_lines(made, tmp_path_factory, first):
    _fuzz_line(made, tmp_path_factory.mktemp("fz"), (first[0], *first[1]), run_main)


@pytest.mark.slow
@settings(max_examples=120, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.tuples(st.sampled_from(["sweep", "rules"]), st.lists(WORDS, max_size=9)))
def test_fuzz_sweep_and_rules_command_lines_many(made, tmp_path_factory, first):
    _fuzz_line(made, tmp_path_factory.mktemp("fz"), (first[0], *first[1]), cli)


def _mutate(data: bytes, rng: random.Random) -> bytes:
    """One of: cut, flip a byte, repeat a slice, replace a JSON value by another type."""
    kind = rng.randrange(4)
    if not data:
        return b"{}"
    i = rng.randrange(len(data))
    if kind == 0:
        return data[:i]
    if kind == 1:
        return data[:i] + bytes([rng.randrange(256)]) + data[i + 1:]
    if kind == 2:
        j = min(len(data), i + rng.randrange(1, 200))
        return data[:j] + data[i:j] + data[j:]
    text = data.decode("utf-8", "replace")
    for old in rng.sample([": 0.", ": \"", ": [", ": {", ": true", ": null", ": 1"], 3):
        k = text.find(old, rng.randrange(len(text)))
        if k >= 0:
            new = rng.choice([": null", ": \"x\"", ": [1]", ": {}", ": -1e308", ": true", ": 1"])
            return (text[:k] + new + text[k + len(old):]).encode("utf-8")
    return data[:i]


def _fuzz_files(made, folder, seed, run):
    """Mutated copies of the sweep's rows (resumed, fitted) and of its rules (shown, applied)."""
    rng = random.Random(seed)
    s = _copy_sweep(made, folder / "s")
    rows = (s / "rows.jsonl").read_bytes()
    (s / "rows.jsonl").write_bytes(_mutate(rows, rng))
    (folder / "r.json").write_bytes(_mutate((made / "r.json").read_bytes(), rng))
    lines = [
        ("sweep", "tiger", *TIGER, "--out", str(s), "--workers", "0", "--json"),
        ("rules", "fit", str(s), "--out", str(folder / "r2.json"), "--json"),
        ("rules", "show", str(folder / "r.json"), "--json"),
        ("rules", "apply", str(folder / "r.json"), "--param", "accuracy=0.75", "--param", "listen_cost=1",
         "--json"),
        ("rules", "plot", str(s), "--x", "accuracy", "--out", str(folder / "p.png")),
    ]
    for args in lines[1:] if rng.random() < 0.5 else lines:
        assert_contract(run(*args, cwd=folder), args)


@settings(max_examples=int(os.environ.get("FUZZ_EXAMPLES", "3")), deadline=None, derandomize=True,
          database=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.integers(0, 2**32 - 1))
def test_fuzz_mutated_rows_and_rules_files(made, tmp_path_factory, seed):
    _fuzz_files(made, tmp_path_factory.mktemp("fm"), seed, run_main)


@pytest.mark.slow  # 20 random seeds a run, each up to five commands in subprocesses
@settings(max_examples=20, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.integers(0, 2**32 - 1))
def test_fuzz_mutated_rows_and_rules_files_many(made, tmp_path_factory, seed):
    _fuzz_files(made, tmp_path_factory.mktemp("fm"), seed, cli)
