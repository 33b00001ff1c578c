"""The vectorized steps of the LDH matcher against plain per-pixel and per-feature loops.

Each reference below is written from the documented definition of its step
(a Python loop over pixels, window cells or histogram bins), not from the
vectorized code, and the two are compared exactly on seeded random inputs:
the candidate pairs, the window histograms, the clusters and hypotheses, and
the whole match of a small pair.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sensors.stereo import MatchOptions, accepted_hypotheses, feature_clusters, match
from sensors.stereo.disparity_histogram import (
    candidate_pairs,
    candidate_volume,
    check_pair,
    disparity_histograms,
    edge_map,
    pair_histograms,
)


# ------------------------------------------------------------ references
def loop_candidates(el, er, opt):
    """The candidate volume, one left edge and one disparity at a time."""
    lo, hi = opt.disparity_range
    h, w = el.mask.shape
    cand = np.zeros((hi - lo + 1, h, w), dtype=bool)
    for r in range(h):
        for c in range(w):
            if not el.mask[r, c]:
                continue
            for d in range(lo, hi + 1):
                cr = c - d
                if cr < 0 or not er.mask[r, cr]:
                    continue
                a, b = el.mag[r:r + 1, c], er.mag[r:r + 1, cr]  # float32, as the matcher
                if not (np.abs(a - b) <= opt.contrast_tol * np.maximum(a, b))[0]:
                    continue
                dang = np.abs(np.mod(el.angle[r:r + 1, c] - er.angle[r:r + 1, cr] + np.pi,
                                     2 * np.pi) - np.pi)
                if (dang <= opt.angle_tol)[0]:
                    cand[d - lo, r, c] = True
    return cand


def loop_histograms(cand, rows, cols, window):
    """Bin k of a feature: candidates at k in rows r - wh//2 .. and cols c - ww//2 .. (wh x ww)."""
    wh, ww = window
    nd, h, w = cand.shape
    out = np.zeros((len(rows), nd), dtype=np.float32)
    for i, (r, c) in enumerate(zip(rows, cols, strict=True)):
        for rr in range(r - wh // 2, r - wh // 2 + wh):
            for cc in range(c - ww // 2, c - ww // 2 + ww):
                if 0 <= rr < h and 0 <= cc < w:
                    out[i] += cand[:, rr, cc]
    return out


def loop_clusters(hist, cand, opt):
    """Clusters of one histogram, bin by bin: ``[(lo, hi, votes, peak, has, accepted, chosen)]``."""
    nd = hist.size
    threshold = np.maximum(1.0, opt.bin_fraction * hist.max())
    full = [bool(hist[j] >= threshold) for j in range(nd)]
    filled = list(full)
    for j in range(nd):  # a gap of at most max_gap empty bins between two non-empty ones
        if full[j]:
            continue
        left = next((j - a for a in range(1, j + 1) if full[j - a]), None)
        right = next((j + b for b in range(1, nd - j) if full[j + b]), None)
        if left is not None and right is not None and right - left - 1 <= opt.max_gap:
            filled[j] = True
    runs, j = [], 0
    while j < nd:
        if filled[j]:
            k = j
            while k + 1 < nd and filled[k + 1]:
                k += 1
            runs.append((j, k))
            j = k + 1
        else:
            j += 1

    def run_of(b):
        return next((i for i, (a, z) in enumerate(runs) if a <= b <= z), None)

    mine = [[] for _ in runs]
    for b in np.nonzero(cand)[0]:
        i = run_of(b)
        for t in range(1, opt.candidate_tolerance + 1):
            if i is not None:
                break
            i = run_of(b - t) if b - t >= 0 else None
            if i is None and b + t < nd:
                i = run_of(b + t)
        if i is not None:
            mine[i].append(int(b))
    out = []
    for (a, z), own in zip(runs, mine, strict=True):
        votes = 0.0
        for j in range(a, z + 1):
            votes += float(hist[j])
        peak = max(range(a, z + 1), key=lambda j: (hist[j], j))
        chosen = min(own, key=lambda b: (abs(b - peak), b)) if own else -1
        out.append([a, z, votes, peak, bool(own), None, chosen])
    out = [c for c in out if c[2] > 0]
    biggest = max([c[2] for c in out], default=0.0)
    for c in out:
        c[5] = (c[4] and c[2] >= opt.min_cluster_votes
                and c[2] >= opt.min_cluster_fraction * biggest)
    return [tuple(c) for c in out]


def loop_hypotheses(hist, cand, opt):
    """``[(bin, weight), ...]`` of one feature, heaviest first (ties in order of disparity)."""
    acc = [c for c in loop_clusters(hist, cand, opt) if c[5]]
    total = sum(c[2] for c in acc)
    hyps = sorted(((c[6], c[2] / total) for c in acc), key=lambda h: -h[1])
    if opt.max_hypotheses is not None:
        hyps = hyps[:opt.max_hypotheses]
        kept = sum(w for _, w in hyps)
        hyps = [(b, w / kept) for b, w in hyps]
    return hyps


# ------------------------------------------------------------ inputs
def random_pair(seed, shape=(14, 48), shift=5):
    """A textured pair, the right image the left shifted by ``shift`` columns plus noise."""
    rng = np.random.default_rng(seed)
    h, w = shape
    base = rng.integers(0, 256, (h, w + shift)).astype(float)
    base = (base + np.roll(base, 1, axis=1)) / 2  # some smoothness, still many edges
    left = base[:, shift:] + rng.normal(0, 4, (h, w))
    right = base[:, :w] + rng.normal(0, 4, (h, w))
    return np.clip(left, 0, 255).astype(np.uint8), np.clip(right, 0, 255).astype(np.uint8)


OPTIONS = [
    MatchOptions(disparity_range=(0, 12), window=(5, 7)),
    MatchOptions(disparity_range=(3, 60), window=(4, 6), blur_sigma=0.0, min_contrast=10.0),
    MatchOptions(disparity_range=(2, 9), window=(1, 1), angle_tol=math.radians(40), max_gap=2,
                 candidate_tolerance=2, max_hypotheses=2),
    # angle tolerances that let gradients of opposite signs pair (no split by sign)
    MatchOptions(disparity_range=(0, 12), window=(5, 7), angle_tol=math.radians(170)),
    MatchOptions(disparity_range=(0, 12), window=(5, 7), max_slant=math.radians(80)),
]


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("opt", OPTIONS)
def test_candidate_pairs_are_the_pairs_of_the_definition(seed, opt):
    lf, rf = check_pair(*random_pair(seed))
    el, er = edge_map(lf, opt), edge_map(rf, opt)
    ref = loop_candidates(el, er, opt)
    pairs = candidate_pairs(el, er, opt)
    np.testing.assert_array_equal(pairs.volume(), ref)
    np.testing.assert_array_equal(candidate_volume(el, er, opt), ref)
    assert pairs.rows.size == int(ref.sum())  # no pair twice
    order = np.lexsort((pairs.bins, pairs.cols, pairs.rows))
    np.testing.assert_array_equal(order, np.arange(order.size))  # row-major, then disparity


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("window", [(5, 7), (4, 6), (1, 1), (13, 21), (2, 1)])
def test_histograms_count_the_candidates_in_each_window(seed, window):
    opt = MatchOptions(disparity_range=(0, 12), window=window)
    lf, rf = check_pair(*random_pair(seed))
    el, er = edge_map(lf, opt), edge_map(rf, opt)
    pairs = candidate_pairs(el, er, opt)
    cand = pairs.volume()
    rows, cols = np.nonzero(cand.any(axis=0))
    ref = loop_histograms(cand, rows, cols, window)
    np.testing.assert_array_equal(pair_histograms(pairs, rows, cols, opt), ref)
    hist, top = pair_histograms(pairs, rows, cols, opt, top=True)
    np.testing.assert_array_equal(hist, ref)
    np.testing.assert_array_equal(top, ref.max(axis=1, keepdims=True))
    np.testing.assert_array_equal(disparity_histograms(cand, rows, cols, opt), ref)
    # any pixels, in any order and repeated, also those without a candidate
    rng = np.random.default_rng(seed)
    r = rng.integers(0, lf.shape[0], 30)
    c = rng.integers(0, lf.shape[1], 30)
    ref = loop_histograms(cand, r, c, window)
    np.testing.assert_array_equal(pair_histograms(pairs, r, c, opt), ref)
    np.testing.assert_array_equal(pair_histograms(pairs, r, c, opt, top=True)[1],
                                  ref.max(axis=1, keepdims=True))


def _random_histograms(rng, kind, nf, nd):
    if kind == "counts":
        return (rng.integers(0, 9, (nf, nd)) * (rng.random((nf, nd)) < 0.5)).astype(np.float32)
    if kind == "sparse":
        return ((rng.random((nf, nd)) < 0.2) * rng.integers(0, 40, (nf, nd))).astype(np.float32)
    return rng.random((nf, nd)) * 10.0


@pytest.mark.parametrize("seed", range(30))
def test_clusters_and_hypotheses_are_those_of_the_definition(seed):
    rng = np.random.default_rng(seed)
    kind = ("counts", "sparse", "real")[seed % 3]
    nf, nd = int(rng.integers(1, 12)), int(rng.integers(1, 30))
    hist = _random_histograms(rng, kind, nf, nd)
    cand = rng.random((nf, nd)) < rng.uniform(0.05, 0.6)
    opt = MatchOptions(
        max_gap=int(rng.integers(0, 6)),
        candidate_tolerance=int(rng.integers(0, 4)),
        bin_fraction=float(rng.choice([0.0, 0.2, 0.5])),
        min_cluster_votes=int(rng.integers(0, 6)),
        min_cluster_fraction=float(rng.choice([0.0, 0.3, 0.8])),
        max_hypotheses=[None, 1, 2][seed % 3],
    )
    disparities = np.arange(nd) + 7
    feat, chosen, weight, offsets = accepted_hypotheses(hist, cand, opt)
    for i in range(nf):
        ref = loop_clusters(hist[i], cand[i], opt)
        got = feature_clusters(hist[i], cand[i], disparities, opt)
        assert [(c.lo, c.hi, c.votes, c.peak, c.has_candidate, c.accepted) for c in got] == [
            (lo + 7, hi + 7, votes, peak + 7, has, acc) for lo, hi, votes, peak, has, acc, _ in ref
        ]
        a, b = offsets[i], offsets[i + 1]
        assert (feat[a:b] == i).all()
        hyps = loop_hypotheses(hist[i], cand[i], opt)
        assert chosen[a:b].tolist() == [h[0] for h in hyps]
        np.testing.assert_allclose(weight[a:b], [h[1] for h in hyps], rtol=1e-12)


def loop_match(left, right, opt):
    """The whole matcher from the references: ``{(row, col): [(disparity, weight), ...]}``."""
    lf, rf = check_pair(left, right)
    el, er = edge_map(lf, opt), edge_map(rf, opt)
    cand = loop_candidates(el, er, opt)
    lo = opt.disparity_range[0]
    out = {}
    for r, c in zip(*np.nonzero(cand.any(axis=0)), strict=True):
        hist = loop_histograms(cand, [r], [c], opt.window)[0]
        out[(int(r), int(c))] = [
            (lo + b + float(el.subpix[r, c]) - float(er.subpix[r, c - lo - b]), w)
            for b, w in loop_hypotheses(hist, cand[:, r, c], opt)
        ]
    return out


MATCH_OPTIONS = [
    MatchOptions(disparity_range=(0, 12), window=(7, 9)),
    MatchOptions(disparity_range=(2, 30), window=(6, 10), blur_sigma=0.0, min_contrast=10.0,
                 min_cluster_fraction=0.1),
]


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("opt", MATCH_OPTIONS)
def test_match_is_the_composition_of_the_references(seed, opt, monkeypatch):
    left, right = random_pair(seed, shape=(24, 48))
    ref = loop_match(left, right, opt)
    from sensors.stereo import limits

    for band_cells in (limits.BAND_CELLS, 1):  # one band, and bands of the window's height
        monkeypatch.setattr(limits, "BAND_CELLS", band_cells)
        res = match(left, right, options=opt)
        got = {
            (int(r), int(c)): list(zip(res.hyp_disparity[a:b].tolist(), res.hyp_weight[a:b].tolist(),
                                       strict=True))
            for r, c, a, b in zip(res.rows, res.cols, res.offsets[:-1], res.offsets[1:], strict=True)
        }
        assert list(got) == list(ref)  # same features, row-major
        assert sum(len(h) > 1 for h in ref.values()) >= 1  # some ambiguous features too
        for key, hyps in ref.items():
            assert len(got[key]) == len(hyps)
            for (d, w), (d0, w0) in zip(got[key], hyps, strict=True):
                assert d == pytest.approx(d0, abs=1e-9) and w == pytest.approx(w0, rel=1e-12)


@pytest.mark.parametrize("threads", [2, 3])
def test_threads_and_bands_do_not_change_the_match(threads, monkeypatch):
    from sensors.stereo import Box, StereoRig, limits, render_pair

    pair = render_pair(StereoRig(), [Box(-0.6, 0.6, 2.0, 2.3, texture="random", seed=3)], rng=0)
    one = match(pair.left, pair.right, disparity_range=(30, 70), threads=1)
    monkeypatch.setattr(limits, "BAND_CELLS", 200_000)  # many bands, some of the window's height
    many = match(pair.left, pair.right, disparity_range=(30, 70), threads=threads)
    for name in ("rows", "cols", "offsets", "hyp_disparity", "hyp_weight", "histograms",
                 "candidates", "contrast"):
        np.testing.assert_array_equal(getattr(many, name), getattr(one, name), err_msg=name)
    assert len(one) > 1000


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "2"])
def test_a_bad_thread_count_is_refused(bad):
    from beliefplan import InvalidProblem

    img = np.zeros((8, 8), np.uint8)
    with pytest.raises(InvalidProblem, match="threads"):
        match(img, img, disparity_range=(0, 3), threads=bad)


