"""Reader for APPL's factored ``.pomdpx`` format (the input of SARSOP), flattened to a finite POMDP.

A ``.pomdpx`` file (Kurniawati, Hsu & Lee's APPL toolkit; Ong, Png, Hsu & Lee,
"POMDPs for robotic tasks with mixed observability", RSS 2009) states a POMDP
as a dynamic Bayesian network:

* ``<Variable>`` declares *state variables* (``<StateVar vnamePrev="x_0"
  vnameCurr="x_1" fullyObs="true|false">``), *observation variables*
  (``<ObsVar vname=...>``), *action variables* (``<ActionVar>``) and *reward
  variables* (``<RewardVar>``), each with its values (``<ValueEnum>`` names,
  or ``<NumValues>`` n for the names ``s0 s1 ...``, ``o0 ...``, ``a0 ...``);
* ``<InitialStateBelief>``, ``<StateTransitionFunction>`` and ``<ObsFunction>``
  give one conditional probability table (``<CondProb>``) per state or
  observation variable: ``P(x_0 | parents)`` at the start, ``P(x_1 | a, parents
  among the x_0)`` per step, ``P(o | a, parents among the x_1)``;
* ``<RewardFunction>`` gives reward functions (``<Func>``) of the action and
  state variables, which add up.

A table (``<Parameter type="TBL">``) is a list of ``<Entry>``: an
``<Instance>`` names one value per parent and then the variable itself, where
``*`` means "every value, the same number" and ``-`` means "every value, one
number each, listed in the table" (row-major over the ``-`` positions); the
``<ProbTable>`` (``<ValueTable>`` for a reward) holds those numbers, or the word
``identity`` (one parent and the variable marked ``-``, of the same size) or
``uniform`` (the variable marked ``-``).  Later entries override earlier ones.
``type="DD"`` (decision diagrams) is refused: none of the standard files uses
it (Tiger, Hallway2, TagAvoid, RockSample 7,8 and 11,11 are all TBL).

:func:`parse_pomdpx` reads the file into :class:`PomdpxSpec` (the variables and
each table dense over its own variables: the largest, RockSample(11,11)'s
observation table, has 8 million cells), and :meth:`PomdpxSpec.flatten` turns
it into the flat model -- one state per joint value of the state variables,
in the mixed radix of their declaration order (the first variable most
significant), likewise for actions and observations -- without ever building
a dense state-by-state table: each action's transition matrix is the row-wise
Kronecker product of the variables' tables gathered per state,

.. math::

    T_a(s, s') = \\prod_i P(x_i' = s'_i \\mid a, \\mathrm{pa}_i(s)),

built as a CSR matrix from the factors' non-zeros (RockSample(11,11):
249,856 states x 16 actions, one non-zero per row).

Fully observable variables
    In the model of Ong et al. the agent sees the new value :math:`x'` of the
    fully observable variables after every step.  The flat POMDP keeps the
    file's observations, and is the same decision problem when :math:`x'` is a
    function :math:`g(x, a, o)` of the old value, the action and the
    observation wherever :math:`T_a(s, s') O_a(s', o) > 0`: then, by induction
    over the steps, a belief that is sure of :math:`x` stays sure of it (all
    its mass moves to :math:`x' = g(x, a, o)`), so seeing :math:`x'` as well
    would not change it.  The reader checks that condition on the non-zeros
    (RockSample: the robot moves deterministically and sees nothing else;
    TagAvoid: the observation is the robot's new cell, or ``yes`` on the
    target's, where it moved deterministically).  Where it fails, the flat
    observation becomes the pair ``(o, x')`` (only the pairs that occur), so
    the condition holds by construction (``carry_observed="auto"``; ``"always"``
    or ``"never"`` force it).  A flat POMDP cannot see :math:`x` before the
    first step: when the start belief is not sure of :math:`x` (TagAvoid's
    robot starts anywhere), the flat model's value is the value without that
    first look, like the file's ``.pomdp`` twin; :attr:`FlatPomdpx.observed`
    (handed on as :attr:`beliefplan.pomdp.SparseArrays.observed`) gives each
    state's :math:`x` for a solver that wants :math:`\\sum_x b_0(x) V(x, b_0(\\cdot
    \\mid x))` instead.

>>> m = read_pomdpx(data_path("tiger.95.pomdpx"))
>>> m.n_states, [a.name for a in m.actions(m.initial_belief, None)], m.observation_names
(2, ['listen', 'open-left', 'open-right'], ('tiger-left', 'tiger-right'))
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp

from beliefplan.errors import ParseError
from beliefplan.plugins import check_input_file
from beliefplan.pomdp import DiscretePOMDP, row_products

from .limits import MAX_ABS_VALUE, MAX_MEMORY, format_bytes, memory_needed
from .tokens import NUMBER_PATTERN
from .xmltree import Element, parse_xml

__all__ = ["PomdpxSpec", "Variable", "Factor", "FlatPomdpx", "parse_pomdpx", "read_pomdpx",
           "MAX_POMDPX_BYTES", "MAX_TABLE_CELLS", "MAX_FLAT_STATES", "MAX_FLAT_NONZEROS", "MAX_FLAT_MEMORY",
           "PROB_TOL", "CARRY_OBSERVED"]

#: The largest ``.pomdpx`` file read, in bytes.
MAX_POMDPX_BYTES = 64 * 2**20
#: The most cells one table (a ``<CondProb>`` or ``<Func>``, dense over its variables) may have.
MAX_TABLE_CELLS = 2**24
#: The most flat states (the product of the state variables' sizes).
MAX_FLAT_STATES = 2**21
#: The most non-zeros the flat transitions, and the flat observations, may have (each).
MAX_FLAT_NONZEROS = 2**25
#: The most memory the flat model may need: :func:`~.limits.memory_needed` of its shape and
#: its non-zeros (counted from the factors before each product is built).
MAX_FLAT_MEMORY = 2 * 2**30
#: What one flat non-zero costs while it is built and held (the product's arrays, the CSR).
_BYTES_PER_FLAT_NONZERO = 40
#: How far a distribution of a table may be from summing to one (it is then renormalized).
PROB_TOL = 1e-5
#: Whether the flat observation carries the new value of the fully observable variables.
CARRY_OBSERVED = ("auto", "always", "never")

_NUMBERS = re.compile(rf"(?:{NUMBER_PATTERN})(?:\s+(?:{NUMBER_PATTERN}))*\Z")
_TOP = ("Description", "Discount", "Variable", "InitialStateBelief", "StateTransitionFunction",
        "ObsFunction", "RewardFunction")
_SECTIONS = {  # section -> (element, child role, allowed parent roles)
    "InitialStateBelief": ("CondProb", "prev", ("prev",)),
    "StateTransitionFunction": ("CondProb", "curr", ("action", "prev")),
    "ObsFunction": ("CondProb", "obs", ("action", "curr")),
    "RewardFunction": ("Func", "reward", ("action", "prev", "curr")),
}
_ROLE_WORDS = {"prev": "a state variable's vnamePrev", "curr": "a state variable's vnameCurr",
               "obs": "an observation variable", "action": "an action variable",
               "reward": "a reward variable"}


@dataclass(frozen=True, eq=False)
class Variable:
    """A variable of the file: kind, name(s), values, whether fully observed, its line."""

    kind: str  # "state", "obs", "action", "reward"
    name: str  # vname, or vnameCurr for a state variable
    prev: str | None
    values: tuple[str, ...]
    observed: bool
    line: int

    @property
    def size(self) -> int:
        return len(self.values)


@dataclass(frozen=True, eq=False)
class Factor:
    """One ``<CondProb>`` or ``<Func>``: its variable, parents (as named), dense table and line.

    ``table`` has one axis per parent, in the order of ``<Parent>``, and for a
    ``<CondProb>`` a last axis over the variable's values (each distribution
    summing to one, renormalized).
    """

    section: str
    var: str
    parents: tuple[str, ...]
    table: np.ndarray
    line: int


@dataclass(frozen=True, eq=False)
class FlatPomdpx:
    """The flat model of a ``.pomdpx`` file (see :meth:`PomdpxSpec.flatten`).

    Attributes
    ----------
    T, O : tuple of scipy.sparse.csr_matrix
        Per flat action, ``(S, S)`` and ``(S, Z)``.
    reward : ndarray, shape (A, S)
        Expected immediate reward :math:`r(a, s)` (the sum of the reward functions).
    start : ndarray, shape (S,)
    observed : ndarray of int or None
        Per state, the joint value of the fully observable variables (``None`` if there are none).
    carried : bool
        Whether the observations carry the new value of the fully observable variables.
    start_observed : bool
        Whether the start belief is sure of the fully observable variables.
    """

    name: str
    discount: float
    states: tuple[str, ...]
    actions: tuple[str, ...]
    observations: tuple[str, ...]
    T: tuple[sp.csr_matrix, ...]
    O: tuple[sp.csr_matrix, ...]  # noqa: E741
    reward: np.ndarray
    start: np.ndarray
    observed: np.ndarray | None
    carried: bool
    start_observed: bool

    def to_pomdp(self) -> DiscretePOMDP:
        """The :class:`~beliefplan.DiscretePOMDP` (rewards, held sparse where that is smaller)."""
        return DiscretePOMDP(T=list(self.T), O=list(self.O), C=-self.reward, start=self.start,
                             discount=self.discount, state_names=self.states, action_names=self.actions,
                             observation_names=self.observations, rewards=True, name=self.name,
                             observed=self.observed)


# ====================================================================== reading
class _Reader:
    """The grammar of the format over the XML tree; every error names FILE:LINE and the element."""

    def __init__(self, path: str | None) -> None:
        self.path = path
        self.vars: list[Variable] = []
        self.roles: dict[str, tuple[str, Variable]] = {}

    def error(self, message: str, el: Element | int | None) -> ParseError:
        line = el.line if isinstance(el, Element) else el
        return ParseError(message, line=line, path=self.path)

    # ------------------------------------------------------------ variables
    def variables(self, el: Element) -> None:
        kinds = {"StateVar": "state", "ObsVar": "obs", "ActionVar": "action", "RewardVar": "reward"}
        for child in el.children:
            kind = kinds.get(child.tag)
            if kind is None:
                raise self.error(f"unknown element <{child.tag}> in <Variable>; expected <StateVar>, "
                                 "<ObsVar>, <ActionVar> or <RewardVar>", child)
            if kind == "state":
                prev, curr = child.attrib.get("vnamePrev"), child.attrib.get("vnameCurr")
                if not prev or not curr:
                    raise self.error("<StateVar> needs both vnamePrev and vnameCurr", child)
                fully = child.attrib.get("fullyObs", "false").strip().lower()
                if fully not in ("true", "false"):
                    raise self.error(f"<StateVar> {curr!r}: fullyObs must be \"true\" or \"false\", "
                                     f"got {fully!r}", child)
                var = Variable("state", curr, prev, self.values(child, "s"), fully == "true", child.line)
                self.name(prev, "prev", var, child)
                self.name(curr, "curr", var, child)
            else:
                name = child.attrib.get("vname")
                if not name:
                    raise self.error(f"<{child.tag}> needs a vname", child)
                values = () if kind == "reward" else self.values(child, "o" if kind == "obs" else "a")
                var = Variable(kind, name, None, values, False, child.line)
                self.name(name, kind, var, child)
            self.vars.append(var)
        for kind, tag in (("state", "StateVar"), ("action", "ActionVar")):
            if not any(v.kind == kind for v in self.vars):
                raise self.error(f"<Variable> declares no <{tag}>", el)

    def name(self, name: str, role: str, var: Variable, el: Element) -> None:
        if name in self.roles:
            raise self.error(f"variable name {name!r} is declared twice (first on line "
                             f"{self.roles[name][1].line})", el)
        self.roles[name] = (role, var)

    def values(self, el: Element, prefix: str) -> tuple[str, ...]:
        enum, num = el.find("ValueEnum"), el.find("NumValues")
        what = f"<{el.tag}> {el.attrib.get('vnameCurr') or el.attrib.get('vname')!r}"
        if enum is not None:
            names = tuple(enum.text.split())
            if not names:
                raise self.error(f"{what}: <ValueEnum> lists no values", enum)
            seen: set[str] = set()
            for v in names:
                if v in seen:
                    raise self.error(f"{what}: value {v!r} is listed twice in <ValueEnum>", enum)
                if v in ("*", "-"):
                    raise self.error(f"{what}: {v!r} cannot be a value name (it is a wildcard)", enum)
                seen.add(v)
            return names
        if num is not None:
            text = num.text
            if not text.isdigit() or not 1 <= int(text) <= MAX_FLAT_STATES:
                raise self.error(f"{what}: <NumValues> must be a whole number in [1, {MAX_FLAT_STATES:,}], "
                                 f"got {text[:30]!r}", num)
            return tuple(f"{prefix}{i}" for i in range(int(text)))
        raise self.error(f"{what} has neither <ValueEnum> nor <NumValues>", el)

    # ------------------------------------------------------------ tables
    def factor(self, section: str, el: Element) -> Factor:
        tag, child_role, parent_roles = _SECTIONS[section]
        where = f"<{tag}> in <{section}>"
        var_el, par_el = el.find("Var"), el.find("Parent")
        if var_el is None:
            raise self.error(f"{where} has no <Var>", el)
        name = var_el.text
        role, var = self.role(name, var_el, f"the <Var> of {where}")
        if role != child_role:
            raise self.error(f"{where}: <Var> {name!r} is {_ROLE_WORDS[role]}; expected "
                             f"{_ROLE_WORDS[child_role]}", var_el)
        what = f"{where} of {name}"
        parents: tuple[str, ...] = ()
        if par_el is None:
            raise self.error(f"{what} has no <Parent> (write <Parent>null</Parent> for none)", el)
        words = par_el.text.split()
        if words != ["null"]:
            parents = tuple(words)
        pvars = []
        for p in parents:
            prole, pvar = self.role(p, par_el, f"a parent of {what}")
            if prole not in parent_roles:
                allowed = " or ".join(_ROLE_WORDS[r] for r in parent_roles)
                raise self.error(f"{what}: parent {p!r} is {_ROLE_WORDS[prole]}; a parent here must be "
                                 f"{allowed}", par_el)
            if p in parents[: parents.index(p)]:
                raise self.error(f"{what}: parent {p!r} is listed twice", par_el)
            pvars.append(pvar)
        is_prob = tag == "CondProb"
        dims = [v.size for v in pvars] + ([var.size] if is_prob else [])
        cells = int(np.prod(dims, dtype=float)) if dims else 1
        if cells > MAX_TABLE_CELLS:
            raise self.error(f"{what}: its table has {cells:,} cells, more than the limit of "
                             f"{MAX_TABLE_CELLS:,} (see Limits in docs/pomdp-files.md)", el)
        params = el.find_all("Parameter")
        if len(params) != 1:
            raise self.error(f"{what} must have one <Parameter>, found {len(params)}", el)
        param = params[0]
        ptype = param.attrib.get("type", "TBL").strip()
        if ptype == "DD":
            raise self.error(f"{what}: <Parameter type=\"DD\"> (a decision diagram) is not supported; "
                             "write the table as type=\"TBL\"", param)
        if ptype != "TBL":
            raise self.error(f"{what}: unknown <Parameter> type {ptype!r}; expected \"TBL\"", param)
        table = np.zeros(dims)
        given = np.zeros(dims[:-1] if is_prob else dims, dtype=np.int32)  # line of the last entry
        allvars = pvars + ([var] if is_prob else [])
        names = list(parents) + ([name] if is_prob else [])
        for entry in param.children:
            if entry.tag != "Entry":
                raise self.error(f"{what}: unknown element <{entry.tag}> in <Parameter>; expected <Entry>",
                                 entry)
            self.entry(entry, what, table, given, allvars, names, is_prob)
        if is_prob:
            table = self.check_distributions(table, given, allvars, names, what, el)
        table.setflags(write=False)
        return Factor(section, name, parents, table, el.line)

    def role(self, name: str, el: Element, what: str) -> tuple[str, Variable]:
        got = self.roles.get(name)
        if got is None:
            known = ", ".join(list(self.roles)[:12]) + (", ..." if len(self.roles) > 12 else "")
            raise self.error(f"unknown variable {name!r} as {what}; the variables are: {known}", el)
        return got

    def entry(self, entry: Element, what: str, table: np.ndarray, given: np.ndarray,
              allvars: list[Variable], names: list[str], is_prob: bool) -> None:
        inst = entry.find("Instance")
        tab_tag = "ProbTable" if is_prob else "ValueTable"
        tab = entry.find(tab_tag)
        if inst is None or tab is None:
            missing = "<Instance>" if inst is None else f"<{tab_tag}>"
            raise self.error(f"{what}: an <Entry> has no {missing}", entry)
        words = inst.text.split()
        if len(words) != len(allvars):
            expected = " ".join(names) if names else "(nothing: the function has no parents)"
            raise self.error(f"{what}: <Instance> {inst.text!r} has {len(words)} words, expected "
                             f"{len(allvars)} (one value, '*' or '-' for each of: {expected})", inst)
        index: list[Any] = []
        shape: list[int] = []  # of the numbers: 1 on '*' axes, the size on '-' axes
        dashed = []
        for w, v, n in zip(words, allvars, names):
            if w == "*":
                index.append(slice(None))
                shape.append(1)
            elif w == "-":
                index.append(slice(None))
                shape.append(v.size)
                dashed.append(v)
            else:
                try:
                    index.append(v.values.index(w))
                except ValueError:
                    known = ", ".join(v.values[:10]) + (", ..." if v.size > 10 else "")
                    raise self.error(f"{what}: <Instance> names {w!r}, not a value of {n} (its values: "
                                     f"{known})", inst) from None
        text = tab.text
        word = text.lower()
        if word in ("identity", "uniform"):
            if not is_prob:
                raise self.error(f"{what}: {text!r} is only for a <ProbTable>", tab)
            if words[-1] != "-":
                raise self.error(f"{what}: {text!r} needs the variable itself marked '-' in <Instance>",
                                 tab)
            if word == "uniform":
                values: Any = 1.0 / allvars[-1].size
            else:
                if len(dashed) != 2 or dashed[0].size != dashed[1].size:
                    raise self.error(f"{what}: 'identity' needs exactly one parent marked '-', of the "
                                     f"variable's size ({allvars[-1].size} values)", tab)
                values = np.eye(allvars[-1].size).reshape(shape)
        else:
            count = int(np.prod([s for s in shape], dtype=np.int64)) if shape else 1
            values = self.numbers(text, count, tab, what, is_prob).reshape(shape)
        table[tuple(index)] = values
        given[tuple(index[:-1] if is_prob else index)] = entry.line

    def numbers(self, text: str, count: int, el: Element, what: str, probs: bool) -> np.ndarray:
        words = text.split()
        if len(words) != count:
            raise self.error(f"{what}: <{el.tag}> has {len(words)} numbers, expected {count} (one per "
                             "combination of the values marked '-')", el)
        if not _NUMBERS.match(" ".join(words)):
            bad = next(w for w in words if not re.fullmatch(NUMBER_PATTERN, w))
            raise self.error(f"{what}: expected a number in <{el.tag}>, found {bad[:40]!r}", el)
        arr = np.array(words, dtype=float)
        if probs:
            bad_i = np.flatnonzero(~((arr >= -PROB_TOL) & (arr <= 1.0 + PROB_TOL)))
            if bad_i.size:
                raise self.error(f"{what}: probability {words[int(bad_i[0])]!r} in <{el.tag}> is not in "
                                 "[0, 1]", el)
            np.clip(arr, 0.0, None, out=arr)
        else:
            bad_i = np.flatnonzero(~(np.abs(arr) <= MAX_ABS_VALUE))
            if bad_i.size:
                raise self.error(f"{what}: {words[int(bad_i[0])]!r} in <{el.tag}> is out of range (at most "
                                 f"{MAX_ABS_VALUE:g} in magnitude)", el)
        return arr

    def check_distributions(self, table: np.ndarray, given: np.ndarray, allvars: list[Variable],
                            names: list[str], what: str, el: Element) -> np.ndarray:
        sums = table.sum(axis=-1)
        bad = np.argwhere(np.atleast_1d(np.abs(sums - 1.0) > PROB_TOL))
        if bad.size:
            idx = tuple(int(i) for i in bad[0]) if sums.ndim else ()
            config = ", ".join(f"{n}={v.values[i]}" for n, v, i in zip(names[:-1], allvars[:-1], idx))
            of = f"{names[-1]}" + (f" given {config}" if config else "")
            line = int(given[idx]) if given.ndim else int(given)
            if line == 0:
                raise self.error(f"{what}: no <Entry> gives the probabilities of {of} (they sum to 0, "
                                 "expected 1)", el)
            raise self.error(f"{what}: the probabilities of {of} sum to {float(sums[idx]):.10g}, "
                             "expected 1", line)
        return table / sums[..., None]

    # ------------------------------------------------------------ the document
    def read(self, root: Element, name: str) -> PomdpxSpec:
        if root.tag != "pomdpx":
            raise self.error(f"the root element is <{root.tag}>, expected <pomdpx>", root)
        seen: dict[str, Element] = {}
        for child in root.children:
            if child.tag not in _TOP:
                raise self.error(f"unknown element <{child.tag}> in <pomdpx>; expected one of "
                                 + ", ".join(f"<{t}>" for t in _TOP), child)
            if child.tag in seen:
                first = seen[child.tag].line
                raise self.error(f"<{child.tag}> is given twice (first on line {first})", child)
            seen[child.tag] = child
        for tag in ("Discount", "Variable", "InitialStateBelief", "StateTransitionFunction",
                    "RewardFunction"):
            if tag not in seen:
                what = "the start belief" if tag == "InitialStateBelief" else "it"
                raise self.error(f"missing <{tag}> in <pomdpx> (the file must give {what})", root)
        disc_el = seen["Discount"]
        text = disc_el.text
        if not re.fullmatch(NUMBER_PATTERN, text) or not 0.0 < float(text) <= 1.0:
            raise self.error(f"<Discount> must be a number in (0, 1], got {text[:30]!r}", disc_el)
        self.variables(seen["Variable"])
        states = tuple(v for v in self.vars if v.kind == "state")
        obs = tuple(v for v in self.vars if v.kind == "obs")
        acts = tuple(v for v in self.vars if v.kind == "action")
        if obs and "ObsFunction" not in seen:
            raise self.error("missing <ObsFunction> in <pomdpx> (the file declares observation variables)",
                             root)
        sections: dict[str, list[Factor]] = {}
        for section, (tag, _, _) in _SECTIONS.items():
            el = seen.get(section)
            factors: list[Factor] = []
            if el is not None:
                for child in el.children:
                    if child.tag != tag:
                        raise self.error(f"unknown element <{child.tag}> in <{section}>; expected <{tag}>",
                                         child)
                    factors.append(self.factor(section, child))
            sections[section] = factors
        self.one_each(sections["InitialStateBelief"], [v.prev for v in states], "InitialStateBelief",
                      seen["InitialStateBelief"], "the start belief of")
        self.one_each(sections["StateTransitionFunction"], [v.name for v in states],
                      "StateTransitionFunction", seen["StateTransitionFunction"], "the transition of")
        if obs:
            self.one_each(sections["ObsFunction"], [v.name for v in obs], "ObsFunction",
                          seen["ObsFunction"], "the observation probabilities of")
        desc = seen.get("Description")
        return PomdpxSpec(
            name=name, path=self.path, description="" if desc is None else desc.text,
            discount=float(text), states=states, observations=obs, actions=acts,
            initial=tuple(sections["InitialStateBelief"]),
            transitions=tuple(sections["StateTransitionFunction"]),
            emissions=tuple(sections["ObsFunction"]), rewards=tuple(sections["RewardFunction"]),
        )

    def one_each(self, factors: list[Factor], names: list[str | None], section: str, el: Element,
                 what: str) -> None:
        by: dict[str, Factor] = {}
        for f in factors:
            if f.var in by:
                raise self.error(f"<{section}> gives {what} {f.var} twice (first on line {by[f.var].line})",
                                 f.line)
            by[f.var] = f
        for n in names:
            if n not in by:
                raise self.error(f"<{section}> gives no <CondProb> for {n} (missing {what} {n})", el)


@dataclass(frozen=True, eq=False)
class PomdpxSpec:
    """A ``.pomdpx`` file read: its variables and tables (see :func:`parse_pomdpx`)."""

    name: str
    path: str | None
    description: str
    discount: float
    states: tuple[Variable, ...]
    observations: tuple[Variable, ...]
    actions: tuple[Variable, ...]
    initial: tuple[Factor, ...]
    transitions: tuple[Factor, ...]
    emissions: tuple[Factor, ...]
    rewards: tuple[Factor, ...]
    _cache: dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def n_states(self) -> int:
        return int(np.prod([v.size for v in self.states], dtype=np.int64))

    @property
    def n_actions(self) -> int:
        return int(np.prod([v.size for v in self.actions], dtype=np.int64))

    def error(self, message: str, line: int | None = None) -> ParseError:
        return ParseError(message, line=line, path=self.path)

    def flatten(self, *, carry_observed: str = "auto") -> FlatPomdpx:
        """The flat model (see the module docstring), checked against the limits before it is built.

        Parameters
        ----------
        carry_observed : {"auto", "always", "never"}
            Whether the observation carries the new value of the fully
            observable state variables: where the flat model needs it to be
            the model of mixed observability (``"auto"``), always, or never.

        Raises
        ------
        ParseError
            If the flat model would exceed :data:`MAX_FLAT_STATES`,
            :data:`MAX_FLAT_NONZEROS` or the memory limit, if the start belief
            does not sum to one, or if ``carry_observed`` is unknown.
        """
        if carry_observed not in CARRY_OBSERVED:
            raise self.error(f"carry_observed must be one of {CARRY_OBSERVED}, got {carry_observed!r}")
        return _Flattener(self).run(carry_observed)


# ====================================================================== flattening
class _Flattener:
    """Builds the flat arrays of a :class:`PomdpxSpec`, one action at a time."""

    def __init__(self, spec: PomdpxSpec) -> None:
        self.spec = spec
        self.sizes = [v.size for v in spec.states]
        self.S = int(np.prod(self.sizes, dtype=np.int64))
        self.strides = _strides(self.sizes)
        self.asizes = [v.size for v in spec.actions]
        self.A = int(np.prod(self.asizes, dtype=np.int64))
        self.astrides = _strides(self.asizes)
        self.osizes = [v.size for v in spec.observations] or [1]
        self.Z = int(np.prod(self.osizes, dtype=np.int64))
        self.where: dict[str, tuple[str, int]] = {}
        for i, v in enumerate(spec.states):
            assert v.prev is not None
            self.where[v.prev] = ("prev", i)
            self.where[v.name] = ("curr", i)
        for i, v in enumerate(spec.actions):
            self.where[v.name] = ("action", i)
        self._values: dict[int, np.ndarray] = {}

    def value(self, i: int) -> np.ndarray:
        """The value of state variable ``i`` in every flat state (cached)."""
        got = self._values.get(i)
        if got is None:
            got = ((np.arange(self.S, dtype=np.int64) // self.strides[i]) % self.sizes[i]).astype(np.int64)
            self._values[i] = got
        return got

    def action_values(self, a: int) -> list[int]:
        return [(a // st) % n for st, n in zip(self.astrides, self.asizes)]

    def check_shape(self) -> None:
        spec = self.spec
        if self.S > MAX_FLAT_STATES:
            shape = " x ".join(str(n) for n in self.sizes)
            raise spec.error(f"the state variables make {self.S:,} flat states ({shape}), more than the "
                             f"limit of {MAX_FLAT_STATES:,} (see Limits in docs/pomdp-files.md)")
        need = memory_needed(self.S, self.A, self.Z)
        if need > MAX_MEMORY:
            raise spec.error(f"the flat model ({self.S:,} states, {self.A:,} actions, {self.Z:,} "
                             f"observations) needs about {format_bytes(need)} whatever its non-zeros, more "
                             f"than the limit of {format_bytes(MAX_MEMORY)} (see Limits in "
                             "docs/pomdp-files.md)")
        self.spent = need

    # ------------------------------------------------------------ one factor, one action
    def gathered(self, f: Factor, a: int, slot: str) -> sp.csr_matrix:
        """Rows ``P(child | a, parents(s))`` of factor ``f`` for every flat state ``s`` (CSR, ``(S, n)``).

        ``slot`` says which state variables the parents are (``"prev"`` or ``"curr"``).
        """
        av = self.action_values(a)
        index: list[Any] = []
        cfg = np.zeros(self.S, dtype=np.int64)
        n_cfg = 1
        for p in f.parents:
            kind, i = self.where[p]
            if kind == "action":
                index.append(av[i])
            else:
                assert kind == slot
                index.append(slice(None))
                cfg = cfg * self.sizes[i] + self.value(i)
                n_cfg *= self.sizes[i]
        sub = np.asarray(f.table[tuple(index)]).reshape(n_cfg, -1)
        return sp.csr_matrix(sub)[cfg]

    def product(self, factors: list[Factor], a: int, slot: str, limit_what: str) -> sp.csr_matrix:
        """The row-wise Kronecker product of the factors' gathered rows: ``(S, prod of sizes)``."""
        mats = [self.gathered(f, a, slot) for f in factors]
        counts = np.ones(self.S, dtype=np.int64)
        for m in mats:
            counts *= np.diff(m.indptr)
        total = int(counts.sum())
        if total > MAX_FLAT_NONZEROS:
            raise self.spec.error(f"the flat {limit_what} of action {self.action_name(a)!r} alone would have "
                                  f"{total:,} non-zeros, more than the limit of {MAX_FLAT_NONZEROS:,} "
                                  "(see Limits in docs/pomdp-files.md)")
        self.spent += _BYTES_PER_FLAT_NONZERO * total
        if self.spent > MAX_FLAT_MEMORY:
            raise self.spec.error(f"the flat model would need more than {format_bytes(MAX_FLAT_MEMORY)} by "
                                  f"the {limit_what} of action {self.action_name(a)!r} ({self.S:,} states; "
                                  "see Limits in docs/pomdp-files.md)")
        out = mats[0]
        for m in mats[1:]:
            out = _row_kron(out, m)
        return out

    def action_name(self, a: int) -> str:
        return ",".join(v.values[i] for v, i in zip(self.spec.actions, self.action_values(a)))

    def reward(self, f: Factor, a: int, Ta: sp.csr_matrix) -> np.ndarray:
        """:math:`r_f(a, s)`: reward function ``f`` per state (mean over ``s'`` where it reads ``x_1``)."""
        av = self.action_values(a)
        index: list[Any] = []
        axes: list[tuple[str, int]] = []
        for p in f.parents:
            kind, i = self.where[p]
            if kind == "action":
                index.append(av[i])
            else:
                index.append(slice(None))
                axes.append((kind, i))
        sub = np.asarray(f.table[tuple(index)])
        flat = sub.ravel()
        if not axes:
            return np.full(self.S, float(flat[0]))
        strides = _strides([sub.shape[k] for k in range(sub.ndim)])
        if all(kind == "prev" for kind, _ in axes):
            idx = np.zeros(self.S, dtype=np.int64)
            for (_, i), st in zip(axes, strides):
                idx += self.value(i) * st
            return flat[idx]
        coo = Ta.tocoo()
        idx = np.zeros(coo.nnz, dtype=np.int64)
        for (kind, i), st in zip(axes, strides):
            idx += self.value(i)[coo.row if kind == "prev" else coo.col] * st
        return np.bincount(coo.row, weights=coo.data * flat[idx], minlength=self.S)

    # ------------------------------------------------------------ the whole model
    def run(self, carry: str) -> FlatPomdpx:
        spec = self.spec
        self.check_shape()
        order = {v.name: k for k, v in enumerate(spec.states)}
        trans = sorted(spec.transitions, key=lambda f: order[f.var])
        oorder = {v.name: k for k, v in enumerate(spec.observations)}
        emis = sorted(spec.emissions, key=lambda f: oorder[f.var])
        T, O, R = [], [], []  # noqa: E741
        for a in range(self.A):
            Ta = self.product(trans, a, "prev", "transitions")
            T.append(Ta)
            if emis:
                O.append(self.product(emis, a, "curr", "observations"))
            else:
                one = np.zeros(self.S, dtype=np.int64)  # no observation variable: one observation
                O.append(sp.csr_matrix((np.ones(self.S), (np.arange(self.S), one)), shape=(self.S, 1)))
            r = np.zeros(self.S)
            for f in spec.rewards:
                r += self.reward(f, a, Ta)
            R.append(r)
        start = self.start()
        observed_vars = [i for i, v in enumerate(spec.states) if v.observed]
        observed = None
        obs_names = self.observation_names()
        carried = False
        start_observed = True
        if observed_vars:
            observed = np.zeros(self.S, dtype=np.int64)
            for i in observed_vars:
                observed = observed * self.sizes[i] + self.value(i)
            start_observed = np.unique(observed[start > 0]).size <= 1
            need = carry == "always" or (carry == "auto" and not _reveals(T, O, observed))
            if need:
                O, obs_names = self.carry(O, observed, observed_vars, obs_names)  # noqa: E741
                carried = True
        return FlatPomdpx(
            name=spec.name, discount=spec.discount, states=self.state_names(),
            actions=tuple(self.action_name(a) for a in range(self.A)), observations=obs_names,
            T=tuple(T), O=tuple(O), reward=np.stack(R), start=start, observed=observed,
            carried=carried, start_observed=bool(start_observed),
        )

    def start(self) -> np.ndarray:
        spec = self.spec
        b = np.ones(self.S)
        prev_of = {v.prev: i for i, v in enumerate(spec.states)}
        for f in spec.initial:
            axes = [prev_of[p] for p in f.parents] + [prev_of[f.var]]
            strides = _strides(list(f.table.shape))
            idx = np.zeros(self.S, dtype=np.int64)
            for i, st in zip(axes, strides):
                idx += self.value(i) * st
            b *= f.table.ravel()[idx]
        total = float(b.sum())
        if abs(total - 1.0) > PROB_TOL:
            raise spec.error(f"the start belief (<InitialStateBelief>, the product of its tables) sums to "
                             f"{total:.10g}, expected 1 (are its tables' parents circular?)",
                             spec.initial[0].line if spec.initial else None)
        return b / total

    def carry(self, O: list[sp.csr_matrix], observed: np.ndarray, observed_vars: list[int],  # noqa: E741
              names: tuple[str, ...]) -> tuple[list[sp.csr_matrix], tuple[str, ...]]:
        """The observations made pairs ``(o, x')``, only the pairs that occur."""
        n_x = int(observed.max()) + 1
        cols = [m.indices.astype(np.int64) * n_x + observed[np.repeat(np.arange(self.S), np.diff(m.indptr))]
                for m in O]
        used = np.unique(np.concatenate(cols))
        out = [sp.csr_matrix((m.data, np.searchsorted(used, c), m.indptr), shape=(self.S, used.size))
               for m, c in zip(O, cols)]
        xsizes = [self.sizes[i] for i in observed_vars]
        xstr = _strides(xsizes)

        def xname(x: int) -> str:
            return ",".join(self.spec.states[i].values[(x // st) % n]
                            for i, st, n in zip(observed_vars, xstr, xsizes))

        return out, tuple(f"{names[int(u) // n_x]}|{xname(int(u) % n_x)}" for u in used)

    def state_names(self) -> tuple[str, ...]:
        return _joint_names([v.values for v in self.spec.states], self.S)

    def observation_names(self) -> tuple[str, ...]:
        if not self.spec.observations:
            return ("none",)
        return _joint_names([v.values for v in self.spec.observations], self.Z)


def _strides(sizes: list[int]) -> list[int]:
    out = [1] * len(sizes)
    for k in range(len(sizes) - 2, -1, -1):
        out[k] = out[k + 1] * sizes[k + 1]
    return out


def _joint_names(values: list[tuple[str, ...]], total: int) -> tuple[str, ...]:
    """Names of the joint values (``"v1,v2,..."``; one variable: its value names), in mixed radix order."""
    if len(values) == 1:
        return tuple(values[0])
    names: list[str] = [""]
    for vals in values:
        names = [f"{n},{v}" if n else v for n in names for v in vals]
    assert len(names) == total
    return tuple(names)


def _row_kron(A: sp.csr_matrix, B: sp.csr_matrix) -> sp.csr_matrix:
    """The row-wise Kronecker product: row ``s`` is ``kron(A[s], B[s])``, shape ``(S, m n)``.

    Columns come out sorted (those of ``A`` and of ``B`` are), so the CSR
    arrays are built directly.
    """
    n_s, n = A.shape[0], B.shape[1]
    ca, cb = np.diff(A.indptr), np.diff(B.indptr)
    per = ca * cb
    indptr = np.concatenate([[0], np.cumsum(per)])
    total = int(indptr[-1])
    row_start = np.repeat(indptr[:-1], per)
    t = np.arange(total, dtype=np.int64) - row_start
    cbr = np.repeat(cb, per)
    ia = np.repeat(A.indptr[:-1], per) + t // np.maximum(cbr, 1)
    ib = np.repeat(B.indptr[:-1], per) + t % np.maximum(cbr, 1)
    cols = A.indices[ia].astype(np.int64) * n + B.indices[ib]
    vals = A.data[ia] * B.data[ib]
    return sp.csr_matrix((vals, cols, indptr), shape=(n_s, A.shape[1] * n))


def _reveals(T: list[sp.csr_matrix], O: list[sp.csr_matrix], x: np.ndarray) -> bool:  # noqa: E741
    """Whether ``x'`` is a function of ``(x, a, o)`` wherever ``T_a(s, s') O_a(s', o) > 0``."""
    n_z = O[0].shape[1]
    n_x = int(x.max()) + 1
    for Ta, Oa in zip(T, O):
        s, s2, o, _ = row_products(Ta, Oa)
        key = x[s] * n_z + o
        seen = np.full(n_x * n_z, -1, dtype=np.int64)
        seen[key] = x[s2]  # one of the x' of each (x, o); all of them must be that one
        if not np.array_equal(seen[key], x[s2]):
            return False
    return True


# ====================================================================== entry points
def parse_pomdpx(data: bytes, *, path: str | os.PathLike[str] | None = None) -> PomdpxSpec:
    """Read the bytes of a ``.pomdpx`` file into a :class:`PomdpxSpec`.

    Raises
    ------
    ParseError
        With the line and the element, for malformed XML (truncated, a DTD or
        an entity), an unknown element or variable, a value that is not one of
        its variable's, an ``<Instance>`` or table of the wrong size, a number
        that is not one or is out of range, a distribution that does not sum
        to one (naming the parents' values), a missing table or start belief,
        or a table larger than :data:`MAX_TABLE_CELLS`.
    """
    p = None if path is None else os.fspath(path)
    if not isinstance(data, (bytes, bytearray)):
        raise ParseError(f"expected the bytes of a .pomdpx file, got {type(data).__name__}", path=p)
    root = parse_xml(bytes(data), path=p)
    return _Reader(p).read(root, Path(p).stem if p else "pomdpx")


def read_pomdpx(path: str | os.PathLike[str], *, carry_observed: str = "auto") -> DiscretePOMDP:
    """Read a ``.pomdpx`` file as a :class:`~beliefplan.DiscretePOMDP` named after its stem.

    The flat model of :meth:`PomdpxSpec.flatten`, rewards maximized, with
    ``observed`` set where the file has fully observable state variables.
    """
    p = os.fspath(path)
    data = _read_bytes(p)
    return parse_pomdpx(data, path=p).flatten(carry_observed=carry_observed).to_pomdp()


def _read_bytes(path: str) -> bytes:
    check_input_file(path, what=".pomdpx", max_bytes=None)  # a regular file: not a device, not a pipe
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_POMDPX_BYTES + 1)
    except FileNotFoundError:
        raise ParseError("no such .pomdpx file", path=path) from None
    except IsADirectoryError:
        raise ParseError("is a folder, not a .pomdpx file", path=path) from None
    except OSError as exc:
        reason = exc.strerror or "unknown reason"
        raise ParseError(f"cannot read the .pomdpx file: {reason}", path=path) from None
    if len(data) > MAX_POMDPX_BYTES:
        raise ParseError(f"the file is larger than the limit of {format_bytes(MAX_POMDPX_BYTES)} "
                         "(see Limits in docs/pomdp-files.md)", path=path)
    return data


def data_path(name: str) -> Path:  # for the doctest above
    return Path(__file__).parent.parent / "data" / name
