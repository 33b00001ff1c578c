"""LinearGaussianMeasurement's conditions, readings and cut predictions (``predict(belief, cuts=...)``)."""

# Relaxed for now (issue 20 part 5): this test reaches domain attributes and optional fields of
# objects the API types broadly (a registry Problem, a plan's X | None); its asserts check them.
# mypy: disable-error-code="arg-type,call-overload,operator,union-attr"
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from beliefplan import Condition, GaussianBelief, LinearGaussianMeasurement, Reading
from beliefplan.errors import InvalidProblem

# (look, belief): a scalar state, and a 2-vector state measured in full along c = (1, -1)
_P2 = np.array([[0.09, 0.02], [0.02, 0.05]])
CASES = {
    "scalar": (dict(R=0.04), GaussianBelief([1.0], [[0.0225]])),
    "vector": (dict(R=np.diag([0.03, 0.08]), direction=[1.0, -1.0]), GaussianBelief([0.7, -0.2], _P2)),
    "vector-scalar-z": (dict(R=0.05, H=[[1.0, 0.5]], direction=[1.0, 1.0]), GaussianBelief([0.4, 0.3], _P2)),
}


def _look(case: str, threshold: float | None,
          bins: int = 5) -> tuple[LinearGaussianMeasurement, GaussianBelief]:
    kw, b = CASES[case]
    return LinearGaussianMeasurement(bins=bins, threshold=threshold, name="w", unit="m", **kw), b


def _c(look: LinearGaussianMeasurement, b: GaussianBelief) -> np.ndarray:
    return np.ones(1) if look.direction is None else look.direction


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("threshold", [None, 0.9])
def test_every_outcome_has_its_bin_as_condition(case: str, threshold: float | None) -> None:
    look, b = _look(case, threshold)
    bins = look.predict(b)
    ends = [-math.inf, *bins.edges.tolist(), math.inf]
    outs = bins.outcomes("here")
    assert len(outs) == len(ends) - 1 == 5
    for k, o in enumerate(outs):
        cond = o.condition
        assert cond is not None and cond.variable == "w" and cond.unit == "m"
        assert cond.intervals == ((ends[k], ends[k + 1]),)
        assert cond.contains_value(float(bins.values[k]))  # the representative lies in its bin
    assert "w <" in outs[0].condition.text() and outs[-1].condition.text().endswith(" m")


@pytest.mark.parametrize("case", sorted(CASES))
def test_reading_of_a_measurement_matches_the_outcome_it_falls_in(case: str) -> None:
    look, b = _look(case, 0.3)
    bins = look.predict(b)
    rng = np.random.default_rng(3)
    m = bins.measurements.shape[1]
    for _ in range(100):
        z = bins.measurements[0] + rng.normal(0.0, 1.0, size=m)
        r = look.reading(b, z)
        assert isinstance(r, Reading) and r.value == pytest.approx(bins.value_of(z), abs=0.0)
        hits = [k for k, cond in enumerate(bins.conditions) if cond.matches(r)]
        assert hits == [bins.classify(z)]
        assert r.label == bins.labels[hits[0]]


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("threshold", [None, 0.9])
def test_cutting_at_the_own_edges_reproduces_predict(case: str, threshold: float | None) -> None:
    look, b = _look(case, threshold)
    own = look.predict(b)
    for cuts in (own.edges, own.edges[::-1].tolist(), own.edges[[1, 3]], (), own.edges * (1 + 1e-15)):
        cut = look.predict(b, cuts=cuts)
        assert cut.labels == own.labels
        np.testing.assert_allclose(cut.probabilities, own.probabilities, rtol=0, atol=1e-12)
        np.testing.assert_allclose(cut.values, own.values, rtol=0, atol=1e-12)
        np.testing.assert_allclose(cut.measurements, own.measurements, rtol=0, atol=1e-12)
        for p, q in zip(cut.beliefs, own.beliefs):
            np.testing.assert_allclose(p.mean, q.mean, rtol=0, atol=1e-12)
            np.testing.assert_allclose(p.cov, q.cov, rtol=0, atol=1e-12)
        assert all(c.same_as(d) for c, d in zip(cut.conditions, own.conditions))


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("threshold", [None, 0.9])
def test_cut_cells_tile_the_line_and_their_probabilities_sum_to_one(case: str,
                                                                   threshold: float | None) -> None:
    look, b = _look(case, threshold)
    own = look.predict(b)
    rng = np.random.default_rng(11)
    lo, hi = float(own.edges[0]), float(own.edges[-1])
    for _ in range(20):
        cuts = rng.uniform(lo - 0.5, hi + 0.5, size=int(rng.integers(1, 6)))
        cut = look.predict(b, cuts=cuts)
        n = len(cut.labels)
        assert n == own.edges.size + 1 + cuts.size
        assert len(set(cut.labels)) == n
        assert np.all(cut.probabilities >= 0.0)
        assert float(cut.probabilities.sum()) == pytest.approx(1.0, abs=1e-12)
        conds = cut.conditions
        assert conds[0].intervals[0][0] == -math.inf and conds[-1].intervals[0][1] == math.inf
        for left, right in zip(conds, conds[1:]):
            assert left.intervals[0][1] == right.intervals[0][0]
        for k, cond in enumerate(conds):
            assert cond.contains_value(float(cut.values[k]))
            # every cell lies in one of the look's own bins
            assert sum(o.covers(cond) for o in own.conditions) == 1
        if threshold is None:  # conditional means keep the mean of y
            assert float(cut.probabilities @ cut.values) == pytest.approx(float(own.values.mean()), abs=1e-9)


