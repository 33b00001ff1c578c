"""Informed bounds (beliefplan.pomdp.bounds): gaps at the start belief and build times.

For tiger, tiger-reset and every ``domains/data/*.pomdp`` file, at a few
horizons: the exact value (exhaustive planner), the QMDP and FIB lower bounds,
the blind-policy upper bound, the gap ``upper - lower`` and the seconds to
build the bounds; then build times for long horizons and for random dense
POMDPs of 20-100 states.

Runnable alone: ``python benchmarks/bench_bounds.py [quick]``.
"""

from __future__ import annotations

import functools
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import beliefplan
from beliefplan.pomdp.bounds import bounds_for, informed_bounds

HORIZONS = (1, 2, 4, 6, 8)
DATA = Path(__file__).resolve().parents[1] / "domains" / "data"


def _problems() -> list[tuple[str, Any]]:  # (name, DiscretePOMDP)
    from domains.pomdp_file import read_pomdp

    out = [("tiger", beliefplan.make("tiger")), ("tiger-reset", beliefplan.make("tiger-reset"))]
    for path in sorted(DATA.glob("*.pomdp")):
        out.append((path.name, read_pomdp(path)))
    return out


def _timed(fn: Callable[[], Any], repeat: int = 3) -> tuple[float, Any]:
    best, res = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = fn()
        best = min(best, time.perf_counter() - t0)
    return best, res


def gaps(horizons: tuple[int, ...] = HORIZONS) -> None:
    print(f"{'problem':<22}{'h':>4}{'qmdp':>11}{'fib':>11}{'exact':>11}{'upper':>11}"
          f"{'gap':>10}{'fib-gap':>10}{'build ms':>10}")
    for name, p in _problems():
        b = p.initial_belief.probs
        for h in horizons:
            t_f, fib = _timed(functools.partial(bounds_for, p, h))
            qmdp = bounds_for(p, h, method="qmdp")
            v = beliefplan.plan(p, horizon=h, hill_climb=False).expected_cost
            lo_q, lo, up = qmdp.lower(b, h), fib.lower(b, h), fib.upper(b, h)
            assert lo_q <= lo + 1e-9 and lo <= v + 1e-9 and v <= up + 1e-9, (name, h, lo_q, lo, v, up)
            print(f"{name:<22}{h:>4}{lo_q:>11.4f}{lo:>11.4f}{v:>11.4f}{up:>11.4f}"
                  f"{up - lo:>10.4f}{v - lo:>10.4f}{1e3 * t_f:>10.2f}")


def long_horizons() -> None:
    print("\nlong horizons (build time; levels stored until the iteration converges)")
    for name, p in _problems():
        for h in (100, 2000):
            t, bb = _timed(functools.partial(bounds_for, p, h))
            b = p.initial_belief.probs
            print(f"{name:<22} h={h:<5} {1e3 * t:8.2f} ms  levels lower/upper "
                  f"{len(bb.lower_vectors) - 1}/{len(bb.upper_vectors) - 1}  "
                  f"bounds at start [{bb.lower(b, h):.4f}, {bb.upper(b, h):.4f}]")


def random_dense(sizes: tuple[int, ...] = (20, 50, 100), horizon: int = 10) -> None:
    print(f"\nrandom dense POMDPs, A=4, Z=8, horizon {horizon}, g=0.95, with 3 decisions (K=3) or none")
    rng = np.random.default_rng(0)
    for n in sizes:
        for k in (3, 0):
            a, z = 4, 8
            arrays = (
                rng.dirichlet(np.ones(n), size=(a, n)),  # T
                rng.dirichlet(np.ones(z), size=(a, n)),  # O
                rng.uniform(0, 10, size=(a, n)),  # C
                rng.uniform(-20, 50, size=(k, n)) if k else None,  # D
            )
            b = np.full(n, 1.0 / n)
            row = []
            for method in ("qmdp", "fib"):
                t, bb = _timed(functools.partial(informed_bounds, *arrays, 0.95, horizon, method=method))
                t_q, _ = _timed(functools.partial(bb.lower, b, horizon), repeat=200)
                lo, up = bb.lower(b, horizon), bb.upper(b, horizon)
                row.append(f"{method} {1e3 * t:6.2f} ms [{lo:8.3f}, {up:8.3f}]")
            print(f"S={n:<4} K={k}  " + "   ".join(row) + f"   lower() query {1e6 * t_q:.1f} us, "
                  f"{bb.upper_vectors[-1].shape[0]} upper vectors")


def main(argv: list[str]) -> None:
    quick = "quick" in argv
    gaps((1, 2, 4) if quick else HORIZONS)
    long_horizons()
    random_dense((20, 50) if quick else (20, 50, 100))


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    main(sys.argv[1:])
