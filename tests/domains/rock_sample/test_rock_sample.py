"""The rock-sample domain: the published files, independent known answers, parameters, pictures."""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from parameter_fuzz import assert_refused_by_name_or_planned, inside, wild_parameters

import beliefplan
from beliefplan.errors import InvalidProblem
from domains.pomdp_file import read_model
from domains.rock_sample import LAYOUTS, MAX_STATES, make_rock_sample

MODELS = Path(__file__).resolve().parents[3].parent / "shared" / "pomdp-models"
needs_models = pytest.mark.skipif(not MODELS.is_dir(), reason=f"the standard models are not in {MODELS}")
#: The published files print probabilities with 6 decimals (then renormalized on reading).
FILE_DIGITS = 1e-6


@needs_models
@pytest.mark.parametrize(("n", "k"), [(4, 4), pytest.param(5, 5, marks=pytest.mark.slow)])
def test_the_zmdp_pomdp_files_are_the_domain(n, k):
    """The same states in the same order, transitions, observations, rewards and start."""
    d, f = make_rock_sample(n=n, k=k), read_model(MODELS / f"RockSample_{n}_{k}.pomdp")
    assert d.state_names == f.state_names and d.observation_names == f.observation_names
    names = [[a.name for a in m.actions(m.initial_belief, None)] for m in (d, f)]
    assert names[0] == names[1]
    A, B = d.sparse_arrays(), f.sparse_arrays()
    assert all(abs(x - y).max() == 0.0 for x, y in zip(A.T, B.T))
    assert all(abs(x - y).max() <= FILE_DIGITS for x, y in zip(A.O, B.O))
    np.testing.assert_array_equal(A.C, B.C)
    np.testing.assert_array_equal(A.start, B.start)
    assert A.discount == B.discount == 0.95


def _lumping(n_file: int, n_domain: int) -> sp.csr_matrix:
    """The 0/1 map from the .pomdpx's flat states to the domain's: the exit times any rocks -> ``st``."""
    phi = np.minimum(np.arange(n_file), n_domain - 1)
    return sp.csr_matrix((np.ones(n_file), (np.arange(n_file), phi)), shape=(n_file, n_domain))


def _assert_lumps_to(file_model, domain) -> None:
    """The file's model lumps exactly onto the domain's (a bisimulation): T_file P = P T_domain,
    O_file = P O_domain, C_file = P C_domain, P' b_file = b_domain."""
    A, B = domain.sparse_arrays(), file_model.sparse_arrays()
    P = _lumping(B.n_states, A.n_states)
    configs = 2 ** len(domain.rocks)
    assert B.n_states == (domain.n**2 + 1) * configs and A.n_states == domain.n**2 * configs + 1
    for tf, td in zip(B.T, A.T):
        assert abs(tf @ P - P @ td).max() == 0.0
    for of, od in zip(B.O, A.O):
        assert abs(of - P @ od).max() <= FILE_DIGITS
    np.testing.assert_array_equal(B.C, (P @ A.C.T).T)
    np.testing.assert_array_equal(P.T @ B.start, A.start)
    # the names agree where both name a cell: s<x><y>, then the rocks bad/good as bits
    for s in (0, 1, 2**len(domain.rocks), A.n_states - 2):
        name = file_model.state_names[s].split(",")
        bits = "".join("1" if v == "good" else "0" for v in name[1:])
        assert domain.state_names[s] == name[0] + bits


@needs_models
def test_the_appl_rocksample_7_8_is_the_domain():
    _assert_lumps_to(read_model(MODELS / "RockSample_7_8.pomdpx"), make_rock_sample(n=7, k=8))


@needs_models
@pytest.mark.slow
def test_the_appl_rocksample_11_11_is_the_domain_but_its_check_of_rock_10():
    f = read_model(MODELS / "RockSample_11_11.pomdpx")
    _assert_lumps_to(f, make_rock_sample(n=11, k=11, checks=[*range(10), 1]))
    plain = make_rock_sample(n=11, k=11)
    A, B = plain.sparse_arrays(), f.sparse_arrays()
    P = _lumping(B.n_states, A.n_states)
    differs = [a for a, (of, od) in enumerate(zip(B.O, A.O)) if abs(of - P @ od).max() > FILE_DIGITS]
    assert differs == [4 + 10]  # ac10 only


# ---------------------------------------------------------------- independent answers
def test_the_sensor_follows_the_half_efficiency_distance():
    """P(ogood | good) = (1 + eta) / 2 with eta = 2^(-d/d0): at d = d0 the sensor is right 3/4 of the time."""
    p = make_rock_sample(n=5, k=1, rocks=[[4, 2]], start=[0, 2], half_efficiency=4.0)
    A = p.sparse_arrays()
    good = p.state_names.index("s021")  # at (0, 2), the rock good: distance 4
    bad = p.state_names.index("s020")
    check = 4
    assert A.O[check][good].toarray()[0].tolist() == pytest.approx([0.75, 0.25], abs=1e-15)
    assert A.O[check][bad].toarray()[0].tolist() == pytest.approx([0.25, 0.75], abs=1e-15)
    zmdp = make_rock_sample(n=4, k=4)
    assert zmdp.half_efficiency == pytest.approx(math.log(2.0))  # eta = exp(-d), zmdp's (4, 4)
    s = zmdp.state_names.index("s021000")  # (0, 2), rock 0 at (3, 1) good: d = sqrt(10)
    eta = math.exp(-math.sqrt(10.0))
    assert zmdp.sparse_arrays().O[4][s].toarray()[0, 0] == pytest.approx((1 + eta) / 2, abs=1e-15)


