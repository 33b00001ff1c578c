"""Reading and running a plan from the shell: compressed and expanded plans, the policy graph, `evaluate`.

``plan`` prints, writes and draws the same (compressed unless ``--expand``)
plan; ``--graph`` writes the policy graph, its format checked before any
work; ``evaluate`` follows a plan read from ``plan --json`` on a problem.
Every run keeps the contract of ``tests/cli_contract.py`` (one line on
stderr and exit 2 on bad input, strict JSON).
"""

from __future__ import annotations

import math
import re
import subprocess

import pytest
from cli_contract import assert_contract, cli, run_main, strict_json

import beliefplan
from beliefplan import cli as cli_module
from beliefplan.cli import main

#: A root branch: its decision, or nothing after the arrow when a second look follows indented.
BRANCH = re.compile(r"^  p=(?P<p>[0-9.]+) (?P<cond>.+?) ->(?: (?P<what>\S+)|$)")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def run(capsys, *argv: str) -> subprocess.CompletedProcess:
    """``beliefplan ARGV`` in this process, as a CompletedProcess for :func:`assert_contract`."""
    code = main(list(argv))
    out, err = capsys.readouterr()
    proc = subprocess.CompletedProcess(["beliefplan", *argv], code, out, err)
    assert_contract(proc, argv)
    return proc


def root_branches(text: str) -> list[re.Match[str]]:
    return [m for m in map(BRANCH.match, text.splitlines()) if m]


def what(m: re.Match[str]) -> str:
    """A root branch's decision, or ``look`` when it looks again."""
    return m["what"] or "look"


@pytest.fixture(scope="module")
def two_box_files(two_box_runs, tmp_path_factory):
    """The two-box plan written by ``plan --json``, compressed and expanded."""
    folder = tmp_path_factory.mktemp("two-box")
    out = {}
    for name in ("compressed", "expanded"):
        path = folder / f"{name}.json"
        path.write_text(two_box_runs[name], encoding="utf-8")
        out[name] = path
    return out


# ----------------------------------------------------------------- plan: text
#: The reported combinations after L1-R1, in the plan's order, and what the plan does on each
#: (every accepted LDH cluster: L2-R3, with R3 at disparity 68.09 px, is a narrow gap).
OTHERS = ["L1-R2", "L1-R3", "L2-R1", "L2-R2", "L2-R3"]
OTHER_DECISIONS = ["pass", "pass", "pass", "pass", "detour"]


def test_two_box_plan_with_six_bins_prints_seven_branches_with_their_conditions(capsys):
    """The one-look plan of 6 bins, the linearized gap and no decision cuts (``outcome_bins=6,
    exact_gap=0, decision_cuts=0``: the defaults before the bin-count study, the exact gap and
    the cuts): L1-R1 cut once."""
    text = run(capsys, "plan", "two-box", "--param", "outcome_bins=6",
               "--param", "exact_gap=0", "--param", "decision_cuts=0").stdout
    assert "expected cost 7.88632, exact" in text
    conds = [m["cond"] for m in root_branches(text)]
    assert len(conds) == 7, text
    low = re.fullmatch(r"L1-R1, d < ([0-9.]+) m", conds[0])
    high = re.fullmatch(r"L1-R1, d >= ([0-9.]+) m", conds[1])
    assert low and high, conds
    assert low[1] == high[1]  # the two L1-R1 branches meet at one threshold
    assert conds[2:] == OTHERS
    assert [what(m) for m in root_branches(text)] == ["detour", "pass", *OTHER_DECISIONS]
    assert sum(float(m["p"]) for m in root_branches(text)) == pytest.approx(1.0, abs=1e-3)


def _l1_r1_band(conds: list[str]) -> list[tuple[float, ...]]:
    """The L1-R1 conditions as (low, high) on the gap, checked to meet end to end."""
    cells = []
    for c in conds:
        m = (re.fullmatch(r"L1-R1, d < ([0-9.]+) m", c)
             or re.fullmatch(r"L1-R1, ([0-9.]+) <= d < ([0-9.]+) m", c)
             or re.fullmatch(r"L1-R1, d >= ([0-9.]+) m", c))
        assert m, c
        ends = [float(x) for x in m.groups()]
        cells.append((-math.inf, *ends) if " d < " in c and "<=" not in c else
                     (*ends, math.inf) if ">=" in c else tuple(ends))
    assert cells[0][0] == -math.inf and cells[-1][1] == math.inf
    assert all(p[1] == q[0] for p, q in zip(cells, cells[1:])), conds
    return cells


