"""Point-based, bound-guided solving of discounted infinite-horizon POMDPs (HSVI2 / SARSOP).

:func:`solve` computes, for a finite POMDP with discount :math:`\\gamma < 1`,
a lower and an upper bound on the optimal value
:math:`V^*(b) = \\max_a [R(b, a) + \\gamma \\sum_o P(o \\mid b, a) V^*(b_{ao})]`
(rewards maximized, ``R = -C``) and tightens both at the start belief until a
time budget or a target gap is reached (anytime).

Lower bound
    A set :math:`\\Gamma` of alpha vectors with actions,
    :math:`V_L(b) = \\max_{\\alpha \\in \\Gamma} \\alpha \\cdot b`, initialized with
    the values of the blind policies ("always do :math:`a`", Hauskrecht 2000,
    sec. 7.2) and the terminal decisions, and grown by point-based Bellman
    backups (Pineau, Gordon and Thrun 2003, eq. 9-12):

    .. math::

        \\alpha_a = R_a + \\gamma \\sum_{x', o} T_a\\, \\mathrm{diag}(O_{a,o})\\,
                    \\alpha_{x', o}, \\qquad
        \\alpha_{x', o} = \\arg\\max_{\\alpha \\in \\Gamma_{x'}} \\alpha \\cdot (b T_a)\\circ O_{a,o},

    keeping the best :math:`\\alpha_a` at :math:`b`.  Every vector is thereby
    the value of following its action and then the vectors it was made from,
    so :math:`V_L` is what the greedy policy of :math:`\\Gamma`
    (:class:`~beliefplan.pomdp.policy.AlphaPolicy`) achieves at least.  A new
    vector pointwise dominated by a kept one is dropped, and kept vectors it
    dominates are removed, which never lowers :math:`V_L` anywhere.
Upper bound
    The fast informed bound and a sawtooth point set over it
    (:mod:`beliefplan.pomdp.upper`), tightened by a backup at each visited belief.
Exploration
    Trials from the start belief (Smith and Simmons 2004, 2005): at a belief of
    depth :math:`t`, stop when the gap is at most :math:`\\epsilon\\gamma^{-t}` or
    when even the upper bound is below the target that SARSOP propagates from
    the root's lower bound (Kurniawati, Hsu and Lee 2008, sec. 4.1: the belief is
    then not optimally reachable); else follow the action of the largest upper
    Q-value and the observation of the largest weighted excess gap
    :math:`P(o \\mid b, a)\\,(U - L)(b_{ao}) - \\epsilon\\gamma^{-t-1}`, and back
    both bounds up on the way back.  :math:`\\epsilon` is a fraction of the
    root's current gap, so trials deepen as the gap closes.

With an observed state part (``observed`` in
:class:`~beliefplan.pomdp.arrays.SparseArrays`, Ong et al. 2009), beliefs and
vectors live within one group of states (:mod:`beliefplan.pomdp.factored`), and
the observed part of the next state counts as part of the observation.

References
----------
T. Smith and R. Simmons, "Heuristic search value iteration for POMDPs", UAI 2004;
"Point-based POMDP algorithms: improved analysis and implementation", UAI 2005.
H. Kurniawati, D. Hsu and W. S. Lee, "SARSOP: efficient point-based POMDP planning by
approximating optimally reachable belief spaces", RSS 2008.
J. Pineau, G. Gordon and S. Thrun, "Point-based value iteration", IJCAI 2003.
M. Hauskrecht, "Value-function approximations for partially observable Markov decision
processes", JAIR 13, 2000.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .. import progress
from ..errors import InvalidProblem
from .arrays import SparseArrays
from .factored import ZERO, Factored
from .policy import AlphaPolicy
from .upper import FIBResult, Sawtooth, fast_informed_bound

__all__ = ["SolverOptions", "SolverStats", "Solution", "solve"]


@dataclass(frozen=True)
class SolverOptions:
    """Options of :func:`solve` (see there)."""

    time_budget: float | None = 10.0
    target_gap: float = 1e-3
    max_trials: int | None = None
    epsilon_fraction: float = 0.5
    max_depth: int = 400
    init_fraction: float = 0.25
    report_every: float = 5.0

    def __post_init__(self) -> None:
        tb = self.time_budget
        if tb is not None and not (isinstance(tb, (int, float)) and math.isfinite(tb) and tb > 0):
            raise InvalidProblem(f"time_budget must be a number of seconds > 0, got {tb!r}")
        tg = self.target_gap
        if not (isinstance(tg, (int, float)) and math.isfinite(tg) and tg >= 0):
            raise InvalidProblem(f"target_gap must be a number >= 0, got {tg!r}")
        if tb is None and tg <= 0 and self.max_trials is None:
            raise InvalidProblem(
                "without a time budget or a trial limit, target_gap must be > 0 "
                "(the bounds may never meet exactly)"
            )
        mt = self.max_trials
        if mt is not None and not (isinstance(mt, int) and not isinstance(mt, bool) and mt >= 0):
            raise InvalidProblem(f"max_trials must be an integer >= 0, got {mt!r}")
        if not 0.0 < self.epsilon_fraction <= 1.0:
            raise InvalidProblem(f"epsilon_fraction must be in (0, 1], got {self.epsilon_fraction!r}")


@dataclass
class SolverStats:
    """What :func:`solve` did.

    Attributes
    ----------
    backups : int
        Belief points backed up (lower and upper together count one).
    vectors : int
        Alpha vectors in the lower bound at the end.
    points : int
        Points of the sawtooth upper bound at the end.
    beliefs : int
        Distinct beliefs visited by the trials.
    trials : int
    pruned : int
        Alpha vectors removed or not added because a kept vector dominates them pointwise.
    init_seconds : float
        Seconds spent on the initial bounds (fast informed bound, blind policies).
    fib_iterations : int
    fib_converged : bool
    seconds : float
        Wall-clock time of the whole solve.
    """

    backups: int = 0
    vectors: int = 0
    points: int = 0
    beliefs: int = 0
    trials: int = 0
    pruned: int = 0
    init_seconds: float = 0.0
    fib_iterations: int = 0
    fib_converged: bool = False
    seconds: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass
class Solution:
    """What :func:`solve` returns.

    Attributes
    ----------
    lower, upper : float
        Bounds on the optimal discounted reward at the start belief.
    policy : AlphaPolicy
        The lower bound's vectors: following them earns at least ``lower`` in expectation.
    history : list of (seconds, lower, upper)
        The bounds at the start belief over time (after each trial).
    stats : SolverStats
    """

    lower: float
    upper: float
    policy: AlphaPolicy
    history: list[tuple[float, float, float]]
    stats: SolverStats
    upper_bound: Any = field(default=None, repr=False)

    @property
    def gap(self) -> float:
        return self.upper - self.lower


class _Lower:
    """One group's alpha vectors, stored as columns (grown by doubling)."""

    def __init__(self, n: int, cap: int = 32) -> None:
        self.V = np.zeros((n, cap))
        self.act = np.zeros(cap, dtype=np.int64)
        self.m = 0

    @property
    def matrix(self) -> np.ndarray:
        return self.V[:, : self.m]

    def add(self, alpha: np.ndarray, action: int, tol: float) -> int:
        """Add ``alpha`` unless a kept vector dominates it; drop the kept ones it dominates.

        Returns how many vectors were pruned (``-1``: ``alpha`` itself was not added).
        """
        M = self.matrix
        if self.m and np.any(np.all(M >= alpha[:, None] - tol, axis=0)):
            return -1
        dominated = np.all(alpha[:, None] >= M, axis=0) if self.m else np.zeros(0, dtype=bool)
        removed = int(dominated.sum())
        if removed:
            keep = np.flatnonzero(~dominated)
            k = len(keep)
            self.V[:, :k] = M[:, keep]
            self.act[:k] = self.act[keep]
            self.m = k
        if self.m >= self.V.shape[1]:
            cap = 2 * self.V.shape[1]
            V = np.zeros((self.V.shape[0], cap))
            V[:, : self.m] = self.V[:, : self.m]
            self.V = V
            self.act = np.resize(self.act, cap)
        self.V[:, self.m] = alpha
        self.act[self.m] = action
        self.m += 1
        return removed

    def value(self, b: np.ndarray) -> float:
        return float((b @ self.matrix).max())


