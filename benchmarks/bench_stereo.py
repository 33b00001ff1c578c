"""Benchmark of sensors.stereo: the motorcycle validation and the Fig. 4 map.

Run ``python benchmarks/bench_stereo.py`` from the repository root
(``--repeats N``, ``--json PATH``).  It prints

* the LDH matcher on the Middlebury motorcycle pair (scikit-image) and on its
  mirror image (both images flipped left-right, left and right swapped):
  fraction of features with one hypothesis, fraction whose top hypothesis is
  within 1 px of the truth, ms per pair, and OpenCV StereoSGBM at the same
  pixels, the two matchers timed in turn (LDH, SGBM, LDH, SGBM, ...);
* a side-by-side summary of both pairs: times, their ratio, accuracies, the
  threads of each matcher, why the scored features miss
  (:func:`benchmarks.studies.stereo.validate.miss_breakdown`), and PASS/FAIL against the goal of issue 13
  (LDH no slower than SGBM, top hypothesis within 1 px on at least 85 % of
  the features with known truth);
* beside the defaults, the accuracy of each named preset
  (:data:`sensors.stereo.MATCH_PRESETS`, chosen on synthetic pairs by
  ``benchmarks/studies/stereo/select_match_options.py``; not the defaults) on both pairs,
  with its number of scored features (one untimed run each);
* the Fig. 4 uncertainty map on a 100 x 100 viewpoint grid, vectorized
  (:func:`sensors.stereo.uncertainty_map`) against a naive per-viewpoint
  Python loop written here, timed A B A B; medians and their ratio.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from benchmarks.studies.stereo.validate import motorcycle_report  # noqa: E402
from sensors.stereo import MATCH_PRESETS, MatchOptions, StereoRig, uncertainty_map  # noqa: E402


def naive_map(f1, f2, xs, zs, rig, *, k_sigma=3.0, n_angles=360):
    """The same map with a Python loop over viewpoints (the baseline)."""
    f1, f2 = np.asarray(f1, float), np.asarray(f2, float)
    mid = (f1 + f2) / 2
    a = np.linspace(0.0, 2 * np.pi, n_angles, endpoint=False)
    u = np.stack([np.sin(a), np.cos(a)], -1)
    delta = f1 - f2
    g = delta / np.linalg.norm(delta)
    width = np.full((len(zs), len(xs)), np.nan)
    width95 = np.full_like(width, np.nan)
    for i, z in enumerate(zs):
        for j, x in enumerate(xs):
            r = rig.looking_at((x, z), mid)
            if not (r.visible(f1) and r.visible(f2)):
                continue
            s1, s2 = r.point_covariance(f1), r.point_covariance(f2)
            q = np.sqrt(np.einsum("ai,ij,aj->a", u, s1, u)) + np.sqrt(
                np.einsum("ai,ij,aj->a", u, s2, u)
            )
            proj = u @ delta
            width[i, j] = np.max(proj + k_sigma * q) - max(np.max(proj - k_sigma * q), 0.0)
            width95[i, j] = 2 * 1.959963984540054 * math.sqrt(g @ (s1 + s2) @ g)
    return width, width95


#: The goal of issue 13: LDH time / SGBM time at most this, and this accuracy at least.
GOAL_RATIO = 1.0
GOAL_ACCURACY = 0.85


def summary(reports: list[dict]) -> list[str]:
    """The side-by-side lines of the matcher reports, with PASS/FAIL against the goal."""
    lines = [
        f"  {'pair':18s} {'LDH ms':>8s} {'SGBM ms':>8s} {'ratio':>6s} {'LDH acc':>8s} "
        f"{'SGBM acc':>8s} {'LDH acc*':>8s}  verdict",
    ]
    for r in reports:
        fast = r["time_ratio"] <= GOAL_RATIO
        good = r["frac_top_within_1px"] >= GOAL_ACCURACY
        verdict = "PASS" if fast and good else "FAIL"
        why = [] if fast else [f"ratio > {GOAL_RATIO:g}"]
        why += [] if good else [f"accuracy < {GOAL_ACCURACY:.0%}"]
        lines.append(
            f"  {r['pair']:18s} {r['ms_per_pair']:8.1f} {r['sgbm_ms']:8.1f} {r['time_ratio']:6.2f} "
            f"{r['frac_top_within_1px']:8.3f} {r['sgbm_frac_within_1px']:8.3f} "
            f"{r['frac_top_within_1px_matched']:8.3f}  {verdict}"
            + (f" ({', '.join(why)})" if why else "")
        )
    for r in reports:
        if "miss_no_hypothesis" not in r:
            continue
        lines.append(
            f"  {r['pair']} misses (of the scored features): no hypothesis "
            f"{r['miss_no_hypothesis']:.1%} (no cluster holds an own candidate "
            f"{r['miss_no_cluster_with_candidate']:.1%}, too few votes {r['miss_few_votes']:.1%}, "
            f"below the fraction of the largest {r['miss_small_fraction']:.1%}; truth within 1 px "
            f"of an own candidate {r['miss_none_truth_near_candidate']:.1%}); wrong top "
            f"{r['miss_wrong_top']:.1%} (truth in another hypothesis "
            f"{r['miss_wrong_top_truth_in_other']:.1%}, off by 1-2 px "
            f"{r['miss_wrong_top_within_2px']:.1%})"
        )
    r = reports[0]
    lines.append(
        f"  threads: LDH {r['threads']}, SGBM cv2.getNumThreads() = {r['cv2_threads']}; "
        f"os.cpu_count() = {os.cpu_count()}; load average {os.getloadavg()[0]:.2f}"
    )
    lines.append(
        "  acc = top hypothesis within 1 px of the truth over the features with known truth "
        "(none counts as a miss; SGBM: invalid counts as a miss); acc* = over those with a "
        f"hypothesis; goal: ratio <= {GOAL_RATIO:g} and acc >= {GOAL_ACCURACY:.0%}"
    )
    return lines


def preset_reports() -> list[dict]:
    """One untimed :func:`motorcycle_report` of each preset on both pairs (``preset`` names it)."""
    out = []
    for name in MATCH_PRESETS:
        for mirror in (False, True):
            rep = motorcycle_report(repeats=1, mirror=mirror, options=MatchOptions.preset(name))
            out.append({"preset": name, **rep})
    return out


def preset_lines(defaults: list[dict], presets: list[dict]) -> list[str]:
    """The presets' accuracy and scored features beside the defaults', pair by pair."""
    lines = [f"  {'pair':18s} {'setting':19s} {'acc':>6s} {'acc*':>6s} {'scored':>7s} {'correct':>7s}"
             f" {'one hyp':>7s}"]
    for r in defaults + presets:
        n = r["features_with_truth"]
        lines.append(
            f"  {r['pair']:18s} {r.get('preset', 'defaults'):19s} {r['frac_top_within_1px']:6.3f} "
            f"{r['frac_top_within_1px_matched']:6.3f} {n:7d} "
            f"{round(r['frac_top_within_1px'] * n):7d} {r['frac_one_hypothesis']:7.3f}"
        )
    lines.append("  scored = features with known truth; correct = of them within 1 px; a preset that "
                 "scores fewer features can raise acc without finding more correct ones")
    return lines


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7, help="runs of each matcher (medians)")
    ap.add_argument("--json", metavar="PATH", help="also write the matcher reports here")
    args = ap.parse_args(argv)
    reports = []
    for mirror in (False, True):
        which = "its mirror image" if mirror else "the Middlebury motorcycle pair"
        print(f"== LDH matcher on {which} (skimage.data.stereo_motorcycle)")
        rep = motorcycle_report(repeats=args.repeats, mirror=mirror)
        reports.append(rep)
        for k, v in rep.items():
            print(f"  {k:32s} {v:.4f}" if isinstance(v, float) else f"  {k:32s} {v}")
    print(f"== LDH against StereoSGBM, side by side (medians of {args.repeats} runs each, in turn)")
    for line in summary(reports):
        print(line)
    presets = preset_reports()
    print("== the named presets beside the defaults (accuracy only; not the defaults)")
    for line in preset_lines(reports, presets):
        print(line)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(reports + presets, fh, indent=2)

    print("== Fig. 4 uncertainty map, 100 x 100 viewpoints")
    rig = StereoRig()
    f1, f2 = (-0.15, 2.0), (0.15, 2.0)
    xs, zs = np.linspace(-2.0, 2.0, 100), np.linspace(-2.0, 1.0, 100)
    vec_t, loop_t = [], []
    for _ in range(2):  # A B A B
        t0 = time.perf_counter()
        um = uncertainty_map(f1, f2, xs, zs, rig)
        vec_t.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        w, w95 = naive_map(f1, f2, xs, zs, rig)
        loop_t.append(time.perf_counter() - t0)
    same = np.allclose(um.width, w, equal_nan=True, rtol=1e-9) and np.allclose(
        um.width95, w95, equal_nan=True, rtol=1e-9
    )
    va, la = statistics.median(vec_t), statistics.median(loop_t)
    print(f"  vectorized  runs {[round(1000 * t, 1) for t in vec_t]} ms, median {1000 * va:.1f} ms")
    print(f"  naive loop  runs {[round(1000 * t, 1) for t in loop_t]} ms, median {1000 * la:.1f} ms")
    print(f"  speed-up (median loop / median vectorized) {la / va:.1f}x; results agree: {same}")
    print(f"  visible viewpoints {int(um.visible.sum())} of {um.visible.size}")


if __name__ == "__main__":
    main()
