"""The command line: output shapes, JSON keys and the one-line, exit-2 error contract."""

from __future__ import annotations

import json
import os

import pytest

from beliefplan.cli import main, parse_param
from beliefplan.registry import domain_names


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_domains_lists_every_registered_domain(capsys):

    code, out, _ = run(capsys, "domains")
    assert code == 0
    names = [line.split()[0] for line in out.strip().splitlines()]
    assert names == domain_names()


def test_plan_json_has_the_documented_keys(capsys):
    code, out, _ = run(capsys, "plan", "tiger-reset", "--horizon", "4", "--json")
    assert code == 0
    d = json.loads(out)
    for key in ("expected_cost", "expected_reward", "first_action", "bound", "stats", "root", "nodes"):
        assert key in d
    for key in ("nodes_expanded", "memo_hits", "pruned", "seconds"):
        assert key in d["stats"]
    assert d["expected_reward"] == pytest.approx(-d["expected_cost"])
    assert d["first_action"] == "listen"


def test_plan_options_reach_the_planner(capsys):
    _, out1, _ = run(capsys, "plan", "tiger-reset", "--horizon", "5", "--json", "--no-memo")
    _, out2, _ = run(capsys, "plan", "tiger-reset", "--horizon", "5", "--json")
    a, b = json.loads(out1), json.loads(out2)
    assert a["stats"]["memo_hits"] == 0 and b["stats"]["memo_hits"] > 0
    assert a["expected_cost"] == pytest.approx(b["expected_cost"], abs=1e-9)
    _, out3, _ = run(capsys, "plan", "tiger", "--horizon", "4", "--prune", "0.3", "--json")
    c = json.loads(out3)
    assert c["stats"]["pruned"] > 0 and c["bound"] > 0


def test_param_changes_the_domain(capsys):
    _, out, _ = run(capsys, "plan", "tiger", "--horizon", "2", "--param", "accuracy=1.0", "--json")
    # a perfect ear: listen once (cost 1) then open the treasure door (-10)
    assert json.loads(out)["expected_cost"] == pytest.approx(-9.0)


def test_simulate_json(capsys):
    code, out, _ = run(capsys, "simulate", "tiger", "--episodes", "300", "--seed", "4", "--json")
    assert code == 0
    d = json.loads(out)
    for key in ("episodes", "planned_cost", "mean_cost", "stderr", "ci95", "leaf_counts"):
        assert key in d
    assert d["episodes"] == 300 and sum(d["leaf_counts"].values()) == 300
    assert d["ci95"][0] <= d["mean_cost"] <= d["ci95"][1]


def test_plot_writes_a_png(tmp_path, capsys):
    path = tmp_path / "plan.png"
    code, _, _ = run(capsys, "plan", "tiger", "--horizon", "2", "--plot", str(path))
    assert code == 0
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["plan.png"]  # no temp file left
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask  # an ordinary file, not a private temp


@pytest.mark.parametrize(
    "argv",
    [
        ("plan", "no-such-domain"),
        ("plan", "tiger", "--horizon", "-1"),
        ("plan", "tiger", "--horizon", "two"),
        ("plan", "tiger", "--prune", "1.5"),
        ("plan", "tiger", "--param", "nonsense"),
        ("plan", "tiger", "--param", "colour=3"),
        ("plan", "tiger", "--param", "accuracy=1.5"),
        ("plan", "tiger", "--time-budget", "0"),
        ("plan", "missing.pomdp"),
        ("plan", "tiger", "--plot", "plan.unknownformat"),
        ("plan", "tiger", "--plot", "/no/such/folder/plan.png"),
        ("simulate", "tiger", "--episodes", "0", "--seed", "1"),
        ("simulate", "tiger", "--seed", "1"),
        ("frobnicate",),
        (),
    ],
)
def test_errors_are_one_line_and_exit_2(capsys, argv, tmp_path):
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        code, out, err = run(capsys, *argv)
    finally:
        os.chdir(cwd)
    assert code == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("beliefplan: "), err
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # nothing half-written


def test_parse_param_values():
    assert parse_param("x=1") == ("x", 1)
    assert parse_param("x=1.5") == ("x", 1.5)
    assert parse_param("flag=false") == ("flag", False)
    assert parse_param("name=two words") == ("name", "two words")
    assert parse_param("some-key=[1, 2]") == ("some_key", [1, 2])
