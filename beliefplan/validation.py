"""Checking the numbers a user gives a domain, in one place.

Every shipped domain validates its parameters with :func:`check_number` (and
:func:`check_params` for several at once), so that a bad value is refused
before any work starts, by an :class:`~beliefplan.errors.InvalidProblem` that
names the parameter, the value and the range it must lie in::

    corridor: gap_std must be a finite number > 0, got -1.0
    corridor: bins must be a whole number in [1, 1000], got 'many'
"""

from __future__ import annotations

import math
import numbers
import reprlib
from typing import Any

from .errors import InvalidArgument, InvalidProblem

__all__ = ["check_number", "check_params", "check_problem", "check_plan", "check_seed"]


def _range_text(gt: float | None, ge: float | None, lt: float | None, le: float | None) -> str:
    low = ("(", gt) if gt is not None else ("[", ge) if ge is not None else None
    high = (")", lt) if lt is not None else ("]", le) if le is not None else None
    if low and high:
        return f" in {low[0]}{low[1]:g}, {high[1]:g}{high[0]}"
    if low:
        return f" {'>' if low[0] == '(' else '>='} {low[1]:g}"
    if high:
        return f" {'<' if high[0] == ')' else '<='} {high[1]:g}"
    return ""


def check_number(
    name: str,
    value: Any,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    integer: bool = False,
    owner: str = "",
) -> Any:
    """Return ``value`` as a float (or an int with ``integer=True``) if it is a finite number in range.

    Parameters
    ----------
    name : str
        The parameter's name, used in the message.
    value : object
        What the user gave.  Booleans and strings are refused, also numeric
        strings: the CLI converts its arguments before they get here.
    gt, ge, lt, le : float, optional
        Bounds: greater than, at least, less than, at most.
    integer : bool
        Require a whole number (an ``int``, or a float such as ``4.0``).
    owner : str
        Prefix of the message (a domain's name).

    Raises
    ------
    InvalidProblem
        Naming the parameter, the value (shortened by :mod:`reprlib` when long)
        and the valid range.

    Examples
    --------
    >>> check_number("bins", 5, ge=1, integer=True)
    5
    >>> check_number("delta", 0.7, gt=0, lt=0.5)
    Traceback (most recent call last):
    ...
    beliefplan.errors.InvalidProblem: delta must be a finite number in (0, 0.5), got 0.7
    """
    kind = "a whole number" if integer else "a finite number"
    where = f"{owner}: " if owner else ""
    message = f"{where}{name} must be {kind}{_range_text(gt, ge, lt, le)}, got {reprlib.repr(value)}"
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidProblem(message)
    try:
        x = float(value)
    except OverflowError:  # an int beyond the floats: outside every range a parameter has
        raise InvalidProblem(message.rsplit(", got ", 1)[0] + ", got a number beyond 1e308") from None
    if not math.isfinite(x) or (integer and x != math.floor(x)):
        raise InvalidProblem(message)
    if (gt is not None and not x > gt) or (ge is not None and not x >= ge):
        raise InvalidProblem(message)
    if (lt is not None and not x < lt) or (le is not None and not x <= le):
        raise InvalidProblem(message)
    return int(x) if integer else x


def check_params(owner: str, values: dict[str, Any], **bounds: Any) -> dict[str, Any]:
    """:func:`check_number` over several parameters sharing one set of bounds.

    Returns the converted values in a new dict.

    Examples
    --------
    >>> check_params("corridor", {"side": 6, "spacing": 0.5}, gt=0)
    {'side': 6.0, 'spacing': 0.5}
    """
    return {k: check_number(k, v, owner=owner, **bounds) for k, v in values.items()}


def _kind(value: Any) -> str:
    """``value`` in a message: a short repr for strings and numbers, else its kind."""
    if value is None or isinstance(value, (str, bytes, bool, int, float)):
        return reprlib.repr(value)
    return f"a {type(value).__name__}"


def check_problem(value: Any, function: str, argument: str = "problem") -> Any:
    """``value`` if it is a :class:`~beliefplan.Problem` (or has its belief and actions).

    Raises
    ------
    InvalidArgument
        Naming ``function``, the ``argument`` and what was given: a domain
        name (build it with :func:`beliefplan.make`), a plan (arguments
        swapped?), anything else.
    """
    from .interfaces import Problem

    if isinstance(value, Problem) or (hasattr(value, "initial_belief") and hasattr(value, "actions")):
        return value
    hint = ""
    if isinstance(value, str):
        hint = f" (a domain name? build the problem with beliefplan.make({value!r}))"
    elif hasattr(value, "root"):
        hint = f" (a plan: the arguments are {function}(problem, plan))"
    raise InvalidArgument(f"{function}: {argument} must be a Problem (beliefplan.make(...)), "
                          f"got {_kind(value)}{hint}")


def check_plan(value: Any, function: str, argument: str = "plan") -> Any:
    """``value`` if it is a plan (a :class:`~beliefplan.Plan`, a policy graph: it has a plan ``root``).

    Raises
    ------
    InvalidArgument
        Naming ``function``, the ``argument`` and what was given (a plan's
        JSON: read it with :func:`beliefplan.load_plan`; a problem: the
        arguments swapped?).
    """
    from .plans.nodes import DecisionNode, LeafNode

    if isinstance(getattr(value, "root", None), (DecisionNode, LeafNode)):
        return value
    hint = ""
    if isinstance(value, (str, dict)) or hasattr(value, "__fspath__"):
        hint = " (a plan's file or JSON? read it with beliefplan.load_plan(path))"
    elif hasattr(value, "initial_belief"):
        hint = f" (a problem: the arguments are {function}(problem, plan))"
    raise InvalidArgument(f"{function}: {argument} must be a Plan (beliefplan.plan(...) or "
                          f"beliefplan.load_plan(...)), got {_kind(value)}{hint}")


def check_seed(value: Any, function: str) -> Any:
    """``value`` if numpy can seed a generator from it: None, a whole number >= 0 (or a
    sequence of them), a ``SeedSequence`` or a ``Generator``.

    Raises
    ------
    InvalidArgument
        Naming ``function`` and the seed.
    """
    import numpy as np

    if value is None or isinstance(value, (np.random.Generator, np.random.SeedSequence)):
        return value
    def whole(v: Any) -> bool:
        return bool(isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 0)

    if whole(value) or (isinstance(value, (list, tuple)) and value and all(whole(v) for v in value)):
        return value
    raise InvalidArgument(f"{function}: seed must be None, a whole number >= 0 (or a list of them), "
                          f"a numpy SeedSequence or Generator, got {_kind(value)}")
