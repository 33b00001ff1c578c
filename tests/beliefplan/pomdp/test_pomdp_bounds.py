"""Admissibility of the informed alpha-vector bounds (beliefplan.pomdp.bounds).

The exact value is computed here by an independent brute-force recursion over
beliefs (no planner code), checked against the exhaustive planner, and the
bounds are checked against it: QMDP <= FIB <= V <= blind-policy upper bound,
per-action FIB vectors below the exact Q-values, and the converged-tail reuse
still admissible when the convergence tolerance is made coarse on purpose.
"""

# Relaxed for now (issue 20 part 5): this test reaches domain attributes and optional fields of
# objects the API types broadly (a registry Problem, a plan's X | None); its asserts check them.
# mypy: disable-error-code="attr-defined"
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from strategies import POMDPSpec, pomdp_specs, prob_vectors

import beliefplan
from beliefplan import DiscreteBelief, InvalidProblem
from beliefplan.pomdp.bounds import AlphaBounds, bounds_for, informed_bounds

H_MAX = 4


# ------------------------------------------------------------ brute force
def exact_q(spec: POMDPSpec, b: np.ndarray, h: int) -> tuple[float, list[float]]:
    """(V_h(b), [Q_h(b, a) for each action]) by brute force over the full belief tree.

    Vectorized by depth: the beliefs of depth j form an (n_j, S) matrix, each
    node has A * Z children (zero-probability ones carry weight 0).
    """
    T = np.array(spec.T)
    O = np.array(spec.O)  # noqa: E741
    C = np.array(spec.C)
    D = None if spec.D is None else np.array(spec.D)
    g = spec.discount
    n_a, n_s, n_z = O.shape
    levels = [np.asarray(b, dtype=float)[None, :]]
    probs = []
    for _ in range(h):
        cur = levels[-1]
        pred = np.einsum("ns,ast->nat", cur, T)  # (n, A, S')
        joint = pred[:, :, None, :] * np.transpose(O, (0, 2, 1))[None]  # (n, A, Z, S')
        p = joint.sum(axis=3)
        post = joint / np.where(p > 0.0, p, 1.0)[..., None]
        probs.append(p)
        levels.append(post.reshape(-1, n_s))

    def dec(bel: np.ndarray) -> np.ndarray:
        return np.full(len(bel), np.inf) if D is None else (bel @ D.T).min(axis=1)

    value = np.zeros(len(levels[-1])) if D is None else dec(levels[-1])
    q = np.zeros((1, 0))
    for j in range(h - 1, -1, -1):
        cur = levels[j]
        future = (probs[j] * value.reshape(len(cur), n_a, n_z)).sum(axis=2)
        q = cur @ C.T + g * future  # (n_j, A)
        value = np.minimum(dec(cur), q.min(axis=1))
    return float(value[0]), [float(v) for v in q[0]]


def _bounds(spec: POMDPSpec, horizon: int, **kw: object) -> AlphaBounds:
    return informed_bounds(spec.T, spec.O, spec.C, spec.D, spec.discount, horizon, **kw)  # type: ignore[arg-type]


def _tol(spec: POMDPSpec, h: int) -> float:
    scale = max(np.abs(np.array(spec.C)).max(), 0.0 if spec.D is None else np.abs(np.array(spec.D)).max())
    return 1e-7 * (1.0 + scale * (h + 1))


small_pomdps = pomdp_specs(states=(2, 5), actions=(1, 3), observations=(1, 3))


# ------------------------------------------------------------ properties
@given(spec=small_pomdps, data=st.data())
def test_qmdp_fib_exact_upper_chain(spec: POMDPSpec, data: st.DataObject) -> None:
    fib = _bounds(spec, H_MAX)
    qmdp = _bounds(spec, H_MAX, method="qmdp")
    n = spec.n_states
    beliefs = [np.array(spec.start), np.array(data.draw(prob_vectors(n=n), label="belief"))]
    for b in beliefs:
        for h in range(H_MAX + 1):
            v, qs = exact_q(spec, b, h)
            lo_q, lo_f, up = qmdp.lower(b, h), fib.lower(b, h), fib.upper(b, h)
            assert lo_q <= lo_f + 1e-12 * (1 + abs(lo_f)), (h, lo_q, lo_f)
            assert lo_f <= v, (h, lo_f, v)
            assert v <= up, (h, v, up)
            if h:
                assert np.all(fib.action_lower(b, h) <= np.array(qs)), (h, fib.action_lower(b, h), qs)
                assert np.all(qmdp.action_lower(b, h) <= fib.action_lower(b, h) + 1e-9)
        np.testing.assert_allclose(
            fib.lower_many(np.vstack(beliefs), 2), [fib.lower(x, 2) for x in beliefs], rtol=1e-12,
            atol=1e-14 * (1.0 + _tol(spec, 2) / 1e-7),  # a value near 0 differs in its last bits
        )
        np.testing.assert_allclose(
            fib.upper_many(np.vstack(beliefs), 2), [fib.upper(x, 2) for x in beliefs], rtol=1e-12,
            atol=1e-14 * (1.0 + _tol(spec, 2) / 1e-7),  # a value near 0 differs in its last bits
        )


