"""Merging equivalent sub-plans: :meth:`Plan.compress` and the policy graph's sharing.

Two sub-plans are *equivalent* when a robot following them does the same
thing whatever it measures: leaves make the same final decision; decision
nodes take the same action (name and target) with immediate costs equal to
:data:`COST_DIGITS` significant digits, and their branches have the same
conditions leading to equivalent sub-plans.  Expected costs are not compared:
they depend on the belief, and a merged node's is the probability-weighted
mean of its members', so that every parent's expected cost is unchanged.

* :func:`compress` merges *sibling* branches with the same discrete condition
  (hypothesis, observation, variable) whose sub-plans are equivalent into one
  branch whose condition is the union of their intervals and whose
  probability is their sum ("L1-R1, d < 0.6169 m -> detour").
* :func:`share` merges equivalent sub-plans *anywhere* in the plan into one
  node (hash-consing), the DAG of :class:`~beliefplan.plans.policy_graph.PolicyGraph`.

Both walk the plan iteratively (plans may be thousands of levels deep).
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Iterator
from typing import Any

from .nodes import Branch, DecisionNode, LeafNode, PlanNode

__all__ = ["COST_DIGITS", "compress_root", "share_root", "post_order", "reach_probabilities", "tree_size"]

#: Immediate costs of equivalent decision nodes agree to this many significant digits.
COST_DIGITS = 9


def post_order(root: PlanNode) -> Iterator[PlanNode]:
    """Every distinct node once, children before parents (iterative)."""
    done: set[int] = set()
    stack: list[tuple[PlanNode, bool]] = [(root, False)]
    while stack:
        n, expanded = stack.pop()
        if id(n) in done:
            continue
        if expanded or isinstance(n, LeafNode):
            done.add(id(n))
            yield n
            continue
        stack.append((n, True))
        for b in reversed(n.branches):
            if id(b.node) not in done:
                stack.append((b.node, False))


def tree_size(root: PlanNode) -> int:
    """Nodes of the plan unfolded into a tree (memoized sub-plans counted at every use)."""
    size: dict[int, int] = {}
    for n in post_order(root):
        size[id(n)] = 1 if isinstance(n, LeafNode) else 1 + sum(size[id(b.node)] for b in n.branches)
    return size[id(root)]


def reach_probabilities(root: PlanNode) -> dict[int, float]:
    """Probability of reaching each distinct node from the root (summed over the paths to it)."""
    order = list(post_order(root))[::-1]  # parents before children
    reach = {id(n): 0.0 for n in order}
    reach[id(root)] = 1.0
    for n in order:
        if isinstance(n, DecisionNode):
            for b in n.branches:
                reach[id(b.node)] += reach[id(n)] * b.probability
    return reach


class _Signatures:
    """Integer ids for equivalence classes of sub-plans (hash-consing, bottom up)."""

    def __init__(self) -> None:
        self.table: dict[Hashable, int] = {}
        self.of: dict[int, int] = {}

    def leaf_key(self, n: LeafNode) -> Hashable:
        return ("leaf", None if n.decision is None else n.decision.name,
                n.reason if n.decision is None else None)

    def branch_key(self, b: Branch) -> tuple[Any, int]:
        return (b.when.key(), self.of[id(b.node)])

    def node_key(self, n: DecisionNode) -> Hashable:
        cost = float(f"{n.action_cost:.{COST_DIGITS}g}") if math.isfinite(n.action_cost) else n.action_cost
        return ("act", n.action.name, repr(n.action.target), cost,
                tuple(sorted(self.branch_key(b) for b in n.branches)))

    def assign(self, n: PlanNode) -> int:
        key = self.leaf_key(n) if isinstance(n, LeafNode) else self.node_key(n)
        sig = self.table.setdefault(key, len(self.table))
        self.of[id(n)] = sig
        return sig


def _mean(values: list[float], weights: list[float]) -> float:
    total = sum(weights)
    if total <= 0.0:
        return sum(values) / len(values)
    return sum(w * v for w, v in zip(weights, values) if w > 0.0) / total


def _merge(members: list[tuple[float, PlanNode]], sigs: _Signatures,
           child_of: Any) -> PlanNode:
    """One node for equivalent ``members`` (weight, node): weighted costs and branch probabilities.

    ``child_of(weighted_children)`` makes the merged child of one branch position.
    """
    if len(members) == 1 and child_of is None:
        return members[0][1]
    weights = [w for w, _ in members]
    nodes = [n for _, n in members]
    heaviest = nodes[max(range(len(nodes)), key=lambda i: weights[i])]
    cost = _mean([n.expected_cost for n in nodes], weights)
    bound = _mean([n.bound for n in nodes], weights)
    sig = sigs.of[id(nodes[0])]
    if isinstance(heaviest, LeafNode):
        reasons = {n.reason for n in nodes}  # type: ignore[union-attr]
        leaf = LeafNode(heaviest.belief, heaviest.pose, heaviest.horizon, cost, heaviest.decision,
                        heaviest.reason if len(reasons) == 1 else "+".join(sorted(reasons)), bound)
        sigs.of[id(leaf)] = sig
        return leaf
    assert isinstance(heaviest, DecisionNode)
    ordered = [sorted(n.branches, key=sigs.branch_key) for n in nodes]  # type: ignore[union-attr]
    total = sum(weights)
    branches = []
    for pos, ref in enumerate(ordered[0]):
        col = [(w, br[pos]) for w, br in zip(weights, ordered)]
        p = (sum(w * b.probability for w, b in col) / total if total > 0
             else sum(b.probability for _, b in col) / len(col))
        labels = list(dict.fromkeys(lab for _, b in col for lab in b.label.split("|")))
        child = child_of([(w * b.probability, b.node) for w, b in col])
        branches.append(Branch(p, "|".join(labels), child, ref.condition))
    out = DecisionNode(heaviest.belief, heaviest.pose, heaviest.horizon, cost, heaviest.action,
                       _mean([n.action_cost for n in nodes], weights),  # type: ignore[union-attr]
                       tuple(branches), bound)
    sigs.of[id(out)] = sig
    return out


def _merge_deep(members: list[tuple[float, PlanNode]], sigs: _Signatures) -> PlanNode:
    """Merge equivalent sub-plans all the way down (the members' children are equivalent too)."""
    if len(members) == 1 or len({id(n) for _, n in members}) == 1:
        return members[0][1]
    return _merge(members, sigs, lambda col: _merge_deep(col, sigs))


def compress_root(root: PlanNode) -> PlanNode:
    """The root of the plan with equivalent sibling branches merged (see the module docstring)."""
    sigs = _Signatures()
    new: dict[int, PlanNode] = {}
    for n in post_order(root):
        if isinstance(n, LeafNode):
            new[id(n)] = n
            sigs.assign(n)
            continue
        kids = [Branch(b.probability, b.label, new[id(b.node)], b.condition) for b in n.branches]
        groups: dict[tuple[Any, int], list[Branch]] = {}
        for b in kids:
            groups.setdefault((b.when.discrete, sigs.of[id(b.node)]), []).append(b)
        if all(len(g) == 1 for g in groups.values()) and all(
                k.node is b.node for k, b in zip(kids, n.branches)):
            out: PlanNode = n
        else:
            merged = []
            for g in groups.values():
                if len(g) == 1:
                    merged.append(g[0])
                    continue
                cond = g[0].when
                for b in g[1:]:
                    cond = cond.union(b.when)
                node = _merge_deep([(b.probability, b.node) for b in g], sigs)
                if all(b.condition is not None for b in g):  # the union's text says what it covers
                    merged.append(Branch(sum(b.probability for b in g), cond.text(), node, cond))
                else:
                    labels = dict.fromkeys(lab for b in g for lab in b.label.split("|"))
                    merged.append(Branch(sum(b.probability for b in g), "|".join(labels), node))
            out = DecisionNode(n.belief, n.pose, n.horizon, n.expected_cost, n.action, n.action_cost,
                               tuple(merged), n.bound)
        new[id(n)] = out
        sigs.assign(out)
    return new[id(root)]


def share_root(root: PlanNode) -> tuple[PlanNode, int]:
    """The root of a DAG in which every class of equivalent sub-plans is one node, and the class count.

    A class's node has the reach-weighted mean of its members' expected
    costs and branch probabilities (see the module docstring).
    """
    sigs = _Signatures()
    order = list(post_order(root))
    for n in order:
        sigs.assign(n)
    reach = reach_probabilities(root)
    members: dict[int, list[tuple[float, PlanNode]]] = {}
    for n in order:
        members.setdefault(sigs.of[id(n)], []).append((reach[id(n)], n))
    built: dict[int, PlanNode] = {}

    def child_of(col: list[tuple[float, PlanNode]]) -> PlanNode:
        return built[sigs.of[id(col[0][1])]]

    for n in order:  # children first, so every child class is built before its parents
        s = sigs.of[id(n)]
        if s in built:
            continue
        group = members[s]
        if isinstance(n, LeafNode) and len(group) == 1:
            built[s] = n
        else:
            built[s] = _merge(group, sigs, child_of if isinstance(n, DecisionNode) else None)
    return built[sigs.of[id(root)]], len(built)
