"""Hill-climbing against exhaustive branch-and-bound on the viewpoint domains (issue 9).

For two-box, corridor and light-dark at their default horizons, and at a few
parameter values each, this plans three ways in one process, interleaved
(A B C A B C ...), after a warm-up, each call on a freshly built problem:
exhaustive with branch-and-bound (the
default), hill-climbing with branch-and-bound, and hill-climbing without it
(optional: ``--no-bnb-climb``, slow on two-box).  It prints nodes, actions
evaluated, median seconds, the ratio of medians, and whether each option found
the exhaustive optimum (to 1e-9).

Run: ``python benchmarks/bench_hill_climb.py [--repeats 3] [--no-bnb-climb]``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

import beliefplan

CASES: tuple[tuple[str, dict[str, Any]], ...] = (
    ("two-box", {}),
    ("two-box", {"robot_width": 0.615}),
    ("two-box", {"robot_width": 0.62}),
    ("corridor", {}),
    ("corridor", {"robot_width": 0.8}),
    ("corridor", {"robot_width": 0.95}),
    ("light-dark", {}),
)


def run(problem: Any, h: int, options: dict[str, Any]) -> tuple[float, Any]:
    t = time.perf_counter()
    plan = beliefplan.plan(problem, horizon=h, **options)
    return time.perf_counter() - t, plan


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-bnb-climb", action="store_true", help="also time hill-climbing without B&B")
    args = ap.parse_args(argv)
    configs = {"exhaustive+B&B (default)": {"hill_climb": False}, "climb+B&B": {"hill_climb": True}}
    if args.no_bnb_climb:
        configs["climb, no B&B"] = {"hill_climb": True, "branch_and_bound": False}
    print("| domain | params | h | option | E[cost] | optimum? | nodes | actions | s (median) | x default |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, params in CASES:
        # every timed call plans a fresh problem (built untimed), so that no call
        # profits from the caches a domain fills while planning
        h = beliefplan.make(name, **params).default_horizon
        times: dict[str, list[float]] = {c: [] for c in configs}
        plans: dict[str, Any] = {}
        for o in configs.values():  # warm-up (first imports, module-level caches)
            run(beliefplan.make(name, **params), h, o)
        for _ in range(args.repeats):
            for c, o in configs.items():
                t, plans[c] = run(beliefplan.make(name, **params), h, o)
                times[c].append(t)
        base = statistics.median(times["exhaustive+B&B (default)"])
        opt = plans["exhaustive+B&B (default)"].expected_cost
        label = ", ".join(f"{k}={v}" for k, v in params.items()) or "defaults"
        for c in configs:
            p, med = plans[c], statistics.median(times[c])
            same = "yes" if abs(p.expected_cost - opt) <= 1e-9 else f"no (+{p.expected_cost - opt:.4g})"
            print(f"| {name} | {label} | {h} | {c} | {p.expected_cost:.6f} | {same} | "
                  f"{p.stats.nodes_expanded} | {p.stats.actions_evaluated} | {med:.4f} | {med / base:.2f} |",
                  flush=True)


if __name__ == "__main__":
    main()