def test_two_box_plan_prints_its_branches_and_the_second_looks(two_box_runs):
    """24 bins, the exact gap and the decision cuts (the defaults): L1-R1 detours below 0.6132 m,
    looks again from (-1.00,0.75) on four cells up to 0.6165 m (the cut where P(gap >= W) is
    0.95) and passes above; L2-R3 detours and every other
    report passes at once; a second look decides for every report, indented under its
    branch."""
    text = two_box_runs["text"]
    assert text.startswith("plan for two-box: expected cost 7.89162, exact\n"), text
    branches = root_branches(text)
    conds = [m["cond"] for m in branches]
    l1r1 = [m for m in branches if m["cond"].startswith("L1-R1")]
    assert branches[:len(l1r1)] == l1r1, "L1-R1 first, in the order of the gap"
    cells = _l1_r1_band([m["cond"] for m in l1r1])
    kinds = [what(m) for m in l1r1]
    assert kinds[0] == "detour" and kinds[-1] == "pass" and set(kinds[1:-1]) == {"look"}, text
    assert 0.61 < cells[1][0] < cells[-1][0] < 0.63  # a band just above the robot width
    # the band is two branches: the second look's plans differ in its widest cell
    assert kinds.count("look") == 2 and (cells[1][0], cells[-1][0]) == (0.6132, 0.6165), text
    assert conds[len(l1r1):] == OTHERS
    assert [what(m) for m in branches[len(l1r1):]] == OTHER_DECISIONS
    assert "note:" not in text  # the default drops no hypothesis
    assert sum(float(m["p"]) for m in branches) == pytest.approx(1.0, abs=1e-3)
    # under each look branch: the second look, then its decisions, one level deeper
    lines = text.splitlines()
    looks = [i for i, line in enumerate(lines) if BRANCH.match(line) and line.endswith("->")]
    assert len(looks) == len(kinds) - 2
    for i in looks:
        assert lines[i + 1].startswith("    look@(-1.00,0.75)  [cost "), lines[i + 1]
        second = [re.match(r"^      p=[0-9.]+ (.+?) -> (pass|detour)\b", line)
                  for line in lines[i + 2:i + 2 + 7 + 1]]
        assert all(second[:-1]) and not second[-1], lines[i:i + 10]  # two L1-R1 cells, five others
        assert [m[1].split(",")[0] for m in second[:-1]][2:] == OTHERS
        # L1-R1 detours below the second look's threshold and passes above; L2-R3 detours
        assert [m[2] for m in second[:2]] == ["detour", "pass"] and second[6][2] == "detour"
    assert re.search(r"^size: tree nodes \d+, plan nodes \d+$", text, flags=re.M), text


def test_two_box_plan_expanded_shows_every_l1_r1_bin(two_box_runs):
    text = two_box_runs["text-expanded"]
    conds = [m["cond"] for m in root_branches(text)]
    l1r1 = [c for c in conds if c.startswith("L1-R1")]
    # the 24 bins and one decision cut (where P(gap >= W) reaches 0.95)
    assert len(l1r1) == beliefplan.make("two-box").scenario.outcome_bins + 1 == 25, text
    assert l1r1[0].startswith("L1-R1, d < ") and l1r1[-1].startswith("L1-R1, d >= ")
    assert all(re.fullmatch(r"L1-R1, [0-9.]+ <= d < [0-9.]+ m", c) for c in l1r1[1:-1]), l1r1
    _l1_r1_band(l1r1)
    assert conds[25:] == OTHERS


# ----------------------------------------------------------------- plan: JSON
def test_two_box_json_branches_carry_the_condition_fields(two_box_files):
    d = strict_json(two_box_files["compressed"].read_text(encoding="utf-8"))
    assert "policy_graph" not in d  # only with --graph
    nodes = d["nodes"]
    outcomes = nodes[d["root"]]["outcomes"]
    hyps = [o["hypothesis"] for o in outcomes]
    n = hyps.count("L1-R1")
    assert hyps == ["L1-R1"] * n + OTHERS and n >= 3
    assert d["notes"] == []
    kinds = [nodes[o["node"]].get("decision") or "look" for o in outcomes]
    assert kinds[0] == "detour" and kinds[n - 1] == "pass" and set(kinds[1:n - 1]) == {"look"}
    assert kinds[n:] == OTHER_DECISIONS
    for i, o in enumerate(outcomes):
        assert o["variable"] == "d" and o["unit"] == "m" and len(o["interval"]) == 2, o
        if kinds[i] == "look":  # a second look: a decision for every report
            second = nodes[o["node"]]
            assert second["type"] == "decision" and second["action"].startswith("look@")
            assert {nodes[c["node"]]["type"] for c in second["outcomes"]} == {"leaf"}
            assert {c["hypothesis"] for c in second["outcomes"]} == {"L1-R1", *OTHERS}
            assert sum(c["probability"] for c in second["outcomes"]) == pytest.approx(1.0,
                                                                                      abs=1e-9)
    l1r1 = outcomes[:n]
    assert l1r1[0]["interval"][0] == "-inf" and l1r1[-1]["interval"][1] == "inf"
    assert all(p["interval"][1] == q["interval"][0] for p, q in zip(l1r1, l1r1[1:]))
    for o in outcomes[n:]:
        assert o["interval"] == ["-inf", "inf"]  # the other reports decide whatever the gap
    assert sum(o["probability"] for o in outcomes) == pytest.approx(1.0, abs=1e-9)
    expanded = strict_json(two_box_files["expanded"].read_text(encoding="utf-8"))
    bins = expanded["nodes"][expanded["root"]]["outcomes"]
    assert [o["hypothesis"] for o in bins].count("L1-R1") == 25  # 24 bins, one decision cut
    assert d["expected_cost"] == pytest.approx(expanded["expected_cost"], abs=1e-12)