@given(spec=small_pomdps, h=st.integers(0, H_MAX))
def test_brute_force_matches_exhaustive_planner(spec: POMDPSpec, h: int) -> None:
    """The test's own recursion is the planner's recurrence (decisions at every node)."""
    problem = spec.build()
    b = np.array(spec.start)
    p = beliefplan.plan(
        problem, horizon=h, hill_climb=False, branch_and_bound=False, belief=DiscreteBelief(b)
    )
    v, _ = exact_q(spec, b, h)
    assert p.expected_cost == pytest.approx(v, abs=_tol(spec, h))
    bb = bounds_for(problem, h)
    assert bb.lower(b, h) <= p.expected_cost + _tol(spec, h) * 1e-2
    assert p.expected_cost <= bb.upper(b, h) + _tol(spec, h) * 1e-2


@given(spec=small_pomdps, tol=st.sampled_from([1e-3, 1e-2, 0.3]))
def test_converged_tail_stays_admissible(spec: POMDPSpec, tol: float) -> None:
    """A coarse tolerance stops the iteration early; the tail shift E_h must cover the rest."""
    bb = _bounds(spec, H_MAX, tol=tol)
    b = np.array(spec.start)
    for h in range(H_MAX + 1):
        v, qs = exact_q(spec, b, h)
        assert bb.lower(b, h) <= v <= bb.upper(b, h), (h, bb.lower(b, h), v, bb.upper(b, h))
        if h:
            assert np.all(bb.action_lower(b, h) <= np.array(qs))
    if bb.lower_delta is not None and bb.upper_delta is not None:
        assert bb.max_horizon == math.inf
        assert math.isfinite(bb.lower(b, 10**6)) and math.isfinite(bb.upper(b, 10**6))


@given(spec=pomdp_specs(states=(2, 4), discount=0.6))
def test_early_stop_loses_no_tightness(spec: POMDPSpec) -> None:
    """Stopping at convergence gives the same bounds (to round-off) as iterating every level."""
    full = _bounds(spec, 80, tol=0.0)
    fast = _bounds(spec, 80)
    b = np.array(spec.start)
    for h in (0, 1, 5, 20, 80):
        assert fast.lower(b, h) == pytest.approx(full.lower(b, h), abs=_tol(spec, 3))
        assert fast.upper(b, h) == pytest.approx(full.upper(b, h), abs=_tol(spec, 3))
        assert fast.lower(b, h) <= full.lower(b, h) + 1e-12 * (1 + abs(full.lower(b, h)))


@given(spec=pomdp_specs(states=(2, 4), decisions=True), h=st.integers(1, 6))
def test_decisions_make_the_bounds_monotone(spec: POMDPSpec, h: int) -> None:
    """With decisions V_h <= V_{h-1}; U_h picks from U_{h-1} too, so at the reference beliefs
    (corners, uniform, the given points) the upper bound never rises (elsewhere it may)."""
    bb = _bounds(spec, 6, points=[spec.start])
    n = spec.n_states
    for b in [np.array(spec.start), np.full(n, 1.0 / n), *np.eye(n)]:
        assert bb.upper(b, h) <= bb.upper(b, h - 1) + _tol(spec, h)


# ------------------------------------------------------------ known answers
def test_tiger_known_answers() -> None:
    p = beliefplan.make("tiger")
    bb = bounds_for(p, 50)
    left, right, uni = np.array([1.0, 0.0]), np.array([0.0, 1.0]), np.array([0.5, 0.5])
    # h = 0: both bounds are the best door, exactly
    for b in (left, right, uni, np.array([0.3, 0.7])):
        v0 = min(b @ p.D[0], b @ p.D[1])
        assert bb.lower(b, 0) == pytest.approx(v0, abs=1e-6)
        assert bb.upper(b, 0) == pytest.approx(v0, abs=1e-6)
    # h = 1 at the corners: the treasure door, exactly (-10)
    for b in (left, right):
        assert bb.lower(b, 1) == pytest.approx(-10.0, abs=1e-6)
        assert bb.upper(b, 1) == pytest.approx(-10.0, abs=1e-6)
    # h = 1 at the uniform belief: FIB = listen then know the state (1 - 10);
    # no blind policy beats opening at random (45); the exact value is 7.5.
    assert bb.lower(uni, 1) == pytest.approx(-9.0, abs=1e-6)
    assert bb.upper(uni, 1) == pytest.approx(45.0, abs=1e-6)
    assert beliefplan.plan(p, horizon=1).expected_cost == pytest.approx(7.5)
    # the FIB fixed point is reached exactly (listening cannot gain more): delta = 0
    assert bb.lower_delta == 0.0 and bb.upper_delta == 0.0
    # ... so the tail costs only the round-off slack, which grows like h when g = 1
    assert bb.lower(uni, 10**6) == pytest.approx(-9.0 - bb.slack(10**6), abs=1e-9)
    assert bb.slack(10**6) == pytest.approx(1e-9 * (10**6 + 100))
    # QMDP coincides with FIB when the state never changes
    q = bounds_for(p, 5, method="qmdp")
    assert q.lower(uni, 5) == pytest.approx(bb.lower(uni, 5), abs=1e-9)
    for h in range(6):
        v = beliefplan.plan(p, horizon=h).expected_cost
        assert bb.lower(uni, h) <= v <= bb.upper(uni, h)


