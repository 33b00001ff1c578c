"""Planning many situations, serially or on a :mod:`dask.distributed` cluster.

:func:`plan_situation` is the task: it builds one problem from its own
parameters (``beliefplan.make(domain, **params)``; the two-box domain renders
and matches its own stereo pair) and plans it, and returns the row of
:mod:`beliefplan.sweeps.store`.  It never raises for a problem that cannot be
built or planned: the error is the row's.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

from .store import error_row, situation_id

__all__ = ["plan_situation"]


def plan_situation(domain: str, params: Mapping[str, Any], *, scenario: str | None = None,
                   horizon: int | None = None) -> dict[str, Any]:
    """Build ``domain`` with ``params`` and plan it: one row of a sweep (:data:`~.store.ROW_FIELDS`).

    Parameters
    ----------
    domain : str
        A registered domain name.
    params : mapping
        Keyword parameters of :func:`beliefplan.make`.
    scenario : str, optional
        Passed to ``make`` as ``scenario=`` where given.
    horizon : int, optional
        Default: the problem's ``default_horizon`` (3 if it has none).

    Returns
    -------
    dict
        With ``status="ok"`` and the plan, or ``status="error"`` and
        ``error="<Type>: <message>"`` if building or planning raised an
        ``Exception`` (``KeyboardInterrupt`` is not caught).  ``seconds``
        covers both building and planning.

    Examples
    --------
    >>> row = plan_situation("tiger", {"accuracy": 0.85}, horizon=2)
    >>> row["status"], row["first_action"], row["pattern"]
    ('ok', 'listen', 'listen -> {hear-left: open-right; else: open-left}')
    >>> plan_situation("tiger", {"accuracy": 2})["error"]  # doctest: +ELLIPSIS
    'InvalidProblem: ...accuracy...'
    """
    from ..planner import plan
    from ..registry import make
    from .patterns import pattern

    params = dict(params)
    sid = situation_id(domain, params, scenario=scenario, horizon=horizon)
    start = time.perf_counter()
    try:
        kwargs = dict(params)
        if scenario is not None:
            kwargs["scenario"] = scenario
        problem = make(domain, **kwargs)
        h = horizon if horizon is not None else getattr(problem, "default_horizon", 3)
        result = plan(problem, horizon=h).compress()
        first = result.first_action
        row = {"id": sid, "params": params, "status": "ok", "error": None,
               "expected_cost": float(result.expected_cost),
               "first_action": None if first is None else first.name,
               "pattern": pattern(result), "seconds": 0.0, "nodes": int(result.stats.nodes_expanded),
               "plan": result.to_dict()}
    except Exception as exc:
        return error_row(sid, params, exc, seconds=time.perf_counter() - start)
    row["seconds"] = time.perf_counter() - start
    return row
