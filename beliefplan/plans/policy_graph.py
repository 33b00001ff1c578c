"""A plan as a policy graph: equivalent sub-plans shared, like a finite-state controller.

A contingent plan unfolded into a tree repeats itself: Tiger's plans are
trees of millions of nodes that are a few hundred distinct sub-plans.
:meth:`Plan.policy_graph` merges every class of equivalent sub-plans
(:mod:`beliefplan.plans.compress`) into one node, so the plan becomes a DAG whose
nodes are controller states: an action, and one edge per condition to the
next state.  A :class:`PolicyGraph` holds that DAG as a
:class:`~beliefplan.Plan` (:attr:`PolicyGraph.plan`) and reads like it: it
runs, evaluates, renders and serializes as its plan does (its other
attributes are the plan's).  Its nodes' expected costs and edge probabilities
are the means over the tree nodes they stand for, weighted by how often those
are reached, and its :attr:`reach` gives that probability for each node.

This module works on plan nodes (:mod:`beliefplan.plans.nodes`) and takes any
plan by what it has (``root``, ``compress``, ``nodes``), so that
:mod:`beliefplan.plans.plan` can offer :meth:`Plan.policy_graph` without a circle
of imports.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import TYPE_CHECKING, Any

from .nodes import DecisionNode, LeafNode, PlanNode

if TYPE_CHECKING:
    import networkx as nx

__all__ = ["PolicyGraph", "count_text", "count_json"]


#: Python's own limit on the digits of an int it turns into text (``sys.get_int_max_str_digits``).
_INT_DIGITS = 4300


def count_json(n: int) -> int | str:
    """A node count for JSON: the exact int, or past Python's digit limit a string like ``"1.234e+5000"``."""
    return n if n.bit_length() * math.log10(2) < _INT_DIGITS - 1 else approx_count(n)


def approx_count(n: int) -> str:
    """``n`` in scientific notation without turning the whole int into text."""
    shift = max(n.bit_length() - 64, 0)
    exponent10 = math.log10(n >> shift) + shift * math.log10(2)
    e = math.floor(exponent10)
    mantissa = 10 ** (exponent10 - e)
    if mantissa >= 9.9995:  # rounds up to 10.000
        mantissa, e = 1.0, e + 1
    return f"{mantissa:.3f}e+{e}"


def count_text(n: int) -> str:
    """A node count for people: ``945``, ``7,788,486,306,473``, or ``about 1.152e+50``."""
    return f"{n:,}" if n < 10**15 else f"about {approx_count(n)}"


def _dot_text(s: str) -> str:
    return s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")