def test_tiger_reset_known_answers() -> None:
    p = beliefplan.make("tiger-reset")
    bb = bounds_for(p, 2000)
    uni = np.array([0.5, 0.5])
    assert bb.lower_delta is not None and bb.upper_delta is not None  # converged (g = 0.95)
    # h = 1: the best single action, exactly, at every belief (V_0 = 0)
    for b in (uni, np.array([1.0, 0.0]), np.array([0.2, 0.8])):
        v1 = float(np.min(p.C @ b))
        assert bb.lower(b, 1) == pytest.approx(v1, abs=1e-6)
        assert bb.upper(b, 1) == pytest.approx(v1, abs=1e-6)
    # h = 2 at uniform: listening twice (1 + 0.95) is optimal and blind
    assert bb.upper(uni, 2) == pytest.approx(1.95, abs=1e-6)
    assert beliefplan.plan(p, horizon=2).expected_cost == pytest.approx(1.95)
    for h in range(7):
        v = beliefplan.plan(p, horizon=h).expected_cost
        assert bb.lower(uni, h) <= v <= bb.upper(uni, h)
    # the infinite-horizon always-listen cost bounds every horizon from above
    assert bb.upper(uni, 10**5) <= 1.0 / (1 - 0.95) + 1e-5


def test_action_lower_on_tiger_reset() -> None:
    p = beliefplan.make("tiger-reset")
    bb = bounds_for(p, 3)
    uni = np.array([0.5, 0.5])
    lbs = bb.action_lower(uni, 1)
    np.testing.assert_allclose(lbs, p.C @ uni, atol=1e-6)  # h = 1: exactly the immediate costs
    assert bb.action_lower_many(np.vstack([uni, uni]), 3).shape == (2, 3)


# ------------------------------------------------------------ validation
@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"discount": 1.5}, "1.5"),
        ({"discount": 0.0}, "0.0"),
        ({"horizon": -1}, "-1"),
        ({"horizon": 2.5}, "2.5"),
        ({"method": "pbvi"}, "'pbvi'"),
        ({"C": [[1.0, 1.0, 1.0]]}, "(1, 3)"),
        ({"D": [[1.0]]}, "(1, 1)"),
        ({"O": [[[0.5, 0.5]]]}, "(1, 1, 2)"),
        ({"T": [[[1.0, -0.5], [0.0, 1.0]]]}, "-0.5"),
        ({"C": [[1.0, math.nan]]}, "nan"),
        ({"tol": -1.0}, "-1.0"),
    ],
)
def test_errors_name_the_value(kwargs: dict, needle: str) -> None:
    args = {
        "T": [np.eye(2)],
        "O": [[[0.85, 0.15], [0.15, 0.85]]],
        "C": [[1.0, 1.0]],
        "D": [[100.0, -10.0], [-10.0, 100.0]],
        "discount": 1.0,
        "horizon": 2,
    }
    args.update(kwargs)
    with pytest.raises(InvalidProblem, match=None) as err:
        informed_bounds(**args)  # type: ignore[arg-type]
    assert needle in str(err.value)


def test_query_errors() -> None:
    bb = bounds_for(beliefplan.make("tiger-reset"), 3, tol=0.0)
    n = bb.n_states
    with pytest.raises(InvalidProblem, match=r"h=4"):
        bb.lower(np.full(n, 1.0 / n), 4)
    with pytest.raises(InvalidProblem, match=r"\(3,\)"):
        bb.lower(np.ones(3) / 3, 1)
    with pytest.raises(InvalidProblem, match="got 0"):
        bb.action_lower(np.full(n, 1.0 / n), 0)
    with pytest.raises(InvalidProblem, match="-1"):
        bb.upper(np.full(n, 1.0 / n), -1)
    assert bb.lower_vectors[1].flags.writeable is False
