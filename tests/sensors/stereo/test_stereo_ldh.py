"""LDH matcher (section V.B) on rendered pairs whose true disparities are known.

The steps of the matcher (the histogram, the clusters) are also checked on
hand-made inputs whose answer is worked out in the test.
"""

from __future__ import annotations

import numpy as np
import pytest

from beliefplan import GaussianMixtureBelief, InvalidProblem
from sensors.stereo import (
    Box,
    Cluster,
    ImageError,
    MatchOptions,
    StereoRig,
    accepted_hypotheses,
    disparity_histograms,
    feature_clusters,
    feature_hypotheses,
    feature_mixture,
    match,
    render_pair,
)

RIG = StereoRig()
# fronto-parallel plates 2 m ahead: true disparity f b / z = 500 * 0.2 / 2 = 50 px
TRUE_D = RIG.focal_px * RIG.baseline / 2.0


@pytest.fixture(scope="module")
def random_pair():
    return render_pair(RIG, [Box(-0.6, 0.6, 2.0, 2.3, texture="random", seed=3)], rng=0)


@pytest.fixture(scope="module")
def striped_pair():
    # stripes of 0.06 m: period f p / z = 15 px; with the range 36..70 only the
    # aliases 50 and 65 of the true disparity are possible
    boxes = [
        Box(-0.7, -0.15, 2.0, 2.02, texture="stripes", period=0.06),
        Box(0.15, 0.7, 2.0, 2.02, texture="stripes", period=0.06),
    ]
    return render_pair(RIG, boxes, background=40.0, rng=1)


def _interior(pair, res, margin=12):
    """Features on a box whose window lies entirely on the same box."""
    r, c = res.rows, res.cols
    b = pair.box_index[r, c]
    ok = b >= 0
    w = pair.box_index.shape[1]
    for dc in (-margin, margin):
        cc = np.clip(c + dc, 0, w - 1)
        ok &= pair.box_index[r, cc] == b
    return ok


def test_random_texture_gives_one_hypothesis_at_the_true_disparity(random_pair):
    res = match(random_pair.left, random_pair.right, disparity_range=(20, 90))
    sel = _interior(random_pair, res)
    assert sel.sum() > 1000
    truth = random_pair.disparity[res.rows, res.cols]
    nh = res.n_hypotheses[sel]
    top = res.top_disparity[sel]
    good = (nh == 1) & (np.abs(top - truth[sel]) <= 1.0)
    assert good.mean() > 0.9
    assert np.allclose(truth[sel], TRUE_D)


def test_single_feature_query_agrees_with_the_full_match(random_pair):
    res = match(random_pair.left, random_pair.right, disparity_range=(20, 90))
    i = int(
        np.argmin(
            np.abs(res.cols - 320) + 1000 * (res.rows != 240) + 1000 * (res.n_hypotheses != 1)
        )
    )
    row, col = int(res.rows[i]), int(res.cols[i])
    feat = feature_hypotheses(
        random_pair.left, random_pair.right, row, col, disparity_range=(20, 90)
    )
    assert (feat.row, feat.col) == (row, col)
    assert feat.hypotheses == res.feature(i).hypotheses
    assert len(feat.hypotheses) == 1
    assert abs(feat.hypotheses[0][0] - TRUE_D) <= 1.0
    # every accepted cluster holds one of the feature's own candidates
    for cl in feat.clusters:
        if cl.accepted:
            assert any(cl.lo <= d <= cl.hi for d in feat.candidates)


def test_repetitive_texture_gives_two_hypotheses_with_the_true_one(striped_pair):
    pair = striped_pair
    res = match(pair.left, pair.right, disparity_range=(36, 70))
    sel = _interior(pair, res)
    assert sel.sum() > 500
    idx = np.nonzero(sel)[0]
    two = [i for i in idx if res.n_hypotheses[i] == 2]
    assert len(two) > 0.6 * idx.size
    for i in two:
        ds = res.hyp_disparity[res.offsets[i] : res.offsets[i + 1]]
        assert np.min(np.abs(ds - TRUE_D)) <= 1.0
        assert np.min(np.abs(ds - (TRUE_D + 15.0))) <= 1.0


def test_box_corner_feature_is_ambiguous_like_fig7(striped_pair):
    pair = striped_pair
    row, col = pair.corner_pixel(pair.boxes[0].corners["right_front"])
    feat = feature_hypotheses(pair.left, pair.right, row, int(round(col)), disparity_range=(36, 70))
    assert len(feat.hypotheses) >= 2
    ds = [d for d, _ in feat.hypotheses]
    assert min(abs(d - TRUE_D) for d in ds) <= 1.0
    assert abs(sum(w for _, w in feat.hypotheses) - 1.0) < 1e-9
    # clusters without the feature's candidate disparities are rejected (B and D of Fig. 5)
    assert all(not c.accepted for c in feat.clusters if not c.has_candidate)


