"""The contingent plan a search returns, and its statistics.

A plan is a tree (a DAG once memoization shares subtrees) of
:class:`DecisionNode` -- the action chosen at a pose and belief, with one
:class:`Branch` per predicted outcome -- and :class:`LeafNode` -- where a final
decision is made or the horizon ends.  :class:`Plan` wraps the root with the
expected cost, the rigorous error bound and the search statistics, and renders
the tree as text, as a :mod:`networkx` graph and as JSON-safe dictionaries.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

from ..errors import InvalidProblem
from ..interfaces import Action
from ..jsonsafe import jsonable
from .nodes import Branch, DecisionNode, LeafNode, PlanNode, PlanStats

if TYPE_CHECKING:  # networkx is imported by Plan.to_networkx only (start-up time)
    import networkx as nx

    from .executor import Executor
    from .policy_graph import PolicyGraph

__all__ = ["LeafNode", "Branch", "DecisionNode", "PlanNode", "PlanStats", "Plan", "jsonable"]


@dataclass(frozen=True)
class Plan:
    """A contingent plan: the result of :func:`beliefplan.plan`.

    Attributes
    ----------
    root : DecisionNode or LeafNode
    expected_cost : float
        :math:`C_o(x_0, D_0)` of eq. 3 as the search computed it.
    bound : float
        Rigorous bound on ``|expected_cost - optimum|`` from probability pruning
        and budgets, over the actions the search considered (``0`` when exact).
        Hill-climbing restricts the actions considered and is not covered.
    stats : PlanStats
    options : Any
        The :class:`~beliefplan.planner.PlannerOptions` used.
    rewards : bool
        Whether the problem states rewards (``expected_reward`` is then defined).
    problem_name : str
    discount : float
    notes : tuple of str
        What the problem's model leaves out or approximates
        (:meth:`Problem.notes <beliefplan.Problem.notes>`), printed with the plan.
    """

    root: PlanNode
    expected_cost: float
    bound: float
    stats: PlanStats
    options: Any
    rewards: bool = False
    problem_name: str = ""
    discount: float = 1.0
    notes: tuple[str, ...] = ()
    _cache: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def expected_reward(self) -> float | None:
        """``-expected_cost`` when the problem states rewards, else ``None``."""
        return -self.expected_cost if self.rewards else None

    @property
    def first_action(self) -> Action | None:
        """The action (or final decision) to take now."""
        r = self.root
        return r.action if isinstance(r, DecisionNode) else r.decision

    @property
    def exact(self) -> bool:
        """True when no pruning, budget or hill-climbing could make the plan suboptimal."""
        return self.bound == 0.0 and not self.stats.hill_climbed

    # ---------------------------------------------------------------- walks
    def nodes(self) -> Iterator[PlanNode]:
        """Every distinct node once (depth first)."""
        seen: set[int] = set()
        stack: list[PlanNode] = [self.root]
        while stack:
            n = stack.pop()
            if id(n) in seen:
                continue
            seen.add(id(n))
            yield n
            if isinstance(n, DecisionNode):
                stack.extend(b.node for b in reversed(n.branches))

    def paths(self, *, max_paths: int = 10_000) -> list[tuple[float, list[str], LeafNode]]:
        """Root-to-leaf paths: ``(probability, labels along the path, leaf)``.

        Raises ``ValueError`` when there are more than ``max_paths`` paths (the
        number of paths of a memoized plan can grow exponentially).
        """
        out: list[tuple[float, list[str], LeafNode]] = []

        def walk(n: PlanNode, p: float, labels: list[str]) -> None:
            if isinstance(n, LeafNode):
                if len(out) >= max_paths:
                    raise InvalidProblem(f"the plan has more than {max_paths} paths (max_paths={max_paths})")
                out.append((p, labels, n))
                return
            for b in n.branches:
                walk(b.node, p * b.probability, [*labels, f"{n.action.name}:{b.label}"])

        walk(self.root, 1.0, [])
        return out

    # ------------------------------------------------------------ reading
    def compress(self) -> Plan:
        """The plan with equivalent sibling branches merged (:mod:`beliefplan.plans.compress`).

        Siblings with the same reported hypothesis or observation whose
        sub-plans do the same thing become one branch whose condition is the
        union of their intervals (``L1-R1, d < 0.6169 m -> detour``) and whose
        probability is their sum.  The expected cost of every node is
        unchanged; a merged node's is the probability-weighted mean of its
        members'.  The result is cached.
        """
        hit = self._cache.get("compressed")
        if hit is None:
            from .compress import compress_root

            root = compress_root(self.root)
            hit = self if root is self.root else replace(self, root=root, _cache={})
            hit._cache["compressed"] = hit
            self._cache["compressed"] = hit
        return hit

    def policy_graph(self) -> PolicyGraph:
        """The plan as a policy graph: equivalent sub-plans anywhere in it shared as one node.

        See :class:`~beliefplan.plans.policy_graph.PolicyGraph` (a DAG, like a
        finite-state controller, with ``to_networkx``, ``to_dot`` and ``plot``;
        it reads, runs and evaluates as the plan it holds).
        """
        from .policy_graph import PolicyGraph

        return PolicyGraph.of(self)

    def executor(self, problem: Any = None) -> Executor:
        """An :class:`~beliefplan.plans.executor.Executor` that runs this plan in a robot's control loop.

        With ``problem``, raw measurements go through its sensor's
        :meth:`~beliefplan.SensorModel.reading` hook (a two-box look's matched
        stereo pair); without it, a measurement is a
        :class:`~beliefplan.Reading`, a name, a number or a ``(name, value)`` pair.
        """
        from .executor import Executor

        return Executor(self, problem)

    def tree_size(self) -> int:
        """Nodes of the plan unfolded into a tree (a memoized sub-plan counted at each use)."""
        from .compress import tree_size

        return tree_size(self.root)

    # ------------------------------------------------------------- renders
    def render(self, *, max_depth: int = 6, expand: bool = False) -> str:
        """A readable, indented text rendering (to ``max_depth`` decisions).

        Equivalent sibling branches are merged (:meth:`compress`) unless
        ``expand`` is true, which shows every outcome the search enumerated.
        """
        shown = self if expand else self.compress()
        lines = [
            f"plan for {self.problem_name or 'problem'}: expected cost {self.expected_cost:.6g}"
            + (f" (reward {self.expected_reward:.6g})" if self.rewards else "")
            + (f", bound {self.bound:.3g}" if self.bound else ", exact" if self.exact else ""),
            *(f"note: {n}" for n in self.notes),
        ]

        def leaf_text(n: LeafNode) -> str:
            what = n.decision.name if n.decision is not None else "stop"
            return f"{what}  [{n.reason}, E[cost]={n.expected_cost:.6g}]"

        def walk(n: PlanNode, indent: str, depth: int) -> None:
            if isinstance(n, LeafNode):
                lines.append(f"{indent}{leaf_text(n)}")
                return
            lines.append(
                f"{indent}{n.action.name}  [cost {n.action_cost:.4g}, E[cost]={n.expected_cost:.6g}]"
            )
            if depth >= max_depth:
                lines.append(f"{indent}  ...")
                return
            for b in n.branches:
                if isinstance(b.node, LeafNode):
                    lines.append(f"{indent}  p={b.probability:.4f} {b.text} -> {leaf_text(b.node)}")
                else:
                    lines.append(f"{indent}  p={b.probability:.4f} {b.text} ->")
                    walk(b.node, indent + "    ", depth + 1)

        walk(shown.root, "", 1)
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.render()

    def to_dict(self) -> dict[str, Any]:
        """The plan as JSON-safe dictionaries: a flat list of its distinct nodes.

        ``nodes[root]`` is the root (``root`` is 0); a decision node's
        ``outcomes`` name their child by its ``id``, the node's index in
        ``nodes``, and carry their condition's fields (``hypothesis``,
        ``observation``, ``variable``, ``interval`` or ``intervals``,
        ``unit``; :meth:`Condition.to_dict`) and a ``label`` that states the
        condition as the text rendering does (:attr:`Branch.text`:
        ``"L1-R1, d >= 0.6155 m"``).  :func:`beliefplan.load_plan`
        reads it back.  A node that memoization shares is written once, so the
        size is linear in the number of distinct nodes, and the JSON nests
        no deeper than a few levels however deep the plan is (nested trees
        of thousands of levels are more than strict parsers, Python's
        included, will read).  Non-finite numbers follow
        :mod:`beliefplan.jsonsafe`.
        """
        order = list(self.nodes())
        ids = {id(n): i for i, n in enumerate(order)}
        nodes = []
        for i, n in enumerate(order):
            base: dict[str, Any] = {
                "id": i,
                "pose": jsonable(n.pose),
                "horizon": n.horizon,
                "expected_cost": jsonable(n.expected_cost),
                "bound": jsonable(n.bound),
            }
            if isinstance(n, LeafNode):
                base.update(type="leaf", decision=None if n.decision is None else n.decision.name,
                            reason=n.reason)
            else:
                base.update(
                    type="decision",
                    action=n.action.name,
                    target=jsonable(n.action.target),
                    action_cost=jsonable(n.action_cost),
                    outcomes=[{"probability": jsonable(b.probability), "label": b.text,
                               **b.when.to_dict(), "node": ids[id(b.node)]} for b in n.branches],
                )
            nodes.append(base)
        return {
            "problem": self.problem_name,
            "expected_cost": jsonable(self.expected_cost),
            "expected_reward": jsonable(self.expected_reward),
            "first_action": None if self.first_action is None else self.first_action.name,
            "bound": jsonable(self.bound),
            "exact": self.exact,
            "notes": list(self.notes),
            "stats": jsonable(self.stats.as_dict()),
            "root": 0,
            "nodes": nodes,
        }

    def to_networkx(self) -> nx.DiGraph:
        """The plan as a directed graph.

        Decision nodes (``kind="decision"``) point to one chance node
        (``kind="chance"``) for their action, which points to each outcome's
        node with edge attributes ``probability`` and ``label``; leaves have
        ``kind="leaf"``.  Shared subtrees appear once; outcomes of one action
        that lead to the same subplan share one edge (probabilities added,
        labels joined with ``"|"``).
        """
        import networkx as nx

        g = nx.DiGraph()
        ids: dict[int, int] = {}

        def add(n: PlanNode) -> int:
            if id(n) in ids:
                return ids[id(n)]
            i = ids[id(n)] = len(ids)
            if isinstance(n, LeafNode):
                g.add_node(
                    i,
                    kind="leaf",
                    decision=None if n.decision is None else n.decision.name,
                    reason=n.reason,
                    expected_cost=n.expected_cost,
                    pose=n.pose,
                )
                return i
            g.add_node(
                i, kind="decision", action=n.action.name, expected_cost=n.expected_cost, pose=n.pose
            )
            c = ("chance", i)
            g.add_node(c, kind="chance", action=n.action.name, action_cost=n.action_cost)
            g.add_edge(i, c)
            for b in n.branches:
                j = add(b.node)
                if g.has_edge(c, j):  # two outcomes share one (memoized) subplan
                    e = g.edges[c, j]
                    e["probability"] += b.probability
                    e["label"] = f"{e['label']}|{b.label}"
                else:
                    g.add_edge(c, j, probability=b.probability, label=b.label)
            return i

        add(self.root)
        return g
