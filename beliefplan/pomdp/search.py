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
  (:mod:`beliefplan.pomdp.bounds`), evaluated for all outcomes of a node at once;
* the products :math:`T_a(s, s') O_a(s', o)` are one dense array for small or
  dense models and CSR matrices for the others
  (:func:`beliefplan.pomdp.storage.dense_search`), the same numbers either way.

The values agree with the generic search to round-off (a property test runs
both, with and without pruning, bounds and budgets).
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import scipy.sparse as sp

from .._budget import Budget, clipped_estimate
from ..beliefs import DiscreteBelief
from ..plans.plan import Branch, DecisionNode, LeafNode, PlanNode, PlanStats
from .storage import row_products

if TYPE_CHECKING:  # pragma: no cover
    from .model import DiscretePOMDP


__all__ = ["applies", "solve"]


class _Options(Protocol):
    """What the search reads of :class:`beliefplan.planner.PlannerOptions` (whose module calls it)."""

    horizon: int
    prune_below: float
    branch_and_bound: bool
    time_budget: float | None
    node_budget: int | None


#: What the search keeps per node: (value, error bound, kind, choice, belief vector, steps left);
#: ``choice`` is (decision, reason) for a leaf, and for an action node (action index, its
#: outcomes as (probability, posterior, label, key), or None with one step left).
Record = tuple[float, float, int, Any, np.ndarray, int]
_LEAF, _ACT = 0, 1
#: Most numbers the per-belief prediction store holds (8 bytes each: 128 MiB).
_PREDICTION_FLOATS = 1 << 24
#: Observations with a smaller predicted probability are dropped (as in the generic sensor).
_P_MIN = 1e-15


def applies(problem: Any) -> bool:
    """Whether :func:`solve` computes exactly what the generic search would for ``problem``."""
    from ..interfaces import SearchHints
    from .model import DiscretePOMDP, _Hints

    if not isinstance(problem, DiscretePOMDP) or not problem._own_recurrence():
        return False
    # the vectorized search computes the model's own bounds itself (besides the recurrence's own
    # hooks, which DiscretePOMDP._own_recurrence checks); other hints go the generic way
    return type(problem.capability(SearchHints)) is _Hints


