"""Two-box benchmark: the full planner against exhaustive DP on the same grid.

Full = hill-climbing + memoization + branch-and-bound (the defaults);
exhaustive = every grid point at every stage, no memo, no pruning of any kind
(the exact optimum of eq. 3).  Both run in one process on the same problem
(same first stereo pair, same exclusion areas), side by side A B A B, and the
grid spacing is halved to show how each grows.  The last columns give the
optimum found by branch-and-bound without hill-climbing (exact, and cheap
enough on every grid) and what hill-climbing lost against it.

Run ``python benchmarks/bench_two_box.py [--horizon H] [--spacings 0.5,0.25,0.125]
[--repeats R] [--max-exhaustive-seconds S]``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

import beliefplan
from domains.two_box import make_two_box

FULL: dict[str, Any] = {}
EXHAUSTIVE = {"hill_climb": False, "memoize": False, "branch_and_bound": False}
#: Every viewpoint at every stage but with memo and branch-and-bound: exact (the bounds are
#: admissible) and cheap, so it measures what hill-climbing loses where exhaustive DP is too slow.
EXACT_BNB = {"hill_climb": False}


def run(problem, horizon, opts):
    t0 = time.perf_counter()
    p = beliefplan.plan(problem, horizon=horizon, **opts)
    return time.perf_counter() - t0, p


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizon", type=int, default=3)
    ap.add_argument("--spacings", default="0.5,0.25,0.125")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--max-exhaustive-seconds", type=float, default=120.0,
                    help="skip exhaustive DP on finer grids once a run took longer than this")
    a = ap.parse_args()
    print(f"two-box, horizon {a.horizon}; medians of {a.repeats} runs (A B A B)")
    hdr = (f"{'spacing':>8} {'points':>6} | {'full s':>8} {'full nodes':>10} {'full acts':>9} "
           f"{'full E':>9} | {'exh s':>8} {'exh nodes':>9} {'exh acts':>9} {'exh E':>9} | "
           f"{'ratio':>7} {'same':>5} {'bound':>6} | {'opt E':>9} {'hill loss':>9}")
    print(hdr)
    print("-" * len(hdr))
    skip = False
    for sp in (float(x) for x in a.spacings.split(",")):
        problem = make_two_box(search_spacing=sp)
        tf, te = [], []
        pf: Any = None
        pe: Any = None
        for _ in range(a.repeats):
            t, pf = run(problem, a.horizon, FULL)
            tf.append(t)
            if not skip:
                t, pe = run(problem, a.horizon, EXHAUSTIVE)
                te.append(t)
        f_med = statistics.median(tf)
        line = (f"{sp:8.4f} {len(problem.all_actions):6d} | {f_med:8.4f} "
                f"{pf.stats.nodes_expanded:10d} {pf.stats.actions_evaluated:9d} "
                f"{pf.expected_cost:9.5f} | ")
        if pe is not None and te:
            e_med = statistics.median(te)
            same = (pf.first_action == pe.first_action
                    and abs(pf.expected_cost - pe.expected_cost) < 1e-9)
            line += (f"{e_med:8.3f} {pe.stats.nodes_expanded:9d} {pe.stats.actions_evaluated:9d} "
                     f"{pe.expected_cost:9.5f} | {e_med / f_med:7.1f} {str(same):>5} "
                     f"{pf.bound:6.2g}")
            if e_med > a.max_exhaustive_seconds:
                skip = True
        else:
            line += f"{'(skipped)':>39} | {'':>7} {'':>5} {pf.bound:6.2g}"
        _, po = run(problem, a.horizon, EXACT_BNB)
        line += f" | {po.expected_cost:9.5f} {pf.expected_cost - po.expected_cost:9.2g}"
        print(line, flush=True)
        pe = None


if __name__ == "__main__":
    main()
