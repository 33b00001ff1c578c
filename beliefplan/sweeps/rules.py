"""Planning rules: from a situation's parameters to the pattern of its optimal plan.

Miura & Shirai end with the plan "to classify calculated plans for many
situations into patterns to generate planning rules".  A sweep plans many
situations (one row each, :mod:`beliefplan.sweeps.run`); each optimal plan
has a pattern (:func:`~beliefplan.sweeps.patterns.pattern`).  This module

* lists the patterns with their counts and one example situation each
  (:func:`pattern_counts`);
* fits a shallow decision tree from the situations' numeric parameters to
  their pattern (:func:`fit_rules`, scikit-learn's ``DecisionTreeClassifier``),
  whose rules read as text (``export_text``) and whose tree is kept in our own
  small JSON form, so that applying a rule needs neither scikit-learn nor
  a pickle;
* turns a rule into a plan: the plan of the training situation of the
  predicted pattern nearest in normalized parameter space
  (:meth:`Rules.plan_for`);
* measures what following the rule costs on held-out situations, exactly: the
  *regret* of a situation is the expected cost of the rule's plan there
  (:func:`beliefplan.evaluate`) less the situation's own optimum
  (:func:`regret`).

A rule is useful where it is cheaper than planning: :attr:`Rules.timing`
holds the time of a lookup (predict and choose the plan) beside the planning
times of the same situations.
"""

from __future__ import annotations

import math
import os
import statistics
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..errors import BeliefPlanError, InvalidProblem, ParseError
from ..jsonsafe import dumps, jsonable, number, read_json_file
from ..plans.io import plan_from_dict
from ..plans.plan import Plan

__all__ = ["PatternCount", "Rules", "RegretRow", "RegretSummary", "pattern_counts", "fit_rules", "regret",
           "ok_rows", "read_sweep", "summary_text", "FORMAT", "VERSION", "KEEP_PER_PATTERN", "REGRET_TOL"]

#: The ``format`` field of a rules file, and its version.
FORMAT = "beliefplan-rules"
VERSION = 1
#: Training situations kept in the rules file per pattern (a sample by the seed beyond that).
KEEP_PER_PATTERN = 200
#: A probability of an unoffered decision above this counts (below it is round-off).
_UNOFFERED_TOL = 1e-12
#: A regret above this counts as a loss (below it is round-off).
REGRET_TOL = 1e-9
#: Failed evaluations listed by name in a summary (all are counted).
_LISTED_FAILURES = 20
_MAX_RULES_BYTES = 256 * 2**20


# ------------------------------------------------------------------ rows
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


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and math.isfinite(float(v))


def _split_parameters(rows: Sequence[Mapping[str, Any]]) -> tuple[list[str], dict[str, Any]]:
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
        elif all(_is_number(v) for v in values):
            features.append(k)
        else:
            odd = next(v for v in values if not _is_number(v))
            raise InvalidProblem(f"parameter {k!r} varies and is not a number in every situation "
                                 f"(e.g. {odd!r}); rules are fitted to numeric parameters only")
    return sorted(features), fixed


# ------------------------------------------------------------------ the tree
def _tree_nodes(clf: Any, features: Sequence[str]) -> list[dict[str, Any]]:
    """A fitted ``DecisionTreeClassifier`` as our JSON nodes (node 0 is the root).

    A split node is ``{"feature", "threshold", "left", "right", "samples"}``
    (``x[feature] <= threshold`` goes left); a leaf is ``{"leaf": pattern,
    "samples", "counts": {pattern: n}}``.
    """
    t = clf.tree_
    classes = [str(c) for c in clf.classes_]
    nodes: list[dict[str, Any]] = []
    for i in range(t.node_count):
        left, right = int(t.children_left[i]), int(t.children_right[i])
        samples = int(t.n_node_samples[i])
        if left == -1:
            value = np.asarray(t.value[i][0], dtype=float)
            counts = value / value.sum() * samples if value.sum() > 0 else value
            nodes.append({"leaf": classes[int(np.argmax(value))], "samples": samples,
                          "counts": {c: int(round(n)) for c, n in zip(classes, counts) if round(n) > 0}})
        else:
            nodes.append({"feature": features[int(t.feature[i])], "threshold": float(t.threshold[i]),
                          "left": left, "right": right, "samples": samples})
    return nodes


