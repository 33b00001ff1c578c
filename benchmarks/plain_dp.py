"""A plain memoized belief-tree DP for finite-horizon discrete POMDPs, with its own ``.pomdp`` reader.

This module is the reference the ``dp`` benchmark suite measures ``beliefplan.plan``
against.  It shares no code with beliefplan or with ``domains/pomdp_file.py``: the
reader below is written from the definition of Tony Cassandra's file format and
the solver from the finite-horizon Bellman equation

    V_0(b) = 0
    V_h(b) = opt_a [ r(b, a) + gamma * sum_o P(o | b, a) V_{h-1}(b_ao) ]

with ``opt`` = max for ``values: reward`` and min for ``values: cost``.  The solver
is deliberately plain: per decision node a Python loop over actions and
observations, each posterior computed with numpy, the memo keyed by the steps
left and the bytes of the belief rounded to 12 decimals, and nodes with one step
left valued without building any posterior (``V_0 = 0``).

What the reader understands (enough for the classic collection):

* preamble ``discount:``, ``values: reward|cost``, ``states:``, ``actions:``,
  ``observations:`` (a count or a list of names), ``start:`` (a vector,
  ``uniform``, one state) and ``start include:`` / ``start exclude:``;
* entries ``T: a : s : s' p``, ``T: a : s`` + row, ``T: a`` + matrix /
  ``identity`` / ``uniform``; ``O: a : s' : o p``, ``O: a : s'`` + row,
  ``O: a`` + matrix / ``uniform``; ``R: a : s : s' : o v``, ``R: a : s : s'`` +
  row over ``o``, ``R: a : s`` + matrix over ``(s', o)``;
* names, zero-based indices and the wildcard ``*`` wherever an index goes;
  later entries override earlier ones; ``#`` starts a comment.

The immediate reward of action ``a`` in state ``s`` is the expectation over the
next state and the observation, ``r(a, s) = sum_{s'} T[a,s,s'] sum_o O[a,s',o]
R[a,s,s',o]``.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["PlainPOMDP", "DPResult", "parse", "read", "solve", "solve_horizons"]

_KEYWORDS = ("discount", "values", "states", "actions", "observations", "start", "T", "O", "R")


@dataclass(frozen=True)
class PlainPOMDP:
    """A finite POMDP as dense arrays, in cost form.

    Attributes
    ----------
    T : numpy.ndarray, shape (A, S, S)
        ``T[a, s, s']`` transition probabilities.
    O : numpy.ndarray, shape (A, S, Z)
        ``O[a, s', o]`` observation probabilities after arriving in ``s'``.
    C : numpy.ndarray, shape (A, S)
        Expected immediate cost of ``a`` in ``s`` (the negated reward for a reward problem).
    start : numpy.ndarray, shape (S,)
        Initial belief.
    discount : float
    rewards : bool
        Whether the problem was stated in rewards (values are then reported as rewards).
    name : str
    """

    T: np.ndarray
    O: np.ndarray  # noqa: E741 - the standard name
    C: np.ndarray
    start: np.ndarray
    discount: float
    rewards: bool = False
    name: str = "pomdp"

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(S, A, Z)``: the numbers of states, actions and observations."""
        return self.T.shape[1], self.T.shape[0], self.O.shape[2]


@dataclass(frozen=True)
class DPResult:
    """What :func:`solve` returns.

    Attributes
    ----------
    cost : float
        Optimal expected discounted cost from the start belief.
    value : float
        ``-cost`` for a reward problem, else ``cost``: the figure in the file's own terms.
    nodes : int
        Distinct (belief, steps-left) decision nodes expanded (the memo size).
    seconds : float
    """

    cost: float
    value: float
    nodes: int
    seconds: float


# ------------------------------------------------------------------ reader
class _Tokens:
    """The file's tokens (``:`` is a token of its own), with the line each came from."""

    def __init__(self, text: str) -> None:
        self.items: list[tuple[str, int]] = []
        for lineno, line in enumerate(text.splitlines(), 1):
            line = line.split("#", 1)[0].replace(":", " : ")
            self.items.extend((tok, lineno) for tok in line.split())
        self.pos = 0

    def peek(self, k: int = 0) -> str | None:
        i = self.pos + k
        return self.items[i][0] if i < len(self.items) else None

    def next(self) -> str:
        if self.pos >= len(self.items):
            raise ValueError("unexpected end of file")
        tok = self.items[self.pos][0]
        self.pos += 1
        return tok

    def line(self) -> int:
        return self.items[min(self.pos, len(self.items) - 1)][1] if self.items else 0

    def expect(self, tok: str) -> None:
        got = self.next()
        if got != tok:
            raise ValueError(f"line {self.line()}: expected {tok!r}, found {got!r}")

    def at_section(self) -> bool:
        """Whether the next tokens start a section (``keyword :`` or ``start include|exclude :``)."""
        t = self.peek()
        if t not in _KEYWORDS:
            return False
        if t == "start" and self.peek(1) in ("include", "exclude"):
            return self.peek(2) == ":"
        return self.peek(1) == ":"

    def until_section(self) -> list[str]:
        out = []
        while self.peek() is not None and not self.at_section():
            out.append(self.next())
        return out

    def numbers(self, n: int, what: str) -> list[float]:
        out = []
        for _ in range(n):
            tok = self.next()
            try:
                out.append(float(tok))
            except ValueError:
                raise ValueError(f"line {self.line()}: expected a number in {what}, found {tok!r}") from None
        return out


    def row(self, n: int, what: str) -> np.ndarray:
        """A probability row: ``uniform`` or ``n`` numbers."""
        if self.peek() == "uniform":
            self.next()
            return np.full(n, 1.0 / n)
        return np.array(self.numbers(n, what))


def _names(toks: list[str], what: str) -> list[str]:
    if len(toks) == 1 and toks[0].isdigit():
        return [str(i) for i in range(int(toks[0]))]
    if not toks:
        raise ValueError(f"empty '{what}:' section")
    return toks


def _index(tok: str, names: list[str], what: str) -> list[int]:
    """Indices a specifier stands for: ``*`` is all of them, else a name or a zero-based index."""
    if tok == "*":
        return list(range(len(names)))
    if tok in names:
        return [names.index(tok)]
    if tok.isdigit() and int(tok) < len(names):
        return [int(tok)]
    raise ValueError(f"unknown {what} {tok!r}")


def parse(text: str, name: str = "pomdp") -> PlainPOMDP:
    """Parse the text of a Cassandra ``.pomdp`` file.

    Parameters
    ----------
    text : str
        The file's contents.
    name : str, optional
        Name given to the problem.

    Returns
    -------
    PlainPOMDP
        In cost form: ``C = -r`` for ``values: reward``, ``C = r`` for ``values: cost``.

    Raises
    ------
    ValueError
        On anything the reader does not understand (with the line where it can tell).
    """
    tk = _Tokens(text)
    discount, values = None, "reward"
    states = actions = observations = None
    start_spec: tuple[str, list[str]] | None = None
    # ---- preamble
    while tk.peek() is not None and tk.peek() not in ("T", "O", "R"):
        if not tk.at_section():
            raise ValueError(f"line {tk.line()}: unexpected {tk.peek()!r} in the preamble")
        key = tk.next()
        mode = ""
        if key == "start" and tk.peek() in ("include", "exclude"):
            mode = tk.next()
        tk.expect(":")
        body = tk.until_section()
        if key == "discount":
            discount = float(body[0])
        elif key == "values":
            values = body[0]
            if values not in ("reward", "cost"):
                raise ValueError(f"values must be reward or cost, got {values!r}")
        elif key == "states":
            states = _names(body, key)
        elif key == "actions":
            actions = _names(body, key)
        elif key == "observations":
            observations = _names(body, key)
        else:  # start
            start_spec = (mode, body)
    if discount is None or states is None or actions is None or observations is None:
        raise ValueError("the preamble needs discount:, states:, actions: and observations:")
    n_s, n_a, n_z = len(states), len(actions), len(observations)
    T = np.zeros((n_a, n_s, n_s))
    O = np.zeros((n_a, n_s, n_z))  # noqa: E741
    R = np.zeros((n_a, n_s, n_s, n_z))

    # ---- start belief
    start = np.full(n_s, 1.0 / n_s)
    if start_spec is not None:
        mode, body = start_spec
        if mode:
            chosen = sorted({i for tok in body for i in _index(tok, states, "state")})
            mask = np.zeros(n_s, dtype=bool)
            mask[chosen] = True
            if mode == "exclude":
                mask = ~mask
            start = mask / mask.sum()
        elif body == ["uniform"]:
            pass
        elif len(body) == n_s:
            start = np.array([float(x) for x in body])
        elif len(body) == 1:
            start = np.zeros(n_s)
            start[_index(body[0], states, "state")] = 1.0
        else:
            raise ValueError(f"start: expected {n_s} probabilities, 'uniform' or a state")

    # ---- entries
    def spec(what_first: str, names_first: list[str], rest: list[tuple[str, list[str]]]) -> list[list[int]]:
        """Read ``x [: y [: z ...]]``; return the index lists of the specifiers given."""
        out = [_index(tk.next(), names_first, what_first)]
        for what, names in rest:
            if tk.peek() != ":":
                break
            tk.next()
            out.append(_index(tk.next(), names, what))
        return out

    def assign(arr: np.ndarray, sp: list[list[int]], n_cols: int, kind: str) -> None:
        """One T: or O: statement: an entry, a row or a whole matrix per action."""
        a = sp[0]
        if len(sp) == 3:
            p = tk.numbers(1, f"{kind}: entry")[0]
            for i in a:
                arr[np.ix_([i], sp[1], sp[2])] = p
        elif len(sp) == 2:
            row = tk.row(n_cols, f"{kind}: row")
            for i in a:
                arr[np.ix_([i], sp[1])] = row
        elif kind == "T" and tk.peek() == "identity":
            tk.next()
            arr[a] = np.eye(n_s)
        elif tk.peek() == "uniform":
            tk.next()
            arr[a] = np.full((n_s, n_cols), 1.0 / n_cols)
        else:
            arr[a] = np.array(tk.numbers(n_s * n_cols, f"{kind}: matrix")).reshape(n_s, n_cols)

    while tk.peek() is not None:
        kind = tk.next()
        if kind not in ("T", "O", "R"):
            raise ValueError(f"line {tk.line()}: expected T:, O: or R:, found {kind!r}")
        tk.expect(":")
        if kind == "T":
            assign(T, spec("action", actions, [("state", states), ("state", states)]), n_s, "T")
        elif kind == "O":
            assign(O, spec("action", actions, [("state", states), ("observation", observations)]), n_z, "O")
        else:
            sp = spec("action", actions, [("state", states), ("state", states),
                                          ("observation", observations)])
            a = sp[0]
            if len(sp) == 4:
                v = tk.numbers(1, "R: entry")[0]
                for i in a:
                    for s in sp[1]:
                        R[np.ix_([i], [s], sp[2], sp[3])] = v
            elif len(sp) == 3:
                row = np.array(tk.numbers(n_z, "R: row"))
                for i in a:
                    for s in sp[1]:
                        R[np.ix_([i], [s], sp[2])] = row
            elif len(sp) == 2:
                mat = np.array(tk.numbers(n_s * n_z, "R: matrix")).reshape(n_s, n_z)
                for i in a:
                    for s in sp[1]:
                        R[i, s] = mat
            else:
                raise ValueError(f"line {tk.line()}: R: needs at least 'a : s'")

    for label, arr in (("T", T), ("O", O)):
        sums = arr.sum(axis=2)
        if not np.allclose(sums, 1.0, atol=1e-5):
            a, s = np.argwhere(~np.isclose(sums, 1.0, atol=1e-5))[0]
            raise ValueError(f"{label} row ({actions[a]}, {states[s]}) sums to {sums[a, s]:.6g}, not 1")
        arr /= sums[..., None]
    if not math.isclose(float(start.sum()), 1.0, abs_tol=1e-5) or np.any(start < 0):
        raise ValueError(f"start belief sums to {start.sum():.6g}, not 1")
    start = start / start.sum()
    # r(a, s) = sum_{s'} T[a,s,s'] sum_o O[a,s',o] R[a,s,s',o]
    r = np.einsum("ast,atz,astz->as", T, O, R)
    C = -r if values == "reward" else r
    return PlainPOMDP(T=T, O=O, C=C, start=start, discount=float(discount),
                      rewards=values == "reward", name=name)


def read(path: str | Path) -> PlainPOMDP:
    """Read a ``.pomdp`` file (any case of the suffix); the problem is named after the file.

    Parameters
    ----------
    path : str or pathlib.Path

    Returns
    -------
    PlainPOMDP
    """
    p = Path(path)
    name = p.name[: -len(p.suffix)] if p.suffix.lower() == ".pomdp" else p.name
    return parse(p.read_text(encoding="utf-8"), name=name)


# ------------------------------------------------------------------ solver
def _bellman(problem: PlainPOMDP, memo: dict[tuple[int, bytes], float],
             factors: Sequence[float]) -> Callable[[np.ndarray, int], float]:
    """The memoized ``V_h(b)`` in cost form.

    ``factors[h]`` discounts the future of a node with ``h`` steps left; ``memo``
    maps ``(h, rounded belief bytes)`` to the value.
    """
    T, O, C = problem.T, problem.O, problem.C  # noqa: E741
    n_a = T.shape[0]
    n_z = O.shape[2]
    obs_cols = [[np.ascontiguousarray(O[a][:, o]) for o in range(n_z)] for a in range(n_a)]

    def value(b: np.ndarray, h: int) -> float:
        key = (h, (np.round(b, 12) + 0.0).tobytes())
        hit = memo.get(key)
        if hit is not None:
            return hit
        best = math.inf
        g = factors[h]
        for a in range(n_a):
            q = float(C[a] @ b)
            if h > 1:  # with one step left the future is V_0 = 0: no posteriors are built
                pred = b @ T[a]
                future = 0.0
                for col in obs_cols[a]:
                    joint = pred * col
                    p = float(joint.sum())
                    if p > 0.0:
                        future += p * value(joint / p, h - 1)
                q += g * future
            if q < best:
                best = q
        memo[key] = best
        return best

    return value


@contextmanager
def _deep_enough(horizon: int) -> Iterator[None]:
    """Raise the recursion limit for the duration of a ``horizon``-deep recursion."""
    limit = sys.getrecursionlimit()
    if horizon + 100 > limit:
        sys.setrecursionlimit(horizon + 100)
    try:
        yield
    finally:
        sys.setrecursionlimit(limit)


def solve(problem: PlainPOMDP, horizon: int, belief: np.ndarray | None = None, *,
          discounts: Sequence[float] | None = None) -> DPResult:
    """Exact finite-horizon optimum by memoized expectimin over the belief tree.

    Parameters
    ----------
    problem : PlainPOMDP
    horizon : int
        Decision steps; ``V_0 = 0``.
    belief : numpy.ndarray, optional
        Start here instead of ``problem.start``.
    discounts : sequence of float, optional
        ``discounts[d - 1]`` discounts the future of the decision at depth ``d``
        (the root is depth 1) instead of ``problem.discount``; ``horizon`` of them.

    Returns
    -------
    DPResult
    """
    t0 = time.perf_counter()
    if discounts is not None and len(discounts) != horizon:
        raise ValueError(f"discounts: expected {horizon} factors, got {len(discounts)}")

    # a node with h steps left is at depth horizon - h + 1
    factors = [problem.discount] * (horizon + 1) if discounts is None else [0.0, *reversed(discounts)]
    memo: dict[tuple[int, bytes], float] = {}
    value = _bellman(problem, memo, factors)
    b0 = problem.start if belief is None else np.asarray(belief, dtype=float)
    with _deep_enough(horizon):
        cost = value(b0, horizon) if horizon > 0 else 0.0
    return DPResult(cost=cost, value=-cost if problem.rewards else cost, nodes=len(memo),
                    seconds=time.perf_counter() - t0)


def solve_horizons(problem: PlainPOMDP, horizon: int) -> list[float]:
    """The optimal values from ``problem.start`` for every horizon ``0..horizon``, in the file's terms.

    One memo serves every horizon (a node's value depends only on its belief and
    the steps left), so this costs about one :func:`solve` at ``horizon``.

    Parameters
    ----------
    problem : PlainPOMDP
    horizon : int

    Returns
    -------
    list of float
        ``horizon + 1`` values, ``V_0 = 0`` first; rewards for a reward problem, like
        :attr:`DPResult.value`.
    """
    value = _bellman(problem, {}, [problem.discount] * (horizon + 1))
    sign = -1.0 if problem.rewards else 1.0
    with _deep_enough(horizon):
        return [0.0, *(sign * value(problem.start, h) for h in range(1, horizon + 1))]
