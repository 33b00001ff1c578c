"""The plain DP's own reader of Tony Cassandra's ``.pomdp`` files.

Written from the definition of the file format and sharing no code with
beliefplan or ``domains/pomdp_file/``, so that :mod:`benchmarks.plain_dp`
cross-checks the library's reader as well as its planner.  What it understands
(enough for the classic collection):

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
from pathlib import Path

import numpy as np

from benchmarks.plain_dp import PlainPOMDP

__all__ = ["parse", "read"]

_KEYWORDS = ("discount", "values", "states", "actions", "observations", "start", "T", "O", "R")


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