def _check_tree(nodes: Any, features: Sequence[str]) -> None:
    if not isinstance(nodes, list) or not nodes:
        raise InvalidProblem("the rules' tree must be a non-empty list of nodes")
    for i, n in enumerate(nodes):
        if not isinstance(n, Mapping):
            raise InvalidProblem(f"tree node {i} must be an object, got {n!r:.80}")
        if "leaf" in n:
            if not isinstance(n["leaf"], str):
                raise InvalidProblem(f"tree node {i}: 'leaf' must be a pattern string")
            continue
        if n.get("feature") not in features:
            raise InvalidProblem(f"tree node {i}: feature {n.get('feature')!r} is not one of the "
                                 f"parameters {list(features)}")
        if not _is_number(n.get("threshold")):
            raise InvalidProblem(f"tree node {i}: threshold must be a finite number")
        for side in ("left", "right"):
            c = n.get(side)
            if isinstance(c, bool) or not isinstance(c, int) or not i < c < len(nodes):
                raise InvalidProblem(f"tree node {i}: {side} child {c!r} must be a later node index")


def _walk(nodes: Sequence[Mapping[str, Any]], x: Mapping[str, float]) -> str:
    i = 0
    while "leaf" not in nodes[i]:
        n = nodes[i]
        # scikit-learn compares the features as float32 with the float64 threshold
        i = n["left"] if float(np.float32(x[n["feature"]])) <= n["threshold"] else n["right"]
    return str(nodes[i]["leaf"])


def _walk_array(nodes: Sequence[Mapping[str, Any]], features: Sequence[str], X: np.ndarray) -> np.ndarray:
    """Leaf patterns for the rows of ``X`` (columns in the order of ``features``), as an object array."""
    col = {f: j for j, f in enumerate(features)}
    X32 = np.asarray(X, dtype=np.float32).astype(float)
    at = np.zeros(len(X32), dtype=int)
    out = np.empty(len(X32), dtype=object)
    todo = np.arange(len(X32))
    while todo.size:
        nxt = []
        for i in np.unique(at[todo]):
            rows = todo[at[todo] == i]
            n = nodes[i]
            if "leaf" in n:
                out[rows] = n["leaf"]
                continue
            go_left = X32[rows, col[n["feature"]]] <= n["threshold"]
            at[rows[go_left]] = n["left"]
            at[rows[~go_left]] = n["right"]
            nxt.append(rows)
        todo = np.concatenate(nxt) if nxt else np.empty(0, dtype=int)
    return out


# ------------------------------------------------------------------ regret
@dataclass(frozen=True)
class RegretRow:
    """What following the rule costs one situation.

    Attributes
    ----------
    id : str
    params : dict
    pattern : str
        The pattern of the situation's own optimal plan.
    predicted : str
        The rule's pattern.
    example_id : str
        The training situation whose plan the rule follows.
    optimal_cost : float
        The situation's own optimal expected cost (the row's ``expected_cost``).
    rule_cost : float or None
        The exact expected cost of the rule's plan there; ``None`` when the
        evaluation failed (``error`` says why).
    error : str or None
    unoffered : float
        Probability that the rule's plan makes a final decision the situation
        does not offer (:attr:`beliefplan.plans.evaluation.Evaluation.unoffered_mass`: it passes
        where Fig. 2's rule forbids it there).  Such a plan may cost less than
        the situation's optimum, which keeps the rule: its regret is then
        negative, and it is not a plan the situation's robot should follow.
    """

    id: str
    params: dict[str, Any]
    pattern: str
    predicted: str
    example_id: str
    optimal_cost: float
    rule_cost: float | None
    error: str | None = None
    unoffered: float = 0.0

    @property
    def regret(self) -> float | None:
        return None if self.rule_cost is None else self.rule_cost - self.optimal_cost

    def to_dict(self) -> dict[str, Any]:
        return jsonable({"id": self.id, "params": self.params, "pattern": self.pattern,
                         "predicted": self.predicted, "example": self.example_id,
                         "optimal_cost": self.optimal_cost, "rule_cost": self.rule_cost,
                         "regret": self.regret, "error": self.error, "unoffered": self.unoffered})


