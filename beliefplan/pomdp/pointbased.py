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
    at most the value of following its action and then the vectors it was made
    from (its continuations, which it keeps: the vectors form a finite-state
    controller, Hansen 1998), so :math:`V_L` is what the greedy policy of
    :math:`\\Gamma` (:class:`~beliefplan.pomdp.policy.AlphaPolicy`) achieves at
    least.  A new vector pointwise dominated by a kept one is dropped, and kept
    vectors it dominates are removed (their references now lead to the new
    one), which never lowers :math:`V_L` anywhere.  While the vectors are small
    together, the controller's exact value raises them all
    (:meth:`_Solver.evaluate_controller`), and a policy-improvement step
    re-points each node's continuations to the best vectors at its
    successors now and adds the re-pointed controller's exact values
    (:meth:`_Solver.improve_controller`: this closes cycles, such as Tiger's
    listen-then-open, that backups alone only unroll a trial at a time); vectors that win at no backed-up
    belief and that no kept vector continues with are pruned
    (:meth:`_Solver.prune_lower`, SARSOP's pruning kept sound).
Upper bound
    The fast informed bound and a sawtooth point set over it
    (:mod:`beliefplan.pomdp.upper`), tightened by a backup at each visited
    belief, and after each trial by value iteration on the graph of backed-up
    beliefs (:meth:`_Solver.sweep_upper`: a child that is a node is valued by
    the node, the others by the sawtooth), which maps upper bounds to upper
    bounds.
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

The inner loops run compiled (:mod:`beliefplan.pomdp.kernels`, numba) or in
numpy (:mod:`beliefplan.pomdp.kernels_np`), with the same results
(:attr:`SolverOptions.kernels`).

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
E. A. Hansen, "Solving POMDPs by searching in policy space", UAI 1998.
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .. import progress
from ..errors import InvalidProblem
from . import kernels_np  # the default inner loops: imported with the solver, not on its clock
from .arrays import SparseArrays
from .factored import ZERO, Factored
from .policy import AlphaPolicy
from .upper import FIBResult, Sawtooth, fast_informed_bound

__all__ = ["SolverOptions", "SolverStats", "Solution", "solve"]


#: The choices of :attr:`SolverOptions.kernels`.
KERNELS = ("auto", "numba", "numpy")
#: Groups of at most this many states have their corners backed up too (:meth:`_Solver.sweep_upper`).
CORNER_MAX_STATES = 32
#: Rounds of :meth:`_Solver.sweep_upper` (revaluing small groups' children that are not nodes between them).
SWEEP_ROUNDS = 30
#: ``kernels="auto"`` compiles (numba) for groups of more states than this ...
AUTO_MIN_STATES = 32
#: ... when the time budget is at least this many seconds (or there is none), switching after
#: :data:`AUTO_SWITCH_AFTER` seconds: numba's import and the loading of the compiled code cost about a
#: second on a quiet machine (three under load), more than a short run gains.
AUTO_MIN_BUDGET = 10.0
AUTO_SWITCH_AFTER = 2.0


def _kernels(opts: SolverOptions, fm: Factored) -> tuple[Any, str, bool]:
    """The inner loops to start with (:mod:`.kernels` compiled, :mod:`.kernels_np` numpy), and whether to
    switch to the compiled ones once the run has lasted :data:`AUTO_SWITCH_AFTER` seconds."""
    want = opts.kernels
    later = False
    if want == "auto":
        big = max(fm.size(x) for x in range(fm.n_groups)) > AUTO_MIN_STATES
        long = opts.time_budget is None or opts.time_budget >= AUTO_MIN_BUDGET
        later = big and long
        want = "numpy"
    if want == "numba":
        kernels = _compiled()
        if kernels is None:
            raise InvalidProblem("kernels='numba' needs numba installed")
        return kernels, "numba", False
    return kernels_np, "numpy", later


def _compiled() -> Any:
    """:mod:`.kernels`, or ``None`` where numba cannot be imported."""
    try:
        from . import kernels
    except ImportError:  # numba is a declared dependency, but may fail to import on a platform
        return None
    return kernels


def _blas_threads(n: int | None) -> Any:
    """A context limiting the BLAS library's threads to ``n`` during a solve (``None``: as they are).

    The solver's products are small (successor beliefs times vectors, a few
    hundred by a few hundred): threads gain nothing on them, and on a machine
    whose cores are busy they wait for each other.  OpenBLAS's two threads made
    a 150 x 870 by 870 x 85 product (TagAvoid's) take 4.3 ms where one thread
    took 0.72 ms, at a load of 6 on 2 cores.
    """
    if n is None:
        return contextlib.nullcontext()
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # a declared dependency; without it, the threads stay as they are
        return contextlib.nullcontext()
    return threadpool_limits(limits=n, user_api="blas")


@dataclass(frozen=True)
class SolverOptions:
    """Options of :func:`solve` (see there).

    Besides the budget, the gap and the trials' shape: ``sweeps`` (value
    iteration of the upper bound on the graph of backed-up beliefs, and the
    controller's exact value below), ``improve`` (with ``sweeps``: the
    policy-improvement step of the controller after each trial),
    ``blas_threads`` (the BLAS library's threads during the solve, 1 by
    default, ``None`` to leave them: :func:`_blas_threads`),
    ``prune`` (pruning at backed-up beliefs)
    and ``kernels`` (``"auto"``, ``"numba"`` or ``"numpy"``: which inner loops
    run; "auto" starts with numpy and compiles after :data:`AUTO_SWITCH_AFTER`
    seconds of a long run).  None of them changes what the bounds mean.
    """

    time_budget: float | None = 10.0
    target_gap: float = 1e-3
    max_trials: int | None = None
    epsilon_fraction: float = 0.5
    max_depth: int = 400
    init_fraction: float = 0.25
    report_every: float = 5.0
    sweeps: bool = True
    kernels: str = "auto"
    prune: bool = True
    improve: bool = True
    blas_threads: int | None = 1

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
        if self.kernels not in KERNELS:
            raise InvalidProblem(f"kernels must be one of {', '.join(KERNELS)}, got {self.kernels!r}")
        bt = self.blas_threads
        if bt is not None and not (isinstance(bt, int) and not isinstance(bt, bool) and bt >= 1):
            raise InvalidProblem(f"blas_threads must be an integer >= 1 or None, got {bt!r}")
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
    kernels : str
        ``"numba"`` or ``"numpy"``: which inner loops ran at the end (:attr:`SolverOptions.kernels`;
        ``"auto"`` starts with numpy and may switch).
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
    kernels: str = ""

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
    """One group's alpha vectors, stored as rows (grown by doubling)."""

    def __init__(self, n: int, cap: int = 32, K: Any = None) -> None:  # noqa: N803
        if K is None:
            K = kernels_np  # noqa: N806
        self.K = K
        self.V = np.zeros((cap, n))
        self.act = np.zeros(cap, dtype=np.int64)
        self.ids = np.zeros(cap, dtype=np.int64)  # each vector's identity (a controller node)
        self.m = 0
        self.evicted: list[int] = []  # the ids the last add removed
        self.blocker = -1  # the id of the vector that kept the last add out

    @property
    def matrix(self) -> np.ndarray:
        """The vectors as columns, shape ``(n, m)``."""
        return self.V[: self.m].T

    def add(self, alpha: np.ndarray, action: int, tol: float, vid: int = -1) -> int:
        """Add ``alpha`` (id ``vid``) unless a kept vector dominates it; drop the kept ones it dominates.

        Returns how many vectors were pruned (``-1``: ``alpha`` itself was not
        added, and :attr:`blocker` is the id of a vector that dominates it);
        :attr:`evicted` lists the ids removed.
        """
        K = self.K  # noqa: N806
        self.evicted = []
        if self.m and K.dominated_by(alpha, self.V, self.m, tol):
            hit = np.flatnonzero(np.all(self.V[: self.m] >= alpha - tol, axis=1))
            self.blocker = int(self.ids[hit[0]])
            return -1
        removed = 0
        if self.m:
            dominated = K.dominates(alpha, self.V, self.m)
            removed = int(dominated.sum())
        if removed:
            keep = np.flatnonzero(~dominated)
            k = len(keep)
            self.V[:k] = self.V[keep]
            self.evicted = self.ids[: self.m][dominated].tolist()
            self.act[:k] = self.act[keep]
            self.ids[:k] = self.ids[keep]
            self.m = k
        if self.m >= self.V.shape[0]:
            cap = 2 * self.V.shape[0]
            V = np.zeros((cap, self.V.shape[1]))
            V[: self.m] = self.V[: self.m]
            self.V = V
            self.act = np.resize(self.act, cap)
            self.ids = np.resize(self.ids, cap)
        self.V[self.m] = alpha
        self.act[self.m] = action
        self.ids[self.m] = vid
        self.m += 1
        return removed

    def value(self, b: np.ndarray) -> float:
        return float((self.V[: self.m] @ b).max())


@dataclass
class _Part:
    """One batch of successors (:class:`~beliefplan.pomdp.factored.Batch`) at a belief, with their bounds."""

    batch: Any
    W: np.ndarray  # (columns, n2) unnormalized successor beliefs, one per row
    p: np.ndarray  # (columns,) their probabilities
    lo: np.ndarray  # (columns,) P(o) * lower bound at the successor
    up: np.ndarray  # (columns,) P(o) * upper bound at the successor
    j: np.ndarray  # (columns,) the best lower vector at each successor


@dataclass
class _Eval:
    """Everything about one belief's actions."""

    qL: np.ndarray  # (A,)
    qU: np.ndarray  # (A,)
    qR: np.ndarray  # (A,) the immediate rewards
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
        self.K, self.kernels, self.switch_later = _kernels(opts, fm)
        self.g = g = fm.discount
        n_a = fm.n_actions
        budget = opts.time_budget
        deadline = None if budget is None else t0 + opts.init_fraction * budget
        self.fib: FIBResult = fast_informed_bound(fm, deadline=deadline)
        Q = self.fib.Q
        self.upper = [Sawtooth(Q[:, grp].max(axis=0), Q[:, grp], self.K) for grp in fm.groups]
        R = -np.asarray(arrays.C, dtype=float)
        scale = max(1.0, float(np.abs(R).max(initial=0.0)) / (1.0 - g))
        self.tol = 1e-10 * scale
        self.vmax = float(np.abs(R).max(initial=0.0)) / (1.0 - g)  # |V*| is at most this
        if fm.n_decisions:
            self.vmax = max(self.vmax, float(np.abs(np.concatenate(fm.decisions, axis=1)).max(initial=0.0)))
        self.lower = [_Lower(fm.size(x), K=self.K) for x in range(fm.n_groups)]
        # the controller (see :meth:`evaluate_controller`): each vector's action and, per batch, the
        # vector it continues with after each column of that action; removed vectors are aliased to one
        # that dominates them
        self.refs: dict[int, tuple[int, int, list[tuple[int, np.ndarray, np.ndarray]]]] = {}
        self.alias: dict[int, int] = {}
        self.origin: dict[int, np.ndarray] = {}  # the belief each vector made by a backup was made at
        self.n_ids = 0
        self._colmats: dict[tuple[int, int, int], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.controller_seconds = 0.0
        self.controller_ok = True
        self._prune_at = 64  # prune the lower bound at sampled beliefs when it has this many vectors
        self._add_blind_policies(arrays, R, scale, deadline)
        for x in range(fm.n_groups):
            for k in range(fm.n_decisions):
                self._add_lower(x, fm.decisions[x][k], n_a + k, None)
        self.root = fm.split(arrays.start)
        self.seen: set[tuple[int, float]] = set()
        hash_rng = np.random.default_rng(20081)  # fixed: keys are internal, never compared across runs
        self._hash = [hash_rng.random(fm.size(x)) + 0.5 for x in range(fm.n_groups)]
        # the graph of backed-up beliefs, for the upper bound's value iteration (:meth:`sweep_upper`)
        self.node_of: dict[tuple[int, float], int] = {}
        self.node_xb: list[tuple[int, np.ndarray]] = []
        # per node: rewards, best decision, and per column: action, P(o), child node, fallback; small children
        self.node_rec: list[tuple[Any, ...]] = []
        self.node_vU: list[float] = []
        self.corner_nodes: list[tuple[int, int, int]] = []  # (node, group, state)
        # small groups: back up at every corner too, so that the sweeps lower the sawtooth's corners
        for x in range(fm.n_groups):
            n = fm.size(x)
            if n <= CORNER_MAX_STATES:
                for s in range(n):
                    e = np.zeros(n)
                    e[s] = 1.0
                    self.backup(x, e)
                    self.corner_nodes.append((self.node_of[self._key(x, e)], x, s))
        self.stats.init_seconds = time.perf_counter() - t0
        self.stats.fib_iterations = self.fib.iterations
        self.stats.fib_converged = self.fib.converged
        self.stats.kernels = self.kernels

    def _add_blind_policies(self, arrays: SparseArrays, R: np.ndarray, scale: float,  # noqa: N803
                            deadline: float | None) -> None:
        """The lower bound's first vectors: each blind policy "always ``a``", by
        :math:`\\alpha \\leftarrow R_a + \\gamma T_a \\alpha` from :math:`\\min R_a / (1 - \\gamma)`
        (increasing lower bounds), every action at once through one block-diagonal product."""
        fm, g, n_a, budget = self.fm, self.g, self.fm.n_actions, self.o.time_budget
        import scipy.sparse as sp

        n_s = arrays.n_states
        Tblk = sp.block_diag([t.tocsr() for t in arrays.T], format="csr")  # noqa: N806
        blind_all = np.repeat(R.min(axis=1, initial=0.0) / (1.0 - g), n_s)
        Rflat = R.ravel()  # noqa: N806
        for _ in range(10_000):
            nxt = Rflat + g * (Tblk @ blind_all)
            np.maximum(nxt, blind_all, out=nxt)  # monotone; guards round-off only
            done = float(np.abs(nxt - blind_all).max()) <= 1e-9 * scale
            blind_all = nxt
            if done or (deadline is not None and time.perf_counter() >= deadline + 0.1 * (budget or 0)):
                break
        for a in range(n_a):
            alpha = blind_all[a * n_s : (a + 1) * n_s]
            blind = {x: self.n_ids + x for x in range(fm.n_groups)}  # "always a" continues with itself
            for x, grp in enumerate(fm.groups):
                refs = []
                for bi, bt in enumerate(fm.batches(x)):
                    cols = np.flatnonzero(bt.action == a)
                    if len(cols):
                        refs.append((bi, cols, np.full(len(cols), blind[bt.x2], dtype=np.int64)))
                self._add_lower(x, alpha[grp], a, refs)

    # ----------------------------------------------------------------- bounds
    def use_compiled(self) -> None:
        """From now on, the compiled kernels (same arrays, same results: ``test_kernels.py``)."""
        self.switch_later = False
        K = _compiled()  # noqa: N806
        if K is None:
            return
        self.K, self.kernels = K, "numba"
        for L in self.lower:
            L.K = K
        for U in self.upper:
            U.K = K

    def _add_lower(self, x: int, alpha: np.ndarray, action: int, refs: Any, vid: int = -1) -> bool:
        """Add a vector (a controller node: ``refs`` its continuations, ``None`` for a decision); ``vid``:
        its id, allocated before (default: the next); returns whether it was kept."""
        if vid < 0:
            vid = self.n_ids
            self.n_ids += 1
        low = self.lower[x]
        r = low.add(alpha, action, self.tol, vid)
        if r < 0:
            self.alias[vid] = low.blocker
            self.stats.pruned += 1
            return False
        self.stats.pruned += r
        for old in low.evicted:
            self.alias[old] = vid
            self.refs.pop(old, None)
            self.origin.pop(old, None)
        if refs is not None:
            self.refs[vid] = (x, action, refs)
        return True

    def _resolve(self, vid: int) -> int:
        """The live vector that ``vid`` stands for (itself, or the one that removed it)."""
        path = []
        while vid in self.alias:
            path.append(vid)
            vid = self.alias[vid]
        for p in path[:-1]:  # path compression
            self.alias[p] = vid
        return vid

    def _colmat(self, x: int, bi: int, col: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:math:`\\gamma\\, T_a(s, s') O_a(s', o)` of one batch column, as COO ``(s, s', value)``."""
        key = (x, bi, col)
        hit = self._colmats.get(key)
        if hit is None:
            bt = self.fm.batches(x)[bi]
            T = bt.blocks[int(bt.block[col])].T.tocoo()
            hit = (T.row.astype(np.int64), T.col.astype(np.int64), self.g * T.data * bt.O[T.col, col])
            self._colmats[key] = hit
        return hit

    def prune_lower(self) -> int:
        """Drop the vectors that are best at no backed-up belief and that no kept vector continues with.

        SARSOP prunes vectors that win at none of the sampled beliefs
        (Kurniawati et al. 2008, sec. 4.3).  Here the kept set is closed under
        the vectors' continuations as well, so that every kept vector is still
        at most the backup of kept vectors, :math:`V_L \\le H V_L` holds
        everywhere, and the greedy policy of the vectors still earns
        :math:`V_L` (Smith and Simmons 2005, Theorem 1).  :math:`V_L` is
        unchanged at every backed-up belief, and every group keeps at least
        one vector.  Returns how many were dropped.
        """
        fm = self.fm
        by: dict[int, list[np.ndarray]] = {}
        for x, b in self.node_xb:
            by.setdefault(x, []).append(b)
        for x, _p, b in self.root:
            by.setdefault(x, []).append(b)
        keep: set[int] = set()
        for x, bs in by.items():
            L = self.lower[x]
            if L.m:
                win = np.argmax(np.vstack(bs) @ L.V[: L.m].T, axis=1)
                keep.update(int(v) for v in L.ids[np.unique(win)])
        for L in self.lower:  # every group keeps a vector (its best at the uniform belief): a group
            if L.m:  # that no trial has reached yet would otherwise be left with a lower bound of -inf
                keep.add(int(L.ids[int(np.argmax(L.V[: L.m].sum(axis=1)))]))
        todo = list(keep)
        while todo:  # close under continuations
            ref = self.refs.get(todo.pop())
            if ref is None:
                continue
            for _bi, _cols, kids in ref[2]:
                for k in set(kids.tolist()):
                    k = self._resolve(k)
                    if k not in keep:
                        keep.add(k)
                        todo.append(k)
        dropped = 0
        for x in range(fm.n_groups):
            L = self.lower[x]
            ids = L.ids[: L.m]
            mask = np.fromiter((int(v) in keep for v in ids), dtype=bool, count=L.m)
            gone = int(L.m - mask.sum())
            if gone:
                for vid in ids[~mask].tolist():
                    self.refs.pop(vid, None)
                    self.origin.pop(vid, None)
                k = int(mask.sum())
                L.V[:k] = L.V[: L.m][mask]
                L.act[:k] = L.act[: L.m][mask]
                L.ids[:k] = ids[mask]
                L.m = k
                dropped += gone
        self.stats.pruned += dropped
        return dropped

    def _controller_values(
        self, nodes: dict[int, tuple[int, int, list[Any]]]
    ) -> dict[int, np.ndarray] | None:
        """The exact values of the controller nodes ``nodes`` (id -> (group, action, continuations)).

        Solves :math:`\\alpha_k = R_{a_k} + \\gamma \\sum_{x', o} T_{a_k} \\mathrm{diag}(O_{a_k, o})\\,
        \\alpha_{c(k, x', o)}` for the nodes' vectors, a continuation outside ``nodes`` (a decision, a
        vector without continuations, or a kept vector when ``nodes`` are new) counting as the
        constant it holds now.  ``None`` where the solution is not finite.
        """
        fm = self.fm
        offset: dict[int, int] = {}
        off = 0
        for vid, (x, _a, _refs) in nodes.items():
            offset[vid] = off
            off += fm.size(x)
        rhs = np.zeros(off)
        rows: list[np.ndarray] = []
        cols: list[np.ndarray] = []
        vals: list[np.ndarray] = []
        where: dict[int, tuple[int, int]] | None = None
        for vid, (x, a, refs) in nodes.items():
            o = offset[vid]
            n = fm.size(x)
            rhs[o : o + n] += fm.R[x][a]
            for bi, cs, kids in refs:
                x2 = fm.batches(x)[bi].x2
                for col, kid in zip(cs.tolist(), kids.tolist()):
                    if kid not in offset:
                        kid = self._resolve(kid)
                    s1, s2, v = self._colmat(x, bi, col)
                    if kid in offset:
                        rows.append(s1 + o)
                        cols.append(s2 + offset[kid])
                        vals.append(v)
                    else:  # a constant
                        if where is None:
                            where = {int(i): (xx, r) for xx, L in enumerate(self.lower)
                                     for r, i in enumerate(L.ids[: L.m].tolist())}
                        _x2, r2 = where[kid]
                        rhs[o : o + n] += np.bincount(s1, weights=v * self.lower[x2].V[r2, s2], minlength=n)
        import scipy.sparse as sp

        A = sp.csc_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(off, off)
        ) if vals else sp.csc_matrix((off, off))
        if off <= 1500:
            sol = np.linalg.solve(np.eye(off) - A.toarray(), rhs)
        else:
            from scipy.sparse.linalg import spsolve

            sol = spsolve(sp.identity(off, format="csc") - A, rhs)
        if not np.all(np.isfinite(sol)):
            return None
        return {vid: sol[o : o + fm.size(nodes[vid][0])] for vid, o in offset.items()}

    def _live(self) -> dict[int, tuple[int, int]]:
        """Every kept vector's id -> (group, row)."""
        return {int(i): (x, r) for x, L in enumerate(self.lower) for r, i in enumerate(L.ids[: L.m].tolist())}

    def evaluate_controller(self, max_unknowns: int = 3000) -> bool:
        """Raise every vector to the exact value of the controller it heads (policy evaluation).

        A vector with its action and its continuation vectors is a node of a
        finite-state controller (Hansen 1998); its value solves
        :math:`\\alpha_k = R_{a_k} + \\gamma \\sum_{x', o} T_{a_k} \\mathrm{diag}(O_{a_k, o})\\,
        \\alpha_{c(k, x', o)}`.  Every vector is at most that value (it was made
        by a backup of continuations that have only risen since, or they were
        replaced by vectors that dominate them), so the solution raises the
        lower bound and keeps it the value of an executable policy.  Solved
        directly (sparse LU) when the vectors have at most ``max_unknowns``
        entries together; returns whether it ran.
        """
        t = time.perf_counter()
        fm = self.fm
        where = self._live()
        nodes = {vid: ref for vid, ref in self.refs.items() if vid in where}
        if not nodes or sum(fm.size(x) for x, _a, _r in nodes.values()) > max_unknowns:
            return False
        sol = self._controller_values(nodes)
        if sol is not None:
            for vid, v in sol.items():
                x, r = where[vid]
                L = self.lower[x]
                np.maximum(L.V[r], v, out=L.V[r])
        self.controller_seconds += time.perf_counter() - t
        return True

    def improve_controller(self, max_unknowns: int = 3000) -> int:
        """Policy improvement: re-point every node's continuations, and add the new controller's values.

        Each kept vector made by a backup at a belief :math:`b_k` is a node of
        a finite-state controller (:meth:`evaluate_controller`); its
        continuations were the best vectors when it was made.  Here each node
        gets a copy whose continuation after each successor
        :math:`b_{k, x', o}` is the best vector there *now* (the copy of it
        where it has one, so that the copies form a controller of their own:
        this closes cycles, such as Tiger's listen-open-listen, that backups
        alone only unroll), the copies are evaluated exactly as a
        controller (:meth:`_controller_values`, the other vectors as
        constants), and added as new vectors (Hansen 1998's policy
        improvement, re-pointing at the nodes' beliefs).  A copy's value is
        what executing its controller earns at least, so :math:`V_L` stays a
        lower bound, and the kept vectors stay (unless a copy dominates them),
        so :math:`V_L` falls nowhere.  Runs when the copies have at most
        ``max_unknowns`` entries together; returns how many copies were kept.
        """
        t = time.perf_counter()
        fm = self.fm
        where = self._live()
        old = [vid for vid in self.origin if vid in where and vid in self.refs]
        if not old or sum(fm.size(self.refs[v][0]) for v in old) > max_unknowns:
            return 0
        copy = {vid: self.n_ids + i for i, vid in enumerate(old)}
        self.n_ids += len(old)
        nodes: dict[int, tuple[int, int, list[Any]]] = {}
        for vid in old:
            x, a, refs = self.refs[vid]
            b = self.origin[vid]
            before = {bi: kids for bi, _cs, kids in refs}
            new_refs = []
            for bi, bt in enumerate(fm.batches(x)):
                cs = np.flatnonzero(bt.action == a)
                if not len(cs):
                    continue
                L2 = self.lower[bt.x2]
                pred = (bt.Tt @ b).reshape(-1, fm.size(bt.x2))
                W = pred[bt.block[cs]] * bt.O[:, cs].T
                vals = W @ L2.V[: L2.m].T
                best = vals.argmax(axis=1)
                kids = L2.ids[best].copy()
                prev = before.get(bi)
                if prev is not None:  # keep a continuation that is as good (and any where P(o) = 0)
                    pos = np.array([where.get(self._resolve(int(k)), (bt.x2, -1))[1] for k in prev])
                    ok = pos >= 0
                    same = np.zeros(len(cs), dtype=bool)
                    top = vals[np.arange(len(cs)), best]
                    same[ok] = vals[np.flatnonzero(ok), pos[ok]] >= top[ok] - self.tol
                    kids[same] = L2.ids[pos[same]]
                new_refs.append((bi, cs, np.array([copy.get(int(k), int(k)) for k in kids], dtype=np.int64)))
            nodes[copy[vid]] = (x, a, new_refs)
        sol = self._controller_values(nodes)
        kept = 0
        if sol is not None:
            beliefs = [self.origin[vid] for vid in old]  # an added copy may remove its original
            for vid, b in zip(old, beliefs):
                nid = copy[vid]
                x, a, refs = nodes[nid]
                if self._add_lower(x, sol[nid], a, refs, vid=nid):
                    self.origin[nid] = b
                    kept += 1
        self.controller_seconds += time.perf_counter() - t
        return kept

    def evaluate(self, x: int, b: np.ndarray) -> _Eval:
        fm, g, K = self.fm, self.g, self.K
        qR = fm.R[x] @ b
        qL = qR.copy()
        qU = qR.copy()
        parts = []
        for bt in fm.batches(x):
            low, up = self.lower[bt.x2], self.upper[bt.x2]
            Tt = bt.Tt
            W, p, lo, upv, j = K.eval_batch(
                b, Tt.indptr, Tt.indices, Tt.data, fm.size(bt.x2), bt.O, bt.block, bt.action,
                low.V, low.m, up.c, up._ptr, up._idx, up._inv, up._d, up._order, up.m, up.F, g, qL, qU,
            )
            parts.append(_Part(bt, W, p, lo, upv, j))
        dec = fm.decisions[x] @ b
        return _Eval(qL, qU, qR, dec, parts)

    def lower_value(self, x: int, b: np.ndarray) -> float:
        low = self.lower[x]
        return float(self.K.lower_value(b, low.V, low.m)[0])

    def upper_value(self, x: int, b: np.ndarray) -> float:
        up = self.upper[x]
        u = self.K.saw_value(b, up.c, up._ptr, up._idx, up._inv, up._d, up._order, up.m, up.F)
        return max(float(u), self.lower_value(x, b))

    def root_bounds(self) -> tuple[float, float]:
        lo = sum(p * self.lower_value(x, b) for x, p, b in self.root)
        up = sum(p * self.upper_value(x, b) for x, p, b in self.root)
        return float(lo), float(up)

    def backup(self, x: int, b: np.ndarray, ev: _Eval | None = None) -> _Eval:
        """Back both bounds up at ``(x, b)``; return the evaluation the backup used (``ev``: one made
        with the bounds as they are now)."""
        if ev is None:
            ev = self.evaluate(x, b)
        self.stats.backups += 1
        fm = self.fm
        a = int(np.argmax(ev.qL))
        if ev.qL[a] > self.lower_value(x, b) + self.tol and not (ev.dec.size and ev.dec.max() >= ev.qL[a]):
            alpha = fm.R[x][a].copy()
            refs = []
            for bi, part in enumerate(ev.parts):
                bt = part.batch
                cs = np.flatnonzero(bt.action == a)
                if len(cs):
                    refs.append((bi, cs, self.lower[bt.x2].ids[part.j[cs]]))
                Tt = bt.Tt
                self.K.alpha_batch(
                    alpha, a, self.g, Tt.indptr, Tt.indices, Tt.data, fm.size(bt.x2), bt.O,
                    bt.block, bt.action, part.j, self.lower[bt.x2].V,
                )
            if self._add_lower(x, alpha, a, refs):
                self.origin[self.n_ids - 1] = b
        u = ev.upper
        if u < self.upper_value(x, b) - self.tol:
            self.upper[x].add(b, u)
        self._record(x, b, ev, u)
        return ev

    def _key(self, x: int, b: np.ndarray) -> tuple[int, float]:
        """A belief's key: its group and the product of its entries, rounded, with a fixed random vector."""
        return (x, float(np.round(b, 10) @ self._hash[x]))

    def _record(self, x: int, b: np.ndarray, ev: _Eval, u: float) -> None:
        """Keep the backed-up belief as a node of the graph :meth:`sweep_upper` iterates on."""
        key = self._key(x, b)
        i = self.node_of.get(key)
        if i is None:
            i = self.node_of[key] = len(self.node_xb)
            self.node_xb.append((x, b))
            self.node_vU.append(u)
        else:
            self.node_vU[i] = min(self.node_vU[i], u)
        acts, ps, kids, fbs = [], [], [], []
        small: list[tuple[int, np.ndarray, np.ndarray]] = []  # (x2, positions, W rows) of unlinked children
        at = 0
        for part in ev.parts:
            live = np.flatnonzero(part.p > ZERO)
            if not len(live):
                continue
            x2 = part.batch.x2
            pl = part.p[live]
            Wn = part.W[live] / pl[:, None]  # the children exactly as a trial computes them
            get = self.node_of.get
            found = [get((x2, h), -1) for h in (np.round(Wn, 10) @ self._hash[x2]).tolist()]
            fb = part.up[live].copy()
            for r, k in enumerate(found):
                if k < 0:
                    continue
                # the node's belief may differ from the child's in the last digits (or, were two keys to
                # collide, by much): V* moves by at most |b - b'|_1 * vmax, which the link adds
                gap = float(np.abs(self.node_xb[k][1] - Wn[r]).sum())
                if gap > 1e-8:
                    found[r] = -1
                else:
                    fb[r] = pl[r] * gap * self.vmax
            kid = np.array(found, dtype=np.int64)
            if self.fm.size(x2) <= CORNER_MAX_STATES and (kid < 0).any():
                un = np.flatnonzero(kid < 0)
                small.append((x2, at + un, part.W[live[un]]))
            at += len(live)
            kids.append(kid)
            acts.append(part.batch.action[live])
            ps.append(pl)
            fbs.append(fb)
        cat = np.concatenate
        empty_i, empty_f = np.zeros(0, dtype=np.int64), np.zeros(0)
        rec = (
            ev.qR,
            float(ev.dec.max(initial=-np.inf)),
            cat(acts) if acts else empty_i,
            cat(ps) if ps else empty_f,
            cat(kids) if kids else empty_i,
            cat(fbs) if fbs else empty_f,
            small,
        )
        if i < len(self.node_rec):
            self.node_rec[i] = rec
        else:
            self.node_rec.append(rec)

    def sweep_upper(self) -> None:
        """Value iteration of the upper bound on the graph of backed-up beliefs (``upper_sweep``).

        Each node's value falls to the best Q-value its children's values give,
        until nothing falls by more than the tolerance; a node whose value is
        now below the sawtooth's at its belief becomes a point.
        """
        for i, x, _s in self.corner_nodes:  # their children may have become nodes since
            self.backup(x, self.node_xb[i][1])
        n = len(self.node_rec)
        if n == 0:
            return
        recs = self.node_rec
        lens = np.array([len(r[2]) for r in recs], dtype=np.int64)
        ptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(lens, out=ptr[1:])
        act = np.concatenate([r[2] for r in recs])
        p = np.concatenate([r[3] for r in recs])
        child = np.concatenate([r[4] for r in recs])
        fb = np.concatenate([r[5] for r in recs])
        R = np.stack([r[0] for r in recs])
        dec = np.array([r[1] for r in recs])
        vU = np.array(self.node_vU)
        # children of small groups that are not nodes: revalued from the sawtooth after each round
        by: dict[int, tuple[list[np.ndarray], list[np.ndarray]]] = {}
        for i, r in enumerate(recs):
            for x2, pos, W in r[6]:
                e = by.setdefault(x2, ([], []))
                e[0].append(pos + ptr[i])
                e[1].append(W)
        small = {x2: (np.concatenate(e[0]), np.vstack(e[1])) for x2, e in by.items()}
        for _ in range(SWEEP_ROUNDS if small else 1):
            for x2, (pos, W) in small.items():
                up = self.upper[x2]
                val = kernels_np._saw_many(W, up.c, up._ptr, up._idx, up._inv, up._d, up.m, up.F)
                np.minimum(fb[pos], val, out=val)
                fb[pos] = val
            old = vU.copy()
            self.K.upper_sweep(vU, ptr, act, p, child, fb, R, dec, self.g, self.tol, 10_000)
            for i, x, s in self.corner_nodes:
                self.upper[x].lower_corner(s, float(vU[i]))
            fell = np.flatnonzero(vU < old - self.tol)
            self._add_points(fell, vU)
            if not len(fell):
                break
        self.node_vU = vU.tolist()

    def _add_points(self, nodes: np.ndarray, vU: np.ndarray) -> None:  # noqa: N803
        """Make the nodes whose values ``vU`` are below the upper bound at their beliefs points of it
        (the bound at them read once per group, before any is added: a point added that a later one
        makes redundant is removed by :meth:`Sawtooth.add` or only costs room)."""
        if self.kernels == "numba":  # compiled, one node at a time is cheap (a batch in numpy is not small)
            for i in nodes.tolist():
                x, b = self.node_xb[i]
                if vU[i] < self.upper_value(x, b) - self.tol:
                    self.upper[x].add(b, float(vU[i]))
            return
        by: dict[int, list[int]] = {}
        for i in nodes.tolist():
            by.setdefault(self.node_xb[i][0], []).append(i)

        chunks = [(x, idx[k : k + 32]) for x, idx in by.items() for k in range(0, len(idx), 32)]
        for x, idx in chunks:
            up, low = self.upper[x], self.lower[x]
            B = np.vstack([self.node_xb[i][1] for i in idx])  # noqa: N806
            now = kernels_np._saw_many(B, up.c, up._ptr, up._idx, up._inv, up._d, up.m, up.F)
            if low.m:
                now = np.maximum(now, (B @ low.V[: low.m].T).max(axis=1))
            for r in np.flatnonzero(vU[idx] < now - self.tol).tolist():
                self.upper[x].add(B[r], float(vU[idx[r]]))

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
            key = self._key(x, b)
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
            x, b = part.batch.x2, part.W[k] / pk
            t += 1
        # the deepest belief's evaluation is still current: nothing has been backed up since
        self.backup(x, b, ev)
        for xx, bb in reversed(path[:-1]):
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
            if self.switch_later and now - self.t0 >= AUTO_SWITCH_AFTER:
                self.use_compiled()
            eps = max(o.target_gap, o.epsilon_fraction * (up - lo))
            self.trial(eps)
            if self.o.sweeps:
                self.sweep_upper()
                if self.controller_ok and self.controller_seconds <= 0.3 * (time.perf_counter() - self.t0):
                    self.controller_ok = self.evaluate_controller()
                    if self.controller_ok and self.o.improve:
                        self.improve_controller()
            n_vec = sum(L.m for L in self.lower)
            if self.o.prune and n_vec >= self._prune_at:
                self.prune_lower()
                self._prune_at = max(64, int(1.5 * sum(L.m for L in self.lower)))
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
        st.kernels = self.kernels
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
    with _blas_threads(opts.blas_threads):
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
    with _blas_threads(opts.blas_threads):
        sol = _Solver(arrays, opts, t0).run()
    return alpha_plan_for(problem, sol, opts)