@dataclass
class _Part:
    """One batch of successors (:class:`~beliefplan.pomdp.factored.Batch`) at a belief, with their bounds."""

    batch: Any
    W: np.ndarray  # (n2, columns) unnormalized successor beliefs
    p: np.ndarray  # (columns,) their probabilities
    lo: np.ndarray  # (columns,) P(o) * lower bound at the successor
    up: np.ndarray  # (columns,) P(o) * upper bound at the successor
    j: np.ndarray  # (columns,) the best lower vector at each successor


@dataclass
class _Eval:
    """Everything about one belief's actions."""

    qL: np.ndarray  # (A,)
    qU: np.ndarray  # (A,)
    dec: np.ndarray  # (K,) the decisions' exact values
    parts: list[_Part]

    @property
    def lower(self) -> float:
        return float(max(self.qL.max(initial=-np.inf), self.dec.max(initial=-np.inf)))

    @property
    def upper(self) -> float:
        return float(max(self.qU.max(initial=-np.inf), self.dec.max(initial=-np.inf)))


class _Solver:
    def __init__(self, arrays: SparseArrays, opts: SolverOptions, t0: float, observed: Any = None) -> None:
        self.o = opts
        self.t0 = t0
        self.stats = SolverStats()
        self.fm = fm = Factored(arrays, observed)
        self.g = g = fm.discount
        n_a = fm.n_actions
        budget = opts.time_budget
        deadline = None if budget is None else t0 + opts.init_fraction * budget
        self.fib: FIBResult = fast_informed_bound(fm, deadline=deadline)
        Q = self.fib.Q
        self.upper = [Sawtooth(Q[:, grp].max(axis=0), Q[:, grp]) for grp in fm.groups]
        R = -np.asarray(arrays.C, dtype=float)
        scale = max(1.0, float(np.abs(R).max(initial=0.0)) / (1.0 - g))
        self.tol = 1e-10 * scale
        self.lower = [_Lower(fm.size(x)) for x in range(fm.n_groups)]
        # blind policies: alpha <- R_a + g T_a alpha from min R_a / (1 - g): increasing lower bounds
        Ts = [t.tocsr() for t in arrays.T]
        for a in range(n_a):
            alpha = np.full(arrays.n_states, float(R[a].min(initial=0.0)) / (1.0 - g))
            for _ in range(10_000):
                nxt = R[a] + g * (Ts[a] @ alpha)
                nxt = np.maximum(nxt, alpha)  # monotone; guards round-off only
                done = float(np.abs(nxt - alpha).max()) <= 1e-12 * scale
                alpha = nxt
                if done or (deadline is not None and time.perf_counter() >= deadline + 0.1 * (budget or 0)):
                    break
            for x, grp in enumerate(fm.groups):
                self._add_lower(x, alpha[grp], a)
        for x in range(fm.n_groups):
            for k in range(fm.n_decisions):
                self._add_lower(x, fm.decisions[x][k], n_a + k)
        self.root = fm.split(arrays.start)
        self.seen: set[tuple[int, bytes]] = set()
        self.stats.init_seconds = time.perf_counter() - t0
        self.stats.fib_iterations = self.fib.iterations
        self.stats.fib_converged = self.fib.converged

    # ----------------------------------------------------------------- bounds
    def _add_lower(self, x: int, alpha: np.ndarray, action: int) -> None:
        r = self.lower[x].add(alpha, action, self.tol)
        self.stats.pruned += 1 if r < 0 else r

    def evaluate(self, x: int, b: np.ndarray) -> _Eval:
        fm, g = self.fm, self.g
        qL = fm.R[x] @ b
        qU = qL.copy()
        n_a = fm.n_actions
        parts = []
        for bt in fm.batches(x):
            n2 = fm.size(bt.x2)
            BP = (bt.Tt @ b).reshape(len(bt.blocks), n2)
            W = BP.T[:, bt.block] * bt.O
            p = W.sum(axis=0)
            low = self.lower[bt.x2]
            sup = np.flatnonzero(BP.max(axis=0) > 0.0)
            if 2 * len(sup) < n2:
                vals = W[sup].T @ low.V[sup, : low.m]
            else:
                vals = W.T @ low.matrix
            j = vals.argmax(axis=1)
            lo = vals[np.arange(len(j)), j]
            up = np.maximum(self.upper[bt.x2].values(W), lo)  # both bounds hold; keep them ordered
            qL += g * np.bincount(bt.action, weights=lo, minlength=n_a)
            qU += g * np.bincount(bt.action, weights=up, minlength=n_a)
            parts.append(_Part(bt, W, p, lo, up, j))
        dec = fm.decisions[x] @ b
        return _Eval(qL, qU, dec, parts)

    def lower_value(self, x: int, b: np.ndarray) -> float:
        return self.lower[x].value(b)

    def upper_value(self, x: int, b: np.ndarray) -> float:
        return max(self.upper[x].value(b), self.lower_value(x, b))

    def root_bounds(self) -> tuple[float, float]:
        lo = sum(p * self.lower_value(x, b) for x, p, b in self.root)
        up = sum(p * self.upper_value(x, b) for x, p, b in self.root)
        return float(lo), float(up)

    def backup(self, x: int, b: np.ndarray) -> _Eval:
        """Back both bounds up at ``(x, b)``; return the evaluation the backup used."""
        ev = self.evaluate(x, b)
        self.stats.backups += 1
        fm = self.fm
        a = int(np.argmax(ev.qL))
        if ev.qL[a] > self.lower_value(x, b) + self.tol and not (ev.dec.size and ev.dec.max() >= ev.qL[a]):
            alpha = fm.R[x][a].copy()
            for part in ev.parts:
                bt = part.batch
                V = self.lower[bt.x2].V
                for i in np.flatnonzero(bt.block_action == a):
                    cols = np.flatnonzero(bt.block == i)
                    g_next = (bt.O[:, cols] * V[:, part.j[cols]]).sum(axis=1)
                    alpha += self.g * (bt.blocks[i].T @ g_next)
            self._add_lower(x, alpha, a)
        u = ev.upper
        if u < self.upper[x].value(b) - self.tol:
            self.upper[x].add(b, u)
        return ev

    # ----------------------------------------------------------------- trials
    def trial(self, eps: float) -> None:
        g = self.g
        # the root: the start's group with the largest weighted gap
        gaps = [p * (self.upper_value(x, b) - self.lower_value(x, b)) for x, p, b in self.root]
        x, p0, b = self.root[int(np.argmax(gaps))]
        lo_root = sum(p * self.lower_value(xx, bb) for xx, p, bb in self.root)
        # SARSOP's targets for this group (Kurniawati et al. 2008, sec. 4.1): the value it must exceed
        # to raise the root's lower bound, and the one its upper bound must fall to for a gap of eps
        rest = sum(p * self.lower_value(xx, bb) for xx, p, bb in self.root if xx != x)
        rest_u = sum(p * self.upper_value(xx, bb) for xx, p, bb in self.root if xx != x)
        target = (lo_root - rest) / p0
        target_u = (lo_root + eps - rest_u) / p0
        path: list[tuple[int, np.ndarray]] = []
        t = 0
        while True:
            key = (x, np.round(b, 12).tobytes())
            if key not in self.seen:
                self.seen.add(key)
            ev = self.evaluate(x, b)
            lo = max(ev.lower, self.lower_value(x, b))
            up = min(ev.upper, self.upper_value(x, b))
            path.append((x, b))
            thresh = eps * g**-t
            if up - lo <= thresh or (up <= target and up <= target_u) or t >= self.o.max_depth:
                break
            a = int(np.argmax(ev.qU))
            best, pick = -np.inf, None
            for part in ev.parts:
                cols = np.flatnonzero((part.batch.action == a) & (part.p > ZERO))
                if not len(cols):
                    continue
                score = (part.up[cols] - part.lo[cols]) - part.p[cols] * (thresh / g)
                k = int(np.argmax(score))
                if score[k] > best:
                    best, pick = float(score[k]), (part, int(cols[k]))
            if pick is None:
                break
            part, k = pick
            pk = float(part.p[k])
            # the child's targets: the values it needs so that this belief meets its own
            target = (max(target, lo) - (ev.qL[a] - g * part.lo[k])) / (g * pk)
            target_u = (max(target_u, lo + thresh) - (ev.qU[a] - g * part.up[k])) / (g * pk)
            x, b = part.batch.x2, part.W[:, k] / pk
            t += 1
        for xx, bb in reversed(path):
            self.backup(xx, bb)
        self.stats.trials += 1

    def run(self) -> Solution:
        o = self.o
        history: list[tuple[float, float, float]] = []
        lo, up = self.root_bounds()
        history.append((time.perf_counter() - self.t0, lo, up))
        deadline = None if o.time_budget is None else self.t0 + o.time_budget
        last_report = time.perf_counter()
        while up - lo > o.target_gap:
            if o.max_trials is not None and self.stats.trials >= o.max_trials:
                break
            now = time.perf_counter()
            if deadline is not None and now >= deadline:
                break
            eps = max(o.target_gap, o.epsilon_fraction * (up - lo))
            self.trial(eps)
            lo2, up2 = self.root_bounds()
            lo, up = max(lo, lo2), min(up, up2)
            history.append((time.perf_counter() - self.t0, lo, up))
            if o.report_every and time.perf_counter() - last_report >= o.report_every:
                last_report = time.perf_counter()
                progress.report(
                    f"point-based: {last_report - self.t0:.0f} s, lower {lo:.6g}, upper {up:.6g}, "
                    f"{sum(L.m for L in self.lower)} vectors, {self.stats.backups} backups"
                )
        st = self.stats
        st.vectors = sum(L.m for L in self.lower)
        st.points = sum(len(U) for U in self.upper)
        st.beliefs = len(self.seen)
        st.seconds = time.perf_counter() - self.t0
        policy = AlphaPolicy(
            [L.matrix.copy() for L in self.lower], [L.act[: L.m].copy() for L in self.lower], self.fm
        )
        return Solution(lo, up, policy, history, st, self.upper)