def test_text_and_json_show_the_same_threshold(two_box_runs, two_box_files):
    text = two_box_runs["text"]
    shown = re.search(r"L1-R1, d < ([0-9.]+) m", text)[1]
    d = strict_json(two_box_files["compressed"].read_text(encoding="utf-8"))
    threshold = d["nodes"][d["root"]]["outcomes"][0]["interval"][1]
    assert f"{threshold:.4g}" == shown


def test_json_with_graph_reports_the_compression_exactly(capsys, tmp_path):
    path = tmp_path / "g.dot"
    d = strict_json(run(capsys, "plan", "tiger-reset", "--horizon", "200", "--json",
                        "--graph", str(path)).stdout)
    want = beliefplan.plan(beliefplan.make("tiger-reset"), horizon=200).policy_graph().compression()
    assert d["policy_graph"] == want
    assert d["policy_graph"]["tree_nodes"] > 10**40  # an exact int, far beyond a float's integers
    assert d["policy_graph"]["graph_nodes"] < d["policy_graph"]["plan_nodes"]


# ---------------------------------------------------------------- plan: --graph
def test_graph_dot_is_written(capsys, tmp_path):
    path = tmp_path / "tiger.dot"
    text = run(capsys, "plan", "tiger-reset", "--horizon", "10", "--graph", str(path)).stdout
    dot = path.read_text(encoding="utf-8")
    assert dot.startswith("digraph") and dot.rstrip().endswith("}")
    assert dot.count("->") >= 40
    g = beliefplan.plan(beliefplan.make("tiger-reset"), horizon=10).policy_graph()
    assert (f"size: tree nodes {g.tree_nodes:,}, plan nodes {g.plan_nodes:,}, "
            f"graph nodes {g.graph_nodes:,}") in text
    assert [p.name for p in tmp_path.iterdir()] == ["tiger.dot"]


def test_graph_png_is_written(capsys, tmp_path):
    path = tmp_path / "tiger.png"
    run(capsys, "plan", "tiger", "--horizon", "4", "--graph", str(path))
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC and len(data) > 5000
    assert [p.name for p in tmp_path.iterdir()] == ["tiger.png"]  # no temporary file left


@pytest.mark.parametrize("name, says", [
    ("x.txt", "unknown extension '.txt'"),
    ("x", "unknown extension '(none)'"),
    ("no/such/folder/x.dot", "does not exist"),
])
def test_a_bad_graph_path_is_refused_before_planning(capsys, tmp_path, monkeypatch, name, says):
    built = []

    def never(args):
        built.append(args)
        raise AssertionError("the problem was built")

    monkeypatch.setattr(cli_module, "_problem", never)
    proc = run(capsys, "plan", "tiger", "--graph", str(tmp_path / name))
    assert proc.returncode == 2 and proc.stdout == ""
    assert says in proc.stderr and name.split("/")[-1] in proc.stderr
    assert built == []
    assert list(tmp_path.iterdir()) == []


def test_plot_draws_the_plan_that_is_printed(capsys, tmp_path, monkeypatch):
    drawn = []

    def plot_plan(self, plan, path):
        drawn.append(plan.render(expand=True))
        open(path, "wb").close()

    monkeypatch.setattr(beliefplan.Problem, "plot_plan", plot_plan)
    picture = str(tmp_path / "p.png")
    texts = [run(capsys, "plan", "corridor", "--horizon", "2", "--plot", picture, *extra).stdout
             for extra in ((), ("--expand",))]
    assert [t.startswith(d) for t, d in zip(texts, drawn)] == [True, True]
    assert len(drawn[0].splitlines()) < len(drawn[1].splitlines())  # compressed, then every bin


