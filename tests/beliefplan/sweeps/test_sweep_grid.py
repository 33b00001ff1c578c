"""Grid, list and sample specs of a sweep, and their errors (unit, and on the command line)."""

from __future__ import annotations

import pytest

from beliefplan import InvalidProblem
from beliefplan.cli import main
from beliefplan.sweeps.grid import MAX_SITUATIONS, SweepSpec, parse_param_spec


@pytest.mark.parametrize("text, values", [
    ("w=0.55:0.65:0.01", tuple(round(0.55 + 0.01 * i, 10) for i in range(11))),
    ("w=0:1:0.3", (0.0, 0.3, 0.6, 0.9)),  # hi off the grid
    ("w=0.1:0.3:0.1", (0.1, 0.2, 0.3)),  # hi on the grid, which binary floats miss
    ("w=0.3:0.3:0.1", (0.3,)),
    ("w=1e-3:3e-3:1e-3", (0.001, 0.002, 0.003)),
    ("bins=2:8:3", (2, 5, 8)),
    ("n-bins=1,2,3", (1, 2, 3)),
    ("x=0.5,1,left,true,\"a b\"", (0.5, 1, "left", True, "a b")),
    ("x=7", (7,)),
])
def test_values(text, values):
    spec = parse_param_spec(text)
    assert spec.values == values
    assert [type(v) for v in spec.values] == [type(v) for v in values]


def test_grid_sizes_inclusive_of_hi():
    for n in (2, 3, 10, 41, 101):
        spec = parse_param_spec(f"w=0.50:{0.5 + 0.005 * (n - 1):.3f}:0.005")
        assert len(spec.values) == n and spec.values[-1] == pytest.approx(0.5 + 0.005 * (n - 1), abs=1e-12)


@pytest.mark.parametrize("text, words", [
    ("w=1:2:0", ["step", "> 0", "0"]),
    ("w=1:2:-0.1", ["step", "-0.1"]),
    ("w=2:1:0.1", ["hi 1", "below lo 2"]),
    ("w=nan:1:0.1", ["lo", "'nan'"]),
    ("w=0:inf:1", ["hi", "'inf'"]),
    ("w=0:1:abc", ["step", "'abc'"]),
    ("w=x:1", ["lo", "'x'"]),
    ("w=0:1:2:3", ["4 fields"]),
    ("w=0:1:1e-6", ["values", f"{MAX_SITUATIONS:,}"]),
    ("w=1,,2", ["empty value"]),
    ("w=NaN,1", ["finite", "'NaN'"]),
    ("w=1e999", ["finite"]),
    ("w", ["NAME=lo:hi:step", "'w'"]),
    ("2w=1", ["identifier", "'2w=1'"]),
    ("w=", ["no values"]),
    ("scenario=a.toml", ["--scenario"]),
])
def test_spec_errors(text, words):
    with pytest.raises(InvalidProblem) as info:
        parse_param_spec(text)
    message = str(info.value)
    assert "\n" not in message
    for w in words:
        assert w in message


@pytest.mark.parametrize("params, options, words", [
    (["a=0:1:0.01", "b=0:1:0.01", "c=0:1:0.1"], {}, ["101 x 101 x 11", "situations"]),
    (["a=0:1"], {}, ["needs --samples"]),
    (["a=1,2"], {"samples": 3, "seed": 0}, ["no --param gives a range"]),
    (["a=0:1"], {"samples": 3}, ["needs --seed"]),
    (["a=0:1:0.5"], {"seed": 3}, ["--seed 3", "--samples"]),
    (["a=0:1:0.5", "a=1,2"], {}, ["a is given twice"]),
    (["a=0:1"], {"samples": 0, "seed": 1}, ["--samples", "got 0"]),
])
def test_sweep_spec_errors(params, options, words):
    with pytest.raises(InvalidProblem) as info:
        SweepSpec.parse("tiger", params, **options)
    for w in words:
        assert w in str(info.value)


def test_product_order_and_mapping_form():
    a = SweepSpec.parse("tiger", ["accuracy=0.6:0.8:0.1", "listen_cost=1,2"]).situations()
    b = SweepSpec.parse("tiger", {"accuracy": "0.6:0.8:0.1", "listen_cost": [1, 2]}).situations()
    assert a == b == [{"accuracy": x, "listen_cost": c} for x in (0.6, 0.7, 0.8) for c in (1, 2)]


def test_samples_are_reproducible_and_in_range():
    spec = ["accuracy=0.5:0.9", "bins=3:5", "listen_cost=1,2", "step=0:1:0.5"]
    a = SweepSpec.parse("tiger", spec, samples=200, seed=7).situations()
    assert a == SweepSpec.parse("tiger", spec, samples=200, seed=7).situations()
    assert a != SweepSpec.parse("tiger", spec, samples=200, seed=8).situations()
    assert len(a) == 200  # the float range makes every point distinct
    assert all(0.5 <= s["accuracy"] < 0.9 for s in a)
    assert {s["bins"] for s in a} == {3, 4, 5}
    assert {s["listen_cost"] for s in a} == {1, 2} and {s["step"] for s in a} == {0.0, 0.5, 1.0}
    few = SweepSpec.parse("tiger", ["bins=3:4"], samples=50, seed=0).situations()
    assert sorted(s["bins"] for s in few) == [3, 4]  # repeated points are planned once


@pytest.mark.parametrize("args, words", [
    (["--param", "accuracy=0.5:0.9:0"], ["accuracy=0.5:0.9:0", "step"]),
    (["--param", "accuracy=0.9:0.5:0.1"], ["below lo"]),
    (["--param", "accuracy=nan:1:0.1"], ["'nan'"]),
    (["--param", "accuracy=a:b:c"], ["'a'"]),
    (["--param", "accuracy=0:1:1e-6"], ["at most 100,000"]),
    (["--samples", "4", "--seed", "0", "--param", "accuracy=0.5,0.6"], ["no --param gives a range"]),
    (["--param", "accuracy=0.5", "--workers", "-1"], ["--workers", "'-1'", "a whole number in [0, "]),
    (["--param", "accuracy=0.5", "--workers", "1", "--scheduler", "tcp://x:1"], ["not allowed with"]),
    (["--param", "nope=1"], ["no parameter 'nope'"]),
])
def test_cli_errors_are_one_line_exit_2(tmp_path, capsys, args, words):
    out = tmp_path / "s"
    assert main(["sweep", "tiger", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("beliefplan"), err
    for w in words:
        assert w in err
    assert not out.exists()  # refused before any work


def test_cli_unknown_domain_lists_the_registered(tmp_path):
    from cli_contract import assert_contract, cli

    args = ("sweep", "no-such-domain", "--param", "a=1,2", "--out", str(tmp_path / "s"))
    proc = cli(*args)
    assert_contract(proc, args)
    assert proc.returncode == 2 and "'no-such-domain'" in proc.stderr and "tiger" in proc.stderr
