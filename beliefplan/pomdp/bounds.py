"""Cheap admissible bounds on the finite-horizon value of a discrete POMDP.

For a finite POMDP with transitions ``T[a, s, s']``, observations
``O[a, s', o]``, expected immediate costs ``C[a, s]``, optional terminal
decisions ``D[k, s]`` and discount :math:`\\gamma \\in (0, 1]`, the planner
(:mod:`beliefplan.planner`) computes, with :math:`h` steps left,

.. math::

    V_h(b) = \\min\\Big( \\min_k b \\cdot D_k,\\;
             \\min_a \\big[ b \\cdot C_a + \\gamma \\sum_o P(o \\mid b, a)\\, V_{h-1}(b_{ao}) \\big] \\Big),
    \\qquad V_0(b) = \\min_k b \\cdot D_k \\ (\\text{or } 0 \\text{ without decisions}),

where the decision term is present only when decisions exist.  This module
computes once per problem, by value iteration over *states* (never beliefs),
per-horizon sets of alpha vectors :math:`\\Gamma_h` and :math:`U_h` with

.. math::

    \\min_{\\alpha \\in \\Gamma_h} b \\cdot \\alpha \\;\\le\\; V_h(b)
    \\;\\le\\; \\min_{\\beta \\in U_h} b \\cdot \\beta,

for every belief :math:`b` and every :math:`h`, and, per action, a lower bound
on the action's Q-value that needs no outcome enumeration.

Lower bounds (optimistic: these are costs)
    *Fast informed bound* (FIB; Hauskrecht 2000, "Value-function
    approximations for partially observable Markov decision processes",
    JAIR 13, sec. 4.2), here for a finite horizon and with decisions:
    :math:`\\Gamma_0 = \\{D_k\\}` (or :math:`\\{0\\}`),
    :math:`\\Gamma_h = \\{D_k\\} \\cup \\{\\alpha^h_a\\}`,

    .. math::

        \\alpha^h_a(s) = C(a, s) + \\gamma \\sum_o \\min_{\\alpha \\in \\Gamma_{h-1}}
                        \\sum_{s'} T(a, s, s')\\, O(a, s', o)\\, \\alpha(s').

    *QMDP* (Littman, Cassandra & Kaelbling 1995, "Learning policies for
    partially observable environments: scaling up", ICML), the same with the
    minimum taken per next state: :math:`\\alpha^h_a(s) = C(a, s) +
    \\gamma \\sum_{s'} T(a, s, s') \\min_{\\alpha \\in \\Gamma_{h-1}} \\alpha(s')`.

    Admissibility, by induction on :math:`h`: if
    :math:`V_{h-1} \\ge \\min_{\\Gamma_{h-1}} b \\cdot \\alpha`, then for each
    action :math:`b \\cdot C_a + \\gamma \\sum_o P(o|b,a) V_{h-1}(b_{ao}) \\ge
    b \\cdot C_a + \\gamma \\sum_o \\min_\\alpha \\sum_s b(s) \\sum_{s'} T O \\alpha
    \\ge b \\cdot \\alpha^h_a` (a minimum of a sum is at least the sum of the
    minima, taken per state), and the decision term is in :math:`\\Gamma_h`
    verbatim.  Since also :math:`\\sum_o \\min_\\alpha \\sum_{s'} T O \\alpha \\ge
    \\sum_{s'} T \\min_\\alpha \\alpha(s')`, each FIB vector dominates the QMDP
    vector of the same action pointwise, so QMDP :math:`\\le` FIB :math:`\\le V`.
    :math:`b \\cdot \\alpha^h_a` is moreover a lower bound on the Q-value of
    action :math:`a` with :math:`h` steps left (:meth:`AlphaBounds.action_lower`).

Upper bounds
    Values of fixed *blind* (open-loop) policies: :math:`U_0 = \\{D_k\\}` (or
    :math:`\\{0\\}`) and :math:`U_h \\subseteq \\{D_k\\} \\cup \\{C_a + \\gamma T_a
    \\beta : a, \\beta \\in U_{h-1}\\}` (plus :math:`U_{h-1}` itself when decisions
    exist: a policy for fewer steps that ends with a decision is feasible with
    more steps left).  Each vector is the state-wise cost of one feasible
    policy, so its expectation under :math:`b` is at least :math:`V_h(b)`;
    indeed :math:`\\sum_o P(o|b,a)\\, b_{ao} = b T_a`, so by induction
    :math:`V_h(b) \\le b \\cdot C_a + \\gamma (b T_a) \\cdot \\beta`.  Any subset
    keeps this, so the set is kept small point-based: the decisions, and at
    each reference belief (the simplex corners while :math:`S \\le 512`
    (:data:`MAX_CORNER_STATES`), the uniform belief and any ``points`` given,
    e.g. the start belief) the best candidate there.

Sparse models
    ``T`` and ``O`` may be given as lists of CSR matrices, one per action
    (:class:`~beliefplan.pomdp.SparseArrays`); the backups are then computed
    one action and observation at a time, in time :math:`O(A Z\\, nnz(T)\\, n)`
    and memory :math:`O(S n)`, never :math:`O(S^2)`.  They are the same
    recurrences; the numbers agree with the dense ones to round-off.

Reuse beyond convergence
    If the last computed level :math:`L` satisfies a one-sided domination test
    within ``tol`` -- every vector of :math:`\\Gamma_L` is at least some vector of
    :math:`\\Gamma_{L-1}` minus :math:`\\delta`, every vector of :math:`U_{L-1}`
    is at least some vector of :math:`U_L` minus :math:`\\delta` -- then
    :math:`\\min_{\\Gamma_L} \\ge \\min_{\\Gamma_{L-1}} - \\delta` (resp.
    :math:`\\min_{U_L} \\le \\min_{U_{L-1}} + \\delta`), and since both backups are
    monotone and shift constants by :math:`\\gamma`, induction gives for every
    :math:`h > L`

    .. math::

        \\min_{\\Gamma_L} b \\cdot \\alpha - E_h \\le V_h(b) \\le \\min_{U_L} b \\cdot \\beta + E_h,
        \\qquad E_h = \\delta \\sum_{j=1}^{h-L} r^j,

    with :math:`r = \\gamma`, except :math:`r = 1` for the upper bound with
    decisions (there :math:`U_h` also keeps :math:`U_{h-1}`, and the backup
    :math:`\\min(Bu, u)` shifts constants by 1, not :math:`\\gamma`).  This holds for
    :math:`\\gamma = 1` too (where :math:`E_h` grows linearly in :math:`h`;
    it is zero when the fixed point is reached exactly, as on Tiger).
    The iteration stops once the test holds within ``tol`` in *both* directions
    (so that stopping loses no tightness: a one-sided test alone would stop
    where values only grow with :math:`h`), and larger horizons reuse level :math:`L`
    shifted by :math:`E_h`.  Without convergence, levels are stored up to the
    horizon asked for and larger horizons are refused.

Round-off
    Every stored vector of level :math:`h` is shifted by ``rel_slack * max(1,
    scale_h)`` in the safe direction, with ``scale_h = max|C| sum_{j<h} g^j +
    max|D|`` bounding every value with :math:`h` steps left, so the bounds hold
    against the planner's floating-point values too (and QMDP <= FIB survives).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from ..errors import InvalidProblem

__all__ = ["AlphaBounds", "informed_bounds", "bounds_for"]

_METHODS = ("fib", "qmdp")
#: The upper bound keeps the best blind policy at every simplex corner while ``S`` is at most this
#: (beyond, that set alone could hold ``S`` vectors of ``S`` numbers): then only at the uniform
#: belief and the points given.
MAX_CORNER_STATES = 512
#: Numbers of one block of the domination test.
_BLOCK = 1 << 22


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr = np.ascontiguousarray(arr, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class AlphaBounds:
    """Per-horizon alpha-vector bounds on the optimal cost of a discrete POMDP.

    Built by :func:`informed_bounds` (see the module docstring for the
    recurrences and proofs).  For every belief ``b`` and steps left ``h``,
    ``lower(b, h) <= V_h(b) <= upper(b, h)``; for ``h >= 1`` and every action
    ``a``, ``action_lower(b, h)[a]`` is at most the Q-value of ``a``
    (``b . C_a + g sum_o P(o|b,a) V_{h-1}(b_ao)``).

    Attributes
    ----------
    lower_vectors : tuple of ndarray
        ``lower_vectors[h]``, shape ``(n_h, S)``: :math:`\\Gamma_h` already shifted
        down by the round-off slack (decisions first, then one vector per
        action for ``h >= 1``).
    action_vectors : tuple of ndarray or None
        ``action_vectors[h]``, shape ``(A, S)``, the per-action lower vectors
        :math:`\\alpha^h_a` (shifted); ``None`` at ``h = 0``.
    upper_vectors : tuple of ndarray
        ``upper_vectors[h]``, shape ``(m_h, S)``: :math:`U_h` shifted up.
    discount : float
    method : str
        ``"fib"`` or ``"qmdp"`` (the lower bound; the upper bound is the same).
    lower_delta, upper_delta : float or None
        The domination gap :math:`\\delta` of the last level when the iteration
        converged (then every larger horizon is answered with the tail shift
        :math:`E_h`), ``None`` when it did not (then ``h`` is limited to the
        levels stored).
    upper_tail_ratio : float
        Ratio of the geometric tail :math:`E_h` of the upper bound: the
        discount without decisions, 1 with them (then :math:`U_h` also keeps
        vectors of :math:`U_{h-1}`, and :math:`E_h = (h - L)\\delta`).
    slack_terms : tuple of float
        ``(rel_slack, max|C|, max|D|)``, see :meth:`slack`.  Level ``h`` of each
        stored set is already shifted by ``slack(h)``; reusing level ``L`` for
        ``h > L`` shifts it by ``E_h + slack(h) - slack(L)`` more.
    """

    lower_vectors: tuple[np.ndarray, ...]
    action_vectors: tuple[np.ndarray | None, ...]
    upper_vectors: tuple[np.ndarray, ...]
    discount: float
    method: str
    lower_delta: float | None
    upper_delta: float | None
    upper_tail_ratio: float = 1.0
    slack_terms: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def slack(self, h: int) -> float:
        """Round-off slack of level ``h``: ``rel * max(1, c_max * sum_{j<h} g^j + d_max)``."""
        rel, c_max, d_max = self.slack_terms
        g = self.discount
        steps = float(h) if g == 1.0 else (1.0 - g**h) / (1.0 - g)
        return rel * max(1.0, c_max * steps + d_max)

    # ----------------------------------------------------------- levels
    @property
    def n_states(self) -> int:
        return int(self.lower_vectors[0].shape[1])

    @property
    def n_actions(self) -> int:
        return 0 if len(self.action_vectors) < 2 or self.action_vectors[1] is None else int(
            self.action_vectors[1].shape[0]
        )

    @property
    def max_horizon(self) -> float:
        """Largest ``h`` answered (``inf`` when both bounds converged)."""
        lo = math.inf if self.lower_delta is not None else len(self.lower_vectors) - 1
        hi = math.inf if self.upper_delta is not None else len(self.upper_vectors) - 1
        return min(lo, hi)

    def _tail(
        self, levels: int, delta: float | None, h: int, what: str, ratio: float
    ) -> tuple[int, float]:
        """(stored level to use, extra shift E_h) for ``h`` steps left."""
        if not isinstance(h, (int, np.integer)) or isinstance(h, bool) or h < 0:
            raise InvalidProblem(f"steps left h must be an integer >= 0, got {h!r}")
        last = levels - 1
        if h <= last:
            return int(h), 0.0
        if delta is None:
            raise InvalidProblem(
                f"the {what} bound was computed for at most {last} steps and did not converge; "
                f"got h={h!r} (build it with horizon >= {h})"
            )
        n = int(h) - last
        g = ratio
        geo = float(n) if g == 1.0 else g * (1.0 - g**n) / (1.0 - g)
        shift = delta * geo * (1.0 + 1e-12) + (self.slack(int(h)) - self.slack(last))
        return last, max(shift, 0.0)

    def lower_set(self, h: int) -> tuple[np.ndarray, float]:
        """``(vectors, shift)``: the lower bound at ``h`` is ``min(vectors @ b) - shift``."""
        lvl, shift = self._tail(len(self.lower_vectors), self.lower_delta, h, "lower", self.discount)
        return self.lower_vectors[lvl], shift

    def upper_set(self, h: int) -> tuple[np.ndarray, float]:
        """``(vectors, shift)``: the upper bound at ``h`` is ``min(vectors @ b) + shift``."""
        lvl, shift = self._tail(len(self.upper_vectors), self.upper_delta, h, "upper", self.upper_tail_ratio)
        return self.upper_vectors[lvl], shift

    def action_set(self, h: int) -> tuple[np.ndarray, float]:
        """``(vectors, shift)``, vectors ``(A, S)``: Q-value lower bounds ``vectors @ b - shift``."""
        if isinstance(h, (int, np.integer)) and not isinstance(h, bool) and h == 0:
            raise InvalidProblem("action bounds need h >= 1 steps left (no action is taken at h=0), got 0")
        lvl, shift = self._tail(len(self.lower_vectors), self.lower_delta, h, "lower", self.discount)
        vecs = self.action_vectors[lvl]
        assert vecs is not None
        return vecs, shift

    # ----------------------------------------------------------- queries
    def _vec(self, probs: Any) -> np.ndarray:
        b = np.asarray(probs, dtype=float)
        if b.shape != (self.n_states,):
            raise InvalidProblem(f"belief must have shape ({self.n_states},), got {b.shape}")
        return b

    def _mat(self, P: Any) -> np.ndarray:
        m = np.asarray(P, dtype=float)
        if m.ndim != 2 or m.shape[1] != self.n_states:
            raise InvalidProblem(f"beliefs must have shape (m, {self.n_states}), got {m.shape}")
        return m

    def lower(self, probs: Any, h: int) -> float:
        """Lower bound on :math:`V_h(b)` at the belief vector ``probs``."""
        vecs, shift = self.lower_set(h)
        return float((vecs @ self._vec(probs)).min()) - shift

    def upper(self, probs: Any, h: int) -> float:
        """Upper bound on :math:`V_h(b)` (the cost of the best stored blind policy)."""
        vecs, shift = self.upper_set(h)
        return float((vecs @ self._vec(probs)).min()) + shift

    def bounds(self, probs: Any, h: int) -> tuple[float, float]:
        """``(lower(probs, h), upper(probs, h))``."""
        return self.lower(probs, h), self.upper(probs, h)

    def within(self, probs: Any, h: int, lo: float, hi: float) -> tuple[float, float]:
        """:meth:`bounds` intersected with ``[lo, hi]``; ``(lo, hi)`` where ``h`` is beyond reach."""
        if h > self.max_horizon:
            return lo, hi
        low, up = self.bounds(probs, h)
        return max(low, lo), min(up, hi)

    def action_lower(self, probs: Any, h: int) -> np.ndarray:
        """Lower bounds, shape ``(A,)``, on each action's Q-value with ``h >= 1`` steps left."""
        vecs, shift = self.action_set(h)
        return vecs @ self._vec(probs) - shift

    def lower_many(self, P: Any, h: int) -> np.ndarray:
        """:meth:`lower` for each row of the ``(m, S)`` matrix ``P``; shape ``(m,)``."""
        vecs, shift = self.lower_set(h)
        return (self._mat(P) @ vecs.T).min(axis=1) - shift

    def upper_many(self, P: Any, h: int) -> np.ndarray:
        """:meth:`upper` for each row of ``P``; shape ``(m,)``."""
        vecs, shift = self.upper_set(h)
        return (self._mat(P) @ vecs.T).min(axis=1) + shift

    def action_lower_many(self, P: Any, h: int) -> np.ndarray:
        """:meth:`action_lower` for each row of ``P``; shape ``(m, A)``."""
        vecs, shift = self.action_set(h)
        return self._mat(P) @ vecs.T - shift


