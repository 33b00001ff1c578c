"""What a problem declares when its belief is a product of independent factors.

A problem whose world is made of independent parts -- the gaps of a roadmap,
each with its own width -- may say so by declaring a :class:`Factors` among
its capabilities (``Problem(capabilities=[..., Factors(...)])``, the
contract's way of adding optional knowledge, ``docs/contract.md``); the
decomposed planner and its baselines ask for it by
``problem.capability(Factors)`` (:func:`factors_of`), and a problem without
one does not factor.  The declaration is a contract; the decomposed planner
(:mod:`beliefplan.decompose`) relies on every item of it, and
:func:`check_series` tests the series structure it may also declare.

The contract
------------
* The joint belief is the product of the factors: :attr:`Factors.part` and
  :attr:`Factors.replace` read and write one of them.
* Every action and decision *touches* a set of factors
  (:attr:`Factors.touches`).  An action that touches factor ``i`` only is
  offered, costs and has outcomes that depend on the pose and on factor ``i``
  alone, and its outcomes change factor ``i`` only; an action or decision
  that touches none depends on the pose alone.  No action touches two.
* Moving is free of uncertainty: an action's cost from pose ``y`` is at most
  :attr:`Factors.travel` ``(y, z)`` plus its cost from ``z`` (the triangle
  inequality), and its outcomes do not depend on where it was taken from.
* Some factors decide *passages*: edges of :attr:`Factors.roadmap` (attribute
  ``factor``) that the robot can take only if the factor allows it.  A
  *crossing* (:attr:`Factors.crossing`) is the action that tries one; it
  starts at the passage's entry, lands at one of its ends, and the factor is
  no longer live afterwards.
* :attr:`Factors.roadmap` bounds every cost from below: in any true world,
  whatever is done costs at least the roadmap distance of the path driven,
  and the path reaches :attr:`Factors.goal` through passable passages only
  (:attr:`Factors.passable`).  This is what makes the hindsight value a
  lower bound (:mod:`beliefplan.decompose.bounds`).
* The problem is undiscounted (``discount == 1``), its ``final_decision``
  returns ``None`` or a decision touching no factor, and at most
  :attr:`Factors.steps` non-terminal actions touch one factor in any plan.

A problem with a :attr:`Factors.series` structure declares more: its
passages lie one after the other, separated by cut poses, each factor's
actions keep to its own stretch of the roadmap.  The decomposition is then
exact (``docs/decomposition.md`` has the proof); :func:`check_series` verifies
the structure on the roadmap before the planner relies on it.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..errors import InvalidProblem
from ..interfaces import Action, Belief, Pose, Problem

if TYPE_CHECKING:  # pragma: no cover
    import networkx as nx

__all__ = ["Crossing", "Factors", "factors_of", "check_series"]


@dataclass(frozen=True)
class Crossing:
    """An action that tries a passage.

    Attributes
    ----------
    factor : int
        The factor that decides whether the passage can be taken.
    start : hashable
        The pose the crossing starts from (the passage's entry).
    landings : tuple
        The poses the robot may be at afterwards (the far end when it
        passes, the entry when it is turned back).
    least_cost : float
        The least the crossing costs beyond the travel to ``start``.
    """

    factor: int
    start: Pose
    landings: tuple[Pose, ...]
    least_cost: float = 0.0


@dataclass(frozen=True, eq=False)
class Factors:
    """A problem's declaration that its belief is a product of independent factors (module docstring).

    An optional capability: a problem passes one in ``capabilities``, and
    :func:`factors_of` finds it by ``problem.capability(Factors)``.

    Attributes
    ----------
    names : tuple of str
        One per factor (``"g0"``, ...).
    part : callable
        ``part(belief, i)``: factor ``i`` of a joint belief (a :class:`~beliefplan.Belief`).
    replace : callable
        ``replace(belief, i, part)``: the joint belief with factor ``i`` replaced.
    live : callable
        ``live(belief)``: the factors that may still change or be crossed, in order.
    touches : callable
        ``touches(action)``: the factors an action or decision touches (a frozenset).
    crossing : callable
        ``crossing(action)``: the :class:`Crossing` an action is, or ``None``.
    pass_probability : callable
        ``pass_probability(belief, i)``: the probability that factor ``i``'s passage can be taken.
    passable : callable
        ``passable(world, i)``: whether it can in a true world (hindsight).
    travel : callable
        ``travel(y, z)``: the cost of moving from pose ``y`` to pose ``z`` without a passage.
    roadmap : networkx.DiGraph
        Poses as nodes; edges with ``cost`` (both directions where both can
        be driven); a passage's edges carry ``factor``.
    goal : hashable
        Where every plan ends.
    steps : int
        Most non-terminal actions touching one factor in any plan (looks and a crossing).
    series : tuple of (int, hashable), optional
        ``(factor, cut pose)`` in the order every route meets them: the
        domain says its passages lie in series, the cut pose after each one
        separating everything before it from everything after it
        (:func:`check_series` verifies it).
    regions : callable, optional
        With ``series``: ``regions(pose)``, the index of the stretch a pose
        lies in (0 before the first cut pose, ...).
    poses : callable, optional
        With ``series``: ``poses(i)``, every pose an action touching factor
        ``i`` may go to (its viewpoints and its passage's entry).
    actions : callable, optional
        ``actions(belief, pose, i)``: the problem's actions that touch factor
        ``i`` only, as ``problem.actions`` would list them (a fast path; by
        default they are filtered from ``problem.actions`` by ``touches``).
    joint_limit : int, optional
        Most live factors the joint-belief search of :func:`beliefplan.plan`
        is known to handle; beyond it the plain planner refuses the problem
        (unless given a budget) and names ``decompose=True``.
    """

    names: tuple[str, ...]
    part: Callable[[Belief, int], Belief]
    replace: Callable[[Belief, int, Belief], Belief]
    live: Callable[[Belief], tuple[int, ...]]
    touches: Callable[[Action], frozenset[int]]
    crossing: Callable[[Action], Crossing | None]
    pass_probability: Callable[[Belief, int], float]
    passable: Callable[[Any, int], bool]
    travel: Callable[[Pose, Pose], float]
    roadmap: nx.DiGraph
    goal: Hashable
    steps: int
    series: tuple[tuple[int, Hashable], ...] | None = None
    regions: Callable[[Pose], int] | None = None
    poses: Callable[[int], set[Pose]] | None = None
    actions: Callable[[Belief, Pose, int], Sequence[Action]] | None = None
    joint_limit: int | None = None

    @property
    def count(self) -> int:
        """The number of factors."""
        return len(self.names)


def factors_of(problem: Problem) -> Factors | None:
    """The :class:`Factors` a problem declares (``problem.capability(Factors)``), or ``None``.

    Raises
    ------
    InvalidProblem
        If the problem declares factors but is discounted (the costs of its factors are added).
    """
    f = problem.capability(Factors)
    if f is None:
        return None
    if problem.discount != 1.0:
        raise InvalidProblem(f"{problem!r}: a factored problem must be undiscounted (discount 1), got "
                             f"{problem.discount!r}: the costs of its factors are added")
    return f


def check_series(f: Factors) -> str | None:
    """Why the declared series structure does not hold on the roadmap, or ``None`` when it does.

    Parameters
    ----------
    f : Factors
        With ``series``, ``regions`` and ``poses`` declared.

    Notes
    -----
    What is checked: the cut poses are distinct roadmap nodes and
    :attr:`Factors.regions` numbers them in order; removing the ``k``-th cut
    pose leaves no path on the roadmap (passages included, in any direction)
    from a pose of region ``<= k`` to one of region ``> k``; every pose of
    factor ``k``'s actions and passage lies in region ``k``, the passage's far
    end in region ``k`` or ``k + 1`` (a crossing ends in the next stretch),
    and the goal in the last region.
    """
    import networkx as nx

    if f.series is None or f.regions is None or f.poses is None:
        return "no series structure is declared (series, regions and poses)"
    g = f.roadmap.to_undirected(as_view=True)
    cuts = [c for _, c in f.series]
    if len(set(cuts)) != len(cuts) or any(c not in g for c in cuts):
        return "the cut poses are not distinct roadmap nodes"
    region = {n: f.regions(n) for n in g.nodes}
    for k, c in enumerate(cuts):
        if region[c] != k + 1:
            return f"cut pose {c!r} is in region {region[c]}, expected {k + 1}"
        rest = g.subgraph([n for n in g.nodes if n != c])
        for comp in nx.connected_components(rest):
            rs = {region[n] for n in comp}
            if min(rs) <= k < max(rs):
                return f"removing cut pose {c!r} leaves regions {sorted(rs)} connected"
    for k, (i, _) in enumerate(f.series):
        poses = set(f.poses(i))
        ends = [(u, v) for u, v, d in f.roadmap.edges(data=True) if d.get("factor") == i]
        for u, v in ends:
            poses.add(u)
            if region.get(v) not in (k, k + 1):
                return f"factor {f.names[i]}'s passage ends at {v!r}, outside regions {k} and {k + 1}"
        bad = [p for p in poses if region.get(p) != k]
        if bad:
            return f"factor {f.names[i]} has actions at {bad[0]!r}, outside its region {k}"
    if region.get(f.goal) != len(cuts):
        return f"the goal is in region {region.get(f.goal)}, not the last ({len(cuts)})"
    return None
