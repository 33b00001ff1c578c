"""What the two searches share: when to stop expanding, and what an unexpanded node is worth.

The generic search (:mod:`beliefplan.planner`) and the vectorized search for
finite POMDPs (:mod:`beliefplan.pomdp.search`) compute the same recurrence
(eq. 3) and stop the same way.  A :class:`Budget` says when a node budget or a
time budget has run out, and records it in the run's statistics; a node left
unexpanded then (or pruned, or below the anytime search's depth) is valued by
:func:`clipped_estimate`: the cost of ending there, clipped into the node's
value bounds, with the most that value may be off.  That error is what the
plan's ``bound`` adds up.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from .plans.plan import PlanStats

__all__ = ["Budget", "clipped_estimate", "SECONDS_PER_NODE"]

#: Seconds reserved, under a time budget, for each plan node the search has made, for what
#: follows the search: building the plan tree, compressing, rendering and writing it.  Measured
#: (issue 23): on a finite POMDP of 256 observations at h = 2 (65,793 nodes), compressing took
#: 68 us a node, ``to_dict`` 24 us and the JSON text 38 us, 130 us in all.
SECONDS_PER_NODE = 150e-6


class Budget:
    """The node and time budget of one search, recorded in its statistics.

    Parameters
    ----------
    stats : PlanStats
        The run's statistics: ``nodes_expanded`` is read, ``budget_exhausted``
        set once the budget runs out (and never cleared).
    node_budget : int or None
        Most decision nodes to expand.
    time_budget : float or None
        Seconds for the whole run, of which the search may spend ``share``
        expanding nodes (what is in flight at the deadline still has to finish,
        and the plan tree has to be built).
    share : float
        The fraction of ``time_budget`` before the deadline.

    Attributes
    ----------
    base : int
        Nodes made before the current search (the anytime search's earlier
        iterations, whose trees are dropped): not counted in the reserve.

    Notes
    -----
    The time is also up once the nodes made (decision nodes expanded and
    leaves) would take more than the rest of ``time_budget`` to be built and
    written at :data:`SECONDS_PER_NODE` each: so a budget bounds the command,
    not only the search (a plan of 65,793 nodes found in 1.2 s took 10 s more
    to write).
    """

    __slots__ = ("stats", "node_budget", "deadline", "end", "base")

    def __init__(self, stats: PlanStats, node_budget: int | None, time_budget: float | None,
                 share: float) -> None:
        self.stats = stats
        self.node_budget = node_budget
        now = time.perf_counter()
        self.deadline = None if time_budget is None else now + share * time_budget
        self.end = None if time_budget is None else now + time_budget
        self.base = 0

    def past_deadline(self) -> bool:
        """Whether the time is up, or the nodes made so far would take the rest of it to write
        (then the budget is exhausted)."""
        if self.deadline is None or self.end is None:
            return False
        now = time.perf_counter()
        st = self.stats
        made = st.nodes_expanded + st.leaves - self.base
        if now >= self.deadline or now + SECONDS_PER_NODE * made >= self.end:
            st.budget_exhausted = True
            return True
        return False

    def exhausted(self) -> bool:
        """Whether to stop expanding: the budget ran out before, or the nodes or the time are used up."""
        st = self.stats
        if st.budget_exhausted:
            return True
        if self.node_budget is not None and st.nodes_expanded >= self.node_budget:
            st.budget_exhausted = True
            return True
        return self.past_deadline()


def clipped_estimate(cost: float, lo: float, hi: float) -> tuple[float, float]:
    """The value of a node valued without expanding it, and the most it may be off.

    Parameters
    ----------
    cost : float
        The cost of ending at the node now (its best final decision, or the
        horizon's cost).
    lo, hi : float
        Admissible bounds on the node's value.

    Returns
    -------
    (float, float)
        ``cost`` clipped into ``[lo, hi]`` (left alone if the bounds cross),
        and ``max(value - lo, hi - value)``: infinite unless both bounds are
        finite.

    Examples
    --------
    >>> clipped_estimate(5.0, 1.0, 3.0)
    (3.0, 2.0)
    >>> clipped_estimate(2.0, 1.0, float("inf"))
    (2.0, inf)
    """
    value = min(max(cost, lo), hi) if lo <= hi else cost
    err = max(value - lo, hi - value) if math.isfinite(lo) and math.isfinite(hi) else math.inf
    return value, err
