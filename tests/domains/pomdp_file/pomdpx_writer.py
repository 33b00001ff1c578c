"""Random factored POMDPs, written out as ``.pomdpx`` text, with their flat model computed by brute force.

Shared by the ``.pomdpx`` tests: :func:`random_factored` draws a model
(state, observation and action variables, tables with override entries,
``*`` and ``-`` wildcards, ``identity`` where it fits, rewards that read the
next state), :meth:`Factored.text` writes it, and :meth:`Factored.flat` computes
the flat arrays by a plain loop over every joint value -- sharing nothing
with the reader but the format.
"""

# Relaxed for now (issue 20 part 5): this test reaches domain attributes and optional fields of
# objects the API types broadly (a registry Problem, a plan's X | None); its asserts check them.
# mypy: disable-error-code="arg-type"
from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
from hypothesis import strategies as st


@dataclass
class Table:
    """A table as its entries: (instance words, numbers or keyword), applied in order."""

    var: str
    parents: list[str]
    entries: list[tuple[list[str], str]] = field(default_factory=list)


@dataclass
class Factored:
    svars: list[tuple[str, int, bool]]  # (name stem, size, fully observed)
    ovars: list[tuple[str, int]]
    avars: list[tuple[str, int]]
    initial: list[Table]
    trans: list[Table]
    obs: list[Table]
    rewards: list[Table]
    discount: float = 0.9

    # ----------------------------------------------------------- names
    def values(self, name: str) -> list[str]:
        for stem, n, _ in self.svars:
            if name in (f"{stem}_0", f"{stem}_1"):
                return [f"{stem}v{i}" for i in range(n)]
        for stem, n in self.ovars:
            if name == stem:
                return [f"{stem}v{i}" for i in range(n)]
        for stem, n in self.avars:
            if name == stem:
                return [f"{stem}v{i}" for i in range(n)]
        raise KeyError(name)

    def text(self) -> str:
        out = ['<?xml version="1.0" encoding="ISO-8859-1"?>', '<pomdpx version="1.0" id="random">',
               f"<Discount>{self.discount}</Discount>", "<Variable>"]
        for stem, _, full in self.svars:
            out.append(f'<StateVar vnamePrev="{stem}_0" vnameCurr="{stem}_1" fullyObs="{str(full).lower()}">'
                       f"<ValueEnum>{' '.join(self.values(stem + '_0'))}</ValueEnum></StateVar>")
        for stem, _ in self.ovars:
            names = " ".join(self.values(stem))
            out.append(f'<ObsVar vname="{stem}"><ValueEnum>{names}</ValueEnum></ObsVar>')
        for stem, _ in self.avars:
            out.append(f'<ActionVar vname="{stem}"><ValueEnum>{" ".join(self.values(stem))}'
                       "</ValueEnum></ActionVar>")
        out.append('<RewardVar vname="reward"/>')
        out.append("</Variable>")
        for section, tables, kind in (("InitialStateBelief", self.initial, "CondProb"),
                                      ("StateTransitionFunction", self.trans, "CondProb"),
                                      ("ObsFunction", self.obs, "CondProb"),
                                      ("RewardFunction", self.rewards, "Func")):
            if not tables and section == "ObsFunction":
                continue
            out.append(f"<{section}>")
            tag = "ProbTable" if kind == "CondProb" else "ValueTable"
            for t in tables:
                out.append(f"<{kind}><Var>{t.var}</Var><Parent>{' '.join(t.parents) or 'null'}</Parent>"
                           '<Parameter type="TBL">')
                for words, numbers in t.entries:
                    inst = " ".join(words)
                    out.append(f"<Entry><Instance>{inst}</Instance><{tag}>{numbers}</{tag}></Entry>")
                out.append(f"</Parameter></{kind}>")
            out.append(f"</{section}>")
        out.append("</pomdpx>")
        return "\n".join(out) + "\n"

    # ----------------------------------------------------------- brute force
    def resolve(self, t: Table, prob: bool) -> dict[tuple[str, ...], float]:
        """The table as a dict over full instances (parents' values, the variable's); later entries win."""
        axes = [self.values(p) for p in t.parents] + ([self.values(t.var)] if prob else [])
        cells: dict[tuple[str, ...], float] = {}
        for words, numbers in t.entries:
            dashed = [k for k, w in enumerate(words) if w == "-"]
            choices = [ax if w in ("*", "-") else [w] for w, ax in zip(words, axes)]
            if numbers.lower() == "identity":
                p_axis, v_axis = dashed
                for combo in itertools.product(*choices):
                    same = axes[p_axis].index(combo[p_axis]) == axes[v_axis].index(combo[v_axis])
                    cells[combo] = 1.0 if same else 0.0
                continue
            if numbers == "uniform":
                for combo in itertools.product(*choices):
                    cells[combo] = 1.0 / len(axes[-1])
                continue
            nums = [float(x) for x in numbers.split()]
            for combo in itertools.product(*choices):
                k = 0
                for axis in dashed:  # row-major over the '-' axes
                    k = k * len(axes[axis]) + axes[axis].index(combo[axis])
                cells[combo] = nums[k]
        return cells

    def flat(self) -> dict[str, np.ndarray]:
        """``T (A,S,S)``, ``O (A,S,Z)``, ``R (A,S)``, ``start (S,)``: the flat model, by brute force."""
        svals = [self.values(f"{s}_0") for s, _, _ in self.svars]
        states = list(itertools.product(*svals))
        actions = list(itertools.product(*[self.values(a) for a, _ in self.avars]))
        observations = list(itertools.product(*[self.values(o) for o, _ in self.ovars])) or [()]
        init = {t.var: self.resolve(t, True) for t in self.initial}
        trans = {t.var: self.resolve(t, True) for t in self.trans}
        obs = {t.var: self.resolve(t, True) for t in self.obs}
        rew = [(t, self.resolve(t, False)) for t in self.rewards]
        names = {a: i for i, (a, _) in enumerate(self.avars)}
        S, A, Z = len(states), len(actions), len(observations)
        T, O, R, b0 = np.zeros((A, S, S)), np.zeros((A, S, Z)), np.zeros((A, S)), np.ones(S)  # noqa: E741

        def lookup(parents: list[str], act: tuple[str, ...], prev: tuple[str, ...], curr: tuple[str, ...]):
            out = []
            for p in parents:
                if p in names:
                    out.append(act[names[p]])
                else:
                    i = [s for s, _, _ in self.svars].index(p[:-2])
                    out.append(prev[i] if p.endswith("_0") else curr[i])
            return tuple(out)

        for i, s in enumerate(states):
            for k, (stem, _, _) in enumerate(self.svars):
                t = next(t for t in self.initial if t.var == f"{stem}_0")
                b0[i] *= init[t.var][lookup(t.parents, (), s, ()) + (s[k],)]
        for a, act in enumerate(actions):
            for i, s in enumerate(states):
                for j, s2 in enumerate(states):
                    p = 1.0
                    for k, (stem, _, _) in enumerate(self.svars):
                        t = next(t for t in self.trans if t.var == f"{stem}_1")
                        p *= trans[t.var][lookup(t.parents, act, s, ()) + (s2[k],)]
                    T[a, i, j] = p
                for j, s2 in enumerate(states):  # R may read the next state: its mean under T
                    r = 0.0
                    for t, cells in rew:
                        r += cells.get(lookup(t.parents, act, s, s2), 0.0)
                    R[a, i] += T[a, i, j] * r
            for j, s2 in enumerate(states):
                for z, ob in enumerate(observations):
                    p = 1.0
                    for k, (stem, _) in enumerate(self.ovars):
                        t = next(t for t in self.obs if t.var == stem)
                        p *= obs[t.var][lookup(t.parents, act, (), s2) + (ob[k],)]
                    O[a, j, z] = p
        return {"T": T, "O": O, "R": R, "start": b0}


