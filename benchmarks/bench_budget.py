"""Does ``time_budget`` keep its promise?  Seconds taken against the budget, and the bound (issue 9).

For problems whose full search takes far longer than the budget, this plans
with budgets of 0.01, 0.1 and 1 s and prints the wall time of the whole
``beliefplan.plan`` call, its ratio to the budget (the promise: at most 1.1),
whether the budget stopped the search, and ``plan.bound`` (finite wherever the
problem's value bounds are).  Each call is repeated; the worst ratio is shown.

Run: ``python benchmarks/bench_budget.py [--repeats 3]``.
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

import beliefplan

#: (domain, parameters, horizon far beyond what the budget allows)
CASES: tuple[tuple[str, dict[str, Any], int], ...] = (
    ("tiger-reset", {}, 3000),
    ("tiger", {}, 400),
    ("two-box", {}, 6),
    ("corridor", {}, 8),
    ("light-dark", {}, 8),
)
BUDGETS = (0.01, 0.1, 1.0)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    print("| domain | h | budget s | worst s | worst / budget | stopped | E[cost] | bound |")
    print("|---|---|---|---|---|---|---|---|")
    for name, params, h in CASES:
        problem = beliefplan.make(name, **params)
        beliefplan.plan(problem, horizon=2)  # warm-up: imports and per-problem caches
        for budget in BUDGETS:
            worst, plan = 0.0, None
            for _ in range(args.repeats):
                t = time.perf_counter()
                plan = beliefplan.plan(problem, horizon=h, time_budget=budget)
                worst = max(worst, time.perf_counter() - t)
            assert plan is not None
            bound = f"{plan.bound:.4g}" if math.isfinite(plan.bound) else "inf"
            print(f"| {name} | {h} | {budget:g} | {worst:.4f} | {worst / budget:.2f} | "
                  f"{plan.stats.budget_exhausted} | {plan.expected_cost:.6g} | {bound} |", flush=True)


if __name__ == "__main__":
    main()
