"""Plans reduced to patterns: their compressed structure with poses and thresholds abstracted.

Miura & Shirai close with the plan "to classify calculated plans for many
situations into patterns to generate planning rules".  A *pattern* is that
class: the compressed plan (:meth:`beliefplan.Plan.compress`) written with
its numbers taken out, so that plans that differ only in where they look
from or at which measured value they switch share one pattern:

* a leaf is its final decision (``pass``, ``detour``; ``stop`` without one);
* a decision node is its action's kind (the name before ``@``: a look at any
  viewpoint is ``look``; with ``poses=True`` the whole name) and its
  branches, ``kind -> {condition: sub-pattern; ...; else: sub-pattern}``;
* a branch's condition keeps its hypothesis or observation names and the
  *shape* of its interval, with the interval ends replaced by ``t1 < t2 <
  ...`` (numbered per node, in increasing order): ``L1-R1, d<t1``;
* the sub-pattern that most branches lead to (ties: the first in text order)
  is written once as ``else``, and the other branches are sorted, so the
  order in which a domain lists its outcomes does not matter; where every
  branch leads to the same sub-pattern the node is ``kind -> sub-pattern``.

>>> import beliefplan
>>> p = beliefplan.make("two-box", max_hypotheses=2, outcome_bins=6, exact_gap=0,
...                      decision_cuts=0)  # the paper's Fig. 12
>>> pattern(beliefplan.plan(p, horizon=p.default_horizon))
'look -> {L1-R1, d<t1: detour; else: pass}'
"""

from __future__ import annotations

from ..conditions import Condition
from ..plans.plan import DecisionNode, LeafNode, Plan, PlanNode

__all__ = ["pattern", "action_kind"]


def action_kind(name: str, *, poses: bool = False) -> str:
    """An action's name with its pose taken out: ``"look@(-0.50,0.50)"`` is ``"look"``."""
    return name if poses else name.split("@", 1)[0]


def _shape(c: Condition, names: dict[float, str]) -> str:
    return c.text(names.__getitem__, compact=True)


def _node(n: PlanNode, poses: bool, depth: int, max_depth: int | None) -> str:
    if isinstance(n, LeafNode):
        return "stop" if n.decision is None else n.decision.name
    assert isinstance(n, DecisionNode)
    kind = action_kind(n.action.name, poses=poses)
    if max_depth is not None and depth >= max_depth:
        return f"{kind} -> ..."
    # thresholds numbered per node, per variable, in increasing order
    ends: dict[str, set[float]] = {}
    for b in n.branches:
        for r in (b.when, *b.when.also):
            if r.variable is not None:
                ends.setdefault(r.variable, set()).update(r.cuts)
    names: dict[float, str] = {}
    k = 0
    for var in sorted(ends):
        for x in sorted(ends[var]):
            k += 1
            names.setdefault(x, f"t{k}")
    subs = [(_shape(b.when, names), _node(b.node, poses, depth + 1, max_depth)) for b in n.branches]
    counts: dict[str, int] = {}
    for _, s in subs:
        counts[s] = counts.get(s, 0) + 1
    if len(counts) == 1:  # whatever is measured, the same follows
        return f"{kind} -> {subs[0][1]}"
    common = min(counts, key=lambda s: (-counts[s], s))
    listed = sorted(f"{shape}: {s}" for shape, s in subs if s != common)
    return f"{kind} -> {{{'; '.join([*listed, f'else: {common}'])}}}"


def pattern(plan: Plan, *, poses: bool = False, max_depth: int | None = None) -> str:
    """The canonical pattern of ``plan`` (see the module docstring).

    Parameters
    ----------
    plan : Plan
        Compressed first (:meth:`Plan.compress`), so that bins leading to the
        same sub-plan are one branch.
    poses : bool
        Keep the viewpoints in the action names (``look@(-0.50,0.50)``).
    max_depth : int, optional
        Write sub-plans deeper than this many decisions as ``kind -> ...``.

    Examples
    --------
    >>> import beliefplan
    >>> tiger = beliefplan.make("tiger")
    >>> pattern(beliefplan.plan(tiger, horizon=2))
    'listen -> {hear-left: open-right; else: open-left}'
    >>> pattern(beliefplan.plan(tiger, horizon=4), max_depth=1)
    'listen -> listen -> ...'
    """
    return _node(plan.compress().root, poses, 0, max_depth)