def _numbers(draw: st.DrawFn, n_rows: int, n_cols: int, prob: bool) -> str:
    if prob:
        rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
        rows = rng.dirichlet(np.ones(n_cols), size=n_rows)
        rows = np.round(rows, 6)
        rows[:, -1] = 1.0 - rows[:, :-1].sum(axis=1)  # exact sums to 1e-12 after rounding
        rows = np.clip(rows, 0.0, None)
        return " ".join(repr(float(x)) for x in rows.ravel())
    vals = draw(st.lists(st.integers(-20, 20), min_size=n_rows * n_cols, max_size=n_rows * n_cols))
    return " ".join(str(v) for v in vals)


def _table(draw: st.DrawFn, m: Factored, var: str | None, parents: list[str], prob: bool) -> Table:
    t = Table(var or "reward", parents)
    sizes = [len(m.values(p)) for p in parents]
    child = len(m.values(var)) if prob and var else 1
    # a full table first (every parent '-'), or a default with '*' then one row per config
    if draw(st.booleans()):
        words = ["-"] * len(parents) + (["-"] if prob else [])
        t.entries.append((words, _numbers(draw, int(np.prod(sizes, dtype=int)), child, prob)))
    else:
        words = ["*"] * len(parents) + (["-"] if prob else [])
        t.entries.append((words, _numbers(draw, 1, child, prob)))
    for _ in range(draw(st.integers(0, 3))):  # overrides: some parents fixed or '*', the rest '-'
        words = []
        for p in parents:
            words.append(draw(st.sampled_from(["*", "-"] + m.values(p))))
        n = int(np.prod([len(m.values(p)) for p, w in zip(parents, words) if w == "-"], dtype=int))
        if prob:
            same = [k for k, p in enumerate(parents) if len(m.values(p)) == child]
            if same and draw(st.booleans()):  # identity against one parent of the variable's size
                k = draw(st.sampled_from(same))
                words = ["-" if j == k else draw(st.sampled_from(["*"] + m.values(p)))
                         for j, p in enumerate(parents)]
                t.entries.append((words + ["-"], draw(st.sampled_from(["identity", "IDENTITY"]))))
                continue
            t.entries.append((words + ["-"], _numbers(draw, n, child, prob)))
        else:
            t.entries.append((words, _numbers(draw, n, 1, prob)))
    return t


