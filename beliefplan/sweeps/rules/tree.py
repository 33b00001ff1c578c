"""A fitted decision tree in our own small JSON form, and walking it.

:func:`tree_nodes` turns scikit-learn's ``DecisionTreeClassifier`` into a
list of plain nodes, so that a rules file holds no pickle and applying a rule
needs no scikit-learn: :func:`walk` follows one situation down the tree,
:func:`walk_array` many at once, and :func:`check_tree` refuses a malformed
tree read from a file.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ...errors import InvalidProblem
from .situations import is_number

__all__ = ["tree_nodes", "check_tree", "walk", "walk_array"]

def tree_nodes(clf: Any, features: Sequence[str]) -> list[dict[str, Any]]:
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


def check_tree(nodes: Any, features: Sequence[str]) -> None:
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
        if not is_number(n.get("threshold")):
            raise InvalidProblem(f"tree node {i}: threshold must be a finite number")
        for side in ("left", "right"):
            c = n.get(side)
            if isinstance(c, bool) or not isinstance(c, int) or not i < c < len(nodes):
                raise InvalidProblem(f"tree node {i}: {side} child {c!r} must be a later node index")


def walk(nodes: Sequence[Mapping[str, Any]], x: Mapping[str, float]) -> str:
    i = 0
    while "leaf" not in nodes[i]:
        n = nodes[i]
        # scikit-learn compares the features as float32 with the float64 threshold
        i = n["left"] if float(np.float32(x[n["feature"]])) <= n["threshold"] else n["right"]
    return str(nodes[i]["leaf"])


def walk_array(nodes: Sequence[Mapping[str, Any]], features: Sequence[str], X: np.ndarray) -> np.ndarray:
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
