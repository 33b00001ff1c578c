"""LDH matcher (section V.B) on rendered pairs whose true disparities are known."""

from __future__ import annotations

import numpy as np
import pytest

from beliefplan import GaussianMixtureBelief, ImageError, InvalidProblem
from sensors.stereo import Box, StereoRig, feature_hypotheses, feature_mixture, match, render_pair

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
