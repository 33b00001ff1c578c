"""The plan of an infinite-horizon solve: an alpha-vector policy with its bounds.

``beliefplan.plan(problem, horizon=None, ...)`` returns an :class:`AlphaPlan`
(:mod:`beliefplan.pomdp.pointbased` computes it).  It reads like the tree
plan where that makes sense -- ``expected_cost``, ``expected_reward``,
``bound``, ``first_action``, ``stats``, ``render``, ``to_dict``,
``executor()``, ``policy_graph()`` -- but its policy is a set of alpha
vectors, run by tracking the belief and taking the action of the best vector
(:class:`AlphaExecutor`).

* ``expected_reward`` (``-expected_cost``) is the lower bound at the start
  belief, the value the policy is guaranteed to earn in expectation;
  ``bound`` is the upper minus the lower bound, so the optimum lies in
  ``[expected_reward, expected_reward + bound]``.
* :func:`evaluate_alpha` (what :func:`beliefplan.evaluate` calls for such a
  plan) simulates the policy and gives its mean discounted reward with a 95 %
  confidence interval.
* :meth:`AlphaPlan.policy_graph` is the finite-state controller reachable from
  the start belief (:class:`ControllerGraph`).
* :meth:`AlphaPlan.write_policy` writes APPL's policy XML
  (:mod:`beliefplan.plans.policy_xml`), which SARSOP's ``pomdpsim`` runs;
  :func:`load_alpha_plan` reads such a file (ours or SARSOP's) back for a problem.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..conditions import Reading
from ..errors import InvalidProblem, OutsidePlan, ParseError
from ..interfaces import Action, Decision
from ..jsonsafe import jsonable

if TYPE_CHECKING:  # pragma: no cover
    import networkx as nx

    from ..pomdp.policy import AlphaPolicy, PolicySimulation

__all__ = [
    "AlphaPlan",
    "AlphaExecutor",
    "ControllerGraph",
    "AlphaEvaluation",
    "evaluate_alpha",
    "load_alpha_plan",
    "alpha_plan_for",
]


@dataclass(frozen=True, eq=False)
class AlphaPlan:
    """An alpha-vector policy with bounds on its value (see the module docstring).

    Attributes
    ----------
    policy : AlphaPolicy
    lower, upper : float
        Bounds on the optimal discounted reward at the start belief (``lower`` is the policy's guarantee).
    stats : SolverStats or None
        ``backups``, ``vectors``, ``points``, ``beliefs``, ``seconds``, ... (``None`` for a file read back).
    history : tuple of (seconds, lower, upper)
    action_names, decision_names, observation_names : tuple of str
    rewards : bool
    problem_name : str
    discount : float
    notes : tuple of str
    """

    policy: AlphaPolicy
    lower: float
    upper: float
    stats: Any
    history: tuple[tuple[float, float, float], ...] = ()
    action_names: tuple[str, ...] = ()
    decision_names: tuple[str, ...] = ()
    observation_names: tuple[str, ...] = ()
    rewards: bool = True
    problem_name: str = ""
    discount: float = 1.0
    notes: tuple[str, ...] = ()
    options: Any = None
    _cache: dict[str, Any] = field(default_factory=dict, repr=False)

    # ------------------------------------------------------------- values
    @property
    def expected_cost(self) -> float:
        """``-lower``: the policy's expected discounted cost is at most this."""
        return -self.lower

    @property
    def expected_reward(self) -> float | None:
        """``lower`` when the problem states rewards, else ``None``."""
        return self.lower if self.rewards else None

    @property
    def bound(self) -> float:
        """``upper - lower`` at the start belief."""
        return max(0.0, self.upper - self.lower)

    @property
    def exact(self) -> bool:
        return self.bound == 0.0

    def _name(self, index: int) -> Action | Decision:
        n_a = len(self.action_names)
        if index < n_a:
            return Action(self.action_names[index])
        return Decision(self.decision_names[index - n_a])

    @property
    def first_action(self) -> Action | Decision | None:
        """What the policy does at the start belief."""
        parts = self.policy.model.split(self.policy.model.arrays.start)
        x, _, b = max(parts, key=lambda t: t[1])
        return self._name(self.policy.action_index(x, b))

    def compress(self) -> AlphaPlan:
        """The plan itself (an alpha policy has no sibling branches to merge)."""
        return self

    def executor(self, problem: Any = None) -> AlphaExecutor:
        """An :class:`AlphaExecutor`: the belief tracked and the best vector's action taken."""
        return AlphaExecutor(self)

    def policy_graph(self, *, max_nodes: int = 200) -> ControllerGraph:
        """The finite-state controller reachable from the start belief (:class:`ControllerGraph`)."""
        return ControllerGraph.of(self, max_nodes=max_nodes)

    def write_policy(self, path: str | os.PathLike[str]) -> None:
        """Write the vectors as APPL policy XML (:func:`beliefplan.plans.policy_xml.write_policy`)."""
        from .policy_xml import write_policy

        write_policy(path, self.policy.vectors, self.policy.actions, model=self.problem_name)

    # ------------------------------------------------------------- renders
    def render(self, *, max_depth: int = 6, expand: bool = False) -> str:
        """A summary: the bounds, the first action and the policy's size."""
        what = "reward" if self.rewards else "cost"
        lo, up = (self.lower, self.upper) if self.rewards else (-self.upper, -self.lower)
        lines = [
            f"policy for {self.problem_name or 'problem'} (infinite horizon, discount {self.discount:g}): "
            f"expected {what} in [{lo:.6g}, {up:.6g}], gap {self.bound:.3g}",
            *(f"note: {n}" for n in self.notes),
        ]
        first = self.first_action
        lines.append(f"first action: {first.name if first is not None else 'none'}")
        lines.append(
            f"alpha vectors: {self.policy.n_vectors} over {self.policy.model.n_groups} observed "
            f"value(s); guaranteed {what}: {-self.expected_cost if self.rewards else self.expected_cost:.6g}"
        )
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.render()

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary: bounds, first action, statistics and the bounds over time."""
        first = self.first_action
        return jsonable(
            {
                "problem": self.problem_name,
                "horizon": None,
                "expected_cost": self.expected_cost,
                "expected_reward": self.expected_reward,
                "lower": self.lower,
                "upper": self.upper,
                "bound": self.bound,
                "first_action": None if first is None else first.name,
                "exact": self.exact,
                "notes": list(self.notes),
                "stats": {} if self.stats is None else self.stats.as_dict(),
                "history": [list(h) for h in self.history],
            }
        )


class AlphaExecutor:
    """Runs an :class:`AlphaPlan`: the belief is tracked and the best vector's action taken.

    :attr:`action` is what to do now; :meth:`observe` takes the observation
    (its name, index or a :class:`~beliefplan.Reading`; for a model with an
    observed part also ``observed=``, the index of the observed value) and
    returns what to do next.  After a terminal decision :attr:`done` is true.
    """

    def __init__(self, plan: AlphaPlan) -> None:
        from ..pomdp.policy import BeliefTracker

        self.plan = plan
        self.tracker = BeliefTracker(plan.policy)
        self._obs = {n: i for i, n in enumerate(plan.observation_names)}
        self.history: list[tuple[str, str]] = []

    @property
    def done(self) -> bool:
        return self.tracker.done

    @property
    def belief(self) -> np.ndarray:
        """The current belief as a flat vector over all states."""
        return self.tracker.fm.flat(self.tracker.x, self.tracker.b)

    @property
    def action(self) -> Action | Decision | None:
        if self.done:
            return None
        return self.plan._name(self.tracker.action)

    def reset(self) -> None:
        self.tracker.reset()
        self.history = []

    def _index(self, measurement: Any) -> int:
        m = measurement
        if isinstance(m, Reading):
            m = m.name if m.name is not None else m.label
        if isinstance(m, (int, np.integer)) and not isinstance(m, bool):
            if 0 <= int(m) < self.tracker.fm.n_observations:
                return int(m)
        elif isinstance(m, str) and m in self._obs:
            return self._obs[m]
        names = ", ".join(self.plan.observation_names[:8])
        raise OutsidePlan(
            f"observation {measurement!r} is not one of the model's ({names}"
            f"{', ...' if len(self.plan.observation_names) > 8 else ''})"
        )

    def observe(self, measurement: Any, *, observed: int | None = None) -> Action | Decision | None:
        if self.done:
            raise OutsidePlan("the policy has made its final decision; there is nothing to observe")
        a = self.tracker.action
        o = self._index(measurement)
        self.tracker.update(a, o, observed)
        self.history.append(
            (
                self.plan._name(a).name,
                self.plan.observation_names[o] if o < len(self.plan.observation_names) else str(o),
            )
        )
        return self.action


@dataclass(frozen=True)
class AlphaEvaluation:
    """An alpha policy's value by simulation (:func:`evaluate_alpha`).

    Attributes
    ----------
    mean_reward, stderr : float
        Mean discounted reward and its standard error (``expected_cost`` is ``-mean_reward``).
    ci95 : tuple of float
    lower, upper : float
        The plan's own bounds at the start belief.
    episodes, steps : int
    tail : float
        Largest reward the steps after ``steps`` could change.
    seconds : float
    rewards : bool
    problem_name : str
    """

    mean_reward: float
    stderr: float
    ci95: tuple[float, float]
    lower: float
    upper: float
    episodes: int
    steps: int
    tail: float
    seconds: float
    rewards: bool = True
    problem_name: str = ""

    @property
    def expected_cost(self) -> float:
        return -self.mean_reward

    @property
    def expected_reward(self) -> float | None:
        return self.mean_reward if self.rewards else None

    @property
    def lower_within_ci(self) -> bool:
        """Whether the guaranteed value is at most the interval's top (the guarantee is not refuted)."""
        return self.lower <= self.ci95[1] + self.tail

    def to_dict(self) -> dict[str, Any]:
        return jsonable(
            {
                "problem": self.problem_name,
                "mean_reward": self.mean_reward,
                "expected_cost": self.expected_cost,
                "stderr": self.stderr,
                "ci95": list(self.ci95),
                "lower": self.lower,
                "upper": self.upper,
                "episodes": self.episodes,
                "steps": self.steps,
                "tail": self.tail,
                "seconds": self.seconds,
                "lower_within_ci": self.lower_within_ci,
            }
        )


def evaluate_alpha(
    problem: Any, plan: AlphaPlan, *, episodes: int = 1000, seed: Any = None
) -> AlphaEvaluation:
    """Simulate ``plan`` on ``problem`` (a :class:`~beliefplan.DiscretePOMDP` of the same size).

    The worlds follow ``problem``'s arrays (:meth:`~beliefplan.DiscretePOMDP.sparse_arrays`),
    which may differ from the model the plan was made for; the agent tracks its
    belief on the plan's own model.
    """
    from ..pomdp.policy import simulate_policy

    world = problem.sparse_arrays() if hasattr(problem, "sparse_arrays") else None
    if world is None:
        raise InvalidProblem(f"an alpha-vector plan runs on finite POMDPs; {problem!r} is not one")
    mine = plan.policy.model.arrays
    if (world.n_states, world.n_actions, world.n_observations) != (
        mine.n_states,
        mine.n_actions,
        mine.n_observations,
    ):
        raise InvalidProblem(
            f"the plan was made for {mine.n_states} states, {mine.n_actions} actions and "
            f"{mine.n_observations} observations; {problem.name!r} has {world.n_states}, "
            f"{world.n_actions} and {world.n_observations}"
        )
    sim: PolicySimulation = simulate_policy(plan.policy, episodes=episodes, seed=seed, world=world)
    return AlphaEvaluation(
        sim.mean,
        sim.stderr,
        sim.ci95,
        plan.lower,
        plan.upper,
        sim.episodes,
        sim.steps,
        sim.tail,
        sim.seconds,
        bool(getattr(problem, "rewards", True)),
        str(getattr(problem, "name", "")),
    )


# ------------------------------------------------------------------ the controller
@dataclass(frozen=True)
class _Node:
    group: int
    vector: int
    action: str
    value: float  # the vector's value at the first belief that reached it
    reach: float  # probability of reaching the node in the breadth-first unrolling (summed)


class ControllerGraph:
    """The finite-state controller of an alpha policy, as reached from the start belief.

    Nodes are alpha vectors: from the start belief, the best vector's action
    is taken; each observation of positive probability leads to the best
    vector at the next belief.  A vector reached again is the same node (its
    successors are those of the first belief that reached it, as in APPL's
    ``polgraph``), so the graph may have cycles.  At most ``max_nodes`` nodes
    are expanded; ``truncated`` says whether some were left unexpanded.

    Attributes
    ----------
    nodes : list of _Node
    edges : dict
        ``(i, j) -> {"observations": [...], "probability": float}``.
    truncated : bool
    """

    def __init__(
        self,
        plan: AlphaPlan,
        nodes: list[_Node],
        edges: dict[tuple[int, int], dict[str, Any]],
        truncated: bool,
    ) -> None:
        self.plan, self.nodes, self.edges, self.truncated = plan, nodes, edges, truncated

    @classmethod
    def of(cls, plan: AlphaPlan, *, max_nodes: int = 200) -> ControllerGraph:
        if not isinstance(max_nodes, int) or max_nodes < 1:
            raise InvalidProblem(f"max_nodes must be an integer >= 1, got {max_nodes!r}")
        pol = plan.policy
        fm = pol.model
        ids: dict[tuple[int, int], int] = {}
        nodes: list[_Node] = []
        edges: dict[tuple[int, int], dict[str, Any]] = {}
        queue: list[tuple[int, int, np.ndarray, float]] = []

        def node(x: int, b: np.ndarray, reach: float) -> int:
            val, j = pol.best(x, b)
            key = (x, j)
            if key not in ids:
                ids[key] = len(nodes)
                nodes.append(_Node(x, j, plan._name(int(pol.actions[x][j])).name, val, reach))
                queue.append((ids[key], x, b, reach))
            else:
                i = ids[key]
                n = nodes[i]
                nodes[i] = _Node(n.group, n.vector, n.action, n.value, n.reach + reach)
            return ids[key]

        for x, p, b in fm.split(fm.arrays.start):
            node(x, b, p)
        expanded = 0
        truncated = False
        while queue:
            i, x, b, reach = queue.pop(0)
            a = int(pol.actions[x][nodes[i].vector])
            if a >= fm.n_actions:
                continue
            if expanded >= max_nodes:
                truncated = True
                break
            expanded += 1
            for blk in fm.blocks(x, a):
                bp = blk.Tt @ b
                W = bp[:, None] * blk.O
                probs = W.sum(axis=0)
                for k in np.flatnonzero(probs > 1e-12):
                    j = node(blk.x2, W[:, k] / probs[k], reach * float(probs[k]))
                    o = int(blk.obs[k])
                    name = plan.observation_names[o] if o < len(plan.observation_names) else str(o)
                    e = edges.setdefault((i, j), {"observations": [], "probability": 0.0})
                    e["observations"].append(name)
                    e["probability"] += float(probs[k])
        return cls(plan, nodes, edges, truncated or bool(queue))

    @property
    def graph_nodes(self) -> int:
        return len(self.nodes)

    def to_networkx(self) -> nx.DiGraph:
        import networkx as nx

        g = nx.DiGraph(problem=self.plan.problem_name, truncated=self.truncated)
        for i, n in enumerate(self.nodes):
            g.add_node(i, action=n.action, group=n.group, vector=n.vector, value=n.value, reach=n.reach)
        for (i, j), e in self.edges.items():
            g.add_edge(
                i,
                j,
                observations=list(e["observations"]),
                probability=e["probability"],
                condition=" or ".join(e["observations"]),
            )
        return g

    def to_dot(self) -> str:
        def q(s: str) -> str:
            return s.replace("\\", "\\\\").replace('"', '\\"')

        lines = [
            f'digraph "{q(self.plan.problem_name or "policy")}" {{',
            "  rankdir=TB;",
            '  node [shape=box, fontname="Helvetica", fontsize=10];',
            '  edge [fontname="Helvetica", fontsize=9];',
        ]
        for i, n in enumerate(self.nodes):
            lines.append(f'  n{i} [label="{q(n.action)}\\nV={n.value:.4g}"];')
        for (i, j), e in self.edges.items():
            lines.append(f'  n{i} -> n{j} [label="{q(", ".join(e["observations"]))}"];')
        lines.append("}")
        return "\n".join(lines) + "\n"

    def write_dot(self, path: str) -> None:
        from ..plotting import write_atomically

        def write(tmp: str) -> None:
            with open(tmp, "w", encoding="utf-8") as fh:
                fh.write(self.to_dot())

        write_atomically(path, write)

    def plot(self, path: str | None = None) -> Any:
        """Draw the controller (a circular layout; actions in the boxes, observations on the arrows)."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import networkx as nx

        from ..plotting import save_figure

        g = self.to_networkx()
        n = g.number_of_nodes()
        fig, ax = plt.subplots(figsize=(min(4 + 0.6 * n, 30), min(4 + 0.6 * n, 30)))
        pos = nx.shell_layout(g) if n > 1 else {0: (0.0, 0.0)}
        nx.draw_networkx_edges(
            g, pos, ax=ax, arrows=True, connectionstyle="arc3,rad=0.12", edge_color="0.55", node_size=1800
        )
        if g.number_of_edges() <= 60:
            nx.draw_networkx_edge_labels(
                g,
                pos,
                ax=ax,
                font_size=7,
                label_pos=0.35,
                edge_labels={(i, j): d["condition"][:30] for i, j, d in g.edges(data=True)},
            )
        for i, (x, y) in pos.items():
            d = g.nodes[i]
            ax.text(
                x,
                y,
                f"{d['action']}\nV={d['value']:.4g}",
                ha="center",
                va="center",
                fontsize=8,
                bbox=dict(boxstyle="round", fc="#cfe2ff" if i else "#ffe8a3", ec="0.3"),
            )
        ax.set_axis_off()
        more = " (truncated)" if self.truncated else ""
        ax.set_title(
            f"{self.plan.problem_name}: controller of {n} nodes from the start belief{more}", fontsize=10
        )
        fig.tight_layout()
        if path is not None:
            save_figure(fig, path, dpi=110)
            plt.close(fig)
        return fig


# ------------------------------------------------------------------ building and reading
def _names(problem: Any) -> tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]:
    acts = tuple(a.name for a in problem.actions(problem.initial_belief, problem.initial_pose))
    decs = tuple(d.name for d in problem.decisions(problem.initial_belief, problem.initial_pose))
    obs = tuple(getattr(problem, "observation_names", ()))
    return acts, decs, obs


def alpha_plan_for(problem: Any, solution: Any, options: Any = None) -> AlphaPlan:
    """The :class:`AlphaPlan` of a :class:`~beliefplan.pomdp.pointbased.Solution` for ``problem``."""
    acts, decs, obs = _names(problem)
    return AlphaPlan(
        policy=solution.policy,
        lower=float(solution.lower),
        upper=float(solution.upper),
        stats=solution.stats,
        history=tuple(solution.history),
        action_names=acts,
        decision_names=decs,
        observation_names=obs,
        rewards=bool(problem.rewards),
        problem_name=problem.name,
        discount=float(problem.discount),
        notes=tuple(str(n) for n in problem.notes()),
        options=options,
    )


def load_alpha_plan(path: str | os.PathLike[str], problem: Any) -> AlphaPlan:
    """Read an APPL policy file (ours or SARSOP's) for ``problem`` (a :class:`~beliefplan.DiscretePOMDP`).

    The bounds of the plan read back are its value at the start belief (the
    vectors' maximum there) below, and nothing above (``upper`` is ``inf``).

    Raises
    ------
    ParseError
        One line naming the file and the element (:func:`~.policy_xml.read_policy_vectors`).
    """
    from ..pomdp.factored import Factored
    from ..pomdp.policy import AlphaPolicy
    from .policy_xml import read_policy_vectors

    arrays = problem.sparse_arrays()
    fm = Factored(arrays)
    sizes = [fm.size(x) for x in range(fm.n_groups)]
    acts, decs, obs = _names(problem)
    p = os.fspath(path)
    vectors, actions = read_policy_vectors(p, n_actions=len(acts) + len(decs), group_sizes=sizes)
    for x, V in enumerate(vectors):
        if V.shape[1] == 0:
            raise ParseError(f"element <AlphaVector> has no vector for obsValue={x}", path=p)
    policy = AlphaPolicy(vectors, actions, fm)
    lower = policy.value(arrays.start)
    return AlphaPlan(
        policy=policy,
        lower=lower,
        upper=math.inf,
        stats=None,
        action_names=acts,
        decision_names=decs,
        observation_names=obs,
        rewards=bool(problem.rewards),
        problem_name=problem.name,
        discount=float(problem.discount),
        notes=tuple(str(n) for n in problem.notes()),
    )