@pytest.mark.parametrize("n", [1, 2, 3, 5])
def test_without_rocks_the_value_is_the_discounted_exit(n):
    """No rocks: the best plan walks east; n steps to leave from x = 0, worth 10 g^(n-1)."""
    p = make_rock_sample(n=n, k=0, rocks=[], start=[0, 0])
    for h in (n - 1, n, n + 1):
        plan = beliefplan.plan(p, horizon=h)
        want = 10.0 * 0.95 ** (n - 1) if h >= n else 0.0
        assert plan.expected_reward == pytest.approx(want, abs=1e-12)


def test_sampling_a_rock_next_to_the_start_is_worth_its_chance():
    """One rock on the start cell: sample now, +10 or -10 with 1/2 each, or check first (exact, h = 2)."""
    p = make_rock_sample(n=3, k=1, rocks=[[0, 1]], start=[0, 1], half_efficiency=1e6)
    # with a perfect-ish sensor (d = 0: eta = 1): check, then sample only if good, then ... h = 2
    plan = beliefplan.plan(p, horizon=2)
    assert plan.first_action.name == "ac0"
    assert plan.expected_reward == pytest.approx(0.95 * 0.5 * 10.0, abs=1e-9)


def test_the_model_is_stochastic_and_the_end_absorbs():
    p = make_rock_sample(n=4, k=4)
    A = p.sparse_arrays()
    st_ = A.n_states - 1
    for a in range(A.n_actions):
        np.testing.assert_allclose(np.asarray(A.T[a].sum(axis=1)).ravel(), 1.0, atol=1e-15)
        assert A.T[a][st_].toarray()[0, st_] == 1.0 and A.C[a, st_] == 0.0
    assert A.observed is not None and A.observed[st_] == 16 and A.n_observed == 17


# ---------------------------------------------------------------- parameters
@pytest.mark.parametrize(
    ("kw", "words"),
    [
        (dict(n=0), "n must be a whole number in [1, 40]"),
        (dict(n=2.5), "n must be a whole number"),
        (dict(k=-1), "k must be a whole number"),
        (dict(n=6, k=6), "no published layout for n=6, k=6"),
        (dict(n=4, k=2, rocks=[[0, 0]]), "rocks must list k=2 cells"),
        (dict(n=4, k=2, rocks=[[0, 0], [0, 0]]), "two rocks on one cell"),
        (dict(n=4, k=1, rocks=[[4, 0]]), "rocks must be a whole number in [0, 3]"),
        (dict(n=4, k=1, rocks=[[1, 2, 3]]), "rocks must be a cell [x, y]"),
        (dict(start=[9, 9]), "start must be a whole number in [0, 6]"),
        (dict(half_efficiency=0), "half_efficiency must be a finite number in (0, 1e+06]"),
        (dict(discount=1.5), "discount must be a finite number in (0, 1]"),
        (dict(n=40, k=11, rocks=[[i, i] for i in range(11)]), "make 3,276,801 states, more than the limit"),
        (dict(checks=[0] * 7), "checks must list k=8 rock numbers"),
        (dict(checks=[9] * 8), "checks must be a whole number in [0, 7]"),
    ],
)
def test_bad_parameters_are_refused_in_one_line(kw, words):
    with pytest.raises(InvalidProblem) as info:
        make_rock_sample(**kw)
    assert str(info.value).startswith("rock-sample: ") and words in str(info.value), str(info.value)
    assert "\n" not in str(info.value)


def test_the_size_limit_is_checked_before_anything_is_built():
    import time

    assert 40**2 * 2**11 + 1 > MAX_STATES
    t0 = time.perf_counter()
    with pytest.raises(InvalidProblem, match="more than the limit"):
        make_rock_sample(n=40, k=11, rocks=[[i, i] for i in range(11)])
    assert time.perf_counter() - t0 < 0.1


_RANGES = {"n": inside(1, 4, integer=True), "half_efficiency": inside(1e-3, 1e6),
           "discount": inside(1e-3, 1.0)}


@settings(max_examples=15, deadline=None)
@given(wild_parameters(_RANGES))
def test_any_parameters_are_refused_by_name_or_plan_to_a_finite_cost(params):
    n = params.get("n", 4)
    rocks = [[0, 0]] if isinstance(n, int) and not isinstance(n, bool) and 1 <= n <= 40 else None
    build = functools.partial(make_rock_sample, k=1, rocks=rocks) if rocks else functools.partial(
        make_rock_sample, k=1)
    assert_refused_by_name_or_planned("rock-sample", build, params)


def test_the_standard_layouts_are_registered_and_load():
    for (n, k), (start, rocks, _) in LAYOUTS.items():
        if n * n * 2**k > 100_000:
            continue
        p = beliefplan.make("rock-sample", n=n, k=k)
        assert p.n_states == n * n * 2**k + 1 and p.rocks == rocks and p.start_cell == start


# ---------------------------------------------------------------- pictures
@pytest.mark.slow
def test_the_picture_shows_the_grid_and_the_first_steps(tmp_path):
    p = make_rock_sample(n=4, k=4)
    out = tmp_path / "rs.png"
    p.plot_plan(beliefplan.plan(p, horizon=2), str(out))
    assert out.stat().st_size > 10_000


def test_the_command_line_draws_it(tmp_path, capsys):
    from beliefplan.cli import main

    out = tmp_path / "rs.png"
    assert main(["plan", "rock-sample", "--param", "n=4", "--param", "k=4", "--horizon", "1",
                 "--plot", str(out)]) == 0
    assert out.exists() and "picture written" in capsys.readouterr().out
    assert main(["plan", "rock-sample", "--param", "n=0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "rock-sample: n must be" in err