@st.composite
def random_factored(draw: st.DrawFn, *, max_vars: int = 3) -> Factored:
    """A random factored POMDP (at most 3 state variables of 1-3 values, 0-2 observation variables)."""
    ns = draw(st.integers(1, max_vars))
    svars = [(f"x{k}", draw(st.integers(1, 3)), draw(st.booleans())) for k in range(ns)]
    ovars = [(f"z{k}", draw(st.integers(1, 3))) for k in range(draw(st.integers(0, 2)))]
    avars = [(f"act{k}", draw(st.integers(1, 3))) for k in range(draw(st.integers(1, 2)))]
    m = Factored(svars, ovars, avars, [], [], [], [])
    prev = [f"{s}_0" for s, _, _ in svars]
    curr = [f"{s}_1" for s, _, _ in svars]
    acts = [a for a, _ in avars]
    for k, (stem, _, _) in enumerate(svars):  # the start: parents among earlier variables (a DAG)
        parents = draw(st.lists(st.sampled_from(prev[:k]), unique=True, max_size=1)) if k else []
        m.initial.append(_table(draw, m, f"{stem}_0", parents, True))
    for stem, _, _ in svars:
        parents = draw(st.lists(st.sampled_from(acts + prev), unique=True, max_size=3))
        m.trans.append(_table(draw, m, f"{stem}_1", parents, True))
    for stem, _ in ovars:
        parents = draw(st.lists(st.sampled_from(acts + curr), unique=True, max_size=3))
        m.obs.append(_table(draw, m, stem, parents, True))
    for _ in range(draw(st.integers(1, 2))):
        parents = draw(st.lists(st.sampled_from(acts + prev + curr), unique=True, max_size=3))
        m.rewards.append(_table(draw, m, None, parents, False))
    m.discount = draw(st.sampled_from([0.5, 0.9, 0.95, 1.0]))
    return m