# ------------------------------------------------------------------ building
def _is_sparse(value: Any) -> bool:
    return isinstance(value, (list, tuple)) and any(sp.issparse(v) for v in value)


def _sparse_table(name: str, value: Any, n_a: int | None, n_rows: int | None) -> list[sp.csr_matrix]:
    mats = [sp.csr_matrix(m, dtype=float) for m in value]
    if not mats or (n_a is not None and len(mats) != n_a):
        raise InvalidProblem(f"{name} must be {n_a if n_a is not None else 'A'} matrices, got {len(mats)}")
    shape = mats[0].shape
    for m in mats:
        if m.shape != shape or (n_rows is not None and m.shape[0] != n_rows):
            want = n_rows if n_rows is not None else shape[0]
            raise InvalidProblem(f"{name} matrices must all have shape ({want}, K), got {m.shape}")
        if not np.all(np.isfinite(m.data)):
            raise InvalidProblem(f"{name} must be finite, found {m.data[~np.isfinite(m.data)][0]!r}")
        if m.data.size and m.data.min() < -1e-9:
            raise InvalidProblem(f"{name} must be >= 0, found {float(m.data.min())!r}")
    return mats


def _check_arrays(
    T: Any, O: Any, C: Any, D: Any, discount: Any, horizon: Any, method: Any  # noqa: E741
) -> tuple[Any, Any, np.ndarray, np.ndarray | None]:
    """Validated ``(T, O, C, D)``: ``T`` and ``O`` dense arrays, or both lists of CSR matrices."""
    C = np.asarray(C, dtype=float)
    if _is_sparse(T) or _is_sparse(O):
        T = _sparse_table("T", T, None, None)
        n_a, n_s = len(T), T[0].shape[0]
        if T[0].shape != (n_s, n_s) or n_s < 1:
            raise InvalidProblem(f"T matrices must be square with at least one state, got {T[0].shape}")
        O = _sparse_table("O", O, n_a, n_s)  # noqa: E741
    else:
        T = np.asarray(T, dtype=float)
        O = np.asarray(O, dtype=float)  # noqa: E741
        if T.ndim != 3 or T.shape[1] != T.shape[2]:
            raise InvalidProblem(f"T must have shape (A, S, S), got {T.shape}")
        n_a, n_s = T.shape[0], T.shape[1]
        if n_s < 1:
            raise InvalidProblem(f"T must have at least one state, got shape {T.shape}")
        if O.ndim != 3 or O.shape[:2] != (n_a, n_s):
            raise InvalidProblem(f"O must have shape ({n_a}, {n_s}, Z), got {O.shape}")
        for name, arr in (("T", T), ("O", O)):
            if not np.all(np.isfinite(arr)):
                raise InvalidProblem(f"{name} must be finite, found {arr[~np.isfinite(arr)][0]!r}")
        for name, arr in (("T", T), ("O", O)):
            if arr.size and arr.min() < -1e-9:
                raise InvalidProblem(f"{name} must be >= 0, found {float(arr.min())!r}")
    if C.shape != (n_a, n_s):
        raise InvalidProblem(f"C must have shape ({n_a}, {n_s}), got {C.shape}")
    if not np.all(np.isfinite(C)):
        raise InvalidProblem(f"C must be finite, found {C[~np.isfinite(C)][0]!r}")
    if D is not None:
        D = np.asarray(D, dtype=float)
        if D.ndim != 2 or D.shape[1] != n_s:
            raise InvalidProblem(f"D must have shape (K, {n_s}), got {D.shape}")
        if not np.all(np.isfinite(D)):
            raise InvalidProblem(f"D must be finite, found {D[~np.isfinite(D)][0]!r}")
        if D.shape[0] == 0:
            D = None
    if not isinstance(discount, (int, float, np.floating)) or not 0.0 < float(discount) <= 1.0:
        raise InvalidProblem(f"discount must be in (0, 1], got {discount!r}")
    if not isinstance(horizon, (int, np.integer)) or isinstance(horizon, bool) or horizon < 0:
        raise InvalidProblem(f"horizon must be an integer >= 0, got {horizon!r}")
    if method not in _METHODS:
        raise InvalidProblem(f"method must be one of {_METHODS}, got {method!r}")
    return T, O, C, D


