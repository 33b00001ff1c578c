"""Choose LDH matcher settings on synthetic pairs, then score the choices on the motorcycle pair.

Run ``python benchmarks/studies/stereo/select_match_options.py`` from the repository root
(``--pairs N``, ``--test-pairs N``, ``--json PATH``).  Data: the random
rectified pairs of :func:`sensors.stereo.synthetic.synthetic_pair` (exact
ground truth), seeds ``0 .. N-1`` to select on and seeds ``1000 .. 1000+M-1``
to check a choice on; none is the motorcycle pair.  The score of a setting on
a set of pairs is ``(rate, correct)``: ``correct`` features whose top
hypothesis is within 1 px of the truth, and ``rate`` their share of the scored
features, pooled (a feature without a hypothesis counts as a miss, as in
:mod:`benchmarks.studies.stereo.validate`).  Two rules, each fixed before its results
were seen:

1. *rate*: the candidate test's two thresholds, ``contrast_tol`` in
   :data:`CONTRAST_TOLS` and ``angle_tol`` in :data:`ANGLE_TOLS_DEG` (every
   other option at its default); the setting of the highest rate (on an exact
   tie the one nearer the defaults).  It printed its motorcycle figures, and
   they showed the flaw of the rule: a stricter test has fewer features (a left
   edge without a candidate is not one), those it drops are more often wrong,
   so the rate rises all the way to the grid's corner while the correct
   features fall;
2. *dominance* (written after rule 1's results): a coordinate search from
   the defaults over every threshold of :class:`~sensors.stereo.MatchOptions`
   (:data:`SEARCH`): for each option in turn, of its values whose score
   dominates the current one (rate and correct both at least as high, one of
   them higher) the one of the highest rate is taken; rounds until none
   changes (at most :data:`ROUNDS`).  A setting it takes is better on both
   counts, so it cannot gain by dropping features.

Only after both choices, the defaults and the choices are scored on the check
pairs, on the motorcycle pair and on its mirror image, once.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))  # the checkout: sensors and benchmarks

from sensors.stereo import MatchOptions, match  # noqa: E402
from sensors.stereo.synthetic import synthetic_pair  # noqa: E402

#: The relative contrast differences tried (the default is 0.35).
CONTRAST_TOLS = (0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5)
#: The gradient direction differences tried, degrees (the default is 20).
ANGLE_TOLS_DEG = (10.0, 15.0, 20.0, 25.0, 30.0)
#: First seed of the check pairs.
CHECK_SEED = 1000
#: Rule 2's values of each option (the default among them).
SEARCH: dict[str, tuple[Any, ...]] = {
    "contrast_tol": CONTRAST_TOLS,
    "angle_tol": tuple(math.radians(a) for a in ANGLE_TOLS_DEG),
    "min_contrast": (10.0, 15.0, 20.0, 25.0, 30.0),
    "max_slant": tuple(math.radians(a) for a in (45.0, 60.0, 70.0)),
    "blur_sigma": (0.5, 0.8, 1.0, 1.2),
    "window": ((9, 15), (13, 21), (17, 25), (21, 31)),
    "bin_fraction": (0.1, 0.2, 0.3),
    "min_cluster_fraction": (0.2, 0.3, 0.4, 0.5),
    "min_cluster_votes": (1, 2, 3, 5),
    "max_gap": (0, 1, 2),
    "candidate_tolerance": (0, 1, 2),
}
#: Rule 2's largest number of rounds.
ROUNDS = 4


def score(left: np.ndarray, right: np.ndarray, truth: np.ndarray, opt: MatchOptions) -> tuple[int, int]:
    """``(correct, scored)``: features with a top hypothesis within 1 px of a finite truth; with a truth."""
    res = match(left, right, options=opt, threads=1)
    t = truth[res.rows, res.cols]
    scored = np.isfinite(t)
    with np.errstate(invalid="ignore"):
        ok = np.abs(res.top_disparity - t) <= 1.0
    return int((ok & scored).sum()), int(scored.sum())


Setting = tuple[tuple[str, Any], ...]  # the options changed from the defaults, sorted


def setting(**changes: Any) -> Setting:
    """A setting as a hashable key: the changed options, without those at their default."""
    d = MatchOptions()
    return tuple(sorted((k, v) for k, v in changes.items() if getattr(d, k) != v))


def describe(s: Setting) -> str:
    parts = []
    for k, v in s:
        if k in ("angle_tol", "max_slant"):
            parts.append(f"{k}={math.degrees(v):g} deg")
        else:
            parts.append(f"{k}={v}")
    return ", ".join(parts) or "defaults"


class Scorer:
    """The ``(rate, correct, features)`` of settings on a list of pairs, each setting scored once."""

    def __init__(self, pairs: list[tuple[np.ndarray, np.ndarray, np.ndarray, tuple[int, int]]]):
        self.pairs = pairs
        self.memo: dict[Setting, tuple[float, int, int]] = {}

    def __call__(self, s: Setting) -> tuple[float, int, int]:
        if s not in self.memo:
            ok = n = 0
            for left, right, truth, rng in self.pairs:
                c, m = score(left, right, truth, MatchOptions(disparity_range=rng, **dict(s)))
                ok += c
                n += m
            self.memo[s] = (ok / max(1, n), ok, n)
        return self.memo[s]


def grid() -> list[Setting]:
    """Rule 1's settings: every ``(contrast_tol, angle_tol)`` of the grid."""
    return [setting(contrast_tol=c, angle_tol=math.radians(a))
            for c in CONTRAST_TOLS for a in ANGLE_TOLS_DEG]


