"""Random domain parameters for the bad-input tests of every domain (issue 14).

:data:`WILD_VALUES` is anything a user may pass; :func:`wild_parameters`
draws some parameters in their valid ranges and, half the time, one of them
anything; :func:`assert_refused_by_name_or_planned` is the contract: the
domain refuses the parameters with an ``InvalidProblem`` that names one, or
builds a problem that plans to a finite cost without a warning.
"""

from __future__ import annotations

import math
import warnings

from hypothesis import strategies as st

import beliefplan
from beliefplan import InvalidProblem

#: Anything a user may pass.
WILD_VALUES = st.one_of(
    st.floats(),  # nan, inf, negatives, 1e308, subnormals
    st.integers(-(10**400), 10**400),
    st.sampled_from([0, -1, 1e-300, 1e300, 10**20, "1", "abc", None, True, [1.0], (2, 3), {"a": 1}]),
    st.text(max_size=3),
    st.lists(st.floats(), max_size=2),
)


def inside(lo: float, hi: float, *, integer: bool = False) -> st.SearchStrategy:
    """A value in ``[lo, hi]``: the ends, any float between, or log-uniform over the decades."""
    if integer:
        return st.integers(int(lo), int(hi))
    tiny = max(lo, 1e-300)
    decades = st.floats(math.log10(tiny), math.log10(hi)).map(lambda e: min(max(10.0**e, tiny), hi))
    return st.one_of(st.sampled_from([lo, hi]), st.floats(lo, hi), decades)


@st.composite
def wild_parameters(draw, ranges: dict[str, st.SearchStrategy]) -> dict:
    """Some parameters drawn from ``ranges`` (the others default), and half the time one of them anything."""
    params = draw(st.fixed_dictionaries({}, optional=ranges))
    if draw(st.booleans()):
        params[draw(st.sampled_from(sorted(ranges)))] = draw(WILD_VALUES)
    return params


def assert_refused_by_name_or_planned(owner: str, build, params: dict) -> None:
    """``build(**params)`` raises an InvalidProblem naming a parameter (never another exception), or
    the problem plans with horizon 1 to a finite expected cost without a warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            problem = build(**params)
        except InvalidProblem as e:
            assert str(e).startswith(f"{owner}: ") and any(name in str(e) for name in params), str(e)
            return
        plan = beliefplan.plan(problem, horizon=1)
    assert math.isfinite(plan.expected_cost)