@dataclass(frozen=True)
class RegretSummary:
    """Regret over a set of situations (:func:`regret`).

    Attributes
    ----------
    situations : int
        Situations asked about.
    evaluated : int
        Those whose rule plan could be evaluated.
    failed : int
        Those whose evaluation raised (say :class:`~beliefplan.errors.OutsidePlan`:
        the rule's plan meets an outcome it has no branch for).
    mean, max, min : float or None
        Over the evaluated ones (``None`` when there are none).  A negative
        regret is possible where the situation's own plan was not exact
        (pruned, budgeted, hill-climbed).
    share_positive : float or None
        Share of the evaluated ones with regret above :data:`REGRET_TOL`.
    rows : tuple of RegretRow
    unoffered : int
        Evaluated situations whose rule plan makes, with some probability, a
        decision the situation does not offer (:attr:`RegretRow.unoffered`).
    """

    situations: int
    evaluated: int
    failed: int
    mean: float | None
    max: float | None
    min: float | None
    share_positive: float | None
    rows: tuple[RegretRow, ...] = ()
    unoffered: int = 0

    @classmethod
    def of(cls, rows: Sequence[RegretRow]) -> RegretSummary:
        vals = [r.regret for r in rows if r.regret is not None]
        return cls(
            situations=len(rows), evaluated=len(vals), failed=len(rows) - len(vals),
            mean=statistics.fmean(vals) if vals else None, max=max(vals) if vals else None,
            min=min(vals) if vals else None,
            share_positive=sum(v > REGRET_TOL for v in vals) / len(vals) if vals else None,
            rows=tuple(rows),
            unoffered=sum(1 for r in rows if r.regret is not None and r.unoffered > _UNOFFERED_TOL))

    def to_dict(self) -> dict[str, Any]:
        failures = [{"id": r.id, "error": r.error} for r in self.rows if r.error is not None]
        return jsonable({"situations": self.situations, "evaluated": self.evaluated, "failed": self.failed,
                         "mean": self.mean, "max": self.max, "min": self.min,
                         "share_positive": self.share_positive, "tolerance": REGRET_TOL,
                         "unoffered": self.unoffered,
                         "failures": failures[:_LISTED_FAILURES],
                         "rows": [r.to_dict() for r in self.rows]})

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> RegretSummary:
        rows = tuple(RegretRow(str(r["id"]), dict(r["params"]), r["pattern"], r["predicted"],
                               str(r["example"]), _float(r["optimal_cost"]),
                               None if r.get("rule_cost") is None else _float(r["rule_cost"]),
                               r.get("error"), _float(r.get("unoffered", 0.0))) for r in d.get("rows", ()))
        return cls(int(d["situations"]), int(d["evaluated"]), int(d["failed"]), _opt(d.get("mean")),
                   _opt(d.get("max")), _opt(d.get("min")), _opt(d.get("share_positive")), rows,
                   int(d.get("unoffered", 0)))

    def text(self) -> str:
        if not self.situations:
            return "regret: no held-out situations"
        head = f"regret over {self.situations} situations"
        if not self.evaluated:
            return f"{head}: none could be evaluated ({self.failed} failed)"
        assert self.mean is not None and self.max is not None and self.share_positive is not None
        out = (f"{head}: mean {self.mean:.6g}, max {self.max:.6g}, "
               f"{100 * self.share_positive:.1f}% above {REGRET_TOL:g}")
        if self.min is not None and self.min < -REGRET_TOL:
            out += f", min {self.min:.6g}"
        if self.unoffered:
            out += (f"; in {self.unoffered} the rule's plan makes a decision the situation does not "
                    "offer there (Fig. 2: it passes where the risk rule forbids it), which is how it "
                    "can cost less than the optimum")
        if self.failed:
            first = next(r for r in self.rows if r.error is not None)
            out += (f"; {self.failed} could not be evaluated (the rule's plan does not fit them; "
                    f"first {first.id}: {first.error})")
        return out


def _float(x: Any) -> float:
    return number(x, "a number of the rules file")


def _opt(x: Any) -> float | None:
    return None if x is None else _float(x)


