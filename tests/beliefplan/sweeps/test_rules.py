"""Planning rules fitted to sweeps (beliefplan.sweeps.rules), their pictures and the ``rules`` command."""

# Relaxed for now (issue 20 part 5): this test reaches domain attributes and optional fields of
# objects the API types broadly (a registry Problem, a plan's X | None); its asserts check them.
# mypy: disable-error-code="arg-type,operator"
from __future__ import annotations

import dataclasses
import itertools
import json
import math
import os

import numpy as np
import pytest

import beliefplan
from beliefplan.errors import InvalidProblem, ParseError
from beliefplan.plans.io import plan_from_dict
from beliefplan.sweeps.rules import Rules, fit_rules, pattern_counts, read_sweep, regret
from beliefplan.sweeps.run import plan_situation
from beliefplan.sweeps.store import SPEC_FILE, append_row, read_rows

pytest.importorskip("sklearn")

HORIZON = 2
LISTEN_COSTS = [0.5, 2.0, 5.0, 9.0, 14.0, 20.0, 28.0, 40.0]
PRIORS = [0.05, 0.2, 0.35, 0.5, 0.65, 0.8, 0.95]


def _rows(domain: str, grid: dict[str, list], horizon: int = HORIZON) -> list[dict]:
    names = list(grid)
    return [plan_situation(domain, dict(zip(names, values)), horizon=horizon)
            for values in itertools.product(*(grid[n] for n in names))]


@pytest.fixture(scope="module")
def tiger_rows() -> list[dict]:
    rows = _rows("tiger", {"listen_cost": LISTEN_COSTS, "prior_left": PRIORS})
    rows.append(plan_situation("tiger", {"listen_cost": 1.0, "prior_left": 1.5}, horizon=HORIZON))
    return rows


META = {"domain": "tiger", "scenario": None, "horizon": HORIZON}


@pytest.fixture(scope="module")
def tiger_rules(tiger_rows: list[dict]) -> Rules:
    return fit_rules(tiger_rows, META, max_depth=3, test_fraction=0.25, seed=1)


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory: pytest.TempPathFactory, tiger_rows: list[dict]) -> str:
    folder = tmp_path_factory.mktemp("sweep")
    with open(folder / SPEC_FILE, "w", encoding="utf-8") as fh:
        json.dump(META, fh)
    with open(folder / "rows.jsonl", "w", encoding="utf-8") as fh:
        for r in tiger_rows:
            append_row(fh, r)
    return str(folder)


# ------------------------------------------------------------------ patterns
def test_pattern_counts_count_ok_rows_with_an_example_each(tiger_rows: list[dict]) -> None:
    counts = pattern_counts(tiger_rows)
    ok = [r for r in tiger_rows if r["status"] == "ok"]
    assert len(ok) == len(tiger_rows) - 1  # prior_left=1.5 is an error row, left out
    assert sum(c.count for c in counts) == len(ok)
    assert [c.count for c in counts] == sorted((c.count for c in counts), reverse=True)
    by_id = {r["id"]: r for r in ok}
    for c in counts:
        assert by_id[c.example_id]["pattern"] == c.pattern
        assert c.example_params == by_id[c.example_id]["params"]
    assert {"open-left", "open-right"} <= {c.pattern for c in counts}
    json.dumps([c.to_dict() for c in counts], allow_nan=False)