@pytest.mark.parametrize("case", sorted(CASES))
def test_threshold_cuts_keep_the_decision_probability_a_martingale(case: str) -> None:
    t = 0.3 if case != "scalar" else 0.9
    look, b = _look(case, t)
    c = _c(look, b)

    def p_above(g: GaussianBelief) -> float:
        return float(stats.norm.sf(t, float(c @ g.mean), math.sqrt(float(c @ g.cov @ c))))

    own = look.predict(b)
    for cuts in ([t], [t - 0.05, t + 0.02, t + 0.4], np.linspace(-1.0, 2.0, 7)):
        cut = look.predict(b, cuts=cuts)
        mixed = sum(p * p_above(g) for p, g in zip(cut.probabilities, cut.beliefs))
        assert mixed == pytest.approx(p_above(b), abs=1e-12)
    assert sum(p * p_above(g) for p, g in zip(own.probabilities, own.beliefs)) == pytest.approx(p_above(b),
                                                                                              abs=1e-12)


@pytest.mark.parametrize("case", ["scalar", "vector-scalar-z"])
def test_cut_cell_probability_matches_monte_carlo(case: str) -> None:
    look, b = _look(case, 0.3)
    own = look.predict(b)
    cuts = [float(own.edges[1]) + 0.3 * float(own.edges[2] - own.edges[1])]
    cut = look.predict(b, cuts=cuts)
    rng = np.random.default_rng(2024)
    n = 200_000
    x = rng.multivariate_normal(b.mean, b.cov, size=n)
    H = np.eye(b.dim) if look.H is None else look.H
    z = x @ H.T + rng.multivariate_normal(np.zeros(look.R.shape[0]), look.R, size=n)
    k = cut.classify(z)
    for cell in (2, 3):  # the two parts of the cut bin
        p = float(cut.probabilities[cell])
        freq = float(np.mean(k == cell))
        assert abs(freq - p) < 4.0 * math.sqrt(p * (1.0 - p) / n), (cell, freq, p)


def test_uninformative_look_keeps_one_outcome_in_the_cell_of_the_prior_mean() -> None:
    look = LinearGaussianMeasurement(1.0, H=[[0.0, 1.0]], bins=4, direction=[1.0, 0.0], name="w")
    b = GaussianBelief([0.5, 0.0], np.eye(2))
    own = look.predict(b)
    assert own.probabilities.tolist() == [1.0]
    assert own.conditions == (Condition.interval("w"),)
    cut = look.predict(b, cuts=[0.0, 1.0])
    assert cut.probabilities.tolist() == [1.0]
    assert cut.conditions[0].intervals == ((0.0, 1.0),)


def test_bad_cuts_and_names_are_refused_by_value() -> None:
    look, b = _look("scalar", None)
    with pytest.raises(InvalidProblem, match="nan"):
        look.predict(b, cuts=[0.5, float("nan")])
    with pytest.raises(InvalidProblem, match="'x'"):
        look.predict(b, cuts=["x"])
    with pytest.raises(InvalidProblem, match="name"):
        LinearGaussianMeasurement(0.04, bins=2, name="")
    with pytest.raises(InvalidProblem, match="unit"):
        LinearGaussianMeasurement(0.04, bins=2, unit=None)