def test_the_right_view_disparity_moves_each_left_disparity_to_its_right_pixel():
    from benchmarks.studies.stereo.validate import right_view_disparity

    left = np.full((2, 8), np.inf)
    left[0, 5] = 2.0  # right pixel (0, 3)
    left[0, 6] = 2.6  # right pixel (0, round(3.4)) = (0, 3): the larger one wins
    left[1, 7] = 7.2  # right pixel (1, round(-0.2)) = (1, 0)
    left[1, 1] = 4.0  # right column -3: outside
    right = right_view_disparity(left)
    expected = np.full((2, 8), np.inf)
    expected[0, 3] = 2.6
    expected[1, 0] = 7.2
    np.testing.assert_array_equal(right, expected)


# ------------------------------------------------------------ the fast paths' helpers
def loop_edge_map(img, opt, mag):
    """The edge features of a float32 image, pixel by pixel in float32 (after the same filters).

    ``mag`` is the gradient magnitude to decide with: cv2.magnitude's last bit
    can depend on where its arrays lie in memory (a vector and a scalar path),
    in the matcher and in a reference alike, so the test passes the matcher's.
    """
    import cv2

    if opt.blur_sigma > 0:
        img = cv2.GaussianBlur(img, (0, 0), opt.blur_sigma)
    gx = cv2.Sobel(img, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(img, cv2.CV_32F, 0, 1, ksize=3)
    h, w = img.shape
    mask = np.zeros((h, w), dtype=bool)
    sub = np.zeros((h, w), dtype=np.float32)
    for r in range(h):
        for c in range(w):
            a = abs(gx[r, c])
            left = abs(gx[r, c - 1]) if c > 0 else np.float32(0)
            right = abs(gx[r, c + 1]) if c < w - 1 else np.float32(0)
            mask[r, c] = (0 < c < w - 1 and a >= left and a > right and mag[r, c] >= opt.min_contrast
                          and a >= math.cos(opt.max_slant) * mag[r, c])
            den = left - 2 * a + right
            if den < 0:
                sub[r, c] = min(max(np.float32(0.5) * (left - right) / den, -0.5), 0.5)
    np.testing.assert_allclose(mag, np.hypot(gx, gy), rtol=1e-6)
    return mask, mag, np.arctan2(gy, gx), sub


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("opt", [*OPTIONS[:2], MatchOptions(max_slant=math.radians(30))])
def test_the_edge_map_is_that_of_the_definition(seed, opt):
    lf, _ = check_pair(*random_pair(seed, shape=(10, 30)))
    el = edge_map(lf, opt)
    mask, mag, angle, sub = loop_edge_map(lf, opt, el.mag)
    np.testing.assert_array_equal(el.mask, mask)
    np.testing.assert_array_equal(el.angle, angle)
    np.testing.assert_array_equal(el.subpix, sub)
    assert el.subpix.dtype == np.float32 and el.angle.dtype == np.float32


@pytest.mark.parametrize("seed", range(20))
def test_repeat_by_running_sum_is_np_repeat(seed):
    from sensors.stereo.disparity_histogram import _repeat

    rng = np.random.default_rng(seed)
    n = int(rng.integers(0, 30))
    values = rng.integers(-50, 50, n)
    counts = rng.integers(0, 4, n) * (rng.random(n) < 0.7)
    np.testing.assert_array_equal(_repeat(values, counts), np.repeat(values, counts))


@pytest.mark.parametrize("seed", range(5))
def test_the_angle_difference_is_the_plain_float32_expression(seed):
    from sensors.stereo.disparity_histogram import _angle_difference

    rng = np.random.default_rng(seed)
    a = rng.uniform(-np.pi, np.pi, 4000).astype(np.float32)
    b = rng.uniform(-np.pi, np.pi, 4000).astype(np.float32)
    # pairs whose a - b + pi lands on the ends of [0, 2 pi) and next to them
    pi32, two_pi32 = np.float32(np.pi), np.float32(2 * np.pi)
    ends = np.array([0.0, two_pi32, -0.0], dtype=np.float32)
    near = np.concatenate([ends, np.nextafter(ends, np.float32(-9)), np.nextafter(ends, np.float32(9))])
    b[:near.size] = np.float32(0.0)
    a[:near.size] = near - pi32
    b[near.size:2 * near.size] = -pi32
    a[near.size:2 * near.size] = near  # a - (-pi) + pi: near + 2 pi
    plain = np.abs(np.mod(a - b + np.pi, 2 * np.pi) - np.pi)
    got = _angle_difference(a.copy(), b)
    assert got.dtype == plain.dtype == np.float32
    np.testing.assert_array_equal(got, plain)
    assert np.array_equal(np.signbit(got), np.signbit(plain))


@pytest.mark.parametrize("seed", range(20))
def test_last_fullest_is_the_reduceat_definition(seed):
    from sensors.stereo.hypotheses import _last_fullest

    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 40))
    nd = int(rng.integers(2, 9))
    start = rng.random(n) < 0.4
    start[0] = True
    first = np.flatnonzero(start)
    last = np.append(first[1:] - 1, n - 1)
    group = np.cumsum(start) - 1
    col = np.arange(n) - first[group] + rng.integers(0, 3, n)[group]  # increasing in a run
    nd = int(col.max()) + 1 + nd
    for value in (rng.integers(1, 4, n).astype(np.float32), rng.random(n) * 3):  # whole, not
        ref = [max(range(a, b + 1), key=lambda i: (value[i], i)) for a, b in zip(first, last)]
        np.testing.assert_array_equal(
            _last_fullest(value, col, group, first, last, nd), col[ref]
        )


