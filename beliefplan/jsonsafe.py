"""JSON that every strict parser reads, with one convention for the numbers JSON cannot hold.

JSON has no infinity and no NaN (RFC 8259, section 6); Python's :mod:`json`
writes ``Infinity`` and ``NaN`` by default, which strict parsers refuse.  Every
``--json`` output of beliefplan, and every ``to_dict``, goes through
:func:`jsonable`, which writes

* ``+inf`` and ``-inf`` as the strings ``"inf"`` and ``"-inf"`` (an unbounded
  error bound, the standard error of a single episode), and
* NaN as ``null`` (a quantity that is not defined, such as a z-score with no spread),

and numpy scalars and arrays as plain numbers and lists.  :func:`dumps` then
refuses anything else that is not JSON (``allow_nan=False``).
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

__all__ = ["jsonable", "dumps", "read_json_file", "number", "nesting_depth"]


def jsonable(value: Any) -> Any:
    """``value`` as JSON-safe Python values: non-finite floats by the convention above, numpy as Python.

    Poses and other objects that JSON cannot hold are written as their ``str``.

    Examples
    --------
    >>> jsonable({"bound": float("inf"), "z": float("nan"), "p": np.float64(0.5), "xy": (1, 2)})
    {'bound': 'inf', 'z': None, 'p': 0.5, 'xy': [1, 2]}
    """
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else (None if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(value, np.ndarray):
        return [jsonable(v) for v in value.tolist()]
    if isinstance(value, (tuple, list)):
        return [jsonable(v) for v in value]
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    return str(value)


def dumps(value: Any, **options: Any) -> str:
    """``json.dumps(jsonable(value))``, refusing NaN and infinities that slipped through.

    Examples
    --------
    >>> dumps({"stderr": float("inf"), "ci95": [float("-inf"), 1.0]})
    '{"stderr": "inf", "ci95": ["-inf", 1.0]}'
    """
    return json.dumps(jsonable(value), allow_nan=False, **options)


def number(value: Any, what: str, *, null_ok: bool = True) -> float:
    """A number read back from JSON written by :func:`jsonable`: ``"inf"``/``"-inf"`` and ``null`` included.

    ``null`` is NaN (where ``null_ok``); anything else that is not a real
    number raises :class:`~beliefplan.InvalidProblem` naming ``what`` and the value.
    """
    if isinstance(value, str) and value in ("inf", "-inf"):
        return float(value)
    if value is None and null_ok:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        from .errors import InvalidProblem

        raise InvalidProblem(f"{what} must be a number or 'inf'/'-inf', got {value!r}")
    return float(value)


def nesting_depth(text: str) -> int:
    """How deeply the arrays and objects of the JSON ``text`` nest, without recursion (strings skipped).

    >>> nesting_depth('{"a": [[1], "]]]"]}')
    3
    """
    import re

    bare = re.sub(r'"(?:[^"\\]|\\.)*"', "", text).encode("utf-8", "replace")
    b = np.frombuffer(bare, dtype=np.uint8)
    step = (b == ord("[")).astype(np.int64) + (b == ord("{")) - (b == ord("]")) - (b == ord("}"))
    return int(np.cumsum(step).max(initial=0))


def read_json_file(path: Any, *, what: str, max_bytes: int) -> Any:
    """The JSON value in the file ``path`` (a plan, a rules file), read whole.

    Raises
    ------
    ParseError
        Naming the file, for a folder, a device or a pipe, a file over ``max_bytes``
        (checked from its size before reading), one that cannot be read, text that is
        not UTF-8, malformed JSON (with its line and column), or JSON nested
        more deeply than the decoder's recursion allows (with the depth).  ``what``
        names the content in the messages (``"plan"``).
    """
    import os

    from .errors import ParseError
    from .files import read_input_bytes

    p = os.fspath(path)
    if not os.path.lexists(p):
        raise ParseError(f"cannot read the {what}: no such file", path=p)
    try:
        data = read_input_bytes(p, what=what, max_bytes=max_bytes)  # a regular file: no device, no pipe
        text = data.decode("utf-8")
        try:
            return json.loads(text)
        except RecursionError:  # the C decoder recurses once per level of nesting
            raise ParseError(f"the {what} file nests its values {nesting_depth(text):,} levels deep, more "
                             f"than JSON is read here (a {what} nests a few levels)", path=p) from None
    except OSError as exc:
        raise ParseError(f"cannot read the {what}: {exc.strerror or exc}", path=p) from None
    except UnicodeDecodeError:
        raise ParseError(f"the {what} file is not UTF-8 text", path=p) from None
    except json.JSONDecodeError as exc:
        raise ParseError(f"not JSON: {exc.msg} (column {exc.colno})", line=exc.lineno, path=p) from None
