"""Reading a plan back from its JSON (:meth:`Plan.to_dict`), for evaluation and execution.

A plan read from JSON has no beliefs (``belief`` is ``None`` on every node):
it is what a robot runs (:meth:`Plan.executor`) and what
:func:`beliefplan.evaluate` follows on a problem.  Actions and decisions are
rebuilt as :class:`~beliefplan.Action` and :class:`~beliefplan.Decision` with
their name and target; the evaluation finds the problem's own objects by them.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from typing import Any

from ..conditions import Condition
from ..errors import BeliefPlanError, InvalidArgument, InvalidProblem, ParseError
from ..interfaces import Action, Decision
from ..jsonsafe import number as _number
from ..jsonsafe import read_json_file
from .plan import Branch, DecisionNode, LeafNode, Plan, PlanNode, PlanStats

__all__ = ["plan_from_dict", "load_plan", "MAX_PLAN_BYTES"]

#: Largest plan file :func:`load_plan` reads.
MAX_PLAN_BYTES = 64 * 2**20
_CONDITION_KEYS = ("hypothesis", "observation", "variable", "interval", "intervals", "unit")


#: How deeply a pose or target may nest (ours nest one or two levels).
MAX_NESTING = 16


def _hashable(x: Any, depth: int = 0) -> Any:
    """JSON lists back to the tuples they were written from (targets and poses)."""
    if isinstance(x, list):
        if depth >= MAX_NESTING:
            raise InvalidProblem(f"a pose or target nests lists more than {MAX_NESTING} levels deep")
        return tuple(_hashable(v, depth + 1) for v in x)
    return x


def plan_from_dict(d: Mapping[str, Any]) -> Plan:
    """Rebuild a :class:`~beliefplan.Plan` from :meth:`Plan.to_dict` output.

    Raises
    ------
    InvalidProblem
        When a field is missing or of the wrong type, a node id is unknown,
        or the nodes form a cycle; the message names the node.
    """
    if not isinstance(d, Mapping) or not isinstance(d.get("nodes"), list):
        raise InvalidProblem("a plan's JSON must be an object with a 'nodes' list (Plan.to_dict)")
    by_id = _nodes_by_id(d["nodes"])
    root_id = _node_id(d.get("root", 0), "the plan's root")
    if root_id not in by_id:
        raise InvalidProblem(f"the plan's root {root_id!r} is not among its node ids")
    built = _build(by_id, root_id)
    fields = PlanStats.__dataclass_fields__
    stats = PlanStats(**{k: v for k, v in (d.get("stats") or {}).items() if k in fields})
    return Plan(root=built[root_id], expected_cost=_number(d.get("expected_cost"), "expected_cost"),
                bound=_number(d.get("bound", 0.0), "bound"), stats=stats, options=None,
                rewards=d.get("expected_reward") is not None, problem_name=str(d.get("problem", "")),
                notes=_notes(d.get("notes", [])))


def _node_id(value: Any, where: str) -> Any:
    """A node id as :meth:`Plan.to_dict` writes it: a whole number or a string."""
    if isinstance(value, bool) or not isinstance(value, (int, str)):
        raise InvalidProblem(f"{where} must be a node id (a whole number), got {value!r:.80}")
    return value


def _nodes_by_id(raw: list[Any]) -> dict[Any, Mapping[str, Any]]:
    """The JSON nodes by id, each checked to be an object with an id and a type."""
    by_id: dict[Any, Mapping[str, Any]] = {}
    for k, n in enumerate(raw):
        if not isinstance(n, Mapping) or "id" not in n or n.get("type") not in ("leaf", "decision"):
            raise InvalidProblem(f"plan node {k} must be an object with an 'id' and a 'type' "
                                 f"of 'leaf' or 'decision', got {n!r:.120}")
        by_id[_node_id(n["id"], f"plan node {k}: id")] = n
    return by_id


def _build(by_id: Mapping[Any, Mapping[str, Any]], root_id: Any) -> dict[Any, PlanNode]:
    """The plan nodes reachable from ``root_id``, children before parents, iteratively (plans may be
    thousands of levels deep); a node met again while open is a cycle."""
    built: dict[Any, PlanNode] = {}
    state: dict[Any, int] = {}
    stack: list[Any] = [root_id]
    while stack:
        i = stack[-1]
        if i in built:
            stack.pop()
            continue
        n = by_id.get(i)
        if n is None:
            raise InvalidProblem(f"the plan names node {i!r}, which it does not contain")
        outcomes = n.get("outcomes", []) if n["type"] == "decision" else []
        if not isinstance(outcomes, list):
            raise InvalidProblem(f"node {i!r}: outcomes must be a list, got {outcomes!r:.80}")
        kids = [_node_id(o.get("node"), f"node {i!r}: an outcome's node") for o in outcomes
                if isinstance(o, Mapping)]
        pending = [c for c in kids if c not in built]
        if state.get(i) == 1 and pending:
            raise InvalidProblem(f"the plan's nodes form a cycle through node {i!r}")
        if pending:
            state[i] = 1
            for c in pending:
                if state.get(c) == 1:
                    raise InvalidProblem(f"the plan's nodes form a cycle through node {c!r}")
                stack.append(c)
            continue
        built[i] = _node(n, built)
        stack.pop()
    return built


def _node(n: Mapping[str, Any], built: Mapping[Any, PlanNode]) -> PlanNode:
    """One JSON node as a plan node, its children already ``built``."""
    i = n["id"]
    pose = _hashable(n.get("pose"))
    horizon = int(n.get("horizon", 0))
    cost = _number(n.get("expected_cost", math.nan), f"node {i}: expected_cost")
    bound = _number(n.get("bound", 0.0), f"node {i}: bound")
    if n["type"] == "leaf":
        dec = n.get("decision")
        if dec is not None and not isinstance(dec, str):
            raise InvalidProblem(f"node {i}: decision must be a name or null, got {dec!r}")
        return LeafNode(None, pose, horizon, cost, None if dec is None else Decision(dec),
                        str(n.get("reason", "decided")), bound)
    name = n.get("action")
    if not isinstance(name, str):
        raise InvalidProblem(f"node {i}: a decision node needs an 'action' name, got {name!r}")
    branches = []
    for o in n.get("outcomes", []):
        child = o.get("node") if isinstance(o, Mapping) else None
        if child not in built:
            raise InvalidProblem(f"node {i}: outcome {o!r:.80} names no known node")
        cond = None
        if any(k in o for k in _CONDITION_KEYS):
            cond = Condition.from_dict(o)
        label = str(o.get("label", cond.text() if cond is not None else ""))
        branches.append(Branch(_number(o.get("probability"), f"node {i}: probability"), label,
                               built[child], cond))
    if not branches:
        raise InvalidProblem(f"node {i}: a decision node needs at least one outcome")
    return DecisionNode(None, pose, horizon, cost, Action(name, _hashable(n.get("target"))),
                        _number(n.get("action_cost", math.nan), f"node {i}: action_cost"),
                        tuple(branches), bound)


def _notes(value: Any) -> tuple[str, ...]:
    """The plan's ``notes``: a list of strings."""
    if not isinstance(value, list) or not all(isinstance(n, str) for n in value):
        raise InvalidProblem(f"the plan's 'notes' must be a list of strings, got {value!r:.80}")
    return tuple(value)


def load_plan(path: str | os.PathLike[str]) -> Plan:
    """Read a plan written by ``beliefplan plan ... --json`` (or :meth:`Plan.to_dict`) from ``path``.

    The file may be the plan itself or the CLI's output object holding it
    under ``"plan"``.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise InvalidArgument(f"load_plan: path must be a file's path (str or os.PathLike), got {path!r:.80}")
    p = os.fspath(path)
    data = read_json_file(p, what="plan", max_bytes=MAX_PLAN_BYTES)
    if isinstance(data, Mapping) and "nodes" not in data and isinstance(data.get("plan"), Mapping):
        data = data["plan"]
    try:
        return plan_from_dict(data)
    except BeliefPlanError as exc:
        raise ParseError(str(exc), path=p) from None