class Search:
    def __init__(self, m: DiscretePOMDP, opts: _Options, stats: PlanStats) -> None:
        self.o = opts
        self.stats = stats
        self.g = m.discount
        n_a, n_s, n_z = len(m.C), m.n_states, m.n_observations
        self.n_a, self.n_s, self.n_z = n_a, n_s, n_z
        self.C = m.C
        self.D = m.D if m.D is not None and m.D.size else None
        self.TO, self.TO_a, self.small = _matrices(m)  # see there
        self.dec = m.key_decimals
        self.labels = m.state_names
        self.obs_names = m.observation_names
        self.actions = m.actions(m.initial_belief, None)
        self.decisions = m.decisions(m.initial_belief, None)
        self.memo: dict[tuple[int, bytes], Record] = {}
        self.predictions: dict[bytes, list[Any]] = {}
        self.room = _PREDICTION_FLOATS
        self.built: dict[tuple[int, bytes], PlanNode] = {}
        # stop expanding at 80 % of the time budget: building the plan tree afterwards takes the rest
        self.budget = _AnytimeBudget(stats, opts.node_budget, opts.time_budget, 0.8)
        self.bnb = opts.branch_and_bound
        self.floor = 0  # nodes with this many steps left or fewer are estimated (iterative deepening)
        # under a time budget, at most a quarter of it goes to the bounds
        bounds_deadline = None if opts.time_budget is None else time.perf_counter() + opts.time_budget / 4
        self.bounds = m.alpha_bounds(opts.horizon, deadline=bounds_deadline) if (
            self.bnb or opts.prune_below > 0 or opts.time_budget or opts.node_budget) else None
        self.reach = -1 if self.bounds is None else self.bounds.max_horizon  # the bounds answer h <= reach
        self.ranges = m.range_bounds_upto(opts.horizon) if self.bounds else []

    # ------------------------------------------------------------ helpers
    def bounds_pay(self) -> bool:
        """Whether branch-and-bound still pays: while the memo shares few subtrees.

        Where the memo already shares subtrees (long horizons over few
        beliefs: more memo hits than half the nodes expanded), the outcomes of
        an abandoned action mostly come up through other actions anyway, and
        computing bounds at every node costs more than the cuts save (the
        ``dp`` benchmark: tiger.95 and 1d).  Where it does not (a tree of
        distinct beliefs), cuts save whole subtrees.  The bounds never change
        the result, so the search stops computing them once they stop paying.
        """
        st = self.stats
        return st.nodes_expanded < 64 or 2 * st.memo_hits < st.nodes_expanded

    def key(self, probs: np.ndarray) -> bytes:
        return (np.round(probs, self.dec) + 0.0).tobytes()

    def belief(self, probs: np.ndarray) -> DiscreteBelief:
        """The belief of a record (whose vector nobody else writes to)."""
        return DiscreteBelief._trusted(probs, self.labels, self.dec)

    def horizon_cost(self, probs: np.ndarray) -> tuple[float, Any]:
        if self.D is None:
            return 0.0, None
        dc = self.D @ probs
        k = int(np.argmin(dc))
        return float(dc[k]), self.decisions[k]

    def value_bounds(self, probs: np.ndarray, h: int) -> tuple[float, float]:
        """What :meth:`DiscretePOMDP.value_bounds` returns, without building a belief."""
        assert self.bounds is not None
        return self.bounds.within(probs, h, *self.ranges[h])

    def estimate_leaf(self, probs: np.ndarray, h: int, reason: str) -> Record:
        """Value a node without expanding it, as the generic search does (counted as a leaf)."""
        self.stats.leaves += 1
        return self.estimate(probs, h, reason)

    def estimate(self, probs: np.ndarray, h: int, reason: str) -> Record:
        """The record of :meth:`estimate_leaf`."""
        probs = probs.copy()
        cost, d = self.horizon_cost(probs)
        if h == 0:
            return (cost, 0.0, _LEAF, (d, reason), probs, 0)
        est, err = clipped_estimate(cost, *self.value_bounds(probs, h))
        return (est, err, _LEAF, (d, reason), probs, h)

    def all_outcomes(self, joint: np.ndarray, p_obs: np.ndarray) -> list[list[tuple[Any, ...]]]:
        """Every action's outcomes: (probability, posterior, label, key, observation index).

        All posteriors of a node and their memo keys (rounded bytes) come from
        one numpy expression.  Observations under probability ``1e-15`` are
        dropped and observations with equal posteriors merged, as in the
        generic sensor; the probabilities are :math:`P(o \\mid b, a)` as
        computed, which sum to one up to round-off.
        """
        posts = (joint / np.maximum(p_obs, 1e-300)[:, None, :]).transpose(0, 2, 1)  # (a, o, s')
        buf = (posts.round(self.dec) + 0.0).tobytes()  # C order: (a, o) rows of n_s floats
        w = self.n_s * 8
        n_z = self.n_z
        keys = [buf[i:i + w] for i in range(0, len(buf), w)]
        names = self.obs_names
        every = range(n_z)
        result = []
        for a, pa in enumerate(p_obs.tolist()):
            ks = keys[a * n_z:(a + 1) * n_z]
            if min(pa) > _P_MIN:
                if len(set(ks)) == n_z:  # the common case: nothing dropped or merged
                    result.append(list(zip(pa, posts[a], names, ks, every)))
                    continue
                obs: list[int] = list(every)
            else:
                obs = [o for o in every if pa[o] > _P_MIN]
                if len({ks[o] for o in obs}) == len(obs):  # observations dropped, none merged
                    pa_posts = posts[a]
                    result.append([(pa[o], pa_posts[o], names[o], ks[o], o) for o in obs])
                    continue
            out: list[list[Any]] = []
            seen: dict[bytes, int] = {}
            for o in obs:
                i = seen.get(ks[o])
                if i is None:
                    seen[ks[o]] = len(out)
                    out.append([pa[o], posts[a, o], names[o], ks[o], o])
                else:
                    out[i][0] += pa[o]
                    out[i][2] += "|" + names[o]
            result.append([tuple(v) for v in out])
        return result

    # ------------------------------------------------------------ search
    def solve(self, probs: np.ndarray, key: bytes, h: int, mass: float) -> Record:
        mk = (h, key)
        hit = self.memo.get(mk)
        if hit is not None:
            self.stats.memo_hits += 1
            return hit
        rec = self.expand(probs.copy(), h, mass, key)  # its own copy: ``probs`` may view a parent's array
        self.memo[mk] = rec
        return rec

    def prediction(self, probs: np.ndarray, key: bytes, full: bool) -> list[Any]:
        """``[b @ small, joint, outcomes]`` of a belief, kept per belief (whatever the steps left).

        Long horizons meet the same belief at many depths (tiger.95 at h = 63:
        1612 nodes over far fewer beliefs); its prediction is computed once.
        The store holds at most ``_PREDICTION_FLOATS`` numbers and stops
        growing then (a tree of distinct beliefs gains nothing from it).
        """
        ent = self.predictions.get(key)
        if ent is None:
            ent = [probs @ self.small, None, None]
            if self.room > 0:
                self.predictions[key] = ent
                self.room -= ent[0].size
        if full and ent[1] is None:
            p_obs = ent[0][-self.n_a * self.n_z:].reshape(self.n_a, self.n_z)
            joint = (probs @ self.TO).reshape(self.n_a, self.n_s, self.n_z)  # (a, s', o)
            ent[1], ent[2] = joint, self.all_outcomes(joint, p_obs)
            self.room -= 2 * joint.size
        return ent

    def expand(self, probs: np.ndarray, h: int, mass: float, key: bytes) -> Record:
        st = self.stats
        if h == 0:
            cost, d = self.horizon_cost(probs)
            st.leaves += 1
            return (cost, 0.0, _LEAF, (d, "horizon"), probs, 0)
        if h <= self.floor or self.budget.exhausted():  # below the depth limit, or out of budget
            return self.estimate_leaf(probs, h, "budget")
        st.nodes_expanded += 1
        g = self.g
        best_val = math.inf
        best_dec = None
        n_a, n_z = self.n_a, self.n_z
        pred = self.prediction(probs, key, h > 1)
        small = pred[0]
        costs = small[:n_a]
        tod = None
        if self.D is not None:
            n_k = self.D.shape[0]
            dc = small[n_a:n_a + n_k]
            k = int(np.argmin(dc))
            best_val, best_dec = float(dc[k]), self.decisions[k]
            tod = small[n_a + n_k:n_a + n_k + n_a * n_z * n_k]
        p_obs = small[-n_a * n_z:].reshape(n_a, n_z)  # P(o | b, a)
        if h == 1:
            return self.expand_last(probs, tod, p_obs, costs, best_val, best_dec, mass)
        joint, outs = pred[1], pred[2]
        order: list[int] = list(range(self.n_a))
        lbs: list[float] | None = None
        lower_ao: list[list[float]] | None = None
        if self.bnb and self.bounds is not None and h - 1 <= self.reach and self.bounds_pay():
            vecs, shift = self.bounds.lower_set(h - 1)
            # P(o) lower(b_ao) for every action and observation: min over vectors of joint . alpha
            weighted = (joint.transpose(0, 2, 1) @ vecs.T).min(axis=2) - shift * p_obs
            lo_r = self.ranges[h - 1][0]
            if lo_r > -math.inf:
                weighted = np.maximum(weighted, lo_r * p_obs)
            lbs = (costs + g * weighted.sum(axis=1)).tolist()  # sum_o P(o) = 1 up to round-off
            lower_ao = (weighted / np.where(p_obs > _P_MIN, p_obs, 1.0)).tolist()
            order.sort(key=lambda i: (lbs[i], i))

        best_a = -1
        worst_err = 0.0
        cl = costs.tolist()
        skipped = False
        for a in order:
            if self.budget.past_deadline():  # the rest of this node is covered by its bound
                skipped = True
                break
            if lbs is not None and best_val < math.inf and lbs[a] >= best_val:
                st.bb_cutoffs += 1
                continue
            res = self.q_value(outs[a], cl[a], a, h, best_val, mass, lower_ao)
            if res is None:
                continue
            q, err = res
            worst_err = max(worst_err, err)
            if q < best_val:
                best_val, best_a = q, a
        if skipped:
            if best_a < 0 and best_dec is None:
                return self.estimate_leaf(probs, h, "budget")
            gap = best_val - self.value_bounds(probs, h)[0]
            worst_err = max(worst_err, gap if math.isfinite(gap) else math.inf)
        if best_a < 0:
            st.leaves += 1
            if best_dec is None:
                return (0.0, worst_err, _LEAF, (None, "horizon"), probs, h)
            return (best_val, worst_err, _LEAF, (best_dec, "best-decision"), probs, h)
        own = outs[best_a]
        rows = np.array([o[1] for o in own])  # one copy of the chosen posteriors
        chosen = [(p, rows[i], label, k) for i, (p, _, label, k, _) in enumerate(own)]
        return (best_val, worst_err, _ACT, (best_a, chosen), probs, h)

    def q_value(
        self, outs: list[tuple[Any, ...]], c: float, a: int, h: int, incumbent: float,
        mass: float, lower_ao: list[list[float]] | None,
    ) -> tuple[float, float] | None:
        """(Q, error bound) of action ``a``, or None once branch-and-bound abandons it."""
        st, g, prune, memo = self.stats, self.g, self.o.prune_below, self.memo
        st.actions_evaluated += 1
        cut = lower_ao is not None and incumbent < math.inf
        if cut:
            assert lower_ao is not None
            row = lower_ao[a]
            lbs = [row[o] for _, _, _, _, o in outs]
            rest = sum(out[0] * lb for out, lb in zip(outs, lbs))
        total = err = 0.0
        last = len(outs) - 1
        for j, (p, post, _, k, _) in enumerate(outs):
            if p < prune:
                st.pruned += 1
                st.pruned_mass += mass * p
                child = self.estimate_leaf(post, h - 1, "pruned")
            else:
                hit = memo.get((h - 1, k))  # the memo lookup of solve(), inlined: most children are hits
                if hit is None:
                    child = self.solve(post, k, h - 1, mass * p)
                else:
                    child = hit
                    st.memo_hits += 1
            total += p * child[0]
            err += p * child[1]
            if cut:
                rest -= p * lbs[j]
                if j < last and c + g * (total + rest) >= incumbent:
                    st.bb_cutoffs += 1
                    return None
        return c + g * total, g * err

    def expand_last(
        self, probs: np.ndarray, tod: np.ndarray | None, p_obs: np.ndarray, costs: np.ndarray,
        best_val: float, best_dec: Any, mass: float,
    ) -> Record:
        """A node with one step left: every action valued at once, zero-step children not built."""
        st, g = self.stats, self.g
        if self.D is None and not self.o.prune_below > 0:  # nothing after the last step
            a = int(np.argmin(costs))
            st.actions_evaluated += self.n_a
            st.leaves += self.n_z
            return (float(costs[a]), 0.0, _ACT, (a, None), probs, 1)
        kept = p_obs > _P_MIN
        tot = np.where(kept, p_obs, 0.0).sum(axis=1)
        if tod is not None:
            # sum_o P(o) min_k b_ao . D_k = sum_o min_k sum_s' joint[a, s', o] D_k(s')
            end = tod.reshape(self.n_a, self.n_z, -1).min(axis=2)
            q = costs + g * np.where(kept, end, 0.0).sum(axis=1) / np.where(tot > 0, tot, 1.0)
        else:
            q = costs
        st.actions_evaluated += self.n_a
        a = int(np.argmin(q))
        if not q[a] < best_val:
            st.leaves += 1
            if best_dec is None:
                return (0.0, 0.0, _LEAF, (None, "horizon"), probs, 1)
            return (best_val, 0.0, _LEAF, (best_dec, "best-decision"), probs, 1)
        if self.o.prune_below > 0:  # pruned zero-step outcomes are valued exactly all the same
            pruned = kept[a] & (p_obs[a] < self.o.prune_below * tot[a])
            st.pruned += int(pruned.sum())
            st.pruned_mass += mass * float(p_obs[a][pruned].sum() / tot[a])
        st.leaves += int(kept[a].sum())
        return (float(q[a]), 0.0, _ACT, (a, None), probs, 1)

    # ------------------------------------------------------------ the plan
    def materialize(self, rec: Record) -> PlanNode:
        """The plan tree below a record: the chosen actions' outcomes, shared like the memo."""
        value, err, kind, choice, probs, h = rec
        if kind == _LEAF:
            d, reason = choice
            return LeafNode(self.belief(probs), None, h, value, d, reason, err)
        a, outs = choice
        c = float(self.C[a] @ probs)
        if outs is None:  # one step left: the outcomes were not built during the search
            last = self.last_branches(probs, a)
            return DecisionNode(self.belief(probs), None, h, value, self.actions[a], c, last, err)
        prune = self.o.prune_below
        branches = []
        for p, post, label, k in outs:
            child: PlanNode
            if p < prune:
                child = self.materialize(self.estimate(post, h - 1, "pruned"))
            else:
                mk = (h - 1, k)
                node = self.built.get(mk)
                if node is None:
                    node = self.built[mk] = self.materialize(self.memo[mk])
                child = node
            branches.append(Branch(p, label, child))
        return DecisionNode(self.belief(probs), None, h, value, self.actions[a], c, tuple(branches), err)

    def last_branches(self, probs: np.ndarray, a: int) -> tuple[Branch, ...]:
        """The zero-step leaves after action ``a`` (not built during the search), all at once."""
        joint = (probs @ self.TO_a[a]).reshape(1, self.n_s, self.n_z)
        outs = self.all_outcomes(joint, joint.sum(axis=1))[0]
        rows = np.array([o[1] for o in outs])  # (outcomes, s'): one array for every leaf belief
        n = len(outs)
        if self.D is not None:
            dcs = rows @ self.D.T
            best = dcs.argmin(axis=1).tolist()
            costs = dcs.min(axis=1).tolist()
            decs = [self.decisions[k] for k in best]
        else:
            costs, decs = [0.0] * n, [None] * n
        prune, labels, dec = self.o.prune_below, self.labels, self.dec
        return tuple(
            Branch(p, label, LeafNode(DiscreteBelief._trusted(rows[i], labels, dec), None, 0, costs[i],
                                      decs[i], "pruned" if p < prune else "horizon"))
            for i, (p, _, label, _, _) in enumerate(outs)
        )


