"""Tag (Pineau, Gordon & Thrun 2003), registered as the domain ``tag``.

A robot must tag an opponent in a 29-cell map (Pineau, Gordon & Thrun,
"Point-based value iteration: an anytime algorithm for POMDPs", IJCAI 2003,
sec. 5.2): a 10 x 2 corridor (rows 3 and 4) with a 3 x 3 room above columns 5
to 7 (rows 0 to 2)::

              v0  . . .
              v1  . . .
              v2  . . .
    v3  . . . . . . . . . .
    v4  . . . . . . . . . .
        h0          h5    h9

* The robot moves ``North``, ``South``, ``East`` or ``West`` deterministically
  (into a wall: it stays), reward -1; ``Tag`` in the opponent's cell gives
  +10 and ends the problem (the opponent is then ``tagged``), elsewhere -10.
* The opponent moves away from the robot: with probability 0.4 along each
  axis, in the direction that does not bring it closer (split evenly between
  both directions when the robot is on its row or column), and stays with
  probability 0.2; a move into a wall is a stay.  It moves after a failed tag
  too (as in the transition that TagPOMDPProblem.jl calls the paper's).
* The robot sees its own cell; it sees the opponent only when they share a
  cell after a move (observation ``same``; 30 observations in all).
* Both start anywhere, uniformly and independently; discount 0.95.

Two variants: ``variant="paper"`` as above (after a tag, the state
``tagged`` is absorbing, the robot no longer moves and every action is free:
the problem has ended), and ``variant="tagavoid"``, the model of APPL's
``TagAvoid.pomdpx``, which differs in two places: once tagged, moves still
cost 1 (``Tag`` costs 0, so the value is the paper's as soon as the robot
knows it tagged), and the opponent does not move after a failed tag.  The
opponent's rule above is the file's, checked cell by cell
(``tests/domains/tag``); SARSOP's ``TagAvoid.pomdp`` departs from it in four
states (documented in ``docs/standard-models.md``).

The flat model has 870 states, robot-major (the robot's cell, then the
opponent's cell or ``tagged``), cells in the order of the file (row v4 from
h0, row v3, then v2, v1, v0 from h5), as in ``TagAvoid.pomdpx``.

>>> p = make_tag()
>>> p.n_states, len(p.C), p.n_observations
(870, 5, 30)
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp

from beliefplan.errors import InvalidProblem
from beliefplan.pomdp import DiscretePOMDP
from beliefplan.validation import check_params

__all__ = ["make_tag", "Tag", "CELLS", "VARIANTS", "LIMITS"]

#: The map's cells as (row v, column h), in the order of the flat model.
CELLS: tuple[tuple[int, int], ...] = tuple(
    [(4, h) for h in range(10)] + [(3, h) for h in range(10)] + [(v, h) for v in (2, 1, 0) for h in (5, 6, 7)]
)
#: What happens once the opponent is tagged (see the module docstring).
VARIANTS = ("paper", "tagavoid")
#: The range of each number, as keywords of :func:`beliefplan.check_number`.
LIMITS: dict[str, dict[str, Any]] = {
    "discount": dict(gt=0.0, le=1.0),
    "move_away": dict(ge=0.0, le=1.0),
}
_MOVES = {"North": (-1, 0), "South": (1, 0), "East": (0, 1), "West": (0, -1)}


class Tag(DiscretePOMDP):
    """The flat Tag model (a :class:`~beliefplan.DiscretePOMDP`) and its map, for pictures."""

    variant: str

    def cells_of(self, probs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Under a belief: ``P(robot in cell c)`` (29,) and ``P(opponent in cell c)`` (29,) (+ tagged)."""
        m = probs.reshape(29, 30)
        return m.sum(axis=1), m.sum(axis=0)

    def plot_plan(self, plan: Any, path: str) -> None:
        """Tag's map, the opponent's belief and the plan's first steps (``beliefplan plan tag --plot``)."""
        from .plots import plot_plan

        plot_plan(self, plan, path)


