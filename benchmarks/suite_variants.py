"""beliefplan against its own baselines: the planner's reductions, one at a time, on every domain.

Variants, cumulative in the order of the paper's section IV:

* ``exhaustive`` -- the recurrence of eq. 3 with no reduction
  (``memoize=False, hill_climb=False, branch_and_bound=False, prune_below=0``);
* ``+memo`` -- the transposition table;
* ``+memo+hill`` -- hill-climbing over the viewpoint graph at each DP stage;
* ``+memo+hill+prune p`` -- outcome branches under probability ``p`` not expanded;
* ``+memo+hill+B&B`` -- ``+memo+hill`` and branch-and-bound;
* ``full`` -- the library's defaults: memoization and branch-and-bound, and
  hill-climbing only where the domain turns it on (``Problem.default_hill_climb``;
  none of the shipped domains does).

Each domain is planned at the largest horizon (up to the profile's cap) whose
exhaustive search finishes within the profile's budget, so that the ratios
are taken against a real exhaustive run.  A domain that is not registered
(``two-box`` may land later) is skipped with a note.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import beliefplan
from beliefplan.errors import UnknownDomain
from benchmarks.suites import Context
from benchmarks.timing import measure, paired_ratio

NAME = "variants"
TITLE = "Planner variants on every registered domain"

EXHAUSTIVE: dict[str, Any] = dict(memoize=False, hill_climb=False, branch_and_bound=False, prune_below=0.0)
VARIANTS: dict[str, dict[str, Any]] = {
    "exhaustive": EXHAUSTIVE,
    "+memo": dict(EXHAUSTIVE, memoize=True),
    "+memo+hill": dict(EXHAUSTIVE, memoize=True, hill_climb=True),
    "+memo+hill+prune 0.01": dict(EXHAUSTIVE, memoize=True, hill_climb=True, prune_below=0.01),
    "+memo+hill+prune 0.05": dict(EXHAUSTIVE, memoize=True, hill_climb=True, prune_below=0.05),
    "+memo+hill+prune 0.2": dict(EXHAUSTIVE, memoize=True, hill_climb=True, prune_below=0.2),
    "+memo+hill+B&B": dict(memoize=True, hill_climb=True, branch_and_bound=True, prune_below=0.0),
    "full": dict(memoize=True, branch_and_bound=True, prune_below=0.0),
}


def make_domain(name: str) -> beliefplan.Problem | None:
    """The registered domain, or ``None`` if it is not (yet) registered."""
    try:
        return beliefplan.make(name)
    except UnknownDomain:
        return None


def choose_horizon(problem: beliefplan.Problem, budget: float, cap: int, log: Any) -> int:
    """Largest horizon <= ``cap`` whose exhaustive search finishes within ``budget`` seconds."""
    best = 1
    last = 0.0
    for h in range(1, cap + 1):
        if h > 1 and last * 3.0 > budget:  # the next one would not fit: stop before trying
            break
        r = beliefplan.plan(problem, horizon=h, time_budget=budget, **EXHAUSTIVE)
        if r.stats.budget_exhausted:
            break
        best, last = h, r.stats.seconds
    log(f"[variants] {problem.name}: horizon {best} (exhaustive {last:.3g} s)")
    return best


def run(ctx: Context) -> dict[str, Any]:
    prof = ctx.profile
    tables, notes, data = [], [], {}
    headline = []
    for dom in prof.domains:
        problem = make_domain(dom)
        if problem is None:
            notes.append(f"`{dom}` is not registered in this installation: skipped.")
            continue
        h = choose_horizon(problem, prof.exhaustive_budget, prof.max_horizon, ctx.log)
        fns: dict[str, Callable[[], Any]] = {
            k: functools.partial(beliefplan.plan, problem, horizon=h, **kw) for k, kw in VARIANTS.items()}
        t = measure(fns, repeats=prof.repeats, slow_seconds=prof.slow_seconds)
        ex = t["exhaustive"]
        exr = ex.result
        rows = []
        dom_data: dict[str, Any] = {"horizon": h, "variants": {}}
        for k, tm in t.items():
            r = tm.result
            ratio = paired_ratio(tm, ex)
            node_ratio = r.stats.nodes_expanded / max(1, exr.stats.nodes_expanded)
            rows.append([k, r.stats.nodes_expanded, r.stats.actions_evaluated, tm.median,
                         f"{tm.spread[0]:.3g}-{tm.spread[1]:.3g}", tm.peak_kib, r.expected_cost,
                         r.expected_cost - exr.expected_cost, r.bound, r.first_action.name if
                         r.first_action else None, node_ratio, ratio[0]])
            dom_data["variants"][k] = {"nodes": r.stats.nodes_expanded, "expected_cost": r.expected_cost,
                                       "bound": r.bound, "stats": r.stats.as_dict(),
                                       "time_ratio": ratio, "node_ratio": node_ratio, **tm.as_dict()}
        full = dom_data["variants"]["full"]
        headline.append(f"`{dom}` (h={h}): full planner {1 / full['time_ratio'][0]:.1f}x faster than "
                        f"exhaustive DP, {full['node_ratio']:.3g}x the nodes, cost "
                        f"{full['expected_cost']:.6g} vs {exr.expected_cost:.6g}")
        tables.append({
            "title": f"{dom}, horizon {h}",
            "columns": ["variant", "nodes", "actions evaluated", "seconds", "spread", "peak KiB",
                        "expected cost", "cost - exhaustive", "bound", "first action",
                        "nodes / exhaustive", "time / exhaustive"],
            "rows": rows,
        })
        data[dom] = dom_data
        ctx.log(f"[variants] {dom}: exhaustive {ex.median:.3g} s, full {t['full'].median:.3g} s")
    if headline:
        notes.insert(0, "Headline ratios: " + "; ".join(headline) + ".")
    notes.append("Expected costs are the planner's own (costs; negative rewards for tiger-reset). "
                 "Hill-climbing may miss the optimum and its loss is not in `bound`; pruning's "
                 "loss is.")
    return {"tables": tables, "notes": notes, "data": data}