class PolicyGraph:
    """The policy graph of a plan (see the module docstring).

    Attributes
    ----------
    plan : Plan
        The graph as a plan: its root is the DAG's, its expected cost, bound,
        statistics and name are those of the plan it was made from.
    tree_nodes : int
        Nodes of the plan unfolded into a tree.
    plan_nodes : int
        Distinct nodes of the plan as searched (memoization already shares some).
    reach : dict
        ``id(node) -> probability`` of reaching each graph node from the root.
    """

    def __init__(self, plan: Any, *, tree_nodes: int, plan_nodes: int, reach: dict[int, float]) -> None:
        self.plan = plan
        self.tree_nodes = tree_nodes
        self.plan_nodes = plan_nodes
        self.reach = reach

    @classmethod
    def of(cls, plan: Any) -> PolicyGraph:
        """The policy graph of ``plan`` (siblings merged first, then equal sub-plans shared)."""
        from .compress import reach_probabilities, share_root, tree_size

        root, _ = share_root(plan.compress().root)
        return cls(replace(plan, root=root, _cache={}), tree_nodes=tree_size(plan.root),
                   plan_nodes=sum(1 for _ in plan.nodes()), reach=reach_probabilities(root))

    def __getattr__(self, name: str) -> Any:
        # root, expected_cost, render, to_dict, executor, nodes, ...: the graph reads as its plan
        if name == "plan":  # not set yet (while unpickling)
            raise AttributeError(name)
        return getattr(self.plan, name)

    def __repr__(self) -> str:
        return (f"PolicyGraph({self.plan.problem_name!r}, graph_nodes={self.graph_nodes}, "
                f"tree_nodes={self.tree_nodes}, expected_cost={self.plan.expected_cost!r})")

    @property
    def graph_nodes(self) -> int:
        """Nodes of the graph."""
        return sum(1 for _ in self.nodes())

    def compression(self) -> dict[str, int]:
        """``tree_nodes``, ``plan_nodes`` and ``graph_nodes``: what sharing saved."""
        return {"tree_nodes": self.tree_nodes, "plan_nodes": self.plan_nodes,
                "graph_nodes": self.graph_nodes}

    def policy_graph(self) -> PolicyGraph:
        return self

    # -------------------------------------------------------------- views
    def _numbered(self) -> tuple[list[PlanNode], dict[int, int]]:
        order = list(self.nodes())
        return order, {id(n): i for i, n in enumerate(order)}

    @staticmethod
    def _node_text(n: PlanNode) -> str:
        if isinstance(n, LeafNode):
            return "stop" if n.decision is None else n.decision.name
        return n.action.name

    def to_networkx(self) -> nx.DiGraph:
        """The graph as a :class:`networkx.DiGraph`: controller states and conditioned edges.

        Node ``i`` has ``kind`` (``"decision"`` or ``"leaf"``), ``action`` or
        ``decision``, ``expected_cost`` and ``reach``; edge ``(i, j)`` has
        ``condition`` (its text), ``fields`` (:meth:`Condition.to_dict`) and
        ``probability``.  Two conditions of one node leading to the same next
        state are two entries of the edge's ``conditions`` list.
        """
        import networkx as nx

        g = nx.DiGraph(problem=self.problem_name, expected_cost=self.expected_cost)
        order, ids = self._numbered()
        for n in order:
            i = ids[id(n)]
            attrs: dict[str, Any] = {"expected_cost": n.expected_cost, "reach": self.reach.get(id(n), 0.0)}
            if isinstance(n, LeafNode):
                g.add_node(i, kind="leaf", decision=None if n.decision is None else n.decision.name,
                           reason=n.reason, **attrs)
            else:
                g.add_node(i, kind="decision", action=n.action.name, action_cost=n.action_cost, **attrs)
        for n in order:
            if not isinstance(n, DecisionNode):
                continue
            i = ids[id(n)]
            for b in n.branches:
                j = ids[id(b.node)]
                if g.has_edge(i, j):
                    e = g.edges[i, j]
                    e["probability"] += b.probability
                    e["conditions"].append(b.text)
                    e["condition"] = " or ".join(e["conditions"])
                else:
                    g.add_edge(i, j, probability=b.probability, condition=b.text, conditions=[b.text],
                               fields=b.when.to_dict())
        return g

    def to_dot(self) -> str:
        """The graph in Graphviz DOT: boxes for actions, ellipses for final decisions."""
        order, ids = self._numbered()
        lines = [f'digraph "{_dot_text(self.problem_name or "plan")}" {{',
                 "  rankdir=TB;",
                 '  node [fontname="Helvetica", fontsize=10];',
                 '  edge [fontname="Helvetica", fontsize=9];',
                 f'  label="{_dot_text(f"{self.problem_name}: expected cost {self.expected_cost:.6g}")}";']
        for n in order:
            i = ids[id(n)]
            shape = "ellipse" if isinstance(n, LeafNode) else "box"
            text = f"{self._node_text(n)}\nE={n.expected_cost:.4g}"
            lines.append(f'  n{i} [shape={shape}, label="{_dot_text(text)}"];')
        for n in order:
            if isinstance(n, DecisionNode):
                for b in n.branches:
                    text = f"{b.text}\np={b.probability:.3g}"
                    lines.append(f'  n{ids[id(n)]} -> n{ids[id(b.node)]} [label="{_dot_text(text)}"];')
        lines.append("}")
        return "\n".join(lines) + "\n"

    def write_dot(self, path: str) -> None:
        """Write :meth:`to_dot` to ``path`` (atomically)."""
        from ..plotting import write_atomically

        def write(tmp: str) -> None:
            with open(tmp, "w", encoding="utf-8") as fh:
                fh.write(self.to_dot())

        write_atomically(path, write)

    def plot(self, path: str | None = None, *, max_labels: int = 40) -> Any:
        """Draw the graph in layers (depth = longest path from the root); save to ``path`` if given.

        Edge conditions are written when the graph has at most ``max_labels`` edges.
        """
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from ..plotting import save_figure
        from .compress import post_order

        order, ids = self._numbered()
        layer: dict[int, int] = {id(self.root): 0}
        for n in reversed(list(post_order(self.root))):  # parents before children
            if isinstance(n, DecisionNode):
                for b in n.branches:
                    layer[id(b.node)] = max(layer.get(id(b.node), 0), layer[id(n)] + 1)
        rows: dict[int, list[PlanNode]] = {}
        for n in order:
            rows.setdefault(layer[id(n)], []).append(n)
        pos: dict[int, tuple[float, float]] = {}
        widest = max(len(r) for r in rows.values())
        for d, members in rows.items():
            for k, n in enumerate(members):
                pos[id(n)] = ((k + 0.5) * widest / len(members), -float(d))
        # one arrow per (node, next node); the conditions of parallel branches share its label
        edges: dict[tuple[int, int], list[str]] = {}
        for n in order:
            if isinstance(n, DecisionNode):
                for b in n.branches:
                    edges.setdefault((id(n), id(b.node)), []).append(f"{b.text}: p={b.probability:.3f}")
        fig, ax = plt.subplots(figsize=(min(max(9.0, 2.6 * widest), 40.0), min(1.4 * len(rows) + 1, 60.0)))
        for (i, j), texts in edges.items():
            (x0, y0), (x1, y1) = pos[i], pos[j]
            ax.annotate("", xy=(x1, y1 + 0.12), xytext=(x0, y0 - 0.12),
                        arrowprops=dict(arrowstyle="->", color="0.55", lw=0.8), zorder=1)
            if len(edges) <= max_labels:
                # nearer the head than the tail, so that labels of one node's arrows stand apart
                ax.text(x0 + 0.62 * (x1 - x0), y0 + 0.62 * (y1 - y0), "\n".join(texts), fontsize=7,
                        ha="center", va="center", bbox=dict(fc="white", ec="none", alpha=0.8), zorder=2)
        for n in order:
            x, y = pos[id(n)]
            leaf = isinstance(n, LeafNode)
            ax.text(x, y, f"{self._node_text(n)}\nE={n.expected_cost:.4g}", fontsize=8, ha="center",
                    va="center", zorder=3,
                    bbox=dict(boxstyle="round", fc="#d1f0d1" if leaf else "#cfe2ff", ec="0.3"))
        ax.set_xlim(-0.2, widest + 0.2)
        ax.set_ylim(-len(rows) + 0.4, 0.6)
        ax.set_axis_off()
        ax.set_title(f"{self.problem_name}: policy graph, {self.graph_nodes} nodes for a tree of "
                     f"{count_text(self.tree_nodes)}; expected cost {self.expected_cost:.5g}", fontsize=10)
        fig.tight_layout()
        if path is not None:
            save_figure(fig, path, dpi=110)
            plt.close(fig)
        return fig
