"""Core speed benchmark: memoization on tiger-reset, and the largest horizon solved in a budget.

Side by side in one run (interleaved repeats), for tiger-reset horizons 1 to
10: decision nodes expanded and seconds with and without the transposition
table (both exact: hill-climbing has no graph here, branch-and-bound and
pruning are off in both).  The search without memoization grows by about 4x
per horizon (every listen has two outcomes, every door one), so it stops where
one call is predicted to exceed the profile's budget; the table says where.
Then the largest horizon the default planner (memoization and
branch-and-bound) solves within the budget (10 s in the full suite), found by
doubling and bisection.

Runnable alone: ``python benchmarks/bench_core.py [quick|full]``, or as the
runner suite ``core``.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

if __name__ == "__main__":  # a script of the checkout: `benchmarks` is not installed, its parent is the root
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import beliefplan  # noqa: E402
from benchmarks.profiles import PROFILES  # noqa: E402
from benchmarks.suites import Context  # noqa: E402
from benchmarks.timing import measure, paired_ratio  # noqa: E402

NAME = "core"
TITLE = "Core speed: memoization on tiger-reset"


def _solve(problem: beliefplan.Problem, h: int, memoize: bool) -> Any:
    return beliefplan.plan(problem, horizon=h, memoize=memoize, hill_climb=False,
                           branch_and_bound=False)


def largest_horizon(problem: beliefplan.Problem, budget: float, log: Any = print) -> dict[str, Any]:
    """Largest horizon the default planner (memo + branch-and-bound) finishes within ``budget`` s."""
    def ok(h: int) -> tuple[bool, float]:
        try:
            r = beliefplan.plan(problem, horizon=h, time_budget=budget)
        except RecursionError:
            return False, float("nan")
        return (not r.stats.budget_exhausted and r.stats.seconds <= budget), r.stats.seconds

    good, bad, h = 0, None, 16
    times: dict[int, float] = {}
    while bad is None:
        fine, s = ok(h)
        times[h] = s
        log(f"[core] memoized horizon {h}: {'solved' if fine else 'over budget'} in {s:.2f} s")
        if fine:
            good, h = h, h * 2
        else:
            bad = h
        if h > 1_000_000:
            break
    while bad is not None and bad - good > max(1, good // 50):
        mid = (good + bad) // 2
        fine, s = ok(mid)
        times[mid] = s
        log(f"[core] memoized horizon {mid}: {'solved' if fine else 'over budget'} in {s:.2f} s")
        good, bad = (mid, bad) if fine else (good, mid)
    return {"budget_s": budget, "largest_horizon": good, "first_failing": bad,
            "seconds_at_largest": times.get(good), "tried": times}


def run(ctx: Context) -> dict[str, Any]:
    prof = ctx.profile
    problem = beliefplan.make("tiger-reset")
    rows, data = [], []
    nomemo_stopped = None
    last: list[float] = []
    for h in range(1, prof.core_horizons + 1):
        fns: dict[str, Callable[[], Any]] = {"memo": functools.partial(_solve, problem, h, True)}
        # ~4x more nodes per horizon; the measured growth is clamped against timer noise
        growth = min(max(last[-1] / last[-2], 3.0), 6.0) if len(last) >= 2 and last[-2] > 0 else 4.0
        predicted = last[-1] * growth if last else 0.0
        if nomemo_stopped is None and predicted <= prof.core_nomemo_budget:
            fns["no-memo"] = functools.partial(_solve, problem, h, False)
        elif nomemo_stopped is None:
            nomemo_stopped = (h, predicted)
        t = measure(fns, repeats=prof.repeats, slow_seconds=prof.slow_seconds)
        m = t["memo"]
        n = t.get("no-memo")
        if n is not None:
            last.append(n.median)
        ratio = paired_ratio(n, m) if n is not None else (None, None, None)
        rm = m.result
        rn = n.result if n is not None else None
        if rn is not None and abs(rn.expected_cost - rm.expected_cost) > 1e-9:
            raise AssertionError(f"memo changed the value at horizon {h}")
        row = [h, rm.expected_reward, rm.stats.nodes_expanded, rm.stats.memo_hits, m.median,
               f"{m.spread[0]:.3g}-{m.spread[1]:.3g}", m.peak_kib,
               rn.stats.nodes_expanded if rn else None, n.median if n else None,
               (f"{n.spread[0]:.3g}-{n.spread[1]:.3g} (n={len(n.samples)})" if n else "not run"),
               n.peak_kib if n else None, ratio[0]]
        rows.append(row)
        data.append({"horizon": h, "value": rm.expected_reward,
                     "memo": {"nodes": rm.stats.nodes_expanded, "memo_hits": rm.stats.memo_hits,
                              **m.as_dict()},
                     "no_memo": None if n is None else {"nodes": n.result.stats.nodes_expanded,
                                                        **n.as_dict()},
                     "speedup": ratio[0], "speedup_min": ratio[1], "speedup_max": ratio[2]})
        ctx.log(f"[core] h={h}: memo {m.median:.4f} s, no-memo "
                f"{'-' if n is None else f'{n.median:.4f} s'}")
    big = largest_horizon(problem, prof.core_largest_budget, log=ctx.log)
    stop_note = (
        f"Without memoization the search stops at horizon {nomemo_stopped[0] - 1}: horizon "
        f"{nomemo_stopped[0]} was predicted to take {nomemo_stopped[1]:.1f} s per call "
        f"(budget {prof.core_nomemo_budget:g} s)."
        if nomemo_stopped else "Every horizon was also solved without memoization."
    )
    notes = [
        stop_note,
        "Largest tiger-reset horizon solved by the default planner (memo + branch-and-bound) "
        f"within {big['budget_s']:g} s: "
        f"**{big['largest_horizon']}** ({big['seconds_at_largest'] or 0:.2f} s; "
        f"horizon {big['first_failing']} did not finish).",
    ]
    table = {
        "title": "tiger-reset: with and without memoization (exact search, no branch-and-bound)",
        "columns": ["h", "value", "memo nodes", "memo hits", "memo s", "memo spread", "memo KiB",
                    "no-memo nodes", "no-memo s", "no-memo spread", "no-memo KiB", "speed-up"],
        "rows": rows,
    }
    xs = [d["horizon"] for d in data]
    plot = {
        "id": "memo", "title": "tiger-reset: seconds per plan with and without memoization",
        "xlabel": "horizon", "ylabel": "seconds", "logy": True,
        "series": [
            {"label": "memoized", "x": xs, "y": [d["memo"]["median_s"] for d in data]},
            {"label": "no memo", "x": xs,
             "y": [d["no_memo"]["median_s"] if d["no_memo"] else None for d in data]},
        ],
    }
    return {"tables": [table], "notes": notes, "plots": [plot],
            "data": {"horizons": data, "largest": big, "nomemo_stopped": nomemo_stopped}}


if __name__ == "__main__":  # python benchmarks/bench_core.py [quick|full]
    from benchmarks.report import markdown_table

    prof = PROFILES[sys.argv[1] if len(sys.argv) > 1 else "full"]
    res = run(Context(profile=prof, out=Path("."), log=lambda m: print(m, file=sys.stderr)))
    for t in res["tables"]:
        print(f"## {t['title']}\n\n{markdown_table(t)}\n")
    print("\n\n".join(res["notes"]))
