"""Progress lines on stderr for long work, silenced where stdout must be machine-read.

Building some problems takes long (calibrating the two-box sensor on the real
matcher, matching large stereo pairs).  Code that does such work reports with
:func:`report`, one line at a time on stderr; the command line turns the lines
off with :func:`quiet` for ``--json``, so that a program reading the output sees
nothing but the JSON and a failure's one error line.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["report", "quiet", "is_quiet"]

_QUIET = [False]


def is_quiet() -> bool:
    """Whether progress lines are switched off (inside :func:`quiet`)."""
    return _QUIET[-1]


def report(message: str) -> None:
    """Print ``message`` as one line on stderr, unless progress is switched off."""
    if not is_quiet():
        print(message, file=sys.stderr, flush=True)


@contextmanager
def quiet(on: bool = True) -> Iterator[None]:
    """Switch progress lines off (``on=True``) or leave them as they are, for the ``with`` block.

    Examples
    --------
    >>> with quiet():
    ...     report("not shown")
    >>> is_quiet()
    False
    """
    _QUIET.append(bool(on) or _QUIET[-1])
    try:
        yield
    finally:
        _QUIET.pop()