# ------------------------------------------------------------------ fitting
def test_tree_walk_agrees_with_scikit_learn(tiger_rows: list[dict]) -> None:
    from sklearn.tree import DecisionTreeClassifier

    rules = fit_rules(tiger_rows, META, max_depth=4, test_fraction=0.0, seed=0)
    ok = sorted((r for r in tiger_rows if r["status"] == "ok"), key=lambda r: r["id"])
    X = np.array([[r["params"][k] for k in rules.parameters] for r in ok])
    clf = DecisionTreeClassifier(max_depth=4, random_state=0).fit(X, [r["pattern"] for r in ok])
    # on the training points and on a fine mesh, thresholds included
    gx, gy = np.meshgrid(np.linspace(0, 45, 91), np.linspace(0, 1, 81))
    mesh = np.column_stack([gx.ravel(), gy.ravel()])
    thresholds = [n["threshold"] for n in rules.tree if "threshold" in n]
    edges = np.array([[t, t] for t in thresholds])
    for pts in (X, mesh, edges):
        assert list(rules.predict_many(pts)) == list(clf.predict(pts))
    assert [rules.predict(dict(zip(rules.parameters, p))) for p in X] == list(clf.predict(X))
    assert rules.accuracy["train"] == pytest.approx(clf.score(X, [r["pattern"] for r in ok]))


def test_fit_reports_accuracy_regret_and_timing(tiger_rules: Rules) -> None:
    r = tiger_rules
    assert r.parameters == ("listen_cost", "prior_left")
    assert r.accuracy["n_train"] + r.accuracy["n_test"] == len(LISTEN_COSTS) * len(PRIORS)
    assert r.accuracy["n_test"] == round(0.25 * len(LISTEN_COSTS) * len(PRIORS))
    assert 0.0 <= r.accuracy["test"] <= 1.0
    assert r.options["skipped"] == 1
    reg = r.regret
    assert reg.situations == r.accuracy["n_test"] and reg.evaluated + reg.failed == reg.situations
    assert reg.failed == 0  # tiger plans fit every tiger problem
    assert reg.min >= -1e-9 and reg.max >= reg.mean >= 0.0  # the held-out optima are exact
    # a tiger plan has no thresholds: one of the right pattern is the situation's optimal policy
    assert all(abs(row.regret) <= 1e-9 for row in reg.rows if row.predicted == row.pattern)
    for key in ("lookup_median", "planning_median", "speedup_median"):
        assert r.timing[key] > 0
    assert "|---" in r.text() and "class:" in r.text()


def test_fit_is_reproducible_by_seed(tiger_rows: list[dict], tiger_rules: Rules) -> None:
    again = fit_rules(tiger_rows, META, max_depth=3, test_fraction=0.25, seed=1)
    assert again.tree == tiger_rules.tree and again.text() == tiger_rules.text()
    other = fit_rules(tiger_rows, META, max_depth=3, test_fraction=0.25, seed=2)
    held = {row.id for row in tiger_rules.regret.rows}
    assert held != {row.id for row in other.regret.rows}


def test_regret_is_zero_where_the_rule_gives_a_situation_its_own_plan(tiger_rows: list[dict]) -> None:
    rules = fit_rules(tiger_rows, META, max_depth=3, test_fraction=0.25, seed=0)
    train_ids = {s["id"] for s in rules.situations}
    own = [r for r in tiger_rows if r["id"] in train_ids and rules.nearest(r["params"])["id"] == r["id"]]
    assert len(own) >= 10
    summary = regret(rules, own)
    assert summary.evaluated == len(own) and summary.failed == 0
    assert max(abs(row.regret) for row in summary.rows) <= 1e-9
    assert summary.share_positive == 0.0


def test_a_separable_sweep_is_learnt_exactly() -> None:
    # tiger at an even prior, horizon 2: listen while listening is cheap, open a door beyond ~26.5
    rows = sorted(_rows("tiger", {"listen_cost": [float(c) for c in range(1, 61, 3)]}),
                  key=lambda r: r["params"]["listen_cost"])
    patterns = [r["pattern"] for r in rows]
    change = next(i for i in range(1, len(rows)) if patterns[i] != patterns[i - 1])
    assert len(set(patterns)) == 2 and len(set(patterns[:change])) == len(set(patterns[change:])) == 1
    edge = {rows[change - 1]["id"], rows[change]["id"]}
    checked = 0
    for seed in range(12):
        rules = fit_rules(rows, META, max_depth=2, test_fraction=0.3, seed=seed)
        assert rules.accuracy["train"] == 1.0
        if not edge <= {s["id"] for s in rules.situations}:
            continue  # held out between the training points next to the change, it may fall either way
        checked += 1
        assert rules.accuracy["test"] == 1.0
        assert rules.regret.evaluated == rules.accuracy["n_test"] > 0
        assert rules.regret.max <= 1e-9  # a plan of the same pattern is optimal throughout its region
    assert checked >= 2


