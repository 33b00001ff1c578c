"""The core's linear-Gaussian sensor: its scalar fast path against the matrix path, and the domains' plans.

Side by side in one run (interleaved repeats):

* one look predicted at 2000 distinct beliefs (no cache hits), by the
  matrix path of :class:`beliefplan.LinearGaussianMeasurement` (``H`` given
  as a 1 x 1 matrix: filterpy's update, as the core computed every look
  before) and by its scalar fast path (``H`` the identity), with both bin
  rules; the outcomes are checked equal to the bit;
* the corridor's looks through its sensor (the core's ``LinearGaussianSensor``,
  ``problem.outcomes``) at the same beliefs, against the corridor's own
  sensor it replaced (``WidthSensor.outcomes`` of commit 536d76f, kept here
  as :func:`width_sensor_outcomes`, the same arithmetic, whose outcomes are
  checked equal);
* the default plans of the corridor and of light-dark (horizon 3), whose
  sensors are the core's.

``python benchmarks/bench_sensor.py [quick|full]``.
"""

from __future__ import annotations

import functools
import math
import sys
from pathlib import Path
from typing import Any, cast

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


def width_sensor_outcomes(belief: Any, action: Any, r: float, bin_probs: Any, bin_means: Any,
                          inner_edges: Any) -> list[Any]:
    """The outcomes of a corridor look as the corridor's own ``WidthSensor`` made them (before issue 20)."""
    from beliefplan import Condition, GaussianBelief, Outcome

    mu, var = float(belief.mean[0]), float(belief.cov[0, 0])
    # numpy scalars, indexed below as 0-d arrays ([..., None]), which numpy's stubs do not describe
    mu_: Any = np.float64(mu)
    var_: Any = np.float64(var)
    r_: Any = np.float64(r)
    zs = mu_[..., None] + np.sqrt(var_ + r_)[..., None] * bin_means
    gain = var_ * (1.0 / (var_ + r_))
    z0 = zs[..., 0]
    first = mu_ + gain * (z0 - mu_)
    post = ((1.0 - gain) * var_) * (1.0 - gain) + (gain * r_) * gain
    means = first[..., None] + (zs - z0[..., None]) * (post * (1.0 / r_))[..., None]
    cov = np.array([[float(post)]])
    a = var * (1.0 / (var + r))
    ends = (-math.inf, *(mu + math.sqrt(a * (var + r) * a) * inner_edges).tolist(), math.inf)
    conds = [Condition.interval("w", ends[k], ends[k + 1], unit="m") for k in range(len(ends) - 1)]
    return [Outcome(p, GaussianBelief._trusted(m, cov, belief.key_decimals), action.target,
                    f"bin{k} w~{m:.4f}", c)
            for k, (p, m, c) in enumerate(zip(bin_probs.tolist(), means.tolist(), conds))]


def _same_bits(a: Any, b: Any) -> bool:
    return (a.probabilities.tolist() == b.probabilities.tolist() and a.edges.tolist() == b.edges.tolist()
            and [p.mean.tolist() for p in a.beliefs] == [p.mean.tolist() for p in b.beliefs]
            and [p.cov.tolist() for p in a.beliefs] == [p.cov.tolist() for p in b.beliefs]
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
    from domains.corridor.problem import Corridor

    corridor = beliefplan.make("corridor")
    sensor = corridor.sensor
    assert isinstance(corridor, Corridor) and isinstance(sensor, beliefplan.LinearGaussianSensor)
    act = corridor.actions(corridor.initial_belief, 0.0)[10]
    r = corridor.noise_sd(cast(float, act.target)) ** 2
    bin_probs, bin_means = beliefplan.beliefs.discretize_normal(0.0, 1.0, corridor.bins)
    inner = beliefplan.beliefs.normal_bin_edges(corridor.bins)[1:-1]

    def core_looks() -> list[Any]:
        sensor.look(act.target)._cache.clear()  # every belief a miss
        return [corridor.outcomes(b, 0.0, act) for b in beliefs]

    def own_looks() -> list[Any]:
        return [width_sensor_outcomes(b, act, r, bin_probs, bin_means, inner) for b in beliefs]

    t = measure({"WidthSensor": own_looks, "core": core_looks}, repeats=repeats, memory=False)
    same = all([(o.probability, o.belief, o.condition) for o in p] == [(o.probability, o.belief, o.condition)
                                                                        for o in q]
               and all(o.belief.mean.tolist() == w.belief.mean.tolist() for o, w in zip(p, q))
               for p, q in zip(t["WidthSensor"].result, t["core"].result))
    ratio, lo, hi = paired_ratio(t["WidthSensor"], t["core"])
    out["corridor looks"] = {"own_s": t["WidthSensor"].median, "core_s": t["core"].median, "ratio": ratio,
                             "equal": same}
    log(f"{'corridor looks':18s}  its WidthSensor {t['WidthSensor'].median * 1e6 / n:7.1f} us/look   "
        f"the core's {t['core'].median * 1e6 / n:7.1f} us/look   x{ratio:.2f} ({lo:.2f}-{hi:.2f})   "
        f"equal to the bit: {same}")

    plans = {
        "corridor plan h=3": lambda: beliefplan.plan(beliefplan.make("corridor"), horizon=3),
        "light-dark plan h=3": lambda: beliefplan.plan(beliefplan.make("light-dark"), horizon=3),
    }
    t = measure(plans, repeats=max(3, repeats // 3), memory=False)
    for k, tm in t.items():
        out[k] = tm.median
        log(f"{k:18s}  {tm.median:7.3f} s  (spread {tm.spread[0]:.3g}-{tm.spread[1]:.3g} s)")
    return out


if __name__ == "__main__":
    run(sys.argv[1] if len(sys.argv) > 1 else "quick")
