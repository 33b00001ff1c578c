"""RockSample(n, k) (Smith & Simmons 2004), registered as the domain ``rock-sample``.

A rover on an ``n x n`` grid knows where ``k`` rocks lie but not which are
good (each is good with probability 1/2, independently).  Smith & Simmons,
"Heuristic search value iteration for POMDPs" (UAI 2004), sec. 6:

* the rover moves north, south, east or west (deterministically); moving off
  the east edge ends the problem with reward +10 (the exit), moving off any
  other edge is illegal (-100, and the problem ends, as in the generator of
  the zmdp project);
* ``sample`` at a rock gives +10 if it is good and -10 if not, and makes it
  bad; sampling where no rock is, is illegal (-100, the end);
* ``check_i`` points a noisy sensor at rock ``i``: it answers ``ogood`` with
  probability :math:`\\eta` times the truth plus :math:`(1 - \\eta)/2`, where
  the efficiency :math:`\\eta = 2^{-d/d_0}` falls with the Euclidean distance
  :math:`d` to the rock (:math:`d_0` is the *half-efficiency distance*); every
  other action observes ``ogood``;
* the discount is 0.95; the rover's position is fully observable.

The flat model has ``n^2 2^k + 1`` states in the order of zmdp's generator --
for each ``x``, each ``y``, each rock configuration (rock 0 the most
significant bit, 1 = good), then the end state ``st`` -- named
``s<x><y><bits>``; the actions are ``amn ame ams amw ac0 .. ac{k-1} as`` and the
observations ``ogood obad``, the names of the published files.

Standard instances (:data:`LAYOUTS`) have the published rock layouts and
start cells: (4, 4) and (5, 5) from zmdp's generators ``gen_RockSample_4_4``
and ``_5_5``, (7, 8) and (11, 11) from APPL's ``RockSample_7_8.pomdpx`` and
``RockSample_11_11.pomdpx``.  The half-efficiency distance is the one of each
published file, since the instances' values in the literature were measured
on them: zmdp's (4, 4) uses :math:`\\eta = e^{-d}`, i.e. :math:`d_0 = \\ln 2`;
its (5, 5) :math:`d_0 = 4`; APPL's files :math:`d_0 = 20`.  Other ``(n, k)``
need their ``rocks`` (and take ``start`` ``(0, n // 2)`` and :math:`d_0 = 20`
unless given).

APPL's ``RockSample_11_11.pomdpx`` differs from its own layout in one place:
its ``ac10`` senses rock 1 (its table marks rock 1's variable ``-``, line
13051, with rock 1's distances), not rock 10; ``checks`` (the rock each
check action senses, rock ``i`` for ``ac<i>`` by default) reproduces that file
with ``checks=[0, 1, ..., 9, 1]`` (``tests/domains/rock_sample``).

>>> p = make_rock_sample(n=4, k=4)
>>> p.n_states, [a.name for a in p.actions(p.initial_belief, None)][:5], p.observation_names
(257, ['amn', 'ame', 'ams', 'amw', 'ac0'], ('ogood', 'obad'))
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import scipy.sparse as sp

from beliefplan.errors import InvalidProblem
from beliefplan.pomdp import DiscretePOMDP
from beliefplan.validation import check_params

__all__ = ["make_rock_sample", "RockSample", "LAYOUTS", "LIMITS", "MAX_STATES"]

#: The published instances: (n, k) -> (start cell, rock cells, half-efficiency distance).
LAYOUTS: dict[tuple[int, int], tuple[tuple[int, int], tuple[tuple[int, int], ...], float]] = {
    (4, 4): ((0, 2), ((3, 1), (2, 1), (1, 3), (1, 0)), math.log(2.0)),
    (5, 5): ((0, 2), ((2, 4), (0, 4), (3, 3), (2, 2), (4, 1)), 4.0),
    (7, 8): ((0, 3), ((2, 0), (0, 1), (3, 1), (6, 3), (2, 4), (3, 4), (5, 5), (1, 6)), 20.0),
    (11, 11): ((0, 5), ((0, 3), (0, 7), (1, 8), (2, 4), (3, 3), (3, 8), (4, 3), (5, 8), (6, 1), (9, 3),
                        (9, 9)), 20.0),
}

#: The range of each number, as keywords of :func:`beliefplan.check_number`.
LIMITS: dict[str, dict[str, Any]] = {
    "n": dict(ge=1, le=40, integer=True),
    "k": dict(ge=0, le=20, integer=True),
    "half_efficiency": dict(gt=0.0, le=1e6),
    "discount": dict(gt=0.0, le=1.0),
}
#: The most flat states, ``n^2 2^k + 1`` (RockSample(11, 11) has 247,809): each action's
#: transitions and observations hold about 3 numbers per state.
MAX_STATES = 2**21

_EXIT, _ILLEGAL, _GOOD, _BAD = 10.0, -100.0, 10.0, -10.0


class RockSample(DiscretePOMDP):
    """The flat RockSample model (a :class:`~beliefplan.DiscretePOMDP`) and its grid, for pictures."""

    n: int
    rocks: tuple[tuple[int, int], ...]
    start_cell: tuple[int, int]
    half_efficiency: float
    checks: tuple[int, ...]

    def robot_cell(self, probs: np.ndarray) -> tuple[int, int] | None:
        """The rover's cell under a belief (its most likely one), ``None`` at the end state."""
        assert self.observed is not None
        mass = np.bincount(self.observed, weights=probs, minlength=self.n * self.n + 1)
        c = int(np.argmax(mass))
        return None if c == self.n * self.n else (c // self.n, c % self.n)

    def good_probabilities(self, probs: np.ndarray) -> np.ndarray:
        """``P(rock i is good)`` under a belief, shape ``(k,)``."""
        k = len(self.rocks)
        r = np.arange(probs.size - 1) % (2**k)
        return np.array([float(probs[:-1][(r >> (k - 1 - i)) & 1 == 1].sum()) for i in range(k)])

    def plot_plan(self, plan: Any, path: str) -> None:
        """The grid with the rocks and the plan's first steps (``beliefplan plan rock-sample --plot``)."""
        from .plots import plot_plan

        plot_plan(self, plan, path)


def _cell(name: str, value: Any, n: int) -> tuple[int, int]:
    if not (isinstance(value, (list, tuple)) and len(value) == 2):
        raise InvalidProblem(f"rock-sample: {name} must be a cell [x, y], got {value!r}")
    x, y = (check_params("rock-sample", {name: v}, ge=0, le=n - 1, integer=True)[name] for v in value)
    return int(x), int(y)


def make_rock_sample(
    *,
    n: int = 7,
    k: int = 8,
    rocks: Sequence[Sequence[int]] | None = None,
    start: Sequence[int] | None = None,
    half_efficiency: float | None = None,
    discount: float = 0.95,
    checks: Sequence[int] | None = None,
) -> RockSample:
    """RockSample(n, k) of Smith & Simmons (2004): the published layout for (4,4), (5,5), (7,8), (11,11).

    Parameters
    ----------
    n, k : int
        Grid size and number of rocks (``n^2 2^k + 1 <= 2,097,152`` states).
    rocks : list of [x, y], optional
        The rocks' cells (required for an ``(n, k)`` without a published layout).
    start : [x, y], optional
        The rover's start cell (the published one, else ``[0, n // 2]``).
    half_efficiency : float, optional
        :math:`d_0` of the sensor, :math:`\\eta = 2^{-d/d_0}` (the published
        file's: ln 2 for (4, 4), 4 for (5, 5), 20 for (7, 8) and (11, 11)).
    discount : float, optional
    checks : list of int, optional
        The rock that each check action ``ac<i>`` senses (default: rock ``i``).

    Raises
    ------
    InvalidProblem
        For a parameter out of its range (:data:`LIMITS`), a cell off the grid,
        two rocks on one cell, a missing layout, or more than
        :data:`MAX_STATES` states -- before anything is built.
    """
    p = check_params("rock-sample", dict(n=n), **LIMITS["n"]) | check_params("rock-sample", dict(k=k),
                                                                           **LIMITS["k"])
    n_, k_ = int(p["n"]), int(p["k"])
    g = check_params("rock-sample", dict(discount=discount), **LIMITS["discount"])["discount"]
    n_states = n_ * n_ * 2**k_ + 1
    if n_states > MAX_STATES:
        raise InvalidProblem(f"rock-sample: n={n_}, k={k_} make {n_states:,} states, more than the limit of "
                             f"{MAX_STATES:,} (n^2 2^k + 1)")
    layout = LAYOUTS.get((n_, k_))
    if rocks is None:
        if layout is None:
            known = ", ".join(f"({a}, {b})" for a, b in LAYOUTS)
            raise InvalidProblem(f"rock-sample: no published layout for n={n_}, k={k_} (there are: {known}); "
                                 "give rocks=[[x, y], ...]")
        cells = layout[1]
    else:
        if not isinstance(rocks, (list, tuple)) or len(rocks) != k_:
            raise InvalidProblem(f"rock-sample: rocks must list k={k_} cells [x, y], got {rocks!r}")
        cells = tuple(_cell("rocks", c, n_) for c in rocks)
        if len(set(cells)) != len(cells):
            raise InvalidProblem(f"rock-sample: two rocks on one cell in {list(cells)!r}")
    if start is None:
        s0 = layout[0] if layout is not None and rocks is None else (0, n_ // 2)
    else:
        s0 = _cell("start", start, n_)
    if half_efficiency is None:
        d0 = layout[2] if layout is not None else 20.0
    else:
        d0 = check_params("rock-sample", dict(half_efficiency=half_efficiency),
                          **LIMITS["half_efficiency"])["half_efficiency"]
    if checks is None:
        targets = tuple(range(k_))
    else:
        if not isinstance(checks, (list, tuple)) or len(checks) != k_:
            raise InvalidProblem(f"rock-sample: checks must list k={k_} rock numbers, got {checks!r}")
        targets = tuple(int(check_params("rock-sample", dict(checks=c), ge=0, le=max(k_ - 1, 0),
                                         integer=True)["checks"]) for c in checks)
    return _build(n_, cells, s0, float(d0), float(g), targets)


def _build(n: int, rocks: tuple[tuple[int, int], ...], start: tuple[int, int], d0: float,
           discount: float, checks: tuple[int, ...]) -> RockSample:
    k = len(rocks)
    R = 2**k
    S = n * n * R + 1
    st = S - 1
    s = np.arange(S - 1)
    cell, r = s // R, s % R
    x, y = cell // n, cell % n
    at_rock = np.full(S - 1, -1)
    for i, (rx, ry) in enumerate(rocks):
        at_rock[(x == rx) & (y == ry)] = i
    T, O, reward = [], [], []  # noqa: E741

    def matrix(rows: np.ndarray, cols: np.ndarray, shape: tuple[int, int]) -> sp.csr_matrix:
        return sp.csr_matrix((np.ones(rows.size), (rows, cols)), shape=shape)

    every = np.arange(S)
    ogood = matrix(every, np.zeros(S, dtype=np.int64), (S, 2))
    for dx, dy in ((0, 1), (1, 0), (0, -1), (-1, 0)):  # amn ame ams amw
        x2, y2 = x + dx, y + dy
        inside = (x2 >= 0) & (x2 < n) & (y2 >= 0) & (y2 < n)
        nxt = np.where(inside, (x2 * n + y2) * R + r, st)
        rew = np.where(inside, 0.0, np.where(x2 >= n, _EXIT, _ILLEGAL))
        T.append(matrix(every, np.append(nxt, st), (S, S)))
        O.append(ogood)
        reward.append(np.append(rew, 0.0))
    for i in checks:  # ac0 .. ac{k-1}: each senses its rock
        rx, ry = rocks[i]
        eta = 2.0 ** (-np.hypot(x - rx, y - ry) / d0)
        good = ((r >> (k - 1 - i)) & 1).astype(float)
        p_good = np.append(eta * good + (1.0 - eta) * 0.5, 1.0)
        T.append(sp.identity(S, format="csr"))
        O.append(sp.csr_matrix(np.stack([p_good, 1.0 - p_good], axis=1)))
        reward.append(np.zeros(S))
    mask = np.where(at_rock >= 0, 1 << (k - 1 - np.maximum(at_rock, 0)), 0)
    was_good = (r & mask) != 0
    nxt = np.where(at_rock >= 0, cell * R + (r & ~mask), st)  # as
    rew = np.where(at_rock >= 0, np.where(was_good, _GOOD, _BAD), _ILLEGAL)
    T.append(matrix(every, np.append(nxt, st), (S, S)))
    O.append(ogood)
    reward.append(np.append(rew, 0.0))
    start_probs = np.zeros(S)
    start_probs[(start[0] * n + start[1]) * R + np.arange(R)] = 1.0 / R
    names = [f"s{a}{b}" + (format(c, f"0{k}b") if k else "") for a in range(n) for b in range(n)
             for c in range(R)] + ["st"]
    actions = ["amn", "ame", "ams", "amw"] + [f"ac{i}" for i in range(k)] + ["as"]
    observed = np.append(cell, n * n)
    m = RockSample(T=T, O=O, C=-np.stack(reward), start=start_probs, discount=discount,
                   state_names=names, action_names=actions, observation_names=("ogood", "obad"),
                   rewards=True, name=f"rock-sample-{n}-{k}", observed=observed)
    m.n, m.rocks, m.start_cell, m.half_efficiency, m.checks = n, rocks, start, d0, checks
    m.default_horizon = 3
    return m