def test_a_failed_evaluation_is_counted_never_hidden(tiger_rows: list[dict], tiger_rules: Rules) -> None:
    bad = {"problem": "tiger", "expected_cost": 0.0, "root": 0,
           "nodes": [{"id": 0, "type": "decision", "action": "jump", "target": None, "pose": None,
                      "horizon": 1, "expected_cost": 0.0, "action_cost": 0.0,
                      "outcomes": [{"probability": 1.0, "label": "any", "node": 1}]},
                     {"id": 1, "type": "leaf", "decision": "open-left", "reason": "decided", "pose": None,
                      "horizon": 0, "expected_cost": 0.0}]}
    doctored = dataclasses.replace(tiger_rules, situations=tuple({**s, "plan": bad}
                                                                 for s in tiger_rules.situations))
    some = [r for r in tiger_rows if r["status"] == "ok"][:5]
    summary = regret(doctored, some)
    assert summary.failed == 5 and summary.evaluated == 0 and summary.mean is None
    assert "jump" in summary.rows[0].error and "5 failed" in summary.text()
    assert summary.to_dict()["failures"][0]["id"] == some[0]["id"]


def test_fit_refuses_what_it_cannot_fit(tiger_rows: list[dict]) -> None:
    with pytest.raises(InvalidProblem, match="no ok rows"):
        fit_rules([r for r in tiger_rows if r["status"] != "ok"], META)
    with pytest.raises(InvalidProblem, match="names no domain"):
        fit_rules(tiger_rows, {})
    with pytest.raises(InvalidProblem, match="test_fraction"):
        fit_rules(tiger_rows, META, test_fraction=1.0)
    odd = [dict(r, params={**r["params"], "name": f"n{i}"}) for i, r in enumerate(tiger_rows[:4])]
    with pytest.raises(InvalidProblem, match="'name' varies and is not a number"):
        fit_rules(odd, META)


# ------------------------------------------------------------------ round trip
def test_save_load_round_trip_gives_the_same_rules(tmp_path, tiger_rows: list[dict],
                                                   tiger_rules: Rules) -> None:
    path = tmp_path / "rules.json"
    tiger_rules.save(path)
    with open(path, encoding="utf-8") as fh:
        data = json.load(fh, parse_constant=lambda c: pytest.fail(f"not strict JSON: {c}"))
    assert data["domain"] == "tiger" and data["horizon"] == HORIZON and data["scenario"] is None
    assert [f for f in os.listdir(tmp_path)] == ["rules.json"]  # nothing half-written left over
    back = Rules.load(path)
    assert back.text() == tiger_rules.text()
    assert back.to_dict() == json.loads(json.dumps(tiger_rules.to_dict()))
    pts = [r["params"] for r in tiger_rows if r["status"] == "ok"]
    pts += [{"listen_cost": c, "prior_left": p}
            for c in np.linspace(0, 50, 11) for p in np.linspace(0, 1, 11)]
    for p in pts:
        assert back.predict(p) == tiger_rules.predict(p)
        assert back.nearest(p)["id"] == tiger_rules.nearest(p)["id"]
    for pc in back.patterns:
        if pc["train"]:
            assert back.situations[pc["example_situation"]]["pattern"] == pc["pattern"]