def choose_rate(scorer: Scorer) -> Setting:
    """Rule 1: the highest rate on the grid; on an exact tie the setting nearer the defaults."""
    d = MatchOptions()
    c0 = CONTRAST_TOLS.index(d.contrast_tol)
    a0 = ANGLE_TOLS_DEG.index(round(math.degrees(d.angle_tol), 6))

    def key(s: Setting) -> tuple[float, int]:
        o = MatchOptions(**dict(s))
        steps = abs(CONTRAST_TOLS.index(o.contrast_tol) - c0) + abs(
            ANGLE_TOLS_DEG.index(round(math.degrees(o.angle_tol), 6)) - a0)
        return (-scorer(s)[0], steps)

    return min(grid(), key=key)


def dominates(a: tuple[float, int, int], b: tuple[float, int, int]) -> bool:
    """``a`` scores at least ``b``'s rate and correct count, and more of one of them."""
    return a[0] >= b[0] and a[1] >= b[1] and (a[0] > b[0] or a[1] > b[1])


def choose_dominating(scorer: Scorer, log: list[str] | None = None) -> Setting:
    """Rule 2: the coordinate search from the defaults, taking only dominating changes."""
    current: dict[str, Any] = {}
    for _ in range(ROUNDS):
        changed = False
        for name, values in SEARCH.items():
            here = scorer(setting(**current))
            best, best_score = None, here
            for v in values:
                trial = setting(**{**current, name: v})
                sc = scorer(trial)
                if dominates(sc, here) and (best is None or sc[0] > best_score[0]):
                    best, best_score = v, sc
            if best is not None:
                current[name] = best
                changed = True
                if log is not None:
                    log.append(f"  take {describe(setting(**{name: best}))}: rate {here[0]:.4f} -> "
                               f"{best_score[0]:.4f}, correct {here[1]} -> {best_score[1]}")
        if not changed:
            break
    return setting(**current)


def synthetic_pairs(seeds: range) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, tuple[int, int]]]:
    return [(p.left, p.right, p.disparity, p.disparity_range) for p in map(synthetic_pair, seeds)]


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=32, help="synthetic pairs to select on")
    ap.add_argument("--test-pairs", type=int, default=32, help="synthetic pairs to check the choices on")
    ap.add_argument("--json", metavar="PATH", help="also write the results here")
    args = ap.parse_args(argv)
    sel = Scorer(synthetic_pairs(range(args.pairs)))
    out: dict[str, Any] = {"selection_pairs": args.pairs, "check_pairs": args.test_pairs}
    # rule 1
    best_rate = choose_rate(sel)
    print(f"== rule 1 (rate): within-1-px rate on {args.pairs} synthetic pairs (seeds 0.."
          f"{args.pairs - 1}); rows contrast_tol, columns angle_tol (degrees); features in brackets")
    print("  " + " " * 6 + "".join(f"{a:>18g}" for a in ANGLE_TOLS_DEG))
    for c in CONTRAST_TOLS:
        cells = ""
        for a in ANGLE_TOLS_DEG:
            s = setting(contrast_tol=c, angle_tol=math.radians(a))
            rate, _, n = sel(s)
            cells += f"{rate:>9.4f} [{n:>6d}]" + ("*" if s == best_rate else " ")
        print(f"  {c:<6g}{cells}")
    print(f"  chosen (*): {describe(best_rate)}")
    out["rule1_grid"] = {describe(s): sel(s) for s in grid()}
    # rule 2
    print(f"== rule 2 (dominance): coordinate search on the same {args.pairs} pairs")
    log: list[str] = []
    best_dom = choose_dominating(sel, log)
    for line in log:
        print(line)
    print(f"  chosen: {describe(best_dom)} (settings scored: {len(sel.memo)})")
    out["rule2_log"] = log
    choices = {"defaults": setting(), "rule 1": best_rate, "rule 2": best_dom}
    out["choices"] = {k: describe(v) for k, v in choices.items()}
    print("== scores (rate, correct, features): selection pairs; check pairs (seeds "
          f"{CHECK_SEED}..{CHECK_SEED + args.test_pairs - 1}); the motorcycle pair and its mirror")
    check = Scorer(synthetic_pairs(range(CHECK_SEED, CHECK_SEED + args.test_pairs)))
    from benchmarks.studies.stereo.validate import motorcycle_pair

    real = {}
    for mirror in (False, True):
        left, right, truth = motorcycle_pair(mirror=mirror)
        finite = np.isfinite(truth)
        rng = (max(0, int(math.floor(float(truth[finite].min()))) - 1),
               int(math.ceil(float(truth[finite].max()))) + 1)
        real["motorcycle-mirror" if mirror else "motorcycle"] = Scorer([(left, right, truth, rng)])
    for name, s in choices.items():
        rows = [("selection", sel(s)), ("check", check(s))] + [(k, v(s)) for k, v in real.items()]
        print(f"  {name:8s} ({describe(s)})")
        for where, (rate, ok, n) in rows:
            print(f"    {where:18s} {rate:.4f} ({ok} of {n} features)")
            out[f"{name}|{where}"] = {"rate": rate, "correct": ok, "features": n}
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
    return out


if __name__ == "__main__":
    main()