def _dominance_gap(new: np.ndarray, old: np.ndarray, stop_above: float = math.inf) -> float:
    """Smallest delta with: every row of ``new`` >= some row of ``old`` - delta (pointwise).

    Computed a block of rows of ``new`` at a time; once a block shows the gap
    is above ``stop_above`` the rest is skipped and that block's gap (a lower
    bound on the whole gap, above ``stop_above``) is returned: the convergence
    test only needs to know it is too large.
    """
    if new.shape[0] == 0:
        return 0.0
    if old.shape[0] == 0:
        return math.inf
    # gap[i, j] = max_s (old[j, s] - new[i, s]), a block of rows of ``new`` at a time
    step = max(1, _BLOCK // max(1, old.shape[0] * old.shape[1]))
    worst = 0.0
    for i in range(0, new.shape[0], step):
        gap = (old[None, :, :] - new[i:i + step, None, :]).max(axis=2)
        worst = max(worst, float(gap.min(axis=1).max()))
        if worst > stop_above:
            break
    return worst


def _fib_backup(T: Any, O: Any, C: np.ndarray, prev: np.ndarray, g: float) -> np.ndarray:  # noqa: E741
    """The FIB vectors :math:`\\alpha_a` of one level from CSR ``T``/``O`` (one action and observation
    at a time: memory ``S n``, time ``A Z nnz(T) n``)."""
    n_a, n_s = C.shape
    alpha = np.empty((n_a, n_s))
    for a in range(n_a):
        Oa = O[a].tocsc()
        acc = np.zeros(n_s)
        for o in range(Oa.shape[1]):
            lo, hi = Oa.indptr[o], Oa.indptr[o + 1]
            if lo == hi:  # never observed after a: every vector contributes 0
                continue
            w = np.zeros((n_s, prev.shape[0]))
            rows = Oa.indices[lo:hi]
            w[rows] = Oa.data[lo:hi, None] * prev.T[rows]
            acc += np.asarray(T[a] @ w).min(axis=1)
        alpha[a] = C[a] + g * acc
    return alpha


def informed_bounds(
    T: Any,
    O: Any,  # noqa: E741 - the standard name
    C: Any,
    D: Any = None,
    discount: float = 1.0,
    horizon: int = 0,
    *,
    method: str = "fib",
    points: Any = None,
    tol: float = 1e-12,
    rel_slack: float = 1e-9,
    deadline: float | None = None,
) -> AlphaBounds:
    """Admissible lower and upper alpha-vector bounds for horizons ``0..horizon``.

    Parameters
    ----------
    T : array_like, shape (A, S, S), or list of A scipy.sparse matrices (S, S)
        ``T[a, s, s']`` transition probabilities.
    O : array_like, shape (A, S, Z), or list of A scipy.sparse matrices (S, Z)
        ``O[a, s', o]`` observation probabilities after arriving in ``s'``
        (sparse when ``T`` is).
    C : array_like, shape (A, S)
        Expected immediate cost (negated reward).
    D : array_like, shape (K, S), optional
        Terminal decision costs (``None``: no decisions, :math:`V_0 = 0`).
    discount : float
        :math:`\\gamma \\in (0, 1]`.
    horizon : int
        Largest number of steps left that the bounds must answer (more are
        answered too once both iterations converged).
    method : {"fib", "qmdp"}, optional
        Fast informed bound (Hauskrecht 2000; tighter, the default) or QMDP
        (Littman, Cassandra & Kaelbling 1995) for the lower bound.
    points : array_like, shape (m, S), optional
        Extra reference beliefs (e.g. the start belief) at which the upper
        bound keeps the best blind policy; the simplex corners (while ``S <= 512``) and the uniform
        belief are always used.
    tol : float, optional
        Relative convergence tolerance: the iteration stops when the
        domination gap :math:`\\delta` of a level is at most
        ``tol * max(1, scale)``.
    rel_slack : float, optional
        Round-off slack, relative to the largest magnitude of a value with
        ``h`` steps left.
    deadline : float, optional
        A :func:`time.perf_counter` time after which no further level is
        computed (for planning under a time budget): the bounds then answer
        fewer horizons (``max_horizon``), still admissibly.

    Returns
    -------
    AlphaBounds

    Notes
    -----
    Time per level: :math:`O(A Z S^2 n)` for the lower bound with
    :math:`n = K + A` vectors, :math:`O(A S^2 m)` for the upper bound with
    :math:`m \\le K + S + 1 + |points|` vectors.  The module docstring gives the
    recurrences, the papers they come from, and why they are admissible.

    Examples
    --------
    >>> import numpy as np
    >>> hear = [[0.85, 0.15], [0.15, 0.85]]
    >>> bb = informed_bounds([np.eye(2)], [hear], [[1.0, 1.0]], [[100.0, -10.0], [-10.0, 100.0]],
    ...                      1.0, 3)
    >>> round(bb.lower([1.0, 0.0], 1), 6), round(bb.upper([1.0, 0.0], 1), 6)
    (-10.0, -10.0)
    """
    T, O, C, D = _check_arrays(T, O, C, D, discount, horizon, method)  # noqa: E741
    if not (isinstance(tol, (int, float)) and tol >= 0.0):
        raise InvalidProblem(f"tol must be >= 0, got {tol!r}")
    if not (isinstance(rel_slack, (int, float)) and rel_slack >= 0.0):
        raise InvalidProblem(f"rel_slack must be >= 0, got {rel_slack!r}")
    it = _Iteration(T, O, C, D, float(discount), method, _reference_beliefs(points, C.shape[1]), tol)
    it.run(horizon, deadline)
    return it.bounds(float(rel_slack))


def _reference_beliefs(points: Any, n_s: int) -> np.ndarray:
    """The beliefs at which the upper bound keeps its best candidate besides the corners: the
    uniform belief and ``points``."""
    ref = [np.full((1, n_s), 1.0 / n_s)]
    if points is not None:
        pts = np.asarray(points, dtype=float)
        if pts.ndim == 1:
            pts = pts[None, :]
        if pts.ndim != 2 or pts.shape[1] != n_s or not np.all(np.isfinite(pts)):
            raise InvalidProblem(f"points must be finite with shape (m, {n_s}), got {pts.shape}")
        ref.append(pts)
    return np.vstack(ref)


def _settled(new: np.ndarray, old: np.ndarray, conv_tol: float) -> float | None:
    """``_dominance_gap(new, old)`` if the two levels dominate each other within ``conv_tol``, else None."""
    d = _dominance_gap(new, old, conv_tol)
    if d <= conv_tol and _dominance_gap(old, new, conv_tol) <= conv_tol:
        return d
    return None


class _Iteration:
    """The value iterations of :func:`informed_bounds` over states: the lower bound's levels
    (with the action vectors) and the upper bound's, each until it converges."""

    def __init__(self, T: np.ndarray, O: np.ndarray, C: np.ndarray, D: np.ndarray | None,  # noqa: E741
                 g: float, method: str, R: np.ndarray, tol: float) -> None:
        n_s = C.shape[1]
        self.T, self.O, self.C, self.D, self.g, self.method, self.R = T, O, C, D, g, method, R
        self.sparse = isinstance(T, list)  # CSR rows per action
        self.corners = n_s <= MAX_CORNER_STATES  # the upper bound is also kept at the corners
        self.dec = D if D is not None else np.zeros((0, n_s))
        base = D if D is not None else np.zeros((1, n_s))
        scale = max(1.0, float(np.abs(C).max(initial=0.0)), float(np.abs(self.dec).max(initial=0.0)))
        self.conv_tol = tol * scale
        self.lows: list[np.ndarray] = [base]
        self.acts: list[np.ndarray | None] = [None]
        self.ups: list[np.ndarray] = [base]
        self.low_delta: float | None = None
        self.up_delta: float | None = None

    def run(self, horizon: int, deadline: float | None) -> None:
        """Levels ``1..horizon`` (or until both converge, or the deadline)."""
        for h in range(1, horizon + 1):
            if deadline is not None and time.perf_counter() >= deadline:
                break
            if self.low_delta is None:
                self.lower_level(h)
            if self.up_delta is None:
                self.upper_level(h)
            if self.low_delta is not None and self.up_delta is not None:
                break

    def lower_level(self, h: int) -> None:
        """FIB (or QMDP) backup of the last lower level: the action vectors and the decisions."""
        T, C, g, prev = self.T, self.C, self.g, self.lows[-1]
        n_a, n_s = C.shape
        if n_a == 0:
            alpha = np.zeros((0, n_s))
        elif self.sparse:
            if self.method == "fib":
                alpha = _fib_backup(T, self.O, C, prev, g)
            else:
                low = prev.min(axis=0)
                alpha = C + g * np.stack([T[a] @ low for a in range(n_a)])
        elif self.method == "fib":
            # X[s, o, i] = sum_s' T[a, s, s'] O[a, s', o] prev[i, s'], one matrix product per
            # action (memory S Z n, never A Z S^2)
            n_v = prev.shape[0]
            alpha = np.empty((n_a, n_s))
            for a in range(n_a):
                W = (self.O[a][:, :, None] * prev.T[:, None, :]).reshape(n_s, -1)
                X = (T[a] @ W).reshape(n_s, -1, n_v)
                alpha[a] = C[a] + g * X.min(axis=2).sum(axis=1)
        else:
            alpha = C + g * T @ prev.min(axis=0)
        gam = np.vstack([self.dec, alpha]) if (self.D is not None or n_a) else np.zeros((1, n_s))
        self.lows.append(gam)
        self.acts.append(alpha)
        if h >= 2:
            self.low_delta = _settled(gam, prev, self.conv_tol)  # the tail needs gap(gam, prev)

    def upper_level(self, h: int) -> None:
        """Blind-policy backup of the last upper level, kept at the reference beliefs."""
        T, C, g, prevu = self.T, self.C, self.g, self.ups[-1]
        n_a, n_s = C.shape
        has_d = self.D is not None
        if n_a:
            # cand[a, i, s] = C[a, s] + g sum_s' T[a, s, s'] prevu[i, s'], one product per action
            cand = np.vstack([C[a][None, :] + g * np.asarray(T[a] @ prevu.T).T for a in range(n_a)])
        else:
            cand = np.zeros((0, n_s))
        if has_d:
            cand = np.vstack([cand, prevu])
        if cand.shape[0]:
            # the best candidate at each reference belief (at a corner s: the least cand[:, s])
            best = [np.argmin(self.R @ cand.T, axis=1)]
            if self.corners:
                best.insert(0, np.argmin(cand, axis=0))
            chosen = cand[np.unique(np.concatenate(best))]
        else:
            chosen = cand
        ub = np.vstack([self.dec, chosen]) if has_d else chosen
        if ub.shape[0] == 0:
            ub = np.zeros((1, n_s))
        self.ups.append(ub)
        if h >= 2:
            self.up_delta = _settled(prevu, ub, self.conv_tol)  # every old vector >= some new one - d

    def bounds(self, rel_slack: float) -> AlphaBounds:
        """The levels shifted by their round-off slack, as :class:`AlphaBounds`."""
        # Round-off slack of level h: rel_slack times a bound on the magnitude of any value with
        # h steps left, the same for both methods (so QMDP <= FIB survives the shift).
        g = self.g
        c_max = float(np.abs(self.C).max(initial=0.0))
        d_max = float(np.abs(self.dec).max(initial=0.0))

        def slack(h: int) -> float:  # the same as AlphaBounds.slack
            steps = float(h) if g == 1.0 else (1.0 - g**h) / (1.0 - g)
            return rel_slack * max(1.0, c_max * steps + d_max)

        def shifted(levels: list[np.ndarray], sign: float) -> tuple[np.ndarray, ...]:
            return tuple(_readonly(v + sign * slack(h)) for h, v in enumerate(levels))

        return AlphaBounds(
            lower_vectors=shifted(self.lows, -1.0),
            action_vectors=tuple(None if a is None else _readonly(a - slack(h))
                                 for h, a in enumerate(self.acts)),
            upper_vectors=shifted(self.ups, 1.0),
            discount=g,
            method=self.method,
            lower_delta=self.low_delta,
            upper_delta=self.up_delta,
            upper_tail_ratio=1.0 if self.D is not None else g,
            slack_terms=(float(rel_slack), c_max, d_max),
        )


def bounds_for(problem: Any, horizon: int, *, method: str = "fib", **kwargs: Any) -> AlphaBounds:
    """:func:`informed_bounds` for a :class:`~beliefplan.DiscretePOMDP` (its start belief as a point).

    Examples
    --------
    >>> import beliefplan
    >>> p = beliefplan.make("tiger")
    >>> bb = bounds_for(p, 5)
    >>> bb.lower(p.initial_belief.probs, 5) <= beliefplan.plan(p, horizon=5).expected_cost
    True
    """
    kwargs.setdefault("points", problem.initial_belief.probs)
    T, O = problem._search_tables() if hasattr(problem, "_search_tables") else (problem.T, problem.O)  # noqa: E741
    return informed_bounds(T, O, problem.C, problem.D, problem.discount, horizon, method=method, **kwargs)