def solve(
    arrays: SparseArrays,
    *,
    time_budget: float | None = 10.0,
    target_gap: float = 1e-3,
    max_trials: int | None = None,
    observed: Any = None,
    **options: Any,
) -> Solution:
    """Bound the optimal discounted value of a finite POMDP at its start belief (see the module docstring).

    Parameters
    ----------
    arrays : SparseArrays
        The model (costs ``C`` are negated rewards); its discount must be below 1.
    time_budget : float or None, optional
        Seconds for the whole solve, the initial bounds included.
    target_gap : float, optional
        Stop once the upper minus the lower bound at the start belief is at most this.
    max_trials : int, optional
        Stop after this many trials.
    observed : array_like of int, optional
        The observed part of each state (default: ``arrays.observed`` where it exists).
    **options
        Further fields of :class:`SolverOptions`.

    Returns
    -------
    Solution

    Examples
    --------
    >>> import numpy as np
    >>> from beliefplan.pomdp.arrays import SparseArrays
    >>> hear = [[0.85, 0.15], [0.15, 0.85]]
    >>> T = [np.eye(2), np.full((2, 2), 0.5), np.full((2, 2), 0.5)]
    >>> O = [hear, np.full((2, 2), 0.5), np.full((2, 2), 0.5)]
    >>> C = [[1.0, 1.0], [100.0, -10.0], [-10.0, 100.0]]
    >>> sol = solve(SparseArrays.from_dense(T, O, C, [0.5, 0.5], 0.95), time_budget=5, target_gap=1e-4)
    >>> round(sol.lower, 3), sol.gap <= 1e-4
    (19.371, True)
    """
    t0 = time.perf_counter()
    g = float(arrays.discount)
    if not 0.0 < g < 1.0:
        raise InvalidProblem(
            f"infinite-horizon solving needs a discount below 1, got {arrays.discount!r} "
            "(give a finite horizon instead)"
        )
    opts = SolverOptions(time_budget=time_budget, target_gap=target_gap, max_trials=max_trials, **options)
    return _Solver(arrays, opts, t0, observed).run()