def test_feature_mixture_places_components_at_triangulated_points(striped_pair):
    pair = striped_pair
    res = match(pair.left, pair.right, disparity_range=(36, 70))
    i = next(i for i in range(len(res)) if res.n_hypotheses[i] == 2)
    feat = res.feature(i)
    mix = feature_mixture(feat, RIG)
    assert isinstance(mix, GaussianMixtureBelief)
    assert mix.labels == ("h0", "h1")
    assert mix.weights[0] >= mix.weights[1]
    for (d, w), comp, mw in zip(feat.hypotheses, mix.components, mix.weights, strict=True):
        z = RIG.focal_px * RIG.baseline / d
        x = z * ((feat.col - RIG.cx) + (feat.col - d - RIG.cx)) / (2 * RIG.focal_px)
        assert np.allclose(comp.mean, (x, z))
        assert np.allclose(comp.cov, RIG.point_covariance((x, z)))
        assert np.isclose(mw, w)
    mix2 = feature_mixture(feat, RIG, labels=("L1", "L2"))
    assert mix2.labels == ("L1", "L2")
    with pytest.raises(InvalidProblem):
        feature_mixture(feat, RIG, labels=("only-one",))


@pytest.mark.parametrize(
    "left, right, message",
    [
        (np.zeros((10, 12), np.uint8), np.zeros((10, 13), np.uint8), "differ in size"),
        (np.zeros((0, 12), np.uint8), np.zeros((0, 12), np.uint8), "empty"),
        (np.zeros((4, 4, 3), np.uint8), np.zeros((4, 4, 3), np.uint8), "2-D"),
        (np.full((4, 4), np.nan), np.zeros((4, 4)), "NaN"),
        (np.array([["a"]]), np.array([["a"]]), "numeric"),
        (None, np.zeros((4, 4)), "None"),
    ],
)
def test_bad_images_raise_image_error(left, right, message):
    with pytest.raises(ImageError, match=message):
        match(left, right)


def test_bad_options_and_missing_feature():
    img = np.zeros((20, 30), np.uint8)
    with pytest.raises(InvalidProblem):
        match(img, img, disparity_range=(10, 5))
    with pytest.raises(InvalidProblem, match="no edge feature"):
        feature_hypotheses(img, img, 10, 10)
    with pytest.raises(InvalidProblem, match="outside"):
        feature_hypotheses(img, img, 50, 10)


def test_flat_images_have_no_features():
    img = np.full((20, 30), 100, np.uint8)
    res = match(img, img, disparity_range=(0, 10))
    assert len(res) == 0
    assert res.to_json() == []


def test_histogram_counts_the_candidates_in_the_window_around_each_feature():
    cand = np.zeros((2, 5, 5), dtype=bool)  # (disparity, row, col)
    cand[0, 2, 2] = True
    cand[0, 3, 3] = True
    cand[1, 0, 0] = True
    rows, cols = np.array([2, 1, 4]), np.array([2, 1, 0])
    hist = disparity_histograms(cand, rows, cols, MatchOptions(window=(3, 3)))
    # (2, 2) sees (2, 2) and (3, 3); (1, 1) sees (2, 2) and (0, 0); (4, 0) sees none
    assert hist.tolist() == [[2, 0], [1, 1], [0, 0]]


def test_clusters_without_an_own_candidate_are_dropped_the_rest_weighted_by_votes():
    """Steps 3-4 on one hand-made LDH (cf. Fig. 5), with the default options.

    Bins below 0.2 of the largest (6 votes) are empty, so the clusters are bins
    1-2 (11 votes, peak 2), bin 5 (4 votes) and bin 8 (6 votes).  The feature's
    own candidates are at bins 2 and 5: bin 8 is dropped, and bin 5 keeps
    4 >= 0.3 * 11 votes.  The weights are 11/15 and 4/15.
    """
    opt = MatchOptions()
    hist = np.array([0, 5, 6, 0, 0, 4, 0, 0, 6, 0], dtype=float)
    cand = np.zeros(10, dtype=bool)
    cand[[2, 5]] = True
    clusters = feature_clusters(hist, cand, np.arange(30, 40), opt)
    assert clusters == (
        Cluster(lo=31, hi=32, votes=11.0, peak=32, has_candidate=True, accepted=True),
        Cluster(lo=35, hi=35, votes=4.0, peak=35, has_candidate=True, accepted=True),
        Cluster(lo=38, hi=38, votes=6.0, peak=38, has_candidate=False, accepted=False),
    )
    feat, chosen, weight, offsets = accepted_hypotheses(hist[None, :], cand[None, :], opt)
    assert feat.tolist() == [0, 0] and chosen.tolist() == [2, 5] and offsets.tolist() == [0, 2]
    np.testing.assert_allclose(weight, [11 / 15, 4 / 15])