# ------------------------------------------------------------------- evaluate
def test_evaluate_round_trip_tiger(tmp_path):
    plan_file = tmp_path / "p.json"
    proc = run_main("plan", "tiger", "--horizon", "4", "--json")
    assert_contract(proc, ("plan", "--json"))
    plan_file.write_text(proc.stdout, encoding="utf-8")
    planned = strict_json(proc.stdout)["expected_cost"]
    proc = run_main("evaluate", "tiger", str(plan_file), "--json")
    assert_contract(proc, ("evaluate", "--json"))
    assert proc.returncode == 0, proc.stderr
    ev = strict_json(proc.stdout)
    assert math.isclose(ev["expected_cost"], planned, rel_tol=0, abs_tol=1e-9)
    assert math.isclose(ev["planned_cost"], planned, rel_tol=0, abs_tol=1e-9)
    assert abs(ev["difference"]) <= 1e-9


def test_evaluate_text_names_the_costs_and_their_difference(capsys, tmp_path):
    plan_file = tmp_path / "p.json"
    plan_file.write_text(run(capsys, "plan", "tiger-reset", "--horizon", "6", "--json").stdout,
                         encoding="utf-8")
    text = run(capsys, "evaluate", "tiger-reset", str(plan_file), "--param", "accuracy=0.7").stdout
    want = beliefplan.evaluate(beliefplan.make("tiger-reset", accuracy=0.7), beliefplan.load_plan(plan_file))
    assert f"expected cost   {want.expected_cost:.6g}" in text
    assert f"plan's own cost {want.planned_cost:.6g}" in text
    assert f"difference      {want.difference:+.6g}" in text
    assert want.difference > 0  # a worse ear than planned for costs the plan


@pytest.mark.parametrize("which", ["compressed", "expanded"])
def test_evaluate_round_trip_two_box(capsys, two_box_files, which):
    planned = strict_json(two_box_files[which].read_text(encoding="utf-8"))["expected_cost"]
    ev = strict_json(run(capsys, "evaluate", "two-box", str(two_box_files[which]), "--json").stdout)
    assert math.isclose(ev["expected_cost"], planned, rel_tol=0, abs_tol=1e-9)
    assert abs(ev["difference"]) <= 1e-9


def test_evaluate_two_box_on_another_robot(capsys, two_box_files):
    path = str(two_box_files["compressed"])
    ev = strict_json(run(capsys, "evaluate", "two-box", path, "--param", "robot_width=0.58", "--json").stdout)
    want = beliefplan.evaluate(beliefplan.make("two-box", robot_width=0.58), beliefplan.load_plan(path))
    assert math.isclose(ev["expected_cost"], want.expected_cost, rel_tol=0, abs_tol=1e-9)
    assert ev["planned_cost"] == pytest.approx(want.planned_cost, abs=1e-12)
    assert abs(ev["difference"]) > 1e-6  # another robot width changes what the plan costs


def test_evaluate_bad_input_is_one_line_naming_the_file(capsys, tmp_path):
    good = tmp_path / "good.json"
    good.write_text(run(capsys, "plan", "tiger", "--horizon", "2", "--json").stdout, encoding="utf-8")
    malformed = tmp_path / "malformed.json"
    malformed.write_text('{"nodes": [', encoding="utf-8")
    dangling = tmp_path / "dangling.json"
    dangling.write_text('{"nodes": [{"id": 0, "type": "decision", "action": "listen", '
                        '"outcomes": [{"node": 5}]}]}', encoding="utf-8")
    cases = [
        (("evaluate", "tiger", str(malformed)), "malformed.json"),
        (("evaluate", "tiger", str(dangling)), "dangling.json"),
        (("evaluate", "tiger", str(tmp_path / "missing.json")), "missing.json"),
        (("evaluate", "no-such-domain", str(good)), "unknown domain 'no-such-domain'"),
        (("evaluate", "corridor", str(good)), "'listen' is not available"),  # OutsidePlan
        (("evaluate", "tiger", str(good), "--param", "accuracy=2"), "accuracy"),
        (("evaluate", "tiger"), "PLAN.json"),
    ]
    for argv, says in cases:
        proc = run(capsys, *argv, "--json")
        assert proc.returncode == 2 and proc.stdout == "", argv
        assert says in proc.stderr, (argv, proc.stderr)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dangling.json", "good.json", "malformed.json"]


def test_evaluate_as_a_real_command_keeps_the_contract(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_bytes(b"\xff\xfe not text")
    proc = cli("evaluate", "tiger", str(bad))
    assert_contract(proc, ("evaluate",))
    assert proc.returncode == 2 and "bad.json" in proc.stderr