def _matrices(m: DiscretePOMDP) -> tuple[Any, list[Any], np.ndarray]:
    """The problem's constant matrices, computed once per problem (cached on it).

    ``b @ TO`` is joint[a, s', o] = sum_s b(s) T(a, s, s') O(a, s', o) (``TO_a[a]``: one
    action's columns), and ``b @ small`` holds the action costs b . C_a, the decision
    costs b . D_k, for one step left sum_s' joint[a, s', o] D_k(s'), and P(o | b, a):
    a node with one step left needs only the small one.

    Where the dense ``TO`` would not fit (:func:`beliefplan.pomdp.storage.dense_search`),
    ``TO`` and ``TO_a`` are CSR matrices (:class:`_SparseProduct`) with the same products;
    ``small`` stays dense.
    """
    cached = m.__dict__.get("_search_matrices")
    if cached is not None:
        return cached
    T, O = m._search_tables()  # noqa: E741
    out = _dense_matrices(m, T, O) if isinstance(T, np.ndarray) else _sparse_matrices(m, T, O)
    m.__dict__["_search_matrices"] = out
    return out


def _dense_matrices(m: DiscretePOMDP, T: np.ndarray, O: np.ndarray) -> tuple[Any, list[Any], np.ndarray]:  # noqa: E741
    n_a, n_s, _ = T.shape
    TO = np.einsum("ast,ato->sato", T, O)  # (s, a, s', o)
    parts = [m.C.T]
    if m.D is not None and m.D.size:
        parts += [m.D.T, np.einsum("sato,kt->saok", TO, m.D).reshape(n_s, -1)]
    parts.append(TO.sum(axis=2).reshape(n_s, -1))
    return (np.ascontiguousarray(TO.reshape(n_s, -1)),
            [np.ascontiguousarray(TO[:, a].reshape(n_s, -1)) for a in range(n_a)],
            np.ascontiguousarray(np.concatenate(parts, axis=1)))


