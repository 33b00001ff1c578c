"""Readers for Cassandra's ``.pomdp`` and APPL's ``.pomdpx`` formats, registered as the domain ``pomdp-file``.

A ``.pomdp`` file describes a finite POMDP: states, actions, observations,
the transition, observation and reward arrays, a discount and a start
belief.  :func:`read_pomdp` turns one into a :class:`~beliefplan.DiscretePOMDP`
named after the file's stem; :func:`parse_pomdp` gives the raw arrays as a
:class:`PomdpSpec`; a malformed file raises
:class:`~beliefplan.errors.ParseError` with its ``FILE:LINE``.

The modules, one concept each, from the bottom up:

* :mod:`.limits` -- the sizes a file may ask for, checked before anything
  is allocated (:func:`~.limits.memory_needed`);
* :mod:`.spec` -- :class:`PomdpSpec`, the file's arrays, the expected
  immediate reward and cost, and the :class:`~beliefplan.DiscretePOMDP` they make;
* :mod:`.tokens` -- the file's words with their lines, and a cursor over them
  whose errors name ``FILE:LINE``;
* :mod:`.rows`, :mod:`.rewards` -- the ``T:``/``O:`` entries kept as written and
  the sparse rows they make; the ``R:`` entries and the expected reward;
* :mod:`.parser` -- the grammar of the format (preamble, ``T:``/``O:``/``R:``
  entries, row checks): :func:`parse_pomdp`;
* :mod:`.xmltree`, :mod:`.pomdpx` -- a safe XML tree with line numbers, and
  APPL's factored ``.pomdpx`` format flattened to the same kind of model:
  :func:`parse_pomdpx`, :func:`read_pomdpx`.

This package reads files: :func:`read_pomdp`, :func:`read_pomdpx`,
:func:`read_model` (either, by the suffix), :func:`data_path` and the
registered factory :func:`make_pomdp_file`.

>>> read_pomdp(data_path("tiger.95.pomdp")).name
'tiger.95'
"""

from __future__ import annotations

import os
from pathlib import Path

from beliefplan.errors import InvalidProblem, ParseError
from beliefplan.plugins import check_input_file
from beliefplan.pomdp import DiscretePOMDP

from .limits import (
    MAX_ABS_VALUE,
    MAX_ACTIONS,
    MAX_BOUND_WORK,
    MAX_FILE_BYTES,
    MAX_MEMORY,
    MAX_NONZEROS,
    MAX_OBSERVATIONS,
    MAX_STATES,
    format_bytes,
    memory_needed,
    nonzero_budget,
)
from .parser import PROB_TOL, parse_pomdp
from .pomdpx import FlatPomdpx, PomdpxSpec, parse_pomdpx, read_pomdpx
from .spec import PomdpSpec

__all__ = ["PomdpSpec", "parse_pomdp", "read_pomdp", "make_pomdp_file", "data_path", "PROB_TOL",
           "PomdpxSpec", "FlatPomdpx", "parse_pomdpx", "read_pomdpx", "read_model",
           "MAX_FILE_BYTES", "MAX_STATES", "MAX_ACTIONS", "MAX_OBSERVATIONS", "MAX_MEMORY",
           "MAX_NONZEROS", "MAX_ABS_VALUE", "MAX_BOUND_WORK", "memory_needed", "nonzero_budget"]


def read_pomdp(path: str | os.PathLike[str]) -> DiscretePOMDP:
    """Read a ``.pomdp`` file as a :class:`~beliefplan.DiscretePOMDP` named after its stem.

    Raises
    ------
    ParseError
        If the file is missing, a folder, unreadable, larger than
        :data:`~.limits.MAX_FILE_BYTES`, not UTF-8 text (the message gives the
        line and the byte offset), or malformed (see :func:`parse_pomdp`).
    """
    p = os.fspath(path)
    return parse_pomdp(_read_text(p), path=p).to_pomdp()


def _read_text(path: str) -> str:
    """The text of the file at ``path`` (UTF-8, an optional BOM, any line ends), or a ParseError."""
    check_input_file(path, what=".pomdp", max_bytes=None)  # a regular file: not a device, not a pipe
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)  # at most this much, even from a device
    except FileNotFoundError:
        raise ParseError("no such .pomdp file", path=path) from None
    except IsADirectoryError:
        raise ParseError("is a folder, not a .pomdp file", path=path) from None
    except OSError as exc:
        reason = exc.strerror or "unknown reason"
        raise ParseError(f"cannot read the .pomdp file: {reason}", path=path) from None
    if len(data) > MAX_FILE_BYTES:
        raise ParseError(
            f"the file is larger than the limit of {format_bytes(MAX_FILE_BYTES)} "
            "(see Limits in docs/pomdp-files.md)",
            path=path,
        )
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        start = exc.start + (3 if data.startswith(b"\xef\xbb\xbf") else 0)
        line = data.count(b"\n", 0, start) + 1
        raise ParseError(
            f"not UTF-8 text: byte 0x{data[start]:02x} at offset {start} cannot be decoded",
            line=line,
            path=path,
        ) from None
    return text.replace("\r\n", "\n").replace("\r", "\n")


def read_model(path: str | os.PathLike[str]) -> DiscretePOMDP:
    """Read a ``.pomdp`` or ``.pomdpx`` file (by its suffix, any case) as a DiscretePOMDP.

    >>> read_model(data_path("tiger.95.pomdpx")).n_states
    2
    """
    p = os.fspath(path)
    if p.casefold().endswith(".pomdpx"):
        return read_pomdpx(p)
    return read_pomdp(p)


def make_pomdp_file(*, path: str) -> DiscretePOMDP:
    """A finite POMDP read from a Cassandra .pomdp file or an APPL .pomdpx file (parameter: path)."""
    if not isinstance(path, (str, os.PathLike)):
        raise InvalidProblem(f"path must be a file name, got {path!r}")
    return read_model(path)


def data_path(name: str) -> Path:
    """Path of a ``.pomdp`` file shipped in ``domains/data`` (e.g. ``"tiger.95.pomdp"``)."""
    return Path(__file__).parent.parent / "data" / name