def test_apply_gives_a_plan_that_evaluates_on_its_situation(tiger_rules: Rules) -> None:
    params = {"listen_cost": 3.0, "prior_left": 0.45}
    plan = tiger_rules.plan_for(params)
    ev = beliefplan.evaluate(beliefplan.make("tiger", **params), plan)
    assert math.isfinite(ev.expected_cost)
    optimum = beliefplan.plan(beliefplan.make("tiger", **params), horizon=HORIZON).expected_cost
    assert ev.expected_cost >= optimum - 1e-9
    assert tiger_rules.predict(params) == tiger_rules.nearest(params)["pattern"]


def test_lookups_refuse_missing_unknown_and_odd_params(tiger_rules: Rules) -> None:
    with pytest.raises(InvalidProblem, match="missing parameter 'prior_left'"):
        tiger_rules.predict({"listen_cost": 1.0})
    with pytest.raises(InvalidProblem, match="no parameter 'speed'"):
        tiger_rules.predict({"listen_cost": 1.0, "prior_left": 0.5, "speed": 2})
    with pytest.raises(InvalidProblem, match="finite number"):
        tiger_rules.plan_for({"listen_cost": "cheap", "prior_left": 0.5})


def test_load_refuses_what_is_not_a_rules_file(tmp_path) -> None:
    p = tmp_path / "x.json"
    p.write_text('{"format": "something else"}')
    with pytest.raises(ParseError, match="not a rules file"):
        Rules.load(p)
    p.write_text("{")
    with pytest.raises(ParseError, match="not JSON"):
        Rules.load(p)
    with pytest.raises(ParseError, match="cannot read"):
        Rules.load(tmp_path / "missing.json")


def test_read_sweep_gives_the_rows_and_metadata(sweep_dir: str, tiger_rows: list[dict]) -> None:
    rows, meta = read_sweep(sweep_dir)
    assert meta["domain"] == "tiger" and len(rows) == len(tiger_rows) == len(read_rows(sweep_dir))
    with pytest.raises(ParseError, match="no sweep.json"):
        read_sweep(os.path.dirname(sweep_dir))


# ------------------------------------------------------------------ pictures
def _is_png(path) -> bool:
    with open(path, "rb") as fh:
        return fh.read(8) == b"\x89PNG\r\n\x1a\n"


def test_pictures_are_written(tmp_path, tiger_rows: list[dict], tiger_rules: Rules) -> None:
    from beliefplan.sweeps.plots import cost_curve, phase_diagram

    phase = tmp_path / "phase.png"
    phase_diagram(tiger_rows, "prior_left", "listen_cost", rules=tiger_rules, path=phase, mesh=120)
    curve = tmp_path / "curve.png"
    cost_curve(tiger_rows, "listen_cost", rules=tiger_rules, path=curve)
    for p in (phase, curve):
        assert _is_png(p) and os.path.getsize(p) > 10_000
    with pytest.raises(InvalidProblem, match="--y 'speed' is not a numeric parameter"):
        phase_diagram(tiger_rows, "prior_left", "speed")
    assert sorted(os.listdir(tmp_path)) == ["curve.png", "phase.png"]


# ------------------------------------------------------------------ the command
def _run(capsys, *args: str) -> tuple[int, str, str]:
    from beliefplan.cli import main

    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def _strict(text: str):
    return json.loads(text, parse_constant=lambda c: pytest.fail(f"not strict JSON: {c}"))