# ------------------------------------------------------------------ rules
def _problem(domain: str, params: Mapping[str, Any], scenario: str | None) -> Any:
    from ..registry import make

    kwargs = dict(params)
    if scenario is not None:
        kwargs["scenario"] = scenario
    return make(domain, **kwargs)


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
        Training situations kept (all, or :data:`KEEP_PER_PATTERN` per pattern):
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
            if not _is_number(v):
                raise InvalidProblem(f"parameter {k!r} must be a finite number, got {v!r}")
            out[k] = float(v)
        return out

    def predict(self, params: Mapping[str, Any]) -> str:
        """The pattern the rule gives the situation ``params``."""
        return _walk(self.tree, self.check_params(params))

    def predict_many(self, X: np.ndarray) -> np.ndarray:
        """Patterns for the rows of ``X`` (columns in the order of :attr:`parameters`)."""
        return _walk_array(self.tree, self.parameters, np.atleast_2d(np.asarray(X, dtype=float)))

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
        p = _walk(self.tree, x) if pattern is None else pattern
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
        try:
            params = tuple(str(k) for k in d["parameters"])
            tree = [dict(n) for n in d["tree"]] if isinstance(d["tree"], list) else d["tree"]
            _check_tree(tree, params)
            situations = tuple(dict(s) for s in d["situations"])
            for i, s in enumerate(situations):
                if not isinstance(s.get("pattern"), str) or not isinstance(s.get("plan"), Mapping) \
                        or not isinstance(s.get("params"), Mapping) \
                        or any(not _is_number(s["params"].get(k)) for k in params):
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
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            if isinstance(exc, BeliefPlanError):
                raise
            raise InvalidProblem(f"malformed rules file: {type(exc).__name__} {exc}") from None

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the rules as strict JSON to ``path``, atomically (never half-written)."""
        from ..plotting import write_atomically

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

        p = os.fspath(path)
        data = read_json_file(p, what="rules", max_bytes=_MAX_RULES_BYTES)
        try:
            return cls.from_dict(data)
        except InvalidProblem as exc:
            raise ParseError(str(exc), path=p) from None


# ------------------------------------------------------------------ sweeps
def read_sweep(path: str | os.PathLike[str]) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The rows and the metadata (``sweep.json``) of a sweep folder, or of a rows file inside one.

    Raises
    ------
    ParseError
        For a missing or malformed ``sweep.json`` or rows (naming the file).
    """
    import json

    from .store import SPEC_FILE, read_rows

    p = os.fspath(path)
    if not os.path.exists(p):
        raise ParseError("no such sweep folder or rows file", path=p)
    folder = p if os.path.isdir(p) else os.path.dirname(os.path.abspath(p))
    spec = os.path.join(folder, SPEC_FILE)
    try:
        with open(spec, encoding="utf-8") as fh:
            meta = json.load(fh)
    except FileNotFoundError:
        raise ParseError(f"no {SPEC_FILE} beside the rows: not a sweep's folder", path=folder) from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ParseError(f"cannot read the sweep's metadata: {exc}", path=spec) from None
    if not isinstance(meta, dict) or not isinstance(meta.get("domain"), str):
        raise ParseError("the sweep's metadata names no domain", path=spec)
    try:
        rows = read_rows(p)
    except FileNotFoundError as exc:
        raise ParseError(str(exc), path=p) from None
    return rows, meta


# ------------------------------------------------------------------ fitting
def regret(rules: Rules, rows: Iterable[Mapping[str, Any]]) -> RegretSummary:
    """What following ``rules`` costs the situations of ``rows`` (ok rows only), exactly.

    Per situation: the expected cost of the rule's plan (:meth:`Rules.plan_for`)
    on the situation's problem (:func:`beliefplan.evaluate`) less the row's
    own optimal ``expected_cost``.  An evaluation that raises a
    :class:`~beliefplan.BeliefPlanError` (the rule's plan meets an outcome it
    has no branch for, :class:`~beliefplan.errors.OutsidePlan`) is counted as failed,
    with its message.
    """
    from ..plans.evaluation import evaluate

    out = []
    for r in ok_rows(rows):
        params = dict(r["params"])
        predicted = rules.predict(params)
        chosen = rules.nearest(params, predicted)
        try:
            ev = evaluate(_problem(rules.domain, params, rules.scenario), plan_from_dict(chosen["plan"]))
            cost, err, unoffered = float(ev.expected_cost), None, float(ev.unoffered_mass)
        except BeliefPlanError as exc:
            cost, err, unoffered = None, f"{type(exc).__name__}: {exc}", 0.0
        out.append(RegretRow(str(r["id"]), params, r["pattern"], predicted, str(chosen["id"]),
                             _float(r["expected_cost"]), cost, err, unoffered))
    return RegretSummary.of(out)


