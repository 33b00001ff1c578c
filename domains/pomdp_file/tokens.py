"""The words of a ``.pomdp`` file, and a cursor over them whose errors name FILE:LINE.

Cassandra's format is free-form: a comment runs from ``#`` to the end of its
line, a token is a run of non-blank characters and a ``:`` is always a token
of its own (``T:a:0`` is ``T : a : 0``).  Line breaks are not significant
except in error messages, so every :class:`Token` keeps its one-based line,
and :class:`TokenCursor` reports the line of the token it stopped at (the
last line of the file at its end).

>>> [tuple(t) for t in tokenize("T:a # a comment\\n 0.5")]
[('T', 1), (':', 1), ('a', 1), ('0.5', 2)]
"""

from __future__ import annotations

import re
from typing import NamedTuple

from beliefplan.errors import ParseError

__all__ = ["Token", "tokenize", "TokenCursor"]

_NUMBER = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


class Token(NamedTuple):
    """One word of the file and the one-based line it stands on."""

    text: str
    line: int

    @property
    def is_number(self) -> bool:
        """True for a decimal number (``1``, ``-0.5``, ``.25``, ``1e-3``)."""
        return _NUMBER.match(self.text) is not None


def tokenize(text: str) -> list[Token]:
    """The tokens of ``text`` in order, comments dropped, each ``:`` a token of its own."""
    tokens = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0]
        for word in line.split():
            for piece in re.split(r"(:)", word):
                if piece:
                    tokens.append(Token(piece, lineno))
    return tokens


class TokenCursor:
    """The tokens of one text and a position among them.

    Every :class:`~beliefplan.errors.ParseError` it makes carries ``path`` and
    a line: the offending token's, or the last line of the text when the
    tokens ran out.

    Parameters
    ----------
    text : str
        The file's contents.
    path : str, optional
        Where the text came from (for error messages).
    """

    def __init__(self, text: str, path: str | None) -> None:
        self.path = path
        self.toks = tokenize(text)
        self.pos = 0
        self.last_line = self.toks[-1].line if self.toks else 1

    def error(self, message: str, line: int | None) -> ParseError:
        """A :class:`~beliefplan.errors.ParseError` at ``path:line`` (to raise)."""
        return ParseError(message, line=line, path=self.path)

    def peek(self, k: int = 0) -> Token | None:
        """The token ``k`` places ahead, or ``None`` past the end."""
        i = self.pos + k
        return self.toks[i] if i < len(self.toks) else None

    def peek_is_colon(self) -> bool:
        """True when the next token is ``:``."""
        tok = self.peek()
        return tok is not None and tok.text == ":"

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

    def number(self, what: str) -> tuple[float, Token]:
        """Consume one number, described as ``what`` if it is missing; return it and its token."""
        tok = self.next(what)
        if not tok.is_number:
            raise self.error(f"expected {what}, found {tok.text!r}", tok.line)
        return float(tok.text), tok
