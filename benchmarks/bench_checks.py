"""What the planner's model checks cost: ``plan(check_model=True)`` against ``False``, side by side.

The planner refuses outcome probabilities that are negative, not finite or do
not sum to one, and costs that are not finite (issue 14); ``check_model=False``
skips that.  This times both on the shipped domains that go through the
generic search (finite POMDPs use the vectorized search, whose arrays are
checked once when the model is built), interleaved, and prints the medians and
the paired ratio.

Run from a checkout: ``python benchmarks/bench_checks.py [--repeats 7]``.
"""

from __future__ import annotations

import argparse
import functools
import os
import sys
from typing import Any

if __package__ in (None, ""):  # run as a script: the checkout root is where benchmarks lives
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import beliefplan
from benchmarks.timing import measure, paired_ratio

#: (domain, parameters, horizon)
CASES: tuple[tuple[str, dict[str, Any], int], ...] = (
    ("corridor", {}, 3),
    ("corridor", {"robot_width": 0.95}, 4),
    ("light-dark", {}, 3),
    ("two-box", {}, 3),
    ("tiger", {}, 14),  # through the generic search, to see the checks on many small nodes
)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)
    print("| domain | parameters | h | checks on s | checks off s | on / off (median, min-max) |")
    print("|---|---|---|---|---|---|")
    for name, params, h in CASES:
        problem = beliefplan.make(name, **params)
        run = functools.partial(beliefplan.plan, problem, horizon=h, engine="generic")
        timings = measure({"on": run, "off": functools.partial(run, check_model=False)},
                          repeats=args.repeats, memory=False)
        on, off = timings["on"], timings["off"]
        assert on.result.expected_cost == off.result.expected_cost
        med, lo, hi = paired_ratio(on, off)
        print(f"| {name} | {params or ''} | {h} | {on.median:.4f} | {off.median:.4f} | "
              f"{med:.3f} ({lo:.3f}-{hi:.3f}) |", flush=True)


if __name__ == "__main__":
    main()
