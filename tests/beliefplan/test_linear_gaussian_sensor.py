"""The core's linear-Gaussian sensor: the scalar fast path, the looks binned along axes, the sensor.

The fast path's claim, "equal to the bit", is checked against the matrix path
(the same look with ``H`` given as a 1 x 1 matrix, which goes through
filterpy's update) over random beliefs and looks; the axes mode against
Kalman updates done here (GaussianBelief.update at each bin's measurement),
Bayes' rule (the outcomes average back to the prior) and Monte Carlo.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy import stats

from beliefplan import (
    Action,
    Condition,
    GaussianBelief,
    GaussianLikelihood,
    InvalidBelief,
    InvalidProblem,
    LinearGaussianMeasurement,
    LinearGaussianSensor,
    Reading,
)
from beliefplan.measurement import AxesBins, scalar_posteriors

means = st.floats(-3.0, 3.0)
sds = st.floats(1e-3, 2.0)


def _same(a, b) -> None:
    assert a.probabilities.tolist() == b.probabilities.tolist()
    assert a.means.tolist() == b.means.tolist() and a.cov.tolist() == b.cov.tolist()
    assert a.values.tolist() == b.values.tolist() and a.edges.tolist() == b.edges.tolist()
    assert a.measurements.tolist() == b.measurements.tolist()
    assert a.labels == b.labels and a.conditions == b.conditions
    assert a.beliefs == b.beliefs


FAST_PATH_CASES = (means, sds, sds, st.integers(1, 9), st.one_of(st.none(), st.floats(-3.0, 3.0)),
                   st.floats(-4.0, 4.0))


@settings(max_examples=20, deadline=None)
@given(*FAST_PATH_CASES)
def test_the_scalar_fast_path_is_the_matrix_path_to_the_bit(mu, sd, noise, n, t, z):
    belief = GaussianBelief([mu], [[sd**2]])
    fast = LinearGaussianMeasurement(noise**2, bins=n, threshold=t, name="w")
    matrix = LinearGaussianMeasurement(noise**2, [[1.0]], bins=n, threshold=t, name="w")
    assert fast.scalar and not matrix.scalar
    a, b = fast.predict(belief), matrix.predict(belief)
    _same(a, b)
    # a real measurement reads and classifies alike
    assert a.value_of([z]) == b.value_of([z]) and a.classify([z]) == b.classify([z])
    # and cut predictions go the same way
    cuts = [mu - sd, mu + 0.3 * sd]
    _same(fast.predict(belief, cuts=cuts), matrix.predict(belief, cuts=cuts))


@pytest.mark.slow
@settings(max_examples=1000, deadline=None)
@given(*FAST_PATH_CASES)
def test_the_scalar_fast_path_is_the_matrix_path_to_the_bit_many(mu, sd, noise, n, t, z):
    test_the_scalar_fast_path_is_the_matrix_path_to_the_bit.hypothesis.inner_test(mu, sd, noise, n, t, z)


@settings(max_examples=40, deadline=None)
@given(means, sds, sds, st.integers(1, 7))
def test_scalar_posteriors_are_filterpys_update_of_each_bin(mu, sd, noise, n):
    belief = GaussianBelief([mu], [[sd**2]])
    std = LinearGaussianMeasurement(noise**2, bins=n)._cond
    means_, post = scalar_posteriors(mu, sd**2, noise**2, std)
    zs = mu + math.sqrt(sd**2 + noise**2) * std
    reference, _ = belief.update_batch(zs, [[noise**2]])
    assert means_.tolist() == [p.mean[0] for p in reference]
    assert [[float(post)]] == reference[0].cov.tolist()
    # arrays of beliefs and looks broadcast to the same numbers
    grid, _ = scalar_posteriors(np.array([mu, mu]), np.array([sd**2, sd**2]), noise**2, std)
    assert grid[1].tolist() == means_.tolist()


def test_a_scalar_look_of_no_information_has_one_outcome():
    bins = LinearGaussianMeasurement(1e14, bins=4).predict(GaussianBelief([0.5], [[1e-4]]))
    assert bins.probabilities.tolist() == [1.0] and bins.edges.size == 0


# ------------------------------------------------------------------ along axes

def _axes_look(noise: float, n: int, origin=(2.0, -1.0)) -> LinearGaussianMeasurement:
    return LinearGaussianMeasurement(np.eye(2) * noise**2, bins=n, axes=("x", "y"), origin=origin, unit="m")


@st.composite
def covariances(draw, isotropic: bool | None = None):
    if isotropic is None:
        isotropic = draw(st.booleans())
    if isotropic:
        return np.eye(2) * draw(st.floats(0.01, 4.0))
    a, c = draw(st.floats(0.05, 3.0)), draw(st.floats(0.05, 3.0))
    b = draw(st.floats(-0.9, 0.9)) * math.sqrt(a * c)
    return np.array([[a, b], [b, c]])


@settings(max_examples=15, deadline=None)
@given(covariances(), st.floats(0.1, 2.0), st.integers(1, 5), st.tuples(means, means))
def test_axes_bins_are_kalman_posteriors_of_their_measurements(cov, noise, n, mu):
    belief = GaussianBelief(list(mu), cov)
    look = _axes_look(noise, n)
    bins = look.predict(belief)
    assert isinstance(bins, AxesBins) and len(bins.probabilities) == n * n
    assert bins.probabilities.sum() == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(bins.probabilities, 1.0 / (n * n), rtol=1e-12)
    # bin (i, j)'s posterior is the Kalman update at its measurement, computed here
    lam, u = np.linalg.eigh(cov + noise**2 * np.eye(2))
    std = [stats.truncnorm.mean(a, b) for a, b in zip(stats.norm.ppf(np.arange(n) / n),
                                                       stats.norm.ppf(np.arange(1, n + 1) / n))]
    for k, post in enumerate(bins.beliefs):
        i, j = divmod(k, n)
        innovation = u @ (np.sqrt(lam) * np.array([std[i], std[j]]))
        want, _ = belief.update(GaussianLikelihood(belief.mean + innovation, noise**2 * np.eye(2)))
        np.testing.assert_allclose(post.mean, want.mean, atol=1e-9)
        np.testing.assert_allclose(post.cov, want.cov, atol=1e-9)
    # Bayes' rule: the posterior means average back to the prior mean
    np.testing.assert_allclose(bins.probabilities @ bins.means, belief.mean, atol=1e-9)


@settings(max_examples=10, deadline=None)
@given(covariances(isotropic=True), st.floats(0.1, 2.0), st.integers(2, 5), st.tuples(means, means))
def test_isotropic_axes_bins_are_boxes_that_readings_select(cov, noise, n, mu):
    belief = GaussianBelief(list(mu), cov)
    look = _axes_look(noise, n)
    bins = look.predict(belief)
    assert bins.aligned and all(c is not None for c in bins.conditions)
    rng = np.random.default_rng(1)
    for _ in range(20):
        z = look.origin + belief.mean + rng.normal(0.0, 2.0, 2)
        r = bins.reading(z)
        hits = [k for k, c in enumerate(bins.conditions) if c.matches(r)]
        assert hits == [bins.classify(z)] and r.label == bins.labels[hits[0]]
        est = look.origin + belief.update(GaussianLikelihood(z - look.origin, look.R))[0].mean
        assert (r.value, r.value_of("y")) == pytest.approx(tuple(est), abs=1e-9)
    # the boxes tile the plane: each representative lies in its own box, and no two overlap
    for k, c in enumerate(bins.conditions):
        est = look.origin + bins.means[k]
        assert c.matches(Reading(value=float(est[0]), values={"y": float(est[1])}))
        assert not any(c.overlaps(d) for d in bins.conditions[:k])


def test_an_anisotropic_look_carries_labels_only_and_cannot_be_cut():
    belief = GaussianBelief([0.0, 0.0], [[1.0, 0.4], [0.4, 0.5]])
    bins = _axes_look(0.3, 3).predict(belief)
    assert not bins.aligned and bins.conditions == (None,) * 9
    assert bins.cut({}, "here") is None
    r = bins.reading([2.5, -0.7])
    assert r.value is None and r.label == bins.labels[bins.classify([2.5, -0.7])]


@settings(max_examples=8, deadline=None)
@given(st.floats(0.05, 2.0), st.floats(0.1, 1.5), st.integers(2, 4),
       st.lists(st.floats(-3.0, 3.0), max_size=3))
@example(var=1.0, noise=1.0, n=2, extra=[-1e-9])  # the cell [1 - 1e-9, 1) had its mean at 1.0
def test_cut_axes_bins_sum_to_one_keep_bayes_and_lie_inside_their_bins(var, noise, n, extra):
    belief = GaussianBelief([0.0, 0.0], np.eye(2) * var)
    look = _axes_look(noise, n, origin=(1.0, 1.0))
    bins = look.predict(belief)
    own = bins.outcomes("here")
    # cutting at nothing gives the outcomes back (in the order of the cells of y)
    assert sorted(bins.cut({}, "here"), key=lambda o: o.label) == sorted(own, key=lambda o: o.label)
    y_cell = own[0].condition.also
    key = Condition(variable="x", also=y_cell).discrete
    points = [1.0 + p for p in extra]
    cut = bins.cut({key: points, ("elsewhere", (), "q", ()): (0.0,)}, "here")
    assert sum(o.probability for o in cut) == pytest.approx(1.0, abs=1e-12)
    means = sum(o.probability * o.belief.mean for o in cut)
    np.testing.assert_allclose(means, belief.mean, atol=1e-9)
    for o in cut:
        est = 1.0 + o.belief.mean
        assert o.condition.matches(Reading(value=float(est[0]), values={"y": float(est[1])}))
        assert o.condition.also == y_cell or o in own


def test_bad_axes_are_refused_by_name():
    with pytest.raises(InvalidProblem, match="axes must be 2 distinct names"):
        LinearGaussianMeasurement(np.eye(2), bins=2, axes=("x", "x"))
    with pytest.raises(InvalidProblem, match="no H, threshold or direction"):
        LinearGaussianMeasurement(np.eye(2), bins=2, axes=("x", "y"), threshold=0.3)
    with pytest.raises(InvalidProblem, match="origin must be 2 finite numbers"):
        LinearGaussianMeasurement(np.eye(2), bins=2, axes=("x", "y"), origin=(1.0, float("nan")))
    with pytest.raises(InvalidProblem, match="origin is for a look binned along its axes"):
        LinearGaussianMeasurement(1.0, bins=2, origin=(1.0,))
    with pytest.raises(InvalidBelief, match="measures 2 coordinates"):
        _axes_look(1.0, 2).predict(GaussianBelief([0.0], [[1.0]]))


# ------------------------------------------------------------------ the sensor

def test_the_sensor_looks_from_each_viewpoint_and_reads_values_and_raw_measurements():
    eye = LinearGaussianSensor({d: LinearGaussianMeasurement((0.1 + 0.1 * d) ** 2, bins=3, name="w", unit="m")
                                for d in (1.0, 2.0)})
    b, a = GaussianBelief([0.9], [[0.04]]), Action("look@1", target=1.0)
    outs = eye.outcomes(b, 4.0, a)
    assert [o.pose for o in outs] == [1.0] * 3
    assert outs == eye.look(1.0).outcomes(b, 1.0)
    assert eye.reading(None, 4.0, a, 0.97) == Reading(value=0.97)      # a value on the outcomes' scale
    raw = eye.reading(b, 4.0, a, [1.2])                                   # a raw measurement z
    assert raw.value == pytest.approx(eye.look(1.0).predict(b).value_of([1.2]), abs=0.0)
    with pytest.raises(InvalidProblem, match="needs the plan's belief"):
        eye.reading(None, 4.0, a, [1.2])
    with pytest.raises(InvalidProblem, match="no look from viewpoint 3.0"):
        eye.outcomes(b, 4.0, Action("look@3", target=3.0))
    with pytest.raises(InvalidProblem, match="looks must be a mapping or a function"):
        LinearGaussianSensor(3)
    # cuts for its variable cut it; other keys are ignored
    key = Condition.interval("w").discrete
    cut = eye.outcomes_cut(b, 4.0, a, {key: (0.9,), ("other", (), "q", ()): (0.0,)})
    assert len(cut) == 4 and sum(o.probability for o in cut) == pytest.approx(1.0, abs=1e-12)
    assert eye.outcomes_cut(b, 4.0, a, {("other", (), "q", ()): (0.0,)}) == outs


def test_sampled_readings_fall_in_the_bins_as_often_as_predicted():
    eye = LinearGaussianSensor(lambda d: LinearGaussianMeasurement(0.05, bins=4, threshold=1.0, name="w"))
    b, a = GaussianBelief([1.0], [[0.09]]), Action("look", target=0.0)
    outs = eye.outcomes(b, 0.0, a)
    rng = np.random.default_rng(5)
    counts = np.zeros(4)
    for _ in range(600):
        world = b.sample(rng)
        r = eye.sample_reading(world, b, 0.0, a, rng)
        hits = [k for k, o in enumerate(outs) if o.condition.matches(r)]
        assert len(hits) == 1
        counts[hits[0]] += 1
    np.testing.assert_allclose(counts / counts.sum(), 0.25, atol=4 * math.sqrt(0.25 * 0.75 / 600))