def _timing(rules: Rules, rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """A rule lookup (predict, choose the nearest plan, read it) beside the rows' planning seconds."""
    lookups = []
    for r in rows:
        t0 = time.perf_counter()
        rules.plan_for(r["params"])
        lookups.append(time.perf_counter() - t0)
    planning = [float(r["seconds"]) for r in rows if _is_number(r.get("seconds"))]
    out: dict[str, Any] = {"situations": len(rows)}
    if lookups:
        out.update(lookup_median=statistics.median(lookups), lookup_mean=statistics.fmean(lookups))
    if planning:
        out.update(planning_median=statistics.median(planning), planning_mean=statistics.fmean(planning))
    if lookups and planning and out["lookup_median"] > 0:
        out["speedup_median"] = out["planning_median"] / out["lookup_median"]
    return out


def fit_rules(rows: Iterable[Mapping[str, Any]], meta: Mapping[str, Any], *, max_depth: int = 3,
              test_fraction: float = 0.25, seed: int = 0) -> Rules:
    """Fit a decision tree from the situations' numeric parameters to their plans' patterns.

    Parameters
    ----------
    rows : iterable of dict
        Sweep rows (:func:`beliefplan.sweeps.store.read_rows`); rows that are
        not ok are skipped and counted.
    meta : dict
        The sweep's metadata: ``domain`` and optionally ``scenario`` and ``horizon``.
    max_depth : int
        Of the tree (shallow trees read as rules).
    test_fraction : float
        Share of the situations held out, in ``[0, 1)``; chosen at random by ``seed``.
    seed : int

    Returns
    -------
    Rules
        With the held-out accuracy, the regret over the held-out situations
        (:func:`regret`) and the lookup and planning times.

    Raises
    ------
    InvalidProblem
        Without a domain in ``meta``, without an ok row, for bad options, or
        for a parameter that varies and is not a number.
    """
    from sklearn.tree import DecisionTreeClassifier, export_text

    if not isinstance(meta, Mapping) or not isinstance(meta.get("domain"), str):
        raise InvalidProblem("the sweep's metadata names no domain")
    if isinstance(max_depth, bool) or not isinstance(max_depth, int) or max_depth < 1:
        raise InvalidProblem(f"max_depth must be a whole number >= 1, got {max_depth!r}")
    if not (isinstance(test_fraction, (int, float)) and 0.0 <= test_fraction < 1.0):
        raise InvalidProblem(f"test_fraction must be in [0, 1), got {test_fraction!r}")
    rows = list(rows)
    good = sorted(ok_rows(rows), key=lambda r: str(r["id"]))
    if not good:
        raise InvalidProblem(f"none of the {len(rows)} situations was planned (no ok rows) to fit rules to")
    features, fixed = _split_parameters(good)
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(good))
    n_test = int(round(test_fraction * len(good)))
    n_test = min(n_test, len(good) - 1)
    test = [good[i] for i in sorted(order[:n_test])]
    train = [good[i] for i in sorted(order[n_test:])]
    X = np.array([[float(r["params"][k]) for k in features] for r in train], dtype=float).reshape(
        len(train), len(features))
    y = np.array([r["pattern"] for r in train], dtype=object)
    if features:
        clf = DecisionTreeClassifier(max_depth=max_depth, random_state=seed).fit(X, y)
        tree = _tree_nodes(clf, features)
        text = export_text(clf, feature_names=list(features), show_weights=False, decimals=4)
    else:  # every situation the same: the rule is its most common pattern
        top = pattern_counts(train)[0]
        tree = [{"leaf": top.pattern, "samples": len(train), "counts": {top.pattern: top.count}}]
        text = f"|--- class: {top.pattern}\n"
    ranges = {k: (float(X[:, j].min()), float(X[:, j].max())) for j, k in enumerate(features)}

    # the training situations kept in the file: all, or a sample per pattern
    by_pattern: dict[str, list[int]] = {}
    for i, r in enumerate(train):
        by_pattern.setdefault(r["pattern"], []).append(i)
    kept: list[int] = []
    for idx in by_pattern.values():
        if len(idx) > KEEP_PER_PATTERN:
            idx = sorted(rng.choice(idx, KEEP_PER_PATTERN, replace=False).tolist())
        kept.extend(idx)
    kept.sort()
    situations = tuple({"id": str(train[i]["id"]), "params": dict(train[i]["params"]),
                        "pattern": train[i]["pattern"], "expected_cost": train[i].get("expected_cost"),
                        "plan": train[i]["plan"]} for i in kept)
    first_kept: dict[str, int] = {}
    for j, s in enumerate(situations):
        first_kept.setdefault(s["pattern"], j)
    train_counts = {p: len(ix) for p, ix in by_pattern.items()}
    patterns = tuple({**pc.to_dict(), "train": train_counts.get(pc.pattern, 0),
                      "example_situation": first_kept.get(pc.pattern)} for pc in pattern_counts(good))

    def accuracy(part: Sequence[Mapping[str, Any]]) -> float | None:
        if not part:
            return None
        Xp = np.array([[float(r["params"][k]) for k in features] for r in part]).reshape(len(part), -1)
        got = _walk_array(tree, features, Xp)
        return float(np.mean([g == r["pattern"] for g, r in zip(got, part)]))

    horizon = meta.get("horizon")
    rules = Rules(
        domain=meta["domain"], scenario=meta.get("scenario"),
        horizon=None if horizon is None else int(horizon), parameters=tuple(features), fixed=fixed,
        ranges=ranges, tree=tuple(tree), rules_text=text, patterns=patterns, situations=situations,
        accuracy={"train": accuracy(train), "test": accuracy(test), "n_train": len(train),
                  "n_test": len(test)},
        regret=RegretSummary.of([]),
        options={"max_depth": max_depth, "test_fraction": float(test_fraction), "seed": seed,
                 "skipped": len(rows) - len(good), "kept_situations": len(situations)})
    held = regret(rules, test)
    timing = _timing(rules, test or train)
    return replace(rules, regret=held, timing=timing)


