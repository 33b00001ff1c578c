"""Benchmark of sensors.stereo: the motorcycle validation and the Fig. 4 map.

Run ``python benchmarks/bench_stereo.py`` from the repository root.  It prints

* the LDH matcher on the Middlebury motorcycle pair (scikit-image): fraction
  of features with one hypothesis, fraction whose top hypothesis is within
  1 px of the truth, ms per pair, and OpenCV StereoSGBM at the same pixels;
* the Fig. 4 uncertainty map on a 100 x 100 viewpoint grid, vectorized
  (:func:`sensors.stereo.uncertainty_map`) against a naive per-viewpoint
  Python loop written here, timed A B A B; medians and their ratio.
"""

from __future__ import annotations

import math
import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from sensors.stereo import StereoRig, uncertainty_map  # noqa: E402
from sensors.stereo.validate import motorcycle_report  # noqa: E402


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


def main() -> None:
    print("== LDH matcher on the Middlebury motorcycle pair (skimage.data.stereo_motorcycle)")
    rep = motorcycle_report(repeats=5)
    for k, v in rep.items():
        print(f"  {k:32s} {v:.4f}" if isinstance(v, float) else f"  {k:32s} {v}")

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