class _SparseProduct:
    """A CSR matrix ``M`` of shape ``(S, N)`` that a belief multiplies from the left: ``b @ M``."""

    __slots__ = ("MT",)
    __array_ufunc__ = None  # so that ``ndarray @ self`` comes here

    def __init__(self, M: sp.csr_matrix) -> None:
        self.MT = M.T.tocsr()  # (N, S): b @ M is one matrix-vector product over its rows

    def __rmatmul__(self, probs: np.ndarray) -> np.ndarray:
        return np.asarray(self.MT @ probs)


def _sparse_matrices(m: DiscretePOMDP, T: list[sp.csr_matrix], O: list[sp.csr_matrix]  # noqa: E741
                     ) -> tuple[Any, list[Any], np.ndarray]:
    n_a, n_s, n_z = len(T), m.n_states, m.n_observations
    D = m.D if m.D is not None and m.D.size else None
    blocks = []
    costs, ends, p_obs = [m.C.T], [], []
    for a in range(n_a):
        # TO_a[s, s' Z + o] = T_a[s, s'] O_a[s', o]: each entry of T_a times O_a's row s'
        Oa = O[a]
        rows, mid, obs, vals = row_products(T[a], Oa)
        blocks.append(sp.csr_matrix((vals, (rows, mid * n_z + obs)), shape=(n_s, n_s * n_z)))
        TOa = T[a] @ Oa  # P(o | s, a), (S, Z)
        p_obs.append(np.asarray(TOa.todense()))
        if D is not None:
            # sum_s' T_a[s, s'] O_a[s', o] D_k(s'), as columns (o, k)
            ends.append(np.stack([np.asarray((T[a] @ Oa.multiply(D[k][:, None])).todense())
                                  for k in range(D.shape[0])], axis=2).reshape(n_s, -1))
    parts = costs + ([D.T] + ends if D is not None else []) + p_obs
    TO = sp.hstack(blocks, format="csr")
    return (_SparseProduct(TO), [_SparseProduct(b) for b in blocks],
            np.ascontiguousarray(np.concatenate(parts, axis=1)))