def summary_text(rules: Rules) -> str:
    """Everything :func:`fit_rules` found, as the CLI prints it."""
    acc = rules.accuracy
    lines = [f"rules for {rules.domain}" + (f" (scenario {rules.scenario})" if rules.scenario else "")
             + (f", horizon {rules.horizon}" if rules.horizon is not None else "")
             + f": from {', '.join(rules.parameters) or '(no varying parameter)'}"]
    if rules.fixed:
        lines.append("fixed: " + ", ".join(f"{k}={v!r}" for k, v in rules.fixed.items()))
    lines.append("")
    lines.append(f"patterns ({len(rules.patterns)}):")
    for p in rules.patterns:
        ex = ", ".join(f"{k}={v}" for k, v in p["example"]["params"].items())
        lines.append(f"  {p['count']:>6}  {100 * p['share']:5.1f}%  {p['pattern']}")
        lines.append(f"          e.g. {p['example']['id']}: {ex}")
    lines.append("")
    lines.append(f"rules (decision tree, depth <= {rules.options.get('max_depth')}):")
    lines.extend("  " + t for t in rules.rules_text.rstrip("\n").splitlines())
    lines.append("")
    train, test = acc.get("train"), acc.get("test")
    lines.append(f"accuracy: training {_pct(train)} ({acc.get('n_train')} situations), held-out "
                 f"{_pct(test)} ({acc.get('n_test')} situations)")
    lines.append(rules.regret.text())
    t = rules.timing
    if "lookup_median" in t:
        line = f"time: rule lookup median {_secs(t['lookup_median'])}"
        if "planning_median" in t:
            line += f", planning median {_secs(t['planning_median'])} (the sweep's rows)"
        if "speedup_median" in t:
            line += f", {t['speedup_median']:.3g}x faster"
        lines.append(line + f", over {t['situations']} situations")
    skipped = rules.options.get("skipped")
    if skipped:
        lines.append(f"{skipped} situations of the sweep were not planned (status error) and are left out")
    return "\n".join(lines)


def _pct(x: Any) -> str:
    return "n/a" if x is None else f"{100 * x:.1f}%"


def _secs(s: float) -> str:
    return f"{1e3 * s:.3g} ms" if s < 1 else f"{s:.3g} s"