def make_tag(*, variant: str = "paper", discount: float = 0.95, move_away: float = 0.8) -> Tag:
    """Tag of Pineau, Gordon & Thrun (2003), or APPL's TagAvoid (``variant="tagavoid"``).

    Parameters
    ----------
    variant : {"paper", "tagavoid"}
        What follows a successful tag: the end (the paper), or SARSOP's
        absorbing state where moves still cost 1.
    discount : float
    move_away : float
        The probability that the opponent moves (0.8; split 0.4 per axis).

    Raises
    ------
    InvalidProblem
        For an unknown variant or a number out of its range.
    """
    if variant not in VARIANTS:
        raise InvalidProblem(f"tag: variant must be one of {', '.join(VARIANTS)}, got {variant!r}")
    g = check_params("tag", dict(discount=discount), **LIMITS["discount"])["discount"]
    away = check_params("tag", dict(move_away=move_away), **LIMITS["move_away"])["move_away"]
    n_c = len(CELLS)
    flee = _flee(away)
    T, O, reward = [], [], []  # noqa: E741
    for name in ("North", "South", "East", "West", "Tag"):
        t_a, o_a, r_a = _action_tables(name, variant, flee)
        T.append(t_a)
        O.append(o_a)
        reward.append(r_a)
    start = np.zeros(n_c * (n_c + 1))
    for r in range(n_c):
        start[[_state(r, t) for t in range(n_c)]] = 1.0 / (n_c * n_c)
    cell_names = [f"v{v}h{h}" for v, h in CELLS]
    names = [f"r{cell_names[r]}-" + (f"t{cell_names[t]}" if t < n_c else "tagged")
             for r in range(n_c) for t in range(n_c + 1)]
    observed = np.repeat(np.arange(n_c), n_c + 1)
    m = Tag(T=T, O=O, C=-np.stack(reward), start=start, discount=g, state_names=names,
            action_names=("North", "South", "East", "West", "Tag"),
            observation_names=(*cell_names, "same"), rewards=True, name=f"tag-{variant}", observed=observed)
    m.variant = variant
    m.default_horizon = 3
    return m


_INDEX = {c: i for i, c in enumerate(CELLS)}


def _state(r: int, t: int) -> int:
    """The state of the robot in cell ``r`` and the opponent in ``t`` (``len(CELLS)``: tagged)."""
    return r * (len(CELLS) + 1) + t


def _step(c: int, dv: int, dh: int) -> int:
    """The cell a move of ``(dv, dh)`` from cell ``c`` reaches (``c`` itself into a wall)."""
    v, h = CELLS[c]
    return _INDEX.get((v + dv, h + dh), c)


def _flee(away: float) -> list[list[dict[int, float]]]:
    """``flee[r][t]``: the opponent's move from ``t`` when the robot is at ``r``, ``{cell: probability}``
    (away from the robot along each axis with ``away / 2``, both ways where they are level)."""
    n_c = len(CELLS)
    flee: list[list[dict[int, float]]] = []
    for r in range(n_c):
        rows = []
        for t in range(n_c):
            (vr, hr), (vt, ht) = CELLS[r], CELLS[t]
            out: dict[int, float] = {}

            def go(dv: int, dh: int, p: float, t: int = t, out: dict[int, float] = out) -> None:
                c = _step(t, dv, dh)
                out[c] = out.get(c, 0.0) + p

            half = away / 2.0
            for d in ((1,) if ht > hr else (-1,) if ht < hr else (1, -1)):
                go(0, d, half / (1 if ht != hr else 2))
            for d in ((1,) if vt > vr else (-1,) if vt < vr else (1, -1)):
                go(d, 0, half / (1 if vt != vr else 2))
            out[t] = out.get(t, 0.0) + (1.0 - away)
            rows.append(out)
        flee.append(rows)
    return flee


def _action_tables(name: str, variant: str,
                   flee: list[list[dict[int, float]]]) -> tuple[Any, Any, np.ndarray]:
    """The transitions (CSR), observations (CSR) and rewards of one action."""
    n_c = len(CELLS)
    tagged, same_obs, S = n_c, n_c, n_c * (n_c + 1)
    rows, cols, vals = [], [], []
    rew = np.zeros(S)
    for r in range(n_c):
        r2 = _step(r, *_MOVES[name]) if name != "Tag" else r
        for t in range(n_c + 1):
            s = _state(r, t)
            if t == tagged:  # absorbing: the robot no longer moves
                rows.append(s)
                cols.append(s)
                vals.append(1.0)
                rew[s] = 0.0 if (variant == "paper" or name == "Tag") else -1.0
                continue
            if name == "Tag" and r == t:
                rows.append(s)
                cols.append(_state(r, tagged))
                vals.append(1.0)
                rew[s] = 10.0
                continue
            rew[s] = -10.0 if name == "Tag" else -1.0
            if name == "Tag" and variant == "tagavoid":  # the file's opponent waits out a failed tag
                rows.append(s)
                cols.append(_state(r2, t))
                vals.append(1.0)
                continue
            for t2, p in flee[r][t].items():
                rows.append(s)
                cols.append(_state(r2, t2))
                vals.append(p)
    orow, ocol = [], []
    for s2 in range(S):  # what is seen on arrival in s2
        r2, t2 = divmod(s2, n_c + 1)
        orow.append(s2)
        ocol.append(same_obs if (name != "Tag" and t2 == r2) else r2)
    T = sp.csr_matrix((vals, (rows, cols)), shape=(S, S))
    O = sp.csr_matrix((np.ones(S), (orow, ocol)), shape=(S, n_c + 1))  # noqa: E741
    return T, O, rew
