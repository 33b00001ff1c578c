"""Plan quality against the simpler policies the paper's introduction names.

For each domain, the expected cost each policy delivers in simulation (mean
of the realized costs with a 95 % confidence interval), all from the same
seeds:

* ``beliefplan`` -- the contingent plan at the domain's horizon (the library's
  default planner), executed as a tree;
* ``myopic`` -- the locally optimal choice of the next sensing operation
  (Cameron et al.; Dean et al.): replan with horizon 1 at every step, for at
  most the same number of steps, and follow the observation;
* ``never sense`` -- take the best final decision now (horizon 0); not
  defined where the domain has no final decisions (tiger-reset);
* ``start pose only`` -- plan with only the actions that do not move (sensing
  from where the robot stands); identical to the full plan where no action
  moves (both Tigers).
"""

from __future__ import annotations

import copy
import math
import types
from typing import Any

import numpy as np

import beliefplan
from beliefplan.plans.executor import select
from beliefplan.plans.plan import LeafNode
from beliefplan.simulate import step_reading
from benchmarks.suite_variants import make_domain
from benchmarks.suites import Context

NAME = "baselines"
TITLE = "Plan quality against simpler policies (simulation)"

#: Planning horizon per domain (others: chosen like the variants suite, capped).
HORIZONS = {"tiger": 10, "tiger-reset": 30, "corridor": 3, "light-dark": 2, "two-box": 2}


def myopic_costs(problem: beliefplan.Problem, horizon: int, episodes: int, seed: int) -> np.ndarray:
    """Realized costs of replanning with horizon 1 at every step (at most ``horizon`` steps)."""
    rng = np.random.default_rng(seed)
    cache: dict[Any, Any] = {}
    costs = np.empty(episodes)
    g = problem.discount
    sim = problem.capability(beliefplan.Simulator)
    assert sim is not None, f"{problem.name} declares no simulator"
    for e in range(episodes):
        world = sim.sample_world(rng)
        b: beliefplan.Belief | None = problem.initial_belief
        x = problem.initial_pose
        total, disc = 0.0, 1.0
        for t in range(horizon + 1):
            key = (x, b, t == horizon)
            root = cache.get(key)
            if root is None:
                root = cache[key] = beliefplan.plan(problem, horizon=0 if t == horizon else 1,
                                                    belief=b, pose=x).root
            if isinstance(root, LeafNode):
                if root.decision is not None:
                    total += disc * sim.realized_decision_cost(world, x, root.decision)
                break
            st = sim.step(world, b, x, root.action, rng)
            total += disc * st.cost
            disc *= g
            world = st.world
            nxt = select(root, step_reading(st)).node
            b, x = nxt.belief, nxt.pose
        costs[e] = total
    return costs


class _NoGraph(beliefplan.SearchHints):
    """Another problem's search hints without their viewpoint graph (no hill-climbing)."""

    def __init__(self, inner: beliefplan.SearchHints) -> None:
        self.inner = inner

    def lower_bound(self, belief: Any, pose: Any, horizon: int) -> float:
        return self.inner.lower_bound(belief, pose, horizon)

    def action_lower_bound(self, belief: Any, pose: Any, action: Any, horizon: int) -> float | None:
        return self.inner.action_lower_bound(belief, pose, action, horizon)

    def value_bounds(self, belief: Any, pose: Any, horizon: int) -> tuple[float, float] | None:
        return self.inner.value_bounds(belief, pose, horizon)


def start_only(problem: beliefplan.Problem) -> tuple[beliefplan.Problem, bool]:
    """A copy of ``problem`` restricted to the actions that do not move; and whether any moved."""
    x0 = problem.initial_pose
    inner_actions = problem.actions
    moved = False

    def actions(self: Any, belief: Any, pose: Any) -> list[Any]:
        nonlocal moved
        keep = [a for a in inner_actions(belief, pose) if a.target is None or a.target == x0]
        return keep

    all_actions = list(inner_actions(problem.initial_belief, x0))
    moved = any(a.target is not None and a.target != x0 for a in all_actions)
    p = copy.copy(problem)
    p.actions = types.MethodType(actions, p)  # type: ignore[method-assign]
    p.capabilities = tuple(_NoGraph(c) if isinstance(c, beliefplan.SearchHints) else c
                           for c in problem.capabilities)
    return p, moved


def _summary(costs: np.ndarray) -> dict[str, float]:
    mean = float(costs.mean())
    se = float(costs.std(ddof=1) / math.sqrt(costs.size)) if costs.size > 1 else math.inf
    return {"mean": mean, "stderr": se, "ci_lo": mean - 1.96 * se, "ci_hi": mean + 1.96 * se}


def run(ctx: Context) -> dict[str, Any]:
    prof = ctx.profile
    tables, notes, data = [], [], {}
    for dom in prof.domains:
        problem = make_domain(dom)
        if problem is None:
            notes.append(f"`{dom}` is not registered in this installation: skipped.")
            continue
        n = prof.episodes
        if dom == "two-box" and prof.rendering_episodes is not None:
            n = min(n, prof.rendering_episodes)
        h = min(HORIZONS.get(dom, 2), prof.max_horizon if prof.name == "tiny" else 10**6)
        seed = ctx.seed
        rows: list[Any] = []
        dd: dict[str, Any] = {}
        sign = -1.0 if problem.rewards else 1.0
        full = beliefplan.plan(problem, horizon=h)
        res = beliefplan.simulate(problem, full, episodes=n, seed=seed)
        dd["beliefplan"] = {"planned": full.expected_cost, **_summary(res.costs)}
        ctx.log(f"[baselines] {dom} h={h}: full plan {res.mean_cost:.4g} ± {res.stderr:.2g}")
        dd["myopic"] = {"planned": None, **_summary(myopic_costs(problem, h, n, seed))}
        if problem.decisions(problem.initial_belief, problem.initial_pose):
            now = beliefplan.plan(problem, horizon=0)
            dd["never sense"] = {"planned": now.expected_cost,
                                 **_summary(beliefplan.simulate(problem, now, episodes=n, seed=seed).costs)}
        else:
            dd["never sense"] = None
        restricted, moved = start_only(problem)
        if moved:
            so = beliefplan.plan(restricted, horizon=h)
            dd["start pose only"] = {"planned": so.expected_cost,
                                     **_summary(beliefplan.simulate(problem, so, episodes=n,
                                                                    seed=seed).costs)}
        else:
            dd["start pose only"] = dict(dd["beliefplan"], same_as_full=True)
        best = dd["beliefplan"]["mean"]
        for k, v in dd.items():
            if v is None:
                rows.append([k, None, None, None, None, "not defined: no final decisions"])
                continue
            rows.append([k, v["planned"], v["mean"], f"[{v['ci_lo']:.4g}, {v['ci_hi']:.4g}]",
                         v["mean"] - best, "same as the full plan: no action moves"
                         if v.get("same_as_full") else ""])
        suffix = " (costs = -rewards)" if sign < 0 else ""
        tables.append({"title": f"{dom}, horizon {h}, {n} episodes{suffix}",
                       "columns": ["policy", "planned cost", "simulated cost", "95 % CI",
                                   "excess over beliefplan", "note"],
                       "rows": rows})
        data[dom] = {"horizon": h, "policies": dd}
    return {"tables": tables, "notes": notes, "data": data}
