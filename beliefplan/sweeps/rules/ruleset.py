"""A fitted planning rule, :class:`Rules`: its tree, its kept plans, and its file.

A rule maps a situation's parameters to a pattern (:meth:`Rules.predict`, by
the tree of :mod:`.tree`) and to a plan: the plan of the kept training
situation of that pattern nearest in normalized parameter space
(:meth:`Rules.plan_for`).  :meth:`Rules.save` and :meth:`Rules.load` write and
read it as strict JSON.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...errors import BeliefPlanError, InvalidProblem, ParseError
from ...jsonsafe import dumps, jsonable, read_json_file
from ...plans.io import plan_from_dict
from ...plans.plan import Plan
from .situations import is_number
from .summary import RegretSummary
from .tree import check_tree, walk, walk_array

__all__ = ["Rules", "FORMAT", "VERSION"]

#: The ``format`` field of a rules file, and its version.
FORMAT = "beliefplan-rules"
VERSION = 1
_MAX_RULES_BYTES = 256 * 2**20

def _need(ok: bool, name: str, expected: str, value: Any = None) -> None:
    if not ok:
        raise InvalidProblem(f"rules file: field {name!r} must be {expected}, got {value!r:.60}")


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0


def _optional_number(v: Any) -> bool:
    return v is None or is_number(v)


def _field(d: Mapping[str, Any], name: str, kind: type | tuple[type, ...], expected: str,
           prefix: str = "") -> Any:
    if name not in d:
        raise InvalidProblem(f"rules file: no field {prefix + name!r} ({expected})")
    _need(isinstance(d[name], kind) and not isinstance(d[name], bool), prefix + name, expected, d[name])
    return d[name]


def _check_fields(d: Mapping[str, Any]) -> None:
    """Refuse a rules file whose fields are missing or of the wrong type, naming the first such field."""
    _field(d, "domain", str, "a domain name")
    _need(d.get("scenario") is None or isinstance(d.get("scenario"), str), "scenario", "a path or null",
          d.get("scenario"))
    _need(d.get("horizon") is None or _is_int(d.get("horizon")), "horizon", "a whole number >= 0 or null",
          d.get("horizon"))
    params = _field(d, "parameters", list, "a list of parameter names")
    for i, k in enumerate(params):
        _need(isinstance(k, str), f"parameters[{i}]", "a parameter name", k)
    _need(d.get("fixed") is None or isinstance(d.get("fixed"), Mapping), "fixed", "an object", d.get("fixed"))
    ranges = _field(d, "ranges", Mapping, "an object of [low, high] per parameter")
    for k in params:
        r = ranges.get(k)
        _need(isinstance(r, list) and len(r) == 2 and all(is_number(v) for v in r) and r[0] <= r[1],
              f"ranges.{k}", "a list [low, high] of finite numbers", r)
    _field(d, "tree", list, "a list of tree nodes")
    _field(d, "rules_text", str, "the rules as text")
    for i, p in enumerate(_field(d, "patterns", list, "a list of patterns")):
        at = f"patterns[{i}]"
        _need(isinstance(p, Mapping), at, "an object", p)
        _field(p, "pattern", str, "a pattern", at + ".")
        _need(_is_int(p.get("count")), at + ".count", "a whole number >= 0", p.get("count"))
        _need(is_number(p.get("share")), at + ".share", "a number", p.get("share"))
        ex = _field(p, "example", Mapping, "an object with id and params", at + ".")
        _field(ex, "id", str, "a situation id", at + ".example.")
        _field(ex, "params", Mapping, "an object of parameters", at + ".example.")
    for i, s in enumerate(_field(d, "situations", list, "a list of training situations")):
        _need(isinstance(s, Mapping), f"situations[{i}]", "an object", s)
        _field(s, "id", str, "a situation id", f"situations[{i}].")
        _need(_optional_number(s.get("expected_cost")), f"situations[{i}].expected_cost", "a number or null",
              s.get("expected_cost"))
    acc = _field(d, "accuracy", Mapping, "an object")
    for k in ("train", "test"):
        _need(_optional_number(acc.get(k)), f"accuracy.{k}", "a number or null", acc.get(k))
    for k in ("n_train", "n_test"):
        _need(acc.get(k) is None or _is_int(acc.get(k)), f"accuracy.{k}", "a whole number", acc.get(k))
    regret = _field(d, "regret", Mapping, "an object")
    for k in ("situations", "evaluated", "failed"):
        _need(_is_int(regret.get(k)), f"regret.{k}", "a whole number >= 0", regret.get(k))
    _need(regret.get("unoffered", 0) is None or _is_int(regret.get("unoffered", 0)), "regret.unoffered",
          "a whole number >= 0", regret.get("unoffered"))
    for k in ("mean", "max", "min", "share_positive"):
        _need(_optional_number(regret.get(k)), f"regret.{k}", "a number or null", regret.get(k))
    rows = regret.get("rows", [])
    _need(isinstance(rows, list), "regret.rows", "a list", rows)
    for i, r in enumerate(rows):
        at = f"regret.rows[{i}]"
        _need(isinstance(r, Mapping), at, "an object", r)
        for k in ("id", "example"):
            _field(r, k, str, "a situation id", at + ".")
        _field(r, "params", Mapping, "an object", at + ".")
        for k in ("pattern", "predicted"):
            _field(r, k, str, "a pattern", at + ".")
        _need(r.get("error") is None or isinstance(r.get("error"), str), at + ".error", "a string or null",
              r.get("error"))
    for name in ("timing", "options"):
        _need(d.get(name) is None or isinstance(d.get(name), Mapping), name, "an object", d.get(name))
    for k, v in (d.get("timing") or {}).items():
        _need(is_number(v), f"timing.{k}", "a number", v)


@dataclass(frozen=True, eq=False)
class Rules:
    """A fitted planning rule (:func:`fit_rules`), as saved to and read from a rules file.

    Attributes
    ----------
    domain, scenario, horizon
        The sweep's (``scenario`` may be ``None``).
    parameters : tuple of str
        The numeric parameters that vary across the sweep: the tree's inputs.
    fixed : dict
        The parameters every situation of the sweep shares.
    ranges : dict
        Per parameter the ``(low, high)`` of the training situations (for the
        normalized distance of :meth:`plan_for`).
    tree : tuple of dict
        The tree's nodes (node 0 the root): ``{"feature", "threshold", "left",
        "right", "samples"}`` (``x[feature] <= threshold`` goes left) or
        ``{"leaf": pattern, "samples", "counts"}``.
    rules_text : str
        scikit-learn's ``export_text`` of the tree.
    patterns : tuple of dict
        Per pattern of the sweep: ``pattern``, ``count``, ``share``,
        ``example`` (id and params of a row), ``train`` (training situations)
        and ``example_situation`` (index into ``situations`` of a training
        situation with the pattern, or ``None``).
    situations : tuple of dict
        Training situations kept (all, or :data:`~beliefplan.sweeps.rules.fit.KEEP_PER_PATTERN` per pattern):
        ``id``, ``params``, ``pattern``, ``expected_cost`` and ``plan``
        (:meth:`Plan.to_dict` of its compressed plan).
    accuracy : dict
        ``train`` and ``test`` (held-out; ``None`` without held-out situations)
        accuracy, and their sizes ``n_train``, ``n_test``.
    regret : RegretSummary
        Over the held-out situations.
    timing : dict
        Seconds of a rule lookup and of planning, over the same situations.
    options : dict
        ``max_depth``, ``test_fraction``, ``seed``; and ``skipped`` rows (not ok).
    """

    domain: str
    scenario: str | None
    horizon: int | None
    parameters: tuple[str, ...]
    fixed: dict[str, Any]
    ranges: dict[str, tuple[float, float]]
    tree: tuple[dict[str, Any], ...]
    rules_text: str
    patterns: tuple[dict[str, Any], ...]
    situations: tuple[dict[str, Any], ...]
    accuracy: dict[str, Any]
    regret: RegretSummary
    timing: dict[str, Any] = field(default_factory=dict)
    options: dict[str, Any] = field(default_factory=dict)

    # -------------------------------------------------------------- lookups
    def check_params(self, params: Mapping[str, Any]) -> dict[str, float]:
        """The tree's inputs from ``params``, refusing missing, unknown or non-numeric ones.

        A parameter the sweep held fixed may be given with its fixed value only.

        Raises
        ------
        InvalidProblem
            Naming the first offending parameter and the expected ones.
        """
        unknown = [k for k in params if k not in self.parameters and k not in self.fixed]
        if unknown:
            raise InvalidProblem(f"the rules know no parameter {unknown[0]!r}; they take "
                                 f"{', '.join(self.parameters) or '(none)'}")
        for k, v in params.items():
            if k in self.fixed and not (v == self.fixed[k]):
                raise InvalidProblem(f"parameter {k!r} was fixed at {self.fixed[k]!r} in the sweep, "
                                     f"got {v!r}; the rules know nothing about other values")
        missing = [k for k in self.parameters if k not in params]
        if missing:
            raise InvalidProblem(f"missing parameter {missing[0]!r}; the rules need "
                                 f"{', '.join(self.parameters)}")
        out = {}
        for k in self.parameters:
            v = params[k]
            if not is_number(v):
                raise InvalidProblem(f"parameter {k!r} must be a finite number, got {v!r}")
            out[k] = float(v)
        return out

    def predict(self, params: Mapping[str, Any]) -> str:
        """The pattern the rule gives the situation ``params``."""
        return walk(self.tree, self.check_params(params))

    def predict_many(self, X: np.ndarray) -> np.ndarray:
        """Patterns for the rows of ``X`` (columns in the order of :attr:`parameters`)."""
        return walk_array(self.tree, self.parameters, np.atleast_2d(np.asarray(X, dtype=float)))

    def _scaled(self, x: Mapping[str, float]) -> np.ndarray:
        out = []
        for k in self.parameters:
            lo, hi = self.ranges[k]
            out.append((x[k] - lo) / (hi - lo) if hi > lo else 0.0)
        return np.asarray(out, dtype=float)

    def nearest(self, params: Mapping[str, Any], pattern: str | None = None) -> dict[str, Any]:
        """The kept training situation of ``pattern`` (default: the predicted one) nearest to ``params``.

        Distance is Euclidean over the parameters scaled to ``[0, 1]`` by
        their training ranges; ties go to the earlier situation.

        Raises
        ------
        InvalidProblem
            For bad params, or a pattern with no training situation.
        """
        x = self.check_params(params)
        p = walk(self.tree, x) if pattern is None else pattern
        here = self._scaled(x)
        best, best_d = None, math.inf
        for s in self.situations:
            if s["pattern"] != p:
                continue
            d = float(np.sum((self._scaled({k: float(s["params"][k]) for k in self.parameters}) - here) ** 2))
            if d < best_d:
                best, best_d = s, d
        if best is None:
            raise InvalidProblem(f"the rules keep no training situation of pattern {p!r}")
        return best

    def plan_for(self, params: Mapping[str, Any]) -> Plan:
        """The plan the rule gives ``params``: that of the nearest training situation of its pattern."""
        return plan_from_dict(self.nearest(params)["plan"])

    def inside(self, params: Mapping[str, Any]) -> list[str]:
        """The parameters of ``params`` outside the training ranges (the rule extrapolates there)."""
        x = self.check_params(params)
        return [k for k in self.parameters if not self.ranges[k][0] <= x[k] <= self.ranges[k][1]]

    def text(self) -> str:
        """The rules as text (scikit-learn's ``export_text``)."""
        return self.rules_text

    # -------------------------------------------------------------- files
    def to_dict(self) -> dict[str, Any]:
        """Strict-JSON-safe fields (:func:`beliefplan.jsonsafe.jsonable`)."""
        return jsonable({
            "format": FORMAT, "version": VERSION,
            "domain": self.domain, "scenario": self.scenario, "horizon": self.horizon,
            "parameters": list(self.parameters), "fixed": self.fixed,
            "ranges": {k: list(v) for k, v in self.ranges.items()},
            "tree": list(self.tree), "rules_text": self.rules_text,
            "patterns": list(self.patterns), "accuracy": self.accuracy,
            "regret": self.regret.to_dict(), "timing": self.timing, "options": self.options,
            "situations": list(self.situations),
        })

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Rules:
        """Read :meth:`to_dict` back.

        Raises
        ------
        InvalidProblem
            For another format, a missing field or a malformed tree.
        """
        if not isinstance(d, Mapping) or d.get("format") != FORMAT:
            raise InvalidProblem(f"not a rules file (its 'format' must be {FORMAT!r})")
        if d.get("version") != VERSION:
            raise InvalidProblem(f"rules file version {d.get('version')!r}; this beliefplan reads {VERSION}")
        _check_fields(d)
        try:
            params = tuple(str(k) for k in d["parameters"])
            tree = [dict(n) for n in d["tree"]] if isinstance(d["tree"], list) else d["tree"]
            check_tree(tree, params)
            situations = tuple(dict(s) for s in d["situations"])
            for i, s in enumerate(situations):
                if not isinstance(s.get("pattern"), str) or not isinstance(s.get("plan"), Mapping) \
                        or not isinstance(s.get("params"), Mapping) \
                        or any(not is_number(s["params"].get(k)) for k in params):
                    raise InvalidProblem(f"situation {i} needs a pattern, numeric params {list(params)} "
                                         "and a plan")
            ranges = {k: (float(d["ranges"][k][0]), float(d["ranges"][k][1])) for k in params}
            return cls(
                domain=str(d["domain"]), scenario=d.get("scenario"), horizon=d.get("horizon"),
                parameters=params, fixed=dict(d.get("fixed") or {}), ranges=ranges, tree=tuple(tree),
                rules_text=str(d["rules_text"]), patterns=tuple(dict(p) for p in d["patterns"]),
                situations=situations, accuracy=dict(d["accuracy"]),
                regret=RegretSummary.from_dict(d["regret"]), timing=dict(d.get("timing") or {}),
                options=dict(d.get("options") or {}))
        except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
            if isinstance(exc, BeliefPlanError):
                raise
            raise InvalidProblem(f"malformed rules file: {str(exc)[:200] or 'a field of the wrong type'}") \
                from None

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the rules as strict JSON to ``path``, atomically (never half-written)."""
        from ...plotting import write_atomically

        text = dumps(self.to_dict())

        def write(tmp: str) -> None:
            with open(tmp, "w", encoding="utf-8") as fh:
                fh.write(text + "\n")

        write_atomically(path, write)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Rules:
        """Read a rules file written by :meth:`save`.

        Raises
        ------
        ParseError
            Naming the file, for one that cannot be read, is not JSON or not rules.
        """
        if not isinstance(path, (str, os.PathLike)):
            raise InvalidProblem(f"Rules.load: path must be a rules file's path, got {path!r:.60}")
        p = os.fspath(path)
        data = read_json_file(p, what="rules", max_bytes=_MAX_RULES_BYTES)
        try:
            return cls.from_dict(data)
        except InvalidProblem as exc:
            raise ParseError(str(exc), path=p) from None
