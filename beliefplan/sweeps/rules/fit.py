"""Fitting a rule to a sweep: a shallow decision tree from parameters to patterns, and its report.

:func:`fit_rules` holds out a share of the planned situations, fits
scikit-learn's ``DecisionTreeClassifier`` to the rest, keeps a sample of the
training plans per pattern, and measures the rule: its accuracy, its exact
regret on the held-out situations (:func:`~.regret.regret`) and the time of a
lookup beside the time of planning.  :func:`summary_text` is its report as
the CLI prints it.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from ..._lazy import deferred_module
from ...errors import InvalidProblem
from .regret import RegretSummary, regret
from .ruleset import Rules
from .situations import is_number, ok_rows, pattern_counts, split_parameters
from .tree import tree_nodes, walk_array

# the sweep extra's scikit-learn, imported when a rule is fitted
sklearn_tree = deferred_module("sklearn.tree")

__all__ = ["fit_rules", "summary_text", "KEEP_PER_PATTERN"]

#: Training situations kept in the rules file per pattern (a sample by the seed beyond that).
KEEP_PER_PATTERN = 200

def _timing(rules: Rules, rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """A rule lookup (predict, choose the nearest plan, read it) beside the rows' planning seconds."""
    lookups = []
    for r in rows:
        t0 = time.perf_counter()
        rules.plan_for(r["params"])
        lookups.append(time.perf_counter() - t0)
    planning = [float(r["seconds"]) for r in rows if is_number(r.get("seconds"))]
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
        (:func:`~.regret.regret`) and the lookup and planning times.

    Raises
    ------
    InvalidProblem
        Without a domain in ``meta``, without an ok row, for bad options, or
        for a parameter that varies and is not a number.
    """
    _check_options(meta, max_depth, test_fraction, seed)
    if isinstance(rows, (str, bytes)) or not isinstance(rows, Iterable):
        raise InvalidProblem(f"fit_rules: rows must be an iterable of sweep rows (read_sweep), "
                             f"got {rows!r:.60}")
    rows = list(rows)
    for i, r in enumerate(rows):
        if not isinstance(r, Mapping) or not isinstance(r.get("params"), Mapping) or "id" not in r:
            raise InvalidProblem(f"rows[{i}] must be a sweep's row (a dict with 'id' and 'params'), "
                                 f"got {r!r:.60}")
    good = sorted(ok_rows(rows), key=lambda r: str(r["id"]))
    if not good:
        raise InvalidProblem(f"none of the {len(rows)} situations was planned (no ok rows) to fit rules to")
    features, fixed = split_parameters(good)
    rng = np.random.default_rng(seed)
    train, test = _hold_out(good, test_fraction, rng)
    X = _features(train, features)
    tree, text = _fit_tree(train, features, X, max_depth, seed)
    situations, train_counts = _kept_situations(train, rng)
    horizon = meta.get("horizon")
    rules = Rules(
        domain=meta["domain"], scenario=meta.get("scenario"),
        horizon=None if horizon is None else int(horizon), parameters=tuple(features), fixed=fixed,
        ranges={k: (float(X[:, j].min()), float(X[:, j].max())) for j, k in enumerate(features)},
        tree=tuple(tree), rules_text=text, patterns=_patterns(good, situations, train_counts),
        situations=situations,
        accuracy={"train": _accuracy(tree, features, train), "test": _accuracy(tree, features, test),
                  "n_train": len(train), "n_test": len(test)},
        regret=RegretSummary.of([]),
        options={"max_depth": max_depth, "test_fraction": float(test_fraction), "seed": seed,
                 "skipped": len(rows) - len(good), "kept_situations": len(situations)})
    held = regret(rules, test)
    timing = _timing(rules, test or train)
    return replace(rules, regret=held, timing=timing)


#: The largest ``seed`` (scikit-learn's ``random_state`` is a 32-bit unsigned number).
MAX_SEED = 2**32 - 1


def _check_options(meta: Any, max_depth: Any, test_fraction: Any, seed: Any) -> None:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed <= MAX_SEED:
        raise InvalidProblem(f"seed must be a whole number in [0, {MAX_SEED}], got {seed!r:.40}")
    if not isinstance(meta, Mapping) or not isinstance(meta.get("domain"), str):
        raise InvalidProblem("the sweep's metadata names no domain")
    if isinstance(max_depth, bool) or not isinstance(max_depth, int) or max_depth < 1:
        raise InvalidProblem(f"max_depth must be a whole number >= 1, got {max_depth!r}")
    if isinstance(test_fraction, bool) or not (isinstance(test_fraction, (int, float))
                                               and 0.0 <= test_fraction < 1.0):
        raise InvalidProblem(f"test_fraction must be in [0, 1), got {test_fraction!r}")


Rows = list[Mapping[str, Any]]


def _hold_out(good: Rows, test_fraction: float, rng: np.random.Generator) -> tuple[Rows, Rows]:
    """(training, held-out) situations: ``test_fraction`` of them at random, but one left to train on."""
    order = rng.permutation(len(good))
    n_test = min(int(round(test_fraction * len(good))), len(good) - 1)
    test = [good[i] for i in sorted(order[:n_test])]
    train = [good[i] for i in sorted(order[n_test:])]
    return train, test


def _features(part: Sequence[Mapping[str, Any]], features: Sequence[str]) -> np.ndarray:
    """The situations' parameters as a (situations, features) array."""
    return np.array([[float(r["params"][k]) for k in features] for r in part], dtype=float).reshape(
        len(part), len(features))


def _fit_tree(train: Rows, features: Sequence[str], X: np.ndarray, max_depth: int,
              seed: int) -> tuple[list[dict[str, Any]], str]:
    """The tree's nodes and its text; with no varying parameter, one leaf: the most common pattern."""
    if features:
        y = np.array([r["pattern"] for r in train], dtype=object)
        clf = sklearn_tree.DecisionTreeClassifier(max_depth=max_depth, random_state=seed).fit(X, y)
        text = sklearn_tree.export_text(clf, feature_names=list(features), show_weights=False, decimals=4)
        return tree_nodes(clf, features), text
    top = pattern_counts(train)[0]
    return [{"leaf": top.pattern, "samples": len(train), "counts": {top.pattern: top.count}}], \
        f"|--- class: {top.pattern}\n"


def _kept_situations(train: Rows,
                     rng: np.random.Generator) -> tuple[tuple[dict[str, Any], ...], dict[str, int]]:
    """The training situations kept in the file (all, or :data:`KEEP_PER_PATTERN` per pattern at
    random), and the training situations per pattern."""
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
    return situations, {p: len(ix) for p, ix in by_pattern.items()}


def _patterns(good: Rows, situations: Sequence[Mapping[str, Any]],
              train_counts: Mapping[str, int]) -> tuple[dict[str, Any], ...]:
    """Every pattern of the sweep, with its training count and its first kept situation."""
    first_kept: dict[str, int] = {}
    for j, s in enumerate(situations):
        first_kept.setdefault(s["pattern"], j)
    return tuple({**pc.to_dict(), "train": train_counts.get(pc.pattern, 0),
                  "example_situation": first_kept.get(pc.pattern)} for pc in pattern_counts(good))


def _accuracy(tree: Sequence[Mapping[str, Any]], features: Sequence[str],
              part: Sequence[Mapping[str, Any]]) -> float | None:
    """The share of ``part`` whose pattern the tree gives (``None`` for none)."""
    if not part:
        return None
    got = walk_array(tree, features, _features(part, features).reshape(len(part), -1))
    return float(np.mean([g == r["pattern"] for g, r in zip(got, part)]))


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
