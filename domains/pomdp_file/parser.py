"""The grammar of Cassandra's ``.pomdp`` file format, with FILE:LINE errors.

Tony Cassandra's ``.pomdp`` format is the lingua franca of finite POMDP
benchmarks (Tiger, Hallway, Network, ...).  A file has a *preamble*

.. code-block:: text

    discount: 0.95
    values: reward                      # or cost
    states: tiger-left tiger-right      # a list of names, or a count
    actions: 3                          # states, actions and observations alike
    observations: hear-left hear-right
    start: uniform                      # or a vector, a state, include:/exclude:

followed by ``T:``, ``O:`` and ``R:`` entries, each in one of three forms
(names, zero-based indices or the wildcard ``*`` wherever a state, action or
observation is expected)::

    T: a : s : s' p          O: a : s' : o p          R: a : s : s' : o v
    T: a : s   <row>         O: a : s'   <row>        R: a : s : s'   <row over o>
    T: a       <matrix>      O: a        <matrix>     R: a : s        <matrix s' x o>

where a ``T``/``O`` matrix may also be ``identity`` (``T`` only) or ``uniform``
and a row may be ``uniform``.  Entries not given are 0; later entries
override earlier ones.  The words and comments are those of
:mod:`.tokens`; what the arrays mean, and how the reward becomes the
planner's cost, is :mod:`.spec`'s.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from beliefplan.errors import ParseError

from .limits import (
    BYTES_PER_NONZERO,
    MAX_ABS_VALUE,
    MAX_BOUND_WORK,
    MAX_COUNTS,
    MAX_MEMORY,
    format_bytes,
    memory_needed,
    nonzero_budget,
)
from .rewards import RewardEntry, expected_rewards
from .rows import Budget, RowStore, TooMany
from .spec import PomdpSpec
from .tokens import NUMBER_PATTERN, Token, TokenCursor, is_number

__all__ = ["parse_pomdp", "PROB_TOL"]

#: How far a row of probabilities may be from summing to one (it is then renormalized).
PROB_TOL = 1e-5

_INT = re.compile(r"^[0-9]+$")
_NUMBERS = re.compile(rf"(?>{NUMBER_PATTERN})(?: (?>{NUMBER_PATTERN}))*\Z")  # atomic: no backtracking
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]*$")
_PREAMBLE = ("discount", "values", "states", "actions", "observations", "start")
_BODY = ("T", "O", "R")
_RESERVED = frozenset(_PREAMBLE + _BODY + ("uniform", "identity"))
_KINDS = {"states": "state", "actions": "action", "observations": "observation"}


class _Parser(TokenCursor):
    """The grammar of the format over a :class:`TokenCursor`; :meth:`parse` returns the spec."""

    def __init__(self, text: str, path: str | None) -> None:
        super().__init__(text, path)
        self.names: dict[str, tuple[str, ...]] = {}
        self.index: dict[str, dict[str, int]] = {}
        self.discount: float | None = None
        self.values: str | None = None
        self.start: np.ndarray | None = None
        self.T = self.O = RowStore(0, 0, 0, Budget(0))  # set in begin_body
        self.R: list[RewardEntry] = []

    # ------------------------------------------------ numbers and references
    def at_statement(self) -> bool:
        tok = self.peek()
        if tok is None:
            return True
        if tok.text == "start":
            nxt = self.peek(1)
            return nxt is not None and nxt.text in (":", "include", "exclude")
        return tok.text in _PREAMBLE + _BODY

    def probability(self, value: float, tok: Token, where: str) -> float:
        if not (-PROB_TOL <= value <= 1.0 + PROB_TOL):
            raise self.error(f"probability {tok.text!r} in {where} is not in [0, 1]", tok.line)
        return value

    def numbers(
        self, count: int, ncol: int, what: str, where: str, first_line: int, *, probs: bool = False
    ) -> np.ndarray:
        """``count`` numbers (a row or a matrix with ``ncol`` columns), read greedily.

        Each must be a probability (``probs``) or at most ``MAX_ABS_VALUE`` in
        magnitude; the first that is not fails at its token.
        """
        start, words = self.pos, self.words
        end = start + count
        if not (end <= len(words) and _NUMBERS.match(" ".join(words[start:end]))):
            end = start  # fewer than count numbers: find where they stop
        while end < len(words) and is_number(words[end]):
            end += 1
        self.pos = end
        if end - start == count:
            values = np.array(words[start:end], dtype=float)
            if probs:
                self.check_probs(values, count, where)
            else:
                bad = np.flatnonzero(~(np.abs(values) <= MAX_ABS_VALUE))  # also inf (1e400)
                if bad.size:
                    i = int(bad[0])
                    self.check_value(float(values[i]), self.token(start + i), f"{what} of {where}")
            return values
        got = [self.token(i) for i in range(start, end)]
        tok = self.peek()
        if not got and tok is None:
            raise self.error(f"unexpected end of file, expected {what} of {where}", self.last_line)
        if len(got) < count and tok is not None and not self.at_statement():
            raise self.error(f"expected a number ({what} of {where}), found {tok.text!r}", tok.line)
        # Diagnose a row of the wrong length when the numbers are laid out one row a line.
        lines: dict[int, int] = {}
        for t in got:
            lines[t.line] = lines.get(t.line, 0) + 1
        groups = list(lines.items())
        if len(got) < count:
            groups = groups[:-1]  # a short last line is a truncated matrix
        if count > ncol:
            for ln, n in groups:
                if n % ncol:
                    plural = "s" if n != 1 else ""
                    raise self.error(
                        f"row of {n} number{plural} in {where}, expected {ncol} ({what})", ln
                    )
        if len(got) < count:
            shape = f"{count // ncol}x{ncol} matrix" if count > ncol else "row"
            raise self.error(
                f"truncated {shape} in {where}: expected {count} numbers ({what}), "
                f"found {len(got)}",
                got[-1].line if got else first_line,
            )
        raise self.error(
            f"too many numbers in {where}: expected {count} ({what}), found {len(got)}",
            got[count].line,
        )

    def ref(self, kind: str) -> np.ndarray:
        """A state/action/observation: name, zero-based index or ``*`` (the indices it denotes)."""
        single = _KINDS[kind]
        tok = self.next(f"a{'n' if single[0] in 'ao' else ''} {single}")
        n = len(self.names[kind])
        if tok.text == "*":
            return np.arange(n)
        if _INT.match(tok.text):
            i = int(tok.text) if len(tok.text) <= 18 else n
            if i >= n:
                raise self.error(
                    f"{single} index {_shorten(tok.text)} out of range (there are {n} {kind})",
                    tok.line,
                )
            return np.array([i])
        i2 = self.index[kind].get(tok.text)
        if i2 is None:
            known = ", ".join(self.names[kind][:10]) + (", ..." if n > 10 else "")
            raise self.error(f"unknown {single} {tok.text!r}; expected one of: {known}", tok.line)
        return np.array([i2])

    # ------------------------------------------------------------- preamble
    def declare(self, kw: Token) -> None:
        kind = kw.text
        if kind in self.names:
            raise self.error(f"{kind!r} declared twice", kw.line)
        single = _KINDS[kind]
        tok = self.next(f"a count or a list of {kind}")
        if _INT.match(tok.text):
            n = int(tok.text) if len(tok.text) <= 18 else MAX_COUNTS[kind] + 1
            if n < 1:
                raise self.error(f"the number of {kind} must be >= 1, found {tok.text!r}", tok.line)
            self.check_size(kind, n, tok.text, kw.line)
            names: tuple[str, ...] = tuple(str(i) for i in range(n))
        else:
            got: list[str] = []
            seen: set[str] = set()
            self.pos -= 1
            while not self.at_statement():
                t = self.next(f"a{'n' if single[0] in 'ao' else ''} {single} name")
                if not _NAME.match(t.text) or t.text in _RESERVED:
                    raise self.error(
                        f"expected a{'n' if single[0] in 'ao' else ''} {single} name "
                        f"(a letter, then letters, digits, '_', '-' or '.') "
                        f"or the next section, found {t.text!r}",
                        t.line,
                    )
                if self.peek_is_colon():
                    raise self.error(
                        f"unknown section {t.text + ':'!r}; expected 'discount:', 'values:', "
                        "'states:', 'actions:', 'observations:', 'start:', 'T:', 'O:' or 'R:'",
                        t.line,
                    )
                if t.text in seen:
                    raise self.error(f"{single} {t.text!r} declared twice", t.line)
                got.append(t.text)
                seen.add(t.text)
            if not got:
                raise self.error(f"expected a count or a list of {kind} after '{kind}:'", kw.line)
            self.check_size(kind, len(got), f"{len(got)} names", kw.line)
            names = tuple(got)
        self.names[kind] = names
        self.index[kind] = {nm: i for i, nm in enumerate(names)}

    def check_size(self, kind: str, n: int, text: str, line: int) -> None:
        """Refuse ``n`` ``kind`` (declared as ``text`` on ``line``) above the limits, before any allocation.

        The memory check takes the counts not yet declared as 1, so a file fails
        at the first line that makes it too large.
        """
        if n > MAX_COUNTS[kind]:
            raise self.error(
                f"{kind}: {_shorten(text)} is more than the limit of {MAX_COUNTS[kind]:,} {kind} "
                "(see Limits in docs/pomdp-files.md)",
                line,
            )
        counts = {k: len(self.names.get(k, ())) or 1 for k in _KINDS}
        counts[kind] = n
        S, A = counts["states"], counts["actions"]
        # and the least non-zeros a valid file has: one in every row of T and of O
        need = memory_needed(S, A, counts["observations"]) + BYTES_PER_NONZERO * 2 * A * S
        if need > MAX_MEMORY:
            shape = ", ".join(f"{counts[k]:,} {k}" for k in _KINDS if k == kind or k in self.names)
            raise self.error(
                f"{kind}: {_shorten(text)} makes the model too large: {shape} need about "
                f"{format_bytes(need)} with the fewest non-zeros a file can have, more than the limit "
                f"of {format_bytes(MAX_MEMORY)} (see Limits in docs/pomdp-files.md)",
                line,
            )
        work = A * A * S * counts["observations"]
        if work > MAX_BOUND_WORK:
            shape = ", ".join(f"{counts[k]:,} {k}" for k in _KINDS if k == kind or k in self.names)
            raise self.error(
                f"{kind}: {_shorten(text)} makes planning too slow: {shape} make the planner's bounds "
                f"{work:,} multiply-adds per step (A^2 S Z), more than the limit of {MAX_BOUND_WORK:,} "
                "(see Limits in docs/pomdp-files.md)",
                line,
            )

    def parse_start(self, kw: Token) -> None:
        if "states" not in self.names:
            raise self.error("'start' before 'states:'; declare the states first", kw.line)
        if self.start is not None:
            raise self.error("'start' given twice", kw.line)
        n = len(self.names["states"])
        mode = self.next("':', 'include' or 'exclude' after 'start'")
        if mode.text in ("include", "exclude"):
            self.expect_colon(f"start {mode.text}")
            chosen = np.zeros(n, dtype=bool)
            count = 0
            while not self.at_statement():
                chosen[self.ref("states")] = True
                count += 1
            if count == 0:
                raise self.error(f"'start {mode.text}:' lists no states", mode.line)
            if mode.text == "exclude":
                chosen = ~chosen
            if not chosen.any():
                raise self.error("'start exclude:' excludes every state", mode.line)
            self.start = chosen / chosen.sum()
        elif mode.text == ":":
            tok = self.peek()
            if tok is not None and tok.text == "uniform":
                self.pos += 1
                self.start = np.full(n, 1.0 / n)
            elif tok is not None and not tok.is_number and not self.at_statement():
                s = self.ref("states")
                if len(s) != 1:
                    raise self.error(
                        "'start: *' is not a distribution; use 'start: uniform'", tok.line
                    )
                self.start = np.zeros(n)
                self.start[s[0]] = 1.0
            else:
                vec = self.numbers(n, n, "one probability per state", "start", kw.line, probs=True)
                np.clip(vec, 0.0, None, out=vec)  # entries within PROB_TOL below zero, as in rows
                total = vec.sum()
                if abs(total - 1.0) > PROB_TOL:
                    msg = f"start probabilities sum to {float(total):.10g}, expected 1"
                    raise self.error(msg, kw.line)
                self.start = vec / total
        else:
            raise self.error(
                f"expected ':', 'include' or 'exclude' after 'start', found {mode.text!r}",
                mode.line,
            )

    def preamble(self, kw: Token) -> None:
        if kw.text == "start":
            self.parse_start(kw)
            return
        self.expect_colon(kw.text)
        if kw.text == "discount":
            if self.discount is not None:
                raise self.error("'discount' declared twice", kw.line)
            g, tok = self.number("a discount factor in (0, 1]", check=False)
            if not 0.0 < g <= 1.0:
                raise self.error(f"discount {tok.text!r} is not in (0, 1]", tok.line)
            self.discount = g
        elif kw.text == "values":
            if self.values is not None:
                raise self.error("'values' declared twice", kw.line)
            tok = self.next("'reward' or 'cost'")
            if tok.text not in ("reward", "cost"):
                raise self.error(
                    f"expected 'reward' or 'cost' after 'values:', found {tok.text!r}", tok.line
                )
            self.values = tok.text
        else:
            self.declare(kw)

    # ----------------------------------------------------------------- body
    def begin_body(self, kw: Token) -> None:
        for key in ("discount", "states", "actions", "observations"):
            missing = self.discount is None if key == "discount" else key not in self.names
            if missing:
                raise self.error(
                    f"missing '{key}:' in the preamble (it must come before the first "
                    f"'{kw.text}:' entry)",
                    kw.line,
                )
        a, s, z = (len(self.names[k]) for k in ("actions", "states", "observations"))
        self.budget = Budget(nonzero_budget(s, a, z))
        self.T = RowStore(a, s, s, self.budget)
        self.O = RowStore(a, s, z, self.budget)
        if self.start is None:
            self.start = np.full(s, 1.0 / s)

    def prob_row(self, n: int, what: str, where: str, line: int) -> np.ndarray | None:
        """A row of ``n`` probabilities, or ``None`` for the word ``uniform``."""
        tok = self.peek()
        if tok is not None and tok.text == "uniform":
            self.pos += 1
            return None
        return self.numbers(n, n, what, where, line, probs=True)

    def check_probs(self, arr: np.ndarray, count: int, where: str) -> None:
        flat = arr.ravel()
        bad = np.flatnonzero(~((flat >= -PROB_TOL) & (flat <= 1.0 + PROB_TOL)))
        if bad.size:
            i = int(bad[0])
            self.probability(float(flat[i]), self.token(self.pos - count + i), where)

    def trans(self, kw: Token, table: str) -> None:
        """``T:`` or ``O:`` (``table``), all three forms."""
        self.expect_colon(table)
        S = len(self.names["states"])
        is_t = table == "T"
        cols = "states" if is_t else "observations"
        ncol = len(self.names[cols])
        store = self.T if is_t else self.O
        what = "one probability per end state" if is_t else "one probability per observation"
        a = self.ref("actions")
        try:
            tok = self.peek()
            if tok is not None and tok.text == ":":
                self.pos += 1
                s = self.ref("states")
                tok = self.peek()
                if tok is not None and tok.text == ":":
                    self.pos += 1
                    c = self.ref(cols)
                    p, ptok = self.number(f"a probability for {table}", check=False)
                    p = self.probability(p, ptok, f"{table}: entry")
                    if len(c) == ncol:  # '*': the whole row
                        store.set_rows(a, s, "const", value=p, lines=kw.line)
                    else:
                        store.set_cells(a, s, c[0], p, kw.line)
                else:
                    row = self.prob_row(ncol, what, f"{table}: row", kw.line)
                    line = self.lines[self.pos - 1]
                    if row is None:
                        store.set_rows(a, s, "const", value=1.0 / ncol, lines=line)
                    else:
                        store.set_rows(a, s, "vec", values=row, lines=line)
                return
            tok = self.peek()
            if tok is not None and tok.text == "identity":
                if not is_t:
                    raise self.error("'identity' is only defined for T: matrices", tok.line)
                self.pos += 1
                store.set_rows(a, None, "eye", lines=kw.line)
            elif tok is not None and tok.text == "uniform":
                self.pos += 1
                store.set_rows(a, None, "const", value=1.0 / ncol, lines=kw.line)
            else:
                mat = self.numbers(
                    S * ncol, ncol, what + " in each row", f"{table}: matrix", kw.line, probs=True
                )
                first = self.pos - S * ncol
                row_lines = np.array(self.lines[first : self.pos : ncol])
                store.set_rows(a, None, "mat", values=mat.reshape(S, ncol), lines=row_lines)
        except TooMany as exc:
            raise self.error(
                f"{table}: this entry makes the T and O tables hold {exc.count:,} numbers, more than the "
                f"{self.budget.limit:,} non-zeros this file's shape leaves room for (see Limits in "
                "docs/pomdp-files.md)",
                kw.line,
            ) from None

    def reward(self, kw: Token) -> None:
        self.expect_colon("R")
        S, Z = len(self.names["states"]), len(self.names["observations"])
        a = self.ref("actions")
        self.expect_colon("R: action")
        s = self.ref("states")
        fixed = (_fixed(a, len(self.names["actions"])), _fixed(s, S))
        tok = self.peek()
        if tok is None or tok.text != ":":
            what = "one value per observation in each row"
            mat = self.numbers(S * Z, Z, what, "R: matrix", kw.line)
            self.R.append(RewardEntry((*fixed, None, None), mat.reshape(S, Z)))
            return
        self.pos += 1
        s2 = self.ref("states")
        tok = self.peek()
        if tok is None or tok.text != ":":
            row = self.numbers(Z, Z, "one value per observation", "R: row", kw.line)
            self.R.append(RewardEntry((*fixed, _fixed(s2, S), None), row))
            return
        self.pos += 1
        o = self.ref("observations")
        v, _ = self.number("a value for R")
        self.R.append(RewardEntry((*fixed, _fixed(s2, S), _fixed(o, Z)), np.asarray(v, dtype=np.float64)))

    # ------------------------------------------------------------ top level
    def parse(self, name: str) -> PomdpSpec:
        if not self.words:
            raise self.error(
                "empty file (nothing but blanks and comments): missing 'discount:' and the rest "
                "of the preamble",
                1,
            )
        body = False
        while self.peek() is not None:
            kw = self.next("a section")
            if kw.text in _PREAMBLE and (kw.text == "start" or self.peek_is_colon()):
                if body:
                    raise self.error(
                        f"{kw.text!r} after the first T:/O:/R: entry; the preamble comes first",
                        kw.line,
                    )
                self.preamble(kw)
            elif kw.text in _BODY:
                if not body:
                    self.begin_body(kw)
                    body = True
                if kw.text == "R":
                    self.reward(kw)
                else:
                    self.trans(kw, kw.text)
            else:
                raise self.error(
                    "expected a section ('discount:', 'values:', 'states:', 'actions:', "
                    f"'observations:', 'start:', 'T:', 'O:' or 'R:'), found {kw.text!r}",
                    kw.line,
                )
        if not body:
            for key in ("discount", "states", "actions", "observations"):
                missing = self.discount is None if key == "discount" else key not in self.names
                if missing:
                    raise self.error(f"missing '{key}:' in the preamble", self.last_line)
            raise self.error("no T: entries (every transition row must sum to 1)", self.last_line)
        T = self.T.resolve(lambda a, sums: self.check_rows("T", self.T, a, sums), PROB_TOL)
        O = self.O.resolve(lambda a, sums: self.check_rows("O", self.O, a, sums), PROB_TOL)  # noqa: E741
        assert self.start is not None and self.discount is not None
        immediate = expected_rewards(T, O, self.R)
        immediate.setflags(write=False)
        return PomdpSpec(
            name=name,
            states=self.names["states"],
            actions=self.names["actions"],
            observations=self.names["observations"],
            discount=float(self.discount),
            values=self.values or "reward",
            start=_frozen(self.start),
            T_sparse=T,
            O_sparse=O,
            immediate=immediate,
            reward_entries=tuple(self.R),
        )

    def check_rows(self, table: str, store: RowStore, a: int, sums: np.ndarray) -> None:
        """Fail at the first row of action ``a`` whose probabilities do not sum to 1 (within PROB_TOL)."""
        bad = np.flatnonzero(np.abs(sums - 1.0) > PROB_TOL)
        if not bad.size:
            return
        s = int(bad[0])
        label = "end state" if table == "T" else "observation"
        row = f"{table}: {self.names['actions'][a]} : {self.names['states'][s]}"
        line = store.line_of(a, s)
        if line == 0:
            raise self.error(
                f"row {row} is never given (its {label} probabilities sum to 0, expected 1)",
                self.last_line,
            )
        raise self.error(
            f"row {row} sums to {float(sums[s]):.10g}; its {label} probabilities must sum to 1",
            line,
        )


def _fixed(indices: np.ndarray, n: int) -> int | None:
    """The one index of a reference, or ``None`` for ``*`` (all ``n``)."""
    return None if len(indices) == n else int(indices[0])


def _frozen(arr: np.ndarray) -> np.ndarray:
    """``arr`` itself, made read-only (the parser's arrays are its own: no copy)."""
    out = np.asarray(arr, dtype=float)
    out.setflags(write=False)
    return out


def _shorten(text: str) -> str:
    """``text``, or its first digits and its length when it is too long to print."""
    return text if len(text) <= 30 else f"{text[:12]}... ({len(text)} digits)"


def parse_pomdp(text: str, *, path: str | os.PathLike[str] | None = None) -> PomdpSpec:
    """Parse the text of a Cassandra ``.pomdp`` file.

    Parameters
    ----------
    text : str
        The file's contents.
    path : str or path-like, optional
        Where the text came from: used in error messages and, through its stem,
        as the problem's name (default ``"pomdp"``).

    Returns
    -------
    PomdpSpec
        The arrays, names, discount and value sense, with every ``T`` and ``O``
        row checked and renormalized to sum to exactly one.

    Raises
    ------
    ParseError
        For malformed text, with the one-based line number and the path: a bad
        token (the message names it and what was expected), an unknown name, a
        row or matrix of the wrong length, a probability outside [0, 1], a row
        of probabilities that does not sum to one within ``PROB_TOL``, or a
        missing preamble line.

    Examples
    --------
    >>> spec = parse_pomdp('''
    ... discount: 0.9
    ... values: cost
    ... states: 2
    ... actions: stay
    ... observations: 1
    ... T: stay identity
    ... O: * uniform
    ... R: stay : 1 : * : * 5
    ... ''')
    >>> spec.states, spec.cost.tolist()
    (('0', '1'), [[0.0, 5.0]])
    """
    p = None if path is None else os.fspath(path)
    name = Path(p).stem if p else "pomdp"
    if not isinstance(text, str):
        got = type(text).__name__
        raise ParseError(f"expected the text of a .pomdp file (str), got {got}", path=p)
    return _Parser(text, p).parse(name)
