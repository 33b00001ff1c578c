"""The situations of a sweep, as the rules see them: its planned rows, their patterns and parameters.

A sweep (:mod:`beliefplan.sweeps.run`) writes one row per situation; the rows
that were planned (:func:`ok_rows`) carry the pattern of their optimal plan
(:func:`~beliefplan.sweeps.patterns.pattern`).  :func:`pattern_counts` lists
the patterns with an example each, :func:`split_parameters` finds the numeric
parameters that vary (the inputs of a rule) and those held fixed, and
:func:`read_sweep` reads a sweep's folder.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...errors import InvalidProblem, ParseError
from ...jsonsafe import jsonable

__all__ = ["PatternCount", "ok_rows", "pattern_counts", "read_sweep", "split_parameters",
           "situation_problem", "is_number"]

def ok_rows(rows: Iterable[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    """The rows of situations that were planned (``status == "ok"`` with a pattern and a plan)."""
    return [r for r in rows if r.get("status") == "ok" and r.get("pattern") is not None
            and r.get("plan") is not None]


@dataclass(frozen=True)
class PatternCount:
    """One pattern of a sweep: how many situations have it, and the first of them.

    Attributes
    ----------
    pattern : str
    count : int
        Situations (ok rows) whose optimal plan has this pattern.
    share : float
        ``count`` over all ok rows.
    example_id : str
        The id of the first such row.
    example_params : dict
        Its parameters.
    """

    pattern: str
    count: int
    share: float
    example_id: str
    example_params: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        return jsonable({"pattern": self.pattern, "count": self.count, "share": self.share,
                         "example": {"id": self.example_id, "params": self.example_params}})


def pattern_counts(rows: Iterable[Mapping[str, Any]]) -> list[PatternCount]:
    """The patterns of the ok rows, most frequent first (ties by pattern), each with an example.

    Examples
    --------
    >>> rows = [{"id": "a", "params": {"x": 1}, "status": "ok", "pattern": "pass", "plan": {}},
    ...         {"id": "b", "params": {"x": 2}, "status": "ok", "pattern": "detour", "plan": {}},
    ...         {"id": "c", "params": {"x": 3}, "status": "ok", "pattern": "pass", "plan": {}},
    ...         {"id": "d", "params": {"x": 4}, "status": "error", "pattern": None, "plan": None}]
    >>> [(p.pattern, p.count, p.example_id) for p in pattern_counts(rows)]
    [('pass', 2, 'a'), ('detour', 1, 'b')]
    """
    good = ok_rows(rows)
    counts: dict[str, int] = {}
    first: dict[str, Mapping[str, Any]] = {}
    for r in good:
        counts[r["pattern"]] = counts.get(r["pattern"], 0) + 1
        first.setdefault(r["pattern"], r)
    total = len(good)
    return [PatternCount(p, n, n / total, str(first[p]["id"]), dict(first[p]["params"]))
            for p, n in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))]


def is_number(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and math.isfinite(float(v))


def split_parameters(rows: Sequence[Mapping[str, Any]]) -> tuple[list[str], dict[str, Any]]:
    """The parameters that vary (all numbers: the tree's features) and those fixed across the rows.

    Raises
    ------
    InvalidProblem
        For a parameter that varies and is not a number in every row, or
        one that only some rows have.
    """
    names: list[str] = []
    for r in rows:
        for k in r["params"]:
            if k not in names:
                names.append(k)
    features: list[str] = []
    fixed: dict[str, Any] = {}
    for k in names:
        missing = [r["id"] for r in rows if k not in r["params"]]
        if missing:
            raise InvalidProblem(f"parameter {k!r} is missing from {len(missing)} of the {len(rows)} "
                                 f"planned situations (first: {missing[0]!r}); every situation needs it")
        values = [r["params"][k] for r in rows]
        if all(v == values[0] and type(v) is type(values[0]) for v in values):
            fixed[k] = values[0]
        elif all(is_number(v) for v in values):
            features.append(k)
        else:
            odd = next(v for v in values if not is_number(v))
            raise InvalidProblem(f"parameter {k!r} varies and is not a number in every situation "
                                 f"(e.g. {odd!r}); rules are fitted to numeric parameters only")
    return sorted(features), fixed



def read_sweep(path: str | os.PathLike[str]) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The rows and the metadata (``sweep.json``) of a sweep folder, or of a rows file inside one.

    Raises
    ------
    ParseError
        For a missing or malformed ``sweep.json`` or rows (naming the file).
    """
    from ...files import read_input_bytes
    from ..store import SPEC_FILE, read_rows

    if not isinstance(path, (str, os.PathLike)):
        raise InvalidProblem(f"read_sweep: path must be a sweep's folder or rows file, got {path!r:.60}")
    p = os.fspath(path)
    if not os.path.exists(p):
        raise ParseError("no such sweep folder or rows file", path=p)
    folder = p if os.path.isdir(p) else os.path.dirname(os.path.abspath(p))
    spec = os.path.join(folder, SPEC_FILE)
    if not os.path.lexists(spec):
        raise ParseError(f"no {SPEC_FILE} beside the rows: not a sweep's folder", path=folder)
    try:
        meta = json.loads(read_input_bytes(spec, what="sweep description", max_bytes=1 << 24).decode("utf-8"))
    except ParseError:
        raise
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ParseError(f"cannot read the sweep's metadata: {exc}", path=spec) from None
    if not isinstance(meta, dict) or not isinstance(meta.get("domain"), str):
        raise ParseError("the sweep's metadata names no domain", path=spec)
    try:
        rows = read_rows(p)
    except FileNotFoundError as exc:
        raise ParseError(str(exc), path=p) from None
    return rows, meta


def situation_problem(domain: str, params: Mapping[str, Any], scenario: str | None) -> Any:
    """The problem of one situation: the domain made with its parameters (and the sweep's scenario)."""
    from ...registry import make

    kwargs = dict(params)
    if scenario is not None:
        kwargs["scenario"] = scenario
    return make(domain, **kwargs)