@pytest.mark.parametrize("seed", range(10))
def test_known_candidate_cells_give_the_same_hypotheses(seed):
    rng = np.random.default_rng(seed)
    nf, nd = int(rng.integers(1, 40)), int(rng.integers(1, 30))
    hist = _random_histograms(rng, ("counts", "sparse", "real")[seed % 3], nf, nd)
    cand = rng.random((nf, nd)) < 0.3
    opt = MatchOptions(max_gap=int(rng.integers(0, 3)), candidate_tolerance=int(rng.integers(0, 3)))
    plain = accepted_hypotheses(hist, cand, opt)
    known = accepted_hypotheses(hist, cand, opt, cand_cells=np.flatnonzero(cand))
    for a, b in zip(plain, known, strict=True):
        np.testing.assert_array_equal(a, b)


def test_the_miss_breakdown_splits_the_features_without_a_hypothesis():
    from benchmarks.studies.stereo.validate import miss_breakdown

    left, right = random_pair(3, shape=(20, 60))
    res = match(left, right, disparity_range=(0, 12), window=(5, 7), min_cluster_votes=4)
    truth = np.full(left.shape, np.inf)
    truth[::2] = 5.0  # every other row known
    b = miss_breakdown(res, truth)
    parts = b["miss_no_cluster_with_candidate"] + b["miss_few_votes"] + b["miss_small_fraction"]
    assert b["miss_no_hypothesis"] > 0
    assert parts == pytest.approx(b["miss_no_hypothesis"])
    assert b["miss_wrong_top_truth_in_other"] <= b["miss_wrong_top"]
    assert b["miss_wrong_top_within_2px"] <= b["miss_wrong_top"]