def test_cli_fit_show_apply(capsys, tmp_path, sweep_dir: str) -> None:
    out_path = str(tmp_path / "rules.json")
    code, out, err = _run(capsys, "rules", "fit", sweep_dir, "--out", out_path, "--max-depth", "3",
                          "--seed", "1", "--json")
    assert code == 0, err
    fitted = _strict(out)
    assert fitted["parameters"] == ["listen_cost", "prior_left"] and "situations" not in fitted
    assert fitted["regret"]["situations"] == fitted["accuracy"]["n_test"]
    assert Rules.load(out_path).text() == fitted["rules_text"]

    code, out, err = _run(capsys, "rules", "show", out_path)
    assert code == 0, err
    assert "patterns (" in out and "accuracy:" in out and "regret over" in out and "rule lookup" in out
    code, out, err = _run(capsys, "rules", "show", out_path, "--json")
    assert code == 0 and _strict(out)["rules_text"] == fitted["rules_text"]

    code, out, err = _run(capsys, "rules", "apply", out_path, "--param", "listen_cost=3",
                          "--param", "prior_left=0.45", "--json", "--evaluate")
    assert code == 0, err
    applied = _strict(out)
    assert applied["pattern"] == Rules.load(out_path).predict({"listen_cost": 3, "prior_left": 0.45})
    plan = plan_from_dict(applied["plan"])
    ev = beliefplan.evaluate(beliefplan.make("tiger", listen_cost=3, prior_left=0.45), plan)
    assert math.isfinite(ev.expected_cost)
    assert applied["evaluation"]["expected_cost"] == pytest.approx(ev.expected_cost)
    code, out, err = _run(capsys, "rules", "apply", out_path, "--param", "listen_cost=3",
                          "--param", "prior_left=0.45")
    assert code == 0 and out.startswith("pattern: ") and "plan for tiger" in out


@pytest.mark.parametrize("args, message", [
    (("apply", "{rules}", "--param", "listen_cost=3"), "missing parameter 'prior_left'"),
    (("apply", "{rules}", "--param", "listen_cost=3", "--param", "prior_left=0.5", "--param", "x=1"),
     "no parameter 'x'"),
    (("apply", "{rules}", "--param", "listen_cost"), "key=value"),
    (("apply", "{tmp}/none.json", "--param", "listen_cost=3"), "cannot read the rules"),
    (("fit", "{sweep}", "--out", "{tmp}/no/such/folder/r.json"), "does not exist"),
    (("fit", "{sweep}", "--out", "{tmp}/r.json", "--test-fraction", "1.5"), "[0, 1)"),
    (("fit", "{sweep}", "--out", "{tmp}/r.json", "--max-depth", "0"), ">= 1"),
    (("fit", "{tmp}/nowhere", "--out", "{tmp}/r.json"), "no such sweep"),
    (("plot", "{sweep}", "--x", "speed", "--out", "{tmp}/p.png"), "not a numeric parameter"),
    (("plot", "{sweep}", "--x", "listen_cost", "--out", "{tmp}/p.nope"), "unknown picture format"),
    (("plot", "{sweep}", "--x", "listen_cost", "--y", "listen_cost", "--out", "{tmp}/p.png"), "different"),
    (("show",), "RULES.json"),
])
def test_cli_bad_input_is_one_line_exit_2(capsys, tmp_path, sweep_dir: str, tiger_rules: Rules,
                                          args: tuple[str, ...], message: str) -> None:
    rules_path = tmp_path / "rules.json"
    tiger_rules.save(rules_path)
    argv = [a.format(rules=rules_path, sweep=sweep_dir, tmp=tmp_path) for a in args]
    before = set(os.listdir(tmp_path))
    code, out, err = _run(capsys, "rules", *argv)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("beliefplan") and message in lines[0], err
    assert "Traceback" not in err and "Error:" not in err
    assert set(os.listdir(tmp_path)) == before  # nothing written, not even half


def test_cli_plot(capsys, tmp_path, sweep_dir: str, tiger_rules: Rules) -> None:
    rules_path = tmp_path / "rules.json"
    tiger_rules.save(rules_path)
    phase = tmp_path / "phase.png"
    code, out, err = _run(capsys, "rules", "plot", sweep_dir, "--rules", str(rules_path), "--x", "prior_left",
                          "--y", "listen_cost", "--out", str(phase))
    assert code == 0, err
    curve = tmp_path / "curve.png"
    code, out, err = _run(capsys, "rules", "plot", sweep_dir, "--x", "listen_cost", "--out", str(curve))
    assert code == 0, err
    for p in (phase, curve):
        assert _is_png(p) and os.path.getsize(p) > 10_000
