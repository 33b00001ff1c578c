"""Metamorphic tests on the exact planner: relations between related problems.

Each test changes a random problem in a way whose effect on the optimal
expected cost (eq. 3) is known in sign, and checks that sign:

* adding an action never raises the optimal cost;
* raising a cost never lowers it;
* information never hurts when deciding is free: a zero-cost informative
  observation, or one more step of free listening, never raises it;
* reordering the actions never changes it.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from hypothesis import given
from hypothesis import strategies as st
from strategies import pomdp_specs, prob_vectors, stochastic_matrices, viewpoint_specs

import beliefplan

TOL = 1e-9


def exact(problem: Any, h: int) -> float:
    return beliefplan.plan(problem, horizon=h, hill_climb=False).expected_cost


@given(pomdp_specs(), st.integers(0, 3), st.data())
def test_adding_an_action_never_raises_the_optimal_cost(spec: Any, h: int, data: Any) -> None:
    s, z = spec.n_states, len(spec.O[0][0])
    extra = spec.with_action(
        data.draw(stochastic_matrices(s, s), label="T"),
        data.draw(stochastic_matrices(s, z), label="O"),
        tuple(data.draw(st.lists(st.floats(-10, 10), min_size=s, max_size=s), label="C")),
    )
    assert exact(extra.build(), h) <= exact(spec.build(), h) + TOL


@given(viewpoint_specs(), st.integers(0, 2), st.data())
def test_adding_a_viewpoint_never_raises_the_optimal_cost(spec: Any, h: int, data: Any) -> None:
    dropped = data.draw(st.integers(0, len(spec.accuracy) - 1), label="dropped viewpoint")
    assert exact(spec.build(), h) <= exact(spec.build(exclude=dropped), h) + TOL


@given(pomdp_specs(), st.integers(0, 3), st.data())
def test_raising_a_cost_never_lowers_the_optimal_cost(spec: Any, h: int, data: Any) -> None:
    which = data.draw(st.sampled_from(["C", "D"] if spec.D is not None else ["C"]), label="which")
    arr = getattr(spec, which)
    row = data.draw(st.integers(0, len(arr) - 1), label="row")
    col = data.draw(st.integers(0, spec.n_states - 1), label="col")
    delta = data.draw(st.floats(0.0, 20.0), label="delta")
    raised = spec.with_cost(which, row, col, delta)
    assert exact(raised.build(), h) >= exact(spec.build(), h) - TOL


@given(
    viewpoint_specs(),
    st.integers(0, 2),
    st.sampled_from(["look_cost", "move_cost", "wrong_cost", "right_cost"]),
    st.floats(0.0, 5.0),
)
def test_raising_a_viewpoint_cost_never_lowers_the_optimal_cost(
    spec: Any, h: int, field: str, delta: float
) -> None:
    raised = spec.replace(**{field: getattr(spec, field) + delta})
    assert exact(raised.build(), h) >= exact(spec.build(), h) - TOL


def _free_listening(spec: Any, informative: Any | None) -> Any:
    """One zero-cost uninformative listen (plus an informative one if given)."""
    s = spec.n_states
    eye = tuple(tuple(float(i == j) for j in range(s)) for i in range(s))
    uniform = tuple(tuple(1.0 / 2 for _ in range(2)) for _ in range(s))
    base = dataclasses.replace(spec, T=(eye,), O=(uniform,), C=((0.0,) * s,))
    return base if informative is None else base.with_action(eye, informative, (0.0,) * s)


@given(pomdp_specs(decisions=True, static=True, discount=1.0), st.integers(0, 4), st.data())
def test_free_information_never_hurts(spec: Any, h: int, data: Any) -> None:
    # undiscounted: with gamma < 1 waiting shrinks a cost and grows a gain, so it is not free
    likelihood = tuple(data.draw(prob_vectors(n=2)) for _ in range(spec.n_states))
    base = _free_listening(spec, None).build()
    informed = _free_listening(spec, likelihood).build()
    b0 = base.initial_belief
    decide_now = min(base.decision_cost(b0, None, d) for d in base.decisions(b0, None))
    # a perfectly uninformative sensor is worth exactly nothing ...
    assert abs(exact(base, h) - decide_now) <= TOL * max(1.0, abs(decide_now))
    # ... and a free informative one is worth at least nothing
    assert exact(informed, h) <= exact(base, h) + TOL


@given(pomdp_specs(decisions=True), st.integers(0, 3))
def test_more_free_listening_never_raises_the_cost(spec: Any, h: int) -> None:
    free = dataclasses.replace(spec, C=tuple((0.0,) * spec.n_states for _ in spec.C)).build()
    assert exact(free, h + 1) <= exact(free, h) + TOL


@given(viewpoint_specs(), st.integers(0, 2))
def test_more_horizon_never_raises_the_cost_when_deciding_is_always_allowed(
    spec: Any, h: int
) -> None:
    problem = spec.build()
    assert exact(problem, h + 1) <= exact(problem, h) + TOL


@given(pomdp_specs(), st.integers(0, 3), st.randoms(use_true_random=False))
def test_reordering_actions_never_changes_the_optimal_cost(spec: Any, h: int, rnd: Any) -> None:
    order = list(range(len(spec.T)))
    rnd.shuffle(order)
    shuffled = dataclasses.replace(
        spec,
        T=tuple(spec.T[i] for i in order),
        O=tuple(spec.O[i] for i in order),
        C=tuple(spec.C[i] for i in order),
    )
    a, b = exact(spec.build(), h), exact(shuffled.build(), h)
    assert abs(a - b) <= TOL * max(1.0, abs(a))
