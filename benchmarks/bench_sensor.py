"""The core's linear-Gaussian sensor: its scalar fast path against the matrix path, and the domains' plans.

Side by side in one run (interleaved repeats):

* one look predicted at 2000 distinct beliefs (no cache hits), by the
  matrix path of :class:`beliefplan.LinearGaussianMeasurement` (``H`` given
  as a 1 x 1 matrix: filterpy's update, as the core computed every look
  before) and by its scalar fast path (``H`` the identity), with both bin
  rules; the outcomes are checked equal to the bit;
* the corridor's looks through its sensor (``problem.outcomes``) at the same
  beliefs, and the default plans of the corridor and of light-dark
  (horizon 3), whose sensors are the core's.

Run it in two checkouts to compare a domain's own sensor with the core's:
``python benchmarks/bench_sensor.py [quick|full]`` prints the figures (the
corridor's looks and plans are the columns that compare across checkouts).
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import Any

if __name__ == "__main__":  # a script of the checkout: `benchmarks` is not installed, its parent is the root
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

import beliefplan  # noqa: E402
from benchmarks.timing import measure, paired_ratio  # noqa: E402

#: Beliefs per timed call, and repeats, per profile.
SIZES = {"quick": (500, 5), "full": (2000, 15)}


def _beliefs(n: int, seed: int = 0) -> list[beliefplan.GaussianBelief]:
    rng = np.random.default_rng(seed)
    return [beliefplan.GaussianBelief([float(rng.uniform(0.5, 1.5))], [[float(rng.uniform(0.01, 0.3)) ** 2]])
            for _ in range(n)]


def _predict_all(look: beliefplan.LinearGaussianMeasurement, beliefs: list[Any]) -> list[Any]:
    look._cache.clear()  # every belief a miss, every call the same work
    return [look.predict(b) for b in beliefs]


def _same_bits(a: Any, b: Any) -> bool:
    return (a.probabilities.tolist() == b.probabilities.tolist() and a.means.tolist() == b.means.tolist()
            and a.cov.tolist() == b.cov.tolist() and a.edges.tolist() == b.edges.tolist()
            and a.measurements.tolist() == b.measurements.tolist() and a.labels == b.labels)


def run(profile: str = "quick", log: Any = print) -> dict[str, Any]:
    n, repeats = SIZES[profile]
    beliefs = _beliefs(n)
    out: dict[str, Any] = {"beliefs": n, "repeats": repeats}
    for rule, threshold in (("conditional means", None), ("threshold 0.9", 0.9)):
        fast = beliefplan.LinearGaussianMeasurement(0.0225, bins=5, threshold=threshold, name="w")
        matrix = beliefplan.LinearGaussianMeasurement(0.0225, [[1.0]], bins=5, threshold=threshold, name="w")
        looks = {"matrix": matrix, "fast": fast}
        t = measure({k: functools.partial(_predict_all, v, beliefs) for k, v in looks.items()},
                    repeats=repeats, memory=False)
        equal = all(_same_bits(p, q) for p, q in zip(t["matrix"].result, t["fast"].result))
        ratio, lo, hi = paired_ratio(t["matrix"], t["fast"])
        out[rule] = {"matrix_s": t["matrix"].median, "fast_s": t["fast"].median, "ratio": ratio,
                     "equal": equal}
        log(f"{rule:18s}  matrix path {t['matrix'].median * 1e6 / n:7.1f} us/look   fast path "
            f"{t['fast'].median * 1e6 / n:7.1f} us/look   x{ratio:.2f} ({lo:.2f}-{hi:.2f})   "
            f"equal to the bit: {equal}")
    corridor = beliefplan.make("corridor")
    act = corridor.actions(corridor.initial_belief, 0.0)[10]

    def corridor_looks() -> list[Any]:
        look = getattr(corridor.sensor, "look", None)
        if callable(look) and hasattr(look(act.target), "_cache"):
            look(act.target)._cache.clear()
        return [corridor.outcomes(b, 0.0, act) for b in beliefs]

    plans = {
        "corridor looks": corridor_looks,
        "corridor plan h=3": lambda: beliefplan.plan(beliefplan.make("corridor"), horizon=3),
        "light-dark plan h=3": lambda: beliefplan.plan(beliefplan.make("light-dark"), horizon=3),
    }
    t = measure(plans, repeats=max(3, repeats // 3), memory=False)
    for k, tm in t.items():
        per = f"{tm.median * 1e6 / n:7.1f} us/look" if k == "corridor looks" else f"{tm.median:7.3f} s"
        out[k] = tm.median
        log(f"{k:18s}  {per}  (spread {tm.spread[0]:.3g}-{tm.spread[1]:.3g} s)")
    return out


if __name__ == "__main__":
    run(sys.argv[1] if len(sys.argv) > 1 else "quick")
