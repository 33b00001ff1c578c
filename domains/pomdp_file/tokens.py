"""The words of a ``.pomdp`` file, and a cursor over them whose errors name FILE:LINE.

Cassandra's format is free-form: a comment runs from ``#`` to the end of its
line, a token is a run of non-blank characters and a ``:`` is always a token
of its own (``T:a:0`` is ``T : a : 0``).  Line breaks are not significant
except in error messages, so every :class:`Token` keeps its one-based line,
and :class:`TokenCursor` reports the line of the token it stopped at (the
last line of the file at its end).  Only ``\\n`` ends a line, as editors
count them (a form feed or a Unicode line separator is a blank);
:func:`~domains.pomdp_file.read_pomdp` turns ``\\r\\n`` and ``\\r`` into ``\\n``.
Numbers beyond :data:`~.limits.MAX_ABS_VALUE` (``1e400`` is infinite) fail
at their token.

>>> [tuple(t) for t in tokenize("T:a # a comment\\n 0.5")]
[('T', 1), (':', 1), ('a', 1), ('0.5', 2)]
"""

from __future__ import annotations

import re
from typing import NamedTuple

from beliefplan.errors import ParseError

from .limits import MAX_ABS_VALUE

__all__ = ["Token", "tokenize", "TokenCursor", "is_number", "NUMBER_PATTERN"]

#: A decimal number, as a regular expression (no ``nan``, ``inf``, ``_`` or non-ASCII digits).
NUMBER_PATTERN = r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?"
_NUMBER = re.compile(rf"{NUMBER_PATTERN}\Z")
_WORD = re.compile(r"[^\s:]+|:")
_LIMIT = f"{MAX_ABS_VALUE:g}".replace("e+", "e")


class Token(NamedTuple):
    """One word of the file and the one-based line it stands on."""

    text: str
    line: int

    @property
    def is_number(self) -> bool:
        """True for a decimal number (``1``, ``-0.5``, ``.25``, ``1e-3``)."""
        return is_number(self.text)


def is_number(word: str) -> bool:
    """True for a decimal number (``1``, ``-0.5``, ``.25``, ``1e-3``; not ``nan``, ``inf`` or ``1_0``)."""
    return _NUMBER.match(word) is not None


def _words(text: str) -> tuple[list[str], list[int]]:
    """The words of ``text`` and, in a list of the same length, their lines (``\\n`` ends a line)."""
    words: list[str] = []
    lines: list[int] = []
    for lineno, raw in enumerate(text.split("\n"), start=1):
        if "#" in raw:
            raw = raw[: raw.index("#")]
        got = _WORD.findall(raw) if ":" in raw else raw.split()
        if got:
            words += got
            lines += [lineno] * len(got)  # one int object for the line's words
    return words, lines


def tokenize(text: str) -> list[Token]:
    """The tokens of ``text`` in order, comments dropped, each ``:`` a token of its own."""
    return [Token(w, ln) for w, ln in zip(*_words(text), strict=True)]


class TokenCursor:
    """The tokens of one text and a position among them.

    Every :class:`~beliefplan.errors.ParseError` it makes carries ``path`` and
    a line: the offending token's, or the last line of the text when the
    tokens ran out.  The words and their lines are held in two lists
    (``words``, ``lines``), which costs a third of a list of :class:`Token`.

    Parameters
    ----------
    text : str
        The file's contents.
    path : str, optional
        Where the text came from (for error messages).
    """

    def __init__(self, text: str, path: str | None) -> None:
        self.path = path
        self.words, self.lines = _words(text)
        self.pos = 0
        self.last_line = self.lines[-1] if self.lines else 1

    def error(self, message: str, line: int | None) -> ParseError:
        """A :class:`~beliefplan.errors.ParseError` at ``path:line`` (to raise)."""
        return ParseError(message, line=line, path=self.path)

    def token(self, i: int) -> Token:
        """The ``i``-th token of the text."""
        return Token(self.words[i], self.lines[i])

    def peek(self, k: int = 0) -> Token | None:
        """The token ``k`` places ahead, or ``None`` past the end."""
        i = self.pos + k
        return Token(self.words[i], self.lines[i]) if i < len(self.words) else None

    def peek_is_colon(self) -> bool:
        """True when the next token is ``:``."""
        i = self.pos
        return i < len(self.words) and self.words[i] == ":"

    def next(self, expected: str) -> Token:
        """Consume the next token; at the end, fail saying what was ``expected``."""
        tok = self.peek()
        if tok is None:
            raise self.error(f"unexpected end of file, expected {expected}", self.last_line)
        self.pos += 1
        return tok

    def expect_colon(self, after: str) -> None:
        """Consume a ``:`` that must follow ``after``."""
        tok = self.next(f"':' after {after!r}")
        if tok.text != ":":
            raise self.error(f"expected ':' after {after!r}, found {tok.text!r}", tok.line)

    def check_value(self, value: float, tok: Token, what: str) -> float:
        """``value`` (the number of ``tok``), or a FILE:LINE error if it is beyond ``MAX_ABS_VALUE``."""
        if not abs(value) <= MAX_ABS_VALUE:  # also NaN and infinity
            raise self.error(
                f"{what}: {tok.text!r} is out of range (at most {_LIMIT} in magnitude)", tok.line
            )
        return value

    def number(self, what: str, *, check: bool = True) -> tuple[float, Token]:
        """Consume one number, described as ``what`` if it is missing; return it and its token.

        With ``check``, a number beyond ``MAX_ABS_VALUE`` fails at its token
        (without, the caller checks it, e.g. as a probability).
        """
        tok = self.next(what)
        if not tok.is_number:
            raise self.error(f"expected {what}, found {tok.text!r}", tok.line)
        value = float(tok.text)
        return (self.check_value(value, tok, what) if check else value), tok
