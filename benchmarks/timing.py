"""Side-by-side timing: interleaved repeats, their spread, and paired ratios.

Timing follows one rule so that ratios hold on a noisy machine: everything
compared is measured side by side in the same run, interleaved (A B A B ...),
after one untimed warm-up call each, with ``time.perf_counter`` in-process;
the tables give the median and the spread (min-max) of the repeats, and a
ratio is the median of the per-repeat ratios.  Peak memory comes from a
separate :mod:`tracemalloc` run (tracing slows the code, so it is never timed).
"""

from __future__ import annotations

import gc
import math
import statistics
import time
import tracemalloc
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Timing", "measure", "paired_ratio"]


@dataclass
class Timing:
    """Repeated wall-clock timings of one callable, its peak memory and its last result."""

    samples: list[float]
    peak_kib: float | None
    result: Any = field(repr=False, default=None)

    @property
    def median(self) -> float:
        return statistics.median(self.samples)

    @property
    def spread(self) -> tuple[float, float]:
        return (min(self.samples), max(self.samples))

    def as_dict(self) -> dict[str, Any]:
        return {"median_s": self.median, "min_s": self.spread[0], "max_s": self.spread[1],
                "samples_s": list(self.samples), "peak_kib": self.peak_kib}


def _time_once(fn: Callable[[], Any]) -> tuple[float, Any]:
    gc.collect()
    t0 = time.perf_counter()
    r = fn()
    return time.perf_counter() - t0, r


def _peak_memory(fn: Callable[[], Any]) -> float:
    gc.collect()
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1] / 1024.0
    finally:
        tracemalloc.stop()


def measure(
    fns: dict[str, Callable[[], Any]],
    *,
    repeats: int,
    slow_seconds: float = math.inf,
    warmup: bool = True,
    memory: bool = True,
) -> dict[str, Timing]:
    """Time the callables side by side: warm-up, then ``repeats`` interleaved rounds.

    A callable whose warm-up takes longer than ``slow_seconds`` is not timed
    again: its warm-up is its only sample (and its memory is not traced), so
    that a slow reference cannot eat the budget; the table says ``n=1``.
    """
    samples: dict[str, list[float]] = {k: [] for k in fns}
    results: dict[str, Any] = {}
    slow: set[str] = set()
    if warmup:
        for k, fn in fns.items():
            dt, results[k] = _time_once(fn)
            if dt > slow_seconds:
                slow.add(k)
                samples[k].append(dt)
    for _ in range(max(1, repeats)):
        for k, fn in fns.items():
            if k in slow:
                continue
            dt, results[k] = _time_once(fn)
            samples[k].append(dt)
    out = {}
    for k, fn in fns.items():
        peak = _peak_memory(fn) if memory and k not in slow else None
        out[k] = Timing(samples[k], peak, results.get(k))
    return out


def paired_ratio(a: Timing, b: Timing) -> tuple[float, float, float]:
    """``a / b`` as (median, min, max) over paired repeats (falls back to medians)."""
    n = min(len(a.samples), len(b.samples))
    if n == 0:
        return (math.nan, math.nan, math.nan)
    pairs = [x / y for x, y in zip(a.samples[-n:], b.samples[-n:]) if y > 0]
    if not pairs or len(a.samples) != len(b.samples):
        r = a.median / b.median if b.median > 0 else math.inf
        return (r, r, r)
    return (statistics.median(pairs), min(pairs), max(pairs))
