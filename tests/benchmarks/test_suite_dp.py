"""The dp benchmark suite's plain DP: its own .pomdp reader and its values agree with beliefplan."""

from __future__ import annotations

import numpy as np
import pytest

import beliefplan
from benchmarks import plain_dp, plain_reader, suite_dp
from benchmarks.profiles import PROFILES
from benchmarks.suites import Context

DATA = suite_dp.DATA


def _agree(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-9 * max(1.0, abs(a), abs(b))


def test_reader_on_tiger() -> None:
    p = plain_reader.read(DATA / "tiger.95.POMDP")
    assert p.name == "tiger.95" and p.shape == (2, 3, 2) and p.rewards and p.discount == 0.95
    np.testing.assert_allclose(p.start, [0.5, 0.5])
    np.testing.assert_allclose(p.T[2], np.eye(2))  # listen: identity
    np.testing.assert_allclose(p.T[0], 0.5)  # open-left: uniform
    np.testing.assert_allclose(p.O[2], [[0.85, 0.15], [0.15, 0.85]])
    np.testing.assert_allclose(p.C, [[100.0, -10.0], [-10.0, 100.0], [1.0, 1.0]])  # C = -r


def test_reader_forms_wildcards_and_overrides() -> None:
    text = """
    discount: 0.9
    values: cost
    states: a b c
    actions: 2
    observations: x y
    start exclude: c
    T: * identity
    T: 1 : a
    0.0 0.5 0.5
    T: 1 : b : c 1.0
    T: 1 : b : b 0.0
    O: * uniform
    O: 0 : c : x 1.0
    O: 0 : c : y 0.0
    R: * : * : * : * 2     # every (a, s, s', o)
    R: 1 : a : *
    4 6
    R: 0 : c
    1 1
    1 1
    3 5
    """
    p = plain_reader.parse(text)
    np.testing.assert_allclose(p.start, [0.5, 0.5, 0.0])
    np.testing.assert_allclose(p.T[1], [[0.0, 0.5, 0.5], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(p.O[0, 2], [1.0, 0.0])
    assert not p.rewards
    # r(1, a) = sum_{s'} T sum_o O R = 0.5 * (4 + 6) / 2 * 2 (two next states with O uniform)
    assert p.C[1, 0] == pytest.approx(5.0)
    # r(0, c): stays in c (identity), sees x surely, R[0, c, c, x] = 3
    assert p.C[0, 2] == pytest.approx(3.0)
    assert p.C[0, 0] == pytest.approx(2.0)


def test_reader_rejects_a_missing_row() -> None:
    with pytest.raises(ValueError, match="expected a number"):
        plain_reader.parse("discount: 1\nstates: 2\nactions: 1\nobservations: 1\nT: * : 1\n"
                       "O: * uniform\n")


@pytest.mark.parametrize(("name", "horizons"), [
    ("tiger.95.POMDP", (1, 2, 3, 6)), ("bridge-repair.POMDP", (1, 2)), ("cheese.95.POMDP", (3,)),
    ("ejs2.POMDP", (4,)),
])
def test_values_agree_with_beliefplan_on_files(name: str, horizons: tuple[int, ...]) -> None:
    bp, pp = suite_dp.file_problem(name)
    for h in horizons:
        plan = beliefplan.plan(bp, horizon=h)
        r = plain_dp.solve(pp, h)
        assert _agree(r.cost, plan.expected_cost), (name, h, r.cost, plan.expected_cost)
        # the same distinct beliefs where branch-and-bound skips none
        full = beliefplan.plan(bp, horizon=h, branch_and_bound=False)
        assert r.nodes == full.stats.nodes_expanded
        assert plan.stats.nodes_expanded <= full.stats.nodes_expanded


def test_values_agree_with_beliefplan_on_a_random_problem() -> None:
    bp, pp = suite_dp.random_problem(6, 2, 2, seed=7)
    for h in (1, 3):
        assert _agree(plain_dp.solve(pp, h).cost, beliefplan.plan(bp, horizon=h).expected_cost)


def test_tiger_file_is_tiger_reset() -> None:
    pp = plain_reader.read(DATA / "tiger.95.POMDP")
    v = beliefplan.plan(beliefplan.make("tiger-reset"), horizon=5).expected_reward
    assert plain_dp.solve(pp, 5).value == pytest.approx(v, rel=1e-12)


def test_tiny_suite_run_agrees() -> None:
    res = suite_dp.run(Context(profile=PROFILES["tiny"], out=None))  # type: ignore[arg-type]
    assert res["data"]["problems"] and all(d["agree"] for d in res["data"]["problems"])
    assert len(res["tables"][0]["rows"]) == len(res["data"]["problems"])
    peer = res["data"]["pomdp_py"]
    assert "skipped" in peer or peer["agree"]
