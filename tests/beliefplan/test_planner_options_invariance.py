"""The switches that promise never to change the result, tested against each other.

The planner documents that memoization and branch-and-bound never change the
expected cost, with hill-climbing on or off (issue 9: hill-climbing together
with branch-and-bound used to stop a climb at an abandoned viewpoint and lose
the optimum).  Each test plans one random problem several ways and compares.
"""

from __future__ import annotations

from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st
from strategies import ViewpointProblem, pomdp_specs, viewpoint_specs

import beliefplan

TOL = 1e-9


class BoundedViewpointProblem(ViewpointProblem):
    """A viewpoint problem with a cheap admissible action bound, so that branch-and-bound cuts.

    After looking from ``v`` every continuation ends in a decision, costs at
    least ``right_cost`` plus the walk to the goal (triangle inequality), and
    every look or move costs >= 0; with discounting a negative end cost can
    only grow, so the bound takes ``min(end, 0)`` there.
    """

    def action_lower_bound(self, belief: Any, pose: Any, action: Any, horizon: int) -> float:
        sp = self.spec
        end = sp.right_cost + sp.move_cost * self.dist[action.target][self.goal]
        future = end if sp.discount == 1.0 else min(end, 0.0)
        return self.action_cost(belief, pose, action) + sp.discount * future - 1e-9


def build(spec: Any, bounded: bool) -> Any:
    return BoundedViewpointProblem(spec) if bounded else spec.build()


def cost(problem: Any, h: int, **options: Any) -> float:
    return beliefplan.plan(problem, horizon=h, **options).expected_cost


@given(viewpoint_specs(), st.integers(1, 3), st.integers(0, 3), st.booleans())
def test_branch_and_bound_never_changes_a_hill_climbing_result(
    spec: Any, h: int, restarts: int, bounded: bool
) -> None:
    p = build(spec, bounded)
    with_bb = cost(p, h, hill_climb=True, branch_and_bound=True, restarts=restarts)
    without = cost(p, h, hill_climb=True, branch_and_bound=False, restarts=restarts)
    assert with_bb == pytest.approx(without, abs=TOL)


@given(viewpoint_specs(), st.integers(1, 2), st.booleans(), st.booleans(), st.booleans())
def test_memoization_never_changes_the_result(
    spec: Any, h: int, climb: bool, bnb: bool, bounded: bool
) -> None:
    p = build(spec, bounded)
    on = cost(p, h, hill_climb=climb, branch_and_bound=bnb, memoize=True)
    off = cost(p, h, hill_climb=climb, branch_and_bound=bnb, memoize=False)
    assert on == pytest.approx(off, abs=TOL)


def test_memoization_does_not_move_a_climb_on_a_plateau() -> None:
    """Found by the property above (CI profile): after a look every action at the next stage
    costs the same, but the Q-values differ in their last bits (1.64774668448648 against
    1.6477466844864797 and ...799), because the memo serves beliefs equal to ``key_decimals``
    from another path.  A climb that took such a difference as an improvement walked the plateau
    differently with and without the memo, one way to a look that decides for free (root cost
    1.0318), the other not (1.7893).  Steps now need more than :data:`CLIMB_TIE` of
    improvement, so both stop where the plateau starts."""
    from strategies import ViewpointSpec

    spec = ViewpointSpec(kind="grid", size=(2, 3), start=0, goal=0,
                         accuracy=(0.5, 0.92, 0.5, 0.5, 0.75, 1.0),
                         prior=(0.46159905474596297, 0.06144151240645923, 0.47695943284757775),
                         look_cost=0.0, move_cost=0.0, right_cost=0.0, wrong_cost=36.207,
                         threshold=None, discount=1.0)
    p = spec.build()
    on = cost(p, 2, hill_climb=True, branch_and_bound=False, memoize=True)
    off = cost(p, 2, hill_climb=True, branch_and_bound=False, memoize=False)
    assert on == pytest.approx(off, abs=TOL)
    assert cost(p, 2, hill_climb=False) == 0.0  # the plateau hid the free decision


def test_a_climb_step_needs_more_than_round_off() -> None:
    from beliefplan.expectimin import CLIMB_TIE, _lower

    assert _lower(1.0, 1.0 + 2 * CLIMB_TIE) and not _lower(1.0, 1.0 + CLIMB_TIE / 2)
    assert not _lower(1.6477466844864797, 1.64774668448648)
    assert _lower(-1e6 - 1.0, -1e6) and not _lower(-1e6 - 1e-4, -1e6)  # relative to |Q|
    assert _lower(5.0, float("inf")) and not _lower(float("inf"), float("inf"))


@given(viewpoint_specs(), st.integers(1, 3), st.booleans())
def test_hill_climbing_never_beats_the_exhaustive_optimum(spec: Any, h: int, bounded: bool) -> None:
    p = build(spec, bounded)
    exhaustive = cost(p, h, hill_climb=False, branch_and_bound=False)
    assert cost(p, h, hill_climb=True) >= exhaustive - TOL
    assert cost(p, h) == pytest.approx(exhaustive, abs=TOL)  # the default is exact here


@given(pomdp_specs(), st.integers(0, 3), st.booleans())
def test_branch_and_bound_never_changes_a_pomdp_result(spec: Any, h: int, memo: bool) -> None:
    p = spec.build()
    assert cost(p, h, branch_and_bound=True, memoize=memo) == pytest.approx(
        cost(p, h, branch_and_bound=False, memoize=memo), abs=TOL
    )


@pytest.mark.parametrize("width", [0.615, pytest.param(0.62, marks=pytest.mark.slow)])
def test_two_box_defaults_find_the_exhaustive_optimum(width: float) -> None:
    """The cases of issue 9: default options returned the detour (8.2439).

    Hill-climbing (not the two-box default) is checked on 6 measurement bins: with the default's
    24 each climb values many more outcomes (about 10 s instead of 1 s per width), and what
    issue 9 broke, climbs compared against their own value, does not depend on the bin count."""
    p = beliefplan.make("two-box", robot_width=width)
    h = p.default_horizon
    default = beliefplan.plan(p, horizon=h)
    exhaustive = beliefplan.plan(p, horizon=h, hill_climb=False)
    assert default.expected_cost == pytest.approx(exhaustive.expected_cost, abs=TOL)
    assert exhaustive.expected_cost < 8.2  # a look first, not the immediate detour
    six = beliefplan.make("two-box", robot_width=width, outcome_bins=6)
    climbed = beliefplan.plan(six, horizon=h, hill_climb=True)
    exhaustive_six = beliefplan.plan(six, horizon=h, hill_climb=False)
    assert climbed.expected_cost == pytest.approx(exhaustive_six.expected_cost, abs=TOL)
    assert exhaustive_six.expected_cost < 8.2


@pytest.mark.slow
@pytest.mark.parametrize("width", [0.615, 0.62])
def test_two_box_climb_is_the_same_without_branch_and_bound(width: float) -> None:
    """About 7 s each: without branch-and-bound every climb values every neighbour in full
    (on 6 measurement bins, as above)."""
    p = beliefplan.make("two-box", robot_width=width, outcome_bins=6)
    h = p.default_horizon
    with_bb = beliefplan.plan(p, horizon=h, hill_climb=True)
    without = beliefplan.plan(p, horizon=h, hill_climb=True, branch_and_bound=False)
    assert with_bb.expected_cost == pytest.approx(without.expected_cost, abs=TOL)
