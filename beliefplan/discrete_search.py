"""The search of :mod:`beliefplan.planner`, vectorized for finite POMDPs.

:func:`beliefplan.plan` hands a :class:`~beliefplan.DiscretePOMDP` (one that
overrides none of the hooks the search calls) to :func:`solve`.  It computes
the same recurrence,

.. math::

    V_h(b) = \\min\\Big(\\min_k b \\cdot D_k,\\;
             \\min_a \\big[b \\cdot C_a + \\gamma \\sum_o P(o \\mid b, a)\\, V_{h-1}(b_{ao})\\big]\\Big),

with the same memo (one entry per distinct belief and steps left, keyed by the
belief rounded to ``key_decimals``), probability pruning, branch-and-bound and
budgets, and returns the same kind of plan tree.  What differs is the work per
node:

* every posterior :math:`b_{ao}` of a node comes from one numpy expression
  over all actions and observations, and the memo keys are their rounded
  bytes;
* a node with one step left is valued in closed form,
  :math:`\\min_a [b \\cdot C_a + \\gamma \\sum_o \\min_k \\sum_{s'} b'_a(s') O(a, s', o) D_k(s')]`,
  without building its zero-step children; the chosen action's children are
  built afterwards for the plan;
* posteriors are built with an internal constructor that skips validation
  (their inputs were validated when the problem was built);
* branch-and-bound uses the problem's informed bounds
  (:mod:`beliefplan.pomdp_bounds`), evaluated for all outcomes of a node at once.

The values agree with the generic search to round-off (a property test runs
both, with and without pruning, bounds and budgets).
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from .beliefs import DiscreteBelief
from .plan import Branch, DecisionNode, LeafNode, PlanNode, PlanStats

if TYPE_CHECKING:  # pragma: no cover
    from .planner import PlannerOptions
    from .pomdp import DiscretePOMDP

__all__ = ["applies", "solve"]

#: Observations with a smaller predicted probability are dropped (as in the generic sensor).
_P_MIN = 1e-15
#: The hooks the vectorized search computes itself; a subclass overriding one goes the generic way.
_HOOKS = (
    "actions", "decisions", "final_decision", "outcomes", "action_cost", "decision_cost",
    "horizon_cost", "value_bounds", "lower_bound", "action_lower_bound", "viewpoint_graph",
)


def applies(problem: Any) -> bool:
    """Whether :func:`solve` computes exactly what the generic search would for ``problem``."""
    from .pomdp import DiscretePOMDP, _Costs, _Sensor

    if not isinstance(problem, DiscretePOMDP):
        return False
    cls = type(problem)
    if any(getattr(cls, n) is not getattr(DiscretePOMDP, n) for n in _HOOKS):
        return False
    return type(problem.sensor) is _Sensor and type(problem.costs) is _Costs


class _Search:
    def __init__(self, m: DiscretePOMDP, opts: PlannerOptions, stats: PlanStats) -> None:
        self.m = m
        self.o = opts
        self.stats = stats
        self.g = m.discount
        n_a, n_s, _ = m.T.shape
        self.n_a, self.n_s, self.n_z = n_a, n_s, m.O.shape[2]
        # b @ Tcat is (b T_0, b T_1, ...): the predicted state distribution of every action
        self.Tcat = np.ascontiguousarray(m.T.transpose(1, 0, 2).reshape(n_s, n_a * n_s))
        self.O = m.O
        self.C = m.C
        self.D = m.D if m.D is not None and m.D.size else None
        self.dec = m.key_decimals
        self.labels = m.state_names
        self.obs_names = m.observation_names
        self.actions = m.actions(m.initial_belief, None)
        self.decisions = m.decisions(m.initial_belief, None)
        self.memo: dict[tuple[int, bytes], PlanNode] = {}
        self.deadline = None if opts.time_budget is None else time.perf_counter() + opts.time_budget
        self.bnb = opts.branch_and_bound
        self.bounds = m.alpha_bounds(opts.horizon) if (self.bnb or opts.prune_below > 0
                                                        or opts.time_budget or opts.node_budget) else None
        self.ranges = {h: m.range_bounds(h) for h in range(opts.horizon + 1)} if self.bounds else {}
        self.bnb_nodes = self.bnb_cut_nodes = 0

    # ------------------------------------------------------------ helpers
    def bounds_pay(self) -> bool:
        """Whether branch-and-bound still pays: it cut at 1 node in 20 of the first 256 or more.

        Where the bounds cannot cut (no decisions, weak bounds), computing them
        at every node only costs time; they never change the result, so the
        search stops computing them.
        """
        n = self.bnb_nodes
        return n < 256 or 20 * self.bnb_cut_nodes >= n

    def key(self, probs: np.ndarray) -> bytes:
        return (np.round(probs, self.dec) + 0.0).tobytes()

    def belief(self, probs: np.ndarray) -> DiscreteBelief:
        # a copy: ``probs`` may be a row of a node's array of every posterior
        return DiscreteBelief._trusted(np.array(probs), self.labels, self.dec)

    def horizon_cost(self, probs: np.ndarray) -> tuple[float, Any]:
        if self.D is None:
            return 0.0, None
        dc = self.D @ probs
        k = int(np.argmin(dc))
        return float(dc[k]), self.decisions[k]

    def value_bounds(self, probs: np.ndarray, h: int) -> tuple[float, float]:
        """What :meth:`DiscretePOMDP.value_bounds` returns, without building a belief."""
        assert self.bounds is not None
        lo_r, hi_r = self.ranges[h]
        lo, hi = self.bounds.bounds(probs, h)
        return max(lo, lo_r), min(hi, hi_r)

    def estimate_leaf(self, probs: np.ndarray, h: int, reason: str) -> LeafNode:
        """Value a node without expanding it, as the generic search does."""
        cost, d = self.horizon_cost(probs)
        self.stats.leaves += 1
        if h == 0:
            return LeafNode(self.belief(probs), None, 0, cost, d, reason, 0.0)
        lo, hi = self.value_bounds(probs, h)
        est = min(max(cost, lo), hi) if lo <= hi else cost
        err = max(est - lo, hi - est) if math.isfinite(lo) and math.isfinite(hi) else math.inf
        return LeafNode(self.belief(probs), None, h, est, d, reason, err)

    def past_deadline(self) -> bool:
        if self.deadline is not None and time.perf_counter() >= self.deadline:
            self.stats.budget_exhausted = True
            return True
        return False

    def out_of_budget(self) -> bool:
        st, o = self.stats, self.o
        if st.budget_exhausted:
            return True
        if (o.node_budget is not None and st.nodes_expanded >= o.node_budget) or (
            self.deadline is not None and time.perf_counter() >= self.deadline
        ):
            st.budget_exhausted = True
        return st.budget_exhausted

    def all_outcomes(self, joint: np.ndarray, p_obs: np.ndarray) -> list[list[tuple[Any, ...]]]:
        """Every action's outcomes: (probability, posterior, label, key, first observation).

        All posteriors of a node and their memo keys (rounded bytes) come from
        one numpy expression; observations with equal posteriors are merged, as
        in the generic sensor.
        """
        kept = p_obs > _P_MIN
        posts = np.ascontiguousarray((joint / np.where(kept, p_obs, 1.0)[:, None, :]).transpose(0, 2, 1))
        buf = (np.round(posts, self.dec) + 0.0).tobytes()
        w = self.n_s * 8
        n_z = self.n_z
        names = self.obs_names
        result = []
        for a, (pa, ka) in enumerate(zip(p_obs.tolist(), kept.tolist())):
            total = sum(p for p, k in zip(pa, ka) if k)
            out: list[list[Any]] = []
            seen: dict[bytes, int] = {}
            for o in range(n_z):
                if not ka[o]:
                    continue
                start = (a * n_z + o) * w
                key = buf[start:start + w]
                i = seen.get(key)
                if i is None:
                    seen[key] = len(out)
                    out.append([pa[o] / total, posts[a, o], names[o], key, o])
                else:
                    out[i][0] += pa[o] / total
                    out[i][2] += "|" + names[o]
            result.append([tuple(v) for v in out])
        return result

    # ------------------------------------------------------------ search
    def solve(self, probs: np.ndarray, key: bytes, h: int, mass: float) -> PlanNode:
        mk = (h, key)
        hit = self.memo.get(mk)
        if hit is not None:
            self.stats.memo_hits += 1
            return hit
        node = self.expand(probs, h, mass)
        self.memo[mk] = node
        return node

    def expand(self, probs: np.ndarray, h: int, mass: float) -> PlanNode:
        st = self.stats
        if h == 0:
            cost, d = self.horizon_cost(probs)
            st.leaves += 1
            return LeafNode(self.belief(probs), None, 0, cost, d, "horizon")
        if self.out_of_budget():
            return self.estimate_leaf(probs, h, "budget")
        st.nodes_expanded += 1
        g = self.g
        best_val = math.inf
        best_dec = None
        if self.D is not None:
            dc = self.D @ probs
            k = int(np.argmin(dc))
            best_val, best_dec = float(dc[k]), self.decisions[k]
        pred = (probs @ self.Tcat).reshape(self.n_a, self.n_s)
        joint = pred[:, :, None] * self.O  # (a, s', o)
        p_obs = joint.sum(axis=1)  # (a, o)
        costs = self.C @ probs
        if h == 1:
            return self.expand_last(probs, joint, p_obs, costs, best_val, best_dec, mass)

        outs = self.all_outcomes(joint, p_obs)
        order: list[int] = list(range(self.n_a))
        lbs = lower_ao = None
        if self.bnb and self.bounds is not None and self.bounds_pay():
            self.bnb_nodes += 1
            vecs, shift = self.bounds.lower_set(h - 1)
            kept = p_obs > _P_MIN
            safe_p = np.where(kept, p_obs, 1.0)
            # lower(b_ao) for every action and observation: min over vectors of b_ao . alpha
            lower_ao = np.einsum("aso,ns->aon", joint, vecs).min(axis=2) / safe_p - shift
            lower_ao = np.maximum(lower_ao, self.ranges[h - 1][0])
            tot = np.where(kept, p_obs, 0.0).sum(axis=1)
            lbs = costs + g * np.where(kept, p_obs * lower_ao, 0.0).sum(axis=1) / np.where(tot > 0, tot, 1.0)
            order = sorted(order, key=lambda i: (lbs[i], i))

        best: tuple[int, float, tuple[Branch, ...], float] | None = None
        worst_err = 0.0
        cuts = st.bb_cutoffs
        skipped = False
        for a in order:
            if self.past_deadline():  # the rest of this node is covered by its bound
                skipped = True
                break
            if lbs is not None and best_val < math.inf and lbs[a] >= best_val:
                st.bb_cutoffs += 1
                continue
            res = self.q_value(outs[a], float(costs[a]), a, h, best_val, mass, lower_ao)
            if res is None:
                continue
            q, branches, err = res
            worst_err = max(worst_err, err)
            if q < best_val:
                best_val, best = q, (a, float(costs[a]), branches, err)
        if st.bb_cutoffs > cuts:
            self.bnb_cut_nodes += 1
        if skipped:
            if best is None and best_dec is None:
                return self.estimate_leaf(probs, h, "budget")
            gap = best_val - self.value_bounds(probs, h)[0]
            worst_err = max(worst_err, gap if math.isfinite(gap) else math.inf)
        if best is None:
            st.leaves += 1
            if best_dec is None:
                return LeafNode(self.belief(probs), None, h, 0.0, None, "horizon", worst_err)
            return LeafNode(self.belief(probs), None, h, best_val, best_dec, "best-decision", worst_err)
        a, c, branches, _ = best
        return DecisionNode(self.belief(probs), None, h, best_val, self.actions[a], c, branches, worst_err)

    def q_value(
        self, outs: list[tuple[Any, ...]], c: float, a: int, h: int, incumbent: float,
        mass: float, lower_ao: np.ndarray | None,
    ) -> tuple[float, tuple[Branch, ...], float] | None:
        """(Q, branches, error bound) of action ``a``, or None once branch-and-bound abandons it."""
        st, g, prune = self.stats, self.g, self.o.prune_below
        st.actions_evaluated += 1
        cut = lower_ao is not None and incumbent < math.inf
        if cut:
            assert lower_ao is not None
            lbs = [float(lower_ao[a, o]) for _, _, _, _, o in outs]
            rest = sum(out[0] * lb for out, lb in zip(outs, lbs))
        total = err = 0.0
        branches = []
        for j, (p, post, label, k, _) in enumerate(outs):
            if p < prune:
                st.pruned += 1
                st.pruned_mass += mass * p
                child: PlanNode = self.estimate_leaf(post, h - 1, "pruned")
            else:
                child = self.solve(post, k, h - 1, mass * p)
            total += p * child.expected_cost
            err += p * child.bound
            branches.append(Branch(p, label, child))
            if cut:
                rest -= p * lbs[j]
                if j + 1 < len(outs) and c + g * (total + rest) >= incumbent:
                    st.bb_cutoffs += 1
                    return None
        return c + g * total, tuple(branches), g * err

    def expand_last(
        self, probs: np.ndarray, joint: np.ndarray, p_obs: np.ndarray, costs: np.ndarray,
        best_val: float, best_dec: Any, mass: float,
    ) -> PlanNode:
        """A node with one step left: every action valued at once, zero-step children not built."""
        st, g = self.stats, self.g
        kept = p_obs > _P_MIN
        tot = np.where(kept, p_obs, 0.0).sum(axis=1)
        if self.D is not None:
            # sum_o P(o) min_k b_ao . D_k = sum_o min_k joint[:, :, o] . D_k
            end = np.einsum("aso,ks->aok", joint, self.D).min(axis=2)
            q = costs + g * np.where(kept, end, 0.0).sum(axis=1) / np.where(tot > 0, tot, 1.0)
        else:
            q = costs.copy()
        st.actions_evaluated += self.n_a
        a = int(np.argmin(q))
        if not q[a] < best_val:
            st.leaves += 1
            if best_dec is None:
                return LeafNode(self.belief(probs), None, 1, 0.0, None, "horizon")
            return LeafNode(self.belief(probs), None, 1, best_val, best_dec, "best-decision")
        prune = self.o.prune_below
        branches = []
        total = 0.0
        for p, post, label, _, _ in self.all_outcomes(joint[a:a + 1], p_obs[a:a + 1])[0]:
            cost, d = self.horizon_cost(post)
            st.leaves += 1
            if p < prune:  # valued exactly all the same: no step is left
                st.pruned += 1
                st.pruned_mass += mass * p
            leaf = LeafNode(self.belief(post), None, 0, cost, d, "pruned" if p < prune else "horizon")
            total += p * cost
            branches.append(Branch(p, label, leaf))
        c = float(costs[a])
        return DecisionNode(self.belief(probs), None, 1, c + g * total, self.actions[a], c, tuple(branches))


def solve(problem: DiscretePOMDP, opts: PlannerOptions, belief: Any, stats: PlanStats) -> PlanNode:
    """Run the vectorized search from ``belief`` (a :class:`DiscreteBelief` of the problem)."""
    s = _Search(problem, opts, stats)
    probs = np.array(belief.probs, dtype=float)
    if probs.shape != (s.n_s,):
        from .errors import InvalidBelief

        raise InvalidBelief(f"belief has {probs.size} probabilities, the problem {s.n_s} states")
    return s.solve(probs, s.key(probs), opts.horizon, 1.0)
