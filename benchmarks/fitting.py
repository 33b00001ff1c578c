"""Growth-law fits of measured times: power laws and exponentials, by least squares on logs."""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = ["fit_power", "fit_exponential"]


def _linfit(xs: Sequence[float], ys: Sequence[float]) -> tuple[float, float, float]:
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    if n < 2 or sxx == 0:
        return (math.nan, math.nan, math.nan)
    sxy = sum((x - mx) * (y - my) for x, y in zip(xs, ys))
    slope = sxy / sxx
    icpt = my - slope * mx
    ss_tot = sum((y - my) ** 2 for y in ys)
    ss_res = sum((y - icpt - slope * x) ** 2 for x, y in zip(xs, ys))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else 1.0
    return slope, icpt, r2


def fit_power(xs: Sequence[float], ys: Sequence[float]) -> dict[str, float]:
    """Least-squares fit of ``y = c * x**k`` in log-log: ``{"exponent": k, "r2": ...}``."""
    pts = [(math.log(x), math.log(y)) for x, y in zip(xs, ys) if x > 0 and y > 0]
    if len(pts) < 2:
        return {"exponent": math.nan, "r2": math.nan}
    k, c, r2 = _linfit([p[0] for p in pts], [p[1] for p in pts])
    return {"exponent": k, "coefficient": math.exp(c), "r2": r2}


def fit_exponential(xs: Sequence[float], ys: Sequence[float]) -> dict[str, float]:
    """Fit ``y = c * g**x`` (log-linear): ``{"growth": g, "r2": ...}``."""
    pts = [(float(x), math.log(y)) for x, y in zip(xs, ys) if y > 0]
    if len(pts) < 2:
        return {"growth": math.nan, "r2": math.nan}
    k, c, r2 = _linfit([p[0] for p in pts], [p[1] for p in pts])
    return {"growth": math.exp(k), "coefficient": math.exp(c), "r2": r2}