class _OutOfTime(Exception):
    """The time budget ran out during an iteration of the anytime search."""


class _AnytimeBudget(Budget):
    """A :class:`~beliefplan._budget.Budget` that raises :class:`_OutOfTime` at the deadline while
    ``anytime`` is set (an iteration of the anytime search is then dropped, not estimated)."""

    __slots__ = ("anytime",)

    def __init__(self, stats: PlanStats, node_budget: int | None, time_budget: float | None,
                 share: float) -> None:
        super().__init__(stats, node_budget, time_budget, share)
        self.anytime = False

    def past_deadline(self) -> bool:
        if Budget.past_deadline(self):
            if self.anytime:
                raise _OutOfTime
            return True
        return False


def solve(problem: DiscretePOMDP, opts: _Options, belief: Any, stats: PlanStats) -> PlanNode:
    """Run the vectorized search from ``belief`` (a :class:`DiscreteBelief` of the problem).

    Under a time budget the search deepens iteratively: it solves the first
    1, 2, 4, ... steps exactly, with the nodes below valued by the bounds
    (reason ``"budget"``), until the whole horizon is solved or the time runs
    out; it then returns the last depth it finished, whose ``bound`` covers
    the estimates.  An iteration cut short by the deadline is dropped at once,
    so the answer comes within the budget however deep the horizon.
    """
    s = Search(problem, opts, stats)
    probs = np.array(belief.probs, dtype=float)
    if probs.shape != (s.n_s,):
        from ..errors import InvalidBelief

        raise InvalidBelief(f"belief has {probs.size} probabilities, the problem {s.n_s} states")
    key = s.key(probs)
    h = opts.horizon
    if opts.time_budget is None or h == 0:
        rec = s.solve(probs, key, h, 1.0)
    else:
        s.budget.anytime = True
        rec = s.estimate_leaf(probs, h, "budget")  # if not even one step can be solved in time
        memo = s.memo
        depth, complete = 1, False
        while not complete:
            s.memo, s.floor = {}, max(0, h - depth)
            s.budget.base = stats.nodes_expanded + stats.leaves  # this iteration's tree is what is written
            try:
                rec = s.solve(probs, key, h, 1.0)
            except _OutOfTime:
                break
            memo, complete = s.memo, s.floor == 0
            depth *= 2
        s.memo, s.budget.anytime = memo, False
        stats.budget_exhausted = not complete or stats.budget_exhausted
    return s.materialize(rec)