#: Seconds :func:`plan_infinite` runs when no time budget is given.
DEFAULT_TIME_BUDGET = 60.0
#: The gap at the start belief :func:`plan_infinite` stops at when none is given (SARSOP's default precision).
DEFAULT_TARGET_GAP = 1e-3


def plan_infinite(
    problem: Any,
    *,
    time_budget: float | None = None,
    target_gap: float | None = None,
    belief: Any = None,
    **options: Any,
) -> Any:
    """What :func:`beliefplan.plan` does with ``horizon=None``: :func:`solve` on a finite POMDP.

    Returns an :class:`~beliefplan.plans.alpha.AlphaPlan`.  ``time_budget``
    defaults to :data:`DEFAULT_TIME_BUDGET` seconds and ``target_gap`` to
    :data:`DEFAULT_TARGET_GAP`.

    Raises
    ------
    InvalidProblem
        The problem is not a finite POMDP (a :class:`~beliefplan.DiscretePOMDP`), its discount is
        not below 1, or an option is out of range.
    """
    import dataclasses

    from ..plans.alpha import alpha_plan_for

    if not hasattr(problem, "sparse_arrays"):
        raise InvalidProblem(
            f"horizon=None (infinite horizon) needs a finite POMDP (DiscretePOMDP); "
            f"{getattr(problem, 'name', problem)!r} is a {type(problem).__name__}: "
            "give a finite horizon"
        )
    g = problem.discount
    if not 0.0 < g < 1.0:
        raise InvalidProblem(
            f"horizon=None (infinite horizon) needs a discount below 1; "
            f"{problem.name!r} has discount {g!r}: give a finite horizon"
        )
    budget = DEFAULT_TIME_BUDGET if time_budget is None else time_budget
    gap = DEFAULT_TARGET_GAP if target_gap is None else target_gap
    opts = SolverOptions(time_budget=budget, target_gap=gap, **options)  # validates before any work
    arrays = problem.sparse_arrays()
    if belief is not None:
        probs = np.asarray(getattr(belief, "probs", belief), dtype=float)
        if probs.shape != (arrays.n_states,):
            raise InvalidProblem(f"belief must have {arrays.n_states} probabilities, got shape {probs.shape}")
        arrays = dataclasses.replace(arrays, start=probs)
    t0 = time.perf_counter()
    sol = _Solver(arrays, opts, t0).run()
    return alpha_plan_for(problem, sol, opts)
