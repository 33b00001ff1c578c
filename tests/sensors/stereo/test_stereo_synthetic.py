"""The synthetic pairs: their truth against the scene's geometry, computed here from its definition."""

from __future__ import annotations

import math

import numpy as np
import pytest

from beliefplan import InvalidProblem
from sensors.stereo.synthetic import Layer, render_layers, synthetic_pair, texture

PLAIN = dict(supersample=1, blur_sigma=0.0, noise_sigma=0.0)


def test_a_fronto_parallel_layer_is_the_left_image_shifted_by_its_disparity():
    layer = Layer(a=7.0, texture_seed=5)
    left, right, disparity = render_layers([layer], (20, 60), **PLAIN)
    assert np.all(disparity == 7.0)
    # right pixel c - 7 sees the surface point of left pixel c
    np.testing.assert_array_equal(right[:, :-7], left[:, 7:])
    rows, cols = np.mgrid[0:20, 0:60].astype(float)
    np.testing.assert_array_equal(left, np.clip(np.rint(texture(5, cols, rows)), 0, 255))


@pytest.mark.parametrize("b, c", [(0.1, 0.0), (-0.08, 0.05), (0.12, -0.06)])
def test_a_slanted_layer_shows_in_the_right_view_the_point_of_its_disparity(b, c):
    layer = Layer(a=12.0, b=b, c=c, texture_seed=3)
    h, w = 16, 50
    _, right, disparity = render_layers([layer], (h, w), **PLAIN)
    rows, cols = np.mgrid[0:h, 0:w].astype(float)
    np.testing.assert_allclose(disparity, 12.0 + b * cols + c * rows, rtol=0, atol=1e-12)
    # the left column x whose disparity takes it to right column c': x - d(x, y) = c'
    x = layer.left_column(cols, rows)
    np.testing.assert_allclose(x - layer.disparity(x, rows), cols, atol=1e-9)
    np.testing.assert_array_equal(right, np.clip(np.rint(texture(3, x, rows)), 0, 255))


def test_the_nearer_layer_hides_the_farther_one_in_both_views():
    back = Layer(a=5.0, texture_seed=1)
    patch = Layer(a=20.0, shape="rectangle", cx=30.0, cy=10.0, rx=8.0, ry=4.0, texture_seed=2)
    h, w = 24, 70
    left, right, disparity = render_layers([back, patch], (h, w), **PLAIN)
    rows, cols = np.mgrid[0:h, 0:w].astype(float)
    inside = (np.abs(cols - 30.0) <= 8.0) & (np.abs(rows - 10.0) <= 4.0)
    np.testing.assert_array_equal(disparity, np.where(inside, 20.0, 5.0))
    np.testing.assert_array_equal(left, np.clip(np.rint(np.where(
        inside, texture(2, cols, rows), texture(1, cols, rows))), 0, 255))
    # right column c' sees the patch where c' + 20 is inside it, else the background at c' + 5
    seen = (np.abs(cols + 20.0 - 30.0) <= 8.0) & (np.abs(rows - 10.0) <= 4.0)
    np.testing.assert_array_equal(right, np.clip(np.rint(np.where(
        seen, texture(2, cols + 20.0, rows), texture(1, cols + 5.0, rows))), 0, 255))


def test_an_ellipse_and_a_rotated_rectangle_cover_their_points():
    e = Layer(a=1.0, shape="ellipse", cx=10.0, cy=5.0, rx=4.0, ry=2.0, angle=math.pi / 2)
    # rotated by 90 degrees: the long axis runs down the columns
    assert e.covers(np.array(10.0), np.array(8.9)) and not e.covers(np.array(13.0), np.array(5.0))
    r = Layer(a=1.0, shape="rectangle", cx=0.0, cy=0.0, rx=2.0, ry=1.0, angle=math.pi / 4)
    s = math.sqrt(0.5)
    assert r.covers(np.array(1.9 * s), np.array(1.9 * s))  # along the long axis
    assert not r.covers(np.array(-1.5 * s), np.array(1.5 * s))  # across it


def test_a_synthetic_pair_is_reproducible_and_its_range_holds_its_truth():
    p, q = synthetic_pair(3), synthetic_pair(3)
    for name in ("left", "right", "disparity"):
        np.testing.assert_array_equal(getattr(p, name), getattr(q, name))
    assert p.layers == q.layers and p.seed == 3
    lo, hi = p.disparity_range
    assert np.all(np.isfinite(p.disparity))
    assert lo <= p.disparity.min() - 1.0 + 1e-9 or lo == 0
    assert hi >= p.disparity.max() + 1.0 - 1e-9
    assert p.left.dtype == p.right.dtype == np.uint8 and p.left.shape == (240, 360)
    assert len(p.layers) >= 3
    assert not np.array_equal(p.left, synthetic_pair(4).left)


@pytest.mark.parametrize("bad", [dict(a=1.0, b=1.0), dict(a=1.0, b=-1.5), dict(a=1.0, shape="disc")])
def test_a_bad_layer_is_refused(bad):
    with pytest.raises(InvalidProblem):
        Layer(**bad)


def test_a_stack_without_a_full_layer_is_refused():
    with pytest.raises(InvalidProblem, match="every left pixel"):
        render_layers([Layer(a=3.0, shape="ellipse", cx=5.0, cy=5.0, rx=2.0, ry=2.0)], (10, 10))
