"""Reader for Cassandra's ``.pomdp`` file format, registered as the domain ``pomdp-file``.

A ``.pomdp`` file describes a finite POMDP: states, actions, observations,
the transition, observation and reward arrays, a discount and a start
belief.  :func:`read_pomdp` turns one into a :class:`~beliefplan.DiscretePOMDP`
named after the file's stem; :func:`parse_pomdp` gives the raw arrays as a
:class:`PomdpSpec`; a malformed file raises
:class:`~beliefplan.errors.ParseError` with its ``FILE:LINE``.

The modules, one concept each, from the bottom up:

* :mod:`.spec` -- :class:`PomdpSpec`, the file's arrays, the expected
  immediate reward and cost, and the :class:`~beliefplan.DiscretePOMDP` they make;
* :mod:`.tokens` -- the file's words with their lines, and a cursor over them
  whose errors name ``FILE:LINE``;
* :mod:`.parser` -- the grammar of the format (preamble, ``T:``/``O:``/``R:``
  entries, row checks): :func:`parse_pomdp`.

This package reads files: :func:`read_pomdp`, :func:`data_path` and the
registered factory :func:`make_pomdp_file`.

>>> read_pomdp(data_path("tiger.95.pomdp")).name
'tiger.95'
"""

from __future__ import annotations

import os
from pathlib import Path

from beliefplan.errors import InvalidProblem, ParseError
from beliefplan.pomdp import DiscretePOMDP

from .parser import PROB_TOL, parse_pomdp
from .spec import PomdpSpec

__all__ = ["PomdpSpec", "parse_pomdp", "read_pomdp", "make_pomdp_file", "data_path", "PROB_TOL"]


def read_pomdp(path: str | os.PathLike[str]) -> DiscretePOMDP:
    """Read a ``.pomdp`` file as a :class:`~beliefplan.DiscretePOMDP` named after its stem.

    Raises
    ------
    ParseError
        If the file cannot be read or is malformed (see :func:`parse_pomdp`).
    """
    p = os.fspath(path)
    try:
        text = Path(p).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ParseError("no such .pomdp file", path=p) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ParseError(f"cannot read .pomdp file: {exc}", path=p) from None
    return parse_pomdp(text, path=p).to_pomdp()


def make_pomdp_file(*, path: str) -> DiscretePOMDP:
    """A finite POMDP read from a Cassandra .pomdp file (parameter: path)."""
    if not isinstance(path, (str, os.PathLike)):
        raise InvalidProblem(f"path must be a file name, got {path!r}")
    return read_pomdp(path)


def data_path(name: str) -> Path:
    """Path of a ``.pomdp`` file shipped in ``domains/data`` (e.g. ``"tiger.95.pomdp"``)."""
    return Path(__file__).parent.parent / "data" / name
